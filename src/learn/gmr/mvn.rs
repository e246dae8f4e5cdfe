//! Gaussian algebra as small free functions (in the manner of gmr's `mvn.py`):
//! log-sum-exp, log-densities through a Cholesky factor, and conditioning a
//! joint Gaussian on its leading coordinates.
//!
//! ```
//! use tendon_ik::learn::gmr::mvn::logsumexp;
//! // exp(1000) overflows, the log of the sum does not.
//! let v = logsumexp(&[1000.0, 1000.0]);
//! assert!((v - (1000.0 + 2f64.ln())).abs() < 1e-12);
//! ```

use nalgebra::{DMatrix, DVector};

/// `ln(2 pi)`.
const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Log-sum-exp accumulated one term at a time, so callers need no buffer of
/// the terms: the running maximum keeps every `exp` in [0, 1].
///
/// Terms must be finite or `-inf` (a log-density of a finite point); `-inf`
/// terms contribute nothing.
#[derive(Debug, Clone, Copy)]
pub struct OnlineLogSumExp {
    max: f64,
    sum: f64,
}

impl OnlineLogSumExp {
    pub const fn new() -> Self {
        Self {
            max: f64::NEG_INFINITY,
            sum: 0.0,
        }
    }

    /// Adds `exp(term)`. Returns `(rescale, weight)`: a caller that keeps sums
    /// weighted by `exp(term_i - max)` multiplies them by `rescale` and then adds
    /// the new item with `weight`; dividing by [`Self::scaled_sum`] at the end
    /// gives the normalised (softmax-weighted) sum.
    #[inline]
    pub fn push(&mut self, term: f64) -> (f64, f64) {
        if term == f64::NEG_INFINITY {
            (1.0, 0.0)
        } else if term > self.max {
            let rescale = (self.max - term).exp();
            self.sum = self.sum * rescale + 1.0;
            self.max = term;
            (rescale, 1.0)
        } else {
            let w = (term - self.max).exp();
            self.sum += w;
            (1.0, w)
        }
    }

    /// `sum_i exp(term_i - max)`: the normaliser of the caller's weighted sums.
    pub fn scaled_sum(&self) -> f64 {
        self.sum
    }

    /// `ln sum_i exp(term_i)`, `-inf` when empty or when every term was `-inf`.
    pub fn value(&self) -> f64 {
        if self.sum == 0.0 {
            f64::NEG_INFINITY
        } else {
            self.max + self.sum.ln()
        }
    }
}

impl Default for OnlineLogSumExp {
    fn default() -> Self {
        Self::new()
    }
}

/// `ln sum_i exp(values_i)` without overflow or underflow.
pub fn logsumexp(values: &[f64]) -> f64 {
    let mut acc = OnlineLogSumExp::new();
    for &v in values {
        acc.push(v);
    }
    acc.value()
}

/// Entries further than this below the largest log-weight are set to exactly
/// zero by [`normalise_log_weights`]: their weight is below `exp(-50) = 2e-22`
/// of the largest, so no sum of at most a few million of them registers next to
/// it in f64, and the exact zero lets the M-step skip them.
pub const NEGLIGIBLE_LOG_RATIO: f64 = -50.0;

/// Replaces log-weights by the normalised weights `exp(v_i - lse)` and returns
/// `lse = logsumexp(values)`: the E-step's softmax, with at most one `exp`
/// per entry and none for the negligible ones (see [`NEGLIGIBLE_LOG_RATIO`]).
/// Every entry `-inf` leaves zeros and returns `-inf`.
pub fn normalise_log_weights(values: &mut [f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        values.fill(0.0);
        return max;
    }
    let mut sum = 0.0;
    for v in values.iter_mut() {
        let rel = *v - max;
        *v = if rel < NEGLIGIBLE_LOG_RATIO {
            0.0
        } else {
            rel.exp()
        };
        sum += *v;
    }
    let inv = 1.0 / sum;
    values.iter_mut().for_each(|v| *v *= inv);
    max + sum.ln()
}

/// Rows the column kernels handle at once: one AVX-512 register of `f64`
/// (two AVX2 ones). Each `[f64; LANES]` loop body becomes one vector operation.
pub const LANES: usize = 8;

