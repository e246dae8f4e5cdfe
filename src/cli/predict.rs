use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::workflow::{PredictOptions, predict_with};

use super::common::{report_stream, shown_output, write_json};

#[derive(Debug, clap::Args)]
pub struct PredictArgs {
    /// Model file written by `train` (never overwritten: an --out naming it is refused).
    #[arg(long)]
    model: PathBuf,
    /// CSV holding the model's input columns by name (other columns are ignored;
    /// `-`: standard input).
    #[arg(long)]
    input: PathBuf,
    /// Output CSV: the output columns, their standard deviation with --std
    /// (`<name>_std`), a `clamped` flag, the learner's novelty, the calibrated
    /// `novelty` in [0, 1] and, with --novelty-threshold, a `novel` flag
    /// (`-`: standard output).
    #[arg(long)]
    out: PathBuf,
    /// Write `<name>_std`, each output's predictive standard deviation in its
    /// own unit (GMR, KNN, an ELM trained with --ensemble 2 or more).
    #[arg(long, alias = "return-std")]
    std: bool,
    /// Mark (column `novel`) and count the rows whose calibrated novelty is
    /// above this, in [0, 1]: 0.99 flags a query farther from the training
    /// inputs than 99 % of the training points are from their nearest neighbour.
    #[arg(long, allow_negative_numbers = true)]
    novelty_threshold: Option<f64>,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
}

pub fn run(a: PredictArgs) -> anyhow::Result<ExitCode> {
    let options = PredictOptions::default()
        .std(a.std)
        .novelty_threshold(a.novelty_threshold)?;
    let r = predict_with(&a.model, &a.input, &a.out, &options)?;
    if a.json {
        // With `--out -` the predictions are on stdout; the report goes beside it.
        write_json(&mut report_stream(&a.out), &r)?;
        return Ok(ExitCode::SUCCESS);
    }
    let mut err = std::io::stderr().lock();
    writeln!(
        err,
        "predicted {} rows -> {} ({} clamped to the training range of the outputs)",
        r.rows,
        shown_output(&a.out),
        r.clamped_rows
    )?;
    if let (Some(t), Some(n)) = (r.novelty_threshold, r.novel_rows) {
        writeln!(
            err,
            "  {n} of {} rows beyond novelty {t} (marked 1 in column `novel`)",
            r.rows
        )?;
    }
    Ok(ExitCode::SUCCESS)
}
