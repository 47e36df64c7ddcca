//! The state of one time level and of one converged step candidate: the data the step, the
//! clock (step control), the energy integrals and the record share.

/// The state at one time level.
#[derive(Clone)]
pub(super) struct Level {
    /// Time, s.
    pub(super) t: f64,
    /// Nodal A_phi, Wb/m.
    pub(super) a: Vec<f64>,
    /// Flux linkage, Wb.
    pub(super) lambda: f64,
    /// Coil current, A.
    pub(super) i: f64,
    /// Plate travel towards the stator, m.
    pub(super) x: f64,
    /// Plate velocity, m/s.
    pub(super) v: f64,
    /// Magnetic force on the plate, N.
    pub(super) f: f64,
}

/// What the plate does: held by the mesh (fixed run), free, or stuck on the carriage.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Mode {
    Fixed,
    Free,
    Stuck,
}

/// One converged step candidate.
pub(super) struct Candidate {
    pub(super) level: Level,
    pub(super) force: f64,
    pub(super) energy: f64,
    pub(super) eddy: Vec<f64>,
    pub(super) dlambda_dt: f64,
    pub(super) newton: usize,
    pub(super) solves: usize,
    /// Cell-mean J_phi (when snapshots are requested), A/m^2.
    pub(super) cell_j: Option<Vec<f64>>,
}
