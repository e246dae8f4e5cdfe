//! The extreme learning machine's hyperparameters.

use serde::{Deserialize, Serialize};

use super::errors::ElmError;
use crate::learn::ParamGuard;

/// The most hidden neurons: `H'H` and the R factor of the least-squares
/// fallback are `n_hidden^2` values each (800 MB apiece at the cap), and
/// the paper's 45 neurons are far below it. Larger sizes are refused before
/// anything is allocated; the memory budget of `IkModel::fit` may refuse
/// smaller ones on a smaller machine.
pub const MAX_HIDDEN: usize = 10_000;

/// The most ELMs in one ensemble (`ensemble`): the paper's 100 repeats.
pub const MAX_ENSEMBLE: usize = 100;

/// The hidden neurons' activation `g`; `w_i` and `b_i` are the random input
/// weights and bias of neuron `i`, `x` the input row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// `1 / (1 + exp(-(w_i . x + b_i)))`, the paper's equation 14.
    #[default]
    #[serde(alias = "Sigmoid")]
    Sigmoid,
    /// `tanh(w_i . x + b_i)`.
    #[serde(alias = "Tanh")]
    Tanh,
    /// Gaussian `exp(-gamma_i |x - w_i|^2)`: `w_i` is the centre and
    /// `gamma_i = 1 / (2 sigma_i^2)` with width `sigma_i = 2^{b_i}`, so widths
    /// span 0.5 to 2, the scale of inputs normalised to [-1, 1].
    #[serde(alias = "Rbf")]
    Rbf,
}

impl Activation {
    /// The name in files and messages: `sigmoid`, `tanh` or `rbf`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sigmoid => "sigmoid",
            Self::Tanh => "tanh",
            Self::Rbf => "rbf",
        }
    }
}

/// Hyperparameters of the extreme learning machine as a user sets them.
/// Build with [`ElmParams::new`] and the setters, then [`check`](ParamGuard::check)
/// them into the [`ElmValidParams`] that fit; the getters there carry the
/// setters' names, and so do the serialized fields.
///
/// - `n_hidden`: hidden neurons (default 45, the paper's choice).
/// - `activation`: default [`Activation::Sigmoid`].
/// - `ridge`: the penalty `lambda` on the output weights, default 0. With 0 the
///   output weights are the least-squares solution `H^+ Y` (the paper's
///   H-dagger): Cholesky of `H'H` and iterative refinement with residuals
///   computed from H itself until the estimated error is below 1e-9 of
///   beta (the normal equations alone are not accurate enough for the
///   paper's 45 sigmoids); when `H'H` is too ill-conditioned for that (a
///   rank-deficient H, say) the fit falls back to a streamed QR factorisation
///   of `[H | Y]` and an SVD of the small R factor, giving the minimum-norm
///   solution. With `lambda > 0` they solve `(H'H + lambda I) beta = H'Y` by
///   Cholesky alone; a penalty far below the scale of `H'H`'s entries (about
///   n x 0.1 for sigmoids) changes nothing: use 0 for plain least squares.
/// - `seed`: the input weights and biases are drawn uniformly from [-1, 1] by
///   a ChaCha8 generator seeded with it (as in Huang's ELM reference code).
/// - `ensemble`: how many ELMs to fit, member `i` with seed `seed + i` (the
///   seeds of the sweep's repeats), predicting their mean; their spread is
///   the predictive standard deviation. Default 1, a single ELM, bit for bit.
/// - `linear`: also pass the inputs through as `d_in` linear columns of H
///   beside the neurons (hpelm's `lin` neurons) and a constant column,
///   default false: the output is then `H beta + [x, 1] beta_lin`, and
///   exactly affine data is fitted exactly whatever the hidden layer. Files written before the field
///   existed read as false, and a false value is not written.
/// - `block_rows`: at most this many rows of H are computed at a time
///   (default 1024; the rows are split into equal blocks), or twice the
///   width of `[H | Y]` when that is more (a block's Gram matrix holds
///   that width squared anyway); memory is O(block_rows x n_hidden +
///   n_hidden^2) whatever the number of training rows.
///
/// ```
/// use tendon_ik::learn::ParamGuard;
/// use tendon_ik::learn::elm::{ElmError, ElmParams};
/// let checked = ElmParams::new(30).ridge(0.5).check().unwrap();
/// assert_eq!((checked.n_hidden(), checked.ridge()), (30, 0.5));
/// assert_eq!(ElmParams::new(0).check().unwrap_err(), ElmError::ZeroHidden);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "ElmFields")]
pub struct ElmParams(ElmValidParams);

