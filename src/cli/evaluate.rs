use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::learn::uncertainty::{GAUSSIAN_WITHIN_1_STD, GAUSSIAN_WITHIN_2_STD};
use tendon_ik::workflow::evaluate;

use super::common::print_json;

#[derive(Debug, clap::Args)]
pub struct EvaluateArgs {
    /// Model file written by `train`.
    #[arg(long)]
    model: PathBuf,
    /// CSV holding the model's input and output columns by name.
    #[arg(long)]
    data: PathBuf,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(a: EvaluateArgs) -> anyhow::Result<ExitCode> {
    let r = evaluate(&a.model, &a.data)?;
    if a.json {
        print_json(&r)?;
        return Ok(ExitCode::SUCCESS);
    }
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{} model on {} rows of {} ({} predictions clamped to the training range)",
        r.model,
        r.rows,
        a.data.display(),
        r.clamped_rows
    )?;
    writeln!(
        out,
        "{:>12} {:>12} {:>12} {:>12} {:>10}",
        "output", "accuracy %", "RMSE", "MAE", "R2"
    )?;
    for c in &r.output_columns {
        let m = &r.metrics[c];
        writeln!(
            out,
            "{c:>12} {:>12.3} {:>12.5} {:>12.5} {:>10.5}",
            m.accuracy_pct, m.rmse, m.mae, m.r2
        )?;
    }
    if let Some(cov) = &r.std_coverage {
        writeln!(
            out,
            "predicted standard deviation: share of errors within 1 and 2 std ({:.1} % and {:.1} % if calibrated)",
            100.0 * GAUSSIAN_WITHIN_1_STD,
            100.0 * GAUSSIAN_WITHIN_2_STD
        )?;
        writeln!(
            out,
            "{:>12} {:>12} {:>12} {:>12} {:>12}",
            "output", "within 1 %", "within 2 %", "mean std", "RMSE"
        )?;
        for c in &r.output_columns {
            let v = &cov[c];
            writeln!(
                out,
                "{c:>12} {:>12.1} {:>12.1} {:>12.5} {:>12.5}",
                100.0 * v.within_1_std,
                100.0 * v.within_2_std,
                v.mean_std,
                v.rmse
            )?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
