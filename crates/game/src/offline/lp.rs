//! OPT proved by linear programming: branch and cut over how often a tour uses each edge.
//!
//! A tour is a closed walk, so the moves it makes along each edge e of the cell graph form a
//! connected Eulerian multigraph on all the cells; conversely every such multigraph is walked
//! by an Euler circuit from the start. A shortest one never uses an edge three times or more
//! (dropping two copies keeps it Eulerian and connected), so **OPT is the least sum of x_e over
//! x_e in {0, 1, 2} with every cut x(δ(S)) >= 2 and every degree even**. Its linear relaxation,
//! x_e in [0, 2] with the degree rows x(δ(v)) >= 2 and the subtour cuts x(δ(S)) >= 2 found as
//! they are violated, already contains the three counting bounds ([`LowerBounds`]: each
//! cell's degree row, the cuts around a cut cell, and on a bipartite graph the fact that the
//! edges' total degree is the same on both colours), and is usually much stronger.
//!
//! The LP is solved in floating point by `microlp`, which is not a proof. Each node's bound is
//! therefore re-derived exactly: its dual values are rounded to fractions with denominator
//! 2^32, signs forced, and weak duality evaluated in integers (a dual of the wrong size makes
//! the bound weaker, never wrong). Every tour's length is even (the grid is bipartite), so a
//! bound L proves 2⌈L/2⌉. Branching splits the integer points exactly: on a fractional x_e
//! (x_e <= ⌊v⌋ or >= ⌈v⌉), and on an integral solution with an odd degree d at a cell
//! (degree <= d - 1 or >= d + 1). The proof is complete when every leaf's exact bound reaches
//! the best tour found, which is then OPT.
//!
//! [`LowerBounds`]: super::LowerBounds

use super::graph::{Bfs, Graph, NONE};
use crate::grid::Dir;
use microlp::{ComparisonOp, OptimizationDirection, Problem, Solution, Variable};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_pcg::Pcg64;
use std::collections::HashMap;

/// How much work a proof may do, counted in linear programs solved (a round of cuts or a
/// branch is one solve) rather than seconds, so that the outcome is the same on every machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProofLimit {
    /// The most LP solves a block's proof makes before it gives up with the bound it has.
    pub max_lps: u64,
    /// Blocks of more cells are not given to the LP at all (their LPs cost tens to hundreds
    /// of milliseconds each at 500 to 1 000 cells).
    pub max_cells: usize,
}

impl ProofLimit {
    /// No linear programming: the counting bounds, the exact search of small polygons and
    /// the blocks only.
    pub const NONE: ProofLimit = ProofLimit {
        max_lps: 0,
        max_cells: 0,
    };
}

/// What a proof established about OPT.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Proof {
    /// A proven lower bound on OPT (even): the least exact bound over the open nodes, or the
    /// best tour's length when the search finished.
    pub lower_bound: u64,
    /// A tour shorter than the one the proof started from, found at an integral node.
    pub tour: Option<Vec<Dir>>,
    /// LP solves made.
    pub lps: u64,
}

/// The dual values are rounded to multiples of 1 / DENOMINATOR for the exact check.
const DENOMINATOR: i128 = 1 << 32;
/// An LP value this close to an integer is that integer.
const INTEGRAL: f64 = 1e-6;
/// A cut is added when the LP falls this much short of it.
const VIOLATED: f64 = 1e-6;
/// A cut leaves a node's LP when the LP exceeds it by this much.
const SLACK: f64 = 1e-3;
/// The escape variable's upper bound: enough to satisfy any row alone (a row's right-hand
/// side is at most 9 and its left-hand side at least 0), so that no node's LP is infeasible
/// and every node has a dual solution to check.
const ESCAPE_MAX: f64 = 16.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Sense {
    AtLeast,
    AtMost,
}

/// A row Σ_{e in edges} x_e (>= or <=) rhs, kept beside the LP for the exact check.
struct Row {
    edges: Vec<u32>,
    sense: Sense,
    rhs: i64,
    /// A subtour cut, which a node may leave out of its LP while the LP satisfies it with room
    /// to spare (and take back when it is violated again); degree and branching rows stay.
    cut: bool,
}

/// The LP model shared by every node: the edges, their variables and the rows ever added.
struct Model<'g> {
    g: &'g Graph,
    /// The two cells of each edge.
    ends: Vec<(u32, u32)>,
    /// The edges at each cell.
    at: Vec<Vec<u32>>,
    x: Vec<Variable>,
    escape: Variable,
    /// The escape variable's cost: above any tour's length, so it is used only where a node
    /// admits no tour.
    escape_cost: i128,
    rows: Vec<Row>,
    /// The id of each subtour cut in `rows` by its edges, so that a cut found again (after a
    /// node left it out) is the same row.
    cut_ids: HashMap<Vec<u32>, u32>,
}

