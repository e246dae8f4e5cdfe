//! Pieces shared by the subcommands: column lists, data loading with the
//! checks every learner needs, and progress bars.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use tendon_ik::dataset::filter::{self, SavitzkyGolay};
use tendon_ik::dataset::{find_duplicate_rows, io::read_csv, unique_row_indices};
use tendon_ik::learn::select::{ModelKind, Sweep, ValidationSplit, sweep};
use tendon_ik::matrix::RowMatrix;

/// Default input columns: the measured tip written by `collect`.
pub const DEFAULT_INPUTS: &str = "x_mm,y_mm,z_mm";
/// Default output columns: the two servo commands written by `collect`.
pub const DEFAULT_OUTPUTS: &str = "right,left";

/// Splits a comma-separated column list, refusing empty names and repeats.
pub fn parse_columns(list: &str, what: &str) -> anyhow::Result<Vec<String>> {
    let cols: Vec<String> = list.split(',').map(|c| c.trim().to_string()).collect();
    if cols.iter().any(String::is_empty) {
        bail!(
            "--{what} '{list}' has an empty column name: give names separated by commas, e.g. {DEFAULT_INPUTS}"
        );
    }
    for (i, c) in cols.iter().enumerate() {
        if cols[..i].contains(c) {
            bail!("--{what} names column '{c}' twice");
        }
    }
    Ok(cols)
}

/// The data and learner options `train` and `select` share.
#[derive(Debug, clap::Args)]
pub struct DataArgs {
    /// CSV with a header; inputs and outputs are chosen by column name.
    #[arg(long)]
    pub data: PathBuf,
    /// Learner: gmr (components, by BIC), knn (k) or elm (hidden size).
    #[arg(long)]
    pub model: ModelKind,
    /// Input columns, comma-separated.
    #[arg(long, default_value = DEFAULT_INPUTS)]
    pub inputs: String,
    /// Output columns, comma-separated.
    #[arg(long, default_value = DEFAULT_OUTPUTS)]
    pub outputs: String,
    /// Seed of the splits, the initialisation and the random ELM weights.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Drop exact duplicate rows instead of refusing the file.
    #[arg(long)]
    pub dedup: bool,
    /// De-noise the measured tip first, as the paper preprocesses: a Savitzky-Golay
    /// filter (window 11, quadratic) within each sweep of a file written by `collect`.
    #[arg(long)]
    pub denoise: bool,
}

impl DataArgs {
    /// Reads the named columns of `--data`.
    pub fn load(&self) -> anyhow::Result<Xy> {
        load_xy(
            &self.data,
            &self.inputs,
            &self.outputs,
            self.dedup,
            self.denoise,
        )
    }
}

impl DataArgs {
    /// Sweeps `values` of the learner's hyperparameter on a validation split of
    /// the rows of `xy` (rows the caller may show it), with a progress bar.
    pub fn sweep(
        &self,
        values: &[usize],
        repeats: usize,
        xy: &Xy,
        split_seed: u64,
        quiet: bool,
    ) -> anyhow::Result<Sweep> {
        let validation = ValidationSplit::new(&xy.inputs, &xy.outputs, split_seed);
        let repeats = if self.model == ModelKind::Elm {
            repeats
        } else {
            1
        };
        let pb = progress((values.len() * repeats) as u64, "sweeping", quiet);
        let s = sweep(
            self.model,
            values,
            repeats,
            self.seed,
            &validation.data(&xy.input_columns, &xy.output_columns),
            &|| pb.inc(1),
        )?;
        pb.finish_and_clear();
        Ok(s)
    }
}

/// Inputs and outputs read from a CSV by column name.
pub struct Xy {
    pub inputs: RowMatrix,
    pub outputs: RowMatrix,
    pub input_columns: Vec<String>,
    pub output_columns: Vec<String>,
}

/// Reads `path`, selects the named columns, and refuses exact duplicate rows
/// unless `dedup` drops them.
pub fn load_xy(
    path: &Path,
    inputs: &str,
    outputs: &str,
    dedup: bool,
    denoise: bool,
) -> anyhow::Result<Xy> {
    let input_columns = parse_columns(inputs, "inputs")?;
    let output_columns = parse_columns(outputs, "outputs")?;
    if let Some(c) = input_columns.iter().find(|c| output_columns.contains(c)) {
        bail!("column '{c}' is both an input and an output");
    }
    let mut table = read_csv(path)?;
    if denoise {
        table = filter::denoise(&table, &SavitzkyGolay::default()).with_context(|| {
            format!(
                "--denoise needs the columns `collect` writes (x_mm, y_mm, z_mm, right, left, insertion_mm) in {}",
                path.display()
            )
        })?;
    }
    let mut x = table.select(&input_columns)?;
    let mut y = table.select(&output_columns)?;
    let mut all = input_columns.clone();
    all.extend(output_columns.iter().cloned());
    let joint = table.select(&all)?;
    if dedup {
        let keep = unique_row_indices(&joint);
        if keep.len() < joint.n_rows() {
            eprintln!(
                "{}: dropped {} exact duplicate rows",
                path.display(),
                joint.n_rows() - keep.len()
            );
            x = x.select_rows(&keep);
            y = y.select_rows(&keep);
        }
    } else if let Some((a, b)) = find_duplicate_rows(&joint) {
        bail!(
            "{}: data row {} repeats row {} exactly in columns {}: a sample logged twice biases the fit; remove it or pass --dedup",
            path.display(),
            b + 1,
            a + 1,
            all.join(",")
        );
    }
    Ok(Xy {
        inputs: x,
        outputs: y,
        input_columns,
        output_columns,
    })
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

/// Writes `value` to stdout as one JSON object.
pub fn print_json(value: &serde_json::Value) -> anyhow::Result<()> {
    outln!(
        "{}",
        serde_json::to_string_pretty(value).context("serialising JSON")?
    );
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
    fn column_lists_refuse_blanks_and_repeats() {
        assert_eq!(parse_columns("a, b", "inputs").unwrap(), vec!["a", "b"]);
        assert!(parse_columns("a,,b", "inputs").is_err());
        assert!(parse_columns("a,a", "inputs").is_err());
    }
}
