//! `stiffact design`, `check-force`, `study` and `validate` (to be written).

use clap::Args;

#[derive(Debug, Args)]
pub struct DesignArgs {}
#[derive(Debug, Args)]
pub struct CheckForceArgs {}
#[derive(Debug, Args)]
pub struct StudyArgs {}
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Print the table as JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run_design(_args: DesignArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact design"))
}
pub fn run_check_force(_args: CheckForceArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact check-force"))
}
pub fn run_study(_args: StudyArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact study"))
}
pub fn run_validate(args: ValidateArgs) -> crate::error::Result<()> {
    let rows = crate::validation::run_all();
    if args.json {
        let text = serde_json::to_string_pretty(&rows)
            .map_err(|e| crate::Error::Validation(e.to_string()))?;
        println!("{text}");
    } else {
        print!("{}", crate::validation::format_table(&rows));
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
