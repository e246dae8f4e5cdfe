//! Exact k-nearest-neighbour search over a fixed set of points, allocation-free
//! per query: a k-d tree (`kdtree`) for 1 to [`MAX_TREE_DIM`] dimensions, a
//! linear scan beyond that, and the linear scan kept public as the oracle.
//! Shared by the KNN regressor, LWR and the novelty scores (distance to the
//! nearest training input).
//!
//! The tree is this crate's own rather than kiddo's: kiddo 6's `nearest_n`
//! returns a fresh `Vec` on every call, which a 1 kHz control loop cannot
//! afford, and its allocation-free alternatives (a nearest-one search, then
//! every point within a ball guessed to hold k) cost two descents and scan
//! every point of every leaf the guessed ball touches, which on the slow,
//! dense sweeps of the collection protocols is several times the work of a
//! best-first k-nearest search. The tree searches into a caller-owned sorted
//! buffer of length k; distances are computed with the same formula as the
//! linear scan and ties go to the lower training-row index, so the tree and
//! the scan return the same neighbours bit for bit.

mod huge;
mod kdtree;

use std::sync::Arc;

use huge::Huge;
use kdtree::KdTree;

/// Points per leaf: small enough that a query scans few points beyond its
/// k nearest, large enough that the descent to a leaf stays short.
pub const LEAF_SIZE: usize = 32;

use crate::learn::data::{DataError, check_matrix, check_width};
use crate::matrix::RowMatrix;

/// The k up to which a query's caller keeps its neighbours in a buffer of
/// this many entries rather than one of its learner's largest k: every
/// entry of the buffer is written before the search (64 of them for KNN,
/// 256 for LWR), where the search itself writes about k.
pub const SMALL_K: usize = 32;

/// Runs `f` on a stack buffer of `k` empty neighbours (`1 <= k <= MAX`),
/// allocating nothing. Only the buffer the k needs is set up: filling the
/// largest would cost a small-k query more stores than its search makes.
#[inline(always)]
pub fn with_neighbours<const MAX: usize, R>(k: usize, f: impl FnOnce(&mut [Neighbour]) -> R) -> R {
    if k <= SMALL_K {
        let mut small = [Neighbour::EMPTY; SMALL_K];
        f(&mut small[..k])
    } else {
        let mut large = [Neighbour::EMPTY; MAX];
        f(&mut large[..k])
    }
}

/// Input dimensions from 1 up to this many are searched with a k-d tree; more
/// dimensions fall back to a linear scan (k-d trees lose their edge there anyway).
pub const MAX_TREE_DIM: usize = 8;

/// One neighbour: the squared Euclidean distance, the training-row index
/// and the point's slot, its position in the index's leaf order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    pub dist_sq: f64,
    pub index: usize,
    /// Where the point sits in [`NeighbourIndex::leaf_points`], and its
    /// row in any matrix put in the same order by
    /// [`NeighbourIndex::in_leaf_order`]: a query's neighbours mostly share
    /// a few leaves, so data read by slot lies in a few runs of memory,
    /// where read by `index` it lies scattered through the training rows.
    pub slot: usize,
}

impl Neighbour {
    /// Placeholder for buffers before a query fills them.
    pub const EMPTY: Neighbour = Neighbour {
        dist_sq: f64::INFINITY,
        index: usize::MAX,
        slot: usize::MAX,
    };

    /// Nearer, or as near with a lower index.
    #[inline]
    fn before(&self, other: &Neighbour) -> bool {
        self.dist_sq < other.dist_sq || (self.dist_sq == other.dist_sq && self.index < other.index)
    }
}

/// Why an index could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IndexError {
    #[error("cannot index zero points: give at least one training row")]
    Empty,
    #[error(transparent)]
    Data(#[from] DataError),
    #[error("{n_rows} points exceed the k-d tree's limit of {limit} rows")]
    TooManyRows { n_rows: usize, limit: usize },
}

