//! The box of the block game as 64-bit boards: cell `r * cols + c` is bit `r * cols + c`
//! (row 0 is the start's row, rows grow to the south, columns to the east).

use crate::grid::{Cell, Polygon};

/// A mask of box cells.
pub type Mask = u64;

/// The bit of cell `i`.
#[inline]
pub const fn bit(i: u32) -> Mask {
    1u64 << i
}

/// Distance value of a cell a BFS did not reach.
pub const UNREACHED: u8 = u8::MAX;

/// An R x W box of at most 64 cells with the masks every predicate of the game needs.
#[derive(Clone, Debug)]
pub struct Board {
    /// Rows (southwards).
    pub rows: u32,
    /// Columns (eastwards).
    pub cols: u32,
    /// `rows * cols`.
    pub cells: u32,
    full: Mask,
    first_col: Mask,
    last_col: Mask,
    border: Mask,
    black: Mask,
    neighbours: [Mask; 64],
    /// `exit_needs[x]`: the north and west neighbours of `x` (empty if `x` cannot be an exit).
    exit_needs: [Mask; 64],
    /// `exit_forbids[x]`: the cells that must not be free for `x` to be an exit.
    exit_forbids: [Mask; 64],
    /// In a square box, `transposed_rows[r << cols | bits]`: the transpose of row `r` holding
    /// `bits` (empty otherwise).
    transposed_rows: Vec<Mask>,
}

impl Board {
    /// The largest box side accepted (with at most 64 cells in all).
    pub const MAX_SIDE: u32 = 32;

    /// The `rows` x `cols` box, or why it is not acceptable.
    pub fn new(rows: u32, cols: u32) -> Result<Board, String> {
        if rows < 2 || cols < 2 || rows > Board::MAX_SIDE || cols > Board::MAX_SIDE {
            return Err(format!(
                "a box needs 2 to {} rows and columns, not {rows} x {cols}",
                Board::MAX_SIDE
            ));
        }
        let cells = rows * cols;
        if cells > 64 {
            return Err(format!(
                "a box has at most 64 cells (one 64-bit board), not {rows} x {cols} = {cells}"
            ));
        }
        let mut b = Board {
            rows,
            cols,
            cells,
            full: if cells == 64 {
                u64::MAX
            } else {
                bit(cells) - 1
            },
            first_col: 0,
            last_col: 0,
            border: 0,
            black: 0,
            neighbours: [0; 64],
            exit_needs: [0; 64],
            exit_forbids: [0; 64],
            transposed_rows: Vec::new(),
        };
        for r in 0..rows {
            b.first_col |= bit(r * cols);
            b.last_col |= bit(r * cols + cols - 1);
            for c in 0..cols {
                let i = r * cols + c;
                if r == 0 || c == 0 || r == rows - 1 || c == cols - 1 {
                    b.border |= bit(i);
                }
                if (r + c) % 2 == 0 {
                    b.black |= bit(i);
                }
            }
        }
        for i in 0..cells {
            b.neighbours[i as usize] = b.nb4(bit(i));
        }
        if rows == cols {
            b.transposed_rows = (0..rows << cols)
                .map(|key| {
                    let (r, bits) = (key >> cols, key & ((1 << cols) - 1));
                    (0..cols)
                        .filter(|c| bits >> c & 1 == 1)
                        .fold(0, |m, c| m | bit(c * cols + r))
                })
                .collect();
        }
        // The exit rule of the chained staircase (spec "Chaining blocks").
        for rx in 1..rows {
            for cx in 1..cols {
                let x = rx * cols + cx;
                let north = (rx - 1) * cols + cx;
                let west = rx * cols + cx - 1;
                b.exit_needs[x as usize] = bit(north) | bit(west);
                let mut forbid = 0;
                for r in 0..rows {
                    for c in 0..cols {
                        let y = r * cols + c;
                        if y == x || y == north || y == west {
                            continue;
                        }
                        if (r + 1 >= rx && c >= cx) || (r >= rx && c + 1 >= cx) {
                            forbid |= bit(y);
                        }
                    }
                }
                b.exit_forbids[x as usize] = forbid;
            }
        }
        Ok(b)
    }

    /// Whether the box is square: then the transpose (the mirror in the main diagonal) maps
    /// the box to itself and fixes the start, and every rule of the game is symmetric under
    /// it (the exit rule asks for both the north and the west neighbour and forbids a region
    /// that is its own mirror image), so mirrored positions have the same value.
    #[inline]
    pub fn is_square(&self) -> bool {
        !self.transposed_rows.is_empty()
    }

