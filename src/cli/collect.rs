use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use tendon_ik::dataset::collect::{CollectParams, collect_with};
use tendon_ik::dataset::io::write_csv_to;
use tendon_ik::dataset::protocol::Protocol;
use tendon_ik::fsutil::{Fill, refuse_output_naming_input, write_together_with};
use tendon_ik::robot::{RobotModel, RobotParams, RobotState};

use super::common::{shown_output, summary};

#[derive(Debug, clap::Args)]
pub struct CollectArgs {
    /// Output CSV (written whole or not at all; `-`: standard output).
    #[arg(long)]
    out: PathBuf,
    /// Seeds the tracker session.
    #[arg(long, allow_negative_numbers = true, value_parser = super::numbers::seed, default_value_t = 0)]
    seed: u64,
    /// Number of samples over the protocol [default: the paper's 20,000; another
    /// protocol as many as keep the paper's 32.5 ms sample period].
    #[arg(long, allow_negative_numbers = true, value_parser = super::numbers::samples)]
    samples: Option<usize>,
    /// Which commands to send: paper (the paper's one-way sweep), bidirectional
    /// (each sweep forward and back, at each --speeds), babble (a seeded smooth
    /// random excitation with reversals, its time split over --speeds).
    #[arg(long, default_value = "paper", value_parser = ["paper", "bidirectional", "babble"])]
    protocol: String,
    /// Speeds of the bidirectional and babble protocols, multiples of the paper's
    /// 0.628 rad/s (comma-separated).
    #[arg(
        long,
        allow_negative_numbers = true,
        value_delimiter = ',',
        default_value = "1,2"
    )]
    speeds: Vec<f64>,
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
    #[arg(
        long,
        allow_negative_numbers = true,
        value_name = "MM,...",
        value_delimiter = ','
    )]
    tube_mm: Vec<f64>,
}

/// The robot of `--state FILE` when the file exists, else a new one.
pub(crate) fn initial_state(
    model: &RobotModel,
    seed: u64,
    state: Option<&std::path::Path>,
) -> anyhow::Result<RobotState> {
    refuse_stdio_state(state)?;
    Ok(RobotState::resume_or_new(model, seed, state)?)
}

/// `--state -` read no standard input: a missing file `-` meant a new robot,
/// so a worn robot piped in was silently a new one. A state is read from
/// and written back to one file.
pub(crate) fn refuse_stdio_state(state: Option<&std::path::Path>) -> anyhow::Result<()> {
    if state.is_some_and(tendon_ik::fsutil::is_stdio) {
        anyhow::bail!(
            "--state -: the state is resumed from a file and saved back to it, not read from standard input; give a file name"
        );
    }
    Ok(())
}

pub fn run(args: CollectArgs) -> anyhow::Result<ExitCode> {
    let inputs: Vec<&std::path::Path> = args
        .robot
        .iter()
        .chain(args.state.iter())
        .map(|p| p.as_path())
        .collect();
    refuse_output_naming_input(&args.out, &inputs)?;
    let outputs: Vec<&std::path::Path> = std::iter::once(args.out.as_path())
        .chain(args.state.as_deref())
        .collect();
    super::common::check_outputs(&outputs)?;
    let model = match &args.robot {
        Some(p) => RobotModel::from_toml_file(p)?,
        None => RobotModel::new(RobotParams::default())?,
    };
    let protocol = Protocol::named(&args.protocol, args.speeds.clone())
        .expect("clap accepts only protocol names");
    if protocol == Protocol::Paper && args.speeds != [1.0, 2.0] {
        anyhow::bail!("--speeds shapes the bidirectional and babble protocols, not the paper's");
    }
    let mut params = CollectParams {
        seed: args.seed,
        protocol,
        tube_positions_mm: args.tube_mm.clone(),
        ..CollectParams::default()
    };
    params.protocol.check()?;
    params.samples = args
        .samples
        .unwrap_or_else(|| params.protocol.default_samples(&params));
    params.check()?;
    let mut state = initial_state(&model, args.seed, args.state.as_deref())?;
    let start = Instant::now();
    let out = collect_with(&model, &params, &mut state)?;
    let state_text = match &args.state {
        Some(path) => Some((path.as_path(), state.saved().to_text(path)?)),
        None => None,
    };
    let mut csv = |w: &mut dyn std::io::Write| write_csv_to(w, &out.table.columns, &out.table.data);
    let mut state_bytes = |w: &mut dyn std::io::Write| {
        w.write_all(state_text.as_ref().map_or(&[][..], |(_, t)| t.as_bytes()))
    };
    let mut files: Vec<(&std::path::Path, Fill<'_>)> = vec![(args.out.as_path(), &mut csv)];
    if let Some((path, _)) = &state_text {
        files.push((path, &mut state_bytes));
    }
    write_together_with(&mut files)?;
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
