//! The hyperparameters of locally weighted regression: [`LwrParams`] as a
//! user sets them, [`LwrValidParams`] once checked.

use serde::{Deserialize, Serialize};

use super::errors::LwrError;
use crate::learn::ParamGuard;

/// The largest supported k: the neighbours and their weights live in stack
/// buffers of this size, so a query allocates nothing. The local linear fit
/// in nine inputs wants several times nine neighbours, far more than the 64
/// of KNN's mean.
pub const MAX_K: usize = 256;

/// The highest local polynomial degree.
pub const MAX_DEGREE: usize = 1;

/// How a neighbour's weight falls with its distance `d` from the query,
/// relative to the bandwidth `h`, the distance of the k-th nearest neighbour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// `(1 - (d/h)^3)^3` for `d < h`, else 0 (Cleveland's loess): smooth,
    /// and exactly zero at the k-th neighbour, so the fit is continuous as
    /// the neighbour set changes.
    #[default]
    Tricube,
    /// `exp(-2 (d/h)^2)`, a Gaussian with standard deviation `h / 2`.
    Gaussian,
}

impl Kernel {
    /// The name on the command line and in files: `tricube` or `gaussian`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Tricube => "tricube",
            Self::Gaussian => "gaussian",
        }
    }
}

impl std::str::FromStr for Kernel {
    type Err = LwrError;
    fn from_str(s: &str) -> Result<Self, LwrError> {
        match s {
            "tricube" => Ok(Self::Tricube),
            "gaussian" => Ok(Self::Gaussian),
            _ => Err(LwrError::UnknownKernel(s.to_string())),
        }
    }
}

/// The serialized form of both [`LwrParams`] and [`LwrValidParams`]: each
/// field named like its setter and its getter.
#[derive(Deserialize)]
struct LwrFields {
    k: usize,
    kernel: Kernel,
    ridge: f64,
    degree: usize,
}

impl From<LwrFields> for LwrParams {
    fn from(f: LwrFields) -> Self {
        Self(LwrValidParams {
            k: f.k,
            kernel: f.kernel,
            ridge: f.ridge,
            degree: f.degree,
        })
    }
}

/// Checked hyperparameters of locally weighted regression, the only form
/// that can [`fit`](crate::learn::Learner::fit): `1 <= k <= MAX_K`, a finite
/// `ridge >= 0`, `degree` 0 or 1. Made by [`check`](ParamGuard::check) on an
/// [`LwrParams`]; not deserializable (a file gives an [`LwrParams`], checked again).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LwrValidParams {
    k: usize,
    kernel: Kernel,
    ridge: f64,
    degree: usize,
}

impl LwrValidParams {
    /// Neighbours in each local fit.
    pub fn k(&self) -> usize {
        self.k
    }

    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The penalty on the local slopes, relative to the neighbours' spread.
    pub fn ridge(&self) -> f64 {
        self.ridge
    }

    /// 0: the kernel-weighted mean of the neighbours; 1: a local linear fit.
    pub fn degree(&self) -> usize {
        self.degree
    }
}

/// Hyperparameters of locally weighted regression as a user sets them.
///
/// - `k`: neighbours per local fit (default 24).
/// - `kernel`: the weight of a neighbour by its distance (default
///   [`Kernel::Tricube`]); the bandwidth is the distance of the k-th nearest.
/// - `ridge`: `lambda` in the local least squares
///   `min sum_i w_i |y_i - b0 - B (x_i - q)|^2 + lambda s^2 |B|^2`, with the
///   weights normalised to sum to 1 and `s^2` the neighbours' weighted
///   variance per input (the trace of their covariance over `d`), so that
///   the same value means the same at every sampling density, input scale
///   and distance of the query: it bounds the condition number of the local
///   normal equations by about `d / lambda` (default 1e-2). The intercept
///   `b0`, the prediction, is not penalised.
/// - `degree`: 1 (default) fits the local linear model; 0 returns the
///   kernel-weighted mean of the k outputs, a KNN with kernel weights.
///
/// ```
/// use tendon_ik::learn::ParamGuard;
/// use tendon_ik::learn::lwr::{Kernel, LwrParams};
/// let p = LwrParams::new(30).kernel(Kernel::Gaussian).ridge(0.0).check().unwrap();
/// assert_eq!((p.k(), p.kernel(), p.ridge(), p.degree()), (30, Kernel::Gaussian, 0.0, 1));
/// assert!(LwrParams::new(0).check().is_err());
/// assert!(LwrParams::new(8).degree(2).check().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "LwrFields")]
pub struct LwrParams(LwrValidParams);