    /// The mirror image of `m` in the main diagonal (square boxes only).
    #[inline]
    pub fn transpose(&self, m: Mask) -> Mask {
        debug_assert!(self.is_square());
        let n = self.cols;
        let row = (1 << n) - 1;
        (0..n).fold(0, |t, r| {
            t | self.transposed_rows[((r << n) | (m >> (r * n) & row) as u32) as usize]
        })
    }

    /// The mirror image of cell `i` in the main diagonal (square boxes only).
    #[inline]
    pub fn transpose_cell(&self, i: u32) -> u32 {
        (i % self.cols) * self.cols + i / self.cols
    }

    /// Every cell of the box.
    #[inline]
    pub fn full(&self) -> Mask {
        self.full
    }

    /// The cells with `row + col` even (the start's colour).
    #[inline]
    pub fn black(&self) -> Mask {
        self.black
    }

    /// The index of `(row, col)`.
    #[inline]
    pub fn index(&self, row: u32, col: u32) -> u32 {
        row * self.cols + col
    }

    /// The grid cell of board cell `i`: column eastwards, row southwards (y = -row), so
    /// that cell 0, the start, is the origin.
    pub fn cell(&self, i: u32) -> Cell {
        let (r, c) = self.row_col(i);
        Cell::new(c as i32, -(r as i32))
    }

    /// The polygon of the cells of `p`, as the rest of the crate (the offline tours) takes it.
    pub fn polygon(&self, p: Mask) -> Polygon {
        Polygon::new(
            (0..self.cells)
                .filter(|&i| p >> i & 1 == 1)
                .map(|i| self.cell(i)),
        )
    }

    /// The `(row, col)` of cell `i`.
    #[inline]
    pub fn row_col(&self, i: u32) -> (u32, u32) {
        (i / self.cols, i % self.cols)
    }

    /// The 4-neighbours of cell `i` inside the box.
    #[inline]
    pub fn neighbours(&self, i: u32) -> Mask {
        self.neighbours[i as usize]
    }

    /// The 4-neighbourhood of a mask (without the mask itself, unless adjacent to itself).
    #[inline]
    pub fn nb4(&self, m: Mask) -> Mask {
        let w = self.cols;
        let n = m >> w;
        let s = (m << w) & self.full;
        let e = (m << 1) & !self.first_col & self.full;
        let west = (m >> 1) & !self.last_col;
        n | s | e | west
    }

    /// The mask and its 8-neighbourhood.
    #[inline]
    pub fn nb8(&self, m: Mask) -> Mask {
        let h = m | ((m << 1) & !self.first_col & self.full) | ((m >> 1) & !self.last_col);
        h | (h >> self.cols) | ((h << self.cols) & self.full)
    }

    /// Whether the connected cell set `p` has no hole: every box cell outside it is
    /// 8-connected through cells outside it to the box border (everything outside the box is
    /// blocked, so the border cells touch the outside).
    pub fn is_simple(&self, p: Mask) -> bool {
        let outside = self.full & !p;
        let mut reach = outside & self.border;
        loop {
            let next = (reach | self.nb8(reach)) & outside;
            if next == reach {
                return reach == outside;
            }
            reach = next;
        }
    }

    /// The first cell (in index order) that can serve as the block's exit in `p`.
    pub fn exit_of(&self, p: Mask) -> Option<u32> {
        let mut m = p;
        while m != 0 {
            let x = m.trailing_zeros();
            m &= m - 1;
            let needs = self.exit_needs[x as usize];
            if needs != 0 && p & needs == needs && p & self.exit_forbids[x as usize] == 0 {
                return Some(x);
            }
        }
        None
    }

    /// Necessary conditions for a position with known-free cells `free` and known cells
    /// `known` to end in a legal final polygon: no known-blocked cell is already cut off
    /// (8-connectivity through cells not known free) from the border, and, if an exit is
    /// required, some cell can still become one.
    pub fn feasible(&self, free: Mask, known: Mask, need_exit: bool) -> bool {
        let candidates = self.full & !free;
        let mut reach = candidates & self.border;
        loop {
            let next = (reach | self.nb8(reach)) & candidates;
            if next == reach {
                break;
            }
            reach = next;
        }
        let blocked = known & !free & self.full;
        if blocked & !reach != 0 {
            return false;
        }
        if !need_exit {
            return true;
        }
        let mut m = self.full & !blocked;
        while m != 0 {
            let x = m.trailing_zeros() as usize;
            m &= m - 1;
            let needs = self.exit_needs[x];
            if needs != 0 && needs & blocked == 0 && self.exit_forbids[x] & free == 0 {
                return true;
            }
        }
        false
    }

