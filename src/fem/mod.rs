//! Axisymmetric nonlinear magnetostatics: force on the plate, coil flux linkage, inductance and
//! the permeance coefficient K(z) of the paper's Eq. 10.
//!
//! # Formulation
//! Cylindrical coordinates (r, phi, z), fields independent of phi, currents in the
//! phi-direction only. The **unknown is the azimuthal vector potential A_phi(r, z)** (Wb/m),
//! B = curl(A_phi e_phi):
//!
//! ```text
//! B_r = -dA/dz,      B_z = (1/r) d(r A)/dr = dA/dr + A/r          (T)
//! ```
//! Ampere's law curl(nu curl A) = J_phi with nu = H/|B| (m/H) the reluctivity of the material at
//! |B|. Multiplying by a test function v e_phi and integrating over the volume of revolution,
//! per radian (dV = r dr dz):
//!
//! ```text
//! find A with A = 0 on the axis such that for all v:
//!   int_Omega nu(|B|) [ dA/dz dv/dz + (dA/dr + A/r)(dv/dr + v/r) ] r dr dz
//!     + int_Gamma_outer nu0 c(x) A v r ds  =  int_Omega J_phi v r dr dz
//! ```
//! (this is deal.II step-98's curl-curl problem restricted to A = A_phi e_phi; the bracket is
//! curl(A e_phi) . curl(v e_phi)). The discrete problem minimises the convex functional
//! Pi(A) = int w(|B|) dV - int J A dV, with w(B) = int_0^B H dB the energy density; Newton's
//! tangent is nu I + (nu_d - nu) b b^T (b = B/|B|, nu_d = dH/dB), see [`newton`].
//!
//! Lagrange triangles of order 1 and 2 on straight-sided cells ([`element`]); coil regions
//! carry the uniform current density J = N I / S (A/m^2), S the region's cross-section area.
//!
//! # Open boundary
//! The exterior of a bounded current distribution is, far away, a dipole field
//! A = C sin(theta) / R^2 (R, theta about the centre (0, z_c) of the device, theta from +z). On
//! the outer boundary the natural boundary term -nu0 (B x n) . e_phi v is replaced by the value
//! the dipole gives, nu0 c A v with c = (n_R - 2 cot(theta) n_theta) / R (c = 1/R on a sphere).
//! This is exact for the dipole and leaves the faster-decaying multipoles with an O((a/R)^2)
//! error, so a modest air box gives the unbounded-space answer (tested by doubling the box).
//! `OuterCondition::Dirichlet` (A = 0) is kept for manufactured solutions.
//!
//! # The 2 pi convention
//! The finite-element system and the integrals in [`post`] are **per radian**. Every reported
//! energy (J), force (N) and flux linkage (Wb) is for the **full revolution** (multiplied by
//! 2 pi once, in [`engine`]). Flux linkage lambda = (N / S) int_coil 2 pi r A_phi dr dz.
//!
//! # Force
//! Both methods differentiate the stored energy at fixed nodal A_phi (fixed flux linkage) with
//! respect to a virtual displacement of the body (Coulomb's local Jacobian derivative); they
//! differ in the virtual-displacement field, i.e. in where the integral is taken:
//! * virtual work: the mesh's own gap-morphing field `Mesh::gap_velocity` (spread across the
//!   stretching non-magnetic layers of the gap);
//! * weighted Maxwell stress tensor: a weight equal to 1 on the vertices of the moving body
//!   (plate and shaft) and 0 elsewhere, so the integral runs over the single layer of air
//!   elements touching the body (FEMM's weighted stress tensor with a one-element band). In
//!   linear air this is the integral of the Maxwell stress T = nu (B B^T - |B|^2/2 I)
//!   contracted with the weight gradient. The aluminium shaft is part of the body, so the body
//!   need not be surrounded by air.
//!
//! The recommended `force_n` is the virtual-work value; the relative disagreement of the two is
//! reported as an accuracy indicator. A finite difference of co-energy at constant current
//! between two morphed gaps checks both (tests).

