//! `stiffact solve` and `stiffact sweep` (to be written).

use clap::Args;

#[derive(Debug, Args)]
pub struct SolveArgs {}

#[derive(Debug, Args)]
pub struct SweepArgs {}

pub fn run_solve(_args: SolveArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact solve"))
}

pub fn run_sweep(_args: SweepArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact sweep"))
}
