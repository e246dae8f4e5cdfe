//! Choosing the ridge penalty from the fit's own normal equations: one
//! eigendecomposition `A'A = V diag(s) V'` of the design (`A = H`, or
//! `[H | X | 1]` with a linear part) gives every penalty's solution
//! `beta = V diag(1 / (s + lambda)) V'A'Y`, so generalised cross-validation
//! (GCV) costs O(k m) per penalty, and, with the rows rotated into the
//! eigenbasis once, the exact leave-one-out error (PRESS) O(n k m).
//!
//! GCV, `n RSS / (n - tr(hat))^2` (Golub, Heath and Wahba), needs only the
//! Gram sums the fit streams anyway; PRESS, `sum_i (e_i / (1 - h_ii))^2`,
//! needs the hat diagonal and so one more pass over H and `n k^2` work,
//! about the Gram pass again.

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
use faer::{Mat, Par};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::errors::ElmError;
use super::hyperparams::ElmValidParams;
use super::layers::{Layers, draw_hidden};
use super::model::check_training;
use super::packed::BLOCK;
use super::solve::{design_normal_equations, inputs_beside_outputs};
use super::stream::{Augmented, augmented_block};
use crate::matrix::RowMatrix;
use crate::simd::clear_upper_vector_state;

/// How a ridge penalty is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RidgeCriterion {
    /// Generalised cross-validation: from the Gram sums alone.
    #[default]
    Gcv,
    /// The exact leave-one-out squared error: one more pass over H.
    Press,
}

/// The penalties tried, as powers of ten of the mean eigenvalue of `A'A`
/// (the scale of its diagonal): from `1e-10` of it, where the solution is the
/// least-squares one to the accuracy the scores can tell, to the scale
/// itself, where the fit is mostly penalty, in half decades.
pub const RIDGE_DECADES: std::ops::RangeInclusive<i32> = -20..=0;

/// One penalty and its score (lower is better).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RidgeScore {
    pub ridge: f64,
    pub score: f64,
}

/// The scores of every penalty tried and the best one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RidgePath {
    pub criterion: RidgeCriterion,
    pub scores: Vec<RidgeScore>,
    /// The penalty of the lowest score (the larger penalty on a tie).
    pub best: f64,
}

/// The eigenbasis of the design's normal equations.
struct Eigen {
    /// Eigenvalues of `A'A`, negative rounding clamped to 0.
    values: Vec<f64>,
    /// Eigenvectors, `k x k`, one per column.
    vectors: Mat<f64>,
}

