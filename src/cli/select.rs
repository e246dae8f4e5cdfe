use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::workflow::{SelectConfig, select};

use super::common::{Bars, DataArgs, LwrArgs, parse_range, print_json};

#[derive(Debug, clap::Args)]
pub struct SelectArgs {
    #[command(flatten)]
    data: DataArgs,
    #[command(flatten)]
    lwr: LwrArgs,
    /// Values to try: 1-15, 5:100:5 or 1,2,3 (default: gmr 1-15, knn 1-10, elm 5:100:5,
    /// lwr 4,6,8,12,...,192).
    #[arg(long)]
    range: Option<String>,
    /// ELM: seeds per hidden size, for the mean and spread of the accuracy.
    #[arg(long, default_value_t = 10, allow_negative_numbers = true, value_parser = super::numbers::repeats)]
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
    let mut config = SelectConfig::new(a.data.config()?, a.data.model)
        .repeats(a.repeats)?
        .seed(a.data.seed)
        .lwr(a.lwr.params(a.data.model)?);
    if let Some(r) = &a.range {
        config = config.values(parse_range(r)?)?;
    }
    if let Some(out) = &a.out {
        tendon_ik::fsutil::refuse_output_naming_input(out, &[&a.data.data])?;
        config = config.out(out);
    }
    let bars = Bars::new(a.json);
    let r = select(&config, &bars)?;
    bars.finish();
    if a.json {
        print_json(&r)?;
        return Ok(ExitCode::SUCCESS);
    }
    let s = &r.sweep;
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{} sweep over {} ({}):",
        s.parameter,
        s.points.len(),
        s.criterion
    )?;
    for p in &s.points {
        let acc: Vec<String> = p
            .validation_accuracy_pct
            .iter()
            .map(|v| format!("{v:.2}"))
            .collect();
        let bic = p.bic.map(|b| format!("  BIC {b:.1}")).unwrap_or_default();
        writeln!(
            out,
            "  {:>4}: validation accuracy % [{}]{bic}",
            p.value,
            acc.join(", ")
        )?;
    }
    writeln!(
        out,
        "chose {} = {}; curve -> {}",
        s.parameter, s.best, r.figure
    )?;
    Ok(ExitCode::SUCCESS)
}
