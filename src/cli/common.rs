//! Pieces shared by the subcommands: the data flags, parsing of lists and
//! ranges, progress bars and printing. Everything past parsing is in
//! [`tendon_ik::workflow`].

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::bail;
use indicatif::{ProgressBar, ProgressStyle};
use tendon_ik::fsutil::{is_stdio, is_stdout};
use tendon_ik::learn::select::ModelKind;
use tendon_ik::robot::{Effects, RobotModel, RobotParams};
use tendon_ik::workflow::{DEFAULT_INPUTS, DEFAULT_OUTPUTS, DataConfig, Progress};

/// Refuses, before a run, outputs that name one file or that could not be
/// written now (a folder in the way, a folder missing): found after the
/// run, they would waste it; the run then writes them all together
/// ([`tendon_ik::fsutil::write_together`]).
pub fn check_outputs(outputs: &[&Path]) -> anyhow::Result<()> {
    tendon_ik::fsutil::refuse_repeated_outputs(outputs)?;
    for p in outputs {
        tendon_ik::fsutil::probe_output(p)?;
    }
    Ok(())
}

/// How an output path is named in a summary: `-` is standard output.
pub fn shown_output(path: &Path) -> String {
    if is_stdio(path) {
        "standard output".into()
    } else {
        path.display().to_string()
    }
}

/// Where a subcommand's report goes: stdout, or stderr when the output file
/// itself goes to stdout (`--out -`, `/dev/stdout`), where the report would
/// mix into it.
pub fn report_stream(out: &Path) -> Box<dyn Write> {
    if is_stdout(out) {
        Box::new(std::io::stderr().lock())
    } else {
        Box::new(std::io::stdout().lock())
    }
}

/// Prints a subcommand's one-line summary to [`report_stream`].
pub fn summary(out: &Path, line: std::fmt::Arguments) -> std::io::Result<()> {
    writeln!(report_stream(out), "{line}")
}

/// The virtual robot a subcommand runs: a description file and effects
/// switched off or on (`track`, `hysteresis-study`).
#[derive(Debug, clap::Args)]
pub struct RobotArgs {
    /// Robot description (TOML); the paper's robot when absent.
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// Switch an effect off (repeatable): exact_tendon_path, friction, tendon_elasticity, slack, backlash, lag, tracker_noise, gravity, constraint_tube, tendon_creep, stick_slip, friction_variation, servo_quantisation, encoder_noise, joint_friction, joint_coupling, tracker_distortion.
    #[arg(long, value_name = "EFFECT")]
    pub disable: Vec<String>,
    /// Switch every effect off except these (repeatable).
    #[arg(long, value_name = "EFFECT", conflicts_with = "disable")]
    pub only: Vec<String>,
}

impl RobotArgs {
    /// The robot of `--robot` (or the paper's) with `--disable` or `--only`
    /// applied; an unknown effect or a combination the simulator cannot run
    /// is an error naming it.
    pub fn model(&self) -> anyhow::Result<RobotModel> {
        let base = match &self.robot {
            Some(p) => RobotModel::from_toml_file(p)?,
            None => RobotModel::new(RobotParams::default())?,
        };
        let mut fx = if self.only.is_empty() {
            base.effects()
        } else {
            Effects::none()
        };
        for name in &self.disable {
            fx.set(name, false)?;
        }
        for name in &self.only {
            fx.set(name, true)?;
        }
        Ok(base.with_effects(fx)?)
    }
}

/// Splits a comma-separated column list; the names are checked by
/// [`DataConfig::new`].
pub fn split_columns(list: &str) -> Vec<String> {
    list.split(',').map(|c| c.trim().to_string()).collect()
}

