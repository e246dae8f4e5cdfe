//! Hyperparameters of the mixture fit as a user sets them ([`GmmParams`],
//! [`GmrParams`]) and once checked ([`GmmValidParams`], [`GmrValidParams`],
//! the only forms that fit).

use serde::{Deserialize, Serialize};

use super::errors::GmrError;
use crate::learn::ParamGuard;

/// The serialized form of [`GmmParams`] and [`GmmValidParams`]: each field
/// named like its setter and its getter.
#[derive(Deserialize)]
struct GmmFields {
    n_components: usize,
    seed: u64,
    n_restarts: usize,
    max_iter: usize,
    tol: f64,
    reg_covar: f64,
    /// Absent in files written before it existed: the seeding they used.
    #[serde(default)]
    seeding: Seeding,
}

/// How k-means++ picks each initial centre of a restart.
///
/// The EM is scikit-learn's (tests/opencr.rs runs it from scikit-learn's
/// start to scikit-learn's mixture); which local optimum it climbs to is
/// decided by the start, and which start regresses best depends on the data:
/// on the paper's virtual robot the plain draw with three restarts matches
/// scikit-learn and gmr, on the measured v6 robot's inverse the greedy draw
/// does (docs/SELECTION.md). `train`'s search tries both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Seeding {
    /// One row drawn per centre with probability proportional to its squared
    /// distance to the nearest centre so far (Arthur and Vassilvitskii 2007).
    #[default]
    Plain,
    /// The best of `2 + floor(ln K)` such draws per centre, the one leaving
    /// the smallest summed squared distance: scikit-learn's `KMeans`
    /// default, and so `GaussianMixture`'s start.
    Greedy,
}

impl Seeding {
    /// Candidates drawn per centre for `k` centres.
    pub fn trials(self, k: usize) -> usize {
        match self {
            Self::Plain => 1,
            Self::Greedy => 2 + (k as f64).ln().floor() as usize,
        }
    }

    fn is_plain(&self) -> bool {
        *self == Self::Plain
    }
}

impl From<GmmFields> for GmmParams {
    fn from(f: GmmFields) -> Self {
        Self(GmmValidParams {
            n_components: f.n_components,
            seed: f.seed,
            n_restarts: f.n_restarts,
            max_iter: f.max_iter,
            tol: f.tol,
            reg_covar: f.reg_covar,
            seeding: f.seeding,
        })
    }
}

/// Checked EM settings, the only form that can
/// [`fit`](GmmValidParams::fit) a [`Gmm`](super::Gmm); made by
/// [`check`](ParamGuard::check) on a [`GmmParams`], whose setters' names the
/// getters share.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GmmValidParams {
    n_components: usize,
    seed: u64,
    n_restarts: usize,
    max_iter: usize,
    tol: f64,
    reg_covar: f64,
    /// Left out of files and reports when plain, so those of the default
    /// seeding read as before it was a choice.
    #[serde(skip_serializing_if = "Seeding::is_plain")]
    seeding: Seeding,
}

impl GmmValidParams {
    pub fn n_components(&self) -> usize {
        self.n_components
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    pub fn n_restarts(&self) -> usize {
        self.n_restarts
    }

    pub fn max_iter(&self) -> usize {
        self.max_iter
    }

    pub fn tol(&self) -> f64 {
        self.tol
    }

    pub fn reg_covar(&self) -> f64 {
        self.reg_covar
    }

    pub fn seeding(&self) -> Seeding {
        self.seeding
    }
}

/// How to fit a [`Gmm`](super::Gmm) by EM. Defaults follow scikit-learn's
/// `GaussianMixture` (`tol = 1e-3`, `reg_covar = 1e-6`, `max_iter = 100`) except
/// that several restarts are the default.
///
/// ```
/// use tendon_ik::learn::ParamGuard;
/// use tendon_ik::learn::gmr::GmmParams;
/// let p = GmmParams::new(9).seed(7).n_restarts(2).check().unwrap();
/// assert_eq!((p.n_components(), p.seed(), p.n_restarts()), (9, 7, 2));
/// assert!(GmmParams::new(0).check().is_err());
/// assert!(GmmParams::new(3).tol(-1.0).check().is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "GmmFields")]
pub struct GmmParams(GmmValidParams);

impl GmmParams {
    pub fn new(n_components: usize) -> Self {
        Self(GmmValidParams {
            n_components,
            seed: 0,
            n_restarts: 3,
            max_iter: 100,
            tol: 1e-3,
            reg_covar: 1e-6,
            seeding: Seeding::Plain,
        })
    }

