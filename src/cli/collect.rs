use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct CollectArgs {}

pub fn run(_args: CollectArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("'collect' is not implemented yet")
}
