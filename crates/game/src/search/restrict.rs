//! Restricted adversaries (`search-adversary --restrict FAMILY`): the search with some of the
//! adversary's answers taken away (`spec/restricted-search.md`).
//!
//! Taking answers away from the adversary only weakens it, so an adversary win in a restricted
//! model is a strategy of the unrestricted game as well: its decision table is certified over
//! every robot walk like any other. A robot win there proves nothing about the full game. The
//! point is the size of the tree: fewer answers per node reach boxes the full search cannot.
//!
//! Every family is invariant under the transpose of the box, so the mirrored first move and
//! the mirror symmetry of square boxes hold in the restricted game as they do in the full one.

use super::board::{Board, Mask, bit};
use std::fmt;

/// A family of restricted adversaries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Family {
    /// `one-cell`: every answer makes at most one new cell free (the others it reveals are
    /// blocked).
    OneCell,
    /// `width-W` (W = 1, 2, 3): the polygon never holds a (W + 1) x (W + 1) square of free
    /// cells, so it is nowhere wider than W.
    Width(u32),
    /// `orthoconvex`: the polygon is orthogonally convex (the free cells of every row and of
    /// every column are contiguous), like the thesis' blocks and `C16`: no answer may leave a
    /// known blocked cell between two free cells of a row or a column.
    Orthoconvex,
    /// `convex-across`: the free cells of every line across the box are contiguous: of every
    /// column in a box wider than tall, of every row in one taller than wide, of both in a
    /// square box (there it is `orthoconvex`). Most final polygons of the 4 x 8 strategy at
    /// 17/15 are of this kind: every column contiguous, a notch in a row.
    ConvexAcross,
}

impl Family {
    /// Every family, by name, for error messages.
    pub const NAMES: &'static str =
        "convex-across, one-cell, orthoconvex, width-1, width-2, width-3";

    /// The family named `s` (see [`Family::NAMES`]), or what is accepted.
    pub fn parse(s: &str) -> Result<Family, String> {
        match s.trim() {
            "one-cell" => Ok(Family::OneCell),
            "orthoconvex" => Ok(Family::Orthoconvex),
            "convex-across" => Ok(Family::ConvexAcross),
            "width-1" => Ok(Family::Width(1)),
            "width-2" => Ok(Family::Width(2)),
            "width-3" => Ok(Family::Width(3)),
            other => Err(format!(
                "a restriction is one of {}, not {other:?}",
                Family::NAMES
            )),
        }
    }
}

impl fmt::Display for Family {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Family::OneCell => f.write_str("one-cell"),
            Family::Orthoconvex => f.write_str("orthoconvex"),
            Family::ConvexAcross => f.write_str("convex-across"),
            Family::Width(w) => write!(f, "width-{w}"),
        }
    }
}

/// The families a search is restricted to (none: the full game), with the squares the
/// width families forbid, per cell. Made by [`Restriction::new`] for its box (the tables are
/// per cell, so there is no box-free default).
#[derive(Clone, Debug)]
pub struct Restriction {
    families: Vec<Family>,
    one_cell: bool,
    /// `squares[c]`: the forbidden squares (as masks) that hold cell c.
    squares: Vec<Vec<Mask>>,
    /// The lines of the box (rows, columns, as masks) whose free cells must be contiguous:
    /// every row and column for `orthoconvex`, the lines across for `convex-across`, none
    /// otherwise.
    lines: Vec<Mask>,
}

