//! `stiffact mechanics` (to be written).

use clap::Args;

#[derive(Debug, Args)]
pub struct MechanicsArgs {}

pub fn run(_args: MechanicsArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact mechanics"))
}
