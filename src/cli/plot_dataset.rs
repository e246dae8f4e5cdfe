use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::dataset::io::read_csv;
use tendon_ik::fsutil::write_atomic;
use tendon_ik::report::figure3::figure3_svg;

#[derive(Debug, clap::Args)]
pub struct PlotDatasetArgs {
    /// A CSV written by `collect`.
    #[arg(long)]
    data: PathBuf,
    /// Output SVG (written whole or not at all).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: PlotDatasetArgs) -> anyhow::Result<ExitCode> {
    let table = read_csv(&args.data)?;
    let svg = figure3_svg(&table)?;
    write_atomic(&args.out, svg.as_bytes())?;
    outln!(
        "plot-dataset: {} rows drawn to {}",
        table.n_rows(),
        args.out.display()
    )?;
    Ok(ExitCode::SUCCESS)
}
