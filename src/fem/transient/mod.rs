//! Transient magnetodynamics (eddy currents) coupled to the coil circuit and the plate's
//! motion.
//!
//! # Formulation
//! The magnetostatic formulation of [`crate::fem`] (axisymmetric A = A_phi e_phi, same
//! elements, boundary conditions and 2 pi convention) with the induced current in every
//! conducting region:
//!
//! ```text
//! sigma dA/dt + curl(nu(|B|) curl A) = J_s,       J_s = (N / S_coil) i in the coil
//! weak, per radian:  int sigma dA/dt v dV + int nu curl A . curl v dV (+ outer term)
//!                    = i int (N / S_coil) v dV
//! ```
//! The induced current density is J_phi = -sigma dA/dt: a solid conductor that is not
//! connected to a circuit carries no net applied voltage (no grad V term in axisymmetry).
//! Coils are **stranded**: they carry the uniform N i / S and no eddy currents (their
//! conductivity must be 0). A region conducts when its material has a resistivity
//! (`resistivity_ohm_m`, the library's [`crate::materials::Material::resistivity`]) and its
//! geometry entry does not say `eddy = false` (laminated or slotted parts; the flag is the one
//! addition to the region schema, default true). The geometry-level entry
//! [`run_geometry`] also has a global switch for the "without eddy currents" comparison.
//!
//! Space: the discrete system is M dA/dt + f_int(A) = c i with M_ij = int sigma N_i N_j dV the
//! conductivity mass matrix ([`crate::fem::system::assemble_mass`], same pattern as the
//! stiffness) and c the coil's source vector per ampere; flux linkage lambda = 2 pi c . A.
//!
//! # Circuit
//! Current drive: i(t) given ([`Waveform`]: step, ramp, sine, PWM, CSV table). Voltage drive:
//! V(t) = R i + d lambda/dt with R the total circuit resistance, solved **monolithically** with
//! A in every Newton step: the circuit unknown is eliminated exactly and the step matrix
//! K + a0 M + (2 pi a0 / R) c c^T is inverted by Sherman-Morrison from the SPD K + a0 M (two
//! triangular solves per Newton step on one Cholesky factorization; the private `field` module). This keeps the
//! magnetostatic solver's one symbolic factorization (faer, AMD) and its SPD numeric
//! factorization; the alternative, scaling the circuit row to keep the bordered matrix
//! symmetric, gives an indefinite matrix that Cholesky cannot take.
//!
//! # Time integration
//! Backward Euler (order 1) or variable-step BDF2 (order 2, its first step after t = 0, a
//! drive breakpoint or a contact is BE), both L-stable, so the algebraic (non-conducting)
//! part of the DAE is exact at every step. Adaptive steps from the divided-difference
//! estimate of the local error ([`integrator`]); measured orders in `validation/transient.md`
//! (tests `tests/integration/transient.rs`). Nonlinear B-H: Newton in every step (and in every
//! iteration of the motion coupling), modified Newton on a kept Cholesky factor (the private
//! `field` module: when it is renewed). Each step starts from predictions that only change how
//! many iterations it takes, not where it converges: the field extrapolated by the polynomial
//! through the levels since the last restart (quadratic with three, BDF2's own order) and, for
//! a free plate, the travel the BDF plate equation gives under the extrapolated force.
//!
//! # Motion
//! The plate (and everything moving with the gap) moves on the existing 1-D z morph of the
//! mesh ([`crate::mesh::MorphableMesh`]): node z = z_build + v(z) (g - g_build) with v(z)
//! piecewise linear between the z-breakpoints of the region edges, so region shapes are kept
//! but interior nodes of a fixed part can move (in the prototype, the yoke base and the bobbin
//! between the shaft's moving bottom and the fixed edges) and interior nodes of a moving part
//! can lag (the shaft across the fixed breakpoints). The eddy current is therefore computed in
//! each conductor's own frame by an ALE correction: with mesh velocity w = v_node dg/dt and
//! material velocity u = f dg/dt (f = 1 for regions moving with the plate, which must keep
//! their shape, i.e. all their z coordinates move with g; f = 0 for the stator),
//!
//! ```text
//! J_phi = -sigma DA/Dt,   DA/Dt = (dA/dt at the moving node) + (u - w) dA/dz
//! ```
//! (for v = u e_z, sigma (E + u x B) = -sigma (dA/dt|_x + u dA/dz), and dA/dt|_x equals
//! dA/dt|_node minus w dA/dz). Where nodes follow the material (u = w: the plate, the stator away from the
//! morph) this is the plain nodal difference quotient. The (u - w) term is non-symmetric; it is
//! kept out of the tangent (Newton becomes a quasi-Newton iteration whose contraction is the
//! cell Peclet number sigma mu |u - w| h, ~1e-2 here) and its residual is exact, so the
//! converged step is the full ALE equation. Plate: m x'' = F - k x - c x' (x the travel towards
//! the stator, gap g = g0 - x; F the virtual-work force of the instantaneous field, whose
//! weight gradient lies in non-conducting, current-free air, so it is the total force including
//! the eddy currents' J x B), discretised by the same BDF; per step the position and the field
//! are iterated to a fixed point (tolerance `coupling_tol` of the clearance), remeshing by the
//! morph each time. Events: contact (the plate reaches the clearance; the step is cut to land
//! on it within 1e-4 of the clearance; perfectly plastic impact, as the static-map
//! dynamics of the mechanics stage model it; the plate then stays while F > k clearance) and release
//! (the contact force F - k clearance changes sign, time by linear interpolation).
//!
//! # Energy
//! supplied = copper loss + eddy loss + stored field energy + mechanical work, each a
//! trapezoidal time integral of the per-step powers (eddy loss 2 pi int sigma (dA/dt)^2 dV with
//! the scheme's dA/dt); the relative residual measures the time-discretisation error.

pub mod adapt;
pub mod bound;
mod clock;
pub mod closed_form;
pub mod drive;
mod energy;
mod estimate;
mod field;
pub mod geometry;
pub mod integrator;
mod plate;
mod problem;
mod record;
mod settings;
mod snapshots;
mod solver;
mod state;
mod step;

pub use adapt::Scales;
pub use adapt::{SpaceCheck, SpaceControl, SpaceReport};
pub use bound::{operating_time_bound, OperatingTimeBound};
pub use drive::{Excitation, Waveform};
pub use energy::EnergyAccount;
pub use geometry::{
    conductivities, run_geometry, run_geometry_with, GeometryTransient, GeometryTransientSettings,
};
pub use integrator::Scheme;
pub use plate::Plate;
pub use problem::{MeshMotion, SnapshotRequest, TransientProblem};
pub use record::{CurrentSnapshot, RegionLoss, TransientResult};
pub use settings::{StepControl, TransientSettings};
pub use solver::{run, run_controlled, Controlled};
