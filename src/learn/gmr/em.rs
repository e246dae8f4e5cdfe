//! EM for a full-covariance Gaussian mixture, as scikit-learn's
//! `GaussianMixture`: the E-step's responsibilities and moments over blocks of
//! rows in column layout, the M-step from those moments, and the restarts.

use nalgebra::{DMatrix, DVector, Dim};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::columns::{BLOCK_ROWS, Columns};
use super::errors::GmrError;
use super::hyperparams::GmmValidParams;
use super::kmeans::kmeans_labels;
use super::mixture::Gmm;
use super::mvn::{GaussianFactor, LANES, dispatch_dim, normalise_log_weight_columns};
use crate::learn::data::{check_matrix, check_width};
use crate::matrix::RowMatrix;

/// scikit-learn's guard against an empty component: `10 * eps` is added to
/// every component's responsibility mass so no division by zero occurs.
const EMPTY_COMPONENT_MASS: f64 = 10.0 * f64::EPSILON;

/// Sufficient statistics of one M-step, taken about a shift (the previous
/// means): per component `[mass, sum r (x - s), upper triangle of
/// sum r (x - s)(x - s)^T]`. Shifting by means close to the new ones keeps the
/// one-pass covariance as accurate as scikit-learn's two-pass one.
pub(super) struct Moments {
    /// `K x (1 + d + d(d+1)/2)`.
    stats: Vec<f64>,
    /// Summed log-likelihood of the rows.
    pub(super) ll: f64,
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
    let d = dim.value();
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
    let (d, k) = (dim.value(), job.gmm.n_components());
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
pub(super) fn e_step(cols: &Columns, gmm: &Gmm, moments: bool) -> Moments {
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

/// The starting mixture of restart `restart`: k-means++ seeding and Lloyd on
/// ChaCha stream `restart` of the seed, then the M-step of that hard
/// partition (scikit-learn's `init_params = "kmeans"`).
fn kmeans_start(
    x: &RowMatrix,
    cols: &Columns,
    params: &GmmValidParams,
    restart: usize,
) -> Result<Gmm, GmrError> {
    let k = params.n_components();
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed());
    rng.set_stream(restart as u64);
    let labels = kmeans_labels(x, cols, k, params.seeding().trials(k), &mut rng);
    let (init, shift) = label_moments(x, &labels, k);
    m_step(&init, &shift, k, None, params.reg_covar(), 0)
}

/// EM from `gmm` until the mean log-likelihood changes by less than `tol`
/// or `max_iter` E-steps, as scikit-learn's `_fit` loop.
fn em_from(
    n: usize,
    cols: &Columns,
    mut gmm: Gmm,
    params: &GmmValidParams,
) -> Result<EmRun, GmrError> {
    let k = gmm.n_components();
    let mut previous = f64::NEG_INFINITY;
    for iteration in 1..=params.max_iter() {
        let moments = e_step(cols, &gmm, true);
        let score = moments.ll / n as f64;
        let shift: Vec<f64> = gmm.means.iter().flat_map(|m| m.iter().copied()).collect();
        gmm = m_step(
            &moments,
            &shift,
            k,
            Some(&gmm),
            params.reg_covar(),
            iteration,
        )?;
        gmm.n_iter = iteration;
        if (score - previous).abs() < params.tol() {
            gmm.converged = true;
            break;
        }
        previous = score;
    }
    let score = e_step(cols, &gmm, false).ll / n as f64;
    Ok(EmRun { gmm, score })
}

fn em_once(
    x: &RowMatrix,
    cols: &Columns,
    params: &GmmValidParams,
    restart: usize,
) -> Result<EmRun, GmrError> {
    let start = kmeans_start(x, cols, params, restart)?;
    em_from(x.n_rows(), cols, start, params)
}

impl GmmValidParams {
    /// Fits the mixture to `joint` (`n x d`, rows are samples) by EM, keeping
    /// the restart with the highest training mean log-likelihood (the first on ties).
    pub fn fit(&self, joint: &RowMatrix) -> Result<Gmm, GmrError> {
        self.check_rows(joint)?;
        let cols = Columns::new(joint);
        let runs: Vec<Result<EmRun, GmrError>> = (0..self.n_restarts())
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

    /// The mixture EM starts from in restart `restart` of [`fit`](Self::fit)
    /// (k-means++ and Lloyd on `joint`, then the weights, means and
    /// covariances of that partition, `reg_covar` added), for comparing
    /// initialisations with other implementations.
    pub fn initial(&self, joint: &RowMatrix, restart: usize) -> Result<Gmm, GmrError> {
        self.check_rows(joint)?;
        kmeans_start(joint, &Columns::new(joint), self, restart)
    }

    /// One EM run on `joint` from the given mixture instead of a k-means
    /// start, as scikit-learn's `GaussianMixture` with `weights_init`,
    /// `means_init` and `precisions_init`; `seed` and `n_restarts` are not
    /// used. Fails if `init` is not on `joint`'s width or has more
    /// components than `joint` has rows.
    pub fn fit_from(&self, joint: &RowMatrix, init: &Gmm) -> Result<Gmm, GmrError> {
        check_matrix("data", joint)?;
        check_width("data", joint, init.n_features())?;
        if joint.n_rows() < init.n_components() {
            return Err(GmrError::TooFewRows {
                rows: joint.n_rows(),
                n_components: init.n_components(),
            });
        }
        let run = em_from(joint.n_rows(), &Columns::new(joint), init.clone(), self)?;
        Ok(run.gmm)
    }

    fn check_rows(&self, joint: &RowMatrix) -> Result<(), GmrError> {
        check_matrix("data", joint)?;
        if joint.n_rows() < self.n_components() {
            return Err(GmrError::TooFewRows {
                rows: joint.n_rows(),
                n_components: self.n_components(),
            });
        }
        Ok(())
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
