//! A static k-d tree for exact k-nearest-neighbour queries that fill a
//! caller's buffer: built once by median splits (`select_nth_unstable`, no
//! sort), queried depth first, nearest side first, allocating nothing.
//!
//! The tree is implicit: node `i`'s children are `2i + 1` and `2i + 2`, a
//! node's rows are the contiguous range it was split from (the split falls
//! at the middle of the range, so the ranges follow from the root's), and
//! only each inner node's split dimension and value are stored. Every leaf
//! sits at the same depth and holds at most the leaf size of points. The
//! points themselves are not the tree's: the index keeps them in leaf order
//! (the tree's `order`), so that a leaf scan reads one run of memory, and
//! hands them to every search along with each one's training row.
//!
//! A subtree is skipped only when a lower bound on the distance of every
//! point in it exceeds the distance of the current k-th best by more than
//! [`SLACK`]: the bound is the sum over dimensions of the squared gap between
//! the query and the cell (Arya and Mount's incremental distance), and the
//! slack covers its rounding, so a point that would enter the k best, ties
//! by index included, is never skipped and the tree returns what the linear
//! scan returns, bit for bit.
//!
//! A leaf is also skipped when the bounding box of its own points lies
//! farther than the k-th best. A cell is bounded only by the splits above
//! it, and where the points lie on a few curves through the space (a
//! trajectory's tip with its motion: six inputs that vary together) most
//! of a cell is empty, so its bound says little. The box's bound needs no
//! slack: each coordinate's gap is the rounded difference to the box's
//! edge, never larger than the rounded difference to a point beyond that
//! edge, and squares and sums round monotonically, so it never exceeds the
//! distance the scan computes for any point in the box.

use super::huge::Huge;
use super::{Best, Neighbour, dist_sq};

/// The relative margin by which a cell's lower bound must exceed the k-th
/// best distance before the cell is skipped. The bound is a sum of at most
/// [`super::MAX_TREE_DIM`] squares updated once per level, so its rounding
/// error is a few dozen units in the last place; this is far above that and
/// far below any gap that would make the skip worth anything.
const SLACK: f64 = 1e-9;

/// One inner node: the value and the dimension it splits at, side by side
/// so that a step of the descent reads one cache line, not one per array.
#[derive(Debug, Clone, Copy)]
pub(super) struct Split {
    value: f64,
    dim: u32,
}

/// The bounding box of one leaf's points, `[min, max]` per coordinate.
pub(super) type LeafBox<const D: usize> = [[f64; D]; 2];

/// A k-d tree over points of `D` coordinates.
#[derive(Debug, Clone)]
pub(super) struct KdTree<const D: usize> {
    /// The inner nodes, in heap order.
    splits: Huge<Split>,
    /// The depth of every leaf (0 when the root is a leaf).
    levels: u32,
    /// The bounding box of each leaf's points, leaves in order (an empty
    /// leaf's is inverted, `[inf, -inf]`).
    boxes: Huge<LeafBox<D>>,
}

/// A tree as [`KdTree::build`] makes it, before its arrays are packed.
pub(super) struct Built<const D: usize> {
    pub splits: Vec<Split>,
    pub levels: u32,
    pub boxes: Vec<LeafBox<D>>,
    /// The leaf order: the training row of each position, which
    /// [`KdTree::k_nearest_into`] expects its points in.
    pub order: Vec<u32>,
}

impl<const D: usize> KdTree<D> {
    /// A built tree whose arrays the index has packed where it keeps them.
    pub fn new(levels: u32, splits: Huge<Split>, boxes: Huge<LeafBox<D>>) -> Self {
        Self {
            splits,
            levels,
            boxes,
        }
    }

