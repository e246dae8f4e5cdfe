//! `tendon-ik reproduce`: the paper's section 4 on the virtual robot.
//!
//! 1. Collect the dataset with the paper's protocol, de-noise it, split it 90/10.
//! 2. Select hyperparameters: GMM components by BIC, k and the ELM hidden size on
//!    a validation split carved from the training rows (the test rows stay unseen).
//! 3. Train GMR, KNNR and ELM on the training rows; score them on the test rows;
//!    the ELM over repeated seeds (the paper: 100).
//! 4. Track the 60 mm circle with each learned IK and with CC-IK, open loop
//!    (equation 15) and closed loop (PI on the measured tip error).
//! 5. Beyond the paper ([`ReproduceConfig::hysteresis`]): the hysteresis
//!    study ([`crate::experiment::hysteresis`]) of KNN and the ELM, static
//!    against history-aware on circles both ways and reversal trajectories.

use rayon::prelude::*;
use serde::Serialize;

use super::{DatasetSummary, MethodRow, Table1};
use crate::control::{
    Circle, FeedbackConfig, OpenLoop, PiFeedback, TrackingConfig, TrackingResult, track_on,
};
use crate::dataset::Table;
use crate::dataset::collect::{CollectError, CollectParams, collect_with};
use crate::dataset::filter::{FilterError, SavitzkyGolay, denoise};
use crate::dataset::split::train_test_split;
use crate::experiment::hysteresis::{HysteresisStudy, StudyConfig, StudyError, hysteresis_study};
use crate::kinematics::cc::CcIk;
use crate::learn::Regressor;
use crate::learn::metrics::{OutputMetrics, pooled_accuracy_pct, score};
use crate::learn::model::{IkModel, ModelError};
use crate::learn::select::{ModelKind, Sweep, ValidationSplit, sweep};
use crate::matrix::RowMatrix;
use crate::robot::{RobotModel, RobotState, SavedState, SimError, StateFileError};

/// Input and output columns of the paper's mapping: tip to servos.
pub const INPUTS: [&str; 3] = ["x_mm", "y_mm", "z_mm"];
pub const OUTPUTS: [&str; 2] = ["right", "left"];

/// Everything the run depends on besides the robot.
#[derive(Debug, Clone, Serialize)]
pub struct ReproduceConfig {
    pub seed: u64,
    pub quick: bool,
    pub samples: usize,
    pub test_fraction: f64,
    pub filter: Option<(usize, usize)>,
    pub gmr_components: Vec<usize>,
    pub knn_ks: Vec<usize>,
    pub elm_hidden: Vec<usize>,
    /// Seeds per hidden size in the ELM sweep.
    pub elm_sweep_repeats: usize,
    /// Seeds of the final ELM (the paper: 100).
    pub elm_repeats: usize,
    pub tracking: TrackingConfig,
    pub feedback: FeedbackConfig,
    /// Whether to run the hysteresis study of [`HYSTERESIS_LEARNERS`] for
    /// the report's section beyond the paper (on a new robot with these
    /// parameters, seeded with `seed`; a `--state` start is not used there).
    pub hysteresis: bool,
}

/// The learners of the report's hysteresis section: KNN and the ELM, whose
/// searches take seconds; GMR's takes minutes (`hysteresis-study` runs it).
pub const HYSTERESIS_LEARNERS: [ModelKind; 2] = [ModelKind::Knn, ModelKind::Elm];

impl ReproduceConfig {
    /// The paper's settings: 20,000 samples, 90/10, GMM 1-15 components by BIC,
    /// k 1-10, hidden 5-100, the final ELM over 100 seeds, three scored laps.
    pub fn paper(seed: u64) -> Self {
        Self {
            seed,
            quick: false,
            samples: 20_000,
            test_fraction: 0.1,
            filter: Some((
                SavitzkyGolay::default().window,
                SavitzkyGolay::default().order,
            )),
            gmr_components: (1..=15).collect(),
            knn_ks: (1..=10).collect(),
            elm_hidden: (5..=100).step_by(5).collect(),
            elm_sweep_repeats: 5,
            elm_repeats: 100,
            tracking: TrackingConfig::default(),
            feedback: FeedbackConfig::default(),
            hysteresis: true,
        }
    }

