use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use serde_json::json;
use tendon_ik::dataset::split::train_test_split;
use tendon_ik::learn::metrics::score;
use tendon_ik::learn::model::IkModel;
use tendon_ik::learn::select::ModelKind;

use super::common::{DataArgs, Xy, print_json};

#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    #[command(flatten)]
    data: DataArgs,
    /// GMR: number of Gaussian components (chosen by BIC when absent).
    #[arg(long, conflicts_with_all = ["k", "hidden"])]
    components: Option<usize>,
    /// KNN: number of neighbours (chosen on a validation split when absent).
    #[arg(long, conflicts_with_all = ["components", "hidden"])]
    k: Option<usize>,
    /// ELM: number of hidden neurons (chosen by a sweep when absent).
    #[arg(long, conflicts_with_all = ["components", "k"])]
    hidden: Option<usize>,
    /// Fraction of rows held out for the reported test scores (0 keeps all rows for training).
    #[arg(long, default_value_t = 0.1)]
    test_fraction: f64,
    /// Where to write the model file (JSON).
    #[arg(long)]
    out: PathBuf,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
}

pub fn run(a: TrainArgs) -> anyhow::Result<ExitCode> {
    if !(0.0..0.9).contains(&a.test_fraction) {
        anyhow::bail!("--test-fraction {} is outside [0, 0.9)", a.test_fraction);
    }
    let xy = a.data.load()?;
    let split = train_test_split(xy.inputs.n_rows(), a.test_fraction, a.data.seed);
    let (train_x, train_y) = (
        xy.inputs.select_rows(&split.train),
        xy.outputs.select_rows(&split.train),
    );
    let given = match a.data.model {
        ModelKind::Gmr => a.components,
        ModelKind::Knn => a.k,
        ModelKind::Elm => a.hidden,
    };
    let other_given = a.components.or(a.k).or(a.hidden).is_some() && given.is_none();
    if other_given {
        anyhow::bail!(
            "that hyperparameter does not belong to --model {}: use --{}",
            a.data.model.name(),
            a.data.model.parameter()
        );
    }
    let (value, selection) = match given {
        Some(v) => (v, None),
        None => {
            // Select on a validation split carved from the training rows only, so
            // the held-out test rows stay unseen.
            let values = a.data.model.default_range();
            let train_rows = Xy {
                inputs: train_x.clone(),
                outputs: train_y.clone(),
                input_columns: xy.input_columns.clone(),
                output_columns: xy.output_columns.clone(),
            };
            let s = a
                .data
                .sweep(&values, 5, &train_rows, a.data.seed.wrapping_add(1), a.json)?;
            (s.best, Some(s))
        }
    };
    let hyper = a.data.model.hyperparameters(value, a.data.seed);
    let model = IkModel::fit(
        &hyper,
        &train_x,
        &train_y,
        &xy.input_columns,
        &xy.output_columns,
    )
    .with_context(|| {
        format!(
            "fitting {} on {}",
            a.data.model.name(),
            a.data.data.display()
        )
    })?;
    let test = if split.test.is_empty() {
        None
    } else {
        let (tx, ty) = (
            xy.inputs.select_rows(&split.test),
            xy.outputs.select_rows(&split.test),
        );
        let (pred, clamped) = model.predict_batch(&tx)?;
        Some((score(&ty, &pred, &model.output_scaler), clamped))
    };
    model.save(&a.out)?;
    if a.json {
        print_json(&json!({
            "model": model.kind(),
            "out": a.out.display().to_string(),
            "hyperparameters": model.hyperparameters,
            "selected": selection.as_ref().map(|s| json!({"parameter": s.parameter, "criterion": s.criterion, "value": s.best})),
            "train_time_s": model.train_time_s,
            "train_rows": model.training_rows,
            "test_rows": split.test.len(),
            "test": test.as_ref().map(|(m, c)| json!({
                "metrics": xy.output_columns.iter().zip(m).map(|(c, m)| (c.clone(), json!(m))).collect::<serde_json::Map<_, _>>(),
                "clamped_rows": c,
            })),
            "training_data_sha256": model.training_data_sha256,
        }))?;
    } else {
        outln!(
            "trained {} ({} = {}{}) on {} rows in {:.4} s -> {}",
            model.kind(),
            a.data.model.parameter(),
            value,
            if selection.is_some() {
                ", selected"
            } else {
                ""
            },
            model.training_rows,
            model.train_time_s,
            a.out.display()
        );
        if let Some((m, _)) = &test {
            for (c, m) in xy.output_columns.iter().zip(m) {
                outln!(
                    "  {c:>10}: accuracy {:.2} %  RMSE {:.4}  MAE {:.4}  R2 {:.4}  ({} test rows)",
                    m.accuracy_pct,
                    m.rmse,
                    m.mae,
                    m.r2,
                    split.test.len()
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
