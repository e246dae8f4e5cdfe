//! Model selection: the GMM component count by BIC (the paper's Figure 7),
//! k of KNN regression (Figure 11) and the ELM hidden size (Figure 12) by
//! validation accuracy, on one validation split or k folds.
//!
//! [`sweep`] is the paper's protocol: a fixed list of values, least-squares
//! ELM. [`search`] is what `train` and `select` use: it starts from a grid
//! and, while the choice is among the last (or the first) [`EDGE_WINDOW`]
//! values, grows the grid upward (downward, to 1 at the least) until the
//! optimum is inside it, the data cannot support larger values, or the time
//! budget is spent; the ELM's ridge is chosen per
//! candidate by GCV. A choice left at the edge of what was searched is
//! reported (`at_edge`, `warning`), never silent.
//!
//! Every candidate is fitted through [`IkModel::fit`], so selection sees exactly
//! the normalisation and clamping that training will use.

mod candidate;
mod folds;
mod tip;

use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

pub use candidate::joint_normalized;
pub use folds::{MAX_FOLDS, Validation, ValidationSplit, blocked_k_fold};
pub use tip::{Score, TIP_JUDGE_K};

use super::elm::{ElmParams, MAX_HIDDEN, RidgeCriterion};
use super::gmr::{GmrParams, Seeding};
use super::knn::{KnnParams, MAX_K};
use super::lwr::LwrParams;
use super::model::{Hyperparameters, IkModel, ModelError};
use crate::matrix::RowMatrix;
use candidate::{Candidate, Template, evaluate_candidate};
use tip::Judge;

/// The most seeds per ELM hidden size: the spread of the mean accuracy
/// shrinks as one over the square root of the repeats, so a hundred already
/// pins it to a tenth of one run's spread, and each repeat is a full fit.
pub const MAX_REPEATS: usize = 100;

/// Seeds per ELM hidden size when none are given, for `train` and `select`
/// alike, so the two choose the same value.
pub const DEFAULT_REPEATS: usize = 5;

/// The most fits one sweep runs (values times repeats times folds): every
/// fit is a whole training, so a sweep past this runs for hours; the paper's
/// sweeps need a few hundred.
pub const MAX_SWEEP_FITS: usize = 10_000;

/// A search grows while its choice is among this many largest values
/// searched: the optimum is only known to be inside the range once a few
/// values past it were worse.
pub const EDGE_WINDOW: usize = 3;

/// Values a growing search adds per round (one per core of a small machine).
const GROW_BATCH: usize = 2;

/// Folds of cross-validation `train` and `select` use unless told otherwise.
/// Recordings are time-ordered and the rows a model meets later are new
/// motions, so the folds are blocks of rows ([`Validation::Blocked`]); one
/// blocked split would validate on a single stretch of motion, whose luck
/// (an easy or a far-out stretch) then decides the choice, while five folds
/// average over the whole recording at five fits per candidate.
pub const DEFAULT_FOLDS: usize = 5;

/// GMR: the covariance regularisations `train` and `select` try at the
/// chosen component count, by validation accuracy (the first, the mixture's
/// default, wins a tie). A full covariance of a dozen joint dimensions from
/// a few hundred rows per component is poorly determined, and the
/// conditional mean through its inverse swings far from the data where the
/// queries extrapolate; adding to the diagonal (in the joint's [-1, 1]
/// units) shrinks each component toward an axis-aligned one, a capacity
/// lever that BIC, counting the same free parameters, cannot judge.
pub const GMR_REG_COVAR_GRID: [f64; 5] = [1e-6, 1e-4, 1e-3, 1e-2, 1e-1];

/// GMR: the k-means++ seedings `train` and `select` try beside the
/// regularisations (the plain one, the mixture's default, wins a tie). EM
/// climbs to the local optimum its start leads to, and the training
/// likelihood, which picks among restarts, does not rank those optima by how
/// they regress: on the measured v6 robot's inverse the greedy start
/// (scikit-learn's) regresses better, on the paper's virtual robot the
/// plain one (docs/SELECTION.md). Both are scored on the same folds when a
/// [`Search`] lists them in `seedings`.
pub const GMR_SEEDINGS: [Seeding; 2] = [Seeding::Plain, Seeding::Greedy];

/// Wall time after which a search stops growing, unless told otherwise.
pub const DEFAULT_TIME_BUDGET_S: f64 = 120.0;

/// Which learner a sweep is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    Gmr,
    Knn,
    Elm,
    Lwr,
}