impl Restriction {
    /// The restriction to every one of `families` at once, in box `b`.
    pub fn new(b: &Board, families: &[Family]) -> Restriction {
        let mut sorted = families.to_vec();
        sorted.sort_by_key(|f| f.to_string());
        sorted.dedup();
        let side = sorted
            .iter()
            .filter_map(|f| match f {
                Family::Width(w) => Some(w + 1),
                Family::OneCell | Family::Orthoconvex | Family::ConvexAcross => None,
            })
            .min();
        let mut squares = vec![Vec::new(); b.cells as usize];
        if let Some(k) = side.filter(|&k| k <= b.rows && k <= b.cols) {
            for r in 0..=b.rows - k {
                for c in 0..=b.cols - k {
                    let sq = (0..k)
                        .flat_map(|i| (0..k).map(move |j| (r + i, c + j)))
                        .fold(0, |m, (i, j)| m | bit(b.index(i, j)));
                    let mut t = sq;
                    while t != 0 {
                        squares[t.trailing_zeros() as usize].push(sq);
                        t &= t - 1;
                    }
                }
            }
        }
        let convex = sorted.contains(&Family::Orthoconvex);
        let across = sorted.contains(&Family::ConvexAcross);
        // Rows are the lines across a box taller than wide, columns those across one wider
        // than tall: the transpose exchanges the two boxes and their lines across.
        let (rows_convex, cols_convex) = (
            convex || (across && b.rows >= b.cols),
            convex || (across && b.cols >= b.rows),
        );
        let rows = (0..b.rows)
            .filter(|_| rows_convex)
            .map(|r| (0..b.cols).fold(0, |m, c| m | bit(b.index(r, c))));
        let cols = (0..b.cols)
            .filter(|_| cols_convex)
            .map(|c| (0..b.rows).fold(0, |m, r| m | bit(b.index(r, c))));
        let lines = rows.chain(cols).collect();
        Restriction {
            one_cell: sorted.contains(&Family::OneCell),
            families: sorted,
            squares,
            lines,
        }
    }

    /// Whether nothing is restricted.
    pub fn is_none(&self) -> bool {
        self.families.is_empty()
    }

    /// The families, sorted by name.
    pub fn families(&self) -> &[Family] {
        &self.families
    }

    /// The families as `--restrict` names them, joined by commas (empty for none).
    pub fn describe(&self) -> String {
        self.families
            .iter()
            .map(Family::to_string)
            .collect::<Vec<_>>()
            .join(",")
    }

    /// The words a label adds for the families named `names` (as [`Restriction::describe`]
    /// gives them): ` restricted to orthoconvex`, nothing for the full game.
    pub fn label(names: &str) -> String {
        if names.is_empty() {
            String::new()
        } else {
            format!(" restricted to {names}")
        }
    }

    /// Whether the adversary may answer by making the cells of `add` free, the polygon's
    /// free cells then being `free2` (which holds `add`) and its blocked cells `blocked`.
    pub fn allows(&self, add: Mask, free2: Mask, blocked: Mask) -> bool {
        if self.is_none() {
            return true;
        }
        if self.one_cell && add.count_ones() > 1 {
            return false;
        }
        if !self.convex_lines(free2, blocked) {
            return false;
        }
        let mut t = add;
        while t != 0 {
            let c = t.trailing_zeros() as usize;
            t &= t - 1;
            if self.squares[c].iter().any(|&sq| sq & !free2 == 0) {
                return false;
            }
        }
        true
    }

    /// Whether `p` may be the final polygon (every other cell blocked).
    pub fn allows_final(&self, p: Mask, full: Mask) -> bool {
        self.convex_lines(p, full & !p)
    }

