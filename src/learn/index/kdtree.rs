//! A static k-d tree for exact k-nearest-neighbour queries that fill a
//! caller's buffer: built once by median splits (`select_nth_unstable`, no
//! sort), queried depth first, nearest side first, allocating nothing.
//!
//! The tree is implicit: node `i`'s children are `2i + 1` and `2i + 2`, a
//! node's rows are the contiguous range it was split from (the split falls
//! at the middle of the range, so the ranges follow from the root's), and
//! only each inner node's split dimension and value are stored. Every leaf
//! sits at the same depth and holds at most the leaf size of points, copied
//! side by side in leaf order so that a leaf scan reads one run of memory.
//!
//! A subtree is skipped only when a lower bound on the distance of every
//! point in it exceeds the distance of the current k-th best by more than
//! [`SLACK`]: the bound is the sum over dimensions of the squared gap between
//! the query and the cell (Arya and Mount's incremental distance), and the
//! slack covers its rounding, so a point that would enter the k best, ties
//! by index included, is never skipped and the tree returns what the linear
//! scan returns, bit for bit.

use super::{Neighbour, dist_sq, offer};

/// The relative margin by which a cell's lower bound must exceed the k-th
/// best distance before the cell is skipped. The bound is a sum of at most
/// [`super::MAX_TREE_DIM`] squares updated once per level, so its rounding
/// error is a few dozen units in the last place; this is far above that and
/// far below any gap that would make the skip worth anything.
const SLACK: f64 = 1e-9;

/// A k-d tree over points of `D` coordinates.
#[derive(Debug, Clone)]
pub(super) struct KdTree<const D: usize> {
    /// The points in leaf order, each with its training-row index.
    points: Vec<([f64; D], u32)>,
    /// Split dimension and value of each inner node, in heap order.
    split_dim: Vec<u8>,
    split_value: Vec<f64>,
    /// The depth of every leaf (0 when the root is a leaf).
    levels: u32,
}

impl<const D: usize> KdTree<D> {
    /// Builds the tree over `rows` (each `D` long, finite, at most `u32::MAX`
    /// of them), with at most `leaf_size` (>= 1) points per leaf.
    pub fn build<'a>(rows: impl ExactSizeIterator<Item = &'a [f64]>, leaf_size: usize) -> Self {
        let n = rows.len();
        let mut entries: Vec<([f64; D], u32)> = rows
            .enumerate()
            .map(|(i, r)| {
                let mut a = [0.0; D];
                a.copy_from_slice(r);
                (a, i as u32)
            })
            .collect();
        let mut levels = 0u32;
        while n.div_ceil(1 << levels) > leaf_size.max(1) {
            levels += 1;
        }
        let inner = (1usize << levels) - 1;
        let mut split_dim = vec![0u8; inner];
        let mut split_value = vec![0.0; inner];
        // Breadth first: node `i` at depth `l` covers the range its parent
        // gave it; splitting each range at its middle keeps all leaves at
        // the same depth and each range's bounds computable on the way down.
        let mut ranges = vec![(0usize, n)];
        let mut node = 0usize;
        for _ in 0..levels {
            let mut next = Vec::with_capacity(ranges.len() * 2);
            for &(start, end) in &ranges {
                let mid = start + (end - start) / 2;
                let slice = &mut entries[start..end];
                let dim = widest_dimension(slice);
                if mid > start {
                    slice.select_nth_unstable_by(mid - start, |a, b| a.0[dim].total_cmp(&b.0[dim]));
                }
                // Every point left of `mid` is at most, every point from
                // `mid` on at least, this value along `dim`.
                split_value[node] = entries.get(mid).map_or(0.0, |e| e.0[dim]);
                split_dim[node] = dim as u8;
                node += 1;
                next.push((start, mid));
                next.push((mid, end));
            }
            ranges = next;
        }
        Self {
            points: entries,
            split_dim,
            split_value,
            levels,
        }
    }

    /// Writes the `out.len()` nearest points to `query` into `out`, nearest
    /// first, ties by lower index; `1 <= out.len() <= n`.
    #[inline]
    pub fn k_nearest_into(&self, query: &[f64], out: &mut [Neighbour]) {
        let mut q = [0.0; D];
        q.copy_from_slice(query);
        out.fill(Neighbour::EMPTY);
        let mut gap = [0.0; D];
        self.search(0, 0, self.points.len(), 0, &q, &mut gap, 0.0, out);
    }

    /// Searches node `node` (rows `start..end`, at `depth`), whose cell lies
    /// at least `bound` (squared) from the query, `gap[j]` being the
    /// query's distance to the cell along dimension `j`.
    #[allow(clippy::too_many_arguments)]
    fn search(
        &self,
        node: usize,
        start: usize,
        end: usize,
        depth: u32,
        q: &[f64; D],
        gap: &mut [f64; D],
        bound: f64,
        out: &mut [Neighbour],
    ) {
        if depth == self.levels {
            for (p, id) in &self.points[start..end] {
                offer(
                    out,
                    Neighbour {
                        dist_sq: dist_sq(q, p),
                        index: *id as usize,
                    },
                );
            }
            return;
        }
        let dim = self.split_dim[node] as usize;
        let diff = q[dim] - self.split_value[node];
        let mid = start + (end - start) / 2;
        let (left, right) = (2 * node + 1, 2 * node + 2);
        let ((near, ns, ne), (far, fs, fe)) = if diff < 0.0 {
            ((left, start, mid), (right, mid, end))
        } else {
            ((right, mid, end), (left, start, mid))
        };
        self.search(near, ns, ne, depth + 1, q, gap, bound, out);
        let old = gap[dim];
        let far_bound = bound - old * old + diff * diff;
        let worst = out.last().map_or(f64::INFINITY, |n| n.dist_sq);
        if far_bound <= worst + worst * SLACK {
            gap[dim] = diff;
            self.search(far, fs, fe, depth + 1, q, gap, far_bound, out);
            gap[dim] = old;
        }
    }
}

/// Points sampled per range to choose its split dimension.
const SPREAD_SAMPLE: usize = 128;

/// The dimension along which `entries` spread most (the first of equals),
/// judged on at most [`SPREAD_SAMPLE`] of them evenly spaced in the range:
/// the split stays a median whatever dimension is chosen, so an estimate
/// only shapes the cells, and scanning every point of every range at every
/// level would cost the build as much as the median selections do.
fn widest_dimension<const D: usize>(entries: &[([f64; D], u32)]) -> usize {
    let mut lo = [f64::INFINITY; D];
    let mut hi = [f64::NEG_INFINITY; D];
    let step = entries.len().div_ceil(SPREAD_SAMPLE).max(1);
    for (p, _) in entries.iter().step_by(step) {
        for j in 0..D {
            lo[j] = lo[j].min(p[j]);
            hi[j] = hi[j].max(p[j]);
        }
    }
    let mut best = 0;
    for j in 1..D {
        if hi[j] - lo[j] > hi[best] - lo[best] {
            best = j;
        }
    }
    best
}