    /// Builds the tree over `rows` (each `D` long, finite, at most `u32::MAX`
    /// of them), with at most `leaf_size` (>= 1) points per leaf; with
    /// `pool`, large ranges split on rayon's pool too (the same tree).
    pub fn build<'a>(
        rows: impl ExactSizeIterator<Item = &'a [f64]>,
        leaf_size: usize,
        pool: bool,
    ) -> Built<D> {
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
        let mut found = Vec::with_capacity(inner);
        // Asked before any split: on a pool of one thread a join only hands
        // the work to that thread and back (waking it, from outside the pool).
        let pool = pool && rayon::current_num_threads() > 1;
        split_subtree(&mut entries, 0, levels, pool, &mut found);
        let mut splits = vec![Split { value: 0.0, dim: 0 }; inner];
        for (node, split) in found {
            splits[node] = split;
        }
        // Every leaf's range, in order: each range split at its middle.
        let mut ranges = vec![(0usize, n)];
        for _ in 0..levels {
            ranges = ranges
                .iter()
                .flat_map(|&(start, end)| {
                    let mid = start + (end - start) / 2;
                    [(start, mid), (mid, end)]
                })
                .collect();
        }
        let boxes = ranges
            .iter()
            .map(|&(start, end)| {
                let mut b = [[f64::INFINITY; D], [f64::NEG_INFINITY; D]];
                for (p, _) in &entries[start..end] {
                    for j in 0..D {
                        b[0][j] = b[0][j].min(p[j]);
                        b[1][j] = b[1][j].max(p[j]);
                    }
                }
                b
            })
            .collect();
        let order = entries.iter().map(|e| e.1).collect();
        Built {
            splits,
            levels,
            boxes,
            order,
        }
    }

    /// Writes the `out.len()` nearest points to `query` into `out`, nearest
    /// first, ties by lower index; `1 <= out.len() <= n`. `points` are the
    /// `n` points in the leaf order [`Self::build`] returned (row-major,
    /// `D` values each), `rows` that order itself.
    #[inline]
    pub fn k_nearest_into(
        &self,
        points: &[f64],
        rows: &[u32],
        query: &[f64],
        out: &mut [Neighbour],
    ) {
        let (points, _) = points.as_chunks::<D>();
        let search = Search {
            splits: &self.splits,
            boxes: &self.boxes,
            levels: self.levels,
            points,
            rows,
        };
        let mut q = [0.0; D];
        q.copy_from_slice(query);
        let mut best = Best::new(out);
        let mut gap = [0.0; D];
        search.node(0, 0, points.len(), 0, &q, &mut gap, 0.0, &mut best);
    }
}

/// What one query reads, gathered so the recursion passes one pointer.
struct Search<'a, const D: usize> {
    splits: &'a [Split],
    boxes: &'a [LeafBox<D>],
    levels: u32,
    points: &'a [[f64; D]],
    rows: &'a [u32],
}