impl ModelKind {
    /// `"gmr"`, `"knn"`, `"elm"` or `"lwr"`, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Gmr => "gmr",
            Self::Knn => "knn",
            Self::Elm => "elm",
            Self::Lwr => "lwr",
        }
    }

    /// The swept hyperparameter's name.
    pub fn parameter(self) -> &'static str {
        match self {
            Self::Gmr => "components",
            Self::Knn => "k",
            Self::Elm => "hidden",
            Self::Lwr => "k",
        }
    }

    /// The paper's sweep ranges, which `reproduce` keeps: wide enough to hold
    /// the paper's choice (9, 2, 45) well inside them.
    pub fn paper_range(self) -> Vec<usize> {
        match self {
            Self::Gmr => (1..=15).collect(),
            Self::Knn => (1..=10).collect(),
            Self::Elm => (5..=100).step_by(5).collect(),
            Self::Lwr => super::lwr::K_GRID.to_vec(),
        }
    }

    /// The grid `train` and `select` start from when no range is given
    /// ([`search`] grows it past its end while the choice is near it):
    /// every component count to 15; k on a grid of about 1.25x steps; the
    /// hidden size doubling from 25 to 1600.
    pub fn default_range(self) -> Vec<usize> {
        match self {
            Self::Gmr => (1..=15).collect(),
            Self::Knn => vec![1, 2, 3, 4, 5, 6, 8, 10, 13, 16, 20, 25, 32],
            Self::Elm => vec![25, 50, 100, 200, 400, 800, 1600],
            Self::Lwr => super::lwr::K_GRID.to_vec(),
        }
    }

    /// The value a growing search tries after `last`: GMR and KNN in steps
    /// of about a quarter (GMR's curve is a noisy one of EM's local optima,
    /// and each of its values costs a fit per regularisation and fold), the
    /// ELM doubling, LWR a half.
    pub fn next_value(self, last: usize) -> usize {
        let step = match self {
            Self::Gmr => last / 4,
            Self::Knn => last / 4,
            Self::Elm => last,
            Self::Lwr => last / 2,
        };
        last + step.max(1)
    }

    /// The value a search growing downward tries below `first`, `None` at 1:
    /// the ELM halving, the others by the step [`next_value`](Self::next_value)
    /// takes upward, so a grid grown both ways keeps one spacing.
    pub fn prev_value(self, first: usize) -> Option<usize> {
        if first <= 1 {
            return None;
        }
        let step = match self {
            Self::Gmr => first / 5,
            Self::Knn => first / 5,
            Self::Elm => first - first / 2,
            Self::Lwr => first / 3,
        };
        Some(first - step.clamp(1, first - 1))
    }

    /// The largest value `n_rows` fitting rows of `d_joint` columns (inputs
    /// and outputs) support, and why: a GMM keeps two rows per free
    /// parameter of each component (mean, full covariance, weight); KNN
    /// cannot use more neighbours than rows nor more than [`MAX_K`]; an ELM
    /// with more neurons than rows only interpolates, and [`MAX_HIDDEN`].
    pub fn cap(self, n_rows: usize, d_joint: usize) -> (usize, &'static str) {
        match self {
            Self::Gmr => {
                let per_component = d_joint + d_joint * (d_joint + 1) / 2 + 1;
                (
                    (n_rows / (2 * per_component)).max(1),
                    "two fitting rows per free parameter of the mixture",
                )
            }
            Self::Knn if n_rows < MAX_K => (n_rows.max(1), "the number of fitting rows"),
            Self::Knn => (MAX_K, "the most neighbours a query may use"),
            Self::Elm if n_rows < MAX_HIDDEN => (n_rows.max(1), "the number of fitting rows"),
            Self::Elm => (MAX_HIDDEN, "the most hidden neurons"),
            Self::Lwr if n_rows < super::lwr::MAX_K => {
                (n_rows.max(1), "the number of fitting rows")
            }
            Self::Lwr => (super::lwr::MAX_K, "the most neighbours a local fit may use"),
        }
    }

    /// The largest value a search that also chooses the GMM's covariance
    /// regularisation by validation may try ([`Search::reg_covar`]), and
    /// why: for GMR, `d_joint + 1` fitting rows per component, the fewest
    /// whose sample covariance has full rank, so that the regularisation
    /// shrinks an estimate rather than being all there is of it; the other
    /// learners keep [`cap`](Self::cap). Two rows per free parameter bound
    /// an unregularised full covariance, which BIC counts; added to the
    /// diagonal, the regularisation lends every component a prior of an
    /// axis-aligned shape, and validation, not the parameter count, judges
    /// how much of it the data overrules.
    pub fn regularised_cap(self, n_rows: usize, d_joint: usize) -> (usize, &'static str) {
        match self {
            Self::Gmr => (
                (n_rows / (d_joint + 1)).max(1),
                "a component's dimension plus one fitting rows per component",
            ),
            _ => self.cap(n_rows, d_joint),
        }
    }

    /// The hyperparameters for value `v` of the swept parameter.
    pub fn hyperparameters(self, v: usize, seed: u64) -> Hyperparameters {
        match self {
            Self::Gmr => Hyperparameters::Gmr(GmrParams::new(v).seed(seed)),
            Self::Knn => Hyperparameters::Knn(KnnParams::new(v)),
            Self::Elm => Hyperparameters::Elm(ElmParams::new(v).seed(seed)),
            Self::Lwr => Hyperparameters::Lwr(super::lwr::LwrParams::new(v)),
        }
    }
}

