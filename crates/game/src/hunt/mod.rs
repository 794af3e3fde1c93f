//! The hunt: the polygon on which a given strategy does worst.
//!
//! Against a deterministic strategy the adaptive adversary and the worst fixed polygon are the
//! same thing, so the worst case of *one* strategy is a search over polygons, each scored as
//! the server scores a `grid/map@1` game: the strategy's steps over OPT, exact. A polygon
//! whose OPT is not proven (a large one) is never a result: only certified ratios count.
//!
//! The robot starts where the thesis' theorems and `grid/random@1` have it: on the polygon's
//! lowest, leftmost cell, its back to the south and west walls.
//!
//! The search is local: a run starts from the worst of a few random polygons of the family
//! (the generator of `grid/random@1`), changes one cell at a time (a cell added next to the
//! polygon, or a cell taken away), keeps a change that does not lower the ratio (and a worse
//! one now and then, to leave a local maximum), and starts afresh when it stops improving. At the end the
//! best polygon is shrunk, as a property-based tester shrinks a failing case: cells are taken
//! away, in a fixed order, while the ratio stays at least the best. [`Method::Random`]
//! samples fresh polygons only, for comparison at the same budget.
//!
//! Everything is determined by the [`HuntSpec`] (its seed and its budget in games): the same
//! spec finds the same polygon.

mod exact;

pub use exact::{BoxHunt, BoxReport, MAX_BOX_CELLS};

use crate::adversary::map::{GridMap, MapAdversary};
use crate::grid::generate::{default_start, keeps_simple, random_simple_polygon};
use crate::grid::{Cell, GridGame, GridStatus, Polygon};
use crate::offline;
use crate::ratio::Ratio;
use crate::strategy::{self, play_grid};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// Which polygons the hunt looks at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// Simple polygons: connected, no holes (every blocked cell reaches the outside).
    Simple,
    /// Polygons with holes: connected, any blocked cells inside.
    Holes,
}

/// How the hunt proposes polygons.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Local search from random polygons, with restarts (the default).
    Local,
    /// Fresh random polygons only: the baseline the local search is measured against.
    Random,
}

/// What to hunt for: the strategy, the polygons, the budget, the seed.
#[derive(Clone, Debug)]
pub struct HuntSpec {
    /// A bundled grid strategy (`dfs`, `smartdfs`, `cellexplore`, `greedy`, `random`).
    pub strategy: String,
    /// Simple polygons or polygons with holes.
    pub family: Family,
    /// The most cells a polygon may have (at least 2).
    pub max_cells: usize,
    /// A box the polygon must fit in, as (rows, columns), if any.
    pub bounding_box: Option<(u32, u32)>,
    /// How many polygons are scored (each is one game of the strategy).
    pub games: u64,
    /// The seed of every random choice.
    pub seed: u64,
    /// Local search or random sampling.
    pub method: Method,
}

/// A polygon scored: the strategy's steps, OPT, their ratio.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scored {
    /// The polygon.
    pub polygon: Polygon,
    /// The robot's start.
    pub start: Cell,
    /// The strategy's moves to explore it and return.
    pub steps: u64,
    /// The shortest tour from the start through every cell and back, proven.
    pub opt: u64,
    /// `steps / opt`, exact.
    pub ratio: Ratio,
}

impl Scored {
    /// The polygon as `grid/map@1` takes it in `rows`: `#` blocked, `.` free, `S` the start.
    pub fn rows(&self) -> Vec<String> {
        self.polygon.drawing(self.start).rows
    }

    /// Whether `self` is worse for the strategy than `other`: a higher ratio, or the same
    /// ratio on fewer cells.
    pub fn beats(&self, other: &Scored) -> bool {
        (&self.ratio, std::cmp::Reverse(self.polygon.len()))
            > (&other.ratio, std::cmp::Reverse(other.polygon.len()))
    }
}

/// Why a hunt cannot run.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum HuntError {
    /// No bundled grid strategy has this name.
    #[error("there is no grid strategy {0:?}; the strategies are {strategies}", strategies = strategy::GRID_STRATEGIES.join(", "))]
    UnknownStrategy(String),
    /// The polygons asked for cannot exist.
    #[error("{0}")]
    Impossible(String),
    /// The player could not play a polygon: the reason, and the polygon's rows.
    #[error("the strategy could not play the polygon {rows:?}: {reason}")]
    Player {
        /// Why (the player's own words).
        reason: String,
        /// The polygon, as `grid/map@1` rows.
        rows: Vec<String>,
    },
}

