//! Thin front end: parse, run, print the error chain, map it to an exit code.

use clap::Parser;

fn main() {
    let cli = stiffact::cli::Cli::parse();
    if let Err(err) = stiffact::cli::run(cli) {
        eprintln!("stiffact: error: {err}");
        let mut source = std::error::Error::source(&err);
        while let Some(s) = source {
            eprintln!("  caused by: {s}");
            source = s.source();
        }
        std::process::exit(stiffact::cli::exit_code(&err));
    }
}
