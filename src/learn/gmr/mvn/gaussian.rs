//! A Gaussian prepared once for many log-density evaluations: the E-step's
//! and the regression's inner loop.

use nalgebra::{DMatrix, DVector, Dim};

use super::dim::LANES;

/// `ln(2 pi)`.
const LN_2PI: f64 = 1.837_877_066_409_345_5;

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
    /// the E-step's inner loop. With a compile-time [`Const`](nalgebra::Const) dimension every loop has a
    /// constant trip count and unrolls; that is what makes EM fast for the
    /// usual 3 to 8 joint coordinates.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // constant-bound indexing is what unrolls
    pub fn log_density_dim<D: Dim>(&self, dim: D, x: &[f64], diff: &mut [f64]) -> f64 {
        let d = dim.value();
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
        let d = dim.value();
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

#[cfg(test)]
mod tests {
    use nalgebra::{Const, Dyn};

    use super::*;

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
            f.log_density_columns(Dyn(d), &xt, stride, -0.5, &mut dynamic);
            if d == 3 {
                f.log_density_columns(Const::<3>, &xt, stride, -0.5, &mut out);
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
        assert!((f.log_density_dim(Const::<2>, &x, &mut scratch) - expected).abs() < 1e-13);
        assert!((f.log_density_dim(Dyn(2), &x, &mut scratch) - expected).abs() < 1e-13);
        let not_pd = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(GaussianFactor::new(&mean, &not_pd).is_none());
    }
}