/// A node of the search: its LP solution and the rows of that LP in the solver's order.
struct Node {
    solution: Solution,
    rows: Vec<u32>,
}

/// The LP budget of the first attempt of a proof, and the unit of the later ones
/// ([`prove`]): most proofs at 500 cells need 10 to 250 LPs.
const RESTART_LPS: u64 = 250;

/// Tries to prove that `upper` (the length of a known tour from cell `s`) is OPT for the
/// connected graph `g` with at least two cells, within `limit`.
///
/// The branch and cut is restarted with the edges in another order (a seeded shuffle, so
/// the outcome is still a function of the polygon) after budgets of 250, 250, 500, 250, 250,
/// 500, 1 000, ... LPs (Luby's sequence, the restart schedule that is within a logarithmic
/// factor of the best fixed one for a run time of any distribution). The order decides the
/// LP's vertices and the branching, and the proof's length depends on it wildly: a 467-cell
/// block that stayed at 476 against a tour of 478 through 5 000 LPs in the graph's own order
/// is proven in 209 LPs after one shuffle of eight tried, and the 187-cell block of
/// BENCHMARKS.md's seed 15 in 29. Every attempt starts from the best tour found so far, and
/// the bound proven is the best any attempt proved.
pub(crate) fn prove(g: &Graph, s: u32, upper: u64, limit: ProofLimit) -> Proof {
    let mut proof = Proof {
        lower_bound: 0,
        tour: None,
        lps: 0,
    };
    let mut best = upper;
    for (order, budget) in (0u64..).zip(luby().map(|k| k * RESTART_LPS)) {
        let left = limit.max_lps.saturating_sub(proof.lps);
        if left == 0 {
            break;
        }
        let budget = ProofLimit {
            max_lps: budget.min(left),
            ..limit
        };
        let run = attempt(g, s, best, budget, order);
        proof.lps += run.lps;
        if let Some(tour) = run.tour
            && (tour.len() as u64) < best
        {
            best = tour.len() as u64;
            proof.tour = Some(tour);
        }
        proof.lower_bound = proof.lower_bound.max(run.lower_bound);
        if proof.lower_bound >= best {
            break;
        }
    }
    proof.lower_bound = proof.lower_bound.min(best);
    proof
}

/// Luby's sequence 1, 1, 2, 1, 1, 2, 4, 1, 1, 2, 1, 1, 2, 4, 8, ...: the i-th term (from 1)
/// is 2^(k-1) when i = 2^k - 1, else the term at i - 2^(k-1) + 1 for 2^(k-1) <= i < 2^k - 1.
fn luby() -> impl Iterator<Item = u64> {
    (1u64..).map(|mut i| {
        loop {
            let k = 64 - i.leading_zeros();
            if i == (1 << k) - 1 {
                return 1 << (k - 1);
            }
            i -= (1 << (k - 1)) - 1;
        }
    })
}

