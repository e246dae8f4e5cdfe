//! The hysteresis study (issue 18): every learner static and with history
//! inputs, tracked open and closed loop on trajectories that turn both ways
//! and reverse, with the targets checked against the measurements.
//!
//! Models, all on `x_mm, y_mm, z_mm -> right, left`, de-noised as the paper
//! preprocesses, each with its hyperparameter (and a history-aware one with
//! its history weight) chosen on held-out rows of its own data
//! ([`select`], candidates in [`StudyConfig::learners`] and
//! [`StudyConfig::weights`]):
//!
//! - **static, paper data**: the paper's protocol (one way, one speed), the
//!   models of Table 1;
//! - **static, both-ways data**: the bidirectional protocol
//!   ([`Protocol::Bidirectional`]) and the babble ([`Protocol::Babble`]) at
//!   the same speeds, one after the other, and (by default,
//!   [`StudyConfig::paper_in_both_ways`]) the paper's rows, so the static
//!   model sees both branches (and motion in every direction) and can only
//!   average them;
//! - **history, both-ways data**: the same rows with history inputs
//!   ([`History`]; by default the tip's motion over 5 and over 10 control
//!   steps, one model each).
//!
//! Scored: the true-tip RMSE of [`track_with_history`] on each of
//! [`StudyConfig::trajectories`], open loop and with the PI correction.
//! Also, open loop, the RMSE of the tracker's noise-free reading
//! ([`reading_rmse_mm`]): the learners are trained on the tracker's
//! readings, and its systematic error ([`tracker_offset_mm`]) is part of
//! every true-tip figure, the same for every learner and either direction.
//! Besides, the robot's own hysteresis loop over a reversal, per effect.

pub mod replicates;
pub mod select;

use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use crate::control::{
    FeedbackConfig, OpenLoop, PiFeedback, ShapeParams, TrackingConfig, Trajectory, TrajectoryError,
    paper_period_s, track_with_history,
};
use crate::dataset::collect::{
    CollectError, CollectParams, SERVO_COLUMNS, TIP_MEASURED_COLUMNS, collect,
};
use crate::dataset::filter::{FilterError, SavitzkyGolay, denoise};
use crate::dataset::protocol::Protocol;
use crate::dataset::{DatasetError, Table};
use crate::kinematics::cc;
use crate::learn::model::{History, HistoryError, IkModel, ModelError};
use crate::learn::select::ModelKind;
use crate::robot::{Effects, RobotError, RobotModel, RobotState, ServoCommand, SimError, step};

/// The study's direction histories: the tip's motion over ten control steps
/// (a third of a second), long enough that the motion stands out of the
/// tracker's jitter left after de-noising, and over five, which sees a
/// reversal sooner. (`prev-command` runs away in a loop: the model's own
/// last command fed back; docs/HYSTERESIS.md.)
pub const STUDY_DIRECTIONS: [&str; 2] = ["direction,lag=5", "direction,lag=10"];

/// One trajectory of the study: a named shape at a lap time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyTrajectory {
    /// How the table names it (`circle-fast`, ...).
    pub label: String,
    /// The shape's name for `track --trajectory`.
    pub shape: String,
    pub period_s: f64,
    /// Whether the targets count it as a reversal trajectory.
    pub reversal: bool,
}

/// What the study runs.
#[derive(Debug, Clone)]
pub struct StudyConfig {
    pub seed: u64,
    /// A reduced run for tests: fewer samples and laps.
    pub quick: bool,
    /// Samples of the paper's protocol (the bidirectional one takes as many
    /// more as keep the same sample period).
    pub paper_samples: usize,
    /// Speeds of the bidirectional protocol (x 0.628 rad/s).
    pub speeds: Vec<f64>,
    /// Whether the both-ways data also holds the paper's rows (as a third
    /// recording): a lab that records both ways records the paper's sweep
    /// too, and the paper's circle runs exactly its direction and speed.
    pub paper_in_both_ways: bool,
    /// Each learner with the candidates of its hyperparameter
    /// ([`ModelKind::parameter`]), chosen on held-out rows ([`select`]).
    pub learners: Vec<(ModelKind, Vec<usize>)>,
    /// The history inputs of the history-aware models, one model each. A
    /// history whose weight is not 1 keeps it; else the weight is chosen
    /// from [`weights`](Self::weights).
    pub histories: Vec<History>,
    /// The candidate history weights ([`History::weight`]) of every
    /// learner. GMR's too: a Gaussian mixture's likelihood does not change
    /// with the scale of an input, but its k-means start does, and EM ends
    /// in the optimum its start leads to.
    pub weights: Vec<f64>,
    pub trajectories: Vec<StudyTrajectory>,
    pub tracking: TrackingConfig,
    pub feedback: FeedbackConfig,
}

