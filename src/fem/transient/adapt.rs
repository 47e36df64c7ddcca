//! Error control of the transient's mesh: the mesh is refined during the run, where and when
//! the eddy currents need it.
//!
//! # Method
//! The run starts on a coarse mesh and checks its spatial error at times that grow
//! geometrically, t_k = t_1 r^k (t_1 = [`FIRST_CHECK_FRACTION`] of the end time, r =
//! [`CHECK_RATIO`], and the end time), on which the step control lands. At a check the accepted
//! step's field gets the two-level bound of `super::estimate` (coil current, flux linkage and
//! force, each relative to its full scale: the larger of its largest magnitude over the run on
//! the start mesh, a pilot run made first, and its largest magnitude so far; see "Full scales"
//! below). When the largest of the three
//! exceeds [`SPACE_SHARE`] of the tolerance, the cells carrying a share of the indicator
//! (Doerfler marking, the share and the refinement from [`marking`]) are refined
//! (longest-edge bisection, or split into four when the estimate is far above the target,
//! [`crate::mesh::refine`]; both keep the gap morph valid), the time levels of the last passed
//! check are prolongated onto the finer mesh (exactly: a P1/P2 field on a cell is one on its
//! children, [`crate::fem::probe::prolongate`]) and the run goes on from that check (before
//! the first: from rest). The mesh is only refined, never coarsened: the skin layer
//! resolved at early checks stays resolved, and the later checks add the refinement the
//! deeper-diffused field and, finally, the static field need.
//!
//! Every step after a passed check is therefore computed on a mesh that passes the next one,
//! and what a check estimates (the error of its own step) is the error the field carries into
//! the following steps: for diffusion problems an error control of the spatial residual at each
//! time, with the time steps' own local-error control beside it, bounds the error at later times
//! up to a logarithmic stability factor (Eriksson and Johnson, SIAM J. Numer. Anal. 28(1), 1991;
//! 32(3), 1995). The other half of the tolerance is left to the time integration: the steps'
//! local-error tolerance becomes at most [`time_rtol`] of it
//! ([`super::settings::StepControl::Adaptive`]; its global error measured, not estimated).
//!
//! The first check is at 0.2 % of the end time (10 us of a 5 ms run), where the field has
//! reached sqrt(0.2 %) ~ 1/22 of the depth it reaches by the end. When it refines, the run
//! starts again from rest on the finer mesh, so that every step of the record ran on a mesh
//! that passed the check after it. (Until 2026-12-25 it went on from a state kept at a quarter
//! of the first check's time, computed on the start mesh: on the prototype's 5 V step the
//! current at 1 us was then 120 % off GetDP and 2 % at 10 us, and on the cylinder check of
//! validation/transient.md the check at 0.02 tau passed at 4.7e-4 while the true error was
//! 3.4e-3; from rest, 5e-3 at 1 us, 9e-4 at 10 us, and the cylinder within 4.6e-4 at every
//! check, section 10.)
//!
//! # Full scales
//! A relative error is only as meaningful as its scale. Relative to each output's magnitude so
//! far (the rule until 2026-12-25), the first checks judged the tiny values of the first
//! microseconds, when a step's field is a skin layer a few um deep: the prototype's 5 ms
//! voltage step refined to 26.5k nodes at its first check (10 us, where the current is 7 % of
//! its final value and the force 0.03 %), and a 0.1 ms current step at 1e-2 to 58k nodes at
//! 0.2 us. Nothing read from a transient (the operating time, a peak force, the flux linkage
//! at contact) is read against those values: the tolerance is on each output's full scale,
//! its largest magnitude over the run, as a waveform's accuracy is quoted. The full scales
//! come from the run on the start mesh (one uncontrolled run before the controlled one, about
//! 0.4 s on the prototype; its own error, about 1 % on the bundled start meshes, is that of
//! the scales, not of the bounds), and a check takes the larger of that and the magnitude so
//! far. Measured
//! (validation/transient.md section 12): the 5 ms step on 11k nodes instead of 27k, within
//! 3.3e-4 / 1.6e-4 / 2.4e-4 of GetDP's full scales (pointwise from 50 us on: 1.2e-3 in current
//! and 1.5e-3 in force at 50 us, where they are 18 % and 0.7 % of their final values).
//!
//! A passed check whose bound is above [`AHEAD_SHARE`] of its target refines ahead, towards
//! [`AHEAD_AIM`] of it, and the run goes on from it: the diffusing field's error grows between
//! checks, and the next check would otherwise fail and compute the interval again.
//!
//! The tolerance is one number for the whole run: `[mesh] target_error` of the file when it
//! has one, else [`DEFAULT_TOLERANCE`] ([`tolerance_of`], the one place that reads it).

