//! One local fit: the kernel weights of a query's neighbours and the
//! weighted (ridge) least-squares line through them, on the stack.
//!
//! The least squares `min sum_i w_i |y_i - b0 - B (x_i - q)|^2 + lambda s^2 |B|^2`
//! (weights summing to 1, `s^2 = tr(S) / d`) is solved about the weighted mean `xbar` of the
//! neighbours instead of the query: the intercept then decouples, `ybar`,
//! and the slopes solve `(S + lambda s^2 I) B = C` with `S` the weighted
//! covariance of the inputs and `C` their weighted cross-covariance with the
//! outputs, a `d x d` Cholesky. The prediction `ybar + B' (q - xbar)` is the
//! same number the query-centred problem gives (only the penalty-free
//! intercept moves), and the system is as well conditioned as the
//! neighbourhood's spread allows.

use super::hyperparams::{Kernel, LwrValidParams, MAX_K};
use crate::learn::index::{Neighbour, Rows};
use crate::learn::model::MAX_IO;

/// Widest input or output a local fit holds on the stack.
pub const MAX_WIDTH: usize = MAX_IO;

/// A Cholesky pivot at or below this fraction of the largest diagonal entry
/// of `S + lambda s^2 I` means the neighbours do not span every input
/// direction (they lie on a line or a plane) and no ridge lifts it: the fit
/// then answers with the weighted mean, whose slope is zero.
const PIVOT_TOL: f64 = 1e-12;

/// The weight of a neighbour at `r = d / h` of the bandwidth.
#[inline]
fn kernel_weight(kernel: Kernel, r: f64) -> f64 {
    match kernel {
        Kernel::Tricube => {
            if r >= 1.0 {
                0.0
            } else {
                let t = 1.0 - r * r * r;
                t * t * t
            }
        }
        Kernel::Gaussian => (-2.0 * r * r).exp(),
    }
}

/// The local fit of one query, every buffer sized for the largest k and
/// width so that nothing is allocated.
pub(super) struct LocalFit {
    /// Normalised weights of the neighbours, in the order of `nb`.
    pub w: [f64; MAX_K],
    /// The bandwidth: the distance of the k-th nearest neighbour.
    pub h: f64,
    pub xbar: [f64; MAX_WIDTH],
    pub ybar: [f64; MAX_WIDTH],
    /// The ridge added to the diagonal of `S`: `lambda s^2`.
    pub lift: f64,
    /// Lower Cholesky factor of `S + lambda s^2 I`, `d x d` row-major.
    pub chol: [f64; MAX_WIDTH * MAX_WIDTH],
    /// The slopes `B`, `d x m` row-major: `coef[i * m + j]` is
    /// d(output j)/d(input i).
    pub coef: [f64; MAX_WIDTH * MAX_WIDTH],
    /// False when only the weighted mean was fitted (degree 0, or
    /// neighbours that span too few directions).
    pub linear: bool,
    pub d: usize,
    pub m: usize,
    pub k: usize,
}

impl LocalFit {
    /// Weights the neighbours `nb` of a query (sorted nearest first) and
    /// fits the local model; `linear` asks for the slopes (degree 1), else
    /// the weighted mean alone. A neighbour's rows are read at its
    /// [`Neighbour::slot`]: `inputs` and `outputs` are in the index's leaf
    /// order.
    pub fn new(
        params: &LwrValidParams,
        inputs: Rows<'_>,
        outputs: Rows<'_>,
        nb: &[Neighbour],
        linear: bool,
    ) -> Self {
        let (d, m, k) = (inputs.n_cols(), outputs.n_cols(), nb.len());
        debug_assert!(d <= MAX_WIDTH && m <= MAX_WIDTH && (1..=MAX_K).contains(&k));
        let mut fit = LocalFit {
            w: [0.0; MAX_K],
            h: nb[k - 1].dist_sq.sqrt(),
            xbar: [0.0; MAX_WIDTH],
            ybar: [0.0; MAX_WIDTH],
            lift: 0.0,
            chol: [0.0; MAX_WIDTH * MAX_WIDTH],
            coef: [0.0; MAX_WIDTH * MAX_WIDTH],
            linear: false,
            d,
            m,
            k,
        };
        fit.weigh(params.kernel(), nb);
        fit.means(inputs, outputs, nb);
        if linear {
            fit.linear = fit.slopes(params.ridge(), inputs, outputs, nb);
        }
        fit
    }

