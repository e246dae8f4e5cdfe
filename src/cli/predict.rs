use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::workflow::predict;

use super::common::shown_output;

#[derive(Debug, clap::Args)]
pub struct PredictArgs {
    /// Model file written by `train` (never overwritten: an --out naming it is refused).
    #[arg(long)]
    model: PathBuf,
    /// CSV holding the model's input columns by name (other columns are ignored;
    /// `-`: standard input).
    #[arg(long)]
    input: PathBuf,
    /// Output CSV: the output columns, their standard deviation where the model
    /// has one (`<name>_std`), a `clamped` flag and the novelty of each row
    /// (`-`: standard output).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: PredictArgs) -> anyhow::Result<ExitCode> {
    let r = predict(&a.model, &a.input, &a.out)?;
    eprintln!(
        "predicted {} rows -> {} ({} clamped to the training range of the outputs)",
        r.rows,
        shown_output(&a.out),
        r.clamped_rows
    );
    Ok(ExitCode::SUCCESS)
}