use serde::Serialize;

use super::plate::Plate;
use super::problem::MeshMotion;
use crate::fem::FemError;
use crate::geometry::Geometry;
use crate::mesh::{Mesh, MorphableMesh};

/// The tolerance on the relative error of the coil current, flux linkage and force of a file
/// with `mesh.adapt = false` (the static default, [`crate::geometry::DEFAULT_TARGET_ERROR`]):
/// the order a designer needs for the operating time and the
/// force (0.1 %).
pub const DEFAULT_TOLERANCE: f64 = crate::geometry::DEFAULT_TARGET_ERROR;

/// Share of the tolerance given to the spatial error; the time steps' local-error control
/// (rtol) keeps the rest.
pub const SPACE_SHARE: f64 = 0.5;

/// The first check of the spatial error, as a fraction of the end time (see the module docs;
/// measured at 1 %, 0.5 %, 0.2 % and 0.1 % in validation/transient.md sections 9 and 10).
pub const FIRST_CHECK_FRACTION: f64 = 2e-3;

/// The time integration's global error against its local-error tolerance rtol, as
/// C rtol^(2/3) (BDF2 with local-error control: the global error of a dissipative problem
/// goes like rtol^(p / (p + 1))): measured on the prototype's 5 V step, plate held, against
/// the same run at rtol 1e-6, the force's worst error is 5.9e-4 at rtol 1e-4 and 1.4e-4 at
/// rtol 1e-5 (C = 0.27 and 0.30; current and flux linkage below it; validation/transient.md
/// section 11).
pub const TIME_ERROR_COEFFICIENT: f64 = 0.3;

/// The local-error tolerance of the steps that gives the time integration its share
/// (1 - [`SPACE_SHARE`]) of `tolerance`: ((1 - share) tolerance / C)^(3/2), C =
/// [`TIME_ERROR_COEFFICIENT`] (6.8e-5 at the default 1e-3). An error-controlled run steps at
/// this rtol or at its own when tighter.
pub fn time_rtol(tolerance: f64) -> f64 {
    ((1.0 - SPACE_SHARE) * tolerance / TIME_ERROR_COEFFICIENT).powf(1.5)
}

/// `settings` with the adaptive steps' rtol at most [`time_rtol`] of `tolerance` (an
/// error-controlled run's time share); unchanged without a tolerance or with fixed steps.
pub fn with_time_share(
    settings: super::TransientSettings,
    tolerance: Option<f64>,
) -> super::TransientSettings {
    let mut s = settings;
    if let (Some(tol), super::StepControl::Adaptive { rtol, .. }) = (tolerance, &mut s.control) {
        *rtol = rtol.min(time_rtol(tol));
    }
    s
}

/// A passed check whose estimate is above this share of its target refines ahead (towards
/// [`AHEAD_AIM`] of it; the run goes on from that check on the refined mesh). Measured on the
/// prototype's 5 ms voltage step (file without keys, tolerance 1e-3, validation/transient.md
/// section 12): without it 7.4 s CPU, 19 checks and 186 steps computed again; with 0.7 / 0.5
/// (share / aim) 6.2 s, 14 checks, 115 steps again; with 0.8 / 0.6 7.0 s.
pub const AHEAD_SHARE: f64 = 0.7;
/// The share of the target a refinement ahead aims at.
pub const AHEAD_AIM: f64 = 0.5;

