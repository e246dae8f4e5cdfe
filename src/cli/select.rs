use std::path::PathBuf;
use std::process::ExitCode;

use serde_json::json;
use tendon_ik::dataset::split::train_test_split;
use tendon_ik::fsutil::write_atomic;
use tendon_ik::learn::select::{ModelKind, SweepData, sweep};
use tendon_ik::report::selection::selection_svg;

use super::common::{DEFAULT_INPUTS, DEFAULT_OUTPUTS, load_xy, parse_range, print_json, progress};

#[derive(Debug, clap::Args)]
pub struct SelectArgs {
    /// CSV with a header; inputs and outputs are chosen by column name.
    #[arg(long)]
    data: PathBuf,
    /// Learner to sweep: gmr (components, by BIC), knn (k) or elm (hidden size).
    #[arg(long)]
    model: ModelKind,
    #[arg(long, default_value = DEFAULT_INPUTS)]
    inputs: String,
    #[arg(long, default_value = DEFAULT_OUTPUTS)]
    outputs: String,
    /// Values to try: 1-15, 5:100:5 or 1,2,3 (default: gmr 1-15, knn 1-10, elm 5:100:5).
    #[arg(long)]
    range: Option<String>,
    /// ELM: seeds per hidden size, for the mean and spread of the accuracy.
    #[arg(long, default_value_t = 10)]
    repeats: usize,
    /// Seed of the 90/10 split and of every fit.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Drop exact duplicate rows instead of refusing the file.
    #[arg(long)]
    dedup: bool,
    /// Where to draw the selection curve (default: select_<model>.svg).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the sweep as one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(a: SelectArgs) -> anyhow::Result<ExitCode> {
    let values = match &a.range {
        Some(r) => parse_range(r)?,
        None => a.model.default_range(),
    };
    if a.repeats == 0 {
        anyhow::bail!("--repeats must be at least 1");
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("select_{}.svg", a.model.parameter())));
    let xy = load_xy(&a.data, &a.inputs, &a.outputs, a.dedup)?;
    let split = train_test_split(xy.inputs.n_rows(), 0.1, a.seed);
    let (tx, ty) = (
        xy.inputs.select_rows(&split.train),
        xy.outputs.select_rows(&split.train),
    );
    let (vx, vy) = (
        xy.inputs.select_rows(&split.test),
        xy.outputs.select_rows(&split.test),
    );
    let repeats = if a.model == ModelKind::Elm {
        a.repeats
    } else {
        1
    };
    let pb = progress((values.len() * repeats) as u64, "sweeping", a.json);
    let s = sweep(
        a.model,
        &values,
        repeats,
        a.seed,
        &SweepData {
            train_inputs: &tx,
            train_outputs: &ty,
            val_inputs: &vx,
            val_outputs: &vy,
            input_columns: &xy.input_columns,
            output_columns: &xy.output_columns,
        },
        &|| pb.inc(1),
    )?;
    pb.finish_and_clear();
    let svg = selection_svg(&s, &xy.output_columns)?;
    write_atomic(&out, svg.as_bytes())?;
    if a.json {
        print_json(&json!({ "sweep": s, "figure": out.display().to_string() }))?;
    } else {
        println!(
            "{} sweep over {} ({}):",
            a.model.parameter(),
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
            println!(
                "  {:>4}: validation accuracy % [{}]{bic}",
                p.value,
                acc.join(", ")
            );
        }
        println!(
            "chose {} = {}; curve -> {}",
            s.parameter,
            s.best,
            out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