fn trajectory(label: &str, shape: &str, speed: f64, reversal: bool) -> StudyTrajectory {
    StudyTrajectory {
        label: label.into(),
        shape: shape.into(),
        period_s: paper_period_s() / speed,
        reversal,
    }
}

impl StudyConfig {
    /// The study as docs/HYSTERESIS.md reports it: 20,000 paper samples, the
    /// bidirectional protocol at speeds 1 and 2, GMR K in {12, 24, 48}, KNN
    /// k in {2, 4, 8}, ELM H in {100, 200, 400} (Table 1's values and larger,
    /// for the wider inputs and more rows; doubled while the choice sits at
    /// the top, up to [`select::limit`]), history weights
    /// {0.5, 1, 2} (halved or doubled while the choice sits at an end,
    /// within [`select::WEIGHT_LIMITS`]), the circle both ways at the paper's speed and twice it, the figure eight
    /// and the lines, three scored laps.
    pub fn full(seed: u64) -> Self {
        Self {
            seed,
            quick: false,
            paper_samples: 20_000,
            speeds: vec![1.0, 2.0],
            paper_in_both_ways: true,
            learners: vec![
                (ModelKind::Gmr, vec![12, 24, 48]),
                (ModelKind::Knn, vec![2, 4, 8]),
                (ModelKind::Elm, vec![100, 200, 400]),
            ],
            histories: STUDY_DIRECTIONS
                .iter()
                .map(|s| History::parse(s).expect("a valid spec"))
                .collect(),
            weights: vec![0.5, 1.0, 2.0],
            trajectories: vec![
                trajectory("circle", "circle", 1.0, false),
                trajectory("circle-cw", "circle-cw", 1.0, false),
                trajectory("circle-fast", "circle", 2.0, false),
                trajectory("circle-cw-fast", "circle-cw", 2.0, false),
                trajectory("figure-eight", "figure-eight", 1.0, true),
                trajectory("lines", "lines", 1.0, true),
            ],
            tracking: TrackingConfig::default(),
            feedback: FeedbackConfig::default(),
        }
    }

    /// Keeps only the learners of `kinds` (in the study's order), e.g. to
    /// study one learner's histories at a fraction of the run time.
    pub fn with_learners(mut self, kinds: &[ModelKind]) -> Result<Self, StudyError> {
        if let Some(&k) = kinds
            .iter()
            .find(|k| !self.learners.iter().any(|(l, _)| l == *k))
        {
            return Err(StudyError::NotStudied {
                learner: k.name(),
                studied: self
                    .learners
                    .iter()
                    .map(|(l, _)| l.name())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        self.learners.retain(|(l, _)| kinds.contains(l));
        Ok(self)
    }

    /// The same pipeline on less data and one scored lap.
    pub fn quick(seed: u64) -> Self {
        Self {
            quick: true,
            paper_samples: 4_000,
            learners: vec![
                (ModelKind::Gmr, vec![4]),
                (ModelKind::Knn, vec![4]),
                (ModelKind::Elm, vec![40]),
            ],
            tracking: TrackingConfig {
                laps: 1,
                ..TrackingConfig::default()
            },
            ..Self::full(seed)
        }
    }
}

/// Why the study stopped.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("learner {learner} is not in the study: expected some of {studied}")]
    NotStudied {
        learner: &'static str,
        studied: String,
    },
    #[error(
        "{replicates} replicates from seed {seed} pass the largest seed, {}",
        u64::MAX
    )]
    SeedOverflow { seed: u64, replicates: usize },
    #[error("collecting the {protocol} data failed")]
    Collect {
        protocol: &'static str,
        #[source]
        source: Box<CollectError>,
    },
    #[error("de-noising the {protocol} data failed")]
    Denoise {
        protocol: &'static str,
        #[source]
        source: Box<FilterError>,
    },
    #[error(transparent)]
    Dataset(#[from] Box<DatasetError>),
    #[error("deriving the history inputs failed")]
    History(#[from] Box<HistoryError>),
    #[error("fitting {model} failed")]
    Fit {
        model: String,
        #[source]
        source: Box<ModelError>,
    },
    #[error("trajectory {label}")]
    Trajectory {
        label: String,
        #[source]
        source: Box<TrajectoryError>,
    },
    #[error("tracking {label} with {model} failed")]
    Track {
        label: String,
        model: String,
        #[source]
        source: Box<SimError>,
    },
    #[error("setting up the robot with one effect")]
    Robot(#[from] Box<RobotError>),
    #[error("the robot's hysteresis loop ({effect})")]
    Loop {
        effect: String,
        #[source]
        source: Box<SimError>,
    },
}

/// One row of the study's table: one model, one loop, every trajectory.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyRow {
    /// `"GMR"`, `"KNNR"` or `"ELM"`.
    pub learner: &'static str,
    pub hyperparameters: String,
    /// `"paper"` or `"both-ways"` (the bidirectional and babble protocols,
    /// and the paper's with [`StudyConfig::paper_in_both_ways`]).
    pub data: &'static str,
    /// `none` or the history spelling (`direction,lag=10,weight=0.5`).
    pub history: String,
    /// The history as the study asked for it, before its weight was chosen
    /// (`direction,lag=10`): the same in every seed's run of the study.
    pub spec: String,
    /// How the hyperparameter and the history weight were chosen.
    pub validation: select::Choice,
    pub closed_loop: bool,
    /// True-tip RMSE per trajectory, in the order of the report's `trajectories`, mm.
    pub rmse_true_mm: Vec<f64>,
    /// Measured-tip RMSE per trajectory, mm.
    pub rmse_mm: Vec<f64>,
    /// RMSE per trajectory of the tracker's noise-free reading (the true tip
    /// plus the session's bias and the field's distortion) against the
    /// reference, mm: the error in the frame the learners are trained and
    /// tracked in, without the jitter ([`reading_rmse_mm`]).
    pub rmse_reading_mm: Vec<f64>,
}

impl From<DatasetError> for StudyError {
    fn from(e: DatasetError) -> Self {
        Self::Dataset(Box::new(e))
    }
}

impl From<HistoryError> for StudyError {
    fn from(e: HistoryError) -> Self {
        Self::History(Box::new(e))
    }
}

impl From<RobotError> for StudyError {
    fn from(e: RobotError) -> Self {
        Self::Robot(Box::new(e))
    }
}

impl StudyRow {
    fn static_paper(&self) -> bool {
        self.data == "paper"
    }
    fn with_history(&self) -> bool {
        self.history != "none"
    }
}

/// One of the targets, measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetCheck {
    /// What is compared, e.g. `KNNR: worse / better circle direction, paper speed`.
    pub what: String,
    pub ratio: f64,
    /// The target: `ratio <= limit`.
    pub limit: f64,
    pub met: bool,
}

/// The robot's tip against one servo's command over a reversal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HysteresisLoop {
    /// `all` or the one effect switched on.
    pub effect: String,
    pub command_deg: Vec<f64>,
    pub tip_y_mm: Vec<f64>,
    /// Largest gap in y between the two branches at the same command, mm.
    pub width_mm: f64,
}