/// The data and learner options `train` and `select` share.
#[derive(Debug, clap::Args)]
pub struct DataArgs {
    /// CSV with a header (`-`: standard input); inputs and outputs are chosen
    /// by column name, other columns are ignored.
    #[arg(long)]
    pub data: PathBuf,
    /// Learner: gmr (components, by BIC), knn (k), elm (hidden size) or lwr
    /// (k; locally weighted linear regression).
    #[arg(long)]
    pub model: ModelKind,
    /// Input columns, comma-separated.
    #[arg(long, default_value = DEFAULT_INPUTS)]
    pub inputs: String,
    /// Output columns, comma-separated.
    #[arg(long, default_value = DEFAULT_OUTPUTS)]
    pub outputs: String,
    /// Seed of the splits, the initialisation and the random ELM weights.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = super::numbers::seed)]
    pub seed: u64,
    /// Drop exact duplicate rows instead of refusing the file.
    #[arg(long)]
    pub dedup: bool,
    /// De-noise the measured tip first, as the paper preprocesses: a Savitzky-Golay
    /// filter (window 11, quadratic) within each sweep of a file written by `collect`.
    #[arg(long)]
    pub denoise: bool,
    /// With --denoise, any time-ordered CSV: the columns to smooth, comma-separated
    /// (default x_mm,y_mm,z_mm); the whole file is one run unless --segment-column splits it.
    #[arg(long, requires = "denoise")]
    pub denoise_columns: Option<String>,
    /// With --denoise: the column (a sweep number, a pattern label: any text) whose
    /// runs of equal values are smoothed apart, instead of the sweeps of `collect`.
    #[arg(long, requires = "denoise")]
    pub segment_column: Option<String>,
}

impl DataArgs {
    /// The library's data configuration for these flags.
    pub fn config(&self) -> anyhow::Result<DataConfig> {
        Ok(DataConfig::new(
            &self.data,
            split_columns(&self.inputs),
            split_columns(&self.outputs),
        )?
        .dedup(self.dedup)
        .denoise(self.denoise)
        .denoise_columns(self.denoise_columns.as_deref().map(split_columns))
        .segment_column(self.segment_column.clone()))
    }
}

/// The options of `--model lwr` beside k, shared by `train` and `select`.
#[derive(Debug, clap::Args)]
pub struct LwrArgs {
    /// LWR: the neighbours' weight by distance, tricube or gaussian (default tricube).
    #[arg(long, value_parser = ["tricube", "gaussian"])]
    pub kernel: Option<String>,
    /// LWR: penalty on the local slopes, relative to the neighbours' spread (default 1e-2).
    #[arg(long, allow_negative_numbers = true, value_parser = super::numbers::ridge)]
    pub ridge: Option<f64>,
    /// LWR: 1 fits a local line, 0 the kernel-weighted mean (default 1).
    #[arg(long, allow_negative_numbers = true, value_parser = super::numbers::degree)]
    pub degree: Option<usize>,
}

impl LwrArgs {
    /// The LWR parameters these flags set (k left at its default); refused
    /// when a flag is given for another model.
    pub fn params(&self, model: ModelKind) -> anyhow::Result<tendon_ik::learn::lwr::LwrParams> {
        let given = [
            ("kernel", self.kernel.is_some()),
            ("ridge", self.ridge.is_some()),
            ("degree", self.degree.is_some()),
        ];
        if model != ModelKind::Lwr
            && let Some((flag, _)) = given.iter().find(|(_, g)| *g)
        {
            bail!(
                "--{flag} belongs to --model lwr, not --model {}",
                model.name()
            );
        }
        let mut p = tendon_ik::learn::lwr::LwrParams::default();
        if let Some(k) = &self.kernel {
            p = p.kernel(k.parse()?);
        }
        if let Some(r) = self.ridge {
            p = p.ridge(r);
        }
        if let Some(d) = self.degree {
            p = p.degree(d);
        }
        Ok(p)
    }
}

/// A progress bar on stderr, hidden when `quiet` (JSON output) or stderr is not a terminal.
pub fn progress(len: u64, message: &str, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{msg:>12} [{bar:30}] {pos}/{len} {elapsed_precise}")
            .expect("static template")
            .progress_chars("=> "),
    );
    pb.set_message(message.to_string());
    pb
}

/// The workflows' [`Progress`] as one indicatif bar, replaced at each stage.
pub struct Bars {
    quiet: bool,
    bar: Mutex<ProgressBar>,
}

impl Bars {
    /// Bars on stderr, or none when `quiet`.
    pub fn new(quiet: bool) -> Self {
        Self {
            quiet,
            bar: Mutex::new(ProgressBar::hidden()),
        }
    }

