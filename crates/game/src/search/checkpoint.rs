//! Checkpoints of a search: everything the solver has learnt (its memo and its OPT cache) and
//! its counters, written so that a stopped run can continue where it was.
//!
//! Every memo entry is a fact about the game (an interval holding need(F, V, p), a lower
//! bound on a commit's need, a refutation to try first) and every OPT entry a proven pair of
//! bounds, whatever the search was doing when they were learnt. So a checkpoint may be taken
//! while the search runs, shard by shard, and a run that starts from it searches the same tree
//! with more answered from the memo: it reaches the same answer as an uninterrupted run.
//!
//! The format (little-endian):
//!
//! - the line `lowerbound search checkpoint\n`;
//! - one line of JSON, the [`Header`]: the problem, the search version, the counters so far;
//! - for each memo shard: its number of entries `n` (u64), then `n` entries of three u64;
//! - the u64 `u64::MAX`, then the same for each OPT shard with entries of two u64;
//! - the u64 `u64::MAX` and the line `end\n`, so that a cut file is told from a whole one.

use super::restrict::Restriction;
use super::{SEARCH_VERSION, Solver, Stats};
use serde::{Deserialize, Serialize};
use std::io::{self, BufRead, Write};
use std::sync::atomic::Ordering;

/// The first line of every checkpoint.
const MAGIC: &[u8] = b"lowerbound search checkpoint\n";

/// The last line of a whole checkpoint.
const TRAILER: &[u8] = b"end\n";

/// The marker between the sections.
const SECTION_END: u64 = u64::MAX;

/// What a checkpoint is of, and how far its run had got.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// [`SEARCH_VERSION`] of the search that wrote it.
    pub search_version: u32,
    /// The box's rows.
    pub rows: u32,
    /// The box's columns.
    pub cols: u32,
    /// The ratio's numerator.
    pub num: u32,
    /// The ratio's denominator.
    pub den: u32,
    /// Whether the final polygon needs an exit.
    pub need_exit: bool,
    /// Whether mirrored positions of a square box share their entries (the keys differ
    /// otherwise).
    pub symmetry: bool,
    /// The restricted families, as `--restrict` names them, joined by commas; empty (and
    /// absent from checkpoints written before restrictions existed) for the full game.
    #[serde(default)]
    pub restrict: String,
    /// Robot nodes expanded so far, over every run that led to this checkpoint.
    pub robot_nodes: u64,
    /// Memo hits so far.
    pub memo_hits: u64,
    /// OPT computations so far.
    pub opt_calls: u64,
    /// Of those, the ones handed to the linear relaxation (absent from checkpoints written
    /// before it was).
    #[serde(default)]
    pub opt_lps: u64,
    /// Completions so far.
    pub completions: u64,
    /// Wall-clock seconds of searching so far.
    pub seconds: f64,
}

/// Why a checkpoint cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Reading or writing failed.
    #[error("{0}")]
    Io(#[from] io::Error),
    /// The file is not a checkpoint, or is cut short.
    #[error("not a whole search checkpoint: {0}")]
    Malformed(String),
    /// The checkpoint is of another problem or another version of the search.
    #[error("the checkpoint is of {found}, not of {wanted}; start without it or name another file")]
    Mismatch {
        /// What the checkpoint is of.
        found: String,
        /// What this run searches.
        wanted: String,
    },
}

impl Header {
    /// What the checkpoint is of, for people: `box 4x5 ratio 9/8 exit required, search
    /// version 2`.
    fn describe(&self) -> String {
        format!(
            "box {}x{} ratio {}/{} {}{}{}, search version {}",
            self.rows,
            self.cols,
            self.num,
            self.den,
            if self.need_exit {
                "exit required"
            } else {
                "no exit"
            },
            if self.symmetry {
                ""
            } else {
                " without symmetry"
            },
            Restriction::label(&self.restrict),
            self.search_version
        )
    }

    /// The counters the checkpoint's runs had reached.
    pub fn stats(&self) -> Stats {
        Stats {
            robot_nodes: self.robot_nodes,
            memo_hits: self.memo_hits,
            opt_calls: self.opt_calls,
            opt_lps: self.opt_lps,
            completions: self.completions,
        }
    }
}

