//! The `yanimoji` binary: parse the command line, run one command, print the error chain, exit.
//! Exit codes: 0 ok, 1 ran fine but found differences, 2 error.

mod cli;
mod commands;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    yanimoji::avatar::allow_outside_uris(cli.allow_outside_uris);
    // A SIGINT or SIGTERM during a long render must not leave `.NAME.RANDOM.tmp` files behind.
    if let Err(e) = yanimoji::output::atomic::remove_temporaries_on_signals() {
        eprintln!("warning: cannot install the signal handlers that remove temporary files: {e}");
    }
    match cli.run() {
        Ok(outcome) => ExitCode::from(outcome as u8),
        Err(error) => {
            eprintln!("error: {}", message(&error));
            ExitCode::from(2)
        }
    }
}

/// The error and its causes joined by `: `, skipping a cause whose text the message already ends
/// with (an error that prints its source would otherwise say it twice: "Is a directory (os error
/// 21): Is a directory (os error 21)").
fn message(error: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if out.ends_with(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}
