//! Exact OPT and exact shortest completion on box boards, fast enough to be called millions
//! of times by the game search. Cross-checked against the foundation's
//! [`exact_tour`](crate::offline::exact_tour) and
//! [`exact_completion`](crate::offline::exact_completion) by the tests.
//!
//! OPT (shortest closed walk from cell 0 through every cell of P) is an IDA* on the number of
//! revisit moves, like the foundation's, with stronger admissible bounds: components and
//! leaves of the unvisited set, a distance bound, the chessboard colour count, and at the root
//! the bridge / 2-edge-connected-component bound. The completion (from `p` with `V` visited,
//! cover the rest of F, end at cell 0) is a Held-Karp over the unvisited cells when there are
//! few of them, and otherwise the same IDA* as OPT started from (p, V): Held-Karp's 2^k k^2
//! grows too fast, while the IDA*'s bounds keep it small on box polygons.

use super::board::{Board, Mask, UNREACHED, bit};

/// The most unvisited cells for which [`Tours::completion`] uses Held-Karp (2^k k^2 steps);
/// above, it uses the IDA*.
pub const HELD_KARP_CELLS: u32 = 8;

/// The failure table has 2^TABLE_BITS slots of 16 bytes: 1 MiB, about the size of a core's
/// second-level cache. A bounded OPT query of the game search visits a few hundred to a few
/// thousand states, and every state probes the table, so a table that stays in cache is
/// worth more than one that forgets less (a forgotten failure is searched again; nothing
/// else changes).
const TABLE_BITS: u32 = 16;
const INFINITE: u32 = 1 << 20;

/// A failed state: `[visited, stamp | at << 32 | budget << 40]` (plain integers, so the table
/// is allocated zeroed and touched lazily).
type Failed = [u64; 2];

fn failed(visited: Mask, stamp: u32, at: u32, budget: i32) -> Failed {
    let budget = budget.clamp(0, 255) as u64;
    [
        visited,
        u64::from(stamp) | u64::from(at) << 32 | budget << 40,
    ]
}

fn failed_stamp(e: &Failed) -> u32 {
    e[1] as u32
}

fn failed_at(e: &Failed) -> u32 {
    (e[1] >> 32 & 0xff) as u32
}

fn failed_budget(e: &Failed) -> i32 {
    (e[1] >> 40 & 0xff) as i32
}

/// Scratch space for the exact searches (one per thread).
pub struct Tours {
    table: Vec<Failed>,
    stamp: u32,
    held_karp: Vec<u32>,
    // The polygon of the running OPT search.
    polygon: Mask,
    leaves: Mask,
    home: [u8; 64],
    /// `home_rings[d]`: the polygon's cells at distance `d` from cell 0.
    home_rings: [Mask; 65],
    /// States the running OPT search has entered, and the most it may
    /// ([`Tours::opt_at_most_within`]); `u64::MAX` when it is not bounded.
    nodes: u64,
    max_nodes: u64,
}

/// The answer of an OPT search bounded in states ([`Tours::opt_at_most_within`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bounded {
    /// The answer of [`Tours::opt_at_most`].
    Done(Result<u32, u32>),
    /// The search ran out of states; OPT is at least this (the length it was trying).
    GaveUp(u32),
}

impl Default for Tours {
    fn default() -> Tours {
        Tours::new()
    }
}

impl Tours {
    /// Fresh scratch (about 1 MiB, allocated zeroed, so touched lazily).
    pub fn new() -> Tours {
        Tours {
            table: vec![[0u64; 2]; 1 << TABLE_BITS],
            stamp: 0,
            held_karp: vec![INFINITE; (1 << HELD_KARP_CELLS) * HELD_KARP_CELLS as usize],
            polygon: 0,
            leaves: 0,
            home: [UNREACHED; 64],
            home_rings: [0; 65],
            nodes: 0,
            max_nodes: u64::MAX,
        }
    }