    /// Breadth-first distances from `from` through the cells of `within` (`from` included
    /// regardless); [`UNREACHED`] elsewhere.
    pub fn distances(&self, within: Mask, from: u32) -> [u8; 64] {
        let mut d = [UNREACHED; 64];
        let mut frontier = bit(from);
        let mut seen = frontier;
        let mut k = 0u8;
        while frontier != 0 {
            let mut t = frontier;
            while t != 0 {
                d[t.trailing_zeros() as usize] = k;
                t &= t - 1;
            }
            frontier = self.nb4(frontier) & within & !seen;
            seen |= frontier;
            k += 1;
        }
        d
    }

    /// Number of 4-connected components of `m`.
    pub fn components(&self, mut m: Mask) -> u32 {
        let mut n = 0;
        while m != 0 {
            let mut r = m & m.wrapping_neg();
            loop {
                let next = (r | self.nb4(r)) & m;
                if next == r {
                    break;
                }
                r = next;
            }
            m &= !r;
            n += 1;
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_are_validated() {
        assert!(Board::new(4, 5).is_ok());
        assert!(Board::new(8, 8).is_ok());
        assert!(Board::new(5, 13).unwrap_err().contains("64 cells"));
        assert!(Board::new(1, 5).unwrap_err().contains("2 to 32"));
    }

    #[test]
    fn neighbourhoods_stay_inside_the_box() {
        let b = Board::new(3, 4).unwrap();
        // Cell (0, 3), the north-east corner: west (0, 2) and south (1, 3) only.
        assert_eq!(b.neighbours(3), bit(2) | bit(7));
        // Cell (1, 0): north, south, east; nothing wraps to the previous row's end.
        assert_eq!(b.neighbours(4), bit(0) | bit(8) | bit(5));
        assert_eq!(b.components(bit(0) | bit(2) | bit(3)), 2);
    }

    #[test]
    fn the_transpose_of_a_square_box_preserves_every_rule() {
        let b = Board::new(5, 5).unwrap();
        assert!(b.is_square() && !Board::new(4, 5).unwrap().is_square());
        // (0, 1) <-> (1, 0), (1, 3) <-> (3, 1), the diagonal stays.
        assert_eq!(b.transpose(bit(1)), bit(5));
        assert_eq!(b.transpose_cell(b.index(1, 3)), b.index(3, 1));
        assert_eq!(
            b.transpose(bit(0) | bit(6) | bit(24)),
            bit(0) | bit(6) | bit(24)
        );
        let mut x: u64 = 0x2545_f491_4f6c_dd1d;
        for _ in 0..2000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let p = (x & b.full()) | 1;
            let t = b.transpose(p);
            assert_eq!(b.transpose(t), p);
            assert_eq!(t.count_ones(), p.count_ones());
            for i in 0..b.cells {
                assert_eq!(t >> b.transpose_cell(i) & 1, p >> i & 1);
            }
            assert_eq!(b.is_simple(t), b.is_simple(p), "{p:x}");
            assert_eq!(b.exit_of(t).is_some(), b.exit_of(p).is_some(), "{p:x}");
            assert_eq!(b.components(t), b.components(p));
            let known = b.nb8(p) | p;
            for need_exit in [false, true] {
                assert_eq!(
                    b.feasible(t, b.transpose(known), need_exit),
                    b.feasible(p, known, need_exit),
                    "{p:x}"
                );
            }
        }
    }

    #[test]
    fn holes_and_exits() {
        let b = Board::new(4, 5).unwrap();
        let rows = |rs: &[&str]| -> Mask {
            let mut m = 0;
            for (r, row) in rs.iter().enumerate() {
                for (c, ch) in row.chars().enumerate() {
                    if ch != '#' {
                        m |= bit(b.index(r as u32, c as u32));
                    }
                }
            }
            m
        };
        // The C16 block of the spec: simple, exit (2, 4).
        let c16 = rows(&["S...#", ".....", "....x", "#..##"]);
        assert!(b.is_simple(c16));
        assert_eq!(b.exit_of(c16), Some(b.index(2, 4)));
        // A ring around (1, 1) has a hole.
        let ring = rows(&["...##", ".#.##", "...##", "#####"]);
        assert!(!b.is_simple(ring));
        // The full rectangle's exit is its south-east corner.
        assert_eq!(b.exit_of(b.full()), Some(b.index(3, 4)));
        // An L without a cell whose north and west are both free has no exit.
        let l = rows(&["S....", ".####", ".####", ".####"]);
        assert_eq!(b.exit_of(l), None);
    }
}
