//! `stiffact servo` (to be written).

use clap::Args;

#[derive(Debug, Args)]
pub struct ServoArgs {}

pub fn run(_args: ServoArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact servo"))
}
