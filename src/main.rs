//! The `tendon-ik` command-line tool. Clap types stay in this binary; the library
//! receives validated configuration only.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    // First thing, so a signal during long work (before any write) also exits
    // with 128 + its number and removes whatever temp file is in flight.
    tendon_ik::fsutil::cleanup::install_signal_cleanup();
    // The worker threads start while the arguments are parsed and the data
    // read, instead of inside the first fit (see `learn::threads`).
    tendon_ik::learn::threads::start_worker_threads();
    match cli::run() {
        Ok(code) => code,
        // `tendon-ik ... | head` closes stdout early: what was asked for has
        // been read, so end quietly with success, as ripgrep does.
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// Whether any error in the chain is a broken pipe.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
