//! EM for a full-covariance Gaussian mixture, the BIC/AIC sweep, and Gaussian
//! mixture regression on the fitted mixture.

use std::ops::RangeInclusive;
use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::columns::{BLOCK_ROWS, Columns};
use super::errors::GmrError;
use super::hyperparams::{GmmParams, GmrParams};
use super::kmeans::kmeans_labels;
use super::mvn::{
    Dim, GaussianFactor, LANES, OnlineLogSumExp, condition, dispatch_dim,
    normalise_log_weight_columns,
};
use crate::learn::{Learner, Novelty, Regressor};
use crate::matrix::RowMatrix;

/// scikit-learn's guard against an empty component: `10 * eps` is added to
/// every component's responsibility mass so no division by zero occurs.
const EMPTY_COMPONENT_MASS: f64 = 10.0 * f64::EPSILON;

/// Tolerance on `sum(weights) = 1` for parameters given from outside.
const WEIGHT_SUM_TOL: f64 = 1e-6;

/// A fitted Gaussian mixture on `d`-dimensional rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GmmFile", into = "GmmFile")]
pub struct Gmm {
    weights: Vec<f64>,
    means: Vec<DVector<f64>>,
    covariances: Vec<DMatrix<f64>>,
    n_iter: usize,
    converged: bool,
    // Derived from the above, rebuilt on load.
    log_weights: Vec<f64>,
    factors: Vec<GaussianFactor>,
}

/// What a model file stores for a [`Gmm`]: only the parameters.
#[derive(Serialize, Deserialize)]
struct GmmFile {
    weights: Vec<f64>,
    /// `K` rows of length `d`.
    means: Vec<Vec<f64>>,
    /// `K` matrices of `d` rows of length `d`.
    covariances: Vec<Vec<Vec<f64>>>,
    n_iter: usize,
    converged: bool,
}

impl From<Gmm> for GmmFile {
    fn from(g: Gmm) -> Self {
        Self {
            weights: g.weights,
            means: g
                .means
                .iter()
                .map(|m| m.iter().copied().collect())
                .collect(),
            covariances: g
                .covariances
                .iter()
                .map(|c| c.row_iter().map(|r| r.iter().copied().collect()).collect())
                .collect(),
            n_iter: g.n_iter,
            converged: g.converged,
        }
    }
}

impl TryFrom<GmmFile> for Gmm {
    type Error = GmrError;

    fn try_from(f: GmmFile) -> Result<Self, GmrError> {
        let d = f.means.first().map_or(0, Vec::len);
        let mut means = Vec::with_capacity(f.means.len());
        for (k, m) in f.means.into_iter().enumerate() {
            if m.len() != d {
                return Err(GmrError::InvalidParts(format!(
                    "mean {k} has length {}, expected {d}",
                    m.len()
                )));
            }
            means.push(DVector::from_vec(m));
        }
        let mut covariances = Vec::with_capacity(f.covariances.len());
        for (k, c) in f.covariances.into_iter().enumerate() {
            if c.len() != d || c.iter().any(|r| r.len() != d) {
                return Err(GmrError::InvalidParts(format!(
                    "covariance {k} is not {d} x {d}"
                )));
            }
            covariances.push(DMatrix::from_row_iterator(d, d, c.into_iter().flatten()));
        }
        Gmm::build(f.weights, means, covariances, f.n_iter, f.converged)
    }
}

impl Gmm {
    /// A mixture from given parameters: `weights` (K, non-negative, summing to
    /// 1), `means` (K vectors of length d), `covariances` (K symmetric positive
    /// definite `d x d` matrices).
    ///
    /// ```
    /// use nalgebra::{DMatrix, DVector};
    /// use tendon_ik::learn::gmr::Gmm;
    /// let g = Gmm::from_parts(
    ///     vec![1.0],
    ///     vec![DVector::from_vec(vec![0.0, 0.0])],
    ///     vec![DMatrix::identity(2, 2)],
    /// ).unwrap();
    /// let ll = g.log_density(&[0.0, 0.0]).unwrap();
    /// assert!((ll + (2.0 * std::f64::consts::PI).ln()).abs() < 1e-12);
    /// assert!(Gmm::from_parts(vec![1.0], vec![DVector::zeros(2)], vec![-DMatrix::identity(2, 2)]).is_err());
    /// ```
    pub fn from_parts(
        weights: Vec<f64>,
        means: Vec<DVector<f64>>,
        covariances: Vec<DMatrix<f64>>,
    ) -> Result<Self, GmrError> {
        Self::build(weights, means, covariances, 0, false)
    }

