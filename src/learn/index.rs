//! Exact k-nearest-neighbour search over a fixed set of points, allocation-free
//! per query: a kiddo k-d tree for 1 to [`MAX_TREE_DIM`] dimensions, a linear
//! scan beyond that, and the linear scan kept public as the oracle. Shared by
//! the KNN regressor and the ELM's novelty (distance to the nearest training
//! input).
//!
//! kiddo 6's `nearest_n` returns a fresh `Vec` on every call, which a 1 kHz
//! control loop cannot afford. Its radius query can instead *visit* every point
//! in a ball without materialising anything, so the k nearest are found with a
//! ball that is checked to hold at least k points. With `d1` the distance to the
//! nearest point (kiddo's allocation-free `nearest_one`) and `s` the typical
//! distance between neighbouring training points, the first ball has radius
//! `sqrt(d1^2 + (c f (k / 8)^g)^2)`: the k nearest of a query far outside the data lie on a
//! cap around the nearest point, whose extra distance grows with the square of
//! the cap's width, so a ball of `d1 + s` would sweep up a whole face of the
//! data. If fewer than k points are inside, the second term doubles and the ball
//! is searched again. `s` is the median distance from a sample
//! of training points to their nearest other point, so curves of densely
//! sampled points (the paper's collection protocol) get their own spacing
//! rather than the bounding box's; `f` is the same sample's median distance
//! to their 8th nearest other point and `g` how their distances grow with the
//! rank (about 1 along curves, 1/3 through a volume), so the first ball
//! holds about k points whatever the data fill; `c` is a margin.
//! Every point the tree scans costs time, so a ball several times too big
//! is what a query with many neighbours pays for most. The visited points go into a caller-owned
//! sorted buffer of length k. Distances are recomputed here, from the
//! coordinates the tree's leaves hold (exact copies of the rows),
//! with the same formula as the linear scan, and ties are broken by the lower
//! training-row index, so the tree and the scan return the same neighbours bit
//! for bit.

use kiddo::{Eytzinger, KdTree, SquaredEuclidean, VecOfArenas};

/// Points per leaf. kiddo's `ImmutableKdTree` is this tree with 32; 64 has
/// one level fewer to partition at build time without slowing the queries
/// on the paper's data, while 128 makes each leaf scan long enough to slow
/// them (the figures are in commit 81a8513, which chose 64).
const BUCKET: usize = 64;

/// The sampled rows' neighbours fetched at build time: the row itself and
/// its [`FAR`] nearest other points (the nearest gives the spacing, the
/// second and the last how fast the distances grow with the rank).
const SAMPLE_N: std::num::NonZeroUsize = std::num::NonZeroUsize::new(FAR + 1).unwrap();

/// The rank of the farther neighbour the growth of the distances is
/// measured at, from the second (not the first: along a curve the first two
/// lie one step away on either side, and the j-th at j / 2 steps).
const FAR: usize = 8;

/// The first ball's radius over the estimated distance of the k-th
/// neighbour: that distance varies from query to query, and a ball that
/// holds too few points is searched again at twice the radius.
const MARGIN: f64 = 1.25;

/// kiddo's immutable layout (Eytzinger-ordered stems, leaves in arenas)
/// with [`BUCKET`] points per leaf, for `D` input dimensions.
type TreeOf<const D: usize> =
    KdTree<f64, u32, Eytzinger, VecOfArenas<f64, u32, D, BUCKET>, D, BUCKET>;

use crate::learn::data::{DataError, check_matrix, check_width};
use crate::matrix::RowMatrix;

/// Input dimensions from 1 up to this many are searched with a k-d tree; more
/// dimensions fall back to a linear scan (k-d trees lose their edge there anyway).
pub const MAX_TREE_DIM: usize = 8;

/// One neighbour: the squared Euclidean distance and the training-row index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    pub dist_sq: f64,
    pub index: usize,
}

impl Neighbour {
    /// Placeholder for buffers before a query fills them.
    pub const EMPTY: Neighbour = Neighbour {
        dist_sq: f64::INFINITY,
        index: usize::MAX,
    };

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
    #[error("the k-d tree could not be built: {0}")]
    Construction(String),
}