    /// `w` = the kernel weights normalised to sum 1; equal weights when the
    /// kernel gives none (k = 1 under tricube, every neighbour at the
    /// bandwidth, or all of them on the query).
    fn weigh(&mut self, kernel: Kernel, nb: &[Neighbour]) {
        let w = &mut self.w[..self.k];
        let mut total = 0.0;
        if self.h > 0.0 {
            for (w, n) in w.iter_mut().zip(nb) {
                *w = kernel_weight(kernel, n.dist_sq.sqrt() / self.h);
                total += *w;
            }
        }
        if !(total > 0.0 && total.is_finite()) {
            w.fill(1.0);
            total = self.k as f64;
        }
        for w in w.iter_mut() {
            *w /= total;
        }
    }

    fn means(&mut self, inputs: Rows<'_>, outputs: Rows<'_>, nb: &[Neighbour]) {
        let (d, m) = (self.d, self.m);
        for (w, n) in self.w[..self.k].iter().zip(nb) {
            for (a, x) in self.xbar[..d].iter_mut().zip(inputs.row(n.slot)) {
                *a += w * x;
            }
            for (a, y) in self.ybar[..m].iter_mut().zip(outputs.row(n.slot)) {
                *a += w * y;
            }
        }
    }

    /// Builds and solves `(S + lambda s^2 I) B = C`; false when `S + lambda s^2 I`
    /// is (numerically) singular.
    fn slopes(
        &mut self,
        ridge: f64,
        inputs: Rows<'_>,
        outputs: Rows<'_>,
        nb: &[Neighbour],
    ) -> bool {
        let (d, m) = (self.d, self.m);
        let s = &mut self.chol;
        let c = &mut self.coef;
        let mut dx = [0.0; MAX_WIDTH];
        let mut dy = [0.0; MAX_WIDTH];
        for (w, n) in self.w[..self.k].iter().zip(nb) {
            for (i, (z, x)) in dx[..d].iter_mut().zip(inputs.row(n.slot)).enumerate() {
                *z = x - self.xbar[i];
            }
            for (j, (z, y)) in dy[..m].iter_mut().zip(outputs.row(n.slot)).enumerate() {
                *z = y - self.ybar[j];
            }
            for i in 0..d {
                let wx = w * dx[i];
                for (a, x) in s[i * d..i * d + i + 1].iter_mut().zip(&dx[..=i]) {
                    *a += wx * x;
                }
                for (a, y) in c[i * m..(i + 1) * m].iter_mut().zip(&dy[..m]) {
                    *a += wx * y;
                }
            }
        }
        let trace: f64 = (0..d).map(|i| s[i * d + i]).sum();
        let lift = ridge * trace / d as f64;
        self.lift = lift;
        let mut largest = 0.0f64;
        for i in 0..d {
            s[i * d + i] += lift;
            largest = largest.max(s[i * d + i]);
        }
        if !cholesky_in_place(s, d, PIVOT_TOL * largest) {
            c[..d * m].fill(0.0);
            return false;
        }
        for j in 0..m {
            solve_column(s, d, c, m, j);
        }
        true
    }

    /// The prediction at `query`: `ybar + B' (query - xbar)`.
    pub fn predict_into(&self, query: &[f64], out: &mut [f64]) {
        let (d, m) = (self.d, self.m);
        out.copy_from_slice(&self.ybar[..m]);
        if self.linear {
            for (i, (q, x)) in query[..d].iter().zip(&self.xbar[..d]).enumerate() {
                let dq = q - x;
                for (o, b) in out.iter_mut().zip(&self.coef[i * m..(i + 1) * m]) {
                    *o += b * dq;
                }
            }
        }
    }

