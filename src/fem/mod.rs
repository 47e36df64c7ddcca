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

pub mod adapt;
pub mod element;
pub mod engine;
pub mod estimate;
pub mod newton;
pub mod post;
pub mod probe;
pub mod problem;
pub mod response;
pub mod sensitivity;
pub mod system;
pub mod testmesh;
pub mod transient;
pub mod twolevel;
pub mod validation;

use thiserror::Error;

pub use engine::{
    CoilSpec, Engine, MagneticModel, Prepared, RegionPeak, Solution, SolveReport, SolveTiming,
};
pub use newton::{NewtonReport, NewtonSettings, NewtonTiming};
pub use problem::{
    build_mesh, engine_for, field_data, field_data_of, model_of, solve, sweep, FemSettings,
    FieldData, OuterChoice, Problem, Solved, SweepResult, MAX_CURRENT_A,
};
pub use system::OuterCondition;
pub use validation::validation_cases;

/// Typed errors of the `fem` stage.
#[derive(Debug, Error)]
pub enum FemError {
    /// The mesh adaptation used its refinements without bringing the estimated error below
    /// `mesh.target_error` (never a silent stop: the answer would miss the file's accuracy).
    #[error(
        "mesh.target_error = {target:e} not reached after {steps} refinements ({nodes} nodes): \
         estimated relative error of force {force_rel:.2e}, of flux linkage {flux_rel:.2e}; \
         raise the target, use quadratic elements, or start from finer [mesh] sizes"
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
    /// A number outside its range: the quantity, its value and unit, and the range it must lie
    /// in (`requirement`).
    #[error("{quantity} {} must be {requirement}", with_unit(*.value, .unit))]
    OutOfRange {
        /// What the number is (e.g. `end time`, `drive waveform step.off_s`).
        quantity: String,
        /// The value given.
        value: f64,
        /// Its unit ("" for a pure number).
        unit: &'static str,
        /// The range it must lie in.
        requirement: Requirement,
    },
    /// A list of values (gaps, currents) that is empty or holds a non-finite number.
    #[error("{what}: need a non-empty list of finite values, got {values:?}")]
    NonFiniteList {
        /// Which list.
        what: String,
        /// The values given.
        values: Vec<f64>,
    },
    /// The magnetic model does not match the mesh: one law and one body flag per mesh region.
    #[error("model has {laws} laws / {body_flags} body flags for {regions} mesh regions")]
    ModelMismatch {
        /// Magnetic laws given.
        laws: usize,
        /// Body flags given.
        body_flags: usize,
        /// Regions of the mesh.
        regions: usize,
    },
    /// A coil whose region does not exist or whose turns are not positive and finite.
    #[error(
        "coil in region {region} with {turns} turns: needs a region index below {regions} and \
         positive, finite turns"
    )]
    Coil {
        /// The coil's region index.
        region: usize,
        /// Its turns.
        turns: f64,
        /// Regions of the mesh.
        regions: usize,
    },
    /// The transient's conductivity list does not have one entry per mesh region.
    #[error("{given} conductivities for {regions} regions")]
    ConductivityCount {
        /// Conductivities given.
        given: usize,
        /// Regions of the mesh.
        regions: usize,
    },
    /// A step control with a non-positive or non-finite step, rtol <= 0 or dt_max < dt0.
    #[error(
        "bad step control {control:?}: steps must be positive and finite, rtol > 0 and \
         dt_max_s >= dt0_s"
    )]
    StepControl {
        /// The control given.
        control: transient::StepControl,
    },
    /// The error control of the transient's mesh could not bring the estimated spatial error
    /// below its share of the tolerance (too many refinements at one check, or the node budget).
    #[error(
        "transient: the estimated spatial error {worst_rel:.2e} at t = {t_s:e} s is above the \
         tolerance share after {refinements} refinements ({nodes} nodes); raise the tolerance \
         (mesh.target_error) or start from a finer mesh"
    )]
    TransientTolerance {
        /// The tolerance (relative).
        tolerance: f64,
        /// Time of the failing check, s.
        t_s: f64,
        /// Nodes of the mesh that would come next.
        nodes: usize,
        /// The largest relative estimate at the failing check.
        worst_rel: f64,
        /// Refinements made at that check.
        refinements: usize,
    },
    /// The transient used up its step budget (accepted plus rejected steps).
    #[error(
        "transient: more than {max_steps} steps before t = {t_end_s} s (reached {reached_s} s)"
    )]
    TooManySteps {
        /// The budget, `TransientSettings::max_steps`.
        max_steps: usize,
        /// End time, s.
        t_end_s: f64,
        /// Time reached, s.
        reached_s: f64,
    },
    /// The adaptive step fell below 1e-14 of the end time.
    #[error("transient: step size underflow at t = {t_s} s (step {step_s:e} s)")]
    StepUnderflow {
        /// Time of the last accepted step, s.
        t_s: f64,
        /// The step size that was refused, s.
        step_s: f64,
    },
    /// The fixed-point iteration between the plate position and the field did not settle.
    #[error(
        "transient: the plate-position coupling did not converge at t = {t_s} s after \
         {field_solves} field solves"
    )]
    CouplingNotConverged {
        /// Time of the step, s.
        t_s: f64,
        /// Field solves tried.
        field_solves: usize,
    },
    /// A line of a drive-waveform CSV file that is not two numbers.
    #[error("{file}: line {line}: expected two numbers `t_s,value`, got {text:?}")]
    CsvLine {
        /// The file's name.
        file: String,
        /// Line number (from 1).
        line: usize,
        /// The line (comment removed).
        text: String,
    },
    /// A drive-waveform table whose times and values differ in number (or are empty).
    #[error("drive waveform table: {times} times for {values} values")]
    TableLengths {
        /// Times given.
        times: usize,
        /// Values given.
        values: usize,
    },
    /// A failure in the data of a named file.
    #[error("{file}: {source}")]
    InFile {
        /// The file's name.
        file: String,
        /// What is wrong with it.
        #[source]
        source: Box<FemError>,
    },
    /// A point asked for outside the mesh.
    #[error("point ({r_m}, {z_m}) outside the mesh")]
    OutsideMesh {
        /// Radius, m.
        r_m: f64,
        /// Height, m.
        z_m: f64,
    },
    /// Adaptive refinement stopped: one more refinement could exceed `mesh.max_nodes`.
    #[error(
        "mesh.target_error = {target:e}: the adapted mesh reached {nodes} nodes at refinement \
         {step} (estimated force error {force_error:.2e}, flux linkage {flux_error:.2e}); one \
         more refinement could pass mesh.max_nodes = {max_nodes}"
    )]
    AdaptedMeshTooLarge {
        /// The file's `mesh.target_error`.
        target: f64,
        /// Nodes of the last adapted mesh.
        nodes: usize,
        /// Refinements done.
        step: usize,
        /// Worst estimated relative force error.
        force_error: f64,
        /// Worst estimated relative flux-linkage error.
        flux_error: f64,
        /// The file's `mesh.max_nodes`.
        max_nodes: usize,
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

/// The range a number must lie in (the `requirement` of [`FemError::OutOfRange`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Requirement {
    /// Any finite number.
    Finite,
    /// Positive and finite.
    Positive,
    /// Finite and >= 0.
    NonNegative,
    /// In [0, 1].
    UnitInterval,
    /// In (0, 1).
    OpenUnitInterval,
    /// Greater than the previous entry (of an increasing list).
    Above(f64),
    /// Finite and of magnitude at most this.
    FiniteUpTo(f64),
    /// Below `limit`, which is `what`.
    Below {
        /// The bound.
        limit: f64,
        /// What the bound is.
        what: &'static str,
    },
}

