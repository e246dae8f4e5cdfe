use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::learn::elm::RidgeCriterion;
use tendon_ik::learn::gmr::Seeding;
use tendon_ik::learn::select::{DEFAULT_REPEATS, DEFAULT_TIME_BUDGET_S, ModelKind};
use tendon_ik::workflow::{SearchOptions, SelectConfig, select};

use super::common::{Bars, DataArgs, LwrArgs, parse_range, print_json};

/// How `train` and `select` search; the same flags give both the same choice.
#[derive(Debug, clap::Args)]
pub struct SearchArgs {
    /// Values to try, exactly: 1-15, 5:100:5 or 1,2,3 (default: a grid grown
    /// until the choice is inside it: gmr 1-15, knn 1 to 32, elm 25 to 1600
    /// doubling; see docs/SELECTION.md).
    #[arg(long)]
    range: Option<String>,
    /// ELM: seeds per hidden size, for the mean and spread of the accuracy.
    #[arg(long, default_value_t = DEFAULT_REPEATS, allow_negative_numbers = true, value_parser = super::numbers::repeats)]
    repeats: usize,
    /// k-fold cross-validation with this many folds (1: one validation split
    /// of about 10 % of the rows) [default: 5, or one per row for fewer rows].
    #[arg(long, allow_negative_numbers = true, value_parser = super::numbers::folds)]
    folds: Option<usize>,
    /// Stop growing the searched range after this many seconds.
    #[arg(long, allow_negative_numbers = true, default_value_t = DEFAULT_TIME_BUDGET_S)]
    time_budget_s: f64,
    /// ELM: pass the inputs through as linear columns beside the hidden neurons.
    #[arg(long)]
    linear: bool,
    /// How the validation rows (or the folds) are drawn from the searched
    /// rows: blocked takes contiguous stretches of rows, as a time-ordered
    /// recording needs; random deals rows at random.
    #[arg(long, default_value = "blocked", value_parser = ["blocked", "random"])]
    validation: String,
    /// ELM: how each candidate's ridge penalty is chosen, gcv (generalised
    /// cross-validation) or press (the exact leave-one-out error).
    #[arg(long, value_parser = ["gcv", "press"])]
    ridge_criterion: Option<String>,
    /// What each candidate is scored by: outputs (the error of its predicted
    /// outputs) or tip (for an inverse map: the error of the tip its predicted
    /// commands reach through a forward model fitted on the same fold, from
    /// the outputs back to the inputs).
    #[arg(long, default_value = "outputs", value_parser = ["outputs", "tip"])]
    score: String,
    /// GMR: how k-means++ draws each EM start's centres: plain (one draw per
    /// centre, the default), greedy (the best of 2 + ln K draws, as
    /// scikit-learn's KMeans), or both (the search scores each with every
    /// regularisation and keeps the better; twice the fits).
    #[arg(long, value_parser = ["plain", "greedy", "both"])]
    seeding: Option<String>,
}

impl SearchArgs {
    /// The library's search options for these flags and `model`.
    pub fn options(&self, model: ModelKind) -> anyhow::Result<SearchOptions> {
        if self.linear && model != ModelKind::Elm {
            anyhow::bail!("--linear is for --model elm only");
        }
        if self.ridge_criterion.is_some() && model != ModelKind::Elm {
            anyhow::bail!("--ridge-criterion is for --model elm only");
        }
        if self.seeding.is_some() && model != ModelKind::Gmr {
            anyhow::bail!("--seeding is for --model gmr only");
        }
        let seedings = match self.seeding.as_deref() {
            Some("plain") => vec![Seeding::Plain],
            Some("greedy") => vec![Seeding::Greedy],
            Some(_) => vec![Seeding::Plain, Seeding::Greedy],
            None => Vec::new(),
        };
        let criterion = match self.ridge_criterion.as_deref() {
            Some("press") => RidgeCriterion::Press,
            _ => RidgeCriterion::Gcv,
        };
        let mut o = SearchOptions::default()
            .repeats(self.repeats)?
            .time_budget_s(self.time_budget_s)?
            .linear(self.linear)
            .validation(self.validation.parse().map_err(anyhow::Error::msg)?)
            .ridge_criterion(criterion)
            .score(self.score.parse().map_err(anyhow::Error::msg)?)
            .seedings(seedings);
        if let Some(r) = &self.range {
            o = o.range(parse_range(r)?)?;
        }
        if let Some(folds) = self.folds {
            o = o.folds(folds)?;
        }
        Ok(o)
    }
}

#[derive(Debug, clap::Args)]
pub struct SelectArgs {
    #[command(flatten)]
    data: DataArgs,
    #[command(flatten)]
    search: SearchArgs,
    #[command(flatten)]
    lwr: LwrArgs,
    /// Fraction of rows held out as train's test rows, never searched on
    /// (give train's --test-fraction to see its choice).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.1)]
    test_fraction: f64,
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
        .options(a.search.options(a.data.model)?)
        .test_fraction(a.test_fraction)?
        .seed(a.data.seed)
        .lwr(a.lwr.params(a.data.model)?);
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
        "{} sweep over {} values on {} rows ({} test rows held out; {}):",
        s.parameter,
        s.points.len(),
        r.search_rows,
        r.test_rows,
        s.criterion
    )?;
    for p in &s.points {
        let acc: Vec<String> = p
            .validation_accuracy_pct
            .iter()
            .map(|v| format!("{v:.2}"))
            .collect();
        let bic = p.bic.map(|b| format!("  BIC {b:.1}")).unwrap_or_default();
        let tip = match &p.validation_tip_accuracy_pct {
            Some(t) => {
                let t: Vec<String> = t.iter().map(|v| format!("{v:.2}")).collect();
                format!("  tip reached % [{}]", t.join(", "))
            }
            None => String::new(),
        };
        let ridge = match p.ridge {
            Some(r) if r > 0.0 => format!("  ridge {r:.1e}"),
            _ => String::new(),
        };
        writeln!(
            out,
            "  {:>4}: validation accuracy % [{}]{tip}{bic}{ridge}",
            p.value,
            acc.join(", ")
        )?;
    }
    writeln!(
        out,
        "chose {} = {} in {:.2} s; curve -> {}",
        s.parameter, s.best, s.selection_time_s, r.figure
    )?;
    if let Some(w) = &s.warning {
        writeln!(out, "warning: {w}")?;
    }
    Ok(ExitCode::SUCCESS)
}
