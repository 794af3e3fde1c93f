//! The exact hunt in a small box: the worst polygon of an R x W box for a deterministic
//! strategy, proven worst.
//!
//! A deterministic strategy's moves depend only on what it has seen, so the polygons of a box
//! form a tree: the strategy is replayed, and every time it sees a cell of the box that nothing
//! has decided yet, the tree branches on that cell (free or blocked). A leaf is a game the
//! strategy has finished; its polygon is the free cells it saw, and every polygon of the box
//! (with its start on the lowest, leftmost cell, as the hunt has it) is exactly one leaf, so
//! the tree is brute force with the strategy's shared prefixes played once per branch.
//!
//! The bound is OPT's: a leaf's ratio is at most its steps over OPT's lower bound
//! ([`LowerBounds`], linear time), so the exact OPT (a search) is computed only for a leaf
//! that could beat the worst found so far. Inside the tree, a branch with more free cells than
//! the hunt allows is cut. Nothing is assumed about the strategy: a leaf it fails to finish is
//! counted, not scored.

use super::{Family, HuntError, Scored, score};
use crate::grid::{Cell, GridAdversary, GridGame, GridStatus, Polygon, RobotState};
use crate::offline::LowerBounds;
use crate::strategy::{self, GridStrategy};

/// The exact hunt: the worst polygon of a box for one bundled strategy.
#[derive(Clone, Debug)]
pub struct BoxHunt {
    strategy: String,
    family: Family,
    rows: u32,
    cols: u32,
    max_cells: usize,
    seed: u64,
}

/// What an exact hunt went through and found.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BoxReport {
    /// The worst polygon: the highest ratio, then the fewest cells, then the first rows in
    /// lexicographic order (so that the result does not depend on the order of the search).
    pub worst: Option<Scored>,
    /// Nodes of the tree: replays of the strategy up to a cell not decided yet, or to its end.
    pub nodes: u64,
    /// Polygons of the family in the box (leaves of the tree, each polygon once).
    pub polygons: u64,
    /// Leaves whose exact OPT was computed (the others were bounded away).
    pub opt_searches: u64,
    /// Polygons whose OPT the search could not prove: none is expected in boxes this small;
    /// if there are any, the result is the worst over the others and is not exact.
    pub unproven: u64,
    /// Games the strategy did not finish (it stopped, made an illegal move or ran past its
    /// step cap): they are not scored.
    pub unfinished: u64,
    /// Whether the whole tree was searched (`false` when the caller stopped it).
    pub complete: bool,
}

impl BoxReport {
    /// Whether `worst` is the proven worst polygon of the box: the whole tree was searched and
    /// every OPT that mattered was proven.
    pub fn exact(&self) -> bool {
        self.complete && self.unproven == 0
    }

    /// `other` merged into `self`: counts added, the worse polygon kept.
    pub fn merge(&mut self, other: BoxReport) {
        self.nodes += other.nodes;
        self.polygons += other.polygons;
        self.opt_searches += other.opt_searches;
        self.unproven += other.unproven;
        self.unfinished += other.unfinished;
        self.complete &= other.complete;
        if let Some(w) = other.worst
            && self.worst.as_ref().is_none_or(|b| outranks(&w, b))
        {
            self.worst = Some(w);
        }
    }
}

/// The total order of [`BoxReport::worst`]: `a` before `b`.
fn outranks(a: &Scored, b: &Scored) -> bool {
    a.beats(b) || (a.ratio == b.ratio && a.polygon.len() == b.polygon.len() && a.rows() < b.rows())
}

/// The largest box the exact hunt takes, in cells: the tree grows about as fast as the number
/// of polygons in the box, 1.9 million in 5 x 5 and some billions in 7 x 7.
pub const MAX_BOX_CELLS: u32 = 49;

/// How many nodes pass between two calls of the progress callback.
const NODES_PER_CALL: u64 = 4096;