macro_rules! trees {
    ($($variant:ident => $dim:literal),* $(,)?) => {
        /// The k-d tree, monomorphised on the input dimension.
        #[derive(Debug, Clone)]
        enum Tree {
            $($variant(KdTree<$dim>),)*
            Linear,
        }

        impl Tree {
            /// The tree, the points in its leaf order and that order (the
            /// given order for the linear fallback), the search's arrays
            /// packed into one region ([`huge`]).
            fn build(
                points: &RowMatrix,
                leaf_size: usize,
                pool: bool,
            ) -> (Tree, Huge<f64>, Huge<u32>) {
                match points.n_cols() {
                    $($dim => {
                        let b = KdTree::<$dim>::build(points.rows(), leaf_size, pool);
                        let (p, r, s, x) = huge::pack4_gathered(
                            points.as_slice(),
                            $dim,
                            b.order,
                            b.splits,
                            b.boxes,
                        );
                        (Tree::$variant(KdTree::new(b.levels, s, x)), p, r)
                    })*
                    _ => {
                        let order: Vec<u32> = (0..points.n_rows() as u32).collect();
                        let (p, r, _, _) =
                            huge::pack4::<f64, u32, u8, u8>(points.as_slice(), &order, &[], &[]);
                        (Tree::Linear, p, r)
                    }
                }
            }

            /// False when this tree is the linear fallback (`out` untouched).
            #[inline]
            fn k_nearest_into(
                &self,
                points: &[f64],
                rows: &[u32],
                query: &[f64],
                out: &mut [Neighbour],
            ) -> bool {
                match self {
                    $(Tree::$variant(tree) => {
                        tree.k_nearest_into(points, rows, query, out);
                        true
                    })*
                    Tree::Linear => false,
                }
            }
        }
    };
}

trees!(D1 => 1, D2 => 2, D3 => 3, D4 => 4, D5 => 5, D6 => 6, D7 => 7, D8 => 8);

/// How a query's neighbours are found: through the tree (or the scan where
/// there is no tree), or always by the linear scan, the tree's oracle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Search {
    Tree,
    Scan,
}

/// Exact nearest-neighbour search over `n x d` points (rows are points).
///
/// Immutable once built; a clone shares every array with the original.
#[derive(Clone)]
pub struct NeighbourIndex {
    tree: Tree,
    /// The points in the tree's leaf order (the given order for the linear
    /// fallback), row-major: what a search reads, and what callers read by
    /// slot. Packed with `leaf_rows` and the tree's arrays.
    leaf_points: Huge<f64>,
    /// The training row of each slot.
    leaf_rows: Huge<u32>,
    /// The slot of each training row, for the scan oracle.
    row_slots: Arc<Vec<u32>>,
    points: RowMatrix,
}

/// Rows of a row-major matrix, borrowed: the index's points in leaf order
/// ([`NeighbourIndex::leaf_points`]) or any [`RowMatrix`].
#[derive(Debug, Clone, Copy)]
pub struct Rows<'a> {
    values: &'a [f64],
    n_cols: usize,
}

impl<'a> Rows<'a> {
    /// Row `i`, `n_cols()` values.
    #[inline]
    pub fn row(&self, i: usize) -> &'a [f64] {
        &self.values[i * self.n_cols..(i + 1) * self.n_cols]
    }

    pub fn n_cols(&self) -> usize {
        self.n_cols
    }

    pub fn n_rows(&self) -> usize {
        self.values.len().checked_div(self.n_cols).unwrap_or(0)
    }
}

impl<'a> From<&'a RowMatrix> for Rows<'a> {
    fn from(m: &'a RowMatrix) -> Self {
        Rows {
            values: m.as_slice(),
            n_cols: m.n_cols(),
        }
    }
}

impl std::fmt::Debug for NeighbourIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NeighbourIndex")
            .field("n_points", &self.points.n_rows())
            .field("dim", &self.points.n_cols())
            .field("tree", &!matches!(self.tree, Tree::Linear))
            .finish()
    }
}

#[inline]
fn dist_sq(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The k best neighbours seen so far, nearest first, in a caller's buffer of
/// length k >= 1: the first `filled` are candidates, the rest still
/// [`Neighbour::EMPTY`].
struct Best<'a> {
    out: &'a mut [Neighbour],
    filled: usize,
}

impl<'a> Best<'a> {
    fn new(out: &'a mut [Neighbour]) -> Self {
        debug_assert!(!out.is_empty());
        out.fill(Neighbour::EMPTY);
        Self { out, filled: 0 }
    }

    /// The k-th best distance (infinite until k candidates were taken).
    #[inline]
    fn worst(&self) -> f64 {
        self.out[self.out.len() - 1].dist_sq
    }