    /// Whether no line that must be convex (`lines`) has a blocked cell between two free
    /// ones.
    fn convex_lines(&self, free: Mask, blocked: Mask) -> bool {
        self.lines.iter().all(|&line| {
            let f = free & line;
            if f.count_ones() < 2 {
                return true;
            }
            // The cells of the line from its first free cell to its last.
            let span = line & (u64::MAX >> f.leading_zeros()) & (u64::MAX << f.trailing_zeros());
            span & blocked == 0
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn families_parse_and_forbid_what_they_say() {
        assert_eq!(Family::parse("width-2"), Ok(Family::Width(2)));
        assert!(Family::parse("width-4").unwrap_err().contains("one-cell"));
        let b = Board::new(3, 4).unwrap();
        let cell = |r, c| bit(b.index(r, c));
        let none = Restriction::new(&b, &[]);
        assert!(none.is_none() && none.allows(cell(0, 1) | cell(1, 0), b.full(), 0));
        let one = Restriction::new(&b, &[Family::OneCell]);
        assert!(one.allows(cell(1, 1), cell(0, 0) | cell(1, 1), 0));
        assert!(!one.allows(cell(1, 1) | cell(0, 2), b.full(), 0));
        // Width 1: the fourth cell of a 2 x 2 square may not become free; an L may.
        let thin = Restriction::new(&b, &[Family::Width(1), Family::Width(2)]);
        assert_eq!(thin.describe(), "width-1,width-2");
        let l = cell(0, 0) | cell(0, 1) | cell(1, 0);
        assert!(thin.allows(cell(1, 0), l, 0));
        assert!(!thin.allows(cell(1, 1), l | cell(1, 1), 0));
        // Width 3 in a 3-row box forbids nothing: no 4 x 4 square fits.
        let wide = Restriction::new(&b, &[Family::Width(3)]);
        assert!(wide.allows(b.full(), b.full(), 0));
        // Orthoconvex: a blocked cell between two free cells of a row (or a column) is not
        // allowed, an unknown one is (it may still become free), and a final polygon with a
        // notch in a row is not.
        let convex = Restriction::new(&b, &[Family::Orthoconvex]);
        let gap = cell(0, 0) | cell(0, 2);
        assert!(convex.allows(cell(0, 2), gap, 0));
        assert!(!convex.allows(cell(0, 2), gap, cell(0, 1)));
        assert!(!convex.allows(cell(2, 0), cell(0, 0) | cell(2, 0), cell(1, 0)));
        assert!(!convex.allows_final(gap | cell(1, 0) | cell(1, 1) | cell(1, 2), b.full()));
        assert!(convex.allows_final(l, b.full()));
        // Convex across: in the 3 x 4 box the columns are across, so a notch in a row is
        // allowed and one in a column is not; in the 4 x 3 box the other way round.
        let across = Restriction::new(&b, &[Family::ConvexAcross]);
        assert!(across.allows(cell(0, 2), gap, cell(0, 1)));
        assert!(!across.allows(cell(2, 0), cell(0, 0) | cell(2, 0), cell(1, 0)));
        assert!(across.allows_final(gap | cell(1, 0) | cell(1, 1) | cell(1, 2), b.full()));
        let tall = Board::new(4, 3).unwrap();
        let tall_cell = |r, c| bit(tall.index(r, c));
        let tall_across = Restriction::new(&tall, &[Family::ConvexAcross]);
        let row_gap = tall_cell(0, 0) | tall_cell(0, 2);
        assert!(!tall_across.allows(tall_cell(0, 2), row_gap, tall_cell(0, 1)));
        let col_gap = tall_cell(0, 0) | tall_cell(2, 0);
        assert!(tall_across.allows(tall_cell(2, 0), col_gap, tall_cell(1, 0)));
        // Every family is invariant under the transpose (square boxes share entries).
        let sq = Board::new(4, 4).unwrap();
        for family in [Family::Width(1), Family::ConvexAcross] {
            let r = Restriction::new(&sq, &[family]);
            for p in [0b0011_0011u64, 0b0110_0110, 0b1_0001_0001, 0b0101] {
                for add in [1u64, 2, 16, 32] {
                    let blocked = !(p | add) & 0b0010_0010;
                    let (t_add, t_p, t_b) = (
                        sq.transpose(add),
                        sq.transpose(p | add),
                        sq.transpose(blocked),
                    );
                    assert_eq!(r.allows(add, p | add, blocked), r.allows(t_add, t_p, t_b));
                }
            }
        }
    }
}