impl BoxHunt {
    /// An exact hunt against the bundled `strategy` (seeded with `seed` where it draws) over
    /// the polygons of the family with at most `max_cells` cells in a `rows` x `cols` box.
    pub fn new(
        strategy: &str,
        family: Family,
        (rows, cols): (u32, u32),
        max_cells: usize,
        seed: u64,
    ) -> Result<BoxHunt, HuntError> {
        if strategy::grid_strategy(strategy, seed).is_none() {
            return Err(HuntError::UnknownStrategy(strategy.to_string()));
        }
        if rows == 0 || cols == 0 || rows * cols < 2 {
            return Err(HuntError::Impossible(format!(
                "a {rows} x {cols} box holds no polygon of 2 cells"
            )));
        }
        if rows * cols > MAX_BOX_CELLS {
            return Err(HuntError::Impossible(format!(
                "the exact hunt takes boxes of at most {MAX_BOX_CELLS} cells (7 x 7), not \
                 {rows} x {cols}: its tree holds every polygon of the box; the local search \
                 takes larger ones"
            )));
        }
        if max_cells < 2 {
            return Err(HuntError::Impossible(
                "a polygon to hunt on needs at least 2 cells".into(),
            ));
        }
        Ok(BoxHunt {
            strategy: strategy.to_string(),
            family,
            rows,
            cols,
            max_cells,
            seed,
        })
    }

    /// The columns the start can be in: the tree of each is searched on its own
    /// ([`BoxHunt::search_start`]), so they can be shared among threads.
    pub fn starts(&self) -> std::ops::Range<u32> {
        0..self.cols
    }

    /// Searches every start column in turn. `keep_going` is asked every few thousand nodes,
    /// with the report so far; when it says stop, the report is not complete.
    pub fn search(&self, mut keep_going: impl FnMut(&BoxReport) -> bool) -> BoxReport {
        let mut report = BoxReport {
            complete: true,
            ..BoxReport::default()
        };
        for x0 in self.starts() {
            let done = report.clone();
            let part = self.search_start(x0, report.worst.clone(), |p| {
                let mut so_far = done.clone();
                so_far.merge(p.clone());
                keep_going(&so_far)
            });
            report.merge(part);
            if !report.complete {
                break;
            }
        }
        report
    }

    /// Searches the polygons whose start (their lowest, leftmost cell) is in column `x0` of
    /// the bottom row, beginning with `incumbent` as the worst known (it only prunes, and is
    /// the report's worst if nothing here outranks it).
    pub fn search_start(
        &self,
        x0: u32,
        incumbent: Option<Scored>,
        mut keep_going: impl FnMut(&BoxReport) -> bool,
    ) -> BoxReport {
        let mut search = Search {
            hunt: self,
            x0: x0 as i32,
            report: BoxReport {
                worst: incumbent,
                complete: true,
                ..BoxReport::default()
            },
            keep_going: &mut keep_going,
        };
        let mut decisions = Vec::with_capacity((self.rows * self.cols) as usize);
        search.explore(&mut decisions);
        search.report
    }
}

/// One start column's tree being searched.
struct Search<'a, F> {
    hunt: &'a BoxHunt,
    x0: i32,
    report: BoxReport,
    keep_going: &'a mut F,
}

/// How a replay ended.
enum Replay {
    /// The strategy saw a cell the decisions do not cover.
    Undecided,
    /// A branch with more free cells than the hunt allows.
    TooLarge,
    /// The strategy finished: the polygon and its steps.
    Finished(Polygon, u64),
    /// The strategy did not finish.
    Unfinished,
}

