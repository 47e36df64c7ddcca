//! The error bound of a moving run's operating time, from the run's own estimates: the spatial
//! estimate of the force ([`super::adapt`], per step the check covering it) and the local-error
//! estimates of the plate travel (the step control's).
//!
//! # Method
//! An error dF(t) in the force moves the plate by the travel error e(t) of the linearised
//! equation of motion along the run,
//!
//! ```text
//! m e'' + c e' + (k - k_m(t)) e = dF(t),      e(0) = e'(0) = 0,
//! ```
//! with k_m = dF/dx the magnetic stiffness, bounded here by its constant-current value
//! 2 F / g (F ~ 1/g^2; at constant flux linkage, the other limit, k_m = 0): the larger k_m, the
//! faster an error grows, so this is the pessimistic one. With |dF| <= eps_F |F| (eps_F the
//! force's relative spatial estimate) the solution is the travel error the mesh can cause; the
//! time steps' local travel errors enter the same equation as jumps of e at their steps (their
//! magnitudes summed: the pessimistic sign). The plate reaches the clearance later or earlier by
//! dt = e(t_op) / v(t_op), v the impact velocity. The equation is integrated on the run's steps
//! (semi-implicit Euler), each part on its own.

use serde::Serialize;

use super::plate::Plate;
use super::record::TransientResult;

/// The two parts of an operating time's error bound, s.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct OperatingTimeBound {
    /// From the mesh: the force's spatial estimate carried through the motion.
    pub mesh_s: f64,
    /// From the time steps: their local travel errors carried through the motion.
    pub time_s: f64,
}

impl OperatingTimeBound {
    /// The bound, s (the two parts added).
    pub fn total_s(&self) -> f64 {
        self.mesh_s + self.time_s
    }
}

/// The bound of `r`'s operating time on `plate`, when the run reached the contact with a
/// positive impact velocity and carries a spatial estimate (an error-controlled run).
pub fn operating_time_bound(r: &TransientResult, plate: &Plate) -> Option<OperatingTimeBound> {
    let t_op = r.operating_time_s?;
    let v = r.impact_velocity_m_per_s.filter(|v| *v > 0.0)?;
    let space = r.space.as_ref()?;
    let n_op = r.t_s.iter().position(|&t| t >= t_op * (1.0 - 1e-12))?;
    let (m, c, k) = (
        plate.mass_kg,
        plate.damping_n_s_per_m,
        plate.stiffness_n_per_m,
    );
    // state (e, e') of the mesh part and of the time part
    let (mut xm, mut vm, mut xt, mut vt) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for n in 1..=n_op {
        let dt = r.t_s[n] - r.t_s[n - 1];
        let f = r.force_n[n].abs();
        let g = (r.gap_um[n] * 1e-6).max(f64::MIN_POSITIVE);
        let stiffness = k - 2.0 * f / g;
        let eps_f = space.step_bound_rel.get(n - 1).map_or(0.0, |b| b[2]);
        xt += r.travel_local_error_m.get(n).copied().unwrap_or(0.0);
        vm += dt * (eps_f * f - c * vm - stiffness * xm) / m;
        xm += dt * vm;
        vt += dt * (-c * vt - stiffness * xt) / m;
        xt += dt * vt;
    }
    Some(OperatingTimeBound {
        mesh_s: xm.abs() / v,
        time_s: xt.abs() / v,
    })
}