/// Hyperparameters of the extreme learning machine that passed
/// [`ElmParams`]'s check: the only type that can [`fit`](crate::learn::Learner::fit).
/// It serializes as [`ElmParams`] does and is read back only through
/// [`ElmParams`] and its check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ElmValidParams {
    n_hidden: usize,
    activation: Activation,
    ridge: f64,
    seed: u64,
    block_rows: usize,
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    linear: bool,
    /// Omitted when 1, so a single ELM's file is what it always was.
    #[serde(skip_serializing_if = "is_one")]
    ensemble: usize,
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

fn one() -> usize {
    1
}

/// The serialized fields of [`ElmParams`], read unchecked (the check comes
/// after, with an error naming the field): [`ElmValidParams`] has no
/// `Deserialize`, so a file cannot produce one that skipped the check.
#[derive(Deserialize)]
struct ElmFields {
    n_hidden: usize,
    activation: Activation,
    ridge: f64,
    seed: u64,
    block_rows: usize,
    /// Absent in files written before ensembles: one ELM.
    #[serde(default = "one")]
    ensemble: usize,
    #[serde(default)]
    linear: bool,
}

impl From<ElmFields> for ElmParams {
    fn from(f: ElmFields) -> Self {
        ElmParams(ElmValidParams {
            n_hidden: f.n_hidden,
            activation: f.activation,
            ridge: f.ridge,
            seed: f.seed,
            block_rows: f.block_rows,
            ensemble: f.ensemble,
            linear: f.linear,
        })
    }
}

impl Default for ElmParams {
    fn default() -> Self {
        Self(ElmValidParams {
            n_hidden: 45,
            activation: Activation::Sigmoid,
            ridge: 0.0,
            seed: 0,
            block_rows: 1024,
            ensemble: 1,
            linear: false,
        })
    }
}

impl ElmParams {
    /// `n_hidden` sigmoid neurons, no ridge, seed 0.
    pub fn new(n_hidden: usize) -> Self {
        Self::default().n_hidden(n_hidden)
    }

    pub fn n_hidden(mut self, n_hidden: usize) -> Self {
        self.0.n_hidden = n_hidden;
        self
    }

    pub fn activation(mut self, activation: Activation) -> Self {
        self.0.activation = activation;
        self
    }

    pub fn ridge(mut self, ridge: f64) -> Self {
        self.0.ridge = ridge;
        self
    }

    pub fn seed(mut self, seed: u64) -> Self {
        self.0.seed = seed;
        self
    }

    pub fn block_rows(mut self, block_rows: usize) -> Self {
        self.0.block_rows = block_rows;
        self
    }

    pub fn ensemble(mut self, ensemble: usize) -> Self {
        self.0.ensemble = ensemble;
        self
    }

    /// Pass the inputs through beside the neurons (see the type's doc).
    pub fn linear(mut self, linear: bool) -> Self {
        self.0.linear = linear;
        self
    }
}

impl ParamGuard for ElmParams {
    type Checked = ElmValidParams;
    type Error = ElmError;