/// Everything the study measured; serialised, `hysteresis-study --json`.
#[derive(Debug, Clone, Serialize)]
pub struct HysteresisStudy {
    pub seed: u64,
    pub quick: bool,
    pub paper_rows: usize,
    /// Rows of the bidirectional and babble collections together (and the
    /// paper's, with `paper_in_both_ways`).
    pub both_ways_rows: usize,
    /// Whether the both-ways rows hold the paper's rows too.
    pub paper_in_both_ways: bool,
    /// The robot's effects that were switched off ([`Effects::off`]);
    /// empty for the robot with every effect, the default.
    pub effects_off: Vec<&'static str>,
    pub trajectories: Vec<StudyTrajectory>,
    /// Per trajectory, the RMS of the tracker's systematic error (session
    /// bias and field distortion) along the reference, mm
    /// ([`tracker_offset_mm`]): how far from the reference the true tip of
    /// a model that is exact in the tracker's frame stays.
    pub tracker_offset_mm: Vec<f64>,
    pub rows: Vec<StudyRow>,
    pub targets: Vec<TargetCheck>,
    pub loops: Vec<HysteresisLoop>,
    /// Every tracking run on a reversal trajectory, open and closed loop
    /// (reference and true tip in y-z), for the figures.
    #[serde(skip)]
    pub reversal_runs: Vec<ReversalRun>,
    pub wall_time_s: f64,
}

/// One tracking run on a reversal trajectory, kept for the figures.
#[derive(Debug, Clone)]
pub struct ReversalRun {
    pub trajectory: String,
    pub model: String,
    pub closed_loop: bool,
    pub reference_yz_mm: Vec<(f64, f64)>,
    pub true_yz_mm: Vec<(f64, f64)>,
}

