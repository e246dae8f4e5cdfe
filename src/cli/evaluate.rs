use std::path::PathBuf;
use std::process::ExitCode;

use serde_json::json;
use tendon_ik::dataset::io::read_csv;
use tendon_ik::learn::metrics::score;
use tendon_ik::learn::model::IkModel;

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
    let model = IkModel::load(&a.model)?;
    let table = read_csv(&a.data)?;
    let x = table.select(&model.input_columns)?;
    let y = table.select(&model.output_columns)?;
    let (pred, clamped) = model.predict_batch(&x)?;
    let metrics = score(&y, &pred, &model.output_scaler);
    if a.json {
        print_json(&json!({
            "model": model.kind(),
            "hyperparameters": model.hyperparameters,
            "rows": x.n_rows(),
            "clamped_rows": clamped,
            "metrics": model.output_columns.iter().zip(&metrics)
                .map(|(c, m)| (c.clone(), json!(m))).collect::<serde_json::Map<_, _>>(),
        }))?;
    } else {
        outln!(
            "{} model on {} rows of {} ({} predictions clamped to the training range)",
            model.kind(),
            x.n_rows(),
            a.data.display(),
            clamped
        );
        outln!(
            "{:>12} {:>12} {:>12} {:>12} {:>10}",
            "output",
            "accuracy %",
            "RMSE",
            "MAE",
            "R2"
        );
        for (c, m) in model.output_columns.iter().zip(&metrics) {
            outln!(
                "{c:>12} {:>12.3} {:>12.5} {:>12.5} {:>10.5}",
                m.accuracy_pct,
                m.rmse,
                m.mae,
                m.r2
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
