//! Data shared by the benches: one definition, so that every bench file
//! measures its learners on the same rows.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tendon_ik::matrix::RowMatrix;

/// `n x 3` tip-like inputs and `n x 2` command-like outputs: a smooth, strongly
/// nonlinear 3 -> 2 map with a little noise, all in about [-1, 1].
pub fn data(n: usize, seed: u64) -> (RowMatrix, RowMatrix) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = RowMatrix::zeros(n, 3);
    let mut y = RowMatrix::zeros(n, 2);
    for i in 0..n {
        let theta: f64 = rng.random_range(-1.0..1.0);
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let depth: f64 = rng.random_range(-1.0..1.0);
        x.row_mut(i).copy_from_slice(&[
            0.6 * depth + 0.4 * (1.0 - (1.5 * theta).cos()),
            (1.5 * theta).sin() * phi.cos(),
            (1.5 * theta).sin() * phi.sin(),
        ]);
        let noise: f64 = rng.random_range(-0.01..0.01);
        y.row_mut(i)
            .copy_from_slice(&[theta * phi.cos() + noise, theta * phi.sin() - noise]);
    }
    (x, y)
}