    /// The slopes as the `m x d` Jacobian d(output)/d(input), row-major;
    /// zero when no slope was fitted.
    pub fn jacobian_into(&self, jac: &mut [f64]) {
        let (d, m) = (self.d, self.m);
        for j in 0..m {
            for i in 0..d {
                jac[j * d + i] = if self.linear {
                    self.coef[i * m + j]
                } else {
                    0.0
                };
            }
        }
    }

    /// `v = (S + lambda s^2 I)^-1 r` for a `d`-vector `r`, in place.
    pub fn solve_vector(&self, r: &mut [f64]) {
        let d = self.d;
        let mut col = [0.0; MAX_WIDTH];
        col[..d].copy_from_slice(&r[..d]);
        solve_column(&self.chol, d, &mut col, 1, 0);
        r[..d].copy_from_slice(&col[..d]);
    }
}

/// The lower Cholesky factor of the symmetric `d x d` matrix whose lower
/// triangle is in `a` (row-major), in place; false when a pivot is at or
/// below `tol`.
fn cholesky_in_place(a: &mut [f64], d: usize, tol: f64) -> bool {
    for j in 0..d {
        let mut pivot = a[j * d + j];
        for p in 0..j {
            pivot -= a[j * d + p] * a[j * d + p];
        }
        // Written so that a NaN pivot fails too.
        if pivot.is_nan() || pivot <= tol {
            return false;
        }
        let l = pivot.sqrt();
        a[j * d + j] = l;
        for i in j + 1..d {
            let mut v = a[i * d + j];
            for p in 0..j {
                v -= a[i * d + p] * a[j * d + p];
            }
            a[i * d + j] = v / l;
        }
    }
    true
}

/// Solves `L L' x = b` for column `j` of the `d x m` row-major `b`, in place.
fn solve_column(l: &[f64], d: usize, b: &mut [f64], m: usize, j: usize) {
    for i in 0..d {
        let mut v = b[i * m + j];
        for p in 0..i {
            v -= l[i * d + p] * b[p * m + j];
        }
        b[i * m + j] = v / l[i * d + i];
    }
    for i in (0..d).rev() {
        let mut v = b[i * m + j];
        for p in i + 1..d {
            v -= l[p * d + i] * b[p * m + j];
        }
        b[i * m + j] = v / l[i * d + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kernels_fall_from_one_at_the_query() {
        for k in [Kernel::Tricube, Kernel::Gaussian] {
            assert_eq!(kernel_weight(k, 0.0), 1.0);
            assert!(kernel_weight(k, 0.3) > kernel_weight(k, 0.6));
        }
        assert_eq!(kernel_weight(Kernel::Tricube, 1.0), 0.0);
        assert_eq!(
            kernel_weight(Kernel::Tricube, 0.5),
            (1.0f64 - 0.125).powi(3)
        );
        assert_eq!(kernel_weight(Kernel::Gaussian, 1.0), (-2.0f64).exp());
    }

    #[test]
    fn cholesky_solves_a_small_system_and_refuses_a_singular_one() {
        // A = [[4, 2], [2, 3]], b = [2, 1] -> x = [0.5, 0].
        let mut a = [4.0, 0.0, 2.0, 3.0];
        assert!(cholesky_in_place(&mut a, 2, 0.0));
        let mut b = [2.0, 1.0];
        solve_column(&a, 2, &mut b, 1, 0);
        assert!((b[0] - 0.5).abs() < 1e-15 && b[1].abs() < 1e-15, "{b:?}");
        let mut singular = [1.0, 0.0, 1.0, 1.0];
        assert!(!cholesky_in_place(&mut singular, 2, 1e-12));
    }
}
