use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct PlotDatasetArgs {}

pub fn run(_args: PlotDatasetArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("'plot_dataset' is not implemented yet")
}
