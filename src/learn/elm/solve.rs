//! The output weights from the streamed `[H | Y]`: least squares by the
//! refined normal equations with a QR fallback, or ridge by Cholesky.
//!
//! The solve works in nalgebra's `DMatrix` from the Gram sums to beta;
//! the factorisations are faer's (blocked on its matrix products): the
//! Cholesky (see [`Llt`]), the QR, called on a buffer of its own inside
//! [`r_factor`], and the fallback's SVD (see [`min_norm_solve`]). The
//! result becomes a [`RowMatrix`] only at the end, for the fitted model.

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::qr::no_pivoting::factor as qr;
use faer::linalg::svd;
use faer::{Mat, Par};
use nalgebra::DMatrix;

use super::errors::ElmError;
use super::gram::{WIDE_COLUMNS, gram_wide};
use super::layers::Layers;
use super::llt::Llt;
use super::packed::{BLOCK, OUTPUT_GROUP};
use super::stream::{Augmented, augmented_block, gram_block, residual_block};
use crate::matrix::RowMatrix;
use crate::simd::clear_upper_vector_state;

/// The normal equations' pieces: `G = H'H` (`L x L`) and `C = H'Y`
/// (`L x m`), from the upper triangle of `[H | Y]'[H | Y]`.
pub(super) fn normal_equations(aug: &Augmented) -> (DMatrix<f64>, DMatrix<f64>) {
    let (g, c, _) = design_normal_equations(aug, aug.hidden.n_hidden());
    (g, c)
}

/// The normal equations of a design of the first `k` columns of `[H | T]`
/// (`T` = the augmented outputs: Y, or `[X | Y]` with a linear part, when
/// `k` is `L + d_in`): `A'A` (`k x k`), `A'Y` (`k x m`) and the diagonal of
/// `Y'Y` (`m`), where Y is the last `m = L + cols(T) - k` columns.
pub(super) fn design_normal_equations(
    aug: &Augmented,
    k: usize,
) -> (DMatrix<f64>, DMatrix<f64>, Vec<f64>) {
    let w = aug.width;
    let p = aug.hidden.n_hidden() + aug.outputs.n_cols();
    let m = p - k;
    let cols = w * BLOCK;
    let g = if cols >= WIDE_COLUMNS {
        gram_wide(aug)
    } else {
        aug.sum_blocks(BLOCK * w * w, gram_block)
    };
    let upper = |i: usize, j: usize| g[i.min(j) * cols + i.max(j)];
    (
        DMatrix::from_fn(k, k, upper),
        DMatrix::from_fn(k, m, |i, j| upper(i, k + j)),
        (0..m).map(|j| upper(k + j, k + j)).collect(),
    )
}

/// `[X | 1 | Y]`: the outputs a fit with a linear part streams beside H, so
/// every pass sees the inputs and a constant as `d_in + 1` more columns of
/// the design (the constant makes an affine map exact: no neuron is).
pub(super) fn inputs_beside_outputs(inputs: &RowMatrix, outputs: &RowMatrix) -> RowMatrix {
    let (d, m) = (inputs.n_cols(), outputs.n_cols());
    let mut xy = RowMatrix::zeros(inputs.n_rows(), d + 1 + m);
    for ((r, x), y) in xy.rows_mut().zip(inputs.rows()).zip(outputs.rows()) {
        r[..d].copy_from_slice(x);
        r[d] = 1.0;
        r[d + 1..].copy_from_slice(y);
    }
    xy
}

/// Refinement steps the least-squares solve takes at most.
const MAX_REFINEMENTS: usize = 6;

/// The refinement ends when the error it leaves, estimated as the step
/// times the contraction factor, is below this fraction of the solution.
/// For the paper's 45 sigmoids that is one step, which leaves beta far
/// closer to the QR solve's than any prediction can tell, where the normal
/// equations alone are visibly off; a second step would reach the QR
/// solve's accuracy for another full pass over H.
const CONVERGED: f64 = 1e-9;

/// Refinement that stops shrinking with corrections above this fraction of
/// the solution has not converged, and the fit solves by QR instead.
const STAGNATION_LIMIT: f64 = 1e-8;