    /// Clears the last bar.
    pub fn finish(&self) {
        self.bar.lock().expect("progress lock").finish_and_clear();
    }
}

impl Progress for Bars {
    fn begin(&self, stage: &str, total: u64) {
        let mut bar = self.bar.lock().expect("progress lock");
        bar.finish_and_clear();
        *bar = progress(total, stage, self.quiet);
    }

    fn advance(&self) {
        self.bar.lock().expect("progress lock").inc(1);
    }
}

/// Writes `value` to stdout as one pretty JSON object, keys sorted at every
/// level (through `serde_json::Value`), so the bytes are those the CLI printed
/// when it built its objects with `json!`. A closed stdout comes back as the
/// `io::Error` it is, for `main` to recognise.
pub fn print_json(value: &impl serde::Serialize) -> anyhow::Result<()> {
    write_json(&mut std::io::stdout().lock(), value)
}

/// [`print_json`] to any stream.
pub fn write_json(w: &mut dyn Write, value: &impl serde::Serialize) -> anyhow::Result<()> {
    let value = serde_json::to_value(value)?;
    let text = tendon_ik::dataset::json::to_string_pretty(&value)?;
    writeln!(w, "{text}")?;
    Ok(())
}

/// Parses a sweep range: `a-b` (every integer), `a:b:step`, or `v1,v2,...`.
pub fn parse_range(spec: &str) -> anyhow::Result<Vec<usize>> {
    let bad = || {
        anyhow::anyhow!(
            "--range '{spec}' is not a range: write 1-15, 5:100:5 or 1,2,3 (positive integers)"
        )
    };
    let num = |s: &str| {
        s.trim()
            .parse::<usize>()
            .ok()
            .filter(|&v| v > 0)
            .ok_or_else(bad)
    };
    let values: Vec<usize> = if let Some((a, b)) = spec.split_once('-') {
        bounded(num(a)?..=num(b)?, spec)?
    } else if spec.contains(':') {
        let parts: Vec<&str> = spec.split(':').collect();
        if parts.len() != 3 {
            return Err(bad());
        }
        bounded(
            (num(parts[0])?..=num(parts[1])?).step_by(num(parts[2])?),
            spec,
        )?
    } else {
        let values = spec
            .split(',')
            .map(num)
            .collect::<anyhow::Result<Vec<_>>>()?;
        bounded(values.into_iter(), spec)?
    };
    if values.is_empty() {
        return Err(bad());
    }
    Ok(values)
}

/// The most values a `--range` may list: a sweep fits one model per value.
const MAX_RANGE_VALUES: usize = 1000;

/// The values `--range` lists, at most [`MAX_RANGE_VALUES`], without
/// materialising a range of 10^19 values first.
fn bounded(values: impl Iterator<Item = usize>, spec: &str) -> anyhow::Result<Vec<usize>> {
    let values: Vec<usize> = values.take(MAX_RANGE_VALUES + 1).collect();
    if values.len() > MAX_RANGE_VALUES {
        bail!(
            "--range '{spec}' lists more than {MAX_RANGE_VALUES} values: one model is fitted per value"
        );
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_parse_in_all_three_forms() {
        assert_eq!(parse_range("1-4").unwrap(), vec![1, 2, 3, 4]);
        assert_eq!(parse_range("5:20:5").unwrap(), vec![5, 10, 15, 20]);
        assert_eq!(parse_range("2,9").unwrap(), vec![2, 9]);
        assert!(parse_range("0-3").is_err());
        let e = parse_range("1-18446744073709551615")
            .unwrap_err()
            .to_string();
        assert!(e.contains("more than 1000 values"), "{e}");
        assert_eq!(parse_range("1-1000").unwrap().len(), 1000);
        assert!(parse_range("4-1").is_err());
        assert!(parse_range("x").is_err());
    }

    #[test]
    fn column_lists_are_split_and_trimmed() {
        assert_eq!(split_columns("a, b"), vec!["a", "b"]);
        assert_eq!(split_columns("a,,b"), vec!["a", "", "b"]);
    }
}