impl<F: FnMut(&BoxReport) -> bool> Search<'_, F> {
    /// Explores the subtree below `decisions` (free or blocked for the cells in the order the
    /// strategy sees them), depth first, blocked first.
    fn explore(&mut self, decisions: &mut Vec<bool>) {
        if !self.report.complete {
            return;
        }
        self.report.nodes += 1;
        if self.report.nodes.is_multiple_of(NODES_PER_CALL) && !(self.keep_going)(&self.report) {
            self.report.complete = false;
            return;
        }
        match self.replay(decisions) {
            Replay::Undecided => {
                for free in [false, true] {
                    decisions.push(free);
                    self.explore(decisions);
                    decisions.pop();
                }
            }
            Replay::TooLarge => {}
            Replay::Unfinished => self.report.unfinished += 1,
            Replay::Finished(polygon, steps) => self.leaf(polygon, steps),
        }
    }

    /// Plays the strategy against `decisions` from the start.
    fn replay(&self, decisions: &[bool]) -> Replay {
        let hunt = self.hunt;
        let free = 1 + decisions.iter().filter(|&&d| d).count();
        if free > hunt.max_cells {
            return Replay::TooLarge;
        }
        let adversary = Scripted {
            decisions,
            asked: 0,
            west: -self.x0,
            east: hunt.cols as i32 - 1 - self.x0,
            north: hunt.rows as i32 - 1,
            undecided: false,
        };
        // The cap of the hunt's own games (`score`), so that a leaf here is a game there.
        let limit = 64 * (hunt.rows * hunt.cols) as u64 + strategy::RANDOM_WALK_BUDGET;
        let mut game = GridGame::new(adversary, limit);
        let mut player: Box<dyn GridStrategy + Send> =
            strategy::grid_strategy(&hunt.strategy, hunt.seed).expect("checked in BoxHunt::new");
        while game.status() == GridStatus::Running && !game.adversary().undecided {
            let state = game.state();
            let Some(dir) = player.next_move(state.position, &state.known) else {
                break;
            };
            if game.step(dir).is_err() {
                break;
            }
            game.clear_revealed();
        }
        if game.adversary().undecided {
            return Replay::Undecided;
        }
        match game.status() {
            GridStatus::Finished => Replay::Finished(game.polygon(), game.state().steps),
            _ => Replay::Unfinished,
        }
    }

    /// A finished game: scored if it is a polygon of the family counted here and could
    /// outrank the worst so far.
    fn leaf(&mut self, polygon: Polygon, steps: u64) {
        // Each polygon once: the one whose bounding box starts at the box's west wall (the
        // others are its translates, counted in another start column), and of the family (a
        // lone start cell is no polygon to hunt on: its tour is empty).
        let touches_west = polygon.cells().any(|c| c.x == -self.x0);
        if polygon.len() < 2
            || !touches_west
            || (self.hunt.family == Family::Simple && !polygon.is_simple())
        {
            return;
        }
        self.report.polygons += 1;
        if let Some(worst) = &self.report.worst {
            // steps / OPT <= steps / lower bound, against the worst's steps / OPT, crosswise.
            let bound = LowerBounds::of(&polygon).best();
            let most = u128::from(steps) * u128::from(worst.opt);
            let needed = u128::from(bound) * u128::from(worst.steps);
            if most < needed || (most == needed && polygon.len() > worst.polygon.len()) {
                return;
            }
        }
        self.report.opt_searches += 1;
        let Some(scored) = score(&polygon, Cell::ORIGIN, &self.hunt.strategy, self.hunt.seed)
        else {
            self.report.unproven += 1;
            return;
        };
        assert_eq!(
            scored.steps,
            steps,
            "the strategy took {} steps on {:?} as a map and {steps} in the exact hunt's tree: \
             a strategy that is not deterministic, or a bug in the hunt",
            scored.steps,
            scored.rows()
        );
        if self
            .report
            .worst
            .as_ref()
            .is_none_or(|w| outranks(&scored, w))
        {
            self.report.worst = Some(scored);
        }
    }
}

/// The adversary of one replay: the cells of the box in the order the strategy sees them take
/// the scripted answers; past the script it marks the replay undecided. The robot stands on
/// `[0, 0]`, the box spans `west..=east` and `0..=north`, and the bottom row west of the start
/// is blocked (the start is the lowest, leftmost cell).
#[derive(Debug)]
struct Scripted<'a> {
    decisions: &'a [bool],
    asked: usize,
    west: i32,
    east: i32,
    north: i32,
    undecided: bool,
}