    fn build(
        weights: Vec<f64>,
        means: Vec<DVector<f64>>,
        covariances: Vec<DMatrix<f64>>,
        n_iter: usize,
        converged: bool,
    ) -> Result<Self, GmrError> {
        let k = weights.len();
        let invalid = |msg: String| Err(GmrError::InvalidParts(msg));
        if k == 0 {
            return invalid("no components".into());
        }
        if means.len() != k || covariances.len() != k {
            return invalid(format!(
                "{k} weights but {} means and {} covariances",
                means.len(),
                covariances.len()
            ));
        }
        let d = means[0].len();
        if d == 0 {
            return invalid("means have length 0".into());
        }
        if let Some(i) = weights.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
            return invalid(format!("weight {i} is {}, expected >= 0", weights[i]));
        }
        let total: f64 = weights.iter().sum();
        if (total - 1.0).abs() > WEIGHT_SUM_TOL {
            return invalid(format!("weights sum to {total}, expected 1"));
        }
        let mut factors = Vec::with_capacity(k);
        for (i, (m, c)) in means.iter().zip(&covariances).enumerate() {
            if m.len() != d || c.nrows() != d || c.ncols() != d {
                return invalid(format!("component {i} is not of dimension {d}"));
            }
            if m.iter().chain(c.iter()).any(|v| !v.is_finite()) {
                return invalid(format!("component {i} has a non-finite value"));
            }
            let scale = c.amax().max(f64::MIN_POSITIVE);
            if (c - c.transpose()).amax() > 1e-9 * scale {
                return invalid(format!("covariance {i} is not symmetric"));
            }
            match GaussianFactor::new(m, c) {
                Some(f) => factors.push(f),
                None => return invalid(format!("covariance {i} is not positive definite")),
            }
        }
        Ok(Self {
            log_weights: weights.iter().map(|w| w.ln()).collect(),
            weights,
            means,
            covariances,
            n_iter,
            converged,
            factors,
        })
    }

    pub fn n_components(&self) -> usize {
        self.weights.len()
    }

    /// Dimension `d` of the rows the mixture models.
    pub fn n_features(&self) -> usize {
        self.means[0].len()
    }

    /// Mixing weights, length K, summing to 1.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// K means of length d.
    pub fn means(&self) -> &[DVector<f64>] {
        &self.means
    }

    /// K full `d x d` covariances (regularisation included).
    pub fn covariances(&self) -> &[DMatrix<f64>] {
        &self.covariances
    }

    /// EM iterations run by the kept restart (0 for [`Gmm::from_parts`]).
    pub fn n_iter(&self) -> usize {
        self.n_iter
    }

    /// Whether the kept restart met `tol` before `max_iter`.
    pub fn converged(&self) -> bool {
        self.converged
    }

    /// Free parameters with full covariances: `K d (d + 1) / 2 + K d + K - 1`,
    /// as scikit-learn's `_n_parameters`.
    pub fn n_parameters(&self) -> usize {
        let (k, d) = (self.n_components(), self.n_features());
        k * d * (d + 1) / 2 + k * d + k - 1
    }

    #[inline]
    fn log_density_unchecked(&self, x: &[f64]) -> f64 {
        let mut lse = OnlineLogSumExp::new();
        for (lw, f) in self.log_weights.iter().zip(&self.factors) {
            lse.push(lw + f.log_density(x));
        }
        lse.value()
    }

    /// `ln p(x)` of one row of length `d`.
    pub fn log_density(&self, x: &[f64]) -> Result<f64, GmrError> {
        check_query(x, self.n_features(), "row")?;
        Ok(self.log_density_unchecked(x))
    }

    /// Mean over the rows of `x` (`n x d`) of `ln p(row)`: scikit-learn's `score`.
    pub fn mean_log_likelihood(&self, x: &RowMatrix) -> Result<f64, GmrError> {
        check_data(x, self.n_features(), "data")?;
        if x.is_empty() {
            return Err(GmrError::TooFewRows {
                rows: 0,
                n_components: self.n_components(),
            });
        }
        Ok(e_step(&Columns::new(x), self, false).ll / x.n_rows() as f64)
    }

    /// Bayesian information criterion on `x` (`n x d`), lower is better:
    /// `-2 n score + n_parameters ln n`.
    pub fn bic(&self, x: &RowMatrix) -> Result<f64, GmrError> {
        Ok(self.bic_of(self.mean_log_likelihood(x)?, x.n_rows()))
    }

    fn bic_of(&self, mean_log_likelihood: f64, n_rows: usize) -> f64 {
        let n = n_rows as f64;
        -2.0 * mean_log_likelihood * n + self.n_parameters() as f64 * n.ln()
    }

    fn aic_of(&self, mean_log_likelihood: f64, n_rows: usize) -> f64 {
        let n = n_rows as f64;
        -2.0 * mean_log_likelihood * n + 2.0 * self.n_parameters() as f64
    }

    /// Akaike information criterion on `x` (`n x d`): `-2 n score + 2 n_parameters`.
    pub fn aic(&self, x: &RowMatrix) -> Result<f64, GmrError> {
        Ok(self.aic_of(self.mean_log_likelihood(x)?, x.n_rows()))
    }
}

fn check_query(x: &[f64], width: usize, what: &'static str) -> Result<(), GmrError> {
    if x.len() != width {
        return Err(GmrError::WidthMismatch {
            what,
            expected: width,
            got: x.len(),
        });
    }
    if let Some(col) = x.iter().position(|v| !v.is_finite()) {
        return Err(GmrError::NonFinite { what, row: 0, col });
    }
    Ok(())
}

