//! # stiffact: design tool for the electromagnetic stiffness actuator of hard disk drives
//!
//! The pipeline, in one paragraph: a geometry file ([`geometry`], TOML, mm) is validated into SI
//! units; [`mesh`] builds a conforming, gap-graded triangular mesh of the r-z half-plane whose
//! nodes can be morphed to any gap of the declared range without changing topology; [`fem`]
//! solves the nonlinear axisymmetric magnetostatic problem on it (materials from [`materials`])
//! and reports force on the plate, flux linkage, inductance and the permeance coefficient K(z) of
//! the paper's Eq. 10; [`mechanics`] turns force and flux-linkage maps into spring stiffnesses,
//! operating time, contact force and the carriage's new first resonance f1; [`servo`] evaluates
//! the dual-stage servo of the paper's Sections 2 and 4.2 with that f1; [`design`] strings the
//! stages together into one serializable `Evaluation`; [`report`] draws plots and documents from
//! those data only; [`cli`] parses arguments and maps errors to exit codes.
//!
//! Source: "Reduction in secondary-actuator displacement in dual-stage actuator system by
//! imparting rotational stiffness in hard disk drives" (the paper; equation and figure numbers
//! in doc comments refer to it).

// Every public item is documented (issue 13 item 6): `missing_docs` warns in every module and
// `cargo clippy -- -D warnings` makes it an error. A broken intra-doc link fails `cargo doc`.
#![warn(missing_docs)]
#![deny(rustdoc::broken_intra_doc_links)]

pub mod case;
pub mod cli;
pub mod design;
pub mod error;
pub mod fem;
pub mod geometry;
pub mod limits;
pub mod materials;
pub mod mechanics;
pub mod mesh;
pub mod report;
pub mod schema;
pub mod servo;
pub mod validation;

pub use error::Error;
