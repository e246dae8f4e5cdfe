use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::experiment::hysteresis::replicates::replicated_study;
use tendon_ik::experiment::hysteresis::{StudyConfig, hysteresis_study};
use tendon_ik::learn::model::History;
use tendon_ik::learn::select::ModelKind;
use tendon_ik::report::hysteresis::{study_markdown, write_study};
use tendon_ik::report::replicates::{replicates_markdown, write_replicates};

use super::common::RobotArgs;

#[derive(Debug, clap::Args)]
pub struct HysteresisArgs {
    /// Folder for hysteresis.md, hysteresis.json and the SVG figures (created if missing).
    #[arg(long, default_value = "results/hysteresis")]
    out: PathBuf,
    /// Seed of the collections, the fits and the tracker sessions.
    #[arg(long, allow_negative_numbers = true, value_parser = super::numbers::seed, default_value_t = 1)]
    seed: u64,
    /// Run the whole study this many times, at seeds --seed, --seed + 1,
    /// ..., each seed's study in `OUT/seed-<seed>/`, and judge the targets on
    /// the ratio of the mean RMSEs over the seeds (`replicates.md`,
    /// `replicates.json`): one seed is one draw of the tracker's bias, which
    /// is larger than the learners' errors.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = super::numbers::replicates)]
    replicates: usize,
    /// A reduced run (less data, smaller models, one scored lap) for smoke tests.
    #[arg(long)]
    quick: bool,
    #[command(flatten)]
    robot: RobotArgs,
    /// History inputs of the history-aware models, one model per flag
    /// (as `train --history` spells them; a `weight=W` is kept, else it is
    /// chosen on held-out rows) [default: direction,lag=5 and
    /// direction,lag=10].
    #[arg(long, value_name = "SPEC", value_parser = parse_history)]
    history: Vec<History>,
    /// Study only these learners (comma-separated: gmr, knn, elm)
    /// [default: all three]; the reversal targets then compare the best of
    /// those studied.
    #[arg(long, value_name = "LEARNERS", value_delimiter = ',')]
    learners: Vec<ModelKind>,
    /// Print the study as one JSON object instead of its Markdown table.
    #[arg(long)]
    json: bool,
}

pub fn run(a: HysteresisArgs) -> anyhow::Result<ExitCode> {
    if let Some(robot) = &a.robot.robot {
        tendon_ik::fsutil::refuse_output_naming_input(&a.out, &[robot.as_path()])?;
    }
    let robot = a.robot.model()?;
    let config = if a.quick {
        StudyConfig::quick(a.seed)
    } else {
        StudyConfig::full(a.seed)
    };
    let config = if a.history.is_empty() {
        config
    } else {
        StudyConfig {
            histories: a.history,
            ..config
        }
    };
    let config = if a.learners.is_empty() {
        config
    } else {
        config.with_learners(&a.learners)?
    };
    let (json, markdown, written, wall_s) = if a.replicates > 1 {
        let r = replicated_study(&robot, &config, a.replicates)?;
        let written = write_replicates(&a.out, &r)?;
        (
            tendon_ik::dataset::json::to_string(&r)?,
            replicates_markdown(&r),
            written.len(),
            r.wall_time_s,
        )
    } else {
        let study = hysteresis_study(&robot, &config)?;
        let written = write_study(&a.out, &study)?;
        (
            tendon_ik::dataset::json::to_string(&study)?,
            study_markdown(&study),
            written.len(),
            study.wall_time_s,
        )
    };
    if a.json {
        outln!("{json}")?;
    } else {
        outln!("{markdown}")?;
        outln!(
            "wrote {written} files to {} in {wall_s:.1} s",
            a.out.display()
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

fn parse_history(s: &str) -> Result<History, String> {
    match History::parse(s) {
        Ok(h) if h.is_none() => Err("a history-aware model needs a history: not none".into()),
        Ok(h) => Ok(h),
        Err(e) => Err(e.to_string()),
    }
}