    /// Inserts `cand` if it is among the k best seen so far. The shift
    /// starts at the first empty entry, not the last: moving the empties
    /// along cost the first k candidates of a large k most of the search.
    #[inline]
    fn offer(&mut self, cand: Neighbour) {
        let k = self.out.len();
        if !cand.before(&self.out[k - 1]) {
            return;
        }
        let mut i = self.filled.min(k - 1);
        self.filled = (self.filled + 1).min(k);
        while i > 0 && cand.before(&self.out[i - 1]) {
            self.out[i] = self.out[i - 1];
            i -= 1;
        }
        self.out[i] = cand;
    }
}

impl NeighbourIndex {
    /// Indexes the rows of `points` (`n x d`, finite, n >= 1, d >= 1) on the
    /// calling thread: loading a model starts no threads.
    pub fn new(points: RowMatrix) -> Result<Self, IndexError> {
        Self::build(points, LEAF_SIZE, false)
    }

    /// [`new`](Self::new), splitting the tree's large ranges on rayon's pool
    /// as well (when it has more than one thread): a fit's index, where the
    /// tree is the fit's whole cost. The index is the same either way.
    pub fn on_pool(points: RowMatrix) -> Result<Self, IndexError> {
        Self::build(points, LEAF_SIZE, true)
    }

    /// [`new`](Self::new) with at most `leaf_size` (>= 1) points per leaf of
    /// the tree instead of [`LEAF_SIZE`]: the neighbours found are the same
    /// for every leaf size, only the time differs (the tests search deep
    /// trees of small data with it, the benches compare sizes).
    pub fn with_leaf_size(points: RowMatrix, leaf_size: usize) -> Result<Self, IndexError> {
        Self::build(points, leaf_size, false)
    }

    fn build(points: RowMatrix, leaf_size: usize, pool: bool) -> Result<Self, IndexError> {
        if points.n_rows() == 0 {
            return Err(IndexError::Empty);
        }
        if points.n_rows() > u32::MAX as usize {
            return Err(IndexError::TooManyRows {
                n_rows: points.n_rows(),
                limit: u32::MAX as usize,
            });
        }
        check_matrix("points", &points)?;
        let (tree, leaf_points, leaf_rows) = Tree::build(&points, leaf_size.max(1), pool);
        let mut row_slots = vec![0u32; leaf_rows.len()];
        for (slot, &row) in leaf_rows.iter().enumerate() {
            row_slots[row as usize] = slot as u32;
        }
        Ok(Self {
            tree,
            leaf_points,
            leaf_rows,
            row_slots: Arc::new(row_slots),
            points,
        })
    }

    /// The indexed points, `n x d`.
    pub fn points(&self) -> &RowMatrix {
        &self.points
    }

