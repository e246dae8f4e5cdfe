use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {}

pub fn run(_args: ReproduceArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("'reproduce' is not implemented yet")
}
