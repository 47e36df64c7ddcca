//! One transient problem: the engine, the mesh over time (held or morphing with the plate),
//! the conductivities, the drive, what to record, and the checks of all of it.

use super::drive::Excitation;
use super::plate::Plate;
use super::settings::{check_step_control, TransientSettings};
use crate::fem::engine::Engine;
use crate::fem::{FemError, Requirement};
use crate::mesh::{Mesh, MorphableMesh};

/// The mesh over time: fixed, or morphing with the plate's motion.
#[derive(Clone, Copy)]
pub enum MeshMotion<'a> {
    /// The plate held at this mesh's gap.
    Fixed(&'a Mesh),
    /// The plate starts at rest at `plate.gap0_m` and moves (travel towards the stator up to
    /// `plate.clearance_m`, where it meets the carriage).
    Moving {
        /// The mesh and its z morph over the gap.
        morph: &'a MorphableMesh,
        /// The moving part: mass, spring, damping, start gap and clearance.
        plate: Plate,
    },
}

/// One transient problem on an engine's topology.
pub struct TransientProblem<'a> {
    /// The magnetostatic engine (topology, laws, coils) the steps reuse.
    pub engine: &'a Engine,
    /// The mesh over time.
    pub mesh: MeshMotion<'a>,
    /// Conductivity per mesh region, S/m (0: no eddy currents; coils must be 0).
    pub sigma_s_per_m: Vec<f64>,
    /// The coil drive.
    pub excitation: Excitation,
    /// Per mesh region: dz/dg of its material, 1 for parts moving rigidly with the plate, 0 for
    /// the stator (only conducting regions matter; empty: all 0).
    pub region_motion: Vec<f64>,
    /// Nodes whose A_phi is recorded at every accepted step (tests, probes).
    pub probe_nodes: Vec<usize>,
    /// Eddy-current density fields to keep ([`super::CurrentSnapshot`]).
    pub snapshots: SnapshotRequest,
}

/// Which eddy-current density fields a run keeps.
#[derive(Debug, Clone, Default)]
pub struct SnapshotRequest {
    /// Times, s: the step control lands an accepted step on each (without restarting the
    /// history) and keeps its field.
    pub times_s: Vec<f64>,
    /// Keep the field of the accepted step with the largest total eddy loss.
    pub peak_eddy_loss: bool,
    /// Times, s, the step control lands an accepted step on without keeping its field (the
    /// record then holds them exactly, e.g. to compare with another solver at those times).
    pub land_only_s: Vec<f64>,
}

impl SnapshotRequest {
    pub(super) fn any(&self) -> bool {
        self.peak_eddy_loss || !self.times_s.is_empty()
    }
}

pub(super) fn check_problem(p: &TransientProblem, s: &TransientSettings) -> Result<(), FemError> {
    p.excitation.validate()?;
    check_conductivities(p)?;
    if !(s.t_end_s.is_finite() && s.t_end_s > 0.0) {
        return Err(FemError::out_of_range(
            "end time",
            s.t_end_s,
            "s",
            Requirement::Positive,
        ));
    }
    check_step_control(s.control)?;
    if let MeshMotion::Moving { morph, plate } = &p.mesh {
        plate.check()?;
        morph.check_gap(plate.gap0_m)?;
        morph.check_gap(plate.gap0_m - plate.clearance_m)?;
    }
    Ok(())
}

/// One finite conductivity >= 0 per region, 0 in every (stranded) coil.
pub(super) fn check_conductivities(p: &TransientProblem) -> Result<(), FemError> {
    let nr = p.engine.region_names().len();
    if p.sigma_s_per_m.len() != nr {
        return Err(FemError::ConductivityCount {
            given: p.sigma_s_per_m.len(),
            regions: nr,
        });
    }
    for (k, &s) in p.sigma_s_per_m.iter().enumerate() {
        if !(s.is_finite() && s >= 0.0) {
            return Err(FemError::Region {
                region: p.engine.region_names()[k].clone(),
                problem: format!("conductivity {s} S/m must be finite and >= 0"),
            });
        }
    }
    for c in &p.engine.model.coils {
        if p.sigma_s_per_m[c.region] != 0.0 {
            return Err(FemError::Region {
                region: p.engine.region_names()[c.region].clone(),
                problem: "a stranded coil carries no eddy currents: its conductivity must be 0"
                    .into(),
            });
        }
    }
    Ok(())
}

impl<'a> MeshMotion<'a> {
    /// The mesh at the plate travel `x` (m): the fixed mesh, or the morph at the gap g0 - x.
    pub(super) fn mesh_at(&self, x: f64) -> Result<Mesh, FemError> {
        match self {
            MeshMotion::Fixed(m) => Ok((*m).clone()),
            MeshMotion::Moving { morph, plate } => Ok(morph.at_gap(plate.gap0_m - x)?),
        }
    }

    /// The mesh whose node values the time levels hold (the fixed mesh, or the morph's base:
    /// the morph moves nodes, not values).
    pub(super) fn base(&self) -> &'a Mesh {
        match *self {
            MeshMotion::Fixed(m) => m,
            MeshMotion::Moving { morph, .. } => &morph.base,
        }
    }
}
/// What a run derives once from its problem and settings.
pub(super) struct Setup<'r, 'a> {
    pub(super) p: &'r TransientProblem<'a>,
    pub(super) s: &'r TransientSettings,
    /// The engine of the mesh in use (the problem's, or one of a refinement of it).
    pub(super) eng: &'r Engine,
    /// The mesh in use over time.
    pub(super) motion: MeshMotion<'r>,
    /// End time, s.
    pub(super) t_end: f64,
    /// Tolerance of the time comparisons (landings, the end), s.
    pub(super) t_tol: f64,
    /// Current scale of the local-error and residual references, A.
    pub(super) i_scale: f64,
    /// Times at which the drive jumps (the history restarts there), s.
    pub(super) breakpoints: Vec<f64>,
    /// The moving plate (`None`: the mesh is fixed).
    pub(super) plate: Option<Plate>,
    /// Gap at zero travel, m.
    pub(super) g_start: f64,
    pub(super) n_regions: usize,
    /// Every magnetic law is linear (Newton skips its update test).
    pub(super) linear: bool,
    pub(super) adaptive: bool,
    /// First step and restart step, s (the step of a fixed control).
    pub(super) dt0: f64,
    /// Local-error tolerance (infinite for fixed steps).
    pub(super) rtol: f64,
    /// Largest step, s.
    pub(super) dt_max: f64,
}
