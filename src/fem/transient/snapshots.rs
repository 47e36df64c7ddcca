//! The eddy-current density fields a run keeps: at requested times (the step control lands on
//! them) and at the step of peak eddy loss.

use super::problem::Setup;
use super::problem::SnapshotRequest;
use super::record::CurrentSnapshot;
use super::state::Level;
use crate::fem::FemError;
use crate::mesh::Mesh;

/// A kept field and the mesh it lives on (the mesh at its travel; a refinement later in the
/// run leaves it on its own mesh).
#[derive(Clone)]
pub(super) struct Kept {
    pub(super) t: f64,
    pub(super) requested: Option<f64>,
    pub(super) mesh: Mesh,
    pub(super) i: f64,
    pub(super) loss: f64,
    pub(super) a: Vec<f64>,
    pub(super) j: Vec<f64>,
}

/// The eddy-current fields a run keeps.
#[derive(Clone)]
pub(super) struct Snapshots {
    /// Requested times in (0, t_end], sorted and distinct, s: the step control lands on them.
    pub(super) lands: Vec<f64>,
    /// Requested times not reached yet, s.
    pub(super) pending: Vec<f64>,
    pub(super) kept: Vec<Kept>,
    /// The field of the largest total eddy loss so far (when asked for).
    pub(super) peak: Option<Kept>,
    pub(super) peak_wanted: bool,
}

impl Snapshots {
    pub(super) fn new(req: &SnapshotRequest, t_end: f64) -> Self {
        let within = |v: &[f64]| -> Vec<f64> {
            let mut v: Vec<f64> = v
                .iter()
                .copied()
                .filter(|&t| t > 0.0 && t <= t_end)
                .collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        let pending = within(&req.times_s);
        let lands = if req.land_only_s.is_empty() {
            pending.clone()
        } else {
            within(&[req.times_s.as_slice(), req.land_only_s.as_slice()].concat())
        };
        Snapshots {
            pending,
            lands,
            kept: Vec::new(),
            peak: None,
            peak_wanted: req.peak_eddy_loss,
        }
    }

    /// Keeps the accepted level's field for every requested time it reaches, and as the peak
    /// when its eddy loss is the largest so far.
    pub(super) fn keep(
        &mut self,
        setup: &Setup,
        lvl: &Level,
        cell_j: Option<&Vec<f64>>,
        eddy_total: f64,
    ) -> Result<(), FemError> {
        let Some(j) = cell_j else {
            return Ok(());
        };
        let keep = |requested: Option<f64>| -> Result<Kept, FemError> {
            Ok(Kept {
                t: lvl.t,
                requested,
                mesh: setup.motion.mesh_at(setup.mesh_travel(lvl.x))?,
                i: lvl.i,
                loss: eddy_total,
                a: lvl.a.clone(),
                j: j.clone(),
            })
        };
        while self
            .pending
            .first()
            .is_some_and(|&t| lvl.t >= t - setup.t_tol)
        {
            let t = self.pending.remove(0);
            self.kept.push(keep(Some(t))?);
        }
        if self.peak_wanted && self.peak.as_ref().is_none_or(|k| eddy_total > k.loss) {
            self.peak = Some(keep(None)?);
        }
        Ok(())
    }

    /// The kept fields (requested times first, in order, then the peak), each with its mesh.
    pub(super) fn finish(self, setup: &Setup) -> Vec<CurrentSnapshot> {
        let p = setup.p;
        let mut out = Vec::new();
        for k in self.kept.into_iter().chain(self.peak) {
            let mesh = k.mesh;
            let cell_sigma = mesh
                .cell_region
                .iter()
                .map(|&r| p.sigma_s_per_m[r])
                .collect();
            out.push(CurrentSnapshot {
                t_s: k.t,
                requested_t_s: k.requested,
                gap_m: mesh.gap_m,
                current_a: k.i,
                eddy_loss_w: k.loss,
                mesh,
                a_nodes: k.a,
                cell_j_a_per_m2: k.j,
                cell_sigma_s_per_m: cell_sigma,
            });
        }
        out
    }
}
