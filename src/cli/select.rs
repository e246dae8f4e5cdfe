use std::path::PathBuf;
use std::process::ExitCode;

use serde_json::json;
use tendon_ik::fsutil::write_atomic;

use tendon_ik::report::selection::selection_svg;

use super::common::{DataArgs, parse_range, print_json};

#[derive(Debug, clap::Args)]
pub struct SelectArgs {
    #[command(flatten)]
    data: DataArgs,
    /// Values to try: 1-15, 5:100:5 or 1,2,3 (default: gmr 1-15, knn 1-10, elm 5:100:5).
    #[arg(long)]
    range: Option<String>,
    /// ELM: seeds per hidden size, for the mean and spread of the accuracy.
    #[arg(long, default_value_t = 10)]
    repeats: usize,
    /// Where to draw the selection curve (default: select_components.svg,
    /// select_k.svg or select_hidden.svg, after the swept parameter).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the sweep as one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(a: SelectArgs) -> anyhow::Result<ExitCode> {
    let values = match &a.range {
        Some(r) => parse_range(r)?,
        None => a.data.model.default_range(),
    };
    if a.repeats == 0 {
        anyhow::bail!("--repeats must be at least 1");
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("select_{}.svg", a.data.model.parameter())));
    let xy = a.data.load()?;
    let s = a.data.sweep(&values, a.repeats, &xy, a.data.seed, a.json)?;
    let svg = selection_svg(&s, &xy.output_columns)?;
    write_atomic(&out, svg.as_bytes())?;
    if a.json {
        print_json(&json!({ "sweep": s, "figure": out.display().to_string() }))?;
    } else {
        outln!(
            "{} sweep over {} ({}):",
            a.data.model.parameter(),
            values.len(),
            s.criterion
        );
        for p in &s.points {
            let acc: Vec<String> = p
                .validation_accuracy_pct
                .iter()
                .map(|v| format!("{v:.2}"))
                .collect();
            let bic = p.bic.map(|b| format!("  BIC {b:.1}")).unwrap_or_default();
            outln!(
                "  {:>4}: validation accuracy % [{}]{bic}",
                p.value,
                acc.join(", ")
            );
        }
        outln!(
            "chose {} = {}; curve -> {}",
            s.parameter,
            s.best,
            out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
