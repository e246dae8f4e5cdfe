use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct TrackArgs {}

pub fn run(_args: TrackArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("'track' is not implemented yet")
}