/// Who plays the hunt's games: the strategy whose worst polygon is hunted. The bundled
/// strategies play in process ([`Bundled`]); the command line adds programs and servers.
pub trait Player: Send {
    /// The strategy's steps to explore `polygon` from `start` and return there: `Ok(None)`
    /// when it did not finish (it stopped, or ran past a step cap), `Err` with the reason
    /// when it cannot play on (a program that crashed, a server that is gone): the hunt then
    /// stops and says so, naming the polygon.
    fn steps(&mut self, polygon: &Polygon, start: Cell) -> Result<Option<u64>, String>;
}

/// A bundled grid strategy as the hunt's player, seeded with `seed` where it draws.
#[derive(Clone, Debug)]
pub struct Bundled {
    name: String,
    seed: u64,
}

impl Bundled {
    /// The bundled strategy `name`, or why there is none.
    pub fn new(name: &str, seed: u64) -> Result<Bundled, HuntError> {
        match strategy::grid_strategy(name, seed) {
            Some(_) => Ok(Bundled {
                name: name.to_string(),
                seed,
            }),
            None => Err(HuntError::UnknownStrategy(name.to_string())),
        }
    }
}

impl Player for Bundled {
    fn steps(&mut self, polygon: &Polygon, start: Cell) -> Result<Option<u64>, String> {
        // The game `grid/map@1` plays on these rows, built from the polygon directly.
        let (map, at) = GridMap::from_polygon(polygon, start);
        let Ok(adversary) = MapAdversary::new(map, at) else {
            return Ok(None);
        };
        // A step cap only against a strategy that loops: the bundled ones finish within a
        // few times C steps, and `random` within its walk budget and a greedy finish.
        let limit = 64 * polygon.len() as u64 + strategy::RANDOM_WALK_BUDGET;
        let mut game = GridGame::new(adversary, limit);
        let mut strategy =
            strategy::grid_strategy(&self.name, self.seed).expect("checked in Bundled::new");
        let finished = play_grid(&mut game, strategy.as_mut()) == GridStatus::Finished;
        Ok(finished.then(|| game.state().steps))
    }
}

/// Scores `polygon` from `start` against the bundled `strategy_name` (seeded with `seed`
/// where the strategy draws): `None` if OPT is not proven, or the strategy did not finish
/// (it stopped, made an illegal move, or ran past its step limit).
pub fn score(polygon: &Polygon, start: Cell, strategy_name: &str, seed: u64) -> Option<Scored> {
    let mut player = Bundled::new(strategy_name, seed).ok()?;
    score_with(&mut player, polygon, start).ok().flatten()
}

/// Scores `polygon` from `start` against `player`: `Ok(None)` if OPT is not proven or the
/// player did not finish, `Err` if the player cannot play on.
pub fn score_with(
    player: &mut dyn Player,
    polygon: &Polygon,
    start: Cell,
) -> Result<Option<Scored>, String> {
    let Some(steps) = player.steps(polygon, start)? else {
        return Ok(None);
    };
    let Ok(certificate) = offline::certify_opt(polygon, start) else {
        return Ok(None);
    };
    if !certificate.exact || certificate.length == 0 {
        return Ok(None);
    }
    Ok(Some(Scored {
        polygon: polygon.clone(),
        start,
        steps,
        opt: certificate.length,
        ratio: Ratio::of_counts(steps, certificate.length),
    }))
}

/// A hunt in progress: call [`Hunt::run`] with a budget, or [`Hunt::step`] one game at a time.
pub struct Hunt {
    spec: HuntSpec,
    player: Box<dyn Player>,
    rng: Pcg64,
    games: u64,
    best: Option<Scored>,
    current: Option<Scored>,
    /// The polygon scored last, if the last game scored one.
    last: Option<Scored>,
    /// Games since `current` last improved: a run that stalls is started afresh.
    stalled: u64,
    /// Fresh polygons still to be drawn before the run's local changes begin.
    seeding: u32,
}

impl std::fmt::Debug for Hunt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hunt")
            .field("spec", &self.spec)
            .field("games", &self.games)
            .field("best", &self.best)
            .finish_non_exhaustive()
    }
}

