//! The scored result of a grid game, with its certificate.

use super::{Cell, Decision, GridAdversary, GridGame, GridStatus, moves_to_string};
use crate::Bound;
use crate::offline;
use crate::ratio::Ratio;
use serde::{Deserialize, Serialize};

/// The result of an ended grid game (protocol `Result`, grid form).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct GridResult {
    /// `finished` or `truncated`.
    pub status: GridStatus,
    /// The robot's moves.
    pub steps: u64,
    /// `steps / opt.length`, exact; `null` for a truncated game, which has no score.
    #[schema(required)]
    pub ratio: Option<Ratio>,
    /// The offline optimum's certificate.
    pub opt: OptCertificate,
    /// What the adversary forces at this game's parameters.
    pub bound: Bound,
    /// The final polygon.
    pub polygon: PolygonSummary,
    /// Max over cells of (steps until first visited) / (distance from the start); `null`
    /// when no cell but the start was visited.
    #[schema(required)]
    pub search_ratio: Option<Ratio>,
    /// The adversary's reasons, in order.
    pub decisions: Vec<Decision>,
}

/// An upper and a lower bound on OPT, the shortest closed tour of the polygon from the start.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct OptCertificate {
    /// The length of `witness`, an upper bound on OPT.
    pub length: u64,
    /// A proven lower bound on OPT.
    pub lower_bound: u64,
    /// Whether the two meet, so that `length` is OPT and the ratio is exact. A server
    /// answers `false` when OPT was not proven by the time the game ended; the proof may go
    /// on, and the stored result is then replaced by the exact one (shorter `witness`, higher
    /// `lower_bound`, the ratio recomputed).
    pub exact: bool,
    /// A closed walk from the start over every cell, checked by the server.
    #[schema(pattern = "^[NESW]*$")]
    pub witness: String,
}

/// The final polygon: statistics and a drawing.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct PolygonSummary {
    /// C, the number of free cells.
    pub cells: u64,
    /// E, the number of boundary edges between a free and a blocked cell.
    pub edges: u64,
    /// H, the number of holes (obstacles inside the polygon).
    pub holes: u64,
    /// The cell drawn by the first character of the last row.
    pub origin: Cell,
    /// From the top row down: `#` blocked, `.` free, `S` the start.
    pub rows: Vec<String>,
}

impl GridResult {
    /// This result with OPT's certificate replaced by `cert`, a better one for the same
    /// polygon and start (a proof that came later): the ratio is recomputed from it. `cert`
    /// must be at least as good (its tour no longer, its bound no lower), so that a result
    /// only ever gains precision.
    pub fn with_opt(mut self, cert: &offline::Certificate) -> GridResult {
        debug_assert!(
            cert.length <= self.opt.length && cert.lower_bound >= self.opt.lower_bound,
            "a certificate worse than the one it replaces"
        );
        self.ratio = self.ratio.map(|_| match cert.length {
            0 => Ratio::of_counts(1, 1),
            opt => Ratio::of_counts(self.steps, opt),
        });
        self.opt = OptCertificate {
            length: cert.length,
            lower_bound: cert.lower_bound,
            exact: cert.exact,
            witness: moves_to_string(&cert.witness),
        };
        self
    }
}

/// Scores an ended game: certifies OPT for the final polygon and computes the ratios.
/// Returns `None` while the game is running.
pub fn grid_result<A: GridAdversary>(game: &GridGame<A>) -> Option<GridResult> {
    grid_result_with(game, None)
}