    /// A reduced run for tests and smoke checks: fewer samples, narrower sweeps,
    /// fewer seeds and laps, and no hysteresis section (set
    /// [`hysteresis`](Self::hysteresis) for its quick study). Same pipeline,
    /// same outputs.
    pub fn quick(seed: u64) -> Self {
        Self {
            quick: true,
            samples: 5_000,
            gmr_components: vec![2, 5, 9],
            knn_ks: vec![1, 2, 4],
            elm_hidden: vec![15, 45, 75],
            elm_sweep_repeats: 2,
            elm_repeats: 10,
            tracking: TrackingConfig {
                laps: 1,
                ..TrackingConfig::default()
            },
            hysteresis: false,
            ..Self::paper(seed)
        }
    }
}

/// Why a reproduction stopped.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("data collection failed")]
    Collect(#[from] CollectError),
    #[error("preprocessing failed")]
    Filter(#[from] FilterError),
    #[error("dataset")]
    Dataset(#[from] crate::dataset::DatasetError),
    #[error("learning failed")]
    Model(#[from] ModelError),
    #[error("the robot state cannot be used")]
    State(#[from] StateFileError),
    #[error("tracking with {method} failed")]
    Tracking {
        method: String,
        #[source]
        source: SimError,
    },
    #[error("the hysteresis study failed")]
    Hysteresis(#[from] Box<StudyError>),
}

/// A used robot to reproduce on: a state saved by `collect --state` or
/// `track --state` (creep, friction wander, actuator history) and the file it
/// came from, which the report names. It is an input: nothing writes it.
#[derive(Debug, Clone)]
pub struct StartState {
    pub path: std::path::PathBuf,
    pub saved: SavedState,
}

impl StartState {
    /// The robot of this state in a tracker session drawn from `seed`.
    fn robot(&self, model: &RobotModel, seed: u64) -> Result<RobotState, StateFileError> {
        RobotState::resume(model, seed, &self.saved, &self.path)
    }

    /// What Table 1 records of it.
    fn summary(&self) -> super::StateSummary {
        super::StateSummary {
            path: self.path.display().to_string(),
            creep_mm: self.saved.creep_mm,
            elapsed_s: self.saved.elapsed_s,
        }
    }
}

/// Receives progress of the long stages; the same trait as the workflows take.
pub use crate::workflow::{Progress, Silent};

/// One learned method's results beside its Table 1 row.
#[derive(Debug, Clone)]
pub struct LearnedMethod {
    pub name: &'static str,
    pub model: IkModel,
    pub test_metrics: Vec<OutputMetrics>,
    /// `n_test x 2` absolute errors of the test predictions, raw units.
    pub test_abs_errors: RowMatrix,
}

impl LearnedMethod {
    /// Which learner this is.
    pub fn model_kind(&self) -> ModelKind {
        match self.model.fitted() {
            crate::learn::model::Fitted::Gmr(_) => ModelKind::Gmr,
            crate::learn::model::Fitted::Knn(_) => ModelKind::Knn,
            crate::learn::model::Fitted::Elm(_) => ModelKind::Elm,
            crate::learn::model::Fitted::Lwr(_) => ModelKind::Lwr,
        }
    }
}

/// Tracking of one method, open and closed loop.
#[derive(Debug, Clone)]
pub struct MethodTracking {
    pub name: &'static str,
    pub open_loop: TrackingResult,
    pub closed_loop: TrackingResult,
}

/// Everything a reproduction produced: Table 1 and the data behind the figures.
#[derive(Debug, Clone)]
pub struct Reproduction {
    pub config: ReproduceConfig,
    pub table: Table1,
    /// The preprocessed dataset (columns as `collect` writes them).
    pub dataset: Table,
    /// Training rows, raw units: `n_train x 3` inputs, `n_train x 2` outputs.
    pub train_inputs: RowMatrix,
    pub train_outputs: RowMatrix,
    pub sweeps: Vec<Sweep>,
    pub learned: Vec<LearnedMethod>,
    pub tracking: Vec<MethodTracking>,
    pub reference: Circle,
    /// Commands the CC model's clamping touched during collection.
    pub collection_clamped: usize,
    /// Wall time of each stage, in order.
    pub stage_times_s: Vec<(String, f64)>,
    /// The hysteresis study of [`HYSTERESIS_LEARNERS`], with
    /// [`ReproduceConfig::hysteresis`].
    pub hysteresis: Option<HysteresisStudy>,
}

/// Forwards progress and notes when each stage began.
struct Timed<'a> {
    inner: &'a dyn Progress,
    stages: std::sync::Mutex<Vec<(String, std::time::Instant)>>,
}

impl Progress for Timed<'_> {
    fn begin(&self, stage: &str, total: u64) {
        if let Ok(mut s) = self.stages.lock() {
            s.push((stage.to_string(), std::time::Instant::now()));
        }
        self.inner.begin(stage, total);
    }

    fn advance(&self) {
        self.inner.advance();
    }
}

impl Timed<'_> {
    fn finish(&self) -> Vec<(String, f64)> {
        let now = std::time::Instant::now();
        let stages = self.stages.lock().map(|s| s.clone()).unwrap_or_default();
        let mut ends: Vec<std::time::Instant> = stages.iter().skip(1).map(|s| s.1).collect();
        ends.push(now);
        stages
            .iter()
            .zip(ends)
            .map(|((name, t0), t1)| (name.clone(), (t1 - *t0).as_secs_f64()))
            .collect()
    }
}

/// Lowest and highest tip per axis (x, y, z), mm.
type TargetBox = ([f64; 3], [f64; 3]);

fn columns(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let var = if xs.len() > 1 {
        xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, var.sqrt())
}

/// Runs the whole pipeline on `robot`. Deterministic for a given config: every
/// random step draws from `config.seed` (parallel stages fix their seeds per task).
pub fn reproduce(
    robot: &RobotModel,
    config: &ReproduceConfig,
    progress: &dyn Progress,
) -> Result<Reproduction, ExperimentError> {
    reproduce_from(robot, None, config, progress)
}

/// [`reproduce`] on a used robot: the collection and every tracking run
/// start from `start` (each in its own tracker session, as on a new robot
/// each starts from the new robot), so the learners are trained and judged
/// on the robot as that state has it. `None` is [`reproduce`]'s new robot.
pub fn reproduce_from(
    robot: &RobotModel,
    start: Option<&StartState>,
    config: &ReproduceConfig,
    progress: &dyn Progress,
) -> Result<Reproduction, ExperimentError> {
    // A state that does not fit the robot fails before minutes of work.
    let new_robot = |seed: u64| -> Result<RobotState, StateFileError> {
        match start {
            Some(s) => s.robot(robot, seed),
            None => Ok(RobotState::new(robot, seed)),
        }
    };
    let seed = config.seed;
    let mut collection_state = new_robot(seed)?;
    let start_time = std::time::Instant::now();
    let timed = Timed {
        inner: progress,
        stages: std::sync::Mutex::new(Vec::new()),
    };
    let progress: &dyn Progress = &timed;

    progress.begin("collecting", 1);
    let collected = collect_with(
        robot,
        &CollectParams {
            samples: config.samples,
            seed,
            ..CollectParams::default()
        },
        &mut collection_state,
    )?;
    progress.advance();
    let dataset = match config.filter {
        Some((window, order)) => denoise(&collected.table, &SavitzkyGolay { window, order })?,
        None => collected.table,
    };
    let (inputs, outputs) = (dataset.select(&INPUTS)?, dataset.select(&OUTPUTS)?);
    let (in_cols, out_cols) = (columns(&INPUTS), columns(&OUTPUTS));
    let split = train_test_split(inputs.n_rows(), config.test_fraction, seed);
    let train_x = inputs.select_rows(&split.train);
    let train_y = outputs.select_rows(&split.train);
    let test_x = inputs.select_rows(&split.test);
    let test_y = outputs.select_rows(&split.test);

    // Selection sees a validation split of the training rows only.
    let validation = ValidationSplit::new(&train_x, &train_y, seed.wrapping_add(1));
    let sweep_data = validation.data(&in_cols, &out_cols);
    let plans = [
        (ModelKind::Gmr, &config.gmr_components, 1),
        (ModelKind::Knn, &config.knn_ks, 1),
        (ModelKind::Elm, &config.elm_hidden, config.elm_sweep_repeats),
    ];
    let mut sweeps = Vec::new();
    for (kind, values, repeats) in plans {
        progress.begin(
            &format!("select {}", kind.parameter()),
            (values.len() * repeats) as u64,
        );
        sweeps.push(sweep(kind, values, repeats, seed, &sweep_data, &|| {
            progress.advance()
        })?);
    }

    // Final fits run one at a time so their training times are not shared with
    // another fit on the second core.
    progress.begin("training", 3);
    let mut learned = Vec::new();
    for (s, name) in sweeps.iter().zip(["GMR", "KNNR", "ELM"]) {
        let hyper = s.kind.hyperparameters(s.best, seed);
        let model = IkModel::fit(&hyper, &train_x, &train_y, &in_cols, &out_cols)?;
        let (pred, _) = model.predict_batch(&test_x)?;
        let test_metrics = score(&test_y, &pred, model.output_scaler());
        let mut errs = RowMatrix::zeros(test_y.n_rows(), test_y.n_cols());
        for i in 0..test_y.n_rows() {
            for j in 0..test_y.n_cols() {
                errs.set(i, j, (pred.get(i, j) - test_y.get(i, j)).abs());
            }
        }
        learned.push(LearnedMethod {
            name,
            model,
            test_metrics,
            test_abs_errors: errs,
        });
        progress.advance();
    }

    // The paper repeated the ELM 100 times: accuracy over seeds.
    let elm_hidden = sweeps[2].best;
    progress.begin("ELM repeats", config.elm_repeats as u64);
    let elm_runs = (0..config.elm_repeats as u64)
        .into_par_iter()
        .map(|r| {
            let hyper = ModelKind::Elm.hyperparameters(elm_hidden, seed.wrapping_add(r));
            let m = IkModel::fit(&hyper, &train_x, &train_y, &in_cols, &out_cols)?;
            let (pred, _) = m.predict_batch(&test_x)?;
            let metrics = score(&test_y, &pred, m.output_scaler());
            let mut acc: Vec<f64> = metrics.iter().map(|s| s.accuracy_pct).collect();
            acc.push(pooled_accuracy_pct(&metrics));
            progress.advance();
            // Right, left, pooled.
            Ok(acc)
        })
        .collect::<Result<Vec<_>, ModelError>>()?;

    // Tracking: each method open and closed loop, in a tracker session of its
    // own that differs from the collection's (a new day on the hardware).
    let reference = Circle::paper();
    let cc = CcIk::new(robot);
    // A learned IK's closed loop stays inside its training inputs (see
    // `PiFeedback::within`); CC-IK is defined everywhere and projects
    // unreachable targets itself.
    let mut iks: Vec<(&'static str, &dyn Regressor, Option<TargetBox>)> = learned
        .iter()
        .map(|m| {
            let b = m.model.input_box([0, 1, 2]);
            (m.name, &m.model as &dyn Regressor, b)
        })
        .collect();
    iks.push(("CC-IK", &cc, None));
    let track_seed = seed.wrapping_add(1_000);
    progress.begin("tracking", 2 * iks.len() as u64);
    let tracking = iks
        .par_iter()
        .map(|&(name, ik, target_box)| {
            let err = |source| ExperimentError::Tracking {
                method: name.to_string(),
                source,
            };
            let mut state = new_robot(track_seed)?;
            let open_loop = track_on(
                robot,
                ik,
                &reference,
                &config.tracking,
                &mut state,
                &mut OpenLoop,
            )
            .map_err(err)?;
            progress.advance();
            let mut fb = PiFeedback::new(config.feedback, config.tracking.dt_s);
            if let Some((lo, hi)) = target_box {
                fb = fb.within(lo, hi);
            }
            let mut state = new_robot(track_seed)?;
            let closed_loop =
                track_on(robot, ik, &reference, &config.tracking, &mut state, &mut fb)
                    .map_err(err)?;
            progress.advance();
            Ok(MethodTracking {
                name,
                open_loop,
                closed_loop,
            })
        })
        .collect::<Result<Vec<_>, ExperimentError>>()?;

    let mut methods: Vec<MethodRow> = learned
        .iter()
        .zip(&tracking)
        .map(|(m, t)| {
            let is_elm = m.name == "ELM";
            let (acc_r, sd_r, acc_l, sd_l, pooled) = if is_elm {
                let column =
                    |j: usize| mean_std(&elm_runs.iter().map(|a| a[j]).collect::<Vec<_>>());
                let ((mr, sr), (ml, sl), (mp, _)) = (column(0), column(1), column(2));
                (mr, Some(sr), ml, Some(sl), mp)
            } else {
                (
                    m.test_metrics[0].accuracy_pct,
                    None,
                    m.test_metrics[1].accuracy_pct,
                    None,
                    pooled_accuracy_pct(&m.test_metrics),
                )
            };
            MethodRow {
                name: m.name.to_string(),
                hyperparameters: serde_json::to_value(m.model.hyperparameters())
                    .unwrap_or(serde_json::Value::Null),
                hyperparameters_summary: m.model.hyperparameters().summary(),
                accuracy_right_pct: Some(acc_r),
                accuracy_left_pct: Some(acc_l),
                accuracy_right_std_pct: sd_r,
                accuracy_left_std_pct: sd_l,
                accuracy_pooled_pct: Some(pooled),
                repeats: Some(if is_elm { config.elm_repeats } else { 1 }),
                train_time_s: Some(m.model.train_time_s()),
                tracking_rmse_mm: t.open_loop.rmse_mm,
                tracking_rmse_true_mm: t.open_loop.rmse_true_mm,
                closed_loop_rmse_mm: t.closed_loop.rmse_mm,
                closed_loop_rmse_true_mm: t.closed_loop.rmse_true_mm,
            }
        })
        .collect();
    let cc_t = &tracking[3];
    methods.push(MethodRow {
        name: "CC-IK".into(),
        hyperparameters: serde_json::Value::Null,
        hyperparameters_summary: "none (closed form)".into(),
        accuracy_right_pct: None,
        accuracy_left_pct: None,
        accuracy_right_std_pct: None,
        accuracy_left_std_pct: None,
        accuracy_pooled_pct: None,
        repeats: None,
        train_time_s: None,
        tracking_rmse_mm: cc_t.open_loop.rmse_mm,
        tracking_rmse_true_mm: cc_t.open_loop.rmse_true_mm,
        closed_loop_rmse_mm: cc_t.closed_loop.rmse_mm,
        closed_loop_rmse_true_mm: cc_t.closed_loop.rmse_true_mm,
    });
    let p = robot.params();
    let table = Table1 {
        seed,
        quick: config.quick,
        dataset: DatasetSummary {
            samples: inputs.n_rows(),
            train: split.train.len(),
            test: split.test.len(),
        },
        sensor_noise_mm: if robot.effects().tracker_noise {
            p.tracker_bias_rms_mm.hypot(p.tracker_jitter_rms_mm)
        } else {
            0.0
        },
        wall_time_s: start_time.elapsed().as_secs_f64(),
        methods,
        robot_state: start.map(StartState::summary),
    };
    let hysteresis = if config.hysteresis {
        progress.begin("hysteresis study", 1);
        let study = if config.quick {
            StudyConfig::quick(seed)
        } else {
            StudyConfig::full(seed)
        };
        let study = study
            .with_learners(&HYSTERESIS_LEARNERS)
            .and_then(|c| hysteresis_study(robot, &c))
            .map_err(Box::new)?;
        progress.advance();
        Some(study)
    } else {
        None
    };
    let stage_times_s = timed.finish();
    Ok(Reproduction {
        stage_times_s,
        config: config.clone(),
        table,
        dataset,
        train_inputs: train_x,
        train_outputs: train_y,
        sweeps,
        learned,
        tracking,
        reference,
        collection_clamped: collected.clamped,
        hysteresis,
    })
}
