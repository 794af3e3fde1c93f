//! Decision tables: the general form of a block tree, one decision per robot knowledge state,
//! as `lowerbound search-adversary --out` writes them and `grid/simple-search@1` plays them.
//!
//! A block lives in an R x W box of its local frame (row southwards, column eastwards, the
//! start at (0, 0), the first move east; a first move south mirrors the block as in
//! `grid/simple-7-6@1`). Cell `(r, c)` of the box is bit `r * W + c` of a mask. When the robot
//! enters an unvisited cell f, the adversary looks up the robot's knowledge (F the known-free
//! cells before the answer, V the visited cells with f, and f itself; the known cells are V
//! and their neighbours, so this is everything the robot knows) and answers with the cells of
//! f's unknown box neighbours that are free; every other unknown neighbour is blocked. A
//! `commit` decision also fixes the block: every cell still unknown is blocked, and the final
//! polygon is F plus the answer.
//!
//! Text format (`;` starts a comment):
//!
//! ```text
//! decisions R W A/B exit|no-exit
//! reveal F V f ANSWER
//! commit F V f ANSWER
//! ```
//!
//! with F, V and ANSWER in hexadecimal and f decimal. The header states the box and the ratio
//! the table is claimed to certify; `lowerbound certify` checks the claim.

use rustc_hash::FxHashMap;

/// One adversary decision.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Answer {
    /// The free cells among the entered cell's unknown box neighbours.
    pub reveal: u64,
    /// Whether the block is fixed now (every unknown cell blocked).
    pub commit: bool,
}

/// A robot knowledge state: (F before the answer, V with the entered cell, the entered cell).
pub type Knowledge = (u64, u64, u8);

/// A decision table for one block.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DecisionTable {
    /// Rows of the box.
    pub rows: u32,
    /// Columns of the box.
    pub cols: u32,
    /// The ratio claimed, numerator.
    pub num: u32,
    /// The ratio claimed, denominator.
    pub den: u32,
    /// Whether every final polygon has an exit cell (the block can be chained).
    pub need_exit: bool,
    /// The decisions.
    pub decisions: FxHashMap<Knowledge, Answer>,
}

impl DecisionTable {
    /// The initial knowledge: start visited, (0, 1) and (1, 0) free.
    pub fn initial_free(&self) -> u64 {
        1 | 2 | (1 << self.cols)
    }

    /// The mask of every box cell.
    pub fn full(&self) -> u64 {
        let n = self.rows * self.cols;
        if n == 64 { u64::MAX } else { (1 << n) - 1 }
    }

    /// The box neighbours of cell `i`.
    pub fn neighbours(&self, i: u32) -> u64 {
        let (r, c) = (i / self.cols, i % self.cols);
        let mut m = 0;
        if r > 0 {
            m |= 1 << (i - self.cols);
        }
        if r + 1 < self.rows {
            m |= 1 << (i + self.cols);
        }
        if c > 0 {
            m |= 1 << (i - 1);
        }
        if c + 1 < self.cols {
            m |= 1 << (i + 1);
        }
        m
    }

    /// The decision at a knowledge state.
    pub fn get(&self, free: u64, visited: u64, entered: u32) -> Option<Answer> {
        self.decisions.get(&(free, visited, entered as u8)).copied()
    }