/// Groups of [`LANES`] rows whose softmax normalisers are multiplied before a
/// single `ln`: each normaliser lies in [1, K], so the product of this many
/// stays finite for any K below 4e9, and the `ln` per row (a libm call that
/// does not vectorise) becomes one per 256 rows. The rounding of the product
/// (at most 32 half-ulps) is far below the EM tolerance.
const LN_GROUPS: usize = 32;

/// [`normalise_log_weights`] for a block of rows stored component by
/// component: entry `c * stride + i` is the log-weight of component `c` for
/// row `i`, `stride` a multiple of [`LANES`], `k` components. Each row is
/// replaced by its softmax (same cut-off at [`NEGLIGIBLE_LOG_RATIO`]); rows at
/// and after `valid` are padding and become zeros. Returns the sum over the
/// valid rows of their log-sum-exp (`-inf` if any row is all `-inf`).
///
/// Written over `[f64; LANES]` groups so it vectorises, with the branch-free
/// [`crate::simd::exp`]; callers compile it for the CPU's vector unit.
#[inline(always)]
pub fn normalise_log_weight_columns(
    values: &mut [f64],
    k: usize,
    stride: usize,
    valid: usize,
) -> f64 {
    assert!(stride.is_multiple_of(LANES) && values.len() >= k * stride && valid <= stride);
    let mut max_sum = [0.0; LANES];
    let mut ln_sum = [0.0; LANES];
    let mut product = [1.0; LANES];
    for (group, g) in (0..stride).step_by(LANES).enumerate() {
        let mut max = [f64::NEG_INFINITY; LANES];
        for c in 0..k {
            let v = &values[c * stride + g..][..LANES];
            for t in 0..LANES {
                max[t] = max[t].max(v[t]);
            }
        }
        // An all `-inf` row gets weights 0 and a sum of 0, hence ln = -inf.
        for m in &mut max {
            *m = if *m == f64::NEG_INFINITY { 0.0 } else { *m };
        }
        let mut sum = [0.0; LANES];
        for c in 0..k {
            let v = &mut values[c * stride + g..][..LANES];
            for t in 0..LANES {
                let rel = v[t] - max[t];
                let e = crate::simd::exp(rel);
                v[t] = if rel < NEGLIGIBLE_LOG_RATIO { 0.0 } else { e };
                sum[t] += v[t];
            }
        }
        let mut inv = [0.0; LANES];
        for t in 0..LANES {
            let live = g + t < valid;
            inv[t] = if live && sum[t] > 0.0 {
                1.0 / sum[t]
            } else {
                0.0
            };
            max_sum[t] += if live { max[t] } else { 0.0 };
            product[t] *= if live { sum[t] } else { 1.0 };
        }
        for c in 0..k {
            let v = &mut values[c * stride + g..][..LANES];
            for t in 0..LANES {
                v[t] *= inv[t];
            }
        }
        if (group + 1) % LN_GROUPS == 0 {
            for t in 0..LANES {
                ln_sum[t] += product[t].ln();
                product[t] = 1.0;
            }
        }
    }
    let mut total = 0.0;
    for t in 0..LANES {
        total += max_sum[t] + (ln_sum[t] + product[t].ln());
    }
    total
}

/// A vector dimension, known at compile time ([`Fixed`]) or only at run time
/// ([`Dynamic`]), so one kernel serves both.
pub trait Dim: Copy + Send + Sync {
    fn get(self) -> usize;
}

/// A dimension fixed at compile time.
#[derive(Debug, Clone, Copy)]
pub struct Fixed<const N: usize>;

impl<const N: usize> Dim for Fixed<N> {
    #[inline(always)]
    fn get(self) -> usize {
        N
    }
}

/// A dimension known only at run time.
#[derive(Debug, Clone, Copy)]
pub struct Dynamic(pub usize);

impl Dim for Dynamic {
    #[inline(always)]
    fn get(self) -> usize {
        self.0
    }
}

