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
//!
//! # Using the library
//!
//! One magnetostatic solve of the bundled reference actuator, read from its text: the file asks
//! for a mesh adapted until force and flux linkage are estimated to `mesh.target_error`.
//!
//! ```
//! use stiffact::fem::{self, FemSettings};
//! use stiffact::geometry::Geometry;
//!
//! let text = include_str!("../geometries/reference.toml");
//! let geom = Geometry::from_str(text, "reference.toml")?;
//! // Gap 62.4 um, coil current 0.15 A; P2 elements and the default Newton settings.
//! let solved = fem::solve(&geom, &FemSettings::default(), 62.4e-6, 0.15)?;
//! let r = &solved.solution.report;
//! // The plate is attracted, and the virtual-work force agrees with the stress tensor's.
//! assert!(r.force_n > 0.0 && r.force_disagreement.is_some_and(|d| d < 5e-3));
//! // The adapted mesh meets the file's target on the estimated force error.
//! let target = geom.mesh.target_error.expect("the bundled files adapt");
//! assert!(r.estimated_error.force_rel.abs() <= target);
//! // The inductance is the flux linkage per ampere.
//! assert!((r.inductance_h * 0.15 - r.flux_linkage_wb).abs() <= 1e-12 * r.flux_linkage_wb);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod case;
pub mod cli;
pub mod design;
pub mod error;
pub mod fem;
pub mod format;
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