    /// Parses a table and checks its structure (not its claim: that is the certifier's job).
    pub fn parse(text: &str) -> Result<DecisionTable, String> {
        let mut header: Option<(u32, u32, u32, u32, bool)> = None;
        let mut decisions = FxHashMap::default();
        for (n, raw) in text.lines().enumerate() {
            let line = raw.split(';').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let err = |what: &str| format!("line {}: {what}: {line:?}", n + 1);
            let words: Vec<&str> = line.split_whitespace().collect();
            match words.as_slice() {
                ["decisions", r, w, ratio, exit] => {
                    let r: u32 = r.parse().map_err(|_| err("R must be an integer"))?;
                    let w: u32 = w.parse().map_err(|_| err("W must be an integer"))?;
                    let (a, b) = ratio
                        .split_once('/')
                        .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)))
                        .ok_or_else(|| err("the ratio is A/B"))?;
                    let need_exit = match *exit {
                        "exit" => true,
                        "no-exit" => false,
                        _ => return Err(err("the last header word is `exit` or `no-exit`")),
                    };
                    if !(2..=32).contains(&r) || !(2..=32).contains(&w) || r * w > 64 {
                        return Err(err(
                            "the box has 2 to 32 rows and columns, at most 64 cells",
                        ));
                    }
                    if b == 0 || a < b {
                        return Err(err("the ratio is at least 1"));
                    }
                    header = Some((r, w, a, b, need_exit));
                }
                [kind @ ("reveal" | "commit"), f, v, at, ans] => {
                    let Some((rows, cols, ..)) = header else {
                        return Err(err("the `decisions` header comes first"));
                    };
                    let hex = |s: &str| u64::from_str_radix(s, 16).map_err(|_| err("bad mask"));
                    let (f, v, ans) = (hex(f)?, hex(v)?, hex(ans)?);
                    let at: u32 = at.parse().map_err(|_| err("f must be a cell index"))?;
                    let cells = rows * cols;
                    let full = if cells == 64 {
                        u64::MAX
                    } else {
                        (1 << cells) - 1
                    };
                    if at >= cells || (f | v | ans) & !full != 0 {
                        return Err(err("a cell outside the box"));
                    }
                    if v >> at & 1 == 0 || f >> at & 1 == 0 || v & !f != 0 {
                        return Err(err("f must be visited, and visited cells free"));
                    }
                    if ans & f != 0 {
                        return Err(err("the answer reveals only unknown cells"));
                    }
                    let answer = Answer {
                        reveal: ans,
                        commit: *kind == "commit",
                    };
                    if decisions.insert((f, v, at as u8), answer).is_some() {
                        return Err(err("a second decision for the same knowledge"));
                    }
                }
                _ => {
                    return Err(err(
                        "expected `decisions R W A/B exit` or `reveal|commit F V f ANSWER`",
                    ));
                }
            }
        }
        let (rows, cols, num, den, need_exit) = header.ok_or("no `decisions` header")?;
        let table = DecisionTable {
            rows,
            cols,
            num,
            den,
            need_exit,
            decisions,
        };
        let first = (table.initial_free(), 3, 1);
        if !table.decisions.contains_key(&first) {
            return Err("no decision for the first move east".into());
        }
        Ok(table)
    }

    /// The text form (decisions sorted, so the same table always gives the same text).
    pub fn to_text(&self, comments: &[String]) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        for c in comments {
            let _ = writeln!(out, "; {c}");
        }
        let _ = writeln!(
            out,
            "decisions {} {} {}/{} {}",
            self.rows,
            self.cols,
            self.num,
            self.den,
            if self.need_exit { "exit" } else { "no-exit" }
        );
        let mut rows: Vec<_> = self.decisions.iter().collect();
        rows.sort_by_key(|((f, v, at), _)| (v.count_ones(), *v, *f, *at));
        for ((f, v, at), a) in rows {
            let _ = writeln!(
                out,
                "{} {f:x} {v:x} {at} {:x}",
                if a.commit { "commit" } else { "reveal" },
                a.reveal
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn malformed_tables_are_rejected_with_a_reason() {
        for (text, needle) in [
            ("reveal 23 3 1 0\n", "header comes first"),
            ("decisions 4 5 9/8 maybe\n", "`exit` or `no-exit`"),
            ("decisions 9 9 9/8 exit\n", "at most 64 cells"),
            ("decisions 4 5 7/8 exit\n", "at least 1"),
            (
                "decisions 4 5 9/8 exit\nreveal 23 3 1 1\n",
                "only unknown cells",
            ),
            (
                "decisions 4 5 9/8 exit\nreveal 23 3 30 0\n",
                "outside the box",
            ),
            (
                "decisions 4 5 9/8 exit\nreveal 23 5 0 0\n",
                "visited cells free",
            ),
            ("decisions 4 5 9/8 exit\n", "first move east"),
            (
                "decisions 4 5 9/8 exit\nreveal 23 3 1 0\ncommit 23 3 1 4\n",
                "same knowledge",
            ),
        ] {
            let e = DecisionTable::parse(text).unwrap_err();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }

    #[test]
    fn the_text_form_round_trips() {
        let t = DecisionTable::parse(
            "; a comment\ndecisions 2 3 4/3 exit\ncommit b 3 1 14 ; E, then (0, 2) and (1, 1) free\n",
        )
        .unwrap();
        assert_eq!(
            t.get(0xb, 3, 1),
            Some(Answer {
                reveal: 0x14,
                commit: true
            })
        );
        assert_eq!(DecisionTable::parse(&t.to_text(&[])).unwrap(), t);
    }
}
