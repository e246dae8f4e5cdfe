use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::experiment::reproduce::{ReproduceConfig, StartState, reproduce_from};
use tendon_ik::report::results::{prepare_output_dir, refuse_input_inside, write_reproduction};
use tendon_ik::report::table::table1_markdown;
use tendon_ik::robot::{RobotModel, RobotParams, SavedState};

use super::common::Bars;

#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {
    /// Folder for table1.md, table1.json, report.html and figures/.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Seed of the collection, the split, every fit and the tracker sessions.
    #[arg(long, allow_negative_numbers = true, value_parser = super::numbers::seed, default_value_t = 1)]
    seed: u64,
    /// A reduced run (fewer samples, narrower sweeps, fewer ELM seeds, one lap) for smoke tests.
    #[arg(long)]
    quick: bool,
    /// Robot description (TOML); the paper's robot when absent.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// A used robot: the state `collect --state` or `track --state` saved
    /// (creep, friction wander, actuator history; JSON, or TOML by a `.toml`
    /// name). The collection and every tracking run start from it, and the
    /// report names it. It is an input only: reproduce never writes it. A new
    /// robot when absent.
    #[arg(long, value_name = "FILE")]
    state: Option<PathBuf>,
    /// The report's section beyond the paper, the hysteresis study of KNN
    /// and the ELM (static against history-aware on circles both ways, a
    /// figure eight and lines; it runs longer than the paper's pipeline):
    /// `auto` runs it except with --quick, `on` also with --quick (its
    /// quick study), `off` never.
    #[arg(long, value_enum, default_value_t = Section::Auto)]
    hysteresis: Section,
    /// No progress bars (they go to stderr and are hidden off a terminal anyway).
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Section {
    Auto,
    On,
    Off,
}

pub fn run(a: ReproduceArgs) -> anyhow::Result<ExitCode> {
    if let Some(robot) = &a.robot {
        refuse_input_inside(&a.out, "--robot", robot)?;
    }
    super::collect::refuse_stdio_state(a.state.as_deref())?;
    if let Some(state) = &a.state {
        refuse_input_inside(&a.out, "--state", state)?;
    }
    // Fail on an unwritable folder before minutes of work, not after.
    prepare_output_dir(&a.out)?;
    let robot = match &a.robot {
        Some(p) => RobotModel::from_toml_file(p)?,
        None => RobotModel::new(RobotParams::default())?,
    };
    let start = match &a.state {
        Some(path) => Some(StartState {
            saved: SavedState::load(path)?,
            path: path.clone(),
        }),
        None => None,
    };
    let mut config = if a.quick {
        ReproduceConfig::quick(a.seed)
    } else {
        ReproduceConfig::paper(a.seed)
    };
    match a.hysteresis {
        Section::Auto => {}
        Section::On => config.hysteresis = true,
        Section::Off => config.hysteresis = false,
    }
    let bars = Bars::new(a.quiet);
    let r = reproduce_from(&robot, start.as_ref(), &config, &bars)?;
    bars.finish();
    let written = write_reproduction(&a.out, &r, &robot)?;
    outln!("{}", table1_markdown(&r.table))?;
    let stages: Vec<String> = r
        .stage_times_s
        .iter()
        .map(|(n, t)| format!("{n} {t:.1} s"))
        .collect();
    outln!("stages: {}", stages.join(", "))?;
    outln!(
        "wrote {} files to {} (report: {})",
        written.len(),
        a.out.display(),
        a.out.join("report.html").display()
    )?;
    Ok(ExitCode::SUCCESS)
}
