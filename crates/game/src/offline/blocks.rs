//! OPT splits at cut cells: certifying a polygon block by block.
//!
//! A *block* is a maximal set of cells that no single cell disconnects (a biconnected component
//! of the cell graph; a corridor cell between two others makes two blocks of two cells). Every
//! move joins two cells of exactly one block, and a tour's moves inside a block B, with its
//! excursions out of B left out, form a closed walk of B that visits every cell of B: an
//! excursion leaves B through a cut cell x and can only come back through x. So OPT is at least
//! the sum over the blocks of their OPTs, and the tours of the blocks, each spliced in where
//! the walk first reaches its cut cell, make a tour of exactly that length: **OPT is the sum of
//! the blocks' OPTs**, and a lower bound of each block adds up to one of the whole.
//!
//! This makes OPT exact for polygons far larger than one exact search can take, as long as
//! their blocks are small: the chained blocks of `grid/simple-7-6@1` and `grid/simple-search`,
//! corridors, mazes.

use super::graph::{Graph, NONE};
use super::{Certificate, OptError, ProofLimit, certify_whole};
use crate::grid::{Cell, Dir, Polygon};

/// The blocks of the connected graph `g`, found by a depth-first search from `root`: each as
/// its cells, the first being the block's cell nearest the root (its *attachment*: a cut cell,
/// or the root). Iterative (maps of 100 000 cells would overflow the call stack).
pub(crate) fn blocks(g: &Graph, root: u32) -> Vec<Vec<u32>> {
    let n = g.len();
    let mut disc = vec![NONE; n];
    let mut low = vec![0u32; n];
    let mut time = 0u32;
    let mut found = Vec::new();
    // Cells discovered and not yet assigned to a block, in discovery order.
    let mut pending: Vec<u32> = Vec::new();
    let mut stack: Vec<(u32, u8)> = vec![(root, 0)];
    disc[root as usize] = time;
    low[root as usize] = time;
    time += 1;
    pending.push(root);
    while let Some(&mut (v, ref mut next)) = stack.last_mut() {
        let vi = v as usize;
        if (*next as usize) < 4 {
            let w = g.adj[vi][*next as usize];
            *next += 1;
            if w == NONE {
                continue;
            }
            let wi = w as usize;
            if disc[wi] == NONE {
                disc[wi] = time;
                low[wi] = time;
                time += 1;
                pending.push(w);
                stack.push((w, 0));
            } else {
                low[vi] = low[vi].min(disc[wi]);
            }
            continue;
        }
        stack.pop();
        if let Some(&(u, _)) = stack.last() {
            let ui = u as usize;
            low[ui] = low[ui].min(low[vi]);
            if low[vi] >= disc[ui] {
                // v's subtree, down to v, hangs off u: with u it is one block.
                let mut block = vec![u];
                while let Some(x) = pending.pop() {
                    block.push(x);
                    if x == v {
                        break;
                    }
                }
                found.push(block);
            }
        }
    }
    found
}

/// The certificate of `p` from `start` assembled from certificates of its blocks, or `None`
/// when `p` is a single block (nothing to split) or not connected.
pub(crate) fn certify_by_blocks(
    p: &Polygon,
    start: Cell,
    limit: ProofLimit,
) -> Option<Result<Certificate, OptError>> {
    let g = Graph::new(p);
    let root = *g.index.get(&start)?;
    let found = blocks(&g, root);
    let reached: usize = found.iter().map(|b| b.len() - 1).sum::<usize>() + 1;
    if found.len() <= 1 || reached != g.len() {
        return None;
    }
    let mut length = 0;
    let mut lower_bound = 0;
    // Each block's tour from its attachment, and the blocks attached at each cell.
    let mut tours: Vec<Vec<Dir>> = Vec::with_capacity(found.len());
    let mut attached: Vec<Vec<usize>> = vec![Vec::new(); g.len()];
    for (i, block) in found.iter().enumerate() {
        let at = g.cells[block[0] as usize];
        let cert = if block.len() == 2 {
            // A single move there and back: OPT 2, exactly.
            let dir = Dir::between(at, g.cells[block[1] as usize])
                .expect("the two cells of a block are neighbours");
            Certificate {
                length: 2,
                lower_bound: 2,
                exact: true,
                witness: vec![dir, dir.reverse()],
            }
        } else {
            let piece = Polygon::new(block.iter().map(|&v| g.cells[v as usize]));
            match certify_whole(&piece, at, limit) {
                Ok(c) => c,
                Err(e) => return Some(Err(e)),
            }
        };
        length += cert.length;
        lower_bound += cert.lower_bound;
        tours.push(cert.witness);
        attached[block[0] as usize].push(i);
    }
    // Walk the blocks at the root; on first reaching a cell, walk the blocks attached there
    // before going on (an explicit stack: the block tree of a corridor is as deep as it is
    // long).
    struct Frame {
        /// The cell the frame's blocks are attached at.
        cell: u32,
        /// Which of them is being walked.
        block: usize,
        /// How many moves of its tour are done.
        step: usize,
        /// Where the walk stands.
        at: Cell,
    }
    let mut witness = Vec::with_capacity(length as usize);
    let mut reached = vec![false; g.len()];
    reached[root as usize] = true;
    let mut stack = vec![Frame {
        cell: root,
        block: 0,
        step: 0,
        at: start,
    }];
    while let Some(top) = stack.last_mut() {
        let blocks_here = &attached[top.cell as usize];
        let Some(&b) = blocks_here.get(top.block) else {
            stack.pop();
            continue;
        };
        let Some(&dir) = tours[b].get(top.step) else {
            top.block += 1;
            top.step = 0;
            continue;
        };
        top.step += 1;
        top.at = top.at.step(dir);
        witness.push(dir);
        let at = top.at;
        let w = g.index[&at];
        if !reached[w as usize] {
            reached[w as usize] = true;
            if !attached[w as usize].is_empty() {
                stack.push(Frame {
                    cell: w,
                    block: 0,
                    step: 0,
                    at,
                });
            }
        }
    }
    Some(Ok(Certificate {
        length,
        lower_bound,
        exact: lower_bound == length,
        witness,
    }))
}