/// Least squares `beta = H^+ Y` by the semi-normal equations with iterative
/// refinement: Cholesky of `G = H'H`, then `beta += G^-1 H'(Y - H beta)` with
/// the residual computed from H itself. Each step cuts the error by about
/// `cond(H)^2 eps` or better, and the fixed point is the least-squares solution to the
/// accuracy of a QR solve, for one more pass over H per step instead of a
/// factorisation of it; the steps stop at [`CONVERGED`]. Returns None, and
/// the caller solves by QR, when `G` is not positive definite or the
/// corrections do not shrink (rank-deficient or badly conditioned H: beyond
/// about 1e7).
pub(super) fn solve_refined(aug: &Augmented) -> Option<DMatrix<f64>> {
    let (l, m) = (aug.hidden.n_hidden(), aug.outputs.n_cols());
    let nc = aug.hidden.packed.n_chunks;
    let (g, c) = normal_equations(aug);
    let chol = Llt::new(&g)?;
    let diag = chol.diagonal();
    let dmax = diag.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let dmin = diag.iter().copied().fold(f64::INFINITY, f64::min);
    // cond(G) >= (dmax / dmin)^2: past 1 / (16 eps) refinement cannot converge.
    if dmin.is_nan() || dmin <= 0.0 || (dmax / dmin).powi(2) * 16.0 * f64::EPSILON > 1.0 {
        return None;
    }
    let mut beta = chol.solve(&c);
    let slots = m.div_ceil(OUTPUT_GROUP) * OUTPUT_GROUP;
    let cond_floor = (dmax / dmin).powi(2) * f64::EPSILON;
    let (mut previous, mut contraction) = (f64::INFINITY, None);
    for _ in 0..MAX_REFINEMENTS {
        let mut beta_t = vec![[0.0; BLOCK]; nc * slots];
        for j in 0..m {
            for i in 0..l {
                beta_t[(i / BLOCK) * slots + j][i % BLOCK] = beta[(i, j)];
            }
        }
        let hr = aug.sum_blocks(nc * slots, |job, hr| residual_block(job, &beta_t, hr));
        let delta = chol.solve(&DMatrix::from_fn(l, m, |i, j| {
            hr[((i / BLOCK) * slots + j) * BLOCK + i % BLOCK]
        }));
        beta += &delta;
        let (step, size) = (delta.amax(), beta.amax());
        if !step.is_finite() || !size.is_finite() {
            return None;
        }
        // The error left is about the contraction factor times this step.
        // The factor is about cond(G) eps, which the Cholesky diagonal bounds
        // from below, and about the relative size of the first correction
        // (the initial solve's error has the same origin): take the larger.
        let factor = contraction.get_or_insert((step / size).max(cond_floor));
        if *factor * step <= CONVERGED * size {
            return Some(beta);
        }
        if step > 0.25 * previous {
            // The corrections stopped shrinking: this is the rounding floor
            // of the residual, which bounds a QR solve's accuracy too, unless
            // it is large, when G was too ill-conditioned to converge.
            return (step <= STAGNATION_LIMIT * size).then_some(beta);
        }
        previous = step;
    }
    (previous <= STAGNATION_LIMIT * beta.amax()).then_some(beta)
}