/// Games without improvement after which the local search starts from a fresh polygon.
const RESTART_AFTER: u64 = 200;

/// How many fresh polygons a run of the local search draws before it changes the worst.
const SEEDS_PER_RUN: u32 = 20;

/// How many proposals one game may try before it counts as played without a polygon.
const PROPOSALS_PER_GAME: usize = 20;

impl Hunt {
    /// A hunt for `spec` against its bundled strategy, or why it cannot run.
    pub fn new(spec: HuntSpec) -> Result<Hunt, HuntError> {
        let player = Bundled::new(&spec.strategy, spec.seed)?;
        Hunt::with_player(spec, Box::new(player))
    }

    /// A hunt for `spec` whose games `player` plays (`spec.strategy` is then only its name).
    pub fn with_player(spec: HuntSpec, player: Box<dyn Player>) -> Result<Hunt, HuntError> {
        if spec.max_cells < 2 {
            return Err(HuntError::Impossible(
                "a polygon to hunt on needs at least 2 cells".into(),
            ));
        }
        if let Some((rows, cols)) = spec.bounding_box
            && (rows as usize) * (cols as usize) < 2
        {
            return Err(HuntError::Impossible(format!(
                "a {rows} x {cols} box holds no polygon of 2 cells"
            )));
        }
        Ok(Hunt {
            rng: Pcg64::seed_from_u64(spec.seed),
            spec,
            player,
            games: 0,
            best: None,
            current: None,
            last: None,
            stalled: 0,
            seeding: 0,
        })
    }

    /// The games played so far.
    pub fn games(&self) -> u64 {
        self.games
    }

    /// The worst polygon so far, if any scored.
    pub fn best(&self) -> Option<&Scored> {
        self.best.as_ref()
    }

    /// The polygon the last game scored (`None` when it scored none: OPT not proven, or no
    /// change fitted the family).
    pub fn last(&self) -> Option<&Scored> {
        self.last.as_ref()
    }

    /// Whether the budget of games is spent.
    pub fn done(&self) -> bool {
        self.games >= self.spec.games
    }

    /// Scores one more polygon (one game of the strategy); an error when the player cannot
    /// play on.
    pub fn step(&mut self) -> Result<(), HuntError> {
        self.games += 1;
        self.last = None;
        // Proposals that leave the family or the limits, or whose OPT is not proven, are not
        // games: a few are tried in their place, boundedly, so a hunt in a box too tight for
        // its moves still ends.
        let mut scored = None;
        for _ in 0..PROPOSALS_PER_GAME {
            scored = self.propose()?;
            if scored.is_some() {
                break;
            }
        }
        let Some(scored) = scored else {
            self.stalled += 1;
            return Ok(());
        };
        // A change that does not lower the ratio is kept; a worse one now and then, so that a
        // run can leave a local maximum.
        let keep = match &self.current {
            None => true,
            Some(current) => {
                scored.ratio >= current.ratio || (self.seeding == 0 && self.rng.random_bool(0.05))
            }
        };
        if self.best.as_ref().is_none_or(|b| scored.beats(b)) {
            self.best = Some(scored.clone());
            self.stalled = 0;
        } else {
            self.stalled += 1;
        }
        self.last = Some(scored.clone());
        if keep {
            self.current = Some(scored);
        }
        Ok(())
    }

    /// One polygon proposed and scored: a fresh one (random sampling, the first game, or a
    /// run that has stalled), else one change to the current polygon.
    fn propose(&mut self) -> Result<Option<Scored>, HuntError> {
        if self.current.is_none() || self.stalled >= RESTART_AFTER {
            // A run starts from the worst of a few fresh polygons.
            self.stalled = 0;
            self.current = None;
            self.seeding = SEEDS_PER_RUN;
        }
        let polygon = if self.spec.method == Method::Random || self.seeding > 0 {
            self.seeding = self.seeding.saturating_sub(1);
            self.fresh()
        } else {
            let current = self.current.as_ref().expect("a current polygon");
            self.neighbour(&current.polygon.clone())
        };
        let Some(polygon) = polygon else {
            return Ok(None);
        };
        play(self.player.as_mut(), &polygon)
    }

