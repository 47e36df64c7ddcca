//! `stiffact mesh` (to be written).

use clap::Args;

#[derive(Debug, Args)]
pub struct MeshArgs {}

pub fn run(_args: MeshArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact mesh"))
}