/// Ratio of successive check times.
pub const CHECK_RATIO: f64 = 2.0;

/// Refinements allowed at one check before the run gives up.
pub const MAX_REFINEMENTS_PER_CHECK: usize = 12;

/// The coarsening of the file's sizes the error-controlled transient starts from when the file
/// has no `mesh.target_error` (its sizes are then the fine mesh a user asked for; with the key
/// they already are the coarse start, as in the bundled files' `mesh.refine = 6`): the static
/// adaptation's ([`crate::geometry::DEFAULT_START_COARSENING`]).
pub const START_COARSENING: f64 = crate::geometry::DEFAULT_START_COARSENING;

/// The transient's tolerance for `geom`: its mesh tolerance (`mesh.target_error`, the default
/// tolerance when the file has none, `--tolerance` when given), else [`DEFAULT_TOLERANCE`]
/// (`mesh.adapt = false`: the static solves are not adapted, the transient still is).
pub fn tolerance_of(geom: &Geometry) -> f64 {
    geom.mesh.target_error.unwrap_or(DEFAULT_TOLERANCE)
}

/// The mesh scale of the error-controlled transient's start mesh for a run asked at `scale`:
/// `scale` times the file's start factor ([`crate::geometry::MeshControls::start_factor`]: 1
/// when the file sets `mesh.target_error`, else [`START_COARSENING`]), capped at the largest
/// scale.
pub fn start_mesh_scale(geom: &Geometry, scale: f64) -> f64 {
    (scale * geom.mesh.start_factor).min(crate::geometry::MeshScale::MAX)
}

/// How the run controls its mesh.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize)]
pub struct SpaceControl {
    /// Tolerance on the relative error of current, flux linkage and force (the spatial
    /// bound must stay below [`SPACE_SHARE`] of it at every check).
    pub tolerance: f64,
    /// Refuse to refine beyond this many nodes.
    pub max_nodes: usize,
}

/// One check of the spatial error.
#[derive(Debug, Clone, Serialize)]
pub struct SpaceCheck {
    /// Time of the check, s.
    pub t_s: f64,
    /// Nodes of the mesh checked.
    pub nodes: usize,
    /// Bound on the relative error of the coil current (0 for a current drive).
    pub current_rel: f64,
    /// Bound on the relative error of the flux linkage.
    pub flux_linkage_rel: f64,
    /// Bound on the relative error of the force.
    pub force_rel: f64,
    /// Within [`SPACE_SHARE`] of the tolerance (else the mesh was refined and the interval
    /// since the last passed check computed again).
    pub passed: bool,
}

/// What the error control of the mesh did in a run.
#[derive(Debug, Clone, Serialize)]
pub struct SpaceReport {
    /// The tolerance (relative, on current, flux linkage and force).
    pub tolerance: f64,
    /// The run's full scales, from the run on the start mesh (a pilot run whose steps the
    /// record's counters do not include): each check's relative bound is on the larger of
    /// this and the output's magnitude so far.
    pub scales: Scales,
    /// Every check, failed ones included, in the order made.
    pub checks: Vec<SpaceCheck>,
    /// Nodes of the start mesh.
    pub start_nodes: usize,
    /// Nodes of the final mesh.
    pub final_nodes: usize,
    /// Unknowns of the field problem on the final mesh.
    pub final_unknowns: usize,
    /// Refinements made.
    pub refinements: usize,
    /// Accepted steps computed again after a refinement.
    pub recomputed_steps: usize,
    /// Per accepted step of the record: the spatial bounds of current (A), flux linkage (Wb)
    /// and force (N) of the check that covers it (the next passed check; its values hold for
    /// the steps since the previous one): its relative bounds times the scales it judged on.
    pub step_bound: Vec<[f64; 3]>,
}

impl SpaceReport {
    /// The relative spatial bound (current, flux linkage, force) of the passed checks: the
    /// largest over the run.
    pub fn worst(&self) -> [f64; 3] {
        let mut w = [0.0f64; 3];
        for c in self.checks.iter().filter(|c| c.passed) {
            w[0] = w[0].max(c.current_rel);
            w[1] = w[1].max(c.flux_linkage_rel);
            w[2] = w[2].max(c.force_rel);
        }
        w
    }
}