fn check_data(x: &RowMatrix, width: usize, what: &'static str) -> Result<(), GmrError> {
    if x.n_cols() != width {
        return Err(GmrError::WidthMismatch {
            what,
            expected: width,
            got: x.n_cols(),
        });
    }
    if let Some((row, col)) = x.first_non_finite() {
        return Err(GmrError::NonFinite { what, row, col });
    }
    Ok(())
}

/// Sufficient statistics of one M-step, taken about a shift (the previous
/// means): per component `[mass, sum r (x - s), upper triangle of
/// sum r (x - s)(x - s)^T]`. Shifting by means close to the new ones keeps the
/// one-pass covariance as accurate as scikit-learn's two-pass one.
struct Moments {
    /// `K x (1 + d + d(d+1)/2)`.
    stats: Vec<f64>,
    /// Summed log-likelihood of the rows.
    ll: f64,
}

impl Moments {
    fn width(d: usize) -> usize {
        1 + d + d * (d + 1) / 2
    }

    fn zeros(k: usize, d: usize) -> Self {
        Self {
            stats: vec![0.0; k * Self::width(d)],
            ll: 0.0,
        }
    }

    fn add(mut self, other: &Moments) -> Self {
        self.ll += other.ll;
        for (a, b) in self.stats.iter_mut().zip(&other.stats) {
            *a += b;
        }
        self
    }
}

/// Dimensions up to this keep the moment accumulators in registers; wider
/// data takes a plain row loop.
const MAX_FAST_DIM: usize = 8;

/// Adds to `out` (`[mass, first, second]` of one component) the moments of a
/// block of rows in column layout about `shift` under weights `r`.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // constant-bound indexing is what unrolls
fn accumulate_block<D: Dim>(dim: D, xt: &[f64], r: &[f64], shift: &[f64], out: &mut [f64]) {
    let d = dim.get();
    let rows = r.len();
    let shift = &shift[..d];
    let (mass_out, rest) = out.split_at_mut(1);
    let (first_out, second_out) = rest.split_at_mut(d);
    if d > MAX_FAST_DIM {
        let mut dev = vec![0.0; d];
        for (i, &w) in r.iter().enumerate() {
            for j in 0..d {
                dev[j] = xt[j * rows + i] - shift[j];
            }
            mass_out[0] += w;
            let mut idx = 0;
            for a in 0..d {
                let wa = w * dev[a];
                first_out[a] += wa;
                for b in a..d {
                    second_out[idx] = wa.mul_add(dev[b], second_out[idx]);
                    idx += 1;
                }
            }
        }
        return;
    }
    const TRI: usize = MAX_FAST_DIM * (MAX_FAST_DIM + 1) / 2;
    let mut mass = [0.0; LANES];
    let mut first = [[0.0; LANES]; MAX_FAST_DIM];
    let mut second = [[0.0; LANES]; TRI];
    for g in (0..rows).step_by(LANES) {
        let w = &r[g..][..LANES];
        let mut dev = [[0.0; LANES]; MAX_FAST_DIM];
        let mut wdev = [[0.0; LANES]; MAX_FAST_DIM];
        for j in 0..d {
            let col = &xt[j * rows + g..][..LANES];
            for t in 0..LANES {
                dev[j][t] = col[t] - shift[j];
                wdev[j][t] = w[t] * dev[j][t];
            }
        }
        for t in 0..LANES {
            mass[t] += w[t];
        }
        let mut idx = 0;
        for a in 0..d {
            for t in 0..LANES {
                first[a][t] += wdev[a][t];
            }
            for b in a..d {
                for t in 0..LANES {
                    second[idx][t] = wdev[a][t].mul_add(dev[b][t], second[idx][t]);
                }
                idx += 1;
            }
        }
    }
    let lanes = |v: &[f64; LANES]| v.iter().sum::<f64>();
    mass_out[0] += lanes(&mass);
    for (o, v) in first_out.iter_mut().zip(&first) {
        *o += lanes(v);
    }
    for (o, v) in second_out.iter_mut().zip(&second) {
        *o += lanes(v);
    }
}

/// One work item of the E-step or of scoring: its blocks of [`Columns`].
struct ChunkJob<'a> {
    gmm: &'a Gmm,
    cols: &'a Columns,
    first_block: usize,
    data: &'a [f64],
    /// Flattened means (`K x d`): the shift of the moments.
    shift: &'a [f64],
    /// Scoring only needs the log-likelihood.
    moments: bool,
}