/// The `p x p` upper-triangular R of the QR factorisation of the `rows x p`
/// matrix whose entry `(i, j)` is `value(i, j)`, computed sequentially so
/// its bits are reproducible. faer factors it in a `Mat` of its own: faer's
/// blocked kernels split their loops by the buffer's alignment, which its
/// own allocation fixes, so R keeps its bits whatever the caller holds.
fn r_factor(rows: usize, p: usize, value: impl Fn(usize, usize) -> f64) -> DMatrix<f64> {
    // Zero rows leave R unchanged and give faer a tall matrix.
    let mut a = Mat::<f64>::from_fn(
        rows.max(p),
        p,
        |i, j| if i < rows { value(i, j) } else { 0.0 },
    );
    let rows = a.nrows();
    let bs = qr::recommended_block_size::<f64>(rows, p);
    let mut coeff = Mat::<f64>::zeros(bs, p);
    let mut mem = MemBuffer::new(qr::qr_in_place_scratch::<f64>(
        rows,
        p,
        bs,
        Par::Seq,
        Default::default(),
    ));
    qr::qr_in_place(
        a.as_mut(),
        coeff.as_mut(),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    clear_upper_vector_state();
    // Below the diagonal faer leaves its Householder vectors; R is the rest.
    DMatrix::from_fn(p, p, |i, j| if i <= j { a[(i, j)] } else { 0.0 })
}

/// Least squares `beta = H^+ Y` with H streamed in blocks (TSQR): each block of
/// `[H | Y]` is reduced to its R factor, in parallel, and the stacked R factors,
/// in block order, are reduced once more, so no more than a block of H per
/// thread is ever held. Then `R_HH beta = R_HY` is solved through the SVD of
/// the `L x L` factor, with singular values below `max(n, L) * eps * s_max`
/// treated as zero (NumPy's rank rule), which gives the minimum-norm solution
/// when H is rank-deficient. The block layout and the reduction order depend
/// only on `n` and `block_rows`, so the result is the same on any thread count.
pub(super) fn solve_qr(aug: &Augmented) -> Result<DMatrix<f64>, ElmError> {
    solve_qr_design(aug, aug.hidden.n_hidden())
}

/// [`solve_qr`] for the design of the first `k` columns of `[H | T]` (see
/// [`design_normal_equations`]): `k x m` weights for the last `m` columns.
pub(super) fn solve_qr_design(aug: &Augmented, k: usize) -> Result<DMatrix<f64>, ElmError> {
    let n = aug.inputs.n_rows();
    let (p, w) = (
        aug.hidden.n_hidden() + aug.outputs.n_cols(),
        aug.width * BLOCK,
    );
    let (l, m) = (k, p - k);
    let parts: Vec<DMatrix<f64>> = aug.map_blocks(|job| {
        let rows = job.inputs.len() / aug.inputs.n_cols();
        let mut a = vec![[0.0; BLOCK]; rows * aug.width];
        augmented_block(job, &mut a);
        let a = a.as_flattened();
        r_factor(rows, p, |i, j| a[i * w + j])
    });
    let r = reduce_r_factors(parts, p);
    let r_hh = r.view((0, 0), (l, l)).into_owned();
    let r_hy = r.view((0, l), (l, m)).into_owned();
    min_norm_solve(&r_hh, &r_hy, n.max(l) as f64 * f64::EPSILON)
}

/// The R factor of the stacked R factors `parts` (each `p x p`, in block
/// order): stacks of up to [`STACK`] are factored at once, longer lists
/// are halved and the halves reduced in parallel, then stacked. The tree
/// depends on the number of parts alone, and a single QR of the whole
/// stack would run on one thread after the blocks' parallel QRs.
fn reduce_r_factors(parts: Vec<DMatrix<f64>>, p: usize) -> DMatrix<f64> {
    fn stack(parts: &[DMatrix<f64>], p: usize) -> DMatrix<f64> {
        match parts {
            [] => DMatrix::zeros(p, p),
            [one] => one.clone(),
            _ if parts.len() <= STACK => {
                r_factor(p * parts.len(), p, |i, j| parts[i / p][(i % p, j)])
            }
            _ => {
                let (a, b) = parts.split_at(parts.len() / 2);
                let (a, b) = rayon::join(|| stack(a, p), || stack(b, p));
                r_factor(
                    2 * p,
                    p,
                    |i, j| if i < p { a[(i, j)] } else { b[(i - p, j)] },
                )
            }
        }
    }
    stack(&parts, p)
}

/// R factors stacked into one QR at most: more halve the list (see
/// [`reduce_r_factors`]).
const STACK: usize = 4;

/// The minimum-norm solution of `R x = b` (`R` square, `b` with `m`
/// columns) by faer's SVD of R, singular values at or below `rel_tol`
/// times the largest taken as zero (NumPy's rank rule, for `rel_tol = max(n,
/// L) eps`). faer's SVD is blocked on its matrix products, where
/// nalgebra's is not: at a thousand neurons and more it was most of the
/// QR fallback's time.
fn min_norm_solve(
    r: &DMatrix<f64>,
    b: &DMatrix<f64>,
    rel_tol: f64,
) -> Result<DMatrix<f64>, ElmError> {
    let (k, m) = (r.nrows(), b.ncols());
    if k == 0 {
        return Ok(DMatrix::zeros(0, m));
    }
    let a = Mat::<f64>::from_fn(k, k, |i, j| r[(i, j)]);
    let mut s = Diag::<f64>::zeros(k);
    let (mut u, mut v) = (Mat::<f64>::zeros(k, k), Mat::<f64>::zeros(k, k));
    let mut mem = MemBuffer::new(svd::svd_scratch::<f64>(
        k,
        k,
        svd::ComputeSvdVectors::Thin,
        svd::ComputeSvdVectors::Thin,
        Par::Seq,
        Default::default(),
    ));
    let done = svd::svd(
        a.as_ref(),
        s.as_mut(),
        Some(u.as_mut()),
        Some(v.as_mut()),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    if done.is_err() {
        clear_upper_vector_state();
        return Err(ElmError::SvdFailed);
    }
    let s = s.column_vector();
    let s_max = (0..k).map(|i| s[i]).fold(0.0f64, f64::max);
    if !s_max.is_finite() {
        clear_upper_vector_state();
        return Err(ElmError::SvdFailed);
    }
    let tol = rel_tol * s_max;
    // x = V diag(1 / s_i, s_i > tol) U' b.
    let bm = Mat::<f64>::from_fn(k, m, |i, j| b[(i, j)]);
    let mut t = u.transpose() * bm.as_ref();
    for i in 0..k {
        let inv = if s[i] > tol { 1.0 / s[i] } else { 0.0 };
        for j in 0..m {
            t[(i, j)] *= inv;
        }
    }
    let x = v.as_ref() * t.as_ref();
    clear_upper_vector_state();
    Ok(DMatrix::from_fn(k, m, |i, j| x[(i, j)]))
}

/// The least-squares output weights (see [`solve_refined`] and [`solve_qr`]),
/// `L x m`.
pub(super) fn solve_least_squares(
    hidden: &Layers,
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    block_rows: usize,
) -> Result<RowMatrix, ElmError> {
    let aug = Augmented::new(hidden, inputs, outputs, block_rows);
    let beta = match solve_refined(&aug) {
        Some(beta) => beta,
        None => solve_qr(&aug)?,
    };
    Ok(to_row_matrix(&beta))
}

fn to_row_matrix(m: &DMatrix<f64>) -> RowMatrix {
    let (r, c) = m.shape();
    RowMatrix::from_vec(r, c, (0..r * c).map(|k| m[(k / c, k % c)]).collect())
        .expect("r x c values")
}

/// Ridge regression `(H'H + lambda I) beta = H'Y` by Cholesky, with
/// `[H | Y]'[H | Y]` accumulated per block in parallel and summed in a fixed tree.
pub(super) fn solve_ridge(
    hidden: &Layers,
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    block_rows: usize,
    ridge: f64,
) -> Result<RowMatrix, ElmError> {
    let aug = Augmented::new(hidden, inputs, outputs, block_rows);
    Ok(to_row_matrix(&ridge_design(
        &aug,
        hidden.n_hidden(),
        ridge,
    )?))
}

/// `(A'A + lambda I) beta = A'Y` by Cholesky for the design of the first
/// `k` columns of `[H | T]` (see [`design_normal_equations`]).
fn ridge_design(aug: &Augmented, k: usize, ridge: f64) -> Result<DMatrix<f64>, ElmError> {
    let (mut g, c, _) = design_normal_equations(aug, k);
    for i in 0..g.nrows() {
        g[(i, i)] += ridge;
    }
    let chol = Llt::new(&g).ok_or(ElmError::NotPositiveDefinite { ridge })?;
    Ok(chol.solve(&c))
}

/// The output weights of an ELM with a linear part: the design is
/// `[H | X | 1]`, solved by the streamed QR (`ridge` 0: the refinement's
/// residual pass knows only H) or by Cholesky with the ridge on every
/// column. Returns the neurons' weights (`L x m`) and the linear part's
/// (`d_in + 1 x m`: the inputs', then the constant's).
pub(super) fn solve_with_linear(
    hidden: &Layers,
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    block_rows: usize,
    ridge: f64,
) -> Result<(RowMatrix, RowMatrix), ElmError> {
    let xy = inputs_beside_outputs(inputs, outputs);
    let aug = Augmented::new(hidden, inputs, &xy, block_rows);
    let (l, d) = (hidden.n_hidden(), inputs.n_cols() + 1);
    let beta = if ridge == 0.0 {
        solve_qr_design(&aug, l + d)?
    } else {
        ridge_design(&aug, l + d, ridge)?
    };
    let m = beta.ncols();
    Ok((
        to_row_matrix(&beta.view((0, 0), (l, m)).into_owned()),
        to_row_matrix(&beta.view((l, 0), (d, m)).into_owned()),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::elm::Activation;
    use crate::learn::elm::testing::*;

    #[test]
    fn refined_normal_equations_equal_the_qr_solve_and_defer_to_it_when_rank_deficient() {
        let x = queries(700);
        let y = targets(&x);
        let layers = layers(Activation::Sigmoid, 0);
        let aug = Augmented::new(&layers, &x, &y, 250);
        let refined = solve_refined(&aug).expect("well-conditioned: no fallback");
        let qr = solve_qr(&aug).unwrap();
        let scale = qr.amax();
        assert!(
            (&refined - &qr).amax() < 1e-9 * scale,
            "{}",
            (&refined - &qr).amax()
        );
        // 5 rows for 11 neurons: H'H is singular, only QR gives the minimum norm.
        let (x5, y5) = (queries(5), targets(&queries(5)));
        assert!(solve_refined(&Augmented::new(&layers, &x5, &y5, 250)).is_none());
    }

    /// The tree of stacked R factors gives the one-block solve: 27 blocks
    /// are halved down to stacks of at most [`STACK`].
    #[test]
    fn qr_solve_over_a_tree_of_many_blocks_equals_the_one_block_solve() {
        let x = queries(700);
        let y = targets(&x);
        let layers = layers(Activation::Sigmoid, 0);
        let many = Augmented::new(&layers, &x, &y, 4);
        assert!(many.blocks.len() > 4 * STACK, "{}", many.blocks.len());
        let one = Augmented::new(&layers, &x, &y, 1024);
        assert_eq!(one.blocks.len(), 1);
        let (a, b) = (solve_qr(&many).unwrap(), solve_qr(&one).unwrap());
        assert!((&a - &b).amax() < 1e-9 * b.amax(), "{}", (&a - &b).amax());
    }

    /// faer's SVD gives the minimum-norm solution of a rank-deficient R,
    /// as the pseudo-inverse does, and drops only the singular values
    /// below the tolerance.
    #[test]
    fn min_norm_solve_equals_the_pseudo_inverse_of_a_rank_deficient_r() {
        let n = 40;
        let u = DMatrix::from_fn(n, 25, |i, j| (((i * 31 + j * 17) % 23) as f64 - 11.0) / 7.0);
        let v = DMatrix::from_fn(25, n, |i, j| (((i * 13 + j * 29) % 19) as f64 - 9.0) / 5.0);
        let r = &u * &v;
        let b = DMatrix::from_fn(n, 3, |i, j| (i as f64 + 1.0).sin() * (j as f64 + 2.0));
        let ours = min_norm_solve(&r, &b, 1e-12).unwrap();
        let theirs = r.clone().pseudo_inverse(1e-12 * r.norm()).unwrap() * &b;
        assert!(
            (&ours - &theirs).amax() < 1e-9 * theirs.amax(),
            "{}",
            (&ours - &theirs).amax()
        );
        // Full rank: the plain solve.
        let full = &r + DMatrix::identity(n, n) * 50.0;
        let x = min_norm_solve(&full, &b, 1e-12).unwrap();
        assert!((&full * &x - &b).amax() < 1e-10 * b.amax());
    }
}
