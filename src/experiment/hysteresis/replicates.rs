//! The study repeated at several seeds, and its targets over them.
//!
//! One seed is one draw of everything random in the study: the collections'
//! tracker session (its bias and the field's distortion), the jitter, the
//! robot's friction wander and the fits. The tracker's systematic error is
//! larger than the learners' own errors, and a learner's error can point
//! with it or against it, so one seed's ratio of true-tip RMSEs says as much
//! about that draw as about the learner. The replicated study runs the
//! whole study at consecutive seeds and judges each target on the ratio of
//! the mean RMSEs over them, beside every seed's own ratio.

use std::time::Instant;

use serde::Serialize;

use super::{
    HysteresisStudy, StudyConfig, StudyError, StudyRow, StudyTrajectory, hysteresis_study, targets,
};
use crate::robot::RobotModel;

/// One row of the study (one model, one loop) averaged over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeanRow {
    pub learner: &'static str,
    pub data: &'static str,
    /// The history as the study asked for it ([`StudyRow::spec`]); each
    /// seed chose its own weight (`histories`).
    pub history: String,
    pub closed_loop: bool,
    /// Per seed, the hyperparameters chosen.
    pub hyperparameters: Vec<String>,
    /// Per seed, the history chosen (with its weight).
    pub histories: Vec<String>,
    /// Per trajectory, the mean over the seeds of the true-tip RMSE, mm.
    pub rmse_true_mm: Vec<f64>,
    /// Per trajectory, the mean over the seeds of the reading's RMSE, mm.
    pub rmse_reading_mm: Vec<f64>,
}

/// One of the targets over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplicatedTarget {
    pub what: String,
    /// The ratio of the mean RMSEs over the seeds: the verdict's figure.
    pub ratio: f64,
    pub limit: f64,
    pub met: bool,
    /// Each seed's own ratio, in the order of `seeds`.
    pub per_seed: Vec<f64>,
    /// How many seeds met the target on their own.
    pub met_in: usize,
}

/// The study at every seed of `seeds`, averaged; serialised by
/// `hysteresis-study --replicates N --json`.
#[derive(Debug, Clone, Serialize)]
pub struct ReplicatedStudy {
    pub seeds: Vec<u64>,
    /// The robot's effects that were switched off, as every seed's study
    /// has them ([`HysteresisStudy::effects_off`]).
    pub effects_off: Vec<&'static str>,
    pub trajectories: Vec<StudyTrajectory>,
    /// Per trajectory, the mean over the seeds of the tracker's systematic
    /// error along it ([`super::tracker_offset_mm`]), mm.
    pub tracker_offset_mm: Vec<f64>,
    pub rows: Vec<MeanRow>,
    pub targets: Vec<ReplicatedTarget>,
    pub wall_time_s: f64,
    /// Every seed's own study, written to its own folder.
    #[serde(skip)]
    pub studies: Vec<HysteresisStudy>,
}

/// The most replicates one run takes (`hysteresis-study --replicates`): each
/// is a whole study of minutes.
pub const MAX_REPLICATES: usize = 100;