fn eigen(g: &DMatrix<f64>) -> Result<Eigen, ElmError> {
    let k = g.nrows();
    let a = Mat::<f64>::from_fn(k, k, |i, j| g[(i, j)]);
    let mut s = Diag::<f64>::zeros(k);
    let mut u = Mat::<f64>::zeros(k, k);
    let mut mem = MemBuffer::new(self_adjoint_evd_scratch::<f64>(
        k,
        ComputeEigenvectors::Yes,
        Par::Seq,
        Default::default(),
    ));
    let done = self_adjoint_evd(
        a.as_ref(),
        s.as_mut(),
        Some(u.as_mut()),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    clear_upper_vector_state();
    done.map_err(|_| ElmError::SvdFailed)?;
    let values = (0..k).map(|i| s.column_vector()[i].max(0.0)).collect();
    Ok(Eigen { values, vectors: u })
}

/// `V'C`: `k x m`.
fn rotate(e: &Eigen, c: &DMatrix<f64>) -> DMatrix<f64> {
    let k = c.nrows();
    DMatrix::from_fn(k, c.ncols(), |q, j| {
        (0..k).map(|i| e.vectors[(i, q)] * c[(i, j)]).sum()
    })
}

/// The penalties of [`RIDGE_DECADES`] for eigenvalues `values`.
fn grid(values: &[f64]) -> Vec<f64> {
    let scale = values.iter().sum::<f64>() / values.len().max(1) as f64;
    let scale = if scale > 0.0 { scale } else { 1.0 };
    RIDGE_DECADES
        .map(|e| scale * 10f64.powf(f64::from(e) / 2.0))
        .collect()
}

fn best(scores: &[RidgeScore]) -> f64 {
    scores
        .iter()
        .filter(|s| s.score.is_finite())
        .min_by(|a, b| {
            a.score
                .total_cmp(&b.score)
                .then(b.ridge.total_cmp(&a.ridge))
        })
        .or(scores.first())
        .map_or(0.0, |s| s.ridge)
}

impl ElmValidParams {
    /// Scores every penalty of [`RIDGE_DECADES`] for this hidden layer (the
    /// one [`fit`](crate::learn::Learner::fit) draws from the seed) on
    /// `inputs` (`n x d_in`) and `outputs` (`n x d_out`), by `criterion`,
    /// with the linear part when `linear` is set. The `ridge` setting itself
    /// is not used. Deterministic, as the fit.
    pub fn ridge_path(
        &self,
        inputs: &RowMatrix,
        outputs: &RowMatrix,
        criterion: RidgeCriterion,
    ) -> Result<RidgePath, ElmError> {
        check_training(inputs, outputs)?;
        let (input_weights, biases) = draw_hidden(self, inputs.n_cols());
        let l = biases.len();
        let hidden = Layers::new(
            self.activation(),
            input_weights,
            biases,
            RowMatrix::zeros(l, 0),
        );
        let (targets, k) = if self.linear() {
            (
                inputs_beside_outputs(inputs, outputs),
                l + inputs.n_cols() + 1,
            )
        } else {
            (outputs.clone(), l)
        };
        let aug = Augmented::new(&hidden, inputs, &targets, self.block_rows());
        let (g, c, yty) = design_normal_equations(&aug, k);
        let e = eigen(&g)?;
        let ct = rotate(&e, &c);
        let lambdas = grid(&e.values);
        let scores: Vec<RidgeScore> = match criterion {
            RidgeCriterion::Gcv => {
                let n = inputs.n_rows() as f64;
                lambdas
                    .iter()
                    .map(|&lambda| RidgeScore {
                        ridge: lambda,
                        score: gcv(&e.values, &ct, &yty, n, lambda),
                    })
                    .collect()
            }
            RidgeCriterion::Press => press(&aug, k, &e, &ct, &lambdas),
        };
        Ok(RidgePath {
            criterion,
            best: best(&scores),
            scores,
        })
    }
}

/// `n RSS / (n - tr)^2` with `RSS = Y'Y - sum_q ct_q^2 (s_q + 2 lambda) / (s_q + lambda)^2`
/// and `tr = sum_q s_q / (s_q + lambda)`; infinite when the hat matrix's
/// trace reaches `n` (as many effective parameters as rows).
fn gcv(values: &[f64], ct: &DMatrix<f64>, yty: &[f64], n: f64, lambda: f64) -> f64 {
    let mut explained = 0.0;
    let mut trace = 0.0;
    for (q, &s) in values.iter().enumerate() {
        let inv = 1.0 / (s + lambda);
        trace += s * inv;
        let w = (s + 2.0 * lambda) * inv * inv;
        explained += (0..ct.ncols())
            .map(|j| ct[(q, j)] * ct[(q, j)])
            .sum::<f64>()
            * w;
    }
    let rss = (yty.iter().sum::<f64>() - explained).max(0.0);
    let dof = n - trace;
    if dof <= 0.0 {
        f64::INFINITY
    } else {
        n * rss / (dof * dof)
    }
}

/// The exact leave-one-out squared error per penalty: each row's residual
/// `e_i = y_i - z_i' D ct` and leverage `h_ii = z_i' D z_i` with `z_i = V'a_i`
/// and `D = diag(1 / (s + lambda))`, summed as `(e_i / (1 - h_ii))^2`.
fn press(
    aug: &Augmented,
    k: usize,
    e: &Eigen,
    ct: &DMatrix<f64>,
    lambdas: &[f64],
) -> Vec<RidgeScore> {
    let m = ct.ncols();
    let w = aug.width * BLOCK;
    // Per block: sum over its rows of the squared leave-one-out errors, per penalty.
    let parts: Vec<Vec<f64>> = aug.map_blocks(|job| {
        let rows = job.inputs.len() / aug.inputs.n_cols();
        let mut a = vec![[0.0; BLOCK]; rows * aug.width];
        augmented_block(job, &mut a);
        let a = a.as_flattened();
        let mut z = vec![0.0; k];
        let mut sums = vec![0.0; lambdas.len()];
        for row in a.chunks_exact(w).take(rows) {
            for (q, zq) in z.iter_mut().enumerate() {
                *zq = (0..k).map(|i| e.vectors[(i, q)] * row[i]).sum();
            }
            for (sum, &lambda) in sums.iter_mut().zip(lambdas) {
                let mut h = 0.0;
                let mut fit = vec![0.0; m];
                for (q, zq) in z.iter().enumerate() {
                    let inv = 1.0 / (e.values[q] + lambda);
                    h += zq * zq * inv;
                    for (j, f) in fit.iter_mut().enumerate() {
                        *f += zq * inv * ct[(q, j)];
                    }
                }
                let denom = 1.0 - h;
                for (j, f) in fit.iter().enumerate() {
                    let r = (row[k + j] - f) / denom;
                    *sum += r * r;
                }
            }
        }
        sums
    });
    lambdas
        .iter()
        .enumerate()
        .map(|(t, &lambda)| RidgeScore {
            ridge: lambda,
            score: parts.iter().map(|p| p[t]).sum(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::ParamGuard;
    use crate::learn::elm::hyperparams::ElmParams;
    use crate::learn::elm::testing::*;

    /// The design `A` as plain rows: H, then X and 1 with a linear part.
    fn design(params: &ElmValidParams, x: &RowMatrix) -> DMatrix<f64> {
        let (w, b) = draw_hidden(params, x.n_cols());
        let h = Layers::new(
            params.activation(),
            w,
            b,
            RowMatrix::zeros(params.n_hidden(), 0),
        )
        .hidden_matrix(x);
        let (l, d) = (h.n_cols(), x.n_cols());
        let extra = if params.linear() { d + 1 } else { 0 };
        DMatrix::from_fn(x.n_rows(), l + extra, |i, j| match j {
            j if j < l => h.get(i, j),
            j if j < l + d => x.get(i, j - l),
            _ => 1.0,
        })
    }

    /// `cond(A'A + lambda I) <= 1e6`: where any two solves, ours or the
    /// brute force, agree to 1e-9 (sigmoids of small inputs are nearly
    /// affine, so with a linear part A'A itself is nearly singular and the
    /// smallest penalties measure the rounding of the brute force).
    fn well_conditioned(a: &DMatrix<f64>, ridge: f64) -> bool {
        let s = (a.transpose() * a).symmetric_eigenvalues();
        (s.max() + ridge) / (s.min().max(0.0) + ridge) <= 1e6
    }

    /// Queries in [-1, 1], as `IkModel` scales them: far larger inputs
    /// saturate the sigmoids into near-constant columns, and the smallest
    /// penalties would test the conditioning of the brute force instead.
    fn scaled_queries(n: usize) -> RowMatrix {
        let q = queries(n);
        RowMatrix::from_vec(n, 3, q.as_slice().iter().map(|v| v / 7.2).collect()).unwrap()
    }

    /// Brute force: for each row, the ridge solution of the other rows,
    /// by an independent dense solve, and its squared error on the row.
    fn leave_one_out(a: &DMatrix<f64>, y: &RowMatrix, lambda: f64) -> f64 {
        let (n, k) = a.shape();
        let yy = DMatrix::from_fn(n, y.n_cols(), |i, j| y.get(i, j));
        (0..n)
            .map(|out| {
                let keep: Vec<usize> = (0..n).filter(|&i| i != out).collect();
                let ak = a.select_rows(&keep);
                let yk = yy.select_rows(&keep);
                let lhs = ak.transpose() * &ak + DMatrix::identity(k, k) * lambda;
                let beta = lhs.lu().solve(&(ak.transpose() * yk)).unwrap();
                let pred = a.row(out) * beta;
                (0..y.n_cols())
                    .map(|j| (yy[(out, j)] - pred[j]).powi(2))
                    .sum::<f64>()
            })
            .sum()
    }

    #[test]
    fn press_equals_brute_force_leave_one_out() {
        let x = scaled_queries(60);
        let y = targets(&x);
        for linear in [false, true] {
            // Blocks of 25 rows: the per-block sums are added in order.
            let p = ElmParams::new(7)
                .seed(3)
                .linear(linear)
                .block_rows(25)
                .check()
                .unwrap();
            let path = p.ridge_path(&x, &y, RidgeCriterion::Press).unwrap();
            let a = design(&p, &x);
            let tested = path.scores.iter().filter(|s| well_conditioned(&a, s.ridge));
            assert!(
                tested.count() >= 10,
                "linear {linear}: too few penalties tested"
            );
            for s in path.scores.iter().filter(|s| well_conditioned(&a, s.ridge)) {
                let brute = leave_one_out(&a, &y, s.ridge);
                assert!(
                    (s.score - brute).abs() <= 1e-9 * brute,
                    "linear {linear}, ridge {:e}: {} vs {brute}",
                    s.ridge,
                    s.score
                );
            }
        }
    }

    #[test]
    fn gcv_equals_its_formula_on_the_explicit_hat_matrix() {
        let x = scaled_queries(50);
        let y = targets(&x);
        let p = ElmParams::new(9).seed(5).linear(true).check().unwrap();
        let path = p.ridge_path(&x, &y, RidgeCriterion::Gcv).unwrap();
        let a = design(&p, &x);
        let (n, k) = a.shape();
        let yy = DMatrix::from_fn(n, 2, |i, j| y.get(i, j));
        for s in path.scores.iter().filter(|s| well_conditioned(&a, s.ridge)) {
            let hat = &a
                * (a.transpose() * &a + DMatrix::identity(k, k) * s.ridge)
                    .lu()
                    .try_inverse()
                    .unwrap()
                * a.transpose();
            let rss = (&yy - &hat * &yy).norm_squared();
            let dof = n as f64 - hat.trace();
            let direct = n as f64 * rss / (dof * dof);
            assert!(
                (s.score - direct).abs() <= 1e-9 * direct,
                "ridge {:e}: {} vs {direct}",
                s.ridge,
                s.score
            );
        }
        // The best is the lowest score.
        let low = path
            .scores
            .iter()
            .map(|s| s.score)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(
            path.scores
                .iter()
                .find(|s| s.ridge == path.best)
                .unwrap()
                .score,
            low
        );
    }
}
