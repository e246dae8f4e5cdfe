use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::learn::select::ModelKind;
use tendon_ik::workflow::{TrainConfig, train};

use super::common::{Bars, DataArgs, LwrArgs, report_stream, write_json};
use super::select::SearchArgs;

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
    /// ELM: fit this many ELMs, with seeds --seed, --seed + 1, ..., and predict
    /// their mean; their spread is the predictive standard deviation
    /// (`predict --std`). 1 fits a single ELM [default: 1 for a given --hidden,
    /// --repeats (the seeds the search scored) for a selected one].
    #[arg(long, allow_negative_numbers = true, value_parser = super::numbers::ensemble)]
    ensemble: Option<usize>,
    /// Fraction of rows held out for the reported test scores (0 keeps all rows for training).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.1)]
    test_fraction: f64,
    /// History inputs besides the tip, derived from row order within each
    /// segment of a time-ordered CSV (needs `t_s`; the first lag rows of a
    /// segment are dropped): none, or comma-separated prev-command (the
    /// applied commands lag rows before), prev-tip (the tip then), direction
    /// (the tip's motion since), tangent (its way, about unit length) and
    /// lag=N (default 1) (docs/HYSTERESIS.md).
    #[arg(long, value_name = "SPEC", default_value = "none", value_parser = parse_history)]
    history: tendon_ik::learn::model::History,
    #[command(flatten)]
    search: SearchArgs,
    /// Save the model fitted without the held-out test rows instead of
    /// refitting it on every row after scoring.
    #[arg(long)]
    no_refit: bool,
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
    if a.ensemble.is_some_and(|n| n != 1) && model != ModelKind::Elm {
        anyhow::bail!(
            "--ensemble belongs to --model elm, not --model {}",
            model.name()
        );
    }
    let lwr = a.lwr.params(model)?;
    tendon_ik::fsutil::refuse_output_naming_input(&a.out, &[&a.data.data])?;
    let config = TrainConfig::new(a.data.config()?.history(a.history), model, &a.out)
        .value(given)
        .options(a.search.options(model)?)
        .test_fraction(a.test_fraction)?
        .seed(a.data.seed)
        .refit(!a.no_refit)
        .lwr(lwr);
    let config = match a.ensemble {
        Some(n) => config.ensemble(n),
        None => config,
    };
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
        "trained {} ({}{}) on {} rows{} -> {}",
        r.model,
        r.hyperparameters.summary(),
        if r.selected.is_some() {
            ", selected"
        } else {
            ""
        },
        r.train_rows,
        if r.refit {
            ", refitted on every row after the test scores"
        } else {
            ""
        },
        r.out
    )?;
    writeln!(
        out,
        "  time: selection {:.2} s, fit {:.4} s, total {:.2} s",
        r.selection_time_s, r.fit_time_s, r.total_time_s
    )?;
    if let Some(w) = r.selected.as_ref().and_then(|s| s.sweep.warning.as_ref()) {
        writeln!(out, "  warning: {w}")?;
    }
    writeln!(out, "  hyperparameters: {}", r.hyperparameters.summary())?;
    if let Some(sel) = &r.selected {
        writeln!(out, "  {}", choice_line(sel))?;
    }
    if !r.history.is_none() {
        writeln!(
            out,
            "  history inputs: {} (the first row of each segment has none and is left out)",
            r.history
        )?;
    }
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
                "  {c:>10}: accuracy {:.2} %  RMSE {:.4}  MAE {:.4}  R2 {:.4}  ({} held-out test rows)",
                m.accuracy_pct, m.rmse, m.mae, m.r2, r.test_rows
            )?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Where the sweep's choice fell in the range it searched.
fn choice_line(sel: &tendon_ik::workflow::Selected) -> String {
    let p = sel.parameter;
    let Some((first, last)) = sel.searched.first().zip(sel.searched.last()) else {
        return format!("{p} = {} chosen by {}", sel.value, sel.criterion);
    };
    let n = sel.searched.len();
    let pos = sel
        .searched
        .iter()
        .position(|v| *v == sel.value)
        .map_or(0, |i| i + 1);
    let edge = if n > 1 && sel.value == *first {
        ": at the low end of the range, a smaller value may do better"
    } else if n > 1 && sel.value == *last {
        ": at the high end of the range, a larger value may do better"
    } else {
        ""
    };
    format!(
        "{p} = {} chosen by {} among {n} values of {p} from {first} to {last} (value {pos} of {n}){edge}",
        sel.value, sel.criterion
    )
}

fn parse_history(s: &str) -> Result<tendon_ik::learn::model::History, String> {
    tendon_ik::learn::model::History::parse(s).map_err(|e| e.to_string())
}