fn learner_name(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::Gmr => "GMR",
        ModelKind::Knn => "KNNR",
        ModelKind::Elm => "ELM",
        ModelKind::Lwr => "LWR",
    }
}

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// Collects with `protocol` and de-noises as the paper does.
fn dataset(robot: &RobotModel, cfg: &StudyConfig, protocol: Protocol) -> Result<Table, StudyError> {
    let name = protocol.name();
    let mut p = CollectParams {
        samples: cfg.paper_samples,
        seed: cfg.seed,
        protocol,
        ..CollectParams::default()
    };
    // The same sample period as the paper's protocol, so one row is one
    // control step of the tracking.
    let per_paper = p.protocol.duration_s(&p) / Protocol::Paper.duration_s(&p);
    p.samples = (cfg.paper_samples as f64 * per_paper).round() as usize;
    let raw = collect(robot, &p)
        .map_err(|source| StudyError::Collect {
            protocol: name,
            source: Box::new(source),
        })?
        .table;
    let denoise_err = |source| StudyError::Denoise {
        protocol: name,
        source: Box::new(source),
    };
    if name != "babble" {
        return denoise(&raw, &SavitzkyGolay::default()).map_err(denoise_err);
    }
    // The filter splits a file into the paper's sweeps by their constant
    // bend; the babble's bend never is, yet the whole run is one smooth
    // sweep: filter a copy with the command columns held constant, and keep
    // its tip.
    let mut one_sweep = raw.clone();
    for c in ["right", "left", "insertion_mm"] {
        let j = one_sweep.column_index(c)?;
        for i in 0..one_sweep.n_rows() {
            one_sweep.data.set(i, j, 0.0);
        }
    }
    let smooth = denoise(&one_sweep, &SavitzkyGolay::default()).map_err(denoise_err)?;
    let mut out = raw;
    for c in TIP_MEASURED_COLUMNS {
        let j = out.column_index(c)?;
        for i in 0..out.n_rows() {
            out.data.set(i, j, smooth.data.get(i, j));
        }
    }
    Ok(out)
}

/// `a`'s rows, then `b`'s with their times moved past `a`'s last and a gap,
/// so history never reaches from one recording into the other.
fn concatenate(a: &Table, b: &Table) -> Result<Table, StudyError> {
    let (ta, tb) = (a.column_index("t_s")?, b.column_index("t_s")?);
    let last = a.data.get(a.n_rows() - 1, ta);
    let offset = last + 100.0 * TrackingConfig::default().dt_s - b.data.get(0, tb);
    let mut v = a.data.as_slice().to_vec();
    for r in b.data.rows() {
        let start = v.len();
        v.extend_from_slice(r);
        v[start + tb] += offset;
    }
    let data = crate::matrix::RowMatrix::from_vec(a.n_rows() + b.n_rows(), a.columns.len(), v)
        .expect("tables of one layout");
    Ok(Table::new(a.columns.clone(), data, "study"))
}

struct Fitted {
    learner: &'static str,
    data: &'static str,
    spec: History,
    model: IkModel,
    choice: select::Choice,
}

impl Fitted {
    fn label(&self) -> String {
        format!(
            "{} {}, {} data",
            self.learner,
            if self.model.history().is_none() {
                "static".to_string()
            } else {
                format!("history {}", self.model.history())
            },
            self.data
        )
    }
}

/// Chooses the hyperparameter from `values` (and the history weight from
/// `weights`, unless `history` fixes one) on held-out rows, then fits the
/// choice on every row.
#[allow(clippy::too_many_arguments)]
fn fit(
    table: &Table,
    data: &'static str,
    kind: ModelKind,
    values: &[usize],
    history: History,
    weights: &[f64],
    seed: u64,
) -> Result<Fitted, StudyError> {
    let (tip_cols, cmd_cols) = (names(&TIP_MEASURED_COLUMNS), names(&SERVO_COLUMNS));
    let mut x = table.select(&tip_cols)?;
    let mut y = table.select(&cmd_cols)?;
    if !history.is_none() {
        let d = history.derive(&table.column("t_s")?, &x, &y)?;
        x = d.widen(&x);
        y = y.select_rows(&d.rows);
    }
    let fit_err = |source| StudyError::Fit {
        model: format!("{} on the {data} data", learner_name(kind)),
        source: Box::new(source),
    };
    let fixed = [history.weight];
    let weights = if history.weight != 1.0 {
        &fixed[..]
    } else {
        weights
    };
    let choice = select::choose(
        &x, &y, &tip_cols, &cmd_cols, kind, values, history, weights, seed,
    )
    .map_err(fit_err)?;
    let hyper = kind.hyperparameters(choice.value, seed);
    let model = IkModel::fit_with_history(&hyper, choice.history, &x, &y, &tip_cols, &cmd_cols)
        .map_err(fit_err)?;
    Ok(Fitted {
        learner: learner_name(kind),
        data,
        spec: history,
        model,
        choice,
    })
}