    pub fn n_components(mut self, n_components: usize) -> Self {
        self.0.n_components = n_components;
        self
    }

    /// Seed of the k-means++ initialisation; restart `r` uses ChaCha stream `r`.
    pub fn seed(mut self, seed: u64) -> Self {
        self.0.seed = seed;
        self
    }

    /// Independent EM runs from different initialisations; the one with the
    /// highest training log-likelihood is kept.
    pub fn n_restarts(mut self, n_restarts: usize) -> Self {
        self.0.n_restarts = n_restarts;
        self
    }

    pub fn max_iter(mut self, max_iter: usize) -> Self {
        self.0.max_iter = max_iter;
        self
    }

    /// EM stops when the mean log-likelihood per sample changes by less than this.
    pub fn tol(mut self, tol: f64) -> Self {
        self.0.tol = tol;
        self
    }

    /// Added to every covariance diagonal after each M-step so that a
    /// component collapsing onto few (or duplicated) points stays invertible.
    pub fn reg_covar(mut self, reg_covar: f64) -> Self {
        self.0.reg_covar = reg_covar;
        self
    }

    /// How each restart's k-means++ draws its centres ([`Seeding`]).
    pub fn seeding(mut self, seeding: Seeding) -> Self {
        self.0.seeding = seeding;
        self
    }
}

impl ParamGuard for GmmParams {
    type Checked = GmmValidParams;
    type Error = GmrError;

    /// Validates every field, naming the first bad one and what to change.
    fn check_ref(&self) -> Result<&GmmValidParams, GmrError> {
        validate(&self.0)?;
        Ok(&self.0)
    }

    fn check(self) -> Result<GmmValidParams, GmrError> {
        self.check_ref()?;
        Ok(self.0)
    }
}

/// The checks of [`GmmParams`], shared with [`GmrParams`].
fn validate(p: &GmmValidParams) -> Result<(), GmrError> {
    let bad = |field, value: String, expected| {
        Err(GmrError::InvalidParam {
            field,
            value,
            expected,
        })
    };
    if p.n_components == 0 {
        return bad("n_components", "0".into(), "set n_components to 1 or more");
    }
    if p.n_restarts == 0 {
        return bad("n_restarts", "0".into(), "set n_restarts to 1 or more");
    }
    if p.max_iter == 0 {
        return bad("max_iter", "0".into(), "set max_iter to 1 or more");
    }
    if !(p.tol.is_finite() && p.tol >= 0.0) {
        return bad(
            "tol",
            p.tol.to_string(),
            "set tol to a finite value >= 0 (e.g. 1e-3)",
        );
    }
    if !(p.reg_covar.is_finite() && p.reg_covar >= 0.0) {
        return bad(
            "reg_covar",
            p.reg_covar.to_string(),
            "set reg_covar to a finite value >= 0 (e.g. 1e-6)",
        );
    }
    Ok(())
}

impl Default for GmmParams {
    /// The paper's nine components.
    fn default() -> Self {
        Self::new(9)
    }
}

/// The serialized form of [`GmrParams`] and [`GmrValidParams`].
#[derive(Deserialize)]
struct GmrFields {
    gmm: GmmParams,
}

impl From<GmrFields> for GmrParams {
    fn from(f: GmrFields) -> Self {
        Self(GmrValidParams { gmm: f.gmm.0 })
    }
}

/// Checked hyperparameters of Gaussian mixture regression, the only form
/// that can [`fit`](crate::learn::Learner::fit) a [`Gmr`](super::Gmr).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GmrValidParams {
    gmm: GmmValidParams,
}

impl GmrValidParams {
    /// The EM settings of the joint mixture.
    pub fn gmm(&self) -> &GmmValidParams {
        &self.gmm
    }

    pub fn n_components(&self) -> usize {
        self.gmm.n_components
    }

    pub fn seed(&self) -> u64 {
        self.gmm.seed
    }

    pub fn n_restarts(&self) -> usize {
        self.gmm.n_restarts
    }

    pub fn max_iter(&self) -> usize {
        self.gmm.max_iter
    }

    pub fn tol(&self) -> f64 {
        self.gmm.tol
    }

    pub fn reg_covar(&self) -> f64 {
        self.gmm.reg_covar
    }

    pub fn seeding(&self) -> Seeding {
        self.gmm.seeding
    }
}