impl<const D: usize> Search<'_, D> {
    /// Searches node `node` (positions `start..end`, at `depth`), whose cell
    /// lies at least `bound` (squared) from the query, `gap[j]` being the
    /// query's distance to the cell along dimension `j`.
    #[allow(clippy::too_many_arguments)]
    fn node(
        &self,
        node: usize,
        start: usize,
        end: usize,
        depth: u32,
        q: &[f64; D],
        gap: &mut [f64; D],
        bound: f64,
        best: &mut Best,
    ) {
        if depth == self.levels {
            self.leaf(node - self.splits.len(), start, end, q, best);
            return;
        }
        let split = self.splits[node];
        let dim = split.dim as usize;
        let diff = q[dim] - split.value;
        let mid = start + (end - start) / 2;
        let (left, right) = (2 * node + 1, 2 * node + 2);
        let ((near, ns, ne), (far, fs, fe)) = if diff < 0.0 {
            ((left, start, mid), (right, mid, end))
        } else {
            ((right, mid, end), (left, start, mid))
        };
        if depth + 1 == self.levels {
            // Both leaves are asked for at once, so their lines arrive side
            // by side rather than one miss after the other: the near one is
            // scanned next, the far one after it if at all.
            let inner = self.splits.len();
            self.prefetch_leaf(near - inner, ns, ne);
            self.prefetch_leaf(far - inner, fs, fe);
        }
        self.node(near, ns, ne, depth + 1, q, gap, bound, best);
        let old = gap[dim];
        let far_bound = bound - old * old + diff * diff;
        let worst = best.worst();
        if far_bound <= worst + worst * SLACK {
            gap[dim] = diff;
            self.node(far, fs, fe, depth + 1, q, gap, far_bound, best);
            gap[dim] = old;
        }
    }

    /// Hints the cache to fetch leaf `leaf`'s box and its points at
    /// positions `start..end`; a hint only, which changes no result.
    #[inline(always)]
    fn prefetch_leaf(&self, leaf: usize, start: usize, end: usize) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            const LINE: usize = 64;
            let fetch = |bytes: &[u8]| {
                for off in (0..bytes.len()).step_by(LINE) {
                    // SAFETY: a prefetch reads nothing and faults on no
                    // address; this one is inside `bytes` anyway.
                    unsafe { _mm_prefetch::<_MM_HINT_T0>(bytes.as_ptr().add(off).cast()) };
                }
            };
            let as_bytes = |v: &[f64]| {
                // SAFETY: f64s are plain bytes, and the view ends with `v`.
                unsafe {
                    std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), std::mem::size_of_val(v))
                }
            };
            if let Some(b) = self.boxes.get(leaf) {
                fetch(as_bytes(b.as_flattened()));
            }
            fetch(as_bytes(self.points[start..end].as_flattened()));
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (leaf, start, end);
    }

    /// Offers the points at positions `start..end` (leaf `leaf`) to `out`,
    /// unless the leaf's box lies beyond the k-th best. A point
    /// farther than the k-th best cannot enter, ties by index included,
    /// so only the points at most that far pay for reading their row and
    /// for the insertion.
    #[inline]
    fn leaf(&self, leaf: usize, start: usize, end: usize, q: &[f64; D], best: &mut Best) {
        let mut worst = best.worst();
        // `max` of the two gaps and zero: at most one is positive, since
        // `lo <= hi` (an empty leaf's inverted box gives an infinite bound).
        let [lo, hi] = &self.boxes[leaf];
        let mut bound = 0.0;
        for j in 0..D {
            let gap = (lo[j] - q[j]).max(q[j] - hi[j]).max(0.0);
            bound += gap * gap;
        }
        if bound > worst {
            return;
        }
        for (slot, p) in (start..end).zip(&self.points[start..end]) {
            let dist_sq = dist_sq(q, p);
            if dist_sq <= worst {
                best.offer(Neighbour {
                    dist_sq,
                    index: self.rows[slot] as usize,
                    slot,
                });
                worst = best.worst();
            }
        }
    }
}

/// Points sampled per range to choose its split dimension.
const SPREAD_SAMPLE: usize = 128;

/// Ranges of at least this many points split their two halves in
/// parallel: below, a task costs more than the half it would take over.
const PARALLEL_SPLIT: usize = 4096;

/// Splits `entries`, node `node`'s range, at its middle along its widest
/// dimension, then each half as the node's children, down `levels` more
/// levels, pushing each inner node's split beside its heap index. The
/// halves are disjoint, so splitting them in parallel gives the points
/// the same order, and the tree the same splits, as in sequence: splitting
/// each range at its middle keeps all leaves at the same depth.
fn split_subtree<const D: usize>(
    entries: &mut [([f64; D], u32)],
    node: usize,
    levels: u32,
    pool: bool,
    found: &mut Vec<(usize, Split)>,
) {
    if levels == 0 {
        return;
    }
    let mid = entries.len() / 2;
    let dim = widest_dimension(entries);
    if mid > 0 {
        entries.select_nth_unstable_by(mid, |a, b| a.0[dim].total_cmp(&b.0[dim]));
    }
    // Every point left of `mid` is at most, every point from `mid` on at
    // least, this value along `dim`.
    found.push((
        node,
        Split {
            value: entries.get(mid).map_or(0.0, |e| e.0[dim]),
            dim: dim as u32,
        },
    ));
    let big = pool && entries.len() >= PARALLEL_SPLIT;
    let (left, right) = entries.split_at_mut(mid);
    let (l, r) = (2 * node + 1, 2 * node + 2);
    if big {
        let mut right_found = Vec::new();
        rayon::join(
            || split_subtree(left, l, levels - 1, pool, found),
            || split_subtree(right, r, levels - 1, pool, &mut right_found),
        );
        found.append(&mut right_found);
    } else {
        split_subtree(left, l, levels - 1, pool, found);
        split_subtree(right, r, levels - 1, pool, found);
    }
}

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