impl std::str::FromStr for ModelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "gmr" => Ok(Self::Gmr),
            "knn" => Ok(Self::Knn),
            "elm" => Ok(Self::Elm),
            "lwr" => Ok(Self::Lwr),
            _ => Err(format!(
                "unknown model '{s}': expected gmr, knn, elm or lwr"
            )),
        }
    }
}

/// One candidate of a sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    pub value: usize,
    /// Prediction accuracy (percent) per output on the training rows.
    pub train_accuracy_pct: Vec<f64>,
    /// Prediction accuracy (percent) per output on the validation rows
    /// (mean over the folds and seeds).
    pub validation_accuracy_pct: Vec<f64>,
    /// Spread (standard deviation) of the validation accuracy over repeated
    /// seeds and folds; zero for one deterministic run.
    pub validation_accuracy_std_pct: Vec<f64>,
    /// Scored by the tip ([`Score::Tip`]): accuracy (percent) per input
    /// column of the tips the validation predictions reach through each
    /// fold's forward judge (mean over the folds and seeds); absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation_tip_accuracy_pct: Option<Vec<f64>>,
    /// GMM only: BIC and AIC of the joint model on the training rows.
    pub bic: Option<f64>,
    pub aic: Option<f64>,
    /// ELM only: the ridge penalty of the first seed's fit on the first fold.
    pub ridge: Option<f64>,
    pub fit_time_s: f64,
}

/// Why a search stopped adding values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// The values were given and not grown.
    FixedRange,
    /// The choice is followed by at least [`EDGE_WINDOW`] values: the curve has turned.
    Turned,
    /// The next value is past what the data supports ([`ModelKind::cap`]).
    Cap,
    /// The time budget was spent.
    TimeBudget,
    /// The sweep would pass [`MAX_SWEEP_FITS`].
    FitLimit,
}

/// A finished sweep and its choice.
#[derive(Debug, Clone, Serialize)]
pub struct Sweep {
    pub kind: ModelKind,
    pub parameter: &'static str,
    pub criterion: &'static str,
    /// Every value searched, in increasing order: the whole curve.
    pub points: Vec<SweepPoint>,
    pub best: usize,
    /// The chosen model's hyperparameters in full (the ELM's ridge and linear part).
    pub hyperparameters: Hyperparameters,
    /// The choice is at the edge of the values searched (the largest, or the
    /// smallest above 1): the optimum may lie outside them.
    pub at_edge: bool,
    /// What to do about an edge choice, for a person; `None` inside the range.
    pub warning: Option<String>,
    pub stop: Stop,
    /// Folds of cross-validation; 1 for a single validation split.
    pub folds: usize,
    /// How the validation rows were drawn (contiguous blocks or shuffled rows).
    pub validation: Validation,
    /// What the candidates were scored by: their outputs, or the tip their
    /// outputs reach through a forward judge fitted on each fold.
    pub score: Score,
    /// ELM: the criterion that chose each candidate's ridge penalty (`None`:
    /// plain least squares); absent for the other learners.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ridge_criterion: Option<RidgeCriterion>,
    /// GMR: the covariance regularisations tried at the chosen component
    /// count and their mean validation accuracy (percent, over outputs and
    /// folds); the chosen one is in `hyperparameters`. Absent when none
    /// were tried.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub reg_covar_curve: Vec<RegCovarPoint>,
    /// GMR with a regularisation grid: the regularisation each point of
    /// `points` was scored with (the best of the grid at its component
    /// count), in the same order. Absent otherwise.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub point_reg_covar: Vec<f64>,
    /// GMR with seedings searched: the k-means++ seeding each point of
    /// `points` was scored with, beside `point_reg_covar`. Absent otherwise.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub point_seeding: Vec<Seeding>,
    /// Wall time of the whole sweep.
    pub selection_time_s: f64,
}

/// One covariance regularisation tried at a GMM's chosen component count.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RegCovarPoint {
    pub reg_covar: f64,
    pub validation_accuracy_pct: f64,
    /// Scored by the tip: the mean accuracy of the tips reached, which then
    /// chooses the regularisation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation_tip_accuracy_pct: Option<f64>,
}

/// The data of a sweep: training and validation rows in raw units.
pub struct SweepData<'a> {
    pub train_inputs: &'a RowMatrix,
    pub train_outputs: &'a RowMatrix,
    pub val_inputs: &'a RowMatrix,
    pub val_outputs: &'a RowMatrix,
    pub input_columns: &'a [String],
    pub output_columns: &'a [String],
}