    /// OPT of the connected polygon `p` (which holds cell 0): the length of a shortest closed
    /// walk from cell 0 visiting every cell.
    pub fn opt(&mut self, b: &Board, p: Mask) -> u32 {
        match self.opt_at_most(b, p, 0, u32::MAX) {
            Ok(opt) => opt,
            Err(_) => unreachable!("no bound below OPT is infinite"),
        }
    }

    /// The root estimate and the bridge bound of the prepared polygon `p`, as a length with
    /// the parity of a closed walk.
    fn root_bound(&self, b: &Board, p: Mask) -> u32 {
        let n = p.count_ones();
        let mut lb = self.estimate(b, 0, p & !1).max(1);
        lb = lb.max(bridge_bound(b, p).saturating_sub(n - 1));
        // A closed walk has even length: n - 1 + revisits is even.
        if (n - 1 + lb) % 2 == 1 {
            lb += 1;
        }
        n - 1 + lb
    }

    /// OPT of `p` if it is at most `limit` (`Ok`), else `Err` with a lower bound above
    /// `limit`. `known` is a lower bound on OPT already proven (0 if none): the IDA* starts
    /// there, so asking again with a larger limit repeats no iteration.
    pub fn opt_at_most(&mut self, b: &Board, p: Mask, known: u32, limit: u32) -> Result<u32, u32> {
        match self.opt_at_most_within(b, p, known, limit, u64::MAX) {
            Bounded::Done(r) => r,
            Bounded::GaveUp(_) => unreachable!("an unbounded search does not give up"),
        }
    }

    /// [`Tours::opt_at_most`], giving up after `max_nodes` states of the IDA* (the failures
    /// it learnt are kept: they are true whatever the budget). The search's cost per
    /// polygon is heavy-tailed: most queries take a few hundred states, a few take millions,
    /// and those are the ones the game search hands to the linear relaxation instead.
    pub fn opt_at_most_within(
        &mut self,
        b: &Board,
        p: Mask,
        known: u32,
        limit: u32,
        max_nodes: u64,
    ) -> Bounded {
        debug_assert!(p & 1 == 1, "the polygon holds the start");
        let n = p.count_ones();
        if n == 1 {
            return Bounded::Done(Ok(0));
        }
        self.prepare(b, p);
        self.max_nodes = max_nodes;
        let mut length = self.root_bound(b, p).max(known);
        // A closed walk has even length.
        if length % 2 == 1 {
            length += 1;
        }
        while length <= limit {
            if self.dfs(b, 0, 1, (length - (n - 1)) as i32) {
                return Bounded::Done(Ok(length));
            }
            if self.nodes > self.max_nodes {
                return Bounded::GaveUp(length);
            }
            length += 2;
        }
        Bounded::Done(Err(length))
    }