/// Log-likelihood and (if asked) moments of one work item, compiled for the
/// widest vector unit.
fn chunk_moments(job: &ChunkJob<'_>, out: &mut Moments) {
    crate::simd::dispatch!(chunk_moments_any, job: &ChunkJob<'_>, out: &mut Moments)
}

#[inline(always)]
fn chunk_moments_any(job: &ChunkJob<'_>, out: &mut Moments) {
    dispatch_dim!(job.cols.d, chunk_moments_dim(job, out))
}

#[inline(always)]
fn chunk_moments_dim<D: Dim>(dim: D, job: &ChunkJob<'_>, out: &mut Moments) {
    let (d, k) = (dim.get(), job.gmm.n_components());
    let width = Moments::width(d);
    let mut resp = vec![0.0; k * BLOCK_ROWS];
    for (b, xt) in job.data.chunks_exact(d * BLOCK_ROWS).enumerate() {
        let valid = job.cols.valid(job.first_block + b);
        for ((lw, f), r) in job
            .gmm
            .log_weights
            .iter()
            .zip(&job.gmm.factors)
            .zip(resp.chunks_exact_mut(BLOCK_ROWS))
        {
            f.log_density_columns(dim, xt, BLOCK_ROWS, *lw, r);
        }
        out.ll += normalise_log_weight_columns(&mut resp, k, BLOCK_ROWS, valid);
        if job.moments {
            for (c, r) in resp.chunks_exact(BLOCK_ROWS).enumerate() {
                accumulate_block(
                    dim,
                    xt,
                    r,
                    &job.shift[c * d..(c + 1) * d],
                    &mut out.stats[c * width..(c + 1) * width],
                );
            }
        }
    }
}

/// Summed log-likelihood and, if `moments`, the moments about `gmm`'s means
/// of all rows, in a fixed order whatever the thread count.
fn e_step(cols: &Columns, gmm: &Gmm, moments: bool) -> Moments {
    let (k, d) = (gmm.n_components(), cols.d);
    let shift: Vec<f64> = gmm.means.iter().flat_map(|m| m.iter().copied()).collect();
    let partial: Vec<Moments> = cols
        .chunks()
        .map(|(first_block, data)| {
            let job = ChunkJob {
                gmm,
                cols,
                first_block,
                data,
                shift: &shift,
                moments,
            };
            let mut out = Moments::zeros(if moments { k } else { 0 }, d);
            chunk_moments(&job, &mut out);
            out
        })
        .collect();
    partial
        .iter()
        .fold(Moments::zeros(if moments { k } else { 0 }, d), Moments::add)
}

/// Moments of the hard partition `labels` about its cluster means (the
/// k-means start), returned with those means as the shift. One component per
/// row, so a plain row loop is cheaper than the weighted column kernel.
fn label_moments(x: &RowMatrix, labels: &[usize], k: usize) -> (Moments, Vec<f64>) {
    let d = x.n_cols();
    let mut shift = vec![0.0; k * d];
    let mut counts = vec![0usize; k];
    for (row, &l) in x.rows().zip(labels) {
        counts[l] += 1;
        for (s, v) in shift[l * d..(l + 1) * d].iter_mut().zip(row) {
            *s += v;
        }
    }
    for (c, &count) in counts.iter().enumerate() {
        let inv = 1.0 / count.max(1) as f64;
        shift[c * d..(c + 1) * d].iter_mut().for_each(|s| *s *= inv);
    }
    let width = Moments::width(d);
    let mut moments = Moments::zeros(k, d);
    let mut dev = vec![0.0; d];
    for (row, &l) in x.rows().zip(labels) {
        for ((e, v), m) in dev.iter_mut().zip(row).zip(&shift[l * d..(l + 1) * d]) {
            *e = v - m;
        }
        let s = &mut moments.stats[l * width..(l + 1) * width];
        s[0] += 1.0;
        let mut idx = 1 + d;
        for a in 0..d {
            s[1 + a] += dev[a];
            for b in a..d {
                s[idx] += dev[a] * dev[b];
                idx += 1;
            }
        }
    }
    (moments, shift)
}

/// One EM run from a k-means partition, as scikit-learn's `_fit` with `n_init = 1`.
struct EmRun {
    gmm: Gmm,
    /// Mean log-likelihood of the training rows under the final parameters.
    score: f64,
}

/// The M-step: weights, means and covariances of `k` components from the
/// moments about `shift` (`k x d`), with `reg_covar` on every diagonal.
///
/// A component whose responsibility mass is below [`EMPTY_COMPONENT_MASS`]
/// keeps its `previous` mean and covariance: its new mean would be pulled
/// toward the origin by the guard itself (scikit-learn moves it there, with
/// covariance `reg_covar * I`, from where it can latch onto a single point
/// and inflate the likelihood); its weight becomes negligible either way.
fn m_step(
    moments: &Moments,
    shift: &[f64],
    k: usize,
    previous: Option<&Gmm>,
    reg_covar: f64,
    iteration: usize,
) -> Result<Gmm, GmrError> {
    let d = shift.len() / k;
    let width = Moments::width(d);
    let mut weights = Vec::with_capacity(k);
    let mut means = Vec::with_capacity(k);
    let mut covariances = Vec::with_capacity(k);
    let mut factors = Vec::with_capacity(k);
    for c in 0..k {
        let s = &moments.stats[c * width..(c + 1) * width];
        let (raw_mass, first, second) = (s[0], &s[1..1 + d], &s[1 + d..]);
        let mass = raw_mass + EMPTY_COMPONENT_MASS;
        weights.push(mass);
        if let (true, Some(prev)) = (raw_mass < EMPTY_COMPONENT_MASS, previous) {
            means.push(prev.means[c].clone());
            covariances.push(prev.covariances[c].clone());
            factors.push(prev.factors[c].clone());
            continue;
        }
        let origin = &shift[c * d..(c + 1) * d];
        let mean =
            DVector::from_iterator(d, (0..d).map(|j| (first[j] + raw_mass * origin[j]) / mass));
        // The new mean relative to the shift; the scatter about the mean is
        // `S2 - e S1^T - S1 e^T + mass e e^T`.
        let e: Vec<f64> = (0..d).map(|j| mean[j] - origin[j]).collect();
        let mut cov = DMatrix::zeros(d, d);
        let mut idx = 0;
        for i in 0..d {
            for j in i..d {
                let scatter =
                    second[idx] - e[i] * first[j] - first[i] * e[j] + raw_mass * e[i] * e[j];
                let v = scatter / mass;
                cov[(i, j)] = v;
                cov[(j, i)] = v;
                idx += 1;
            }
            cov[(i, i)] += reg_covar;
        }
        let f = GaussianFactor::new(&mean, &cov).ok_or(GmrError::NotPositiveDefinite {
            component: c,
            iteration,
            reg_covar,
        })?;
        factors.push(f);
        means.push(mean);
        covariances.push(cov);
    }
    let total: f64 = weights.iter().sum();
    weights.iter_mut().for_each(|w| *w /= total);
    Ok(Gmm {
        log_weights: weights.iter().map(|w| w.ln()).collect(),
        weights,
        means,
        covariances,
        n_iter: 0,
        converged: false,
        factors,
    })
}

fn em_once(
    x: &RowMatrix,
    cols: &Columns,
    params: &GmmParams,
    restart: usize,
) -> Result<EmRun, GmrError> {
    let (n, k) = (x.n_rows(), params.n_components);
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    rng.set_stream(restart as u64);
    let labels = kmeans_labels(x, cols, k, &mut rng);
    let (init, shift) = label_moments(x, &labels, k);
    let mut gmm = m_step(&init, &shift, k, None, params.reg_covar, 0)?;
    let mut previous = f64::NEG_INFINITY;
    for iteration in 1..=params.max_iter {
        let moments = e_step(cols, &gmm, true);
        let score = moments.ll / n as f64;
        let shift: Vec<f64> = gmm.means.iter().flat_map(|m| m.iter().copied()).collect();
        gmm = m_step(&moments, &shift, k, Some(&gmm), params.reg_covar, iteration)?;
        gmm.n_iter = iteration;
        if (score - previous).abs() < params.tol {
            gmm.converged = true;
            break;
        }
        previous = score;
    }
    let score = e_step(cols, &gmm, false).ll / n as f64;
    Ok(EmRun { gmm, score })
}

impl GmmParams {
    /// Fits the mixture to `joint` (`n x d`, rows are samples) by EM, keeping
    /// the restart with the highest training mean log-likelihood (the first on ties).
    pub fn fit(&self, joint: &RowMatrix) -> Result<Gmm, GmrError> {
        self.check()?;
        if joint.n_cols() == 0 {
            return Err(GmrError::NoColumns { what: "data" });
        }
        check_data(joint, joint.n_cols(), "data")?;
        if joint.n_rows() < self.n_components {
            return Err(GmrError::TooFewRows {
                rows: joint.n_rows(),
                n_components: self.n_components,
            });
        }
        let cols = Columns::new(joint);
        let runs: Vec<Result<EmRun, GmrError>> = (0..self.n_restarts)
            .into_par_iter()
            .map(|r| em_once(joint, &cols, self, r))
            .collect();
        let mut best: Option<EmRun> = None;
        let mut first_error = None;
        for run in runs {
            match run {
                Ok(run) => {
                    if best.as_ref().is_none_or(|b| run.score > b.score) {
                        best = Some(run);
                    }
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        match (best, first_error) {
            (Some(run), _) => Ok(run.gmm),
            (None, Some(e)) => Err(e),
            (None, None) => unreachable!("n_restarts >= 1 was checked"),
        }
    }
}

/// One row of a component-count sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComponentScore {
    pub k: usize,
    pub bic: f64,
    pub aic: f64,
    /// Training mean log-likelihood per sample.
    pub mean_log_likelihood: f64,
    pub n_iter: usize,
    pub converged: bool,
    /// Wall time of this fit (all restarts); the only non-deterministic field.
    pub fit_time_s: f64,
}

/// Fits one mixture per `k` in `ks` to `joint` (`n x d`) with `base`'s other
/// settings, in parallel, and scores each on the training rows. The same seed
/// gives the same scores whatever the thread count.
pub fn sweep_components(
    joint: &RowMatrix,
    ks: RangeInclusive<usize>,
    base: &GmmParams,
) -> Result<Vec<ComponentScore>, GmrError> {
    if ks.is_empty() || *ks.start() == 0 {
        return Err(GmrError::InvalidParam {
            field: "ks",
            value: format!("{}..={}", ks.start(), ks.end()),
            expected: "give a non-empty range of component counts starting at 1 or more",
        });
    }
    ks.collect::<Vec<_>>()
        .into_par_iter()
        .map(|k| {
            let start = Instant::now();
            let gmm = base.clone().n_components(k).fit(joint)?;
            let fit_time_s = start.elapsed().as_secs_f64();
            let mean_log_likelihood = gmm.mean_log_likelihood(joint)?;
            Ok(ComponentScore {
                k,
                // One scoring pass for all three numbers.
                bic: gmm.bic_of(mean_log_likelihood, joint.n_rows()),
                aic: gmm.aic_of(mean_log_likelihood, joint.n_rows()),
                mean_log_likelihood,
                n_iter: gmm.n_iter(),
                converged: gmm.converged(),
                fit_time_s,
            })
        })
        .collect()
}

/// The sweep entry with the lowest BIC (the smaller `k` on ties).
pub fn best_by_bic(scores: &[ComponentScore]) -> Option<&ComponentScore> {
    scores
        .iter()
        .min_by(|a, b| a.bic.total_cmp(&b.bic).then(a.k.cmp(&b.k)))
}

/// Outputs up to this width get their variance without touching the heap.
pub const MAX_STACK_OUTPUTS: usize = 16;

/// One component prepared for regression (the paper's eq. 12 terms).
#[derive(Debug, Clone, PartialEq)]
struct RegressionComponent {
    /// `ln w_k`.
    log_weight: f64,
    /// Input marginal `N(x_e | mu_e, Sigma_ee)`.
    input: GaussianFactor,
    /// `A_k`, `d_out x d_in` row-major.
    a: Vec<f64>,
    /// `B_k`, `d_out`.
    b: Vec<f64>,
    /// Diagonal of the conditional covariance, `d_out`.
    cond_var: Vec<f64>,
}

impl RegressionComponent {
    #[inline]
    fn mean_at(&self, j: usize, x: &[f64]) -> f64 {
        let d_in = self.input.dim();
        let row = &self.a[j * d_in..(j + 1) * d_in];
        self.b[j] + row.iter().zip(x).map(|(a, x)| a * x).sum::<f64>()
    }
}

/// Gaussian mixture regression: a [`Gmm`] on joint `[input, output]` rows read
/// as the conditional distribution of the last `n_outputs` coordinates given
/// the first `n_inputs`.
///
/// The mean is the paper's eq. 5 (equivalently eq. 12,
/// `sum_k h_k(x) (A_k x + B_k)`). The covariance is the law of total
/// covariance of the conditional mixture,
/// `sum_k h_k (Sigma_k,cond + m_k m_k^T) - m m^T`, which also counts the spread
/// between component regressions; the paper's `sum_k h_k^2 Sigma_k,cond` treats
/// the components as independent estimates and underestimates the spread
/// where components disagree, so it is not used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GmrFile", into = "GmrFile")]
pub struct Gmr {
    gmm: Gmm,
    n_inputs: usize,
    components: Vec<RegressionComponent>,
}

#[derive(Serialize, Deserialize)]
struct GmrFile {
    n_inputs: usize,
    gmm: Gmm,
}

impl From<Gmr> for GmrFile {
    fn from(g: Gmr) -> Self {
        Self {
            n_inputs: g.n_inputs,
            gmm: g.gmm,
        }
    }
}

impl TryFrom<GmrFile> for Gmr {
    type Error = GmrError;

    fn try_from(f: GmrFile) -> Result<Self, GmrError> {
        Gmr::from_gmm(f.gmm, f.n_inputs)
    }
}

impl Gmr {
    /// Regression from a mixture on `d` coordinates, the first `n_inputs`
    /// (`1 <= n_inputs < d`) being the inputs.
    pub fn from_gmm(gmm: Gmm, n_inputs: usize) -> Result<Self, GmrError> {
        let d = gmm.n_features();
        if n_inputs == 0 || n_inputs >= d {
            return Err(GmrError::InvalidParts(format!(
                "n_inputs = {n_inputs} must be between 1 and {} for {d}-dimensional components",
                d.saturating_sub(1)
            )));
        }
        let n_out = d - n_inputs;
        let mut components = Vec::with_capacity(gmm.n_components());
        for (k, (m, c)) in gmm.means.iter().zip(&gmm.covariances).enumerate() {
            let not_pd = || {
                GmrError::InvalidParts(format!(
                    "input block of covariance {k} is not positive definite"
                ))
            };
            let cond = condition(m, c, n_inputs).ok_or_else(not_pd)?;
            let mu_e = m.rows(0, n_inputs).into_owned();
            let see = c.view((0, 0), (n_inputs, n_inputs)).into_owned();
            let input = GaussianFactor::new(&mu_e, &see).ok_or_else(not_pd)?;
            components.push(RegressionComponent {
                log_weight: gmm.log_weights[k],
                input,
                a: cond.a.transpose().iter().copied().collect(),
                b: cond.b.iter().copied().collect(),
                cond_var: (0..n_out).map(|j| cond.covariance[(j, j)]).collect(),
            });
        }
        Ok(Self {
            gmm,
            n_inputs,
            components,
        })
    }

    /// [`Gmm::from_parts`] then [`Gmr::from_gmm`].
    pub fn from_parts(
        weights: Vec<f64>,
        means: Vec<DVector<f64>>,
        covariances: Vec<DMatrix<f64>>,
        n_inputs: usize,
    ) -> Result<Self, GmrError> {
        Self::from_gmm(Gmm::from_parts(weights, means, covariances)?, n_inputs)
    }

    /// The joint mixture.
    pub fn gmm(&self) -> &Gmm {
        &self.gmm
    }

    /// Writes `sum_k h_k (A_k x + B_k)` into `mean` and returns the
    /// log-sum-exp of `ln w_k + ln N(x | mu_e, Sigma_ee)`, i.e. `ln p(x)`.
    /// When every component's density underflows (an input absurdly far away)
    /// the responsibilities fall back to the weights, so no NaN comes out.
    #[inline]
    fn mean_into(&self, x: &[f64], mean: &mut [f64]) -> f64 {
        mean.fill(0.0);
        let mut lse = OnlineLogSumExp::new();
        for c in &self.components {
            let (rescale, w) = lse.push(c.log_weight + c.input.log_density(x));
            if rescale != 1.0 {
                mean.iter_mut().for_each(|m| *m *= rescale);
            }
            if w != 0.0 {
                for (j, m) in mean.iter_mut().enumerate() {
                    *m += w * c.mean_at(j, x);
                }
            }
        }
        let norm = lse.scaled_sum();
        if norm > 0.0 {
            mean.iter_mut().for_each(|m| *m /= norm);
        } else {
            for c in &self.components {
                let w = c.log_weight.exp();
                for (j, m) in mean.iter_mut().enumerate() {
                    *m += w * c.mean_at(j, x);
                }
            }
        }
        lse.value()
    }

    /// Responsibilities `h_k(x)` of every component for input `x` (length `n_inputs`).
    pub fn responsibilities(&self, x: &[f64]) -> Result<Vec<f64>, GmrError> {
        check_query(x, self.n_inputs, "query")?;
        let logs: Vec<f64> = self
            .components
            .iter()
            .map(|c| c.log_weight + c.input.log_density(x))
            .collect();
        let z = super::mvn::logsumexp(&logs);
        if z == f64::NEG_INFINITY {
            return Ok(self.gmm.weights.clone());
        }
        Ok(logs.iter().map(|l| (l - z).exp()).collect())
    }

    /// Conditional mean (length `n_outputs`) and full conditional covariance
    /// (`n_outputs x n_outputs`, law of total covariance) at input `x`.
    pub fn conditional(&self, x: &[f64]) -> Result<(DVector<f64>, DMatrix<f64>), GmrError> {
        let h = self.responsibilities(x)?;
        let (d_in, d_out) = (self.n_inputs, self.n_outputs());
        let xe = DVector::from_column_slice(x);
        let mut mean = DVector::zeros(d_out);
        let mut second = DMatrix::zeros(d_out, d_out);
        for ((hk, m), c) in h.iter().zip(&self.gmm.means).zip(&self.gmm.covariances) {
            let cond = condition(m, c, d_in).ok_or_else(|| {
                GmrError::InvalidParts(
                    "input block of a covariance is not positive definite".into(),
                )
            })?;
            let mk = &cond.a * &xe + &cond.b;
            second += (&cond.covariance + &mk * mk.transpose()) * *hk;
            mean += mk * *hk;
        }
        let cov = second - &mean * mean.transpose();
        Ok((mean, cov))
    }

    /// [`Regressor::predict_into`] with the width and finiteness of `x` and
    /// the width of `out` checked.
    pub fn predict_checked(&self, x: &[f64], out: &mut [f64]) -> Result<(), GmrError> {
        check_query(x, self.n_inputs, "query")?;
        if out.len() != self.n_outputs() {
            return Err(GmrError::WidthMismatch {
                what: "output buffer",
                expected: self.n_outputs(),
                got: out.len(),
            });
        }
        self.predict_into(x, out);
        Ok(())
    }

    fn variance_with(&self, x: &[f64], mean: &mut [f64], variance: &mut [f64]) {
        self.mean_into(x, mean);
        variance.fill(0.0);
        let mut lse = OnlineLogSumExp::new();
        for c in &self.components {
            let (rescale, w) = lse.push(c.log_weight + c.input.log_density(x));
            if rescale != 1.0 {
                variance.iter_mut().for_each(|v| *v *= rescale);
            }
            if w != 0.0 {
                for (j, v) in variance.iter_mut().enumerate() {
                    let dm = c.mean_at(j, x) - mean[j];
                    *v += w * (c.cond_var[j] + dm * dm);
                }
            }
        }
        let norm = lse.scaled_sum();
        if norm > 0.0 {
            variance.iter_mut().for_each(|v| *v /= norm);
        } else {
            for c in &self.components {
                let w = c.log_weight.exp();
                for (j, v) in variance.iter_mut().enumerate() {
                    let dm = c.mean_at(j, x) - mean[j];
                    *v += w * (c.cond_var[j] + dm * dm);
                }
            }
        }
    }
}

impl Regressor for Gmr {
    fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    fn n_outputs(&self) -> usize {
        self.gmm.n_features() - self.n_inputs
    }

    /// Conditional mean (eq. 5). `input` must be finite and of length
    /// `n_inputs`, `output` of length `n_outputs` (other widths give
    /// meaningless numbers, never a panic in release); see [`Gmr::predict_checked`].
    fn predict_into(&self, input: &[f64], output: &mut [f64]) {
        debug_assert_eq!(input.len(), self.n_inputs);
        debug_assert_eq!(output.len(), self.n_outputs());
        self.mean_into(input, output);
    }

    /// Diagonal of the conditional covariance, written as
    /// `sum_k h_k (Sigma_k,cond,jj + (m_kj - m_j)^2)` (the law of total
    /// variance, never negative). Allocation-free up to
    /// [`MAX_STACK_OUTPUTS`] outputs; wider models use one heap buffer.
    fn predict_variance_into(&self, input: &[f64], variance: &mut [f64]) -> bool {
        let d_out = self.n_outputs();
        if d_out <= MAX_STACK_OUTPUTS {
            let mut mean = [0.0; MAX_STACK_OUTPUTS];
            self.variance_with(input, &mut mean[..d_out], variance);
        } else {
            let mut mean = vec![0.0; d_out];
            self.variance_with(input, &mut mean, variance);
        }
        true
    }

    /// `ln p(x_e)` under the input marginal `sum_k w_k N(x_e | mu_e,k, Sigma_ee,k)`.
    fn novelty(&self, input: &[f64]) -> Novelty {
        let mut lse = OnlineLogSumExp::new();
        for c in &self.components {
            lse.push(c.log_weight + c.input.log_density(input));
        }
        Novelty::InputLogDensity(lse.value())
    }
}

impl Learner for GmrParams {
    type Model = Gmr;
    type Error = GmrError;

    /// Fits the mixture on `[inputs | outputs]` (`n x (d_in + d_out)`).
    fn fit(&self, inputs: &RowMatrix, outputs: &RowMatrix) -> Result<Gmr, GmrError> {
        self.check()?;
        if inputs.n_rows() != outputs.n_rows() {
            return Err(GmrError::RowMismatch {
                inputs: inputs.n_rows(),
                outputs: outputs.n_rows(),
            });
        }
        if inputs.n_cols() == 0 {
            return Err(GmrError::NoColumns { what: "inputs" });
        }
        if outputs.n_cols() == 0 {
            return Err(GmrError::NoColumns { what: "outputs" });
        }
        check_data(inputs, inputs.n_cols(), "inputs")?;
        check_data(outputs, outputs.n_cols(), "outputs")?;
        let d = inputs.n_cols() + outputs.n_cols();
        let mut joint = Vec::with_capacity(inputs.n_rows() * d);
        for (a, b) in inputs.rows().zip(outputs.rows()) {
            joint.extend_from_slice(a);
            joint.extend_from_slice(b);
        }
        let joint = RowMatrix::from_vec(inputs.n_rows(), d, joint)
            .map_err(|e| GmrError::InvalidParts(e.to_string()))?;
        Gmr::from_gmm(self.gmm.fit(&joint)?, inputs.n_cols())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A component left with a sliver of responsibility keeps its place: the
    /// guard's `10 eps` would otherwise pull its mean to the origin.
    #[test]
    fn a_component_with_almost_no_mass_keeps_its_mean_and_covariance() {
        let d = 2;
        let previous = Gmm::from_parts(
            vec![0.5, 0.5],
            vec![
                DVector::from_vec(vec![3.0, -2.0]),
                DVector::from_vec(vec![-1.0, 1.0]),
            ],
            vec![DMatrix::identity(d, d) * 0.5, DMatrix::identity(d, d)],
        )
        .unwrap();
        let mut moments = Moments::zeros(2, d);
        // Component 0: mass 1e-20 at (3, -2); component 1: mass 10 about
        // (-1, 1) with unit scatter. Moments about the origin: mass, the
        // first moment, then the upper triangle of the second.
        moments.stats[..6].copy_from_slice(&[1e-20, 3e-20, -2e-20, 9e-20, -6e-20, 4e-20]);
        moments.stats[6..].copy_from_slice(&[10.0, -10.0, 10.0, 20.0, -10.0, 20.0]);
        let g = m_step(&moments, &[0.0; 4], 2, Some(&previous), 1e-6, 1).unwrap();
        assert_eq!(g.means[0], previous.means[0]);
        assert_eq!(g.covariances[0], previous.covariances[0]);
        assert!(g.weights[0] < 1e-14, "{:?}", g.weights);
        let (mean, cov) = (&g.means[1], &g.covariances[1]);
        assert!((mean[0] + 1.0).abs() < 1e-12 && (mean[1] - 1.0).abs() < 1e-12);
        let expected = DMatrix::identity(d, d) * (1.0 + 1e-6);
        assert!((cov - expected).amax() < 1e-12, "{cov}");
    }
}