/// What to search and how.
#[derive(Debug, Clone, PartialEq)]
pub struct Search {
    /// The values to start from (at least one; sorted and deduplicated).
    pub values: Vec<usize>,
    /// Grow past the largest value while the choice is near it.
    pub grow: bool,
    /// ELM: seeds per hidden size.
    pub repeats: usize,
    pub seed: u64,
    /// Stop growing after this much wall time (seconds).
    pub time_budget_s: f64,
    /// ELM: pass the inputs through as linear columns of H.
    pub linear: bool,
    /// ELM: choose the ridge per candidate by this criterion; `None` fits
    /// plain least squares, as the paper.
    pub ridge_criterion: Option<RidgeCriterion>,
    /// LWR: the kernel, ridge and degree every k is fitted with.
    pub lwr: LwrParams,
    /// How the folds handed to [`search`] were drawn, for the report.
    pub validation: Validation,
    /// GMR: covariance regularisations tried at every component count; the
    /// pair of the highest mean validation score is chosen, and the search
    /// may grow to [`ModelKind::regularised_cap`]. Empty keeps the
    /// mixture's default, BIC's choice and [`ModelKind::cap`].
    pub reg_covar: Vec<f64>,
    /// GMR with a regularisation grid: the k-means++ seedings tried with
    /// every regularisation; the best (seeding, regularisation) pair of a
    /// component count scores it. Empty keeps the mixture's default.
    pub seedings: Vec<Seeding>,
    /// What the candidates are scored by on the validation rows.
    pub score: Score,
}

impl Search {
    /// `train`'s and `select`'s search: the default grid, grown, ridge by
    /// GCV, blocked validation.
    pub fn wide(kind: ModelKind, seed: u64) -> Self {
        Self {
            values: kind.default_range(),
            grow: true,
            repeats: DEFAULT_REPEATS,
            seed,
            time_budget_s: DEFAULT_TIME_BUDGET_S,
            linear: false,
            ridge_criterion: Some(RidgeCriterion::Gcv),
            lwr: LwrParams::default(),
            validation: Validation::Blocked,
            reg_covar: if kind == ModelKind::Gmr {
                GMR_REG_COVAR_GRID.to_vec()
            } else {
                Vec::new()
            },
            // Searching both seedings doubles the GMR search's fits and did
            // not move `--score tip`'s choice on the measured robots
            // (docs/SELECTION.md): an option, not the default.
            seedings: Vec::new(),
            score: Score::Outputs,
        }
    }

    /// The paper's protocol: exactly `values`, least-squares ELM.
    pub fn fixed(values: &[usize], repeats: usize, seed: u64) -> Self {
        Self {
            values: values.to_vec(),
            grow: false,
            repeats,
            seed,
            time_budget_s: f64::INFINITY,
            linear: false,
            ridge_criterion: None,
            lwr: LwrParams::default(),
            validation: Validation::Random,
            reg_covar: Vec::new(),
            seedings: Vec::new(),
            score: Score::Outputs,
        }
    }
}

/// Receives a search's progress: a round of `fits` fits starts, one fit ends.
pub trait SearchProgress: Sync {
    fn round(&self, fits: u64);
    fn fit(&self);
}