/// How a failed check refines its marked cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refinement {
    /// Longest-edge bisection (half the area).
    Bisect,
    /// Every marked cell split into four (half the size), neighbours closed by bisection
    /// ([`crate::mesh::refine::refine_split`]).
    Split,
}

/// The share of the estimated error a refinement marks (Doerfler's bulk parameter) and how the
/// marked cells are refined, when the estimate `worst` is `worst / target` above its target:
/// enough cells that, if each marked cell's contribution dropped to the fraction r a
/// refinement gives a smooth P_p field (a product of primal and dual errors of order p each:
/// bisection halves the area, sizes / sqrt 2, r = 2^-p; a split halves the sizes, r = 4^-p),
/// the total would reach the target in one round, theta = (1 - target / worst) / (1 - r); at
/// least [`DOERFLER_THETA`], at most 0.9. Bisection when it can reach the target within that
/// cap, else the split (a check costs a recomputed interval, so fewer and larger rounds pay:
/// from a coarse start the early skin layer needs its cells halved several times, which took
/// 8-13 bisection rounds at the first check; validation/transient.md section 10).
pub fn marking(worst: f64, target: f64, order: crate::mesh::Order) -> (f64, Refinement) {
    let p = match order {
        crate::mesh::Order::Linear => 1,
        crate::mesh::Order::Quadratic => 2,
    };
    let needed = 1.0 - target / worst.max(target);
    let bisect = needed / (1.0 - 0.5f64.powi(p));
    if bisect <= 0.9 {
        return (bisect.max(DOERFLER_THETA), Refinement::Bisect);
    }
    let split = needed / (1.0 - 0.25f64.powi(p));
    (split.clamp(DOERFLER_THETA, 0.9), Refinement::Split)
}

/// The check times of a run to `t_end`: t_1 r^k below t_end, and t_end.
pub fn check_times(t_end: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut t = FIRST_CHECK_FRACTION * t_end;
    while t < t_end * (1.0 - 1e-9) {
        out.push(t);
        t *= CHECK_RATIO;
    }
    out.push(t_end);
    out
}

/// Reference magnitudes of the step's outputs (the larger of the run's maxima so far, this
/// step included, and its full scales).
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct Scales {
    /// Current, A.
    pub current_a: f64,
    /// Flux linkage, Wb.
    pub flux_wb: f64,
    /// Force, N.
    pub force_n: f64,
}

impl Scales {
    /// The larger of each scale and `other`'s.
    pub fn max(self, other: Scales) -> Scales {
        Scales {
            current_a: self.current_a.max(other.current_a),
            flux_wb: self.flux_wb.max(other.flux_wb),
            force_n: self.force_n.max(other.force_n),
        }
    }
}

/// The mesh of a run after a refinement (owned; the problem's own mesh is borrowed).
pub(super) enum OwnedMotion {
    /// A refined fixed mesh.
    Fixed(Mesh),
    /// A refined morphable mesh and the plate.
    Moving {
        /// The refined morph.
        morph: MorphableMesh,
        /// The plate.
        plate: Plate,
    },
}

impl OwnedMotion {
    /// The mesh whose node values the time levels hold (see [`MeshMotion::base`]).
    pub(super) fn base(&self) -> &Mesh {
        match self {
            OwnedMotion::Fixed(m) => m,
            OwnedMotion::Moving { morph, .. } => &morph.base,
        }
    }

    /// The motion borrowing this mesh.
    pub(super) fn motion(&self) -> MeshMotion<'_> {
        match self {
            OwnedMotion::Fixed(m) => MeshMotion::Fixed(m),
            OwnedMotion::Moving { morph, plate } => MeshMotion::Moving {
                morph,
                plate: *plate,
            },
        }
    }
}

