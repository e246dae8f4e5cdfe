use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::dataset::io::{read_csv, write_csv_to};
use tendon_ik::fsutil::write_atomic_with;
use tendon_ik::learn::Novelty;
use tendon_ik::learn::model::IkModel;
use tendon_ik::matrix::RowMatrix;

#[derive(Debug, clap::Args)]
pub struct PredictArgs {
    /// Model file written by `train`.
    #[arg(long)]
    model: PathBuf,
    /// CSV holding the model's input columns by name (other columns are ignored).
    #[arg(long)]
    input: PathBuf,
    /// Output CSV: the output columns, their standard deviation where the model
    /// has one (`<name>_std`), a `clamped` flag and the novelty of each row.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: PredictArgs) -> anyhow::Result<ExitCode> {
    let model = IkModel::load(&a.model)?;
    let table = read_csv(&a.input)?;
    let x = table.select(&model.input_columns)?;
    let d_out = model.output_columns.len();
    let mut columns: Vec<String> = model.output_columns.clone();
    let mut std = vec![0.0; d_out];
    let has_std = model.predict_std(x.row(0), &mut std)?;
    if has_std {
        columns.extend(model.output_columns.iter().map(|c| format!("{c}_std")));
    }
    columns.push("clamped".into());
    let novelty_column = match model.predict(x.row(0), &mut vec![0.0; d_out])?.novelty {
        Novelty::InputLogDensity(_) => Some("novelty_log_density"),
        Novelty::NearestInputDistance(_) => Some("novelty_distance"),
        Novelty::NotApplicable => None,
    };
    columns.extend(novelty_column.map(String::from));
    let mut out = RowMatrix::zeros(x.n_rows(), columns.len());
    let mut n_clamped = 0;
    for i in 0..x.n_rows() {
        let row = out.row_mut(i);
        let info = model
            .predict(x.row(i), &mut row[..d_out])
            .with_context(|| format!("{}: data row {}", a.input.display(), i + 1))?;
        let mut k = d_out;
        if has_std {
            model.predict_std(x.row(i), &mut row[k..k + d_out])?;
            k += d_out;
        }
        row[k] = f64::from(u8::from(info.clamped));
        n_clamped += usize::from(info.clamped);
        match info.novelty {
            Novelty::InputLogDensity(v) | Novelty::NearestInputDistance(v) => row[k + 1] = v,
            Novelty::NotApplicable => {}
        }
    }
    write_atomic_with(&a.out, |w| write_csv_to(w, &columns, &out))?;
    eprintln!(
        "predicted {} rows -> {} ({} clamped to the training range of the outputs)",
        x.n_rows(),
        a.out.display(),
        n_clamped
    );
    Ok(ExitCode::SUCCESS)
}