impl<F: Fn() + Sync> SearchProgress for F {
    fn round(&self, _fits: u64) {}
    fn fit(&self) {
        self()
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The paper's sweep: fits every value of `values` (ELM: `repeats` seeds
/// each) on `data` and picks the best (see [`search`]), without growing.
pub fn sweep(
    kind: ModelKind,
    values: &[usize],
    repeats: usize,
    seed: u64,
    data: &SweepData<'_>,
    progress: &(dyn Fn() + Sync),
) -> Result<Sweep, ModelError> {
    search(
        kind,
        &Search::fixed(values, repeats, seed),
        std::slice::from_ref(data),
        &progress,
    )
}

/// Fits every value (ELM: `repeats` seeds each) on every fold in parallel,
/// growing the values as [`Search`] says, and picks the best: lowest BIC
/// for GMR, highest mean validation accuracy for KNN, and for the ELM the
/// smallest hidden layer within 0.1 points of the best mean validation
/// accuracy (the paper's ELM overfits when the layer is too large).
/// Deterministic for a given search, whatever the thread count (the time
/// budget aside, which can only end the growth earlier).
pub fn search(
    kind: ModelKind,
    plan: &Search,
    folds: &[SweepData<'_>],
    progress: &dyn SearchProgress,
) -> Result<Sweep, ModelError> {
    let start = Instant::now();
    let mut values = plan.values.clone();
    if plan.grow {
        values.sort_unstable();
        values.dedup();
    }
    if values.is_empty() || folds.is_empty() {
        return Err(ModelError::EmptySweep);
    }
    let repeats = if kind == ModelKind::Elm {
        plan.repeats.max(1)
    } else {
        1
    };
    if repeats > MAX_REPEATS {
        return Err(ModelError::TooManyRepeats(repeats));
    }
    // GMR with a regularisation grid: every component count is scored at
    // every regularisation and keeps its best, so the pair is chosen
    // together by validation (docs/SELECTION.md).
    let regs: Vec<f64> = if kind == ModelKind::Gmr {
        plan.reg_covar.clone()
    } else {
        Vec::new()
    };
    let seedings: Vec<Option<Seeding>> = if regs.is_empty() || plan.seedings.is_empty() {
        vec![None]
    } else {
        plan.seedings.iter().copied().map(Some).collect()
    };
    let per_value = repeats * folds.len() * regs.len().max(1) * seedings.len();
    if values.len().saturating_mul(per_value) > MAX_SWEEP_FITS {
        return Err(ModelError::TooManyFits {
            values: values.len(),
            per_value,
            repeats,
            folds: folds.len(),
            others: regs.len().max(1) * seedings.len(),
        });
    }
    let mut template = Template {
        linear: plan.linear,
        ridge_criterion: plan.ridge_criterion,
        lwr: plan.lwr,
        reg_covar: None,
        seeding: None,
    };
    let d_joint = folds[0].input_columns.len() + folds[0].output_columns.len();
    let n_fit = folds
        .iter()
        .map(|f| f.train_inputs.n_rows())
        .min()
        .unwrap_or(0);
    let cap = if regs.is_empty() {
        kind.cap(n_fit, d_joint)
    } else {
        kind.regularised_cap(n_fit, d_joint)
    };
    let judges: Vec<Judge> = match plan.score {
        Score::Outputs => Vec::new(),
        Score::Tip => folds.iter().map(Judge::fit).collect::<Result<_, _>>()?,
    };
    if plan.grow {
        // The default grid may start past what small data supports.
        let within: Vec<usize> = values.iter().copied().filter(|&v| v <= cap.0).collect();
        values = if within.is_empty() {
            vec![cap.0]
        } else {
            within
        };
    }
    let run = |values: &[usize]| {
        evaluate_regs(
            kind,
            values,
            repeats,
            plan,
            template,
            (&regs, &seedings),
            (folds, &judges),
            progress,
        )
    };
    let mut points = run(&values)?;
    let mut stop = Stop::FixedRange;
    if plan.grow {
        loop {
            let chosen = choose(kind, plan.score, !regs.is_empty(), sweep_points(&points)).1;
            let at = points
                .iter()
                .position(|e| e.point.value == chosen)
                .unwrap_or(0);
            // The optimum is inside once EDGE_WINDOW values on each side of
            // the choice were worse, or the grid reaches down to 1.
            let need_up = at + EDGE_WINDOW >= points.len();
            let need_down = at < EDGE_WINDOW && points[0].point.value > 1;
            if !need_up && !need_down {
                stop = Stop::Turned;
                break;
            }
            let mut up = Vec::new();
            let mut last = points[points.len() - 1].point.value;
            while need_up && up.len() < GROW_BATCH && kind.next_value(last) <= cap.0 {
                last = kind.next_value(last);
                up.push(last);
            }
            let mut down = Vec::new();
            let mut first = points[0].point.value;
            while need_down && down.len() < GROW_BATCH {
                let Some(v) = kind.prev_value(first) else {
                    break;
                };
                first = v;
                down.push(v);
            }
            if up.is_empty() && down.is_empty() {
                stop = Stop::Cap;
                break;
            }
            if start.elapsed().as_secs_f64() > plan.time_budget_s {
                stop = Stop::TimeBudget;
                break;
            }
            if (points.len() + up.len() + down.len()).saturating_mul(per_value) > MAX_SWEEP_FITS {
                stop = Stop::FitLimit;
                break;
            }
            // One round for both sides, so they share the cores; the curve
            // stays in increasing order.
            down.reverse();
            let n_down = down.len();
            let mut new = run(&[down, up].concat())?;
            let above = new.split_off(n_down);
            points.splice(0..0, new);
            points.extend(above);
        }
    }
    let (criterion, best) = choose(kind, plan.score, !regs.is_empty(), sweep_points(&points));
    let at = points
        .iter()
        .position(|e| e.point.value == best)
        .unwrap_or(0);
    let (at_edge, warning) = edge(kind, sweep_points(&points), at, stop, cap);
    let mut reg_covar_curve = Vec::new();
    if let Some(reg) = &points[at].reg {
        reg_covar_curve = reg.curve.clone();
        template.reg_covar = Some(reg.reg_covar);
        template.seeding = reg.seeding;
    }
    let point_reg_covar = points
        .iter()
        .filter_map(|e| e.reg.as_ref().map(|r| r.reg_covar))
        .collect();
    let point_seeding = points
        .iter()
        .filter_map(|e| e.reg.as_ref().and_then(|r| r.seeding))
        .collect();
    let points: Vec<SweepPoint> = points.into_iter().map(|e| e.point).collect();
    let hyperparameters = match template.hyperparameters(kind, best, plan.seed) {
        // The penalty the sweep measured at this size, not a new choice.
        Hyperparameters::Elm(p) => Hyperparameters::Elm(p.ridge(points[at].ridge.unwrap_or(0.0))),
        other => other,
    };
    Ok(Sweep {
        kind,
        parameter: kind.parameter(),
        criterion,
        points,
        best,
        hyperparameters,
        at_edge,
        warning,
        stop,
        folds: folds.len(),
        validation: plan.validation,
        score: plan.score,
        ridge_criterion: if kind == ModelKind::Elm {
            plan.ridge_criterion
        } else {
            None
        },
        reg_covar_curve,
        point_reg_covar,
        point_seeding,
        selection_time_s: start.elapsed().as_secs_f64(),
    })
}

/// Whether the choice at `at` is at the edge of what was searched, and the
/// warning a person reads: at the top when the values were fixed and it is
/// the largest, or when growth stopped (cap, time, fit limit) before the
/// curve turned; at the bottom when it is the smallest of fixed values and
/// above 1, or among the [`EDGE_WINDOW`] smallest above 1 when a growing
/// search stopped early.
/// A single value is no range and has no edge.
fn edge<'a>(
    kind: ModelKind,
    points: impl Iterator<Item = &'a SweepPoint>,
    at: usize,
    stop: Stop,
    (cap, cap_reason): (usize, &'static str),
) -> (bool, Option<String>) {
    let points: Vec<&SweepPoint> = points.collect();
    let (p, v, last) = (kind.parameter(), points[at].value, points.len() - 1);
    // A given range keeps its order (and any repeats): compare values.
    let (lowest, highest) = points.iter().fold((usize::MAX, 0), |(l, h), q| {
        (l.min(q.value), h.max(q.value))
    });
    let near_top = match stop {
        Stop::FixedRange => v == highest && lowest < highest,
        Stop::Turned => false,
        Stop::Cap | Stop::TimeBudget | Stop::FitLimit => at + EDGE_WINDOW > last,
    };
    if near_top {
        let why = match stop {
            Stop::Cap => format!(
                "the search ended at {p} = {}, the next value being past {cap} ({cap_reason})",
                points[last].value
            ),
            Stop::TimeBudget => "the time budget ran out before the curve turned".into(),
            Stop::FitLimit => format!("the search reached {MAX_SWEEP_FITS} fits"),
            Stop::FixedRange | Stop::Turned => {
                "it is the largest value searched; widen --range".into()
            }
        };
        return (
            true,
            Some(format!(
                "{p} = {v} is at the top of the searched range: {why}; the optimum may lie above it"
            )),
        );
    }
    let near_bottom = match stop {
        Stop::FixedRange => v == lowest && v > 1 && lowest < highest,
        Stop::Turned => false,
        // A grown search grows downward too; stopped early, the choice may
        // still be among the smallest values.
        Stop::Cap | Stop::TimeBudget | Stop::FitLimit => {
            at < EDGE_WINDOW && lowest > 1 && lowest < highest
        }
    };
    if near_bottom {
        let why = match stop {
            Stop::TimeBudget => "the time budget ran out before the curve turned below it",
            Stop::FitLimit => "the search reached its fit limit before the curve turned below it",
            _ => "it is the smallest value searched; widen --range",
        };
        return (
            true,
            Some(format!(
                "{p} = {v} is at the bottom of the searched range: {why}; the optimum may lie below it"
            )),
        );
    }
    (false, None)
}

/// The score a point is chosen by: the tip reached when scored by the tip,
/// else the outputs' accuracy (means over columns, folds and seeds).
fn point_score(score: Score, p: &SweepPoint) -> f64 {
    match (score, &p.validation_tip_accuracy_pct) {
        (Score::Tip, Some(t)) => mean(t),
        _ => mean(&p.validation_accuracy_pct),
    }
}

/// [`evaluate`] at every regularisation of `regs` (GMR), each value keeping
/// the point of its best (the first of the grid on a tie), with the curve
/// of every regularisation and the one chosen; `regs` empty evaluates the
/// template as it is and returns no curves.
#[allow(clippy::too_many_arguments)]
fn evaluate_regs(
    kind: ModelKind,
    values: &[usize],
    repeats: usize,
    plan: &Search,
    template: Template,
    (regs, seedings): (&[f64], &[Option<Seeding>]),
    data: (&[SweepData<'_>], &[Judge]),
    progress: &dyn SearchProgress,
) -> Result<Vec<Evaluated>, ModelError> {
    if regs.is_empty() {
        let points = evaluate(kind, values, repeats, plan.seed, template, data, progress)?;
        return Ok(points
            .into_iter()
            .map(|point| Evaluated { point, reg: None })
            .collect());
    }
    // Seeding-major: `per_pair[s * regs.len() + j]`.
    let pairs: Vec<(Option<Seeding>, f64)> = seedings
        .iter()
        .flat_map(|&s| regs.iter().map(move |&r| (s, r)))
        .collect();
    let per_pair: Vec<Vec<SweepPoint>> = pairs
        .iter()
        .map(|&(seeding, r)| {
            let t = Template {
                reg_covar: Some(r),
                seeding,
                ..template
            };
            evaluate(kind, values, repeats, plan.seed, t, data, progress)
        })
        .collect::<Result<_, _>>()?;
    let mut points = Vec::with_capacity(values.len());
    for i in 0..values.len() {
        let b = (1..pairs.len()).fold(0, |b, j| {
            if point_score(plan.score, &per_pair[j][i]) > point_score(plan.score, &per_pair[b][i]) {
                j
            } else {
                b
            }
        });
        // The curve over the regularisations at the chosen seeding.
        let first = b - b % regs.len();
        let curve: Vec<RegCovarPoint> = regs
            .iter()
            .zip(&per_pair[first..first + regs.len()])
            .map(|(&r, p)| RegCovarPoint {
                reg_covar: r,
                validation_accuracy_pct: mean(&p[i].validation_accuracy_pct),
                validation_tip_accuracy_pct: p[i].validation_tip_accuracy_pct.as_deref().map(mean),
            })
            .collect();
        points.push(Evaluated {
            point: per_pair[b][i].clone(),
            reg: Some(RegChoice {
                curve,
                reg_covar: pairs[b].1,
                seeding: pairs[b].0,
            }),
        });
    }
    Ok(points)
}

/// One value of a sweep as evaluated: its point and, with a grid of
/// covariance regularisations (GMR), the curve over the grid and the
/// regularisation the point was scored at; kept together so a growing
/// search splices one list.
struct Evaluated {
    point: SweepPoint,
    reg: Option<RegChoice>,
}

struct RegChoice {
    curve: Vec<RegCovarPoint>,
    reg_covar: f64,
    seeding: Option<Seeding>,
}

fn sweep_points(evaluated: &[Evaluated]) -> impl Iterator<Item = &SweepPoint> + Clone {
    evaluated.iter().map(|e| &e.point)
}

/// Fits every value of `values` on every fold (ELM: `repeats` seeds each) in
/// parallel and summarises each value.
fn evaluate(
    kind: ModelKind,
    values: &[usize],
    repeats: usize,
    seed: u64,
    template: Template,
    // Each fold with its forward judge when scored by the tip (else none).
    (folds, judges): (&[SweepData<'_>], &[Judge]),
    progress: &dyn SearchProgress,
) -> Result<Vec<SweepPoint>, ModelError> {
    let per_value = repeats * folds.len();
    progress.round((values.len() * per_value) as u64);
    let jobs: Vec<(usize, u64, usize)> = values
        .iter()
        .flat_map(|&v| {
            (0..repeats as u64)
                .flat_map(move |r| (0..folds.len()).map(move |f| (v, seed.wrapping_add(r), f)))
        })
        .collect();
    let results: Vec<Candidate> = jobs
        .par_iter()
        .map(|&(v, s, f)| {
            let r = evaluate_candidate(kind, v, s, template, &folds[f], judges.get(f));
            progress.fit();
            r
        })
        .collect::<Result<_, _>>()?;
    let d_out = folds[0].output_columns.len();
    Ok(values
        .iter()
        .zip(results.chunks(per_value))
        .map(|(&value, runs)| {
            let per_output = |f: &dyn Fn(usize, usize) -> f64| -> (Vec<f64>, Vec<f64>) {
                (0..d_out)
                    .map(|j| {
                        let xs: Vec<f64> = (0..runs.len()).map(|r| f(r, j)).collect();
                        let m = mean(&xs);
                        let var = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>()
                            / (xs.len().max(2) - 1) as f64;
                        (m, if xs.len() > 1 { var.sqrt() } else { 0.0 })
                    })
                    .unzip()
            };
            let (train_accuracy_pct, _) = per_output(&|r, j| runs[r].train_acc[j]);
            let (validation_accuracy_pct, validation_accuracy_std_pct) =
                per_output(&|r, j| runs[r].val_acc[j]);
            let tips: Option<Vec<&Vec<f64>>> = runs.iter().map(|r| r.tip_acc.as_ref()).collect();
            let validation_tip_accuracy_pct = tips.map(|t| {
                (0..t[0].len())
                    .map(|j| mean(&t.iter().map(|r| r[j]).collect::<Vec<_>>()))
                    .collect()
            });
            let criteria: Option<Vec<(f64, f64)>> = runs.iter().map(|r| r.criteria).collect();
            let criteria = criteria.map(|c| {
                let (b, a): (Vec<f64>, Vec<f64>) = c.into_iter().unzip();
                (mean(&b), mean(&a))
            });
            SweepPoint {
                value,
                train_accuracy_pct,
                validation_accuracy_pct,
                validation_accuracy_std_pct,
                validation_tip_accuracy_pct,
                bic: criteria.map(|c| c.0),
                aic: criteria.map(|c| c.1),
                ridge: runs[0].ridge,
                fit_time_s: mean(&runs.iter().map(|r| r.fit_time_s).collect::<Vec<_>>()),
            }
        })
        .collect())
}

/// The value chosen among `points` and the criterion's name; `regularised`:
/// GMR's points were each scored at their best covariance regularisation.
fn choose<'a>(
    kind: ModelKind,
    score: Score,
    regularised: bool,
    points: impl Iterator<Item = &'a SweepPoint> + Clone,
) -> (&'static str, usize) {
    let val = |p: &SweepPoint| point_score(score, p);
    match (kind, score) {
        // The regularisation changes the capacity of every component that
        // BIC counts alike: the pair is judged by validation.
        (ModelKind::Gmr, _) if regularised => {
            let p = points
                .clone()
                .max_by(|a, b| val(a).total_cmp(&val(b)).then(b.value.cmp(&a.value)))
                .expect("non-empty sweep");
            let criterion = match score {
                Score::Outputs => {
                    "highest mean validation accuracy over the components and the covariance regularisation"
                }
                Score::Tip => {
                    "highest mean accuracy of the tip reached over the components and the covariance regularisation"
                }
            };
            (criterion, p.value)
        }
        // BIC judges the joint density, not the tip the conditional mean
        // reaches: scored by the tip, the component count is chosen as k is.
        (ModelKind::Gmr, Score::Tip) => {
            let p = points
                .clone()
                .max_by(|a, b| val(a).total_cmp(&val(b)).then(b.value.cmp(&a.value)))
                .expect("non-empty sweep");
            ("highest mean accuracy of the tip reached", p.value)
        }
        (ModelKind::Gmr, Score::Outputs) => {
            let p = points
                .clone()
                .min_by(|a, b| {
                    a.bic
                        .unwrap_or(f64::INFINITY)
                        .total_cmp(&b.bic.unwrap_or(f64::INFINITY))
                })
                .expect("non-empty sweep");
            ("lowest BIC on the training rows", p.value)
        }
        (ModelKind::Knn | ModelKind::Lwr, _) => {
            let p = points
                .clone()
                .max_by(|a, b| val(a).total_cmp(&val(b)).then(b.value.cmp(&a.value)))
                .expect("non-empty sweep");
            let criterion = match score {
                Score::Outputs => "highest mean validation accuracy",
                Score::Tip => "highest mean accuracy of the tip reached",
            };
            (criterion, p.value)
        }
        (ModelKind::Elm, _) => {
            let best = points.clone().map(val).fold(f64::NEG_INFINITY, f64::max);
            let p = points
                .clone()
                .filter(|p| val(p) >= best - 0.1)
                .min_by_key(|p| p.value)
                .expect("non-empty sweep");
            let criterion = match score {
                Score::Outputs => {
                    "smallest hidden layer within 0.1 points of the best mean validation accuracy"
                }
                Score::Tip => {
                    "smallest hidden layer within 0.1 points of the best mean accuracy of the tip reached"
                }
            };
            (criterion, p.value)
        }
    }
}

/// Fits the model a finished sweep chose on `inputs` and `outputs`.
pub fn fit_choice(
    sweep: &Sweep,
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    input_columns: &[String],
    output_columns: &[String],
) -> Result<IkModel, ModelError> {
    IkModel::fit(
        &sweep.hyperparameters,
        inputs,
        outputs,
        input_columns,
        output_columns,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::ParamGuard;

    /// `n` rows of y = sin(6 x) on [-1, 1] with a little deterministic wobble.
    fn wave(n: usize) -> (RowMatrix, RowMatrix) {
        let xs: Vec<f64> = (0..n)
            .map(|i| -1.0 + 2.0 * i as f64 / (n - 1) as f64)
            .collect();
        let ys: Vec<f64> = xs
            .iter()
            .enumerate()
            .map(|(i, x)| (6.0 * x).sin() + 0.01 * ((i * 7919 % 101) as f64 / 101.0 - 0.5))
            .collect();
        (
            RowMatrix::from_vec(n, 1, xs).unwrap(),
            RowMatrix::from_vec(n, 1, ys).unwrap(),
        )
    }

    /// With seedings listed, every component count is scored at every
    /// (seeding, regularisation) pair, the best pair's seeding is in the
    /// chosen hyperparameters and each point's is reported; listing only the
    /// plain seeding chooses as the default does.
    #[test]
    fn the_gmr_search_chooses_the_seeding_with_the_regularisation() {
        let (x, y) = wave(300);
        let split = ValidationSplit::new(&x, &y, 1);
        let (ic, oc) = (vec!["a".to_string()], vec!["b".to_string()]);
        let run = |seedings: Vec<Seeding>| {
            let mut plan = Search::wide(ModelKind::Gmr, 3);
            plan.values = vec![2, 4, 6];
            plan.grow = false;
            plan.reg_covar = vec![1e-6, 1e-2];
            plan.seedings = seedings;
            search(ModelKind::Gmr, &plan, &[split.data(&ic, &oc)], &|| {}).unwrap()
        };
        let both = run(GMR_SEEDINGS.to_vec());
        assert_eq!(both.point_seeding.len(), both.points.len());
        assert_eq!(both.reg_covar_curve.len(), 2);
        let at = both
            .points
            .iter()
            .position(|p| p.value == both.best)
            .unwrap();
        let Hyperparameters::Gmr(p) = &both.hyperparameters else {
            panic!("{:?}", both.hyperparameters)
        };
        let p = p.check_ref().unwrap();
        assert_eq!(p.seeding(), both.point_seeding[at]);
        assert_eq!(p.reg_covar(), both.point_reg_covar[at]);
        let plain = run(vec![Seeding::Plain]);
        let default = run(Vec::new());
        assert_eq!(plain.best, default.best);
        assert_eq!(plain.point_reg_covar, default.point_reg_covar);
        assert!(default.point_seeding.is_empty());
    }
}
