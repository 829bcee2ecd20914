//! `launcher`: simulate the launch of a rocket from a launcher on a vehicle
//! (or any other model in `model-spec/`), list the derived equations, the
//! models and their parameters. Run `launcher --help`.
//!
//! Errors end here: a message on stderr and exit code 1 (clap's usage
//! errors exit with 2; a run interrupted by SIGINT or SIGTERM, after it has
//! cleaned up, with 130 or 143).

mod cli;

use std::io::Write as _;
use std::process::ExitCode;

use clap::Parser as _;

fn main() -> ExitCode {
    let args = cli::args::Cli::parse();
    match cli::run(args) {
        Ok(text) => {
            let mut out = std::io::stdout().lock();
            match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
                Ok(()) => ExitCode::SUCCESS,
                // A closed pipe (`launcher equations | head`) is not an error.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: cannot write to stdout: {e}");
                    ExitCode::from(1)
                }
            }
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            // An interrupted run exits as shells report a signal's end.
            ExitCode::from(cli::outdir::interrupt_status().unwrap_or(1))
        }
    }
}
