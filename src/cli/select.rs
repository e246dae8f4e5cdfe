use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct SelectArgs {}

pub fn run(_args: SelectArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("'select' is not implemented yet")
}