impl Solver {
    /// The header of a checkpoint of this solver taken now, `seconds` into the search.
    pub fn checkpoint_header(&self, seconds: f64) -> Header {
        let st = self.stats();
        let p = &self.problem;
        Header {
            search_version: SEARCH_VERSION,
            rows: p.board.rows,
            cols: p.board.cols,
            num: p.num,
            den: p.den,
            need_exit: p.need_exit,
            symmetry: self.symmetry,
            restrict: p.restriction.describe(),
            robot_nodes: st.robot_nodes,
            memo_hits: st.memo_hits,
            opt_calls: st.opt_calls,
            opt_lps: st.opt_lps,
            completions: st.completions,
            seconds,
        }
    }

    /// Writes everything learnt so far to `out` (safe while the search runs: each shard is
    /// copied under its lock). `seconds` is the search time so far, for the header.
    pub fn write_checkpoint(&self, out: &mut impl Write, seconds: f64) -> io::Result<()> {
        out.write_all(MAGIC)?;
        serde_json::to_writer(&mut *out, &self.checkpoint_header(seconds))?;
        out.write_all(b"\n")?;
        let mut buf = Vec::new();
        self.memo.for_each_shard(|slots| {
            buf.clear();
            buf.extend_from_slice(&(slots.len() as u64).to_le_bytes());
            for slot in slots {
                for word in slot {
                    buf.extend_from_slice(&word.to_le_bytes());
                }
            }
            out.write_all(&buf)
        })?;
        out.write_all(&SECTION_END.to_le_bytes())?;
        self.opts.for_each_shard(|slots| {
            buf.clear();
            buf.extend_from_slice(&(slots.len() as u64).to_le_bytes());
            for slot in slots {
                for word in slot {
                    buf.extend_from_slice(&word.to_le_bytes());
                }
            }
            out.write_all(&buf)
        })?;
        out.write_all(&SECTION_END.to_le_bytes())?;
        out.write_all(TRAILER)?;
        out.flush()
    }

