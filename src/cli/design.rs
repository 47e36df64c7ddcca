//! `stiffact design`, `check-force`, `study` and `validate` (to be written).

use clap::Args;

#[derive(Debug, Args)]
pub struct DesignArgs {}
#[derive(Debug, Args)]
pub struct CheckForceArgs {}
#[derive(Debug, Args)]
pub struct StudyArgs {}
#[derive(Debug, Args)]
pub struct ValidateArgs {}

pub fn run_design(_args: DesignArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact design"))
}
pub fn run_check_force(_args: CheckForceArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact check-force"))
}
pub fn run_study(_args: StudyArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact study"))
}
pub fn run_validate(_args: ValidateArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact validate"))
}