/// Calls `$f(dim, args...)` with `dim` a [`Fixed`] for 2 to 8 and a
/// [`Dynamic`] otherwise.
macro_rules! dispatch_dim {
    ($d:expr, $f:ident ( $($arg:expr),* $(,)? )) => {
        match $d {
            2 => $f($crate::learn::gmr::mvn::Fixed::<2>, $($arg),*),
            3 => $f($crate::learn::gmr::mvn::Fixed::<3>, $($arg),*),
            4 => $f($crate::learn::gmr::mvn::Fixed::<4>, $($arg),*),
            5 => $f($crate::learn::gmr::mvn::Fixed::<5>, $($arg),*),
            6 => $f($crate::learn::gmr::mvn::Fixed::<6>, $($arg),*),
            7 => $f($crate::learn::gmr::mvn::Fixed::<7>, $($arg),*),
            8 => $f($crate::learn::gmr::mvn::Fixed::<8>, $($arg),*),
            d => $f($crate::learn::gmr::mvn::Dynamic(d), $($arg),*),
        }
    };
}
pub(crate) use dispatch_dim;

/// Dimensions up to this need no caller scratch in [`GaussianFactor::log_density_dim`].
const STACK_DIM: usize = 8;

/// A Gaussian prepared for fast log-density evaluation: the mean, the inverse
/// of the lower Cholesky factor `L` of the covariance (`d x d`, row-major, upper
/// part zero) and `-d/2 ln(2 pi) - ln det L`.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianFactor {
    dim: usize,
    mean: Vec<f64>,
    l_inv: Vec<f64>,
    log_norm: f64,
}

impl GaussianFactor {
    /// `None` when `covariance` (`d x d`, `d = mean.len()`) is not positive definite.
    pub fn new(mean: &DVector<f64>, covariance: &DMatrix<f64>) -> Option<Self> {
        let dim = mean.len();
        let chol = covariance.clone().cholesky()?;
        let l = chol.l();
        let log_det_l: f64 = l.diagonal().iter().map(|v| v.ln()).sum();
        let l_inv = l.solve_lower_triangular(&DMatrix::identity(dim, dim))?;
        let mut packed = vec![0.0; dim * dim];
        for i in 0..dim {
            for j in 0..=i {
                packed[i * dim + j] = l_inv[(i, j)];
            }
        }
        let log_norm = -0.5 * dim as f64 * LN_2PI - log_det_l;
        if !log_norm.is_finite() || packed.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(Self {
            dim,
            mean: mean.iter().copied().collect(),
            l_inv: packed,
            log_norm,
        })
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    /// `ln N(x | mean, covariance)` using `diff` (length `dim`) as scratch:
    /// the E-step's inner loop. With a [`Fixed`] dimension every loop has a
    /// constant trip count and unrolls; that is what makes EM fast for the
    /// usual 3 to 8 joint coordinates.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // constant-bound indexing is what unrolls
    pub fn log_density_dim<D: Dim>(&self, dim: D, x: &[f64], diff: &mut [f64]) -> f64 {
        let d = dim.get();
        // Small dimensions use a stack buffer the optimiser can keep in registers.
        let mut local = [0.0; STACK_DIM];
        let diff = if d <= STACK_DIM {
            &mut local[..d]
        } else {
            &mut diff[..d]
        };
        let (x, mean, l) = (&x[..d], &self.mean[..d], &self.l_inv[..d * d]);
        for j in 0..d {
            diff[j] = x[j] - mean[j];
        }
        let mut total = 0.0;
        for i in 0..d {
            let mut z = 0.0;
            for j in 0..=i {
                z += l[i * d + j] * diff[j];
            }
            total += z * z;
        }
        self.log_norm - 0.5 * total
    }

    /// `offset + ln N(x_i | mean, covariance)` into `out[i]` for every row `i`
    /// of a block stored coordinate by coordinate (coordinate `j` of row `i`
    /// at `xt[j * stride + i]`, `stride` a multiple of [`LANES`]): the E-step's
    /// inner loop, one component against many rows so that it vectorises
    /// across rows. Callers compile it for the CPU's vector unit.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // constant-bound indexing is what unrolls
    pub fn log_density_columns<D: Dim>(
        &self,
        dim: D,
        xt: &[f64],
        stride: usize,
        offset: f64,
        out: &mut [f64],
    ) {
        let d = dim.get();
        assert!(stride.is_multiple_of(LANES) && xt.len() >= d * stride && out.len() >= stride);
        let base = offset + self.log_norm;
        if d > STACK_DIM {
            let mut row = vec![0.0; d];
            for (i, o) in out[..stride].iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v = xt[j * stride + i];
                }
                *o = base - 0.5 * self.mahalanobis_sq(&row);
            }
            return;
        }
        let (mean, l) = (&self.mean[..d], &self.l_inv[..d * d]);
        for g in (0..stride).step_by(LANES) {
            let mut diff = [[0.0; LANES]; STACK_DIM];
            for j in 0..d {
                let col = &xt[j * stride + g..][..LANES];
                for t in 0..LANES {
                    diff[j][t] = col[t] - mean[j];
                }
            }
            let mut total = [0.0; LANES];
            for i in 0..d {
                let mut z = [0.0; LANES];
                for j in 0..=i {
                    for t in 0..LANES {
                        z[t] = l[i * d + j].mul_add(diff[j][t], z[t]);
                    }
                }
                for t in 0..LANES {
                    total[t] = z[t].mul_add(z[t], total[t]);
                }
            }
            let o = &mut out[g..][..LANES];
            for t in 0..LANES {
                o[t] = (-0.5f64).mul_add(total[t], base);
            }
        }
    }

    /// Squared Mahalanobis distance of `x` (length `dim`), without allocating.
    #[inline]
    pub fn mahalanobis_sq(&self, x: &[f64]) -> f64 {
        let d = self.dim;
        let mut total = 0.0;
        for i in 0..d {
            let row = &self.l_inv[i * d..i * d + i + 1];
            let mut z = 0.0;
            for ((l, xj), mj) in row.iter().zip(x).zip(&self.mean) {
                z += l * (xj - mj);
            }
            total += z * z;
        }
        total
    }

    /// `ln N(x | mean, covariance)`.
    #[inline]
    pub fn log_density(&self, x: &[f64]) -> f64 {
        self.log_norm - 0.5 * self.mahalanobis_sq(x)
    }
}