/// The robot's tip y against the right servo's command over a slow triangle
/// (out to a bend of 1 rad and back, twice; the second cycle kept), with
/// every effect and with each hysteresis-making effect alone.
pub fn hysteresis_loops(robot: &RobotModel) -> Result<Vec<HysteresisLoop>, StudyError> {
    let (lo, hi) = robot.insertion_range_mm();
    let insertion_mm = 0.5 * (lo + hi);
    let amp_deg = cc::command_for(robot, 1.0, 0.0, insertion_mm).right_deg;
    let dt_s = TrackingConfig::default().dt_s;
    let period_s = 2.0 * paper_period_s();
    let per_cycle = (period_s / dt_s).round() as usize;
    let mut out = Vec::new();
    for effect in ["all", "friction", "backlash", "lag", "tendon_elasticity"] {
        let fx = if effect == "all" {
            robot.effects()
        } else {
            let mut fx = Effects::none();
            fx.set(effect, true)?;
            fx
        };
        let model = robot.with_effects(fx)?;
        let mut state = RobotState::new(&model, 0);
        let (mut command_deg, mut tip_y_mm) = (Vec::new(), Vec::new());
        for k in 0..2 * per_cycle {
            // Triangle: 0 -> +A -> -A -> 0 over one cycle.
            let u = (k % per_cycle) as f64 / per_cycle as f64;
            let c = amp_deg
                * if u < 0.25 {
                    4.0 * u
                } else if u < 0.75 {
                    2.0 - 4.0 * u
                } else {
                    4.0 * u - 4.0
                };
            let cmd = ServoCommand {
                right_deg: c,
                left_deg: 0.0,
                insertion_mm,
            };
            let o = step(&model, &mut state, cmd, dt_s).map_err(|source| StudyError::Loop {
                effect: effect.into(),
                source: Box::new(source),
            })?;
            if k >= per_cycle {
                command_deg.push(o.applied.right_deg);
                tip_y_mm.push(o.tip_true_mm[1]);
            }
        }
        // Branches: rising (first and last quarter) against falling (middle half).
        let n = command_deg.len();
        let falling: Vec<usize> = (n / 4..3 * n / 4).collect();
        let mut width_mm: f64 = 0.0;
        for i in (0..n / 4).chain(3 * n / 4..n) {
            if let Some(&j) = falling.iter().min_by(|&&a, &&b| {
                (command_deg[a] - command_deg[i])
                    .abs()
                    .total_cmp(&(command_deg[b] - command_deg[i]).abs())
            }) {
                width_mm = width_mm.max((tip_y_mm[i] - tip_y_mm[j]).abs());
            }
        }
        out.push(HysteresisLoop {
            effect: effect.into(),
            command_deg,
            tip_y_mm,
            width_mm,
        });
    }
    Ok(out)
}

/// What the tracker of a session with bias `bias_mm` reads, without its
/// jitter, for a tip truly at `tip_mm`: the tip plus the field's distortion
/// there plus the bias (as `robot::step` measures it before the jitter).
fn reading_mm(robot: &RobotModel, bias_mm: [f64; 3], tip_mm: [f64; 3]) -> [f64; 3] {
    let d = robot.distortion_mm(tip_mm);
    std::array::from_fn(|a| tip_mm[a] + d[a] + bias_mm[a])
}

/// RMSE of the noise-free reading of the true tips `true_mm` against
/// `reference_mm`, mm. The learners are trained on the tracker's readings
/// and track its frame: a model exact in that frame scores 0 here and
/// [`tracker_offset_mm`] in true-tip RMSE.
pub fn reading_rmse_mm(
    robot: &RobotModel,
    bias_mm: [f64; 3],
    reference_mm: &[[f64; 3]],
    true_mm: &[[f64; 3]],
) -> f64 {
    let sq: f64 = reference_mm
        .iter()
        .zip(true_mm)
        .map(|(r, t)| {
            let m = reading_mm(robot, bias_mm, *t);
            (0..3).map(|a| (m[a] - r[a]).powi(2)).sum::<f64>()
        })
        .sum();
    (sq / reference_mm.len().max(1) as f64).sqrt()
}

/// RMS along `reference_mm` of the tracker's systematic error (bias plus
/// distortion at the reference), mm: the true-tip RMSE of a model whose
/// readings follow the reference exactly (the distortion taken at the
/// reference rather than at the true tip it leaves, a smooth field over
/// the millimetres between them).
pub fn tracker_offset_mm(robot: &RobotModel, bias_mm: [f64; 3], reference_mm: &[[f64; 3]]) -> f64 {
    let sq: f64 = reference_mm
        .iter()
        .map(|r| {
            let m = reading_mm(robot, bias_mm, *r);
            (0..3).map(|a| (m[a] - r[a]).powi(2)).sum::<f64>()
        })
        .sum();
    (sq / reference_mm.len().max(1) as f64).sqrt()
}

fn min(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(f64::INFINITY, f64::min)
}