    /// The indexed points in leaf order: row [`Neighbour::slot`] is that
    /// neighbour's point, bit for bit the same as its row in
    /// [`points`](Self::points).
    pub fn leaf_points(&self) -> Rows<'_> {
        Rows {
            values: &self.leaf_points,
            n_cols: self.dim(),
        }
    }

    /// True when the search's arrays are in a mapping advised for huge
    /// pages (Linux, search arrays of a huge page, 2 MiB, or more) rather
    /// than on the heap.
    pub fn is_huge_page_backed(&self) -> bool {
        self.leaf_points.is_mapped()
    }

    /// The rows of `m` (one per indexed point, in the order the points were
    /// given) reordered so that row [`Neighbour::slot`] is the neighbour's:
    /// a model keeps its training outputs this way to read them where its
    /// neighbours' points were read.
    pub fn in_leaf_order(&self, m: &RowMatrix) -> RowMatrix {
        assert_eq!(m.n_rows(), self.len(), "one row per indexed point");
        permute_rows(m, &self.leaf_rows)
    }

    pub fn dim(&self) -> usize {
        self.points.n_cols()
    }

    pub fn len(&self) -> usize {
        self.points.n_rows()
    }

    /// Always false: an index holds at least one point.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// True when `other` is this index or a clone of it: the two read the
    /// same arrays, not copies.
    pub fn shares_arrays_with(&self, other: &NeighbourIndex) -> bool {
        self.leaf_points.as_ptr() == other.leaf_points.as_ptr()
    }

    /// True when queries go through a k-d tree rather than the linear scan.
    pub fn uses_tree(&self) -> bool {
        !matches!(self.tree, Tree::Linear)
    }

    /// The nearest point to `query` (`len == dim()`); ties go to the lower index.
    pub fn nearest(&self, query: &[f64]) -> Neighbour {
        let mut best = [Neighbour::EMPTY];
        self.k_nearest_into(query, &mut best);
        best[0]
    }

    /// Writes the `out.len()` nearest points to `query`, nearest first, ties
    /// broken by lower index. `query.len() == dim()`, `1 <= out.len() <= len()`.
    /// Allocates nothing.
    pub fn k_nearest_into(&self, query: &[f64], out: &mut [Neighbour]) {
        debug_assert_eq!(query.len(), self.dim());
        if out.is_empty() {
            return;
        }
        if !self
            .tree
            .k_nearest_into(&self.leaf_points, &self.leaf_rows, query, out)
        {
            self.k_nearest_linear_into(query, out);
        }
    }

    /// The `out.len()` nearest points to `query` by `search`: the one step
    /// that gathers neighbours for the KNN and LWR predictions, their
    /// variances and their oracles. Same contract as [`Self::k_nearest_into`].
    #[inline]
    pub fn gather(&self, query: &[f64], out: &mut [Neighbour], search: Search) {
        match search {
            Search::Tree => self.k_nearest_into(query, out),
            Search::Scan => self.k_nearest_linear_into(query, out),
        }
    }

    /// Refuses a batch of queries of the wrong width or with a non-finite
    /// value, naming its row and column.
    pub fn check_queries(&self, queries: &RowMatrix) -> Result<(), DataError> {
        check_width("queries", queries, self.dim())?;
        check_matrix("queries", queries)
    }

    /// The linear-scan oracle for [`Self::k_nearest_into`]: same contract, same
    /// tie-breaking, O(n) per query.
    pub fn k_nearest_linear_into(&self, query: &[f64], out: &mut [Neighbour]) {
        if out.is_empty() {
            return;
        }
        let mut best = Best::new(out);
        for (i, row) in self.points.rows().enumerate() {
            best.offer(Neighbour {
                dist_sq: dist_sq(query, row),
                index: i,
                slot: self.row_slots[i] as usize,
            });
        }
    }
}

