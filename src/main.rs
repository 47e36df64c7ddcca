//! Thin front end: parse, run, print the error chain, map it to an exit code.

use clap::Parser;

fn main() {
    // A closed stdout (e.g. `stiffact servo | head`) ends the process quietly, as for any Unix
    // filter, instead of a panic inside `println!`.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to its default before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = stiffact::cli::Cli::parse();
    if let Err(err) = stiffact::cli::run(cli) {
        let top = err.to_string();
        eprintln!("stiffact: error: {top}");
        let mut source = std::error::Error::source(&err);
        while let Some(s) = source {
            // Stage errors already print their cause in their own message.
            let text = s.to_string();
            if !top.contains(&text) {
                eprintln!("  caused by: {text}");
            }
            source = s.source();
        }
        std::process::exit(stiffact::cli::exit_code(&err));
    }
}