/// [`grid_result`] with the certificate of [`GridGame::final_polygon_in_advance`] computed
/// beforehand (`offline::certify_opt` of that polygon from the start), so that scoring a finished
/// map game does not search for a tour. It is used only for a finished game, whose final
/// polygon is that one; a truncated game, or `None`, is certified here.
pub fn grid_result_with<A: GridAdversary>(
    game: &GridGame<A>,
    certified_in_advance: Option<&offline::Certificate>,
) -> Option<GridResult> {
    if game.status() == GridStatus::Running {
        return None;
    }
    let polygon = game.polygon();
    let state = game.state();
    let in_advance = certified_in_advance.filter(|_| game.status() == GridStatus::Finished);
    debug_assert!(
        in_advance.is_none() || game.final_polygon_in_advance().as_ref() == Some(&polygon),
        "a certificate in advance for a game whose final polygon is another"
    );
    // The revealed free cells are connected through the visited ones and contain the start, so
    // certification cannot fail; if it ever did, that is a bug to surface, not a score to show.
    let certified_here;
    let cert = match in_advance {
        Some(cert) => cert,
        None => {
            certified_here = offline::certify_opt(&polygon, Cell::ORIGIN)
                .unwrap_or_else(|e| panic!("certifying the final polygon failed: {e}"));
            &certified_here
        }
    };
    // A one-cell polygon has OPT 0 and is explored by standing still: ratio 1, not 0/0.
    let ratio = (game.status() == GridStatus::Finished).then(|| match cert.length {
        0 => Ratio::of_counts(1, 1),
        opt => Ratio::of_counts(state.steps, opt),
    });
    let drawing = polygon.drawing(Cell::ORIGIN);
    Some(GridResult {
        status: game.status(),
        steps: state.steps,
        ratio,
        opt: OptCertificate {
            length: cert.length,
            lower_bound: cert.lower_bound,
            exact: cert.exact,
            witness: moves_to_string(&cert.witness),
        },
        bound: game.bound(),
        polygon: PolygonSummary {
            cells: polygon.len() as u64,
            edges: polygon.boundary_edges() as u64,
            holes: polygon.holes() as u64,
            origin: drawing.origin,
            rows: drawing.rows,
        },
        search_ratio: offline::search_ratio(&polygon, Cell::ORIGIN, &state.path),
        decisions: game.decisions().to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{CellSet, Dir, GridAdversary, RobotState};

    /// A fixed polygon drawn as rows from the top down, `S` the start (a map without the
    /// registry's checks, so that the engine is tested on its own).
    #[derive(Debug)]
    struct Rows(CellSet);

    impl GridAdversary for Rows {
        fn is_free(&mut self, cell: Cell, _: &RobotState) -> bool {
            self.0.contains(&cell)
        }

        fn bound(&self) -> Bound {
            Bound::certified("1", "a fixed polygon")
        }
    }

    fn rows_adversary(rows: &[&str]) -> Rows {
        let (sx, sy) = rows
            .iter()
            .enumerate()
            .find_map(|(y, r)| r.find('S').map(|x| (x as i32, y as i32)))
            .expect("one S");
        let mut free = CellSet::default();
        for (y, r) in rows.iter().enumerate() {
            for (x, c) in r.chars().enumerate() {
                if c != '#' {
                    // Rows go down, y goes north.
                    free.insert(Cell::new(x as i32 - sx, sy - y as i32));
                }
            }
        }
        Rows(free)
    }

    fn game(rows: &[&str]) -> GridGame<Rows> {
        GridGame::new(rows_adversary(rows), 1000)
    }

    #[test]
    fn a_one_cell_map_ends_at_once_with_ratio_one() {
        let g = game(&["S"]);
        assert_eq!(g.status(), GridStatus::Finished);
        let r = grid_result(&g).unwrap();
        assert_eq!((r.steps, r.opt.length, r.opt.exact), (0, 0, true));
        assert_eq!(r.ratio, Some(Ratio::of_counts(1, 1)));
        assert_eq!(r.search_ratio, None);
    }

    #[test]
    fn a_truncated_game_has_no_ratio_but_a_certified_polygon() {
        let mut g = GridGame::new(rows_adversary(&["S..."]), 2);
        assert_eq!(g.apply(&[Dir::E, Dir::W]), (2, None));
        assert_eq!(g.status(), GridStatus::Truncated);
        let r = grid_result(&g).unwrap();
        assert_eq!(r.ratio, None);
        // What the robot had seen: the start and two cells east of it.
        assert_eq!((r.polygon.cells, r.opt.length), (3, 4));
        assert!(
            grid_result(&game(&["S."])).is_none(),
            "a running game has no result"
        );
    }
}