impl GridAdversary for Scripted<'_> {
    fn is_free(&mut self, cell: Cell, _: &RobotState) -> bool {
        if cell == Cell::ORIGIN {
            return true;
        }
        let inside = (self.west..=self.east).contains(&cell.x)
            && (0..=self.north).contains(&cell.y)
            && !(cell.y == 0 && cell.x < 0);
        if !inside {
            return false;
        }
        match self.decisions.get(self.asked) {
            Some(&free) => {
                self.asked += 1;
                free
            }
            None => {
                self.undecided = true;
                false
            }
        }
    }

    fn bound(&self) -> crate::Bound {
        crate::Bound::certified("1", "the exact hunt's replay forces nothing")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::generate::default_start;
    use crate::strategy::GRID_STRATEGIES;

    /// The worst polygon of the box by brute force: every subset of its cells that is a
    /// polygon of the family touching the south and west walls, scored as the hunt scores it.
    fn brute_force(strategy: &str, family: Family, (rows, cols): (u32, u32)) -> Option<Scored> {
        let cells: Vec<Cell> = (0..rows as i32)
            .flat_map(|y| (0..cols as i32).map(move |x| Cell::new(x, y)))
            .collect();
        let mut worst: Option<Scored> = None;
        for mask in 1u64..(1 << cells.len()) {
            let p = Polygon::new(
                cells
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| mask >> i & 1 == 1)
                    .map(|(_, &c)| c),
            );
            let touches = p.cells().any(|c| c.x == 0) && p.cells().any(|c| c.y == 0);
            let in_family =
                p.is_connected() && (family == Family::Holes || p.is_simple()) && p.len() >= 2;
            if !touches || !in_family {
                continue;
            }
            let s = score(&p, default_start(&p), strategy, 0).expect("OPT proven on tiny boxes");
            if worst.as_ref().is_none_or(|w| outranks(&s, w)) {
                worst = Some(s);
            }
        }
        worst
    }

    fn exact(strategy: &str, family: Family, b: (u32, u32)) -> BoxReport {
        BoxHunt::new(strategy, family, b, 64, 0)
            .unwrap()
            .search(|_| true)
    }

    /// The tree finds what brute force finds, for every bundled strategy, in both families,
    /// in every box of at most 12 cells (the 4 x 3 and 3 x 4 boxes have holes to take).
    #[test]
    fn the_exact_hunt_finds_the_brute_force_worst_in_tiny_boxes() {
        for &strategy in GRID_STRATEGIES {
            for family in [Family::Simple, Family::Holes] {
                for b in [(1, 5), (2, 2), (2, 4), (3, 3), (3, 4), (4, 3), (2, 6)] {
                    let report = exact(strategy, family, b);
                    assert!(report.exact(), "{strategy} {b:?}: {report:?}");
                    let (Some(tree), Some(brute)) =
                        (&report.worst, brute_force(strategy, family, b))
                    else {
                        panic!("{strategy} {family:?} {b:?}: no polygon");
                    };
                    assert_eq!(
                        (&tree.ratio, tree.polygon.len(), tree.rows()),
                        (&brute.ratio, brute.polygon.len(), brute.rows()),
                        "{strategy} {family:?} in {b:?}"
                    );
                }
            }
        }
    }

    /// Every polygon once: the tree's leaves of the family are the brute-force count.
    #[test]
    fn the_tree_has_one_leaf_per_polygon_of_the_box() {
        // Connected subsets of the 3 x 3 grid touching its south and west walls: those with
        // no hole (all but the ring of 8) and, with holes, the ring too.
        let simple = exact("dfs", Family::Simple, (3, 3));
        let holes = exact("dfs", Family::Holes, (3, 3));
        assert_eq!(holes.polygons, simple.polygons + 1);
        let cells: Vec<Cell> = (0..3)
            .flat_map(|y| (0..3).map(move |x| Cell::new(x, y)))
            .collect();
        let count = (1u32..512)
            .filter(|mask| {
                let p = Polygon::new((0..9).filter(|i| mask >> i & 1 == 1).map(|i| cells[i]));
                p.len() >= 2
                    && p.is_connected()
                    && p.cells().any(|c| c.x == 0)
                    && p.cells().any(|c| c.y == 0)
            })
            .count() as u64;
        assert_eq!(holes.polygons, count);
    }

    /// DFS walks 2C - 2 on every polygon, so its worst polygons are those with the shortest
    /// tours for their size: in 5 x 5, within the 4/3 SmartDFS allows and the 2 DFS reaches
    /// in the limit. SmartDFS's worst in 4 x 4 stays within Theorem 2.12's 4/3.
    #[test]
    fn the_worst_of_a_4_by_4_box_obeys_the_theorems() {
        let dfs = exact("dfs", Family::Simple, (4, 4));
        let worst = dfs.worst.unwrap();
        assert_eq!(worst.steps, 2 * worst.polygon.len() as u64 - 2);
        let smart = exact("smartdfs", Family::Simple, (4, 4));
        assert!(smart.exact());
        let worst = smart.worst.unwrap();
        assert!(3 * worst.steps <= 4 * worst.opt, "{:?}", worst.rows());
    }

    #[test]
    fn a_box_too_large_or_too_small_is_refused_with_the_limit() {
        let e = BoxHunt::new("dfs", Family::Simple, (8, 8), 64, 0).unwrap_err();
        assert!(e.to_string().contains("at most 49 cells"), "{e}");
        let e = BoxHunt::new("dfs", Family::Simple, (1, 1), 64, 0).unwrap_err();
        assert!(e.to_string().contains("2 cells"), "{e}");
        let e = BoxHunt::new("nosuch", Family::Simple, (3, 3), 64, 0).unwrap_err();
        assert!(e.to_string().contains("smartdfs"), "{e}");
    }

    /// A stopped search says so and is not exact.
    #[test]
    fn a_stopped_search_is_not_complete() {
        let hunt = BoxHunt::new("dfs", Family::Simple, (4, 4), 64, 0).unwrap();
        let report = hunt.search(|r| r.nodes < 5000);
        assert!(!report.complete && !report.exact());
    }
}