    /// Validates: `1 <= n_hidden <= MAX_HIDDEN`, `ridge` finite and `>= 0`,
    /// `block_rows >= 1`, `1 <= ensemble <= MAX_ENSEMBLE`.
    fn check_ref(&self) -> Result<&ElmValidParams, ElmError> {
        let p = &self.0;
        if p.n_hidden == 0 {
            return Err(ElmError::ZeroHidden);
        }
        if p.n_hidden > MAX_HIDDEN {
            return Err(ElmError::TooManyHidden(p.n_hidden));
        }
        if !p.ridge.is_finite() || p.ridge < 0.0 {
            return Err(ElmError::BadRidge(p.ridge));
        }
        if p.block_rows == 0 {
            return Err(ElmError::ZeroBlockRows);
        }
        if !(1..=MAX_ENSEMBLE).contains(&p.ensemble) {
            return Err(ElmError::BadEnsemble(p.ensemble));
        }
        Ok(p)
    }

    fn check(self) -> Result<ElmValidParams, ElmError> {
        self.check_ref()?;
        Ok(self.0)
    }
}

impl ElmValidParams {
    pub fn n_hidden(&self) -> usize {
        self.n_hidden
    }

    pub fn activation(&self) -> Activation {
        self.activation
    }

    pub fn ridge(&self) -> f64 {
        self.ridge
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    pub fn block_rows(&self) -> usize {
        self.block_rows
    }

    /// ELMs fitted with seeds `seed`, `seed + 1`, ... (the sweep's repeats)
    /// and averaged; their spread is the predictive standard deviation.
    pub fn ensemble(&self) -> usize {
        self.ensemble
    }

    /// Whether the inputs pass through beside the neurons.
    pub fn linear(&self) -> bool {
        self.linear
    }
}

impl From<ElmValidParams> for ElmParams {
    /// Back to the builder, to change a setting and check again.
    fn from(p: ElmValidParams) -> Self {
        Self(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Model files written before the split into `ElmParams` and
    /// `ElmValidParams` hold exactly this form; the field names are the
    /// setters' and the getters'.
    #[test]
    fn the_serialized_form_is_the_setters_names_and_old_files_still_load() {
        let old = r#"{"n_hidden":12,"activation":"rbf","ridge":0.25,"seed":7,"block_rows":300}"#;
        let p = ElmParams::new(12)
            .activation(Activation::Rbf)
            .ridge(0.25)
            .seed(7)
            .block_rows(300);
        assert_eq!(serde_json::to_string(&p).unwrap(), old);
        let checked = p.check().unwrap();
        assert_eq!(serde_json::to_string(&checked).unwrap(), old);
        let back: ElmParams = serde_json::from_str(old).unwrap();
        assert_eq!(back, p);
        // The capitalised spelling of files written before still loads.
        let capitalised: ElmParams = serde_json::from_str(&old.replace("rbf", "Rbf")).unwrap();
        assert_eq!(capitalised, p);
        let v = back.check_ref().unwrap();
        assert_eq!(
            (
                v.n_hidden(),
                v.activation(),
                v.ridge(),
                v.seed(),
                v.block_rows()
            ),
            (12, Activation::Rbf, 0.25, 7, 300)
        );
        assert!(!v.linear(), "a file without the field has no linear part");
        let lin = p.linear(true);
        let text = serde_json::to_string(&lin).unwrap();
        assert_eq!(text, old.replace("}", r#","linear":true}"#));
        assert_eq!(serde_json::from_str::<ElmParams>(&text).unwrap(), lin);
        // Read unchecked, refused by the check with the field's own error.
        let zero: ElmParams = serde_json::from_str(&old.replace(":12,", ":0,")).unwrap();
        assert_eq!(zero.check_ref().unwrap_err(), ElmError::ZeroHidden);
    }

    /// Past the cap the check refuses before any allocation (a size of
    /// u64::MAX used to overflow a capacity).
    #[test]
    fn hidden_sizes_past_the_cap_are_refused() {
        assert!(ElmParams::new(MAX_HIDDEN).check().is_ok());
        for n in [MAX_HIDDEN + 1, usize::MAX] {
            assert_eq!(ElmParams::new(n).check(), Err(ElmError::TooManyHidden(n)));
        }
    }
}