/// `motion` with the marked cells refined by `how`.
pub(super) fn refined(motion: &MeshMotion, marked: &[bool], how: Refinement) -> OwnedMotion {
    use crate::mesh::refine;
    match motion {
        MeshMotion::Fixed(m) => OwnedMotion::Fixed(match how {
            Refinement::Bisect => refine::refine(m, marked),
            Refinement::Split => refine::refine_split(m, marked),
        }),
        MeshMotion::Moving { morph, plate } => OwnedMotion::Moving {
            morph: match how {
                Refinement::Bisect => morph.refined(marked),
                Refinement::Split => morph.split(marked),
            },
            plate: *plate,
        },
    }
}

/// The nodal field `a` of `from` on `to`, a refinement of it.
pub(super) fn prolongated(from: &Mesh, a: &[f64], to: &Mesh) -> Result<Vec<f64>, FemError> {
    crate::fem::probe::prolongate(from, a, to).ok_or_else(|| {
        FemError::Mesh("the refined transient mesh is not a refinement of the previous one".into())
    })
}

/// Doerfler's bulk parameter: each refinement marks at least the fewest cells carrying this
/// share of the estimated error.
pub const DOERFLER_THETA: f64 = 0.5;

/// Marks (sets `marked[c]`) the fewest cells with the largest indicators whose sum is at least
/// `theta` of the total (Doerfler 1996).
pub(crate) fn doerfler_mark(indicator: &[f64], theta: f64, marked: &mut [bool]) {
    let total: f64 = indicator.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return;
    }
    let mut order: Vec<usize> = (0..indicator.len()).collect();
    order.sort_by(|&a, &b| indicator[b].total_cmp(&indicator[a]).then(a.cmp(&b)));
    let mut s = 0.0;
    for c in order {
        if s >= theta * total {
            break;
        }
        s += indicator[c];
        marked[c] = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Order;

    #[test]
    fn the_marking_reaches_the_target_in_one_round_for_smooth_fields_within_its_bounds() {
        // P2 bisection leaves a quarter: from 2x the target, (1 - 1/2) / (3/4) = 2/3
        let (theta, how) = marking(2.0, 1.0, Order::Quadratic);
        assert!((theta - 2.0 / 3.0).abs() < 1e-12 && how == Refinement::Bisect);
        // P1 bisection leaves a half: from 1.5x, (1/3) / (1/2) = 2/3
        let (theta, how) = marking(1.5, 1.0, Order::Linear);
        assert!((theta - 2.0 / 3.0).abs() < 1e-12 && how == Refinement::Bisect);
        // just above the target: Doerfler's 0.5
        assert_eq!(
            marking(1.01, 1.0, Order::Quadratic),
            (0.5, Refinement::Bisect)
        );
        // P2 from 4x: bisection would need (3/4) / (3/4) = 1 > 0.9, the split (3/4) / (15/16)
        let (theta, how) = marking(4.0, 1.0, Order::Quadratic);
        assert!((theta - 0.8).abs() < 1e-12 && how == Refinement::Split);
        // far above the target: split, capped
        assert_eq!(
            marking(100.0, 1.0, Order::Quadratic),
            (0.9, Refinement::Split)
        );
        // the switch is where bisection's share reaches the cap: P2 at 1 / (1 - 0.675)
        let w = 1.0 / (1.0 - 0.9 * 0.75);
        assert_eq!(
            marking(w * 0.999, 1.0, Order::Quadratic).1,
            Refinement::Bisect
        );
        assert_eq!(
            marking(w * 1.001, 1.0, Order::Quadratic).1,
            Refinement::Split
        );
    }

    #[test]
    fn checks_double_from_a_five_hundredth_of_the_end_time_and_end_on_it() {
        // 10 us, 20 us, ..., 2.56 ms, then the end time 5 ms
        let t = check_times(5e-3);
        assert_eq!(t.len(), 10);
        assert!((t[0] - 1e-5).abs() < 1e-18);
        for w in t.windows(2).take(8) {
            assert!((w[1] / w[0] - 2.0).abs() < 1e-12);
        }
        assert_eq!(*t.last().unwrap(), 5e-3);
    }
}