/// The rows of `m` in the order `rows` names them.
fn permute_rows(m: &RowMatrix, rows: &[u32]) -> RowMatrix {
    let mut v = Vec::with_capacity(rows.len() * m.n_cols());
    for &r in rows {
        v.extend_from_slice(m.row(r as usize));
    }
    RowMatrix::from_vec(rows.len(), m.n_cols(), v).expect("rows built to width")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tree and the linear scan give the same `k` neighbours of `q`.
    fn assert_tree_matches_scan(idx: &NeighbourIndex, q: &[f64], k: usize) {
        let mut a = vec![Neighbour::EMPTY; k];
        let mut b = vec![Neighbour::EMPTY; k];
        idx.k_nearest_into(q, &mut a);
        idx.k_nearest_linear_into(q, &mut b);
        assert_eq!(a, b, "query {q:?}, k {k}");
        for n in &a {
            assert_eq!(idx.leaf_points().row(n.slot), idx.points().row(n.index));
        }
    }

    /// The tree's halves split in parallel above a size: the leaf order, and
    /// so every search, is the same on one thread as on several, on a size
    /// whose halves split in parallel several levels down.
    #[test]
    fn the_build_is_the_same_on_one_thread_and_on_several() {
        let n = 20_011;
        let pts = RowMatrix::from_vec(
            n,
            3,
            (0..3 * n)
                .map(|i| ((i * 7919) % 10_007) as f64 / 97.0)
                .collect(),
        )
        .unwrap();
        let pool = |t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
        };
        let build = |t| pool(t).install(|| NeighbourIndex::on_pool(pts.clone()).unwrap());
        let (one, two) = (build(1), build(2));
        assert_eq!(one.leaf_rows[..], two.leaf_rows[..]);
        let (mut a, mut b) = ([Neighbour::EMPTY; 5], [Neighbour::EMPTY; 5]);
        for i in (0..n).step_by(997) {
            let q = pts.row(i);
            one.k_nearest_into(q, &mut a);
            two.k_nearest_into(q, &mut b);
            assert_eq!(a, b);
            assert_tree_matches_scan(&two, q, 5);
        }
    }

    /// A matrix put in leaf order is read at a neighbour's slot where the
    /// original is read at its index, for the tree and for the scan.
    #[test]
    fn rows_in_leaf_order_are_found_at_the_slot() {
        for d in [2, 9] {
            let pts = RowMatrix::from_vec(
                60,
                d,
                (0..60 * d).map(|i| ((i * 37) % 101) as f64).collect(),
            )
            .unwrap();
            let labels = RowMatrix::from_vec(60, 1, (0..60).map(f64::from).collect()).unwrap();
            let idx = NeighbourIndex::with_leaf_size(pts, 4).unwrap();
            let by_slot = idx.in_leaf_order(&labels);
            let mut out = [Neighbour::EMPTY; 7];
            idx.k_nearest_into(&vec![50.0; d], &mut out);
            for n in out {
                assert_eq!(by_slot.row(n.slot), labels.row(n.index));
            }
        }
    }

    fn grid() -> RowMatrix {
        let mut rows = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                rows.push([i as f64, j as f64, 0.5 * i as f64]);
            }
        }
        RowMatrix::from_rows(3, &rows).unwrap()
    }

    #[test]
    fn tree_and_scan_agree_on_a_grid_with_ties() {
        let idx = NeighbourIndex::new(grid()).unwrap();
        assert!(idx.uses_tree());
        for q in [[4.5, 4.5, 2.25], [0.0, 0.0, 0.0], [20.0, -3.0, 1.0]] {
            for k in [1, 2, 4, 7, 100] {
                assert_tree_matches_scan(&idx, &q, k);
            }
        }
    }

    #[test]
    fn tree_and_scan_agree_on_curves_and_far_queries() {
        // Points on 12 circles, as the paper's collection protocol produces,
        // queried between the circles and far outside them.
        let rows: Vec<[f64; 3]> = (0..1200)
            .map(|i| {
                let r = 0.2 + 0.1 * (i / 100) as f64;
                let phi = i as f64 * 0.0628;
                [0.05 * (i / 100) as f64, r * phi.cos(), r * phi.sin()]
            })
            .collect();
        let idx = NeighbourIndex::new(RowMatrix::from_rows(3, &rows).unwrap()).unwrap();
        for t in 0..40 {
            let t = t as f64 * 0.41;
            let scale = if t > 8.0 { 30.0 } else { 0.9 };
            let q = [scale * t.sin(), scale * (1.3 * t).cos(), 0.7 * t.cos()];
            for k in [1, 2, 5, 64] {
                assert_tree_matches_scan(&idx, &q, k);
            }
        }
    }

    /// A tip on a trajectory with its motion over ten steps, as a history
    /// model's six inputs: the points lie on curves, most of every cell is
    /// empty and leaves are skipped by their points' boxes; queried on the
    /// points, between them and beside the curves, at several leaf sizes.
    #[test]
    fn tree_and_scan_agree_on_a_trajectory_with_its_motion() {
        let tip = |i: usize| {
            let t = i as f64 * 0.013;
            let r = 0.4 + 0.3 * (0.21 * t).sin();
            [r * t.cos(), r * (1.7 * t).sin(), 0.2 * (0.5 * t).cos()]
        };
        let rows: Vec<[f64; 6]> = (10..4000)
            .map(|i| {
                let (a, b) = (tip(i), tip(i - 10));
                [a[0], a[1], a[2], a[0] - b[0], a[1] - b[1], a[2] - b[2]]
            })
            .collect();
        for leaf in [1, 4, 32] {
            let idx = NeighbourIndex::with_leaf_size(RowMatrix::from_rows(6, &rows).unwrap(), leaf)
                .unwrap();
            for i in (0..rows.len()).step_by(97) {
                let mut near = rows[i];
                near[3] += 0.003 * (i % 7) as f64 - 0.01;
                near[0] -= 0.002;
                for q in [rows[i], near] {
                    for k in [1, 4, 24] {
                        assert_tree_matches_scan(&idx, &q, k);
                    }
                }
            }
        }
    }

    /// Uniform in a cube: volume-filling data, queried inside, at a corner
    /// and outside.
    #[test]
    fn tree_and_scan_agree_through_a_volume() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let cube: Vec<[f64; 3]> = (0..5000)
            .map(|_| std::array::from_fn(|_| rng.random_range(0.0..16.0)))
            .collect();
        let idx = NeighbourIndex::new(RowMatrix::from_rows(3, &cube).unwrap()).unwrap();
        for q in [[7.5, 7.5, 7.5], [0.1, 15.0, 3.3], [-9.0, 30.0, 8.0]] {
            for k in [1, 24, 200] {
                assert_tree_matches_scan(&idx, &q, k);
            }
        }
    }

    /// Slow sweeps as the collection protocols record them: runs of
    /// repeated rows, points sharing a coordinate (ties at the splits) and
    /// rows on a grid, where many neighbours are at exactly the same
    /// distance; every leaf size down to one point per leaf (a deep tree of
    /// small data, empty leaves included) returns the scan's neighbours.
    #[test]
    fn every_leaf_size_agrees_with_the_scan_on_repeated_and_tied_rows() {
        let mut rows: Vec<[f64; 2]> = Vec::new();
        for i in 0..40 {
            let x = (i / 4) as f64 * 0.5;
            rows.push([x, 1.0]);
            rows.push([x, (i % 3) as f64]);
        }
        for i in 0..7 {
            rows.push([1.0, i as f64 * 0.25]);
        }
        let points = RowMatrix::from_rows(2, &rows).unwrap();
        for leaf in [1, 2, 3, 5, 16, 200] {
            let idx = NeighbourIndex::with_leaf_size(points.clone(), leaf).unwrap();
            for q in [
                [1.0, 1.0],
                [0.75, 0.5],
                [2.25, 2.0],
                [-3.0, 1.0],
                [9.0, 9.0],
            ] {
                for k in [1, 2, 3, 8, 17, rows.len()] {
                    assert_tree_matches_scan(&idx, &q, k);
                }
            }
        }
    }

    proptest::proptest! {
        /// Random small point sets on a coarse lattice (so duplicates and
        /// equal distances are common), any leaf size, any k: the tree's
        /// neighbours are the scan's, in the same order.
        #[test]
        fn the_tree_finds_what_the_scan_finds(
            cells in proptest::collection::vec((0i8..6, 0i8..6, 0i8..4), 1..120),
            leaf in 1usize..20,
            k_frac in 0.0f64..1.0,
            q in (-2i8..8, -2i8..8, -2i8..6),
        ) {
            let rows: Vec<[f64; 3]> = cells
                .iter()
                .map(|&(a, b, c)| [f64::from(a) * 0.5, f64::from(b) * 0.5, f64::from(c) * 0.5])
                .collect();
            let idx =
                NeighbourIndex::with_leaf_size(RowMatrix::from_rows(3, &rows).unwrap(), leaf).unwrap();
            let k = 1 + (k_frac * (rows.len() - 1) as f64) as usize;
            let q = [f64::from(q.0) * 0.25, f64::from(q.1) * 0.25, f64::from(q.2) * 0.25];
            assert_tree_matches_scan(&idx, &q, k);
        }
    }

    #[test]
    fn identical_points_are_all_found() {
        let pts = RowMatrix::from_rows(2, &vec![[1.0, 1.0]; 50]).unwrap();
        let idx = NeighbourIndex::new(pts).unwrap();
        let mut out = vec![Neighbour::EMPTY; 50];
        idx.k_nearest_into(&[1.0, 1.0], &mut out);
        let idxs: Vec<usize> = out.iter().map(|n| n.index).collect();
        assert_eq!(idxs, (0..50).collect::<Vec<_>>());
        assert!(out.iter().all(|n| n.dist_sq == 0.0));
    }

    #[test]
    fn high_dimensions_fall_back_to_the_scan() {
        let pts = RowMatrix::from_vec(3, 9, (0..27).map(f64::from).collect()).unwrap();
        let idx = NeighbourIndex::new(pts).unwrap();
        assert!(!idx.uses_tree());
        let n = idx.nearest(&[9.0; 9]);
        assert_eq!(n.index, 1);
    }

    #[test]
    fn non_finite_points_are_refused_with_their_position() {
        let pts = RowMatrix::from_vec(2, 2, vec![0.0, 1.0, f64::NAN, 2.0]).unwrap();
        let err = NeighbourIndex::new(pts).unwrap_err();
        assert!(matches!(
            err,
            IndexError::Data(DataError::NonFinite {
                what: "points",
                row: 1,
                column: 0,
                ..
            })
        ));
    }
}