/// One branch and cut within `limit`, with the edges in the graph's own order (`order` 0)
/// or shuffled by the seed `order`.
pub(crate) fn attempt(g: &Graph, s: u32, upper: u64, limit: ProofLimit, order: u64) -> Proof {
    let mut ends = Vec::new();
    for v in 0..g.len() as u32 {
        for (_, w) in g.neighbours(v) {
            if v < w {
                ends.push((v, w));
            }
        }
    }
    if order > 0 {
        ends.shuffle(&mut Pcg64::seed_from_u64(order));
    }
    let mut at = vec![Vec::new(); g.len()];
    for (e, &(v, w)) in (0u32..).zip(&ends) {
        at[v as usize].push(e);
        at[w as usize].push(e);
    }
    // The variables' handles, in the order every LP of the proof declares them
    // (`Model::solve_fresh`): the edges, then the escape.
    let mut handles = Problem::new(OptimizationDirection::Minimize);
    let x: Vec<Variable> = ends
        .iter()
        .map(|_| handles.add_var(1.0, (0.0, 2.0)))
        .collect();
    let escape_cost = 4 * g.len() as i128 + 16;
    let escape = handles.add_var(escape_cost as f64, (0.0, ESCAPE_MAX));
    let mut model = Model {
        g,
        ends,
        at,
        x,
        escape,
        escape_cost,
        rows: Vec::new(),
        cut_ids: HashMap::new(),
    };
    let mut rows = Vec::new();
    for v in 0..g.len() {
        rows.push(model.push_row(Row {
            edges: model.at[v].clone(),
            sense: Sense::AtLeast,
            rhs: 2,
            cut: false,
        }));
    }
    // The cuts around every 2 x 2 square of cells: the small cycles a relaxation without
    // them falls into first, so stating them at once saves many rounds of separation.
    for set in squares(g) {
        let edges = model.boundary(&set);
        if edges.is_empty() {
            // The square is the whole polygon: δ(V) is empty and no cut applies.
            continue;
        }
        rows.push(model.cut_row(edges));
    }
    let mut proof = Proof {
        lower_bound: 0,
        tour: None,
        lps: 1,
    };
    let Some(solution) = model.solve_fresh(&rows) else {
        return proof;
    };
    let mut best = upper;
    // Depth-first, so that the open nodes stay few; each entry is a node to process and the
    // exact bound its parent proved (a lower bound for it too).
    let mut open: Vec<(Node, u64)> = vec![(Node { solution, rows }, 0)];
    // The least bound of nodes given up on (budget spent, or the solver failed).
    let mut abandoned = u64::MAX;
    while let Some((node, inherited)) = open.pop() {
        if inherited >= best {
            continue;
        }
        if proof.lps >= limit.max_lps {
            abandoned = abandoned.min(inherited);
            continue;
        }
        let Some(node) = model.cut(node, inherited, best, &mut proof.lps, limit) else {
            abandoned = abandoned.min(inherited);
            continue;
        };
        let bound = model.exact_bound(&node).max(inherited);
        if bound >= best {
            continue;
        }
        if let Some(multiplicity) = model.rounded_tour(&node) {
            let length: u64 = multiplicity.iter().map(|&m| u64::from(m)).sum();
            // Polished only when it comes near: the local search costs more than the rounding.
            if length < best + best / 20 {
                let tour =
                    super::heuristic::improve_walk(g, s, &model.euler_tour(&multiplicity, s));
                if (tour.len() as u64) < best {
                    best = tour.len() as u64;
                    proof.tour = Some(tour);
                    if bound >= best {
                        continue;
                    }
                }
            }
        }
        match model.branch(&node) {
            Branch::Tour(length, multiplicity) => {
                if length < best {
                    best = length;
                    proof.tour = Some(model.euler_tour(&multiplicity, s));
                }
            }
            Branch::Split(rows) => {
                // The second child is processed first: `branch` lists the likelier one last.
                for row in rows {
                    let id = model.rows.len() as u32;
                    model.rows.push(row);
                    proof.lps += 1;
                    let mut rows = node.rows.clone();
                    rows.push(id);
                    match model.solve_child(&node.solution, id, &rows) {
                        Some(solution) => open.push((Node { solution, rows }, bound)),
                        None => abandoned = abandoned.min(bound),
                    }
                }
            }
            Branch::Stuck => abandoned = abandoned.min(bound),
        }
    }
    proof.lower_bound = best.min(abandoned);
    proof
}

/// What to do at a node whose LP has no violated cut.
enum Branch {
    /// The LP is integral and a tour: its length and how often it uses each edge.
    Tour(u64, Vec<u8>),
    /// Two rows, one per child, that together exclude no tour of this node.
    Split([Row; 2]),
    /// Integral but only with the escape variable: nothing to branch on (not expected, as
    /// the escape variable costs more than any tour).
    Stuck,
}

/// The cells of every 2 x 2 square of `g`, each as its four indices.
fn squares(g: &Graph) -> Vec<[u32; 4]> {
    let mut found = Vec::new();
    for v in 0..g.len() as u32 {
        let [_, east, south, _] = g.adj[v as usize];
        if east == NONE || south == NONE {
            continue;
        }
        let corner = g.adj[east as usize][2];
        if corner != NONE {
            found.push([v, east, south, corner]);
        }
    }
    found
}

