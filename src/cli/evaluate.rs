use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::fsutil::{refuse_output_naming_input, write_atomic};
use tendon_ik::learn::uncertainty::{GAUSSIAN_WITHIN_1_STD, GAUSSIAN_WITHIN_2_STD};
use tendon_ik::report::figures::predicted_vs_measured_svg;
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
    /// Also draw, per output, predicted against measured and the error
    /// distribution, as an SVG file (written whole or not at all).
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
}

pub fn run(a: EvaluateArgs) -> anyhow::Result<ExitCode> {
    if let Some(plot) = &a.plot {
        refuse_output_naming_input(plot, &[&a.model, &a.data])?;
    }
    let r = evaluate(&a.model, &a.data)?;
    if let Some(plot) = &a.plot {
        let svg = predicted_vs_measured_svg(&r.measured, &r.predicted, &r.output_columns)?;
        write_atomic(plot, svg.as_bytes())?;
    }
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
    let mut undefined = false;
    for c in &r.output_columns {
        let m = &r.metrics[c];
        let r2 = m.r2.map_or_else(
            || {
                undefined = true;
                "undefined".to_string()
            },
            |v| format!("{v:.5}"),
        );
        writeln!(
            out,
            "{c:>12} {:>12.3} {:>12.5} {:>12.5} {r2:>10}",
            m.accuracy_pct, m.rmse, m.mae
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
    if undefined {
        writeln!(
            out,
            "R2 is undefined where the measured values do not vary (one row, or a constant column)."
        )?;
    }
    if let Some(plot) = &a.plot {
        writeln!(out, "plot: {}", plot.display())?;
    }
    Ok(ExitCode::SUCCESS)
}