/// The targets on the open-loop rows: per history-aware model, its
/// circle directions and the paper's circle against the static model; per
/// reversal trajectory, the best history-aware model against the best static.
pub(crate) fn targets(
    rows: &[StudyRow],
    trajectories: &[StudyTrajectory],
    learners: &[&'static str],
) -> Vec<TargetCheck> {
    let at = |label: &str| trajectories.iter().position(|t| t.label == label);
    let open: Vec<&StudyRow> = rows.iter().filter(|r| !r.closed_loop).collect();
    let check = |what: String, ratio: f64, limit: f64| TargetCheck {
        what,
        ratio,
        limit,
        met: ratio <= limit,
    };
    let mut out = Vec::new();
    // The targets on the true tip, then the same ratios on the
    // tracker's noise-free reading, the frame the learners are trained in
    // (informative: the true tip adds the tracker's own systematic error,
    // which no learner trained on its readings can see).
    type Metric = fn(&StudyRow) -> &[f64];
    let frames: [(&str, Metric); 2] = [
        ("", |r| &r.rmse_true_mm),
        (", tracker's frame", |r| &r.rmse_reading_mm),
    ];
    for (frame, get) in frames {
        for &l in learners {
            for h in open.iter().filter(|r| r.learner == l && r.with_history()) {
                for (ccw, cw, speed) in [
                    ("circle", "circle-cw", "paper speed"),
                    ("circle-fast", "circle-cw-fast", "twice the speed"),
                ] {
                    if let (Some(a), Some(b)) = (at(ccw), at(cw)) {
                        let (x, y) = (get(h)[a], get(h)[b]);
                        out.push(check(
                            format!(
                                "{l} history {}: worse / better circle direction, {speed}{frame}",
                                h.history
                            ),
                            x.max(y) / x.min(y),
                            1.3,
                        ));
                    }
                }
                if let (Some(c), Some(s)) = (
                    at("circle"),
                    open.iter().find(|r| r.learner == l && r.static_paper()),
                ) {
                    out.push(check(
                        format!(
                            "{l} history {} / static (paper data), paper's circle{frame}",
                            h.history
                        ),
                        get(h)[c] / get(s)[c],
                        1.1,
                    ));
                }
                // The same comparison against the static model of the same
                // rows: what the history adds to the data it was trained on,
                // apart from what the paper's one-way data gives its circle.
                if let (true, Some(c), Some(s)) = (
                    frame.is_empty(),
                    at("circle"),
                    open.iter()
                        .find(|r| r.learner == l && !r.static_paper() && !r.with_history()),
                ) {
                    out.push(check(
                        format!(
                            "{l} history {} / static (same both-ways data), paper's circle",
                            h.history
                        ),
                        get(h)[c] / get(s)[c],
                        1.1,
                    ));
                }
            }
        }
    }
    for (j, t) in trajectories.iter().enumerate().filter(|(_, t)| t.reversal) {
        let best_h = min(open
            .iter()
            .filter(|r| r.with_history())
            .map(|r| r.rmse_true_mm[j]));
        let best_s = min(open
            .iter()
            .filter(|r| !r.with_history())
            .map(|r| r.rmse_true_mm[j]));
        out.push(check(
            format!("{}: best with history / best static, open loop", t.label),
            best_h / best_s,
            0.6,
        ));
    }
    out
}

/// The study's two data sets, de-noised: the paper's protocol, and the
/// both-ways rows (the bidirectional protocol, then the babble as a second
/// segment, then, with [`StudyConfig::paper_in_both_ways`], the paper's
/// rows as a third).
pub fn study_data(robot: &RobotModel, cfg: &StudyConfig) -> Result<(Table, Table), StudyError> {
    let paper = dataset(robot, cfg, Protocol::Paper)?;
    let both = concatenate(
        &dataset(
            robot,
            cfg,
            Protocol::Bidirectional {
                speeds: cfg.speeds.clone(),
            },
        )?,
        &dataset(
            robot,
            cfg,
            Protocol::Babble {
                speeds: cfg.speeds.clone(),
            },
        )?,
    )?;
    if cfg.paper_in_both_ways {
        let both = concatenate(&both, &paper)?;
        return Ok((paper, both));
    }
    Ok((paper, both))
}

/// Runs the study on `robot`.
pub fn hysteresis_study(
    robot: &RobotModel,
    cfg: &StudyConfig,
) -> Result<HysteresisStudy, StudyError> {
    let start = Instant::now();
    let (paper, both) = study_data(robot, cfg)?;
    let mut jobs = Vec::new();
    for (kind, values) in &cfg.learners {
        jobs.push((&paper, "paper", *kind, values, History::none()));
        jobs.push((&both, "both-ways", *kind, values, History::none()));
        for &h in &cfg.histories {
            jobs.push((&both, "both-ways", *kind, values, h));
        }
    }
    let models: Vec<Fitted> = jobs
        .into_par_iter()
        .map(|(t, d, k, v, h)| fit(t, d, k, v, h, &cfg.weights, cfg.seed))
        .collect::<Result<_, _>>()?;
    let references: Vec<Trajectory> = cfg
        .trajectories
        .iter()
        .map(|t| {
            Trajectory::named(
                &t.shape,
                &ShapeParams {
                    period_s: Some(t.period_s),
                    radius_mm: 30.0,
                    turns: 2.0,
                },
            )
            .expect("the study names only known shapes")
            .map_err(|source| StudyError::Trajectory {
                label: t.label.clone(),
                source: Box::new(source),
            })
        })
        .collect::<Result<_, _>>()?;
    let nt = references.len();
    let runs: Vec<(usize, bool, usize)> = (0..models.len())
        .flat_map(|m| {
            [false, true]
                .into_iter()
                .flat_map(move |closed| (0..nt).map(move |j| (m, closed, j)))
        })
        .collect();
    let results: Vec<crate::control::TrackingResult> = runs
        .par_iter()
        .map(|&(m, closed, j)| {
            let model = &models[m].model;
            // As in `reproduce`: the loop's target stays inside the tips the
            // model was trained on, where a learned IK is defined.
            let mut pi = PiFeedback::new(cfg.feedback, cfg.tracking.dt_s);
            if let Some((lo, hi)) = model.input_box([0, 1, 2]) {
                pi = pi.within(lo, hi);
            }
            let controller: &mut dyn crate::control::Controller =
                if closed { &mut pi } else { &mut OpenLoop };
            track_with_history(
                robot,
                model,
                model.history(),
                &references[j],
                &cfg.tracking,
                cfg.seed,
                controller,
            )
            .map_err(|source| StudyError::Track {
                label: cfg.trajectories[j].label.clone(),
                model: models[m].label(),
                source: Box::new(source),
            })
        })
        .collect::<Result<_, _>>()?;
    // The tracker session every run starts (`track_with_history` seeds
    // the robot's state with the study's seed): its bias.
    let bias_mm = RobotState::new(robot, cfg.seed).tracker_bias_mm();
    let tracker_offset: Vec<f64> = results[..nt]
        .iter()
        .map(|r| tracker_offset_mm(robot, bias_mm, &r.reference_mm))
        .collect();
    let mut rows = Vec::new();
    let mut reversal_runs = Vec::new();
    for (m, f) in models.iter().enumerate() {
        for (c, closed) in [false, true].into_iter().enumerate() {
            let base = (2 * m + c) * nt;
            let res = &results[base..base + nt];
            rows.push(StudyRow {
                learner: f.learner,
                hyperparameters: f.model.hyperparameters().summary(),
                data: f.data,
                history: f.model.history().to_string(),
                spec: f.spec.to_string(),
                validation: f.choice.clone(),
                closed_loop: closed,
                rmse_true_mm: res.iter().map(|r| r.rmse_true_mm).collect(),
                rmse_mm: res.iter().map(|r| r.rmse_mm).collect(),
                rmse_reading_mm: res
                    .iter()
                    .map(|r| reading_rmse_mm(robot, bias_mm, &r.reference_mm, &r.true_mm))
                    .collect(),
            });
            for (t, r) in cfg.trajectories.iter().zip(res).filter(|(t, _)| t.reversal) {
                let yz = |v: &[[f64; 3]]| v.iter().map(|p| (p[1], p[2])).collect();
                reversal_runs.push(ReversalRun {
                    trajectory: t.label.clone(),
                    model: f.label(),
                    closed_loop: closed,
                    reference_yz_mm: yz(&r.reference_mm),
                    true_yz_mm: yz(&r.true_mm),
                });
            }
        }
    }
    let learners: Vec<&'static str> = cfg.learners.iter().map(|(k, _)| learner_name(*k)).collect();
    Ok(HysteresisStudy {
        seed: cfg.seed,
        quick: cfg.quick,
        paper_rows: paper.n_rows(),
        both_ways_rows: both.n_rows(),
        paper_in_both_ways: cfg.paper_in_both_ways,
        effects_off: robot.effects().off(),
        targets: targets(&rows, &cfg.trajectories, &learners),
        trajectories: cfg.trajectories.clone(),
        tracker_offset_mm: tracker_offset,
        rows,
        loops: hysteresis_loops(robot)?,
        reversal_runs,
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}

/// A choice that chose nothing, for rows built by hand in tests.
#[cfg(test)]
fn no_choice() -> select::Choice {
    select::Choice {
        value: 0,
        history: History::none(),
        rmse_deg: 0.0,
        tried: Vec::new(),
        grown: 0,
        at_edge: false,
        limited_by: None,
        weight_grown: 0,
        weight_at_edge: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(learner: &'static str, data: &'static str, history: &str, v: [f64; 4]) -> StudyRow {
        StudyRow {
            learner,
            hyperparameters: String::new(),
            data,
            history: history.into(),
            spec: history.into(),
            validation: no_choice(),
            closed_loop: false,
            rmse_true_mm: v.to_vec(),
            rmse_mm: v.to_vec(),
            // The reading's frame: a fixed 0.5 mm less, so a ratio taken
            // on the wrong metric shows.
            rmse_reading_mm: v.iter().map(|x| x - 0.5).collect(),
        }
    }

    #[test]
    fn targets_compare_the_right_rows() {
        let t = vec![
            trajectory("circle", "circle", 1.0, false),
            trajectory("circle-cw", "circle-cw", 1.0, false),
            trajectory("lines", "lines", 1.0, true),
            trajectory("figure-eight", "figure-eight", 1.0, true),
        ];
        let rows = vec![
            row("KNNR", "paper", "none", [1.6, 6.7, 5.0, 4.0]),
            row("KNNR", "bidirectional", "none", [3.0, 3.2, 4.0, 6.0]),
            row(
                "KNNR",
                "bidirectional",
                "prev-command",
                [1.7, 2.0, 2.0, 2.6],
            ),
        ];
        let c = targets(&rows, &t, &["KNNR"]);
        assert_eq!(c.len(), 7, "{c:?}");
        assert!((c[0].ratio - 2.0 / 1.7).abs() < 1e-12 && c[0].met);
        assert!((c[1].ratio - 1.7 / 1.6).abs() < 1e-12 && c[1].met);
        // Against the static model of the same (both-ways) rows.
        assert!((c[2].ratio - 1.7 / 3.0).abs() < 1e-12 && c[2].met);
        assert!(c[2].what.contains("same both-ways"), "{}", c[2].what);
        // The same two ratios on the tracker's noise-free reading.
        assert!((c[3].ratio - 1.5 / 1.2).abs() < 1e-12 && c[3].met);
        assert!(c[3].what.ends_with("tracker's frame"), "{}", c[3].what);
        assert!((c[4].ratio - 1.2 / 1.1).abs() < 1e-12 && c[4].met);
        // Lines: best static is 4.0 (both-ways data), not 5.0; true tip.
        assert!((c[5].ratio - 0.5).abs() < 1e-12 && c[5].met);
        assert!((c[6].ratio - 0.65).abs() < 1e-12 && !c[6].met);
    }

    #[test]
    fn a_learner_filter_keeps_the_study_order_and_refuses_the_unstudied() {
        let c = StudyConfig::full(1)
            .with_learners(&[ModelKind::Elm, ModelKind::Gmr])
            .unwrap();
        let kinds: Vec<ModelKind> = c.learners.iter().map(|(k, _)| *k).collect();
        assert_eq!(kinds, vec![ModelKind::Gmr, ModelKind::Elm]);
        let e = StudyConfig::full(1)
            .with_learners(&[ModelKind::Lwr])
            .unwrap_err()
            .to_string();
        assert!(e.contains("lwr") && e.contains("gmr, knn, elm"), "{e}");
    }

    /// A tip exactly on the reference reads off by the tracker's offset,
    /// and a tip off the reference by exactly that offset reads on it; with
    /// the tracker's effects off the reading is the true tip.
    #[test]
    fn the_reading_is_the_true_tip_plus_the_trackers_systematic_error() {
        let robot = RobotModel::new(crate::robot::RobotParams::default()).unwrap();
        let bias = RobotState::new(&robot, 1).tracker_bias_mm();
        assert!(bias.iter().any(|b| b.abs() > 0.01), "{bias:?}");
        let reference: Vec<[f64; 3]> = (0..40)
            .map(|i| {
                let a = i as f64 * 0.157;
                [45.0, 30.0 * a.cos(), 30.0 * a.sin()]
            })
            .collect();
        let offset = tracker_offset_mm(&robot, bias, &reference);
        assert!(offset > 0.1, "{offset}");
        let on = reading_rmse_mm(&robot, bias, &reference, &reference);
        assert!((on - offset).abs() < 1e-12, "{on} {offset}");
        // Shifted against the systematic error seen at the reference: the
        // reading lands within the distortion's change over that shift.
        let shifted: Vec<[f64; 3]> = reference
            .iter()
            .map(|r| {
                let m = reading_mm(&robot, bias, *r);
                std::array::from_fn(|a| 2.0 * r[a] - m[a])
            })
            .collect();
        let off = reading_rmse_mm(&robot, bias, &reference, &shifted);
        assert!(off < 0.2 * offset, "{off} against {offset}");
        let mut fx = robot.effects();
        fx.set("tracker_noise", false).unwrap();
        fx.set("tracker_distortion", false).unwrap();
        let ideal = robot.with_effects(fx).unwrap();
        let zero = RobotState::new(&ideal, 1).tracker_bias_mm();
        assert_eq!(zero, [0.0; 3]);
        assert_eq!(tracker_offset_mm(&ideal, zero, &reference), 0.0);
        assert_eq!(reading_rmse_mm(&ideal, zero, &reference, &shifted), {
            let sq: f64 = reference
                .iter()
                .zip(&shifted)
                .map(|(r, t)| (0..3).map(|a| (r[a] - t[a]).powi(2)).sum::<f64>())
                .sum();
            (sq / reference.len() as f64).sqrt()
        });
    }

    #[test]
    fn friction_alone_opens_a_loop() {
        let robot = RobotModel::new(crate::robot::RobotParams::default()).unwrap();
        let loops = hysteresis_loops(&robot).unwrap();
        let w = |e: &str| loops.iter().find(|l| l.effect == e).unwrap().width_mm;
        assert!(w("all") > 1.0, "{}", w("all"));
        assert!(w("friction") > 0.1, "{}", w("friction"));
    }
}