// Index loops over element nodes mirror the formulas; iterator chains would obscure them.
#![allow(clippy::needless_range_loop)]

pub mod api;
pub mod element;
pub mod engine;
pub mod estimate;
pub mod newton;
pub mod post;
pub mod probe;
pub mod system;
pub mod testmesh;
pub mod transient;
pub mod validation;

use thiserror::Error;

pub use api::{
    build_mesh, engine_for, field_data, field_data_of, model_of, solve, sweep, FemSettings,
    FieldData, OuterChoice, Problem, Solved, SweepResult, MAX_CURRENT_A,
};
pub use engine::{
    CoilSpec, Engine, MagneticModel, Prepared, RegionPeak, Solution, SolveReport, SolveTiming,
};
pub use newton::{NewtonReport, NewtonSettings, NewtonTiming};
pub use system::OuterCondition;
pub use validation::validation_cases;

/// Typed errors of the `fem` stage.
#[derive(Debug, Error)]
pub enum FemError {
    #[error("{0}")]
    Invalid(String),
    /// The mesh adaptation used its refinements without bringing the estimated error below
    /// `mesh.target_error` (never a silent stop: the answer would miss the file's accuracy).
    #[error(
        "mesh.target_error = {target:e} not reached after {steps} refinements ({nodes} nodes):          estimated relative error of force {force_rel:.2e}, of flux linkage {flux_rel:.2e};          raise the target, use quadratic elements, or start from finer [mesh] sizes"
    )]
    TargetNotReached {
        /// The file's `mesh.target_error`.
        target: f64,
        /// Refinements made.
        steps: usize,
        /// Nodes of the last mesh.
        nodes: usize,
        /// Worst estimated |relative error| of force and of flux linkage on the last mesh.
        force_rel: f64,
        /// See `force_rel`.
        flux_rel: f64,
    },
    /// The mesh cannot be solved on: a degenerate or inverted cell, a P2 cell without its
    /// midpoints, a topology other than the factorized one, no free unknowns.
    #[error("mesh unusable by the solver: {0}")]
    Mesh(String),
    /// The sparse Cholesky factorization (symbolic or numeric) failed.
    #[error("linear solver: {0}")]
    LinearSolver(String),
    /// Newton's method stopped without meeting its tolerances.
    #[error(
        "Newton did not converge after {iterations} steps ({reason}): relative residual {residual:.3e}, relative update {update:.3e}"
    )]
    NotConverged {
        /// Newton steps taken.
        iterations: usize,
        /// Residual norm at the last iterate relative to the load's norm.
        residual: f64,
        /// |dA| / |A| of the last step (NaN when no step was taken).
        update: f64,
        /// Why it stopped: iteration limit, no decrease in the line search, non-finite residual.
        reason: String,
    },
    /// The mesh could not be built ([`crate::mesh::MeshError`]).
    #[error(transparent)]
    MeshBuild(#[from] crate::mesh::MeshError),
    /// A material law is invalid ([`crate::materials::MaterialError`]).
    #[error(transparent)]
    Material(#[from] crate::materials::MaterialError),
    /// A region of the geometry cannot be used as the solver needs it (a coil without cells; in
    /// the transient a conducting coil, a bad conductivity, or a conducting moving region that
    /// changes shape with the gap).
    #[error("region {region}: {problem}")]
    Region {
        /// Name of the region.
        region: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A solve that failed (Newton or the linear solver), with the gap, the current and what
    /// the field looked like at the last iterate: the region holding most of the residual and
    /// each nonlinear region's peak |B| against its B-H table.
    #[error("solve at gap {gap_um:.4} um, current {current_a} A: {source}; {field}")]
    Solve {
        /// Gap of the failed solve, um.
        gap_um: f64,
        /// Coil current of the failed solve, A.
        current_a: f64,
        /// The field at the last iterate, in words (regions, materials, |B| against the tables).
        field: String,
        /// The solver's error.
        #[source]
        source: Box<FemError>,
    },
}

#[cfg(test)]
mod tests;