macro_rules! trees {
    ($($variant:ident => $dim:literal),* $(,)?) => {
        /// The k-d tree, monomorphised on the input dimension kiddo needs at compile time.
        enum Tree {
            $($variant(TreeOf<$dim>),)*
            Linear,
        }

        impl Tree {
            fn build(points: &RowMatrix) -> Result<Tree, IndexError> {
                let err = |e: kiddo::kd_tree::ConstructionError| IndexError::Construction(e.to_string());
                Ok(match points.n_cols() {
                    $($dim => {
                        let rows: Vec<[f64; $dim]> = points
                            .rows()
                            .map(|r| {
                                let mut a = [0.0; $dim];
                                a.copy_from_slice(r);
                                a
                            })
                            .collect();
                        Tree::$variant(TreeOf::<$dim>::new_from_slice(&rows).map_err(err)?)
                    })*
                    _ => Tree::Linear,
                })
            }

            /// Calls `visit` with the index and the coordinates of every point
            /// within squared radius `radius_sq` of `query` (and possibly a few
            /// just outside it). The coordinates come from the tree's own leaves,
            /// which hold exact copies of the rows side by side, so the caller
            /// need not fetch each visited row from the training matrix (a cache
            /// miss per visited point, in training order). Returns false when
            /// this tree is the linear fallback.
            #[inline]
            fn visit_within(&self, query: &[f64], radius_sq: f64, visit: &mut impl FnMut(usize, &[f64])) -> bool {
                match self {
                    $(Tree::$variant(tree) => {
                        let mut q = [0.0; $dim];
                        q.copy_from_slice(query);
                        tree.query(&q)
                            .within::<SquaredEuclidean<f64>>(radius_sq)
                            .unsorted()
                            .with_points()
                            .visit(|hit| visit(hit.item as usize, &hit.point));
                        true
                    })*
                    Tree::Linear => false,
                }
            }

            /// The indices of the [`SAMPLE_N`] nearest points to `query`,
            /// nearest first (the first is `query` itself when it is a
            /// training point), by kiddo's own best-first search; fit-time
            /// only, as it allocates. None for the linear fallback.
            fn sample_neighbours(&self, query: &[f64]) -> Option<Vec<usize>> {
                match self {
                    $(Tree::$variant(tree) => {
                        let mut q = [0.0; $dim];
                        q.copy_from_slice(query);
                        Some(tree.query(&q)
                            .nearest_n::<SquaredEuclidean<f64>>(SAMPLE_N)
                            .execute()
                            .iter()
                            .map(|hit| hit.item as usize)
                            .collect())
                    })*
                    Tree::Linear => None,
                }
            }

            #[inline]
            fn near_one(&self, query: &[f64]) -> Option<usize> {
                match self {
                    $(Tree::$variant(tree) => {
                        let mut q = [0.0; $dim];
                        q.copy_from_slice(query);
                        Some(tree.query(&q).nearest_one::<SquaredEuclidean<f64>>().execute().item as usize)
                    })*
                    Tree::Linear => None,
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
pub struct NeighbourIndex {
    points: RowMatrix,
    tree: Tree,
    /// A positive length of the order of the distance between neighbouring
    /// points: the first guess for how far beyond the nearest point the k-th lies.
    spacing: f64,
    /// The typical distance from a training point to its [`FAR`]-th nearest
    /// other point, and how the distance to the j-th grows with j, as the
    /// exponent `g` of `j^g` (1 / the dimension the points fill: 1 along
    /// curves, 1/3 through a volume): the j-th lies about `far (j / FAR)^g` away.
    far: f64,
    growth: f64,
}

impl Clone for NeighbourIndex {
    /// kiddo's trees are not `Clone`, so the copy rebuilds its tree from the
    /// points, which were validated when this index was built.
    fn clone(&self) -> Self {
        let tree = Tree::build(&self.points).unwrap_or(Tree::Linear);
        Self {
            points: self.points.clone(),
            tree,
            spacing: self.spacing,
            far: self.far,
            growth: self.growth,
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

/// Inserts `cand` into `best` (sorted, `best.len()` = k, filled with
/// [`Neighbour::EMPTY`] at first) if it is among the k best seen so far.
#[inline]
fn offer(best: &mut [Neighbour], cand: Neighbour) {
    let Some(last) = best.last() else { return };
    if !cand.before(last) {
        return;
    }
    let mut i = best.len() - 1;
    while i > 0 && cand.before(&best[i - 1]) {
        best[i] = best[i - 1];
        i -= 1;
    }
    best[i] = cand;
}

impl NeighbourIndex {
    /// Indexes the rows of `points` (`n x d`, finite, n >= 1, d >= 1).
    pub fn new(points: RowMatrix) -> Result<Self, IndexError> {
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
        let tree = Tree::build(&points)?;
        let mut index = Self {
            spacing: bounding_box_spacing(&points),
            far: 0.0,
            growth: DEFAULT_GROWTH,
            points,
            tree,
        };
        let (spacing, reach) = index.sampled_spacing();
        index.spacing = spacing.unwrap_or(index.spacing);
        // Without a measured growth, the j-th is taken `spacing sqrt(j - 1)` away.
        (index.far, index.growth) =
            reach.unwrap_or((index.spacing * ((FAR - 1) as f64).sqrt(), DEFAULT_GROWTH));
        Ok(index)
    }

    /// The indexed points, `n x d`.
    pub fn points(&self) -> &RowMatrix {
        &self.points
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
        let k = out.len();
        if k == 0 {
            return;
        }
        let Some(first) = self.tree.near_one(query) else {
            self.k_nearest_linear_into(query, out);
            return;
        };
        let d1_sq = dist_sq(query, self.points.row(first));
        // The k-th nearest of a query inside the data lies about
        // `far (k / FAR)^growth` beyond the nearest; for a query far outside,
        // the k nearest lie on a cap around the nearest point whose extra
        // distance grows with the square of the cap's width, hence the sum of squares.
        let reach = if k == 1 {
            0.0
        } else {
            MARGIN * self.far * (k as f64 / FAR as f64).powf(self.growth)
        };
        let mut spread_sq = reach * reach;
        loop {
            out.fill(Neighbour::EMPTY);
            let r_sq = d1_sq + spread_sq;
            let mut inside = 0usize;
            // The tree's radius is inflated a hair so that rounding differences
            // between kiddo's distance and ours never hide a point that is inside
            // by our measure; `inside` counts by our measure only, computed on
            // the same values the linear scan sees.
            self.tree.visit_within(
                query,
                r_sq * (1.0 + 1e-9),
                &mut |i: usize, point: &[f64]| {
                    let d = dist_sq(query, point);
                    if d <= r_sq {
                        inside += 1;
                    }
                    offer(
                        out,
                        Neighbour {
                            dist_sq: d,
                            index: i,
                        },
                    );
                },
            );
            if inside >= k || inside >= self.len() {
                return;
            }
            spread_sq = (spread_sq * 4.0).max(self.spacing * self.spacing);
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

    /// The median distance from up to 64 evenly spread training points to
    /// their nearest other point, ignoring duplicates (None if all
    /// coincide), and from the medians of their distances to their second
    /// and [`FAR`]-th nearest other points, `far` and the growth exponent
    /// (None without a tree, or with fewer points or no growth to measure).
    fn sampled_spacing(&self) -> (Option<f64>, Option<(f64, f64)>) {
        let n = self.len();
        let m = n.min(64);
        let mut near = Vec::with_capacity(m);
        let mut second = Vec::with_capacity(m);
        let mut far = Vec::with_capacity(m);
        for j in 0..m {
            let row = self.points.row(j * n / m);
            let d_sq = match self.tree.sample_neighbours(row) {
                Some(nb) => {
                    let d = |r: usize| nb.get(r).map(|&i| dist_sq(row, self.points.row(i)).sqrt());
                    if let (Some(a), Some(b)) = (d(2), d(FAR)) {
                        second.push(a);
                        far.push(b);
                    }
                    nb.get(1)
                        .map_or(f64::NAN, |&i| dist_sq(row, self.points.row(i)))
                }
                None => {
                    let mut two = [Neighbour::EMPTY; 2];
                    self.k_nearest_into(row, &mut two[..n.min(2)]);
                    two[1].dist_sq
                }
            };
            let d = d_sq.sqrt();
            if d > 0.0 && d.is_finite() {
                near.push(d);
            }
        }
        let median = |d: &mut Vec<f64>| {
            d.sort_by(f64::total_cmp);
            d.get(d.len() / 2).copied()
        };
        let spacing = median(&mut near);
        let reach = match (median(&mut second), median(&mut far)) {
            // (FAR / 2)^g = far / second.
            (Some(a), Some(b)) if a > 0.0 && b > a => {
                let g = (b / a).ln() / (FAR as f64 / 2.0).ln();
                Some((b, g.clamp(1.0 / MAX_TREE_DIM as f64, 1.0)))
            }
            _ => None,
        };
        (spacing, reach)
    }

    /// The linear-scan oracle for [`Self::k_nearest_into`]: same contract, same
    /// tie-breaking, O(n) per query.
    pub fn k_nearest_linear_into(&self, query: &[f64], out: &mut [Neighbour]) {
        out.fill(Neighbour::EMPTY);
        for (i, row) in self.points.rows().enumerate() {
            offer(
                out,
                Neighbour {
                    dist_sq: dist_sq(query, row),
                    index: i,
                },
            );
        }
    }
}

/// The growth exponent when the sample cannot measure one: the square root
/// (between a curve's 1 and a volume's 1/3) the search used before it
/// measured one.
const DEFAULT_GROWTH: f64 = 0.5;

/// The edge of a cube holding one point on average within the bounding box,
/// using only the axes along which the points spread; 1 when all points
/// coincide. A first guess, refined by [`NeighbourIndex::sampled_spacing`].
fn bounding_box_spacing(points: &RowMatrix) -> f64 {
    let d = points.n_cols();
    let mut lo = vec![f64::INFINITY; d];
    let mut hi = vec![f64::NEG_INFINITY; d];
    for r in points.rows() {
        for j in 0..d {
            lo[j] = lo[j].min(r[j]);
            hi[j] = hi[j].max(r[j]);
        }
    }
    let extents: Vec<f64> = lo
        .iter()
        .zip(&hi)
        .map(|(l, h)| h - l)
        .filter(|e| *e > 0.0)
        .collect();
    if extents.is_empty() {
        return 1.0;
    }
    let log_volume: f64 = extents.iter().map(|e| e.ln()).sum();
    let s = ((log_volume - (points.n_rows() as f64).ln()) / extents.len() as f64).exp();
    if s.is_finite() && s > 0.0 { s } else { 1.0 }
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

    /// The spacing by brute force: the median, over the sampled rows, of the
    /// distance to the second-nearest point (the row itself is the nearest),
    /// skipping rows whose second-nearest point coincides with them.
    fn spacing_by_scan(points: &RowMatrix) -> Option<f64> {
        let n = points.n_rows();
        let m = n.min(64);
        let mut d: Vec<f64> = (0..m)
            .filter_map(|j| {
                let row = points.row(j * n / m);
                let mut all: Vec<f64> = points.rows().map(|r| dist_sq(row, r)).collect();
                all.sort_by(f64::total_cmp);
                let d = all.get(1)?.sqrt();
                (d > 0.0).then_some(d)
            })
            .collect();
        d.sort_by(f64::total_cmp);
        d.get(d.len() / 2).copied()
    }

    #[test]
    fn the_spacing_is_the_median_distance_to_the_second_nearest_point() {
        // Circles sampled densely along their arcs, with every 7th point
        // doubled, so some samples see a duplicate as their second nearest.
        let mut rows: Vec<[f64; 3]> = (0..900)
            .map(|i| {
                let r = 0.3 + 0.1 * (i / 150) as f64;
                let phi = i as f64 * 0.042;
                [0.05 * (i / 150) as f64, r * phi.cos(), r * phi.sin()]
            })
            .collect();
        for i in (0..rows.len()).step_by(7) {
            rows[i + 1] = rows[i];
        }
        let points = RowMatrix::from_rows(3, &rows).unwrap();
        let expected = spacing_by_scan(&points).unwrap();
        let idx = NeighbourIndex::new(points).unwrap();
        assert!(idx.uses_tree());
        assert_eq!(idx.spacing, expected);
        // Far below the bounding box's guess: the points lie on curves.
        assert!(idx.spacing < 0.5 * bounding_box_spacing(idx.points()));
    }

    /// Along a curve the distance to the j-th nearest point grows as j,
    /// through a volume as the cube root of j: the first ball is sized by
    /// what the sample measures, not by one law for all data.
    #[test]
    fn the_growth_of_neighbour_distances_follows_the_dimension_the_points_fill() {
        let curve: Vec<[f64; 3]> = (0..2000)
            .map(|i| {
                let t = i as f64 * 0.003;
                [t.cos(), t.sin(), 0.2 * t]
            })
            .collect();
        let idx = NeighbourIndex::new(RowMatrix::from_rows(3, &curve).unwrap()).unwrap();
        assert!((idx.growth - 1.0).abs() < 0.1, "curve: {}", idx.growth);
        // Uniform in a cube: volume-filling.
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let cube: Vec<[f64; 3]> = (0..5000)
            .map(|_| std::array::from_fn(|_| rng.random_range(0.0..16.0)))
            .collect();
        let idx = NeighbourIndex::new(RowMatrix::from_rows(3, &cube).unwrap()).unwrap();
        assert!(
            idx.growth > 0.25 && idx.growth < 0.5,
            "volume: {}",
            idx.growth
        );
        for q in [[7.5, 7.5, 7.5], [0.1, 15.0, 3.3], [-9.0, 30.0, 8.0]] {
            for k in [1, 24, 200] {
                assert_tree_matches_scan(&idx, &q, k);
            }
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