    /// Scores polygons until the budget of games is spent or `keep_going` says stop (it is
    /// asked before every game), then shrinks the worst one found. Returns it (if any polygon
    /// scored) and the games played, or why the player could not play on.
    pub fn run(
        mut self,
        mut keep_going: impl FnMut(&Hunt) -> bool,
    ) -> Result<(Option<Scored>, u64), HuntError> {
        while !self.done() && keep_going(&self) {
            self.step()?;
        }
        let worst = match self.best.take() {
            Some(best) => Some(shrink_with(best, &self.spec, self.player.as_mut())?),
            None => None,
        };
        Ok((worst, self.games))
    }

    /// A fresh random polygon of the family within the spec's limits.
    fn fresh(&mut self) -> Option<Polygon> {
        let cells = self.rng.random_range(2..=self.spec.max_cells);
        // A quarter of the fresh polygons are rectangles: the generator's blobs seldom are,
        // and wide corridors are where strategies that follow a wall lose (the thesis' 3 x m
        // corridors for SmartDFS).
        let mut polygon = if self.rng.random_bool(0.25) {
            let width = self.rng.random_range(1..=cells.min(64));
            let height = (cells / width).clamp(1, 64);
            Polygon::new(
                (0..width as i32).flat_map(|x| (0..height as i32).map(move |y| Cell::new(x, y))),
            )
        } else {
            random_simple_polygon(cells, self.rng.random())
        };
        if polygon.len() < 2 {
            return None;
        }
        if let Some(b) = self.spec.bounding_box {
            polygon = clip_to_box(&polygon, b)?;
        }
        if self.spec.family == Family::Holes {
            // Punch a few holes: interior cells taken away where the rest stays connected.
            for _ in 0..self.rng.random_range(0..=polygon.len() / 8) {
                let cells = polygon.sorted_cells();
                let c = cells[self.rng.random_range(0..cells.len())];
                let without = Polygon::new(polygon.cells().filter(|&x| x != c));
                if without.len() >= 2 && without.is_connected() {
                    polygon = without;
                }
            }
        }
        Some(polygon)
    }

    /// One change to `polygon` that keeps it in the family and the limits: a cell added next
    /// to it, or a cell taken away.
    fn neighbour(&mut self, polygon: &Polygon) -> Option<Polygon> {
        let cells = polygon.sorted_cells();
        match self.rng.random_range(0..2) {
            0 if polygon.len() < self.spec.max_cells => {
                let bounds = polygon.bounds()?;
                let mut outside: Vec<Cell> = cells
                    .iter()
                    .flat_map(|c| c.neighbours())
                    .filter(|n| !polygon.contains(*n) && self.fits(bounds, *n))
                    .collect();
                outside.sort_by_key(|c| (c.y, c.x));
                outside.dedup();
                if outside.is_empty() {
                    return None;
                }
                let c = outside[self.rng.random_range(0..outside.len())];
                if self.spec.family == Family::Simple && !keeps_simple(|x| polygon.contains(*x), c)
                {
                    return None;
                }
                Some(Polygon::new(polygon.cells().chain([c])))
            }
            _ => {
                let c = cells[self.rng.random_range(0..cells.len())];
                if polygon.len() <= 2 {
                    return None;
                }
                let cut = Polygon::new(polygon.cells().filter(|&x| x != c));
                self.in_family(&cut).then_some(cut)
            }
        }
    }

    /// Whether adding `c` to a polygon with bounds `(lo, hi)` keeps it inside the spec's box.
    fn fits(&self, (lo, hi): (Cell, Cell), c: Cell) -> bool {
        let Some((rows, cols)) = self.spec.bounding_box else {
            return true;
        };
        let height = hi.y.max(c.y) - lo.y.min(c.y) + 1;
        let width = hi.x.max(c.x) - lo.x.min(c.x) + 1;
        height as u32 <= rows && width as u32 <= cols
    }

    fn in_family(&self, p: &Polygon) -> bool {
        p.is_connected() && (self.spec.family == Family::Holes || p.is_simple())
    }
}