impl Default for LwrParams {
    fn default() -> Self {
        Self(LwrValidParams {
            k: 24,
            kernel: Kernel::Tricube,
            ridge: 1e-2,
            degree: 1,
        })
    }
}

impl LwrParams {
    /// `k` neighbours, tricube weights, ridge 1e-2, local linear.
    pub fn new(k: usize) -> Self {
        Self::default().k(k)
    }

    pub fn k(mut self, k: usize) -> Self {
        self.0.k = k;
        self
    }

    pub fn kernel(mut self, kernel: Kernel) -> Self {
        self.0.kernel = kernel;
        self
    }

    pub fn ridge(mut self, ridge: f64) -> Self {
        self.0.ridge = ridge;
        self
    }

    pub fn degree(mut self, degree: usize) -> Self {
        self.0.degree = degree;
        self
    }

    /// The values as set, checked or not (for a summary of invalid ones).
    pub fn unchecked(&self) -> &LwrValidParams {
        &self.0
    }
}

impl ParamGuard for LwrParams {
    type Checked = LwrValidParams;
    type Error = LwrError;

    /// Validates what can be checked without data.
    fn check_ref(&self) -> Result<&LwrValidParams, LwrError> {
        let p = &self.0;
        if p.k == 0 {
            return Err(LwrError::ZeroK);
        }
        if p.k > MAX_K {
            return Err(LwrError::KTooLarge { k: p.k, max: MAX_K });
        }
        if !(p.ridge.is_finite() && p.ridge >= 0.0) {
            return Err(LwrError::BadRidge(p.ridge));
        }
        if p.degree > MAX_DEGREE {
            return Err(LwrError::BadDegree(p.degree));
        }
        Ok(p)
    }

    fn check(self) -> Result<LwrValidParams, LwrError> {
        self.check_ref().copied()
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    #[test]
    fn the_file_form_keeps_the_setters_names_and_is_checked_on_use() {
        let p = LwrParams::new(12)
            .kernel(Kernel::Gaussian)
            .ridge(0.5)
            .degree(0);
        let v = serde_json::to_value(p).unwrap();
        assert_eq!(
            v,
            json!({"k": 12, "kernel": "gaussian", "ridge": 0.5, "degree": 0})
        );
        assert_eq!(serde_json::from_value::<LwrParams>(v.clone()).unwrap(), p);
        assert_eq!(serde_json::to_value(p.check().unwrap()).unwrap(), v);
        let bad: LwrParams = serde_json::from_value(
            json!({"k": 3, "kernel": "tricube", "ridge": -1.0, "degree": 1}),
        )
        .unwrap();
        assert_eq!(bad.check(), Err(LwrError::BadRidge(-1.0)));
    }

    #[test]
    fn every_bound_is_checked() {
        assert_eq!(LwrParams::new(0).check(), Err(LwrError::ZeroK));
        assert_eq!(
            LwrParams::new(MAX_K + 1).check(),
            Err(LwrError::KTooLarge {
                k: MAX_K + 1,
                max: MAX_K
            })
        );
        assert!(LwrParams::new(MAX_K).check().is_ok());
        assert!(matches!(
            LwrParams::new(4).ridge(f64::NAN).check(),
            Err(LwrError::BadRidge(_))
        ));
        assert_eq!(
            LwrParams::new(4).degree(2).check(),
            Err(LwrError::BadDegree(2))
        );
        assert_eq!("gaussian".parse::<Kernel>(), Ok(Kernel::Gaussian));
        let e = "box".parse::<Kernel>().unwrap_err().to_string();
        assert!(e.contains("'box'") && e.contains("tricube"), "{e}");
    }
}
