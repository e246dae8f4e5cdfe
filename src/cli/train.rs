use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::learn::select::ModelKind;
use tendon_ik::workflow::{TrainConfig, train};

use super::common::{Bars, DataArgs, LwrArgs, report_stream, write_json};

#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    #[command(flatten)]
    data: DataArgs,
    #[command(flatten)]
    lwr: LwrArgs,
    /// GMR: number of Gaussian components (chosen by BIC when absent).
    #[arg(long, conflicts_with_all = ["k", "hidden"], allow_negative_numbers = true, value_parser = super::numbers::positive)]
    components: Option<usize>,
    /// KNN and LWR: number of neighbours (chosen on a validation split when absent).
    #[arg(long, conflicts_with_all = ["components", "hidden"], allow_negative_numbers = true, value_parser = super::numbers::k)]
    k: Option<usize>,
    /// ELM: number of hidden neurons (chosen by a sweep when absent).
    #[arg(long, conflicts_with_all = ["components", "k"], allow_negative_numbers = true, value_parser = super::numbers::hidden)]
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
    let model = a.data.model;
    let given = match model {
        ModelKind::Gmr => a.components,
        ModelKind::Knn | ModelKind::Lwr => a.k,
        ModelKind::Elm => a.hidden,
    };
    if given.is_none() && a.components.or(a.k).or(a.hidden).is_some() {
        anyhow::bail!(
            "that hyperparameter does not belong to --model {}: use --{}",
            model.name(),
            model.parameter()
        );
    }
    let lwr = a.lwr.params(model)?;
    tendon_ik::fsutil::refuse_output_naming_input(&a.out, &[&a.data.data])?;
    let config = TrainConfig::new(a.data.config()?, model, &a.out)
        .value(given)
        .test_fraction(a.test_fraction)?
        .seed(a.data.seed)
        .lwr(lwr);
    let bars = Bars::new(a.json);
    let r = train(&config, &bars)?;
    bars.finish();
    if r.dropped_duplicates > 0 {
        eprintln!(
            "{}: dropped {} exact duplicate rows",
            a.data.data.display(),
            r.dropped_duplicates
        );
    }
    // With `--out -` the model file is on stdout; the report goes beside it.
    let mut out = report_stream(&a.out);
    if a.json {
        write_json(&mut out, &r)?;
        return Ok(ExitCode::SUCCESS);
    }
    writeln!(
        out,
        "trained {} ({} = {}{}) on {} rows in {:.4} s -> {}",
        r.model,
        r.parameter,
        r.value,
        if r.selected.is_some() {
            ", selected"
        } else {
            ""
        },
        r.train_rows,
        r.train_time_s,
        r.out
    )?;
    if r.conflicting_duplicates > 0 {
        writeln!(
            out,
            "  {} conflicting duplicate rows: same inputs as an earlier row, other outputs (the earliest row wins ties)",
            r.conflicting_duplicates
        )?;
    }
    if let Some(test) = &r.test {
        for c in &r.output_columns {
            let m = &test.metrics[c];
            writeln!(
                out,
                "  {c:>10}: accuracy {:.2} %  RMSE {:.4}  MAE {:.4}  R2 {:.4}  ({} test rows)",
                m.accuracy_pct, m.rmse, m.mae, m.r2, r.test_rows
            )?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