/// The part of `p` inside the box at its lowest, leftmost corner that holds the start's
/// component, if it has 2 cells or more (a simple polygon stays simple: what is cut away is
/// outside).
fn clip_to_box(p: &Polygon, (rows, cols): (u32, u32)) -> Option<Polygon> {
    let (lo, _) = p.bounds()?;
    let inside = Polygon::new(
        p.cells()
            .filter(|c| ((c.y - lo.y) as u32) < rows && ((c.x - lo.x) as u32) < cols),
    );
    // The corner box may miss the polygon altogether (a narrow box, a polygon whose lowest
    // cells lie east of its leftmost ones).
    if inside.len() < 2 {
        return None;
    }
    let start = default_start(&inside);
    let reach = inside.bfs(start);
    let component = Polygon::new(inside.cells().filter(|c| reach.contains_key(c)));
    (component.len() >= 2 && component.is_simple()).then_some(component)
}

/// Scores `polygon` from its default start against `player`, the player's error named with
/// the polygon.
fn play(player: &mut dyn Player, polygon: &Polygon) -> Result<Option<Scored>, HuntError> {
    score_with(player, polygon, default_start(polygon)).map_err(|reason| HuntError::Player {
        reason,
        rows: polygon.drawing(default_start(polygon)).rows,
    })
}

/// The smallest polygon found from `best` by taking cells away, in a fixed order, while the
/// ratio stays at least `best`'s: the same worst case, as few cells as it takes. Against the
/// spec's bundled strategy.
pub fn shrink(best: Scored, spec: &HuntSpec) -> Result<Scored, HuntError> {
    let mut player = Bundled::new(&spec.strategy, spec.seed)?;
    shrink_with(best, spec, &mut player)
}

