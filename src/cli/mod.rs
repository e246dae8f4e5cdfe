//! Command-line front end: a clap-derive [`Cli`] per subcommand, each turned into
//! the library's validated configuration in its own file.

/// `println!` that returns the `io::Result` of the write instead of panicking:
/// `outln!(...)?` hands a closed stdout (`tendon-ik ... | head`) up to `main`,
/// which ends quietly on a broken pipe.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
    }};
}

mod collect;
mod common;
mod evaluate;
mod hysteresis;
mod numbers;
mod plot_dataset;
mod predict;
mod reproduce;
mod select;
mod track;
mod train;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Learn the inverse kinematics of tendon-driven surgical manipulators from data.
#[derive(Debug, Parser)]
#[command(name = "tendon-ik", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the paper's data-collection protocol on the virtual robot and write a CSV.
    Collect(collect::CollectArgs),
    /// Draw a collected dataset (the paper's Figure 3) as SVG.
    PlotDataset(plot_dataset::PlotDatasetArgs),
    /// Track the paper's circle or another trajectory on the virtual robot with a learned model or CC-IK.
    Track(track::TrackArgs),
    /// Fit GMR, KNN regression, an ELM or locally weighted regression and save the model file.
    Train(train::TrainArgs),
    /// Predict outputs for every row of a CSV with a saved model.
    Predict(predict::PredictArgs),
    /// Score a saved model on a CSV that holds its input and output columns.
    Evaluate(evaluate::EvaluateArgs),
    /// Sweep a learner's hyperparameter and draw the selection curve.
    Select(select::SelectArgs),
    /// Reproduce the paper end to end: Table 1, the figures and the tracking experiments.
    Reproduce(reproduce::ReproduceArgs),
    /// Hysteresis study: every learner static and with history, tracked on circles both ways, a figure eight and lines.
    HysteresisStudy(hysteresis::HysteresisArgs),
}

/// Parses the command line and runs the subcommand.
pub fn run() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Command::Collect(a) => collect::run(a),
        Command::PlotDataset(a) => plot_dataset::run(a),
        Command::Track(a) => track::run(a),
        Command::Train(a) => train::run(a),
        Command::Predict(a) => predict::run(a),
        Command::Evaluate(a) => evaluate::run(a),
        Command::Select(a) => select::run(a),
        Command::Reproduce(a) => reproduce::run(a),
        Command::HysteresisStudy(a) => hysteresis::run(a),
    }
}