    /// Reads a checkpoint into this (fresh) solver: its entries join the memo and the OPT
    /// cache, and the counters continue from the checkpoint's. Returns its header. A
    /// checkpoint of another problem or search version is refused before anything is read.
    pub fn read_checkpoint(&self, input: &mut impl BufRead) -> Result<Header, CheckpointError> {
        let mut magic = vec![0; MAGIC.len()];
        input
            .read_exact(&mut magic)
            .map_err(|_| CheckpointError::Malformed("it does not start as one".into()))?;
        if magic != MAGIC {
            return Err(CheckpointError::Malformed(
                "it does not start as one".into(),
            ));
        }
        let mut line = Vec::new();
        input.read_until(b'\n', &mut line)?;
        let header: Header = serde_json::from_slice(&line)
            .map_err(|e| CheckpointError::Malformed(format!("its header does not parse: {e}")))?;
        let wanted = self.checkpoint_header(0.0);
        let same = Header {
            robot_nodes: 0,
            memo_hits: 0,
            opt_calls: 0,
            opt_lps: 0,
            completions: 0,
            seconds: 0.0,
            ..header.clone()
        };
        if same != wanted {
            return Err(CheckpointError::Mismatch {
                found: header.describe(),
                wanted: wanted.describe(),
            });
        }
        let cut = || CheckpointError::Malformed("it is cut short".into());
        let mut word = || -> Result<u64, CheckpointError> {
            let mut b = [0u8; 8];
            input.read_exact(&mut b).map_err(|_| cut())?;
            Ok(u64::from_le_bytes(b))
        };
        loop {
            let n = word()?;
            if n == SECTION_END {
                break;
            }
            for _ in 0..n {
                let slot = [word()?, word()?, word()?];
                self.memo.restore(slot);
            }
        }
        loop {
            let n = word()?;
            if n == SECTION_END {
                break;
            }
            for _ in 0..n {
                let slot = [word()?, word()?];
                self.opts.restore(slot);
            }
        }
        let mut trailer = vec![0; TRAILER.len()];
        input.read_exact(&mut trailer).map_err(|_| cut())?;
        if trailer != TRAILER {
            return Err(cut());
        }
        let c = &self.counters;
        c.robot_nodes
            .fetch_add(header.robot_nodes, Ordering::Relaxed);
        c.memo_hits.fetch_add(header.memo_hits, Ordering::Relaxed);
        c.opt_calls.fetch_add(header.opt_calls, Ordering::Relaxed);
        c.opt_lps.fetch_add(header.opt_lps, Ordering::Relaxed);
        c.completions
            .fetch_add(header.completions, Ordering::Relaxed);
        Ok(header)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::Problem;

    fn solver(rows: u32, cols: u32, num: u32, den: u32) -> Solver {
        Solver::new(
            Problem::new(rows, cols, num, den, true).unwrap(),
            8 << 20,
            false,
        )
    }

    #[test]
    fn a_checkpoint_restores_what_was_learnt_and_the_answer_is_the_same() {
        let first = solver(4, 4, 9, 8);
        let answer = first.solve();
        let mut file = Vec::new();
        first.write_checkpoint(&mut file, 1.5).unwrap();
        let second = solver(4, 4, 9, 8);
        let header = second.read_checkpoint(&mut &file[..]).unwrap();
        assert_eq!(header.stats(), first.stats());
        assert_eq!(header.seconds, 1.5);
        // Everything the first run learnt is known: the root is answered from the memo.
        let before = second.stats().robot_nodes;
        assert_eq!(second.solve(), answer);
        assert!(second.stats().robot_nodes - before < first.stats().robot_nodes / 10);
        // A checkpoint of the second holds at least as much again.
        let mut again = Vec::new();
        second.write_checkpoint(&mut again, 2.0).unwrap();
        assert!(again.len() >= file.len() * 9 / 10);
    }

    #[test]
    fn a_checkpoint_of_another_problem_or_a_cut_one_is_refused() {
        let s = solver(3, 4, 7, 6);
        s.solve();
        let mut file = Vec::new();
        s.write_checkpoint(&mut file, 0.1).unwrap();
        for other in [solver(4, 3, 7, 6), solver(3, 4, 8, 7)] {
            let e = other.read_checkpoint(&mut &file[..]).unwrap_err();
            assert!(
                matches!(e, CheckpointError::Mismatch { .. })
                    && e.to_string().contains("box 3x4 ratio 7/6 exit required"),
                "{e}"
            );
        }
        // A restricted search is another question, both ways; a checkpoint written before
        // restrictions existed (no `restrict` in its header) is of the full game.
        let restricted = || {
            Solver::new(
                Problem::new(3, 4, 7, 6, true)
                    .unwrap()
                    .restricted(&[crate::search::restrict::Family::Orthoconvex]),
                8 << 20,
                false,
            )
        };
        let e = restricted().read_checkpoint(&mut &file[..]).unwrap_err();
        assert!(e.to_string().contains("restricted to orthoconvex"), "{e}");
        let mut narrow = Vec::new();
        restricted().write_checkpoint(&mut narrow, 0.1).unwrap();
        let e = solver(3, 4, 7, 6)
            .read_checkpoint(&mut &narrow[..])
            .unwrap_err();
        assert!(e.to_string().contains("restricted to orthoconvex"), "{e}");
        let field = b",\"restrict\":\"\"";
        let at = file
            .windows(field.len())
            .position(|w| w == field)
            .expect("the header names the restriction");
        let old = [&file[..at], &file[at + field.len()..]].concat();
        assert!(solver(3, 4, 7, 6).read_checkpoint(&mut &old[..]).is_ok());
        let mut versioned = String::from_utf8_lossy(&file).into_owned();
        versioned = versioned.replacen(
            &format!("\"search_version\":{SEARCH_VERSION}"),
            "\"search_version\":0",
            1,
        );
        let e = solver(3, 4, 7, 6)
            .read_checkpoint(&mut versioned.as_bytes())
            .unwrap_err();
        assert!(e.to_string().contains("search version 0"), "{e}");
        for cut in [10, file.len() / 2, file.len() - 2] {
            let e = solver(3, 4, 7, 6)
                .read_checkpoint(&mut &file[..cut])
                .unwrap_err();
            assert!(matches!(e, CheckpointError::Malformed(_)), "{cut}: {e}");
        }
        let e = solver(3, 4, 7, 6)
            .read_checkpoint(&mut &b"hello"[..])
            .unwrap_err();
        assert!(
            e.to_string().contains("not a whole search checkpoint"),
            "{e}"
        );
    }
}