/// Runs the study of `cfg` at seeds `cfg.seed`, `cfg.seed + 1`, ... (`n` of
/// them, at least one) and averages it ([`average`]).
pub fn replicated_study(
    robot: &RobotModel,
    cfg: &StudyConfig,
    n: usize,
) -> Result<ReplicatedStudy, StudyError> {
    let start = Instant::now();
    // Refused before any study runs, not after the first has taken minutes.
    let last = cfg
        .seed
        .checked_add(n.max(1) as u64 - 1)
        .ok_or(StudyError::SeedOverflow {
            seed: cfg.seed,
            replicates: n,
        })?;
    let studies = (cfg.seed..=last)
        .map(|seed| {
            hysteresis_study(
                robot,
                &StudyConfig {
                    seed,
                    ..cfg.clone()
                },
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut r = average(studies);
    r.wall_time_s = start.elapsed().as_secs_f64();
    Ok(r)
}

fn mean(studies: &[HysteresisStudy], value: impl Fn(&HysteresisStudy) -> &[f64]) -> Vec<f64> {
    let n = studies.len() as f64;
    let mut sum = vec![0.0; value(&studies[0]).len()];
    for s in studies {
        for (a, v) in sum.iter_mut().zip(value(s)) {
            *a += v;
        }
    }
    sum.into_iter().map(|a| a / n).collect()
}

/// The studies' rows averaged per row and trajectory, and the targets on
/// the averages. The studies are runs of one configuration at different
/// seeds (at least one), so their rows, trajectories and targets line up.
pub fn average(studies: Vec<HysteresisStudy>) -> ReplicatedStudy {
    assert!(!studies.is_empty(), "average needs at least one study");
    let first = &studies[0];
    let mean_rows: Vec<StudyRow> = (0..first.rows.len())
        .map(|i| {
            let row = &first.rows[i];
            debug_assert!(studies.iter().all(|s| s.rows[i].spec == row.spec
                && s.rows[i].learner == row.learner
                && s.rows[i].closed_loop == row.closed_loop));
            StudyRow {
                history: row.spec.clone(),
                rmse_true_mm: mean(&studies, |s| &s.rows[i].rmse_true_mm),
                rmse_mm: mean(&studies, |s| &s.rows[i].rmse_mm),
                rmse_reading_mm: mean(&studies, |s| &s.rows[i].rmse_reading_mm),
                ..row.clone()
            }
        })
        .collect();
    let mut learners: Vec<&'static str> = Vec::new();
    for r in &first.rows {
        if !learners.contains(&r.learner) {
            learners.push(r.learner);
        }
    }
    let checks = targets(&mean_rows, &first.trajectories, &learners);
    let targets = checks
        .into_iter()
        .enumerate()
        .map(|(i, t)| {
            let per_seed: Vec<f64> = studies.iter().map(|s| s.targets[i].ratio).collect();
            ReplicatedTarget {
                met_in: studies.iter().filter(|s| s.targets[i].met).count(),
                per_seed,
                what: t.what,
                ratio: t.ratio,
                limit: t.limit,
                met: t.met,
            }
        })
        .collect();
    let rows = mean_rows
        .into_iter()
        .enumerate()
        .map(|(i, r)| MeanRow {
            learner: r.learner,
            data: r.data,
            history: r.history,
            closed_loop: r.closed_loop,
            hyperparameters: studies
                .iter()
                .map(|s| s.rows[i].hyperparameters.clone())
                .collect(),
            histories: studies.iter().map(|s| s.rows[i].history.clone()).collect(),
            rmse_true_mm: r.rmse_true_mm,
            rmse_reading_mm: r.rmse_reading_mm,
        })
        .collect();
    ReplicatedStudy {
        seeds: studies.iter().map(|s| s.seed).collect(),
        effects_off: first.effects_off.clone(),
        trajectories: first.trajectories.clone(),
        tracker_offset_mm: mean(&studies, |s| &s.tracker_offset_mm),
        rows,
        targets,
        wall_time_s: studies.iter().map(|s| s.wall_time_s).sum(),
        studies,
    }
}

#[cfg(test)]
mod tests {
    use super::super::{StudyRow, no_choice, trajectory};
    use super::*;

    fn row(
        learner: &'static str,
        data: &'static str,
        chosen: &str,
        spec: &str,
        v: [f64; 2],
    ) -> StudyRow {
        StudyRow {
            learner,
            hyperparameters: format!("k = {}", v[0]),
            data,
            history: chosen.into(),
            spec: spec.into(),
            validation: no_choice(),
            closed_loop: false,
            rmse_true_mm: v.to_vec(),
            rmse_mm: v.to_vec(),
            rmse_reading_mm: v.iter().map(|x| x / 2.0).collect(),
        }
    }

    fn study(seed: u64, history_weight: &str, h: [f64; 2], s: [f64; 2]) -> HysteresisStudy {
        let trajectories = vec![
            trajectory("circle", "circle", 1.0, false),
            trajectory("circle-cw", "circle-cw", 1.0, false),
        ];
        let rows = vec![
            row("KNNR", "paper", "none", "none", s),
            row("KNNR", "both-ways", history_weight, "direction,lag=5", h),
        ];
        HysteresisStudy {
            seed,
            quick: true,
            paper_rows: 1,
            both_ways_rows: 1,
            paper_in_both_ways: true,
            effects_off: vec!["gravity"],
            targets: targets(&rows, &trajectories, &["KNNR"]),
            trajectories,
            tracker_offset_mm: vec![seed as f64, 1.0],
            rows,
            loops: Vec::new(),
            reversal_runs: Vec::new(),
            wall_time_s: 1.0,
        }
    }

    #[test]
    fn targets_are_judged_on_the_ratio_of_the_means_beside_each_seeds_own() {
        // Seed 1: the history model's directions 1.0 and 2.0 (ratio 2, not
        // met); seed 2: 3.0 and 2.0 (1.5, not met). Means 2.0 and 2.0: met.
        let r = average(vec![
            study(1, "direction,lag=5,weight=2", [1.0, 2.0], [1.0, 4.0]),
            study(2, "direction,lag=5,weight=4", [3.0, 2.0], [2.0, 4.0]),
        ]);
        assert_eq!(r.seeds, [1, 2]);
        assert_eq!(r.effects_off, ["gravity"]);
        assert_eq!(r.tracker_offset_mm, [1.5, 1.0]);
        let h = &r.rows[1];
        assert_eq!(h.history, "direction,lag=5");
        assert_eq!(
            h.histories,
            ["direction,lag=5,weight=2", "direction,lag=5,weight=4"]
        );
        assert_eq!(h.hyperparameters, ["k = 1", "k = 3"]);
        assert_eq!(h.rmse_true_mm, [2.0, 2.0]);
        assert_eq!(h.rmse_reading_mm, [1.0, 1.0]);
        let dir = &r.targets[0];
        assert_eq!(
            dir.what,
            "KNNR history direction,lag=5: worse / better circle direction, paper speed"
        );
        assert_eq!(dir.per_seed, [2.0, 1.5]);
        assert_eq!((dir.ratio, dir.met, dir.met_in), (1.0, true, 0));
        // The paper's circle against the static model: 1 / 1 and 3 / 2 per
        // seed, 2 / 1.5 on the means.
        let paper = r
            .targets
            .iter()
            .find(|t| {
                t.what.contains("static (paper data), paper's circle") && !t.what.contains("frame")
            })
            .unwrap();
        assert_eq!(paper.per_seed, [1.0, 1.5]);
        assert!((paper.ratio - 2.0 / 1.5).abs() < 1e-15);
        assert_eq!((paper.met, paper.met_in), (false, 1));
        assert_eq!(r.targets.len(), r.studies[0].targets.len());
    }

    #[test]
    fn seeds_past_the_largest_are_refused_before_any_study_runs() {
        let robot = RobotModel::new(crate::robot::RobotParams::default()).unwrap();
        // A study of this configuration fails at once in its collection: were
        // the first replicate run, that error would come back instead.
        let cfg = StudyConfig {
            paper_samples: 0,
            ..StudyConfig::quick(u64::MAX - 1)
        };
        assert!(hysteresis_study(&robot, &cfg).is_err());
        match replicated_study(&robot, &cfg, 3) {
            Err(StudyError::SeedOverflow { seed, replicates }) => {
                assert_eq!((seed, replicates), (u64::MAX - 1, 3));
            }
            other => panic!("expected the seeds refused, got {other:?}"),
        }
    }
}