/// The Gaussian of the last `d - n_inputs` coordinates given the first
/// `n_inputs`, as an affine map: `mean(x_e) = a * x_e + b`, constant covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct Conditional {
    /// `Sigma_me Sigma_ee^-1`, `d_out x d_in` (the paper's `A_k` of eq. 12).
    pub a: DMatrix<f64>,
    /// `mu_m - a mu_e`, length `d_out` (the paper's `B_k`).
    pub b: DVector<f64>,
    /// `Sigma_mm - Sigma_me Sigma_ee^-1 Sigma_em`, `d_out x d_out`.
    pub covariance: DMatrix<f64>,
}

/// Regression coefficients `Sigma_me Sigma_ee^-1` of a joint covariance
/// (`d x d`) split after `n_inputs`; `None` when `Sigma_ee` is not positive definite.
pub fn regression_coefficients(covariance: &DMatrix<f64>, n_inputs: usize) -> Option<DMatrix<f64>> {
    let d = covariance.nrows();
    let see = covariance.view((0, 0), (n_inputs, n_inputs)).into_owned();
    let sem = covariance
        .view((0, n_inputs), (n_inputs, d - n_inputs))
        .into_owned();
    // Sigma_ee^-1 Sigma_em = (Sigma_me Sigma_ee^-1)^T, Sigma_ee symmetric.
    let chol = see.cholesky()?;
    Some(chol.solve(&sem).transpose())
}