    /// Sets up the IDA* on polygon `p`: distances home, leaves, a fresh failure table.
    fn prepare(&mut self, b: &Board, p: Mask) {
        self.polygon = p;
        self.nodes = 0;
        self.max_nodes = u64::MAX;
        self.home = b.distances(p, 0);
        self.home_rings = [0; 65];
        let mut t = p;
        while t != 0 {
            let u = t.trailing_zeros();
            t &= t - 1;
            self.home_rings[usize::from(self.home[u as usize].min(64))] |= bit(u);
        }
        self.leaves = 0;
        let mut t = p & !1;
        while t != 0 {
            let u = t.trailing_zeros();
            t &= t - 1;
            if (b.neighbours(u) & p).count_ones() == 1 {
                self.leaves |= bit(u);
            }
        }
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.table.fill([0, 0]);
            self.stamp = 1;
        }
    }

    /// Admissible estimate of the revisit moves needed from `x` with `unvisited` left.
    fn estimate(&self, b: &Board, x: u32, unvisited: Mask) -> u32 {
        let h = (unvisited & self.leaves)
            .count_ones()
            .max(colour_bound(b, x, unvisited))
            .max(self.distance_bound(b, x, unvisited));
        h.max(b.components(unvisited))
    }

    /// Whether [`Tours::estimate`] exceeds `budget`, trying the cheap bounds first (the
    /// component count, a flood fill per component, only when the others do not decide).
    fn exceeds(&self, b: &Board, x: u32, unvisited: Mask, budget: u32) -> bool {
        (unvisited & self.leaves).count_ones() > budget
            || colour_bound(b, x, unvisited) > budget
            || self.distance_bound(b, x, unvisited) > budget
            || b.components(unvisited) > budget
    }

    /// Walk to the nearest unvisited cell, then at least home from the closest one: every
    /// step but the one entering the first unvisited cell is a revisit.
    fn distance_bound(&self, b: &Board, x: u32, unvisited: Mask) -> u32 {
        let mut frontier = bit(x);
        let mut seen = frontier;
        let mut d = 0u32;
        while frontier & unvisited == 0 {
            frontier = b.nb4(frontier) & self.polygon & !seen;
            seen |= frontier;
            d += 1;
        }
        let mut nearest_home = 0;
        while self.home_rings[nearest_home] & unvisited == 0 {
            nearest_home += 1;
        }
        (d + nearest_home as u32).saturating_sub(1)
    }

    fn slot(visited: Mask, at: u32) -> usize {
        let h = visited.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ u64::from(at + 1).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        ((h ^ (h >> 29)) & ((1 << TABLE_BITS) - 1)) as usize
    }

    fn dfs(&mut self, b: &Board, x: u32, visited: Mask, budget: i32) -> bool {
        self.nodes += 1;
        if self.nodes > self.max_nodes {
            // Out of states: unwind without recording failures (none was proven here).
            return false;
        }
        let p = self.polygon;
        if visited == p {
            return i32::from(self.home[x as usize]) <= budget;
        }
        let unvisited = p & !visited;
        if budget < 0 || self.exceeds(b, x, unvisited, budget as u32) {
            return false;
        }
        let h = Tours::slot(visited, x);
        let mask = (1 << TABLE_BITS) - 1;
        for probe in 0..4 {
            let e = &self.table[(h + probe) & mask];
            if failed_stamp(e) == self.stamp && e[0] == visited && failed_at(e) == x {
                if failed_budget(e) >= budget {
                    return false;
                }
                break;
            }
        }
        let next = b.neighbours(x) & p;
        let mut t = next & unvisited;
        while t != 0 {
            let y = t.trailing_zeros();
            t &= t - 1;
            if self.dfs(b, y, visited | bit(y), budget) {
                return true;
            }
            if self.nodes > self.max_nodes {
                return false;
            }
        }
        if budget >= 1 {
            let mut t = next & visited;
            while t != 0 {
                let y = t.trailing_zeros();
                t &= t - 1;
                if self.dfs(b, y, visited, budget - 1) {
                    return true;
                }
                if self.nodes > self.max_nodes {
                    return false;
                }
            }
        }
        // Remember that this state fails with this budget (and so with any smaller one).
        let mut at = h;
        for probe in 0..4 {
            let i = (h + probe) & mask;
            let e = &self.table[i];
            if failed_stamp(e) != self.stamp || (e[0] == visited && failed_at(e) == x) {
                at = i;
                break;
            }
        }
        self.table[at] = failed(visited, self.stamp, x, budget);
        false
    }

    /// The shortest walk from `p` that visits every cell of `free` not in `visited` and ends
    /// on cell 0, moving inside `free`; `None` if some cell is unreachable. `visited` holds
    /// cell 0 and `p`.
    pub fn completion(&mut self, b: &Board, free: Mask, visited: Mask, p: u32) -> Option<u32> {
        let unvisited = free & !visited;
        let k = unvisited.count_ones();
        let from_p = b.distances(free, p);
        if k == 0 {
            return reachable(from_p[0]);
        }
        let mut t = unvisited;
        while t != 0 {
            reachable(from_p[t.trailing_zeros() as usize])?;
            t &= t - 1;
        }
        reachable(from_p[0])?;
        if k > HELD_KARP_CELLS {
            return Some(self.completion_ida(b, free, visited, p));
        }
        self.completion_held_karp(b, free, unvisited, from_p)
    }

    /// The completion by IDA* on the revisit moves (every cell of `free` reachable from `p`).
    fn completion_ida(&mut self, b: &Board, free: Mask, visited: Mask, p: u32) -> u32 {
        debug_assert!(visited & 1 == 1, "cell 0 is visited");
        self.prepare(b, free);
        let unvisited = free & !visited;
        let k = unvisited.count_ones();
        let mut budget = self.estimate(b, p, unvisited);
        // The cells entered alternate colours: the length k + budget has the parity of the
        // colours of p and cell 0.
        let parity = u32::from(b.black() >> p & 1 == 0);
        if (k + budget) % 2 != parity {
            budget += 1;
        }
        loop {
            if self.dfs(b, p, visited, budget as i32) {
                return k + budget;
            }
            budget += 2;
        }
    }

    /// The completion by Held-Karp over the at most [`HELD_KARP_CELLS`] unvisited cells.
    fn completion_held_karp(
        &mut self,
        b: &Board,
        free: Mask,
        unvisited: Mask,
        from_p: [u8; 64],
    ) -> Option<u32> {
        let k = unvisited.count_ones() as usize;
        let mut targets = [0u32; HELD_KARP_CELLS as usize];
        let mut dist = [[0u32; HELD_KARP_CELLS as usize + 1]; HELD_KARP_CELLS as usize];
        let mut t = unvisited;
        for slot in targets.iter_mut().take(k) {
            *slot = t.trailing_zeros();
            t &= t - 1;
        }
        for i in 0..k {
            let d = b.distances(free, targets[i]);
            for j in 0..k {
                dist[i][j] = reachable(d[targets[j] as usize])?;
            }
            dist[i][k] = reachable(d[0])?;
        }
        let full = (1usize << k) - 1;
        let kk = HELD_KARP_CELLS as usize;
        let hk = &mut self.held_karp;
        for s in 1..=full {
            hk[s * kk..s * kk + k].fill(INFINITE);
        }
        for j in 0..k {
            hk[(1 << j) * kk + j] = reachable(from_p[targets[j] as usize])?;
        }
        for s in 1..=full {
            for j in 0..k {
                if s >> j & 1 == 0 {
                    continue;
                }
                let v = hk[s * kk + j];
                if v >= INFINITE {
                    continue;
                }
                let mut rest = full & !s;
                while rest != 0 {
                    let q = rest.trailing_zeros() as usize;
                    rest &= rest - 1;
                    let nv = v + dist[j][q];
                    let c = &mut hk[(s | (1 << q)) * kk + q];
                    if nv < *c {
                        *c = nv;
                    }
                }
            }
        }
        (0..k).map(|j| hk[full * kk + j] + dist[j][k]).min()
    }
}

