use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::dataset::io::read_csv_columns;
use tendon_ik::fsutil::{refuse_output_naming_input, write_atomic};
use tendon_ik::report::figure3::figure3_svg;

use super::common::{shown_output, summary};

/// The columns Figure 3 draws; any others in the file are ignored.
const FIGURE3_COLUMNS: [&str; 5] = ["x_mm", "y_mm", "z_mm", "right", "left"];

#[derive(Debug, clap::Args)]
pub struct PlotDatasetArgs {
    /// A CSV written by `collect` (`-`: standard input).
    #[arg(long)]
    data: PathBuf,
    /// Output SVG (written whole or not at all; `-`: standard output).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: PlotDatasetArgs) -> anyhow::Result<ExitCode> {
    refuse_output_naming_input(&args.out, &[&args.data])?;
    let table = read_csv_columns(&args.data, &FIGURE3_COLUMNS)?;
    let svg = figure3_svg(&table)?;
    write_atomic(&args.out, svg.as_bytes())?;
    summary(
        &args.out,
        format_args!(
            "plot-dataset: {} rows drawn to {}",
            table.n_rows(),
            shown_output(&args.out)
        ),
    )?;
    Ok(ExitCode::SUCCESS)
}