/// Conditions `N(mean, covariance)` (`d`, `d x d`) on its first `n_inputs`
/// coordinates (`0 < n_inputs < d`).
pub fn condition(
    mean: &DVector<f64>,
    covariance: &DMatrix<f64>,
    n_inputs: usize,
) -> Option<Conditional> {
    let d = mean.len();
    let n_out = d - n_inputs;
    let a = regression_coefficients(covariance, n_inputs)?;
    let mu_e = mean.rows(0, n_inputs);
    let mu_m = mean.rows(n_inputs, n_out);
    let b = mu_m - &a * mu_e;
    let smm = covariance.view((n_inputs, n_inputs), (n_out, n_out));
    let sem = covariance.view((0, n_inputs), (n_inputs, n_out));
    let mut cov = smm - &a * sem;
    // Symmetrise: the product above is symmetric only up to rounding.
    cov = (&cov + cov.transpose()) * 0.5;
    Some(Conditional {
        a,
        b,
        covariance: cov,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logsumexp_survives_huge_and_tiny_terms() {
        assert_eq!(logsumexp(&[]), f64::NEG_INFINITY);
        assert_eq!(
            logsumexp(&[f64::NEG_INFINITY, f64::NEG_INFINITY]),
            f64::NEG_INFINITY
        );
        // Naive exp() overflows at 710 and underflows below -745.
        let big = logsumexp(&[1e4, 1e4 - 2f64.ln()]);
        assert!((big - (1e4 + 1.5f64.ln())).abs() < 1e-9, "{big}");
        let small = logsumexp(&[-1e4, -1e4, -1e4]);
        assert!((small - (-1e4 + 3f64.ln())).abs() < 1e-9, "{small}");
        // A negligible term next to a dominant one, in either order.
        assert_eq!(logsumexp(&[0.0, -800.0]), 0.0);
        assert_eq!(logsumexp(&[-800.0, 0.0]), 0.0);
        assert_eq!(logsumexp(&[f64::NEG_INFINITY, 3.0]), 3.0);
        // Ordinary values against the direct formula.
        let v = [0.3, -1.2, 2.5, 0.0];
        let direct = v.iter().map(|x: &f64| x.exp()).sum::<f64>().ln();
        assert!((logsumexp(&v) - direct).abs() < 1e-14);
    }

    #[test]
    fn normalised_log_weights_are_the_softmax() {
        let mut v = [1e4, 1e4 - 2f64.ln(), -1e4];
        let lse = normalise_log_weights(&mut v);
        assert!((lse - (1e4 + 1.5f64.ln())).abs() < 1e-9);
        // 1e4 - ln 2 is only exact to ~2e-12, hence the tolerance.
        assert!((v[0] - 2.0 / 3.0).abs() < 1e-11 && (v[1] - 1.0 / 3.0).abs() < 1e-11);
        assert_eq!(v[2], 0.0);
        // Just inside the cut-off the weight is kept, just outside it is zero.
        let mut edge = [0.0, -49.0, -51.0];
        let lse = normalise_log_weights(&mut edge);
        assert!((edge[1] - (-49f64).exp()).abs() < 1e-30 && edge[2] == 0.0);
        assert!((lse - logsumexp(&[0.0, -49.0, -51.0])).abs() < 1e-15);
        let mut none = [f64::NEG_INFINITY; 2];
        assert_eq!(normalise_log_weights(&mut none), f64::NEG_INFINITY);
        assert_eq!(none, [0.0, 0.0]);
    }

    #[test]
    fn column_softmax_matches_the_row_softmax() {
        // 33 groups of rows cross the product-then-ln boundary; the last 5 are padding.
        let (k, stride, valid) = (3, 33 * LANES, 33 * LANES - 5);
        let mut rows: Vec<[f64; 3]> = (0..stride)
            .map(|i| {
                let t = i as f64;
                [-3.0 * t.sin(), 400.0 + (0.3 * t).cos(), -0.01 * t]
            })
            .collect();
        rows[1] = [f64::NEG_INFINITY, 2.0, -60.0];
        rows[2] = [5.0, 5.0 - 49.0, 5.0 - 51.0];
        let mut cols = vec![0.0; k * stride];
        for (i, r) in rows.iter().enumerate() {
            for c in 0..k {
                cols[c * stride + i] = r[c];
            }
        }
        let total = normalise_log_weight_columns(&mut cols, k, stride, valid);
        let mut expected = 0.0;
        for (i, r) in rows.iter_mut().enumerate() {
            let lse = normalise_log_weights(r);
            for c in 0..k {
                let got = cols[c * stride + i];
                if i < valid {
                    assert!((got - r[c]).abs() <= 1e-15 * r[c].max(1e-300), "row {i}");
                    assert_eq!(got == 0.0, r[c] == 0.0, "row {i} component {c}");
                    continue;
                }
                assert_eq!(got, 0.0, "padding row {i}");
            }
            if i < valid {
                expected += lse;
            }
        }
        assert!(
            (total - expected).abs() < 1e-13 * expected.abs(),
            "{total} vs {expected}"
        );

        let mut dead = vec![0.0; 2 * LANES];
        dead[..LANES].fill(f64::NEG_INFINITY);
        dead[LANES..].fill(f64::NEG_INFINITY);
        assert_eq!(
            normalise_log_weight_columns(&mut dead, 2, LANES, LANES),
            f64::NEG_INFINITY
        );
        assert!(dead.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn column_log_densities_match_the_row_ones() {
        for d in [1, 3, 10] {
            let mean = DVector::from_fn(d, |j, _| 0.1 * j as f64 - 0.2);
            let b = DMatrix::from_fn(d, d, |i, j| ((i * 7 + j * 3) % 5) as f64 * 0.1);
            let cov = &b * b.transpose() + DMatrix::identity(d, d) * 0.05;
            let f = GaussianFactor::new(&mean, &cov).unwrap();
            let stride = 2 * LANES;
            let xt: Vec<f64> = (0..d * stride).map(|v| (v as f64 * 0.37).sin()).collect();
            let mut out = vec![0.0; stride];
            let mut dynamic = vec![0.0; stride];
            f.log_density_columns(Dynamic(d), &xt, stride, -0.5, &mut dynamic);
            if d == 3 {
                f.log_density_columns(Fixed::<3>, &xt, stride, -0.5, &mut out);
                assert_eq!(out, dynamic);
            }
            for (i, got) in dynamic.iter().enumerate() {
                let row: Vec<f64> = (0..d).map(|j| xt[j * stride + i]).collect();
                let expected = -0.5 + f.log_density(&row);
                assert!(
                    (got - expected).abs() < 1e-12,
                    "d={d} row {i}: {got} vs {expected}"
                );
            }
        }
    }

    #[test]
    fn online_weights_give_the_softmax_weighted_mean() {
        let terms = [-3.0, 5.0, 1.0, 7.0, -50.0];
        let values = [1.0, 2.0, 3.0, 4.0, 5.0];
        let mut lse = OnlineLogSumExp::new();
        let mut acc = 0.0;
        for (t, v) in terms.iter().zip(values) {
            let (rescale, w) = lse.push(*t);
            acc = acc * rescale + w * v;
        }
        let z = logsumexp(&terms);
        let expected: f64 = terms
            .iter()
            .zip(values)
            .map(|(t, v)| (t - z).exp() * v)
            .sum();
        assert!((acc / lse.scaled_sum() - expected).abs() < 1e-14);
        assert!((lse.value() - z).abs() < 1e-14);
    }

    #[test]
    fn log_density_matches_the_closed_form_in_two_dimensions() {
        let mean = DVector::from_vec(vec![1.0, -2.0]);
        let cov = DMatrix::from_row_slice(2, 2, &[2.0, 0.6, 0.6, 1.0]);
        let f = GaussianFactor::new(&mean, &cov).unwrap();
        let x = [0.5, -1.0];
        let det: f64 = 2.0 * 1.0 - 0.36;
        let (dx, dy) = (x[0] - 1.0, x[1] + 2.0);
        // Inverse of [[a, b], [b, c]] is [[c, -b], [-b, a]] / det.
        let q = (1.0 * dx * dx - 2.0 * 0.6 * dx * dy + 2.0 * dy * dy) / det;
        let expected = -LN_2PI - 0.5 * det.ln() - 0.5 * q;
        assert!((f.log_density(&x) - expected).abs() < 1e-13);
        let mut scratch = [0.0; 2];
        assert!((f.log_density_dim(Fixed::<2>, &x, &mut scratch) - expected).abs() < 1e-13);
        assert!((f.log_density_dim(Dynamic(2), &x, &mut scratch) - expected).abs() < 1e-13);
        let not_pd = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(GaussianFactor::new(&mean, &not_pd).is_none());
    }

    #[test]
    fn conditioning_a_bivariate_gaussian_gives_the_textbook_line() {
        // x ~ N(1, 4), y = 0.5 x + noise(var 1): cov(x, y) = 2, var(y) = 2.
        let mean = DVector::from_vec(vec![1.0, 0.5]);
        let cov = DMatrix::from_row_slice(2, 2, &[4.0, 2.0, 2.0, 2.0]);
        let c = condition(&mean, &cov, 1).unwrap();
        assert!((c.a[(0, 0)] - 0.5).abs() < 1e-15);
        assert!((c.b[0] - 0.0).abs() < 1e-15);
        assert!((c.covariance[(0, 0)] - 1.0).abs() < 1e-15);
    }
}
