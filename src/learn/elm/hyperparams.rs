//! The extreme learning machine's hyperparameters.

use serde::{Deserialize, Serialize};

use super::errors::ElmError;

/// The hidden neurons' activation `g`; `w_i` and `b_i` are the random input
/// weights and bias of neuron `i`, `x` the input row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Activation {
    /// `1 / (1 + exp(-(w_i . x + b_i)))`, the paper's equation 14.
    #[default]
    Sigmoid,
    /// `tanh(w_i . x + b_i)`.
    Tanh,
    /// Gaussian `exp(-gamma_i |x - w_i|^2)`: `w_i` is the centre and
    /// `gamma_i = 1 / (2 sigma_i^2)` with width `sigma_i = 2^{b_i}`, so widths
    /// span 0.5 to 2, the scale of inputs normalised to [-1, 1].
    Rbf,
}

/// Hyperparameters of the extreme learning machine. Build with
/// [`ElmParams::new`] and the setters, validate with [`ElmParams::check`].
///
/// - `n_hidden`: hidden neurons (default 45, the paper's choice).
/// - `activation`: default [`Activation::Sigmoid`].
/// - `ridge`: the penalty `lambda` on the output weights, default 0. With 0 the
///   output weights are the least-squares solution `H^+ Y` (the paper's
///   H-dagger): Cholesky of `H'H` and iterative refinement with residuals
///   computed from H itself until the estimated error is below 1e-9 of
///   beta, one extra pass over H for the paper's 45 sigmoids (the normal
///   equations alone are about 1e-5 off there); when `H'H` is too ill-conditioned for that (a
///   rank-deficient H, say) the fit falls back to a streamed QR factorisation
///   of `[H | Y]` and an SVD of the small R factor, giving the minimum-norm
///   solution. With `lambda > 0` they solve `(H'H + lambda I) beta = H'Y` by
///   Cholesky alone; a penalty far below the scale of `H'H`'s entries (about
///   n x 0.1 for sigmoids) changes nothing: use 0 for plain least squares.
/// - `seed`: the input weights and biases are drawn uniformly from [-1, 1] by
///   a ChaCha8 generator seeded with it (as in Huang's ELM reference code).
/// - `block_rows`: at most this many rows of H are computed at a time
///   (default 1024; the rows are split into equal blocks); memory is
///   O(block_rows x n_hidden) whatever the number of training rows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ElmParams {
    n_hidden: usize,
    activation: Activation,
    ridge: f64,
    seed: u64,
    block_rows: usize,
}

impl Default for ElmParams {
    fn default() -> Self {
        Self {
            n_hidden: 45,
            activation: Activation::Sigmoid,
            ridge: 0.0,
            seed: 0,
            block_rows: 1024,
        }
    }
}

impl ElmParams {
    /// `n_hidden` sigmoid neurons, no ridge, seed 0.
    pub fn new(n_hidden: usize) -> Self {
        Self {
            n_hidden,
            ..Self::default()
        }
    }

    pub fn n_hidden(mut self, n_hidden: usize) -> Self {
        self.n_hidden = n_hidden;
        self
    }

    pub fn activation(mut self, activation: Activation) -> Self {
        self.activation = activation;
        self
    }

    pub fn ridge(mut self, ridge: f64) -> Self {
        self.ridge = ridge;
        self
    }

    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    pub fn block_rows(mut self, block_rows: usize) -> Self {
        self.block_rows = block_rows;
        self
    }

    pub fn hidden_size(&self) -> usize {
        self.n_hidden
    }

    pub fn activation_fn(&self) -> Activation {
        self.activation
    }

    pub fn ridge_penalty(&self) -> f64 {
        self.ridge
    }

    pub fn rng_seed(&self) -> u64 {
        self.seed
    }

    pub fn rows_per_block(&self) -> usize {
        self.block_rows
    }

    /// Validates: `n_hidden >= 1`, `ridge` finite and `>= 0`, `block_rows >= 1`.
    pub fn check(&self) -> Result<&Self, ElmError> {
        if self.n_hidden == 0 {
            return Err(ElmError::ZeroHidden);
        }
        if !self.ridge.is_finite() || self.ridge < 0.0 {
            return Err(ElmError::BadRidge(self.ridge));
        }
        if self.block_rows == 0 {
            return Err(ElmError::ZeroBlockRows);
        }
        Ok(self)
    }
}
