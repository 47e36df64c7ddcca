//! `stiffact validate`: every stage's validation cases, and the recorded paper comparisons.

use clap::Args;

/// Arguments of `stiffact validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Print the table as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Do not run the (slower) paper comparisons that are recorded but not gated.
    #[arg(long)]
    pub skip_known_differences: bool,
}

/// Runs `stiffact validate`: every validation case ([`crate::validation::run_all`]), printed as a
/// table or JSON, then (text only, unless `--skip-known-differences`) the recorded, ungated paper
/// comparisons. Errors: [`crate::Error::Validation`] (exit code 1) when any case fails.
pub fn run_validate(args: ValidateArgs) -> crate::error::Result<()> {
    let rows = crate::validation::run_all();
    if args.json {
        let text = serde_json::to_string_pretty(&rows)
            .map_err(|e| crate::Error::Validation(e.to_string()))?;
        println!("{text}");
    } else {
        print!("{}", crate::validation::format_table(&rows));
    }
    if !args.skip_known_differences && !args.json {
        let known = crate::validation::known_differences();
        println!();
        println!("For the record (not gated; each difference is explained in validation/*.md):");
        print!(
            "{}",
            crate::validation::format_table(&known).replace("validation:", "record:")
        );
    }
    let failed = rows.iter().filter(|r| !r.pass).count();
    if failed > 0 {
        return Err(crate::Error::Validation(format!(
            "{failed} of {} cases failed",
            rows.len()
        )));
    }
    Ok(())
}