fn reachable(d: u8) -> Option<u32> {
    (d != UNREACHED).then_some(u32::from(d))
}

/// Revisit moves needed from `x` to cover `unvisited` and end on cell 0 (black), by counting
/// colours: the cells entered alternate colours.
pub fn colour_bound(b: &Board, x: u32, unvisited: Mask) -> u32 {
    let x_white = b.black() >> x & 1 == 0;
    let black = (unvisited & b.black()).count_ones() as i64;
    let white = (unvisited & !b.black()).count_ones() as i64;
    // Entered at odd positions: the colour other than x's; at even positions: x's colour. The
    // walk ends on cell 0, one more black entry.
    let (odd_needed, even_needed) = if x_white {
        (black + 1, white)
    } else {
        (white, black + 1)
    };
    let mut r = (2 * even_needed).max(2 * odd_needed - 1);
    // Position r is the final cell 0, black: odd positions have x's other colour.
    let last_is_black = if r % 2 == 1 { x_white } else { !x_white };
    if !last_is_black {
        r += 1;
    }
    (r - unvisited.count_ones() as i64).max(0) as u32
}

/// A lower bound on OPT of the connected polygon `p`: every bridge is crossed twice, and each
/// 2-edge-connected component of at least two cells needs at least max(its size, twice its
/// larger colour class) moves inside it.
pub fn bridge_bound(b: &Board, p: Mask) -> u32 {
    let mut bridges = [0 as Mask; 64];
    let mut count = 0u32;
    let mut cells = p;
    while cells != 0 {
        let u = cells.trailing_zeros();
        cells &= cells - 1;
        let mut nn = b.neighbours(u) & p;
        while nn != 0 {
            let v = nn.trailing_zeros();
            nn &= nn - 1;
            if v < u {
                continue;
            }
            // Is v reachable from u without the edge u-v?
            let mut seen = bit(u);
            let mut frontier = seen;
            while frontier != 0 && seen & bit(v) == 0 {
                let mut next = 0;
                let mut q = frontier;
                while q != 0 {
                    let w = q.trailing_zeros();
                    q &= q - 1;
                    let mut m = b.neighbours(w) & p & !seen;
                    if w == u {
                        m &= !bit(v);
                    }
                    if w == v {
                        m &= !bit(u);
                    }
                    next |= m;
                }
                seen |= next;
                frontier = next;
            }
            if seen & bit(v) == 0 {
                count += 1;
                bridges[u as usize] |= bit(v);
                bridges[v as usize] |= bit(u);
            }
        }
    }
    let mut total = 2 * count;
    let mut left = p;
    while left != 0 {
        let u = left.trailing_zeros();
        let mut comp = bit(u);
        let mut frontier = comp;
        while frontier != 0 {
            let mut next = 0;
            let mut q = frontier;
            while q != 0 {
                let w = q.trailing_zeros();
                q &= q - 1;
                next |= b.neighbours(w) & p & !bridges[w as usize];
            }
            next &= !comp;
            comp |= next;
            frontier = next;
        }
        left &= !comp;
        let size = comp.count_ones();
        if size >= 2 {
            let black = (comp & b.black()).count_ones();
            let larger = black.max(size - black);
            total += size.max(2 * larger);
        }
    }
    total
}