impl Model<'_> {
    /// Keeps `row` and returns its id.
    fn push_row(&mut self, row: Row) -> u32 {
        self.rows.push(row);
        self.rows.len() as u32 - 1
    }

    /// The id of the subtour cut x(`edges`) >= 2, kept once however often it is found.
    fn cut_row(&mut self, edges: Vec<u32>) -> u32 {
        if let Some(&id) = self.cut_ids.get(&edges) {
            return id;
        }
        let id = self.push_row(Row {
            edges: edges.clone(),
            sense: Sense::AtLeast,
            rhs: 2,
            cut: true,
        });
        self.cut_ids.insert(edges, id);
        id
    }

    /// Whether the LP solution `x` satisfies row `id` with room to spare: a cut that may
    /// leave the LP, since without it the solution stays optimal (an LP's optimum does not
    /// move when a constraint it does not touch is removed).
    fn slack(&self, id: u32, x: &[f64]) -> bool {
        let row = &self.rows[id as usize];
        let activity: f64 = row.edges.iter().map(|&e| x[e as usize]).sum();
        row.cut && activity > row.rhs as f64 + SLACK
    }

    /// The edges with exactly one end in `set`.
    fn boundary(&self, set: &[u32]) -> Vec<u32> {
        let mut edges: Vec<u32> = set
            .iter()
            .flat_map(|&v| self.at[v as usize].iter().copied())
            .filter(|&e| {
                let (a, b) = self.ends[e as usize];
                set.contains(&a) != set.contains(&b)
            })
            .collect();
        edges.sort_unstable();
        edges.dedup();
        edges
    }

    /// Solves the LP of the rows `rows` from scratch.
    fn solve_fresh(&self, rows: &[u32]) -> Option<Solution> {
        let mut problem = Problem::new(OptimizationDirection::Minimize);
        for _ in &self.x {
            problem.add_var(1.0, (0.0, 2.0));
        }
        problem.add_var(self.escape_cost as f64, (0.0, ESCAPE_MAX));
        for &id in rows {
            let row = &self.rows[id as usize];
            let op = match row.sense {
                Sense::AtLeast => ComparisonOp::Ge,
                Sense::AtMost => ComparisonOp::Le,
            };
            problem.add_constraint(self.expr(row), op, row.rhs as f64);
        }
        problem.solve().ok()?.into_solution().ok()
    }

    /// The LP of a child of the node whose LP `parent` solved: the parent's rows and the
    /// branching row `id` (`rows`). The one row is added to the parent's solution and the
    /// solver goes on from the parent's basis (dual simplex): proofs at 1 000 cells took half
    /// the time they took with every child solved from scratch, which is the fallback.
    fn solve_child(&self, parent: &Solution, id: u32, rows: &[u32]) -> Option<Solution> {
        let row = &self.rows[id as usize];
        let op = match row.sense {
            Sense::AtLeast => ComparisonOp::Ge,
            Sense::AtMost => ComparisonOp::Le,
        };
        let warm = parent
            .clone()
            .add_constraint(self.expr(row), op, row.rhs as f64)
            .ok()
            .and_then(|(outcome, _)| outcome.into_solution().ok());
        warm.or_else(|| self.solve_fresh(rows))
    }

    fn expr(&self, row: &Row) -> Vec<(Variable, f64)> {
        let escape = match row.sense {
            Sense::AtLeast => 1.0,
            Sense::AtMost => -1.0,
        };
        row.edges
            .iter()
            .map(|&e| (self.x[e as usize], 1.0))
            .chain([(self.escape, escape)])
            .collect()
    }

    fn values(&self, solution: &Solution) -> Vec<f64> {
        self.x.iter().map(|&v| solution.var_value(v)).collect()
    }

    /// Adds violated subtour cuts and re-solves until there are none; `None` when the budget
    /// runs out or the solver fails. Each round's cuts go in together and the LP is solved
    /// from scratch: microlp's warm `Solution::add_constraint` re-solve was measured ten times
    /// slower per cut on these LPs (0.3 s against 0.03 s at 200 cells).
    ///
    /// A node whose exact bound reaches `prune_at` (the best tour's length) is returned as
    /// soon as it does, with cuts perhaps still violated: it is pruned whatever they would add.
    /// That also spares the exact separation, the costly part of a round at 1 000 cells,
    /// on most of the nodes that are pruned.
    fn cut(
        &mut self,
        mut node: Node,
        inherited: u64,
        prune_at: u64,
        lps: &mut u64,
        limit: ProofLimit,
    ) -> Option<Node> {
        loop {
            if self.exact_bound(&node).max(inherited) >= prune_at {
                return Some(node);
            }
            let x = self.values(&node.solution);
            let mut cuts = self.component_cuts(&x);
            if cuts.is_empty() {
                cuts = self.min_cuts(&x);
            }
            if cuts.is_empty() {
                return Some(node);
            }
            if *lps >= limit.max_lps {
                return None;
            }
            *lps += 1;
            // The cuts the LP no longer leans on leave it, so that LPs late in a long proof
            // stay about as small as early ones (they carried hundreds of rows without this).
            node.rows.retain(|&id| !self.slack(id, &x));
            for edges in cuts {
                let id = self.cut_row(edges);
                if !node.rows.contains(&id) {
                    node.rows.push(id);
                }
            }
            node.solution = self.solve_fresh(&node.rows)?;
        }
    }

    /// Subtour cuts the LP solution `x` violates: the components of the edges with x_e above
    /// each of a few thresholds, whose boundary carries less than 2. They find every cut an
    /// integral `x` violates (at the first threshold, as a disconnection), not every cut of a
    /// fractional one: [`Model::min_cuts`] does.
    fn component_cuts(&self, x: &[f64]) -> Vec<Vec<u32>> {
        let n = self.g.len();
        let mut found: Vec<Vec<u32>> = Vec::new();
        for threshold in [VIOLATED, 0.5, 1.0 - VIOLATED, 1.5] {
            let component = self.components(|e| x[e as usize] > threshold);
            let count = component
                .iter()
                .copied()
                .max()
                .map_or(0, |m| m as usize + 1);
            if count <= 1 {
                continue;
            }
            let mut crossing = vec![0.0f64; count];
            let mut boundary: Vec<Vec<u32>> = vec![Vec::new(); count];
            for (e, &(v, w)) in self.ends.iter().enumerate() {
                let (a, b) = (component[v as usize], component[w as usize]);
                if a != b {
                    crossing[a as usize] += x[e];
                    crossing[b as usize] += x[e];
                    boundary[a as usize].push(e as u32);
                    boundary[b as usize].push(e as u32);
                }
            }
            // With two components both sides have the same boundary: one cut does.
            let take = if count == 2 { 1 } else { count };
            for c in 0..take {
                if crossing[c] < 2.0 - VIOLATED && !boundary[c].is_empty() {
                    let cut = std::mem::take(&mut boundary[c]);
                    if !found.contains(&cut) {
                        found.push(cut);
                    }
                }
            }
            if found.len() >= n.max(8) {
                break;
            }
        }
        found
    }

    /// Exact separation, when the components found no cut: for every group t of the shrunk
    /// graph ([`Model::shrink`]), a maximum flow from cell 0's group to t with capacities x_e,
    /// stopped once it reaches 2; a flow below 2 leaves a violated cut (the groups reachable
    /// from 0 in the residual graph). The components miss cuts that mix edges above and below
    /// their thresholds: a bridge used once, say, beside a cycle used once (a 16-cell polygon
    /// whose relaxation stayed at 24 against an OPT of 26 through 10 000 LPs without this).
    /// The flow needs only a few augmenting paths per group, and the shrinking leaves few
    /// groups where the LP is close to a tour.
    fn min_cuts(&self, x: &[f64]) -> Vec<Vec<u32>> {
        let mut found: Vec<Vec<u32>> = Vec::new();
        let group = self.shrink(x, &mut found);
        let groups = group.iter().copied().max().map_or(0, |m| m as usize + 1);
        // The shrunk graph: one edge per pair of groups that edges join, carrying their sum.
        let mut joined: Vec<(u32, u32, f64)> = self
            .ends
            .iter()
            .zip(x)
            .filter_map(|(&(a, b), &v)| {
                let (ga, gb) = (group[a as usize], group[b as usize]);
                (ga != gb).then(|| (ga.min(gb), ga.max(gb), v.max(0.0)))
            })
            .collect();
        joined.sort_by_key(|&(a, b, _)| (a, b));
        let mut ends: Vec<(u32, u32)> = Vec::new();
        let mut capacity: Vec<f64> = Vec::new();
        for (a, b, v) in joined {
            if ends.last() == Some(&(a, b)) {
                *capacity.last_mut().expect("an edge per end pair") += v;
            } else {
                ends.push((a, b));
                capacity.push(v);
            }
        }
        let mut at = vec![Vec::new(); groups];
        for (e, &(a, b)) in ends.iter().enumerate() {
            at[a as usize].push(e as u32);
            at[b as usize].push(e as u32);
        }
        let source = group[0];
        // Residual capacity of arc 2e (from the first end to the second) and 2e + 1 (back).
        let full: Vec<f64> = capacity.iter().flat_map(|&v| [v; 2]).collect();
        let mut residual = full.clone();
        // The arcs an augmentation changed, restored before the next group's flow: a flow
        // touches a few paths, and resetting every arc for each group cost a third of a
        // proof's time at 1 000 cells.
        let mut touched: Vec<u32> = Vec::new();
        let mut reached = vec![NONE; groups];
        let mut queue = Vec::with_capacity(groups);
        // The group an arc leaves: arc 2e leaves the first end of edge e.
        let tail = |arc: u32| {
            let (a, b) = ends[(arc / 2) as usize];
            if arc & 1 == 0 { a } else { b }
        };
        for t in (0..groups as u32).filter(|&t| t != source) {
            for arc in touched.drain(..) {
                residual[arc as usize] = full[arc as usize];
            }
            let mut flow = 0.0;
            let mut cut_found = false;
            while flow < 2.0 - VIOLATED {
                // Breadth-first search for an augmenting path; `reached[w]` is the arc into w.
                reached.fill(NONE);
                reached[source as usize] = u32::MAX - 1;
                queue.clear();
                queue.push(source);
                let mut head = 0;
                while head < queue.len() && reached[t as usize] == NONE {
                    let v = queue[head];
                    head += 1;
                    for &e in &at[v as usize] {
                        let (a, b) = ends[e as usize];
                        let (arc, w) = if a == v { (2 * e, b) } else { (2 * e + 1, a) };
                        if reached[w as usize] == NONE && residual[arc as usize] > 1e-9 {
                            reached[w as usize] = arc;
                            queue.push(w);
                        }
                    }
                }
                if reached[t as usize] == NONE {
                    // No path: the reached groups are a side of a cut of capacity `flow`.
                    let cut = self.crossing(|v| reached[group[v as usize] as usize] != NONE);
                    if !cut.is_empty() && !found.contains(&cut) {
                        found.push(cut);
                    }
                    cut_found = true;
                    break;
                }
                // The bottleneck along the path, then the push.
                let mut push = 2.0 - flow;
                let mut w = t;
                while w != source {
                    let arc = reached[w as usize];
                    push = push.min(residual[arc as usize]);
                    w = tail(arc);
                }
                let mut w = t;
                while w != source {
                    let arc = reached[w as usize];
                    residual[arc as usize] -= push;
                    residual[(arc ^ 1) as usize] += push;
                    touched.extend([arc, arc ^ 1]);
                    w = tail(arc);
                }
                flow += push;
            }
            if cut_found && found.len() >= 8 {
                break;
            }
        }
        found
    }

    /// Groups of cells that the separation may treat as one, numbered from 0: some least cut
    /// of `x` keeps each group on one side (Padberg and Rinaldi's shrinking, for cuts of at
    /// least 2). If the edges between groups U and V carry at least half of what leaves U,
    /// then for a cut S with U inside and V outside, S without U is crossed no more than S
    /// (what U sends out of S was at least what it sends into S), and when U's side holds V
    /// instead, adding U does the same; so only S = U itself is lost, and a group whose
    /// boundary carries less than 2 is put into `found` as a cut before it is merged.
    fn shrink(&self, x: &[f64], found: &mut Vec<Vec<u32>>) -> Vec<u32> {
        let n = self.g.len();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        fn find(parent: &mut [u32], mut v: u32) -> u32 {
            while parent[v as usize] != v {
                parent[v as usize] = parent[parent[v as usize] as usize];
                v = parent[v as usize];
            }
            v
        }
        let mut boundary = vec![0.0f64; n];
        let mut merged = vec![false; n];
        loop {
            let root: Vec<u32> = (0..n as u32).map(|v| find(&mut parent, v)).collect();
            boundary.fill(0.0);
            for (e, &(a, b)) in self.ends.iter().enumerate() {
                let (ra, rb) = (root[a as usize], root[b as usize]);
                if ra != rb {
                    boundary[ra as usize] += x[e];
                    boundary[rb as usize] += x[e];
                }
            }
            for r in 0..n as u32 {
                if root[r as usize] == r
                    && boundary[r as usize] < 2.0 - VIOLATED
                    && boundary[r as usize] > 0.0
                    && found.len() < 8
                {
                    let cut = self.crossing(|v| root[v as usize] == r);
                    if !found.contains(&cut) {
                        found.push(cut);
                    }
                }
            }
            // One merge per group a pass: a merged group's boundary is stale until the next.
            merged.fill(false);
            let mut any = false;
            for (e, &(a, b)) in self.ends.iter().enumerate() {
                let (ra, rb) = (root[a as usize], root[b as usize]);
                if ra == rb || merged[ra as usize] || merged[rb as usize] {
                    continue;
                }
                let half = 2.0 * x[e] + 1e-9;
                if half >= boundary[ra as usize] || half >= boundary[rb as usize] {
                    parent[ra as usize] = rb;
                    merged[ra as usize] = true;
                    merged[rb as usize] = true;
                    any = true;
                }
            }
            if !any {
                break;
            }
        }
        // Number the groups 0, 1, ... in the order of their first cell.
        let mut number = vec![NONE; n];
        let mut next = 0;
        (0..n as u32)
            .map(|v| {
                let r = find(&mut parent, v) as usize;
                if number[r] == NONE {
                    number[r] = next;
                    next += 1;
                }
                number[r]
            })
            .collect()
    }

    /// The component of each cell in the graph of the edges `keep` admits, numbered from 0.
    fn components(&self, keep: impl Fn(u32) -> bool) -> Vec<u32> {
        let n = self.g.len();
        let mut component = vec![NONE; n];
        let mut next = 0;
        let mut stack = Vec::new();
        for root in 0..n {
            if component[root] != NONE {
                continue;
            }
            component[root] = next;
            stack.push(root as u32);
            while let Some(v) = stack.pop() {
                for &e in &self.at[v as usize] {
                    if !keep(e) {
                        continue;
                    }
                    let (a, b) = self.ends[e as usize];
                    let w = if a == v { b } else { a };
                    if component[w as usize] == NONE {
                        component[w as usize] = next;
                        stack.push(w);
                    }
                }
            }
            next += 1;
        }
        component
    }

    /// The node's lower bound, proved in exact arithmetic from its (rounded) duals by weak
    /// duality, and rounded up to even; 0 when the solver gave no duals.
    fn exact_bound(&self, node: &Node) -> u64 {
        let Some(duals) = node.solution.duals() else {
            return 0;
        };
        // y_i >= 0 on >= rows, <= 0 on <= rows (in a minimisation), in units of 1/DENOMINATOR.
        let mut total: i128 = 0;
        let mut reduced = vec![DENOMINATOR; self.x.len()];
        let mut escape_reduced = self.escape_cost * DENOMINATOR;
        for (&id, &y) in node.rows.iter().zip(duals) {
            let row = &self.rows[id as usize];
            let mut y = (y * DENOMINATOR as f64).round();
            if !y.is_finite() {
                return 0;
            }
            y = match row.sense {
                Sense::AtLeast => y.max(0.0),
                Sense::AtMost => y.min(0.0),
            };
            let y = y as i128;
            total += y * i128::from(row.rhs);
            for &e in &row.edges {
                reduced[e as usize] -= y;
            }
            escape_reduced -= y.abs();
        }
        // Each x_e lies in [0, 2] and the escape in [0, ESCAPE_MAX]: a negative reduced cost
        // is paid at the upper bound.
        total += reduced.iter().map(|&d| 2 * d.min(0)).sum::<i128>();
        total += ESCAPE_MAX as i128 * escape_reduced.min(0);
        if total <= 0 {
            return 0;
        }
        // Every tour has even length: the bound proves the next even integer at or above it.
        let whole = (total + DENOMINATOR - 1) / DENOMINATOR;
        (whole as u64).div_ceil(2) * 2
    }

    /// How the node continues once no cut is violated.
    ///
    /// First on parity: a tour's degree at every cell is even, so a cell whose LP degree lies
    /// strictly between two even numbers 2k < d < 2k + 2 splits into degree at most 2k or at
    /// least 2k + 2 (the one nearest 2k + 1 first: it is where the relaxation cheats most). This
    /// raises the bound where branching on single edges would not: the relaxation has many
    /// optima, and fixing one edge just moves to another. Then on a fractional edge.
    fn branch(&self, node: &Node) -> Branch {
        let x = self.values(&node.solution);
        let mut odd: Option<(usize, f64, f64)> = None;
        for v in 0..self.g.len() {
            let degree: f64 = self.at[v].iter().map(|&e| x[e as usize]).sum();
            let off_even = (degree - 2.0 * (degree / 2.0).round()).abs();
            if off_even > INTEGRAL && odd.is_none_or(|(_, _, o)| off_even > o + 1e-9) {
                odd = Some((v, degree, off_even));
            }
        }
        if let Some((v, degree, _)) = odd {
            let low = 2 * (degree / 2.0).floor() as i64;
            let edges = self.at[v].clone();
            let down = Row {
                edges: edges.clone(),
                sense: Sense::AtMost,
                rhs: low,
                cut: false,
            };
            let up = Row {
                edges,
                sense: Sense::AtLeast,
                rhs: low + 2,
                cut: false,
            };
            return Branch::Split(if degree - (low as f64) < 1.0 {
                [up, down]
            } else {
                [down, up]
            });
        }
        // The most fractional edge first; ties to the lowest index, for determinism.
        let mut pick: Option<(usize, f64)> = None;
        for (e, &v) in x.iter().enumerate() {
            let frac = (v - v.round()).abs();
            if frac > INTEGRAL && pick.is_none_or(|(_, f)| frac > f + 1e-9) {
                pick = Some((e, frac));
            }
        }
        if let Some((e, _)) = pick {
            let v = x[e];
            let (down, up) = (v.floor() as i64, v.ceil() as i64);
            let down = Row {
                edges: vec![e as u32],
                sense: Sense::AtMost,
                rhs: down,
                cut: false,
            };
            let up = Row {
                edges: vec![e as u32],
                sense: Sense::AtLeast,
                rhs: up,
                cut: false,
            };
            // The nearer side is likelier to hold a good tour: explore it first (last pushed).
            return Branch::Split(if v - v.floor() < 0.5 {
                [up, down]
            } else {
                [down, up]
            });
        }
        if node.solution.var_value(self.escape) > INTEGRAL {
            return Branch::Stuck;
        }
        // Integral with even degrees, and connected since no cut is violated (an integral
        // cut below 2 is a disconnection, which the separation finds at its first threshold).
        let multiplicity: Vec<u8> = x.iter().map(|&v| v.round() as u8).collect();
        let length = multiplicity.iter().map(|&m| u64::from(m)).sum();
        Branch::Tour(length, multiplicity)
    }

    /// A tour near the node's LP solution, as how often it uses each edge: each x_e rounded,
    /// the components joined and the odd cells paired along shortest paths, then edges used
    /// twice dropped where the rest stays connected. The branch and cut meets tours only at
    /// integral nodes, which are rare where the relaxation is far from a tour (a rooms map:
    /// 860 against a bound of 776 through 5 000 LPs); this reads one off every node.
    /// `None` if the LP leans on the escape variable.
    fn rounded_tour(&self, node: &Node) -> Option<Vec<u8>> {
        if node.solution.var_value(self.escape) > INTEGRAL {
            return None;
        }
        let n = self.g.len();
        let x = self.values(&node.solution);
        let mut m: Vec<u8> = x.iter().map(|&v| v.round().clamp(0.0, 2.0) as u8).collect();
        let mut bfs = Bfs::new(n);
        // Joins: while the used edges leave several components, a shortest path from the
        // component of cell 0 to the nearest cell outside it, its edges used twice.
        loop {
            let component = self.components(|e| m[e as usize] > 0);
            let home = component[0];
            if component.iter().all(|&c| c == home) {
                break;
            }
            let inside = (0..n as u32).filter(|&v| component[v as usize] == home);
            let (reached, _) =
                bfs.search_from(self.g, inside, u32::MAX, |w| component[w as usize] != home)?;
            for (v, w) in self.path_edges(&bfs, reached) {
                m[self.edge(v, w) as usize] = 2;
            }
        }
        // Parity: each odd cell, in order, paired with the nearest other odd cell; along the
        // path an edge used twice is used once, any other once more (both flip the parity of
        // its ends and keep the walk connected).
        let odd = |m: &[u8], v: u32| {
            self.at[v as usize]
                .iter()
                .map(|&e| u32::from(m[e as usize]))
                .sum::<u32>()
                % 2
                == 1
        };
        for v in 0..n as u32 {
            if !odd(&m, v) {
                continue;
            }
            let (reached, _) = bfs.search(self.g, v, u32::MAX, |w| w != v && odd(&m, w))?;
            for (a, b) in self.path_edges(&bfs, reached) {
                let e = self.edge(a, b) as usize;
                m[e] = if m[e] == 2 { 1 } else { m[e] + 1 };
            }
        }
        // Edges used twice whose two copies can go: every parity stays, and the walk stays
        // connected unless the edge was a bridge of the used edges (then its ends fall apart).
        for e in 0..m.len() {
            if m[e] != 2 {
                continue;
            }
            m[e] = 0;
            let component = self.components(|f| m[f as usize] > 0);
            let (a, b) = self.ends[e];
            if component[a as usize] != component[b as usize] {
                m[e] = 2;
            }
        }
        Some(m)
    }

    /// The consecutive cells of the path `bfs` found to `to`, as pairs.
    fn path_edges<'b>(&self, bfs: &'b Bfs, to: u32) -> impl Iterator<Item = (u32, u32)> + 'b {
        bfs.path_back(to).zip(bfs.path_back(to).skip(1))
    }

    /// The edge joining neighbouring cells `v` and `w`.
    fn edge(&self, v: u32, w: u32) -> u32 {
        *self.at[v as usize]
            .iter()
            .find(|&&e| {
                let (a, b) = self.ends[e as usize];
                (if a == v { b } else { a }) == w
            })
            .expect("BFS paths join neighbours")
    }

    /// The edges with one end on the side `inside` accepts and the other not, in order.
    fn crossing(&self, inside: impl Fn(u32) -> bool) -> Vec<u32> {
        (0..self.ends.len() as u32)
            .filter(|&e| {
                let (a, b) = self.ends[e as usize];
                inside(a) != inside(b)
            })
            .collect()
    }

    /// An Euler circuit from `s` of the multigraph with `multiplicity[e]` copies of each edge
    /// (connected, every degree even), as moves (Hierholzer's algorithm, iterative).
    fn euler_tour(&self, multiplicity: &[u8], s: u32) -> Vec<Dir> {
        let mut left: Vec<u8> = multiplicity.to_vec();
        let mut next = vec![0usize; self.g.len()];
        let mut stack = vec![s];
        let mut circuit = Vec::new();
        while let Some(&v) = stack.last() {
            let edges = &self.at[v as usize];
            let i = &mut next[v as usize];
            while *i < edges.len() && left[edges[*i] as usize] == 0 {
                *i += 1;
            }
            if let Some(&e) = edges.get(*i) {
                left[e as usize] -= 1;
                let (a, b) = self.ends[e as usize];
                stack.push(if a == v { b } else { a });
            } else {
                circuit.push(v);
                stack.pop();
            }
        }
        circuit.reverse();
        circuit
            .windows(2)
            .map(|w| {
                Dir::between(self.g.cells[w[0] as usize], self.g.cells[w[1] as usize])
                    .expect("an edge joins neighbours")
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_restart_budgets_follow_luby() {
        let first: Vec<u64> = super::luby().take(15).collect();
        assert_eq!(first, [1, 1, 2, 1, 1, 2, 4, 1, 1, 2, 1, 1, 2, 4, 8]);
    }
}