/// [`shrink`] against `player`.
pub fn shrink_with(
    best: Scored,
    spec: &HuntSpec,
    player: &mut dyn Player,
) -> Result<Scored, HuntError> {
    let mut best = best;
    loop {
        let mut smaller = None;
        for c in best.polygon.sorted_cells() {
            if best.polygon.len() <= 2 {
                break;
            }
            let cut = Polygon::new(best.polygon.cells().filter(|&x| x != c));
            let in_family = cut.is_connected() && (spec.family == Family::Holes || cut.is_simple());
            if !in_family {
                continue;
            }
            if let Some(s) = play(player, &cut)?
                && s.ratio >= best.ratio
            {
                smaller = Some(s);
                break;
            }
        }
        match smaller {
            Some(s) => best = s,
            None => return Ok(best),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::sinuosity_cw;
    use crate::strategy::CellExplore;

    fn spec(strategy: &str, family: Family, max_cells: usize, games: u64, seed: u64) -> HuntSpec {
        HuntSpec {
            strategy: strategy.into(),
            family,
            max_cells,
            bounding_box: None,
            games,
            seed,
            method: Method::Local,
        }
    }

    /// Hunts with `spec`, checking every polygon scored with `check` (which names the
    /// polygon when it fails), and returns the worst one, shrunk.
    fn hunt(spec: HuntSpec, check: impl Fn(&Scored)) -> Scored {
        let family = spec.family;
        let max = spec.max_cells;
        Hunt::new(spec)
            .unwrap()
            .run(|h| {
                if let Some(s) = h.last() {
                    assert!(s.polygon.len() <= max && s.polygon.is_connected());
                    assert!(family == Family::Holes || s.polygon.is_simple());
                    check(s);
                }
                true
            })
            .unwrap()
            .0
            .expect("some polygon scored")
    }

    #[test]
    fn the_same_spec_finds_the_same_polygon() {
        let a = hunt(spec("smartdfs", Family::Simple, 20, 300, 7), |_| {});
        let b = hunt(spec("smartdfs", Family::Simple, 20, 300, 7), |_| {});
        assert_eq!(a, b);
    }

    /// DFS walks 2C - 2 on every polygon; on one with a tour of about C steps that is nearly
    /// twice OPT. The hunt must find such a polygon among those of at most 30 cells.
    #[test]
    fn against_dfs_a_simple_polygon_of_at_most_30_cells_reaches_1_8() {
        let worst = hunt(spec("dfs", Family::Simple, 30, 3000, 1), |s| {
            let c = s.polygon.len() as u64;
            assert_eq!(s.steps, 2 * c - 2, "DFS on {:?}", s.rows());
        });
        assert!(
            worst.ratio >= Ratio::of_counts(9, 5),
            "the worst found for DFS is {} on {:?}",
            worst.ratio,
            worst.rows()
        );
        assert!(worst.polygon.len() <= 30);
    }

    /// SmartDFS is 4/3-competitive (Theorem 2.12) and the thesis' corridors of width 3
    /// (Figure 2.18) bring it to 4/3 OPT - 2: the hunt must get there within 40 cells, and no
    /// polygon it scores may pass 4/3.
    #[test]
    fn against_smartdfs_the_hunt_reaches_the_corridor_bound_and_never_passes_4_3() {
        let worst = hunt(spec("smartdfs", Family::Simple, 40, 4000, 3), |s| {
            assert!(
                3 * s.steps <= 4 * s.opt,
                "Theorem 2.12 fails: SmartDFS {} steps, OPT {} on {:?}",
                s.steps,
                s.opt,
                s.rows()
            );
        });
        assert!(
            3 * worst.steps + 6 >= 4 * worst.opt,
            "the worst found for SmartDFS is {} steps against OPT {} on {:?}: below 4/3 OPT - 2",
            worst.steps,
            worst.opt,
            worst.rows()
        );
    }

    /// On polygons with holes CellExplore stays within Theorem 2.18:
    /// C + E/2 + W_cw + 3H - 2.
    #[test]
    fn against_cellexplore_on_polygons_with_holes_no_polygon_passes_theorem_2_18() {
        let worst = hunt(spec("cellexplore", Family::Holes, 40, 1500, 5), |s| {
            let p = &s.polygon;
            let heading = CellExplore::start_heading(s.start, |c| p.contains(c));
            let bound = p.len() as u64
                + p.boundary_edges() as u64 / 2
                + sinuosity_cw(p, s.start, heading)
                + 3 * p.holes() as u64
                - 2;
            assert!(
                s.steps <= bound,
                "Theorem 2.18 fails: CellExplore {} steps > {bound} on {:?}",
                s.steps,
                s.rows()
            );
        });
        assert!(worst.ratio > Ratio::of_counts(1, 1));
    }

    #[test]
    fn shrinking_keeps_the_ratio_and_takes_cells_away() {
        let spec = spec("dfs", Family::Simple, 30, 1, 0);
        // A 2 x 6 rectangle with a tail of 4: DFS 2C - 2 = 30, OPT 12 + 8 = 20.
        let mut cells: Vec<Cell> = (0..6)
            .flat_map(|x| [Cell::new(x, 0), Cell::new(x, 1)])
            .collect();
        cells.extend((1..=4).map(|y| Cell::new(5, 1 + y)));
        let p = Polygon::new(cells);
        let scored = score(&p, default_start(&p), "dfs", 0).unwrap();
        assert_eq!((scored.steps, scored.opt), (30, 20));
        let small = shrink(scored.clone(), &spec).unwrap();
        assert!(small.ratio >= scored.ratio);
        assert!(
            small.polygon.len() < p.len(),
            "the tail goes: {:?}",
            small.rows()
        );
        assert!(small.polygon.is_simple());
    }

    /// Found by schemathesis through `POST /v1/hunts`: a box so narrow that the fresh
    /// polygon's corner holds none of it panicked. Every narrow box runs to its budget.
    #[test]
    fn hunts_in_narrow_boxes_end_without_a_panic() {
        for bounding_box in [(1, 2), (2, 1), (1, 5), (5, 1), (1, 64), (64, 1), (2, 2)] {
            let spec = HuntSpec {
                bounding_box: Some(bounding_box),
                ..spec("dfs", Family::Simple, 30, 60, 1)
            };
            let (found, games) = Hunt::new(spec).unwrap().run(|_| true).unwrap();
            assert_eq!(games, 60);
            if let Some(found) = found {
                let (lo, hi) = found.polygon.bounds().unwrap();
                assert!(
                    (hi.y - lo.y + 1) as u32 <= bounding_box.0,
                    "{:?}",
                    found.rows()
                );
                assert!(
                    (hi.x - lo.x + 1) as u32 <= bounding_box.1,
                    "{:?}",
                    found.rows()
                );
            }
        }
    }

    #[test]
    fn a_strategy_that_is_not_bundled_is_refused_with_the_names() {
        let e = Hunt::new(spec("nosuch", Family::Simple, 30, 10, 0)).unwrap_err();
        assert!(e.to_string().contains("smartdfs"), "{e}");
        let e = Hunt::new(spec("dfs", Family::Simple, 1, 10, 0)).unwrap_err();
        assert!(e.to_string().contains("2 cells"), "{e}");
    }
}
