//! The Cholesky factorisation of the normal equations, by faer's blocked
//! `L L'` (its triangular updates are matrix products, so a thousand-neuron
//! Gram matrix factors at matrix-product speed), behind the few calls the
//! solves make of it.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{
    LltRegularization, cholesky_in_place, cholesky_in_place_scratch,
};
use faer::linalg::cholesky::llt::solve::solve_in_place_with_conj;
use faer::{Conj, Mat, Par};
use nalgebra::DMatrix;

use crate::simd::clear_upper_vector_state;

/// `G = L L'` for a symmetric positive definite `G`.
pub(super) struct Llt {
    l: Mat<f64>,
}

impl Llt {
    /// Factors the symmetric `g` (its lower triangle is read); None when a
    /// pivot is not positive (G not positive definite, or NaN).
    pub(super) fn new(g: &DMatrix<f64>) -> Option<Llt> {
        let n = g.nrows();
        let mut l = Mat::<f64>::from_fn(n, n, |i, j| if i >= j { g[(i, j)] } else { 0.0 });
        let mut mem = MemBuffer::new(cholesky_in_place_scratch::<f64>(
            n,
            Par::Seq,
            Default::default(),
        ));
        let done = cholesky_in_place(
            l.as_mut(),
            LltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut mem),
            Default::default(),
        );
        clear_upper_vector_state();
        done.ok()?;
        // faer writes L on and below the diagonal; the rest is what was there.
        Some(Llt { l })
    }

    /// The diagonal of L.
    pub(super) fn diagonal(&self) -> Vec<f64> {
        (0..self.l.nrows()).map(|i| self.l[(i, i)]).collect()
    }

    /// `G^-1 b` for an `n x m` right-hand side.
    pub(super) fn solve(&self, b: &DMatrix<f64>) -> DMatrix<f64> {
        let (n, m) = b.shape();
        let mut x = Mat::<f64>::from_fn(n, m, |i, j| b[(i, j)]);
        let mut mem = MemBuffer::new(faer::dyn_stack::StackReq::EMPTY);
        solve_in_place_with_conj(
            self.l.as_ref(),
            Conj::No,
            x.as_mut(),
            Par::Seq,
            MemStack::new(&mut mem),
        );
        clear_upper_vector_state();
        DMatrix::from_fn(n, m, |i, j| x[(i, j)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_as_nalgebra_does_and_refuses_an_indefinite_matrix() {
        // A well-conditioned SPD matrix big enough for faer's blocked path.
        let n = 150;
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 13) % 11) as f64 / 11.0 - 0.5);
        let g = a.transpose() * &a + DMatrix::identity(n, n) * (n as f64);
        let b = DMatrix::from_fn(n, 2, |i, j| (i as f64 + 1.0) / (j as f64 + 2.0));
        let ours = Llt::new(&g).unwrap().solve(&b);
        let theirs = g.clone().cholesky().unwrap().solve(&b);
        assert!(
            (&ours - &theirs).amax() < 1e-12 * theirs.amax(),
            "{}",
            (&ours - &theirs).amax()
        );
        assert!((&g * &ours - &b).amax() < 1e-10 * b.amax());
        let mut bad = g;
        bad[(3, 3)] = -1.0;
        assert!(Llt::new(&bad).is_none());
    }
}
