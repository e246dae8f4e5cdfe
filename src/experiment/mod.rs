//! The paper's experiments end to end (section 4): collect, preprocess, split,
//! select, train, score, track open and closed loop, and Table 1.

pub mod hysteresis;
pub mod reproduce;

use serde::{Deserialize, Serialize};

/// Rows and split sizes of the dataset the run used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetSummary {
    pub samples: usize,
    pub train: usize,
    pub test: usize,
}

/// One row of Table 1. A field that does not apply (CC-IK has no training) is `None`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodRow {
    /// "GMR", "KNNR", "ELM" or "CC-IK".
    pub name: String,
    /// The full hyperparameters as the model file stores them (null for CC-IK).
    pub hyperparameters: serde_json::Value,
    /// The same, short and readable ("K = 9", "k = 2, distance-weighted").
    pub hyperparameters_summary: String,
    pub accuracy_right_pct: Option<f64>,
    pub accuracy_left_pct: Option<f64>,
    /// ELM: the spread (standard deviation) of the accuracies over repeated seeds.
    pub accuracy_right_std_pct: Option<f64>,
    pub accuracy_left_std_pct: Option<f64>,
    /// One accuracy over both outputs (one RMSE over both normalised
    /// commands): how the paper's single ELM figure is read (docs/METRICS.md).
    pub accuracy_pooled_pct: Option<f64>,
    /// How many seeds the accuracy averages over (the training time is the
    /// one fit of the model that is tracked).
    pub repeats: Option<usize>,
    pub train_time_s: Option<f64>,
    pub tracking_rmse_mm: f64,
    pub tracking_rmse_true_mm: f64,
    pub closed_loop_rmse_mm: f64,
    pub closed_loop_rmse_true_mm: f64,
}

/// Table 1 as `results/table1.json` holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table1 {
    pub seed: u64,
    pub quick: bool,
    pub dataset: DatasetSummary,
    pub sensor_noise_mm: f64,
    pub wall_time_s: f64,
    pub methods: Vec<MethodRow>,
    /// The used robot's state the run started from (`reproduce --state`);
    /// absent for a new robot, so a new robot's table is as before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot_state: Option<StateSummary>,
}

/// Which saved robot state a run started from, so a used robot's Table 1
/// reads differently from a new robot's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateSummary {
    /// The state file as given.
    pub path: String,
    /// Length each tendon (0, 90, 180, 270 degrees) had gained by creep and
    /// wear at the start, mm.
    pub creep_mm: [f64; 4],
    /// Simulated time of use before the run, s.
    pub elapsed_s: f64,
}

/// The paper's Table 1, for the column marked as the paper's.
pub struct PaperRow {
    pub name: &'static str,
    pub accuracy_left_pct: Option<f64>,
    pub accuracy_right_pct: Option<f64>,
    pub train_time_s: Option<f64>,
    pub tracking_rmse_mm: f64,
}

/// Xu et al. 2016, Table 1 (the tracking RMSE of 2-NNR is 2.1527 mm in the table
/// and 2.1275 mm in the abstract; the table's figure is used).
pub const PAPER_TABLE1: [PaperRow; 4] = [
    PaperRow {
        name: "GMR",
        accuracy_left_pct: Some(87.39),
        accuracy_right_pct: Some(95.04),
        train_time_s: Some(0.9157),
        tracking_rmse_mm: 2.5556,
    },
    PaperRow {
        name: "KNNR",
        accuracy_left_pct: Some(90.4957),
        accuracy_right_pct: Some(95.9142),
        train_time_s: Some(0.0288),
        tracking_rmse_mm: 2.1527,
    },
    PaperRow {
        name: "ELM",
        accuracy_left_pct: Some(98.2),
        accuracy_right_pct: Some(98.2),
        train_time_s: Some(0.358),
        tracking_rmse_mm: 2.3277,
    },
    PaperRow {
        name: "CC-IK",
        accuracy_left_pct: None,
        accuracy_right_pct: None,
        train_time_s: None,
        tracking_rmse_mm: 8.3359,
    },
];