impl std::fmt::Display for Requirement {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Requirement::Finite => write!(f, "finite"),
            Requirement::Positive => write!(f, "positive and finite"),
            Requirement::NonNegative => write!(f, "finite and >= 0"),
            Requirement::UnitInterval => write!(f, "in [0, 1]"),
            Requirement::OpenUnitInterval => write!(f, "in (0, 1)"),
            Requirement::Above(p) => write!(f, "above the previous entry {p} (increasing)"),
            Requirement::FiniteUpTo(m) => write!(f, "a finite value of magnitude at most {m:e}"),
            Requirement::Below { limit, what } => write!(f, "below {limit} ({what})"),
        }
    }
}

/// `value` followed by its unit (nothing for a pure number).
fn with_unit(value: f64, unit: &str) -> String {
    if unit.is_empty() {
        format!("{value}")
    } else {
        format!("{value} {unit}")
    }
}

impl FemError {
    /// A number outside its range ([`FemError::OutOfRange`]).
    pub fn out_of_range(
        quantity: impl Into<String>,
        value: f64,
        unit: &'static str,
        requirement: Requirement,
    ) -> Self {
        FemError::OutOfRange {
            quantity: quantity.into(),
            value,
            unit,
            requirement,
        }
    }
}

#[cfg(test)]
mod tests;