/// Hyperparameters of Gaussian mixture regression: the mixture fit on the joint
/// `[input, output]` rows. [`check`](ParamGuard::check) them, then fit with
/// [`Learner::fit`](crate::learn::Learner::fit).
///
/// ```
/// use tendon_ik::learn::ParamGuard;
/// use tendon_ik::learn::gmr::{GmmParams, GmrParams};
/// let p = GmrParams::new(4).seed(3).check().unwrap();
/// assert_eq!((p.n_components(), p.seed(), p.n_restarts()), (4, 3, 3));
/// assert_eq!(GmrParams::new(4).seed(3), GmrParams::default().gmm(GmmParams::new(4).seed(3)));
/// ```
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(from = "GmrFields")]
pub struct GmrParams(GmrValidParams);

impl Default for GmrValidParams {
    fn default() -> Self {
        Self {
            gmm: GmmParams::default().0,
        }
    }
}

impl GmrParams {
    pub fn new(n_components: usize) -> Self {
        Self(GmrValidParams {
            gmm: GmmParams::new(n_components).0,
        })
    }

    /// All the EM settings at once.
    pub fn gmm(mut self, gmm: GmmParams) -> Self {
        self.0.gmm = gmm.0;
        self
    }

    pub fn n_components(mut self, n_components: usize) -> Self {
        self.0.gmm.n_components = n_components;
        self
    }

    pub fn seed(mut self, seed: u64) -> Self {
        self.0.gmm.seed = seed;
        self
    }

    pub fn n_restarts(mut self, n_restarts: usize) -> Self {
        self.0.gmm.n_restarts = n_restarts;
        self
    }

    pub fn max_iter(mut self, max_iter: usize) -> Self {
        self.0.gmm.max_iter = max_iter;
        self
    }

    pub fn tol(mut self, tol: f64) -> Self {
        self.0.gmm.tol = tol;
        self
    }

    pub fn reg_covar(mut self, reg_covar: f64) -> Self {
        self.0.gmm.reg_covar = reg_covar;
        self
    }

    pub fn seeding(mut self, seeding: Seeding) -> Self {
        self.0.gmm.seeding = seeding;
        self
    }
}

impl ParamGuard for GmrParams {
    type Checked = GmrValidParams;
    type Error = GmrError;

    /// Validates the mixture's settings, naming the first bad field.
    fn check_ref(&self) -> Result<&GmrValidParams, GmrError> {
        validate(&self.0.gmm)?;
        Ok(&self.0)
    }

    fn check(self) -> Result<GmrValidParams, GmrError> {
        self.check_ref()?;
        Ok(self.0)
    }
}

impl From<GmmParams> for GmrParams {
    fn from(gmm: GmmParams) -> Self {
        Self::default().gmm(gmm)
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    #[test]
    fn the_file_form_keeps_the_setters_names_and_is_checked_on_use() {
        let p = GmrParams::new(5)
            .seed(2)
            .n_restarts(4)
            .max_iter(50)
            .tol(1e-4)
            .reg_covar(1e-7);
        let fields = json!({"n_components": 5, "seed": 2, "n_restarts": 4,
                            "max_iter": 50, "tol": 1e-4, "reg_covar": 1e-7});
        let v = serde_json::to_value(&p).unwrap();
        assert_eq!(v, json!({ "gmm": fields }));
        assert_eq!(serde_json::from_value::<GmrParams>(v.clone()).unwrap(), p);
        assert_eq!(serde_json::to_value(p.clone().check().unwrap()).unwrap(), v);
        let gmm = GmmParams::new(5)
            .seed(2)
            .n_restarts(4)
            .max_iter(50)
            .tol(1e-4)
            .reg_covar(1e-7);
        assert_eq!(serde_json::to_value(&gmm).unwrap(), fields);
        assert_eq!(GmrParams::from(gmm), p);

        // The greedy seeding is written; the plain one is what a file
        // without the field means.
        let greedy = p.clone().seeding(Seeding::Greedy);
        let mut with = fields.clone();
        with["seeding"] = json!("greedy");
        assert_eq!(
            serde_json::to_value(&greedy).unwrap(),
            json!({ "gmm": with })
        );
        assert_eq!(
            serde_json::from_value::<GmrParams>(json!({ "gmm": with })).unwrap(),
            greedy
        );
        assert_eq!(Seeding::Plain.trials(20), 1);
        assert_eq!(Seeding::Greedy.trials(20), 4);

        // A file is read unchecked; check() then names the bad field.
        let mut bad = fields.clone();
        bad["n_components"] = json!(0);
        let bad: GmrParams = serde_json::from_value(json!({ "gmm": bad })).unwrap();
        assert!(matches!(
            bad.check(),
            Err(GmrError::InvalidParam {
                field: "n_components",
                ..
            })
        ));
    }
}
