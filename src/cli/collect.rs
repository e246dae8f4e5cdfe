use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use tendon_ik::dataset::collect::{CollectParams, collect};
use tendon_ik::dataset::io::write_csv;
use tendon_ik::fsutil::refuse_output_naming_input;
use tendon_ik::robot::{RobotModel, RobotParams};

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
}

pub fn run(args: CollectArgs) -> anyhow::Result<ExitCode> {
    refuse_output_naming_input(&args.out, args.robot.as_slice())?;
    let model = match &args.robot {
        Some(p) => RobotModel::from_toml_file(p)?,
        None => RobotModel::new(RobotParams::default())?,
    };
    let params = CollectParams {
        samples: args.samples,
        seed: args.seed,
        ..CollectParams::default()
    };
    params.check()?;
    let start = Instant::now();
    let out = collect(&model, &params)?;
    write_csv(&args.out, &out.table)?;
    summary(
        &args.out,
        format_args!(
            "collect: {} rows to {} (sample period {:.4} s), {} clamped commands, {:.2} s wall time",
            out.table.n_rows(),
            shown_output(&args.out),
            out.sample_period_s,
            out.clamped,
            start.elapsed().as_secs_f64()
        ),
    )?;
    Ok(ExitCode::SUCCESS)
}