/// A cheap lower bound on OPT (the colour bound at the root, rounded up to even).
pub fn cheap_opt_bound(b: &Board, p: Mask) -> u32 {
    let n = p.count_ones();
    if n == 1 {
        return 0;
    }
    let mut r = colour_bound(b, 0, p & !1).max(1);
    if (n - 1 + r) % 2 == 1 {
        r += 1;
    }
    n - 1 + r
}

/// An upper bound on the shortest completion (see [`Tours::completion`]): always walk to the
/// nearest unvisited cell, then home. `None` if some cell is unreachable.
pub fn greedy_completion(b: &Board, free: Mask, visited: Mask, p: u32) -> Option<u32> {
    let mut left = free & !visited;
    let mut at = bit(p);
    let mut total = 0u32;
    loop {
        let target = if left == 0 { 1 } else { left };
        let mut frontier = at;
        let mut seen = at;
        let mut d = 0u32;
        while frontier & target == 0 {
            frontier = b.nb4(frontier) & free & !seen;
            if frontier == 0 {
                return None;
            }
            seen |= frontier;
            d += 1;
        }
        total += d;
        if left == 0 {
            return Some(total);
        }
        let hit = frontier & target;
        let next = hit & hit.wrapping_neg();
        // Every cell of this BFS ball is now visited too, but only the target is certain to
        // be entered; counting just it keeps the bound an upper bound of a real walk.
        left &= !next;
        at = next;
    }
}

/// An upper bound on OPT of `p` (the length of a real closed walk from cell 0 through every
/// cell of `p`): the greedy walk of [`greedy_completion`] from cell 0; `u32::MAX` if `p` is
/// not connected.
pub fn greedy_tour(b: &Board, p: Mask) -> u32 {
    greedy_completion(b, p, 1, 0).unwrap_or(u32::MAX)
}

/// A lower bound on the shortest completion (see [`Tours::completion`]): every unvisited cell
/// is entered once, plus the revisit moves the colour count of [`colour_bound`] asks for.
pub fn completion_lower_bound(b: &Board, free: Mask, visited: Mask, p: u32) -> u32 {
    let unvisited = free & !visited;
    if unvisited == 0 && p == 0 {
        // Already home with nothing left: the empty walk (the colour count assumes a move).
        return 0;
    }
    unvisited.count_ones() + colour_bound(b, p, unvisited)
}
