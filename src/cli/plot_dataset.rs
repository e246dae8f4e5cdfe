use std::path::PathBuf;
use std::process::ExitCode;

use tendon_ik::dataset::io::read_csv_columns;
use tendon_ik::fsutil::{refuse_output_naming_input, write_atomic};
use tendon_ik::report::dataset::dataset_svg;
use tendon_ik::report::figure3::figure3_svg;

use super::common::{shown_output, split_columns, summary};

/// The tip columns `collect` writes.
const COLLECT_TIP: &str = "x_mm,y_mm,z_mm";
/// The command columns `collect` writes.
const COLLECT_COMMANDS: &str = "right,left";

#[derive(Debug, clap::Args)]
pub struct PlotDatasetArgs {
    /// A CSV with a header, in time order (`-`: standard input): written by
    /// `collect`, or any robot's recording with --tip and --commands.
    #[arg(long)]
    data: PathBuf,
    /// Output SVG (written whole or not at all; `-`: standard output).
    #[arg(long)]
    out: PathBuf,
    /// The three tip columns, x,y,z.
    #[arg(long, default_value = COLLECT_TIP)]
    tip: String,
    /// The command columns, comma-separated, any number. `collect`'s right,left
    /// draws the paper's Figure 3 (right against left); any other list is drawn
    /// against the sample number.
    #[arg(long, default_value = COLLECT_COMMANDS)]
    commands: String,
}

pub fn run(args: PlotDatasetArgs) -> anyhow::Result<ExitCode> {
    refuse_output_naming_input(&args.out, &[&args.data])?;
    let tip = split_columns(&args.tip);
    let Ok(tip) = <[String; 3]>::try_from(tip) else {
        anyhow::bail!("--tip '{}' must name three columns, x,y,z", args.tip);
    };
    let commands = split_columns(&args.commands);
    if commands.iter().any(|c| c.is_empty()) {
        anyhow::bail!("--commands '{}' has an empty column name", args.commands);
    }
    let mut all: Vec<String> = tip.to_vec();
    all.extend(commands.iter().cloned());
    let table = read_csv_columns(&args.data, &all)?;
    // As train refuses them: past it the axes' ranges overflow and the
    // figure came out with empty ticks and every point in one place.
    tendon_ik::workflow::check_scalable(&table.data, &table.columns, &args.data, &|i| i + 2)?;
    let svg = if args.tip == COLLECT_TIP && args.commands == COLLECT_COMMANDS {
        figure3_svg(&table)?
    } else {
        dataset_svg(&table, &tip, &commands)?
    };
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
