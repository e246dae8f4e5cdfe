use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use tendon_ik::dataset::collect::{CollectParams, collect_with};
use tendon_ik::dataset::io::write_csv;
use tendon_ik::fsutil::refuse_output_naming_input;
use tendon_ik::robot::{RobotModel, RobotParams, RobotState, SavedState};

use super::common::{shown_output, summary};

#[derive(Debug, clap::Args)]
pub struct CollectArgs {
    /// Output CSV (written whole or not at all; `-`: standard output).
    #[arg(long)]
    out: PathBuf,
    /// Seeds the tracker session.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Number of samples over the protocol (paper: 20,000).
    #[arg(long, default_value_t = 20_000)]
    samples: usize,
    /// Robot description (TOML); the paper's robot when absent.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// The robot's state over runs (creep, wear, actuator history; JSON, or
    /// TOML by a `.toml` name): resumed from FILE when it exists, and FILE
    /// replaced by the state the run leaves, only once the data is written.
    #[arg(long, value_name = "FILE")]
    state: Option<PathBuf>,
    /// Repeat the protocol at these constraint tube positions (mm into the
    /// section, comma-separated); the robot's own position when absent.
    #[arg(long, value_name = "MM,...", value_delimiter = ',')]
    tube_mm: Vec<f64>,
}

/// The robot of `--state FILE` when the file exists, else a new one.
pub(crate) fn initial_state(
    model: &RobotModel,
    seed: u64,
    state: Option<&std::path::Path>,
) -> anyhow::Result<RobotState> {
    Ok(match state {
        Some(path) if path.exists() => {
            RobotState::resume(model, seed, &SavedState::load(path)?, path)?
        }
        _ => RobotState::new(model, seed),
    })
}

pub fn run(args: CollectArgs) -> anyhow::Result<ExitCode> {
    let inputs: Vec<&std::path::Path> = args
        .robot
        .iter()
        .chain(args.state.iter())
        .map(|p| p.as_path())
        .collect();
    refuse_output_naming_input(&args.out, &inputs)?;
    let model = match &args.robot {
        Some(p) => RobotModel::from_toml_file(p)?,
        None => RobotModel::new(RobotParams::default())?,
    };
    let params = CollectParams {
        samples: args.samples,
        seed: args.seed,
        tube_positions_mm: args.tube_mm.clone(),
        ..CollectParams::default()
    };
    params.check()?;
    let mut state = initial_state(&model, args.seed, args.state.as_deref())?;
    let start = Instant::now();
    let out = collect_with(&model, &params, &mut state)?;
    write_csv(&args.out, &out.table)?;
    if let Some(path) = &args.state {
        state.saved().save(path)?;
    }
    summary(
        &args.out,
        format_args!(
            "collect: {} rows to {} (sample period {:.4} s), {} clamped commands, {} settling steps, {:.1} h of use, {:.2} s wall time",
            out.table.n_rows(),
            shown_output(&args.out),
            out.sample_period_s,
            out.clamped,
            out.settle_steps,
            state.elapsed_s() / 3600.0,
            start.elapsed().as_secs_f64()
        ),
    )?;
    Ok(ExitCode::SUCCESS)
}
