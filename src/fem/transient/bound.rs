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
//! faster an error grows, so this is the pessimistic one. With |dF| <= its spatial bound (per
//! step, in N: the covering check's relative bound times the force scale that check judged
//! on, the run's full scale or more; not times the force at the step, which early in a step
//! response is a small share of that scale) the solution is the travel error the mesh can
//! cause; the time steps' local travel errors enter the same equation as jumps of e at their
//! steps (their magnitudes summed: the pessimistic sign). The plate reaches the clearance
//! later or earlier by dt = e(t_op) / v(t_op), v the impact velocity. The equation is
//! integrated on the run's steps (semi-implicit Euler), each part on its own.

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
    let steps = (1..=n_op).map(|n| Step {
        dt: r.t_s[n] - r.t_s[n - 1],
        force_n: r.force_n[n].abs(),
        gap_m: r.gap_um[n] * 1e-6,
        force_bound_n: space.step_bound.get(n - 1).map_or(0.0, |b| b[2]),
        travel_error_m: r.travel_local_error_m.get(n).copied().unwrap_or(0.0),
    });
    let (mesh_m, time_m) = travel_errors(plate, steps);
    Some(OperatingTimeBound {
        mesh_s: mesh_m / v,
        time_s: time_m / v,
    })
}

/// One step of the run as the travel error's equation reads it.
#[derive(Debug, Clone, Copy)]
struct Step {
    /// Step size, s.
    dt: f64,
    /// |F| at the step's end, N.
    force_n: f64,
    /// Gap at the step's end, m.
    gap_m: f64,
    /// Bound on the force's spatial error over the step, N.
    force_bound_n: f64,
    /// The step's local travel error, m.
    travel_error_m: f64,
}

/// The travel errors (m, magnitudes) at the end of `steps` that the force's spatial bound
/// (mesh part) and the steps' local travel errors (time part) cause on `plate`, each from
/// the linearised equation of motion of the module docs (semi-implicit Euler).
fn travel_errors(plate: &Plate, steps: impl Iterator<Item = Step>) -> (f64, f64) {
    let (m, c, k) = (
        plate.mass_kg,
        plate.damping_n_s_per_m,
        plate.stiffness_n_per_m,
    );
    // state (e, e') of the mesh part and of the time part
    let (mut xm, mut vm, mut xt, mut vt) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for s in steps {
        let stiffness = k - 2.0 * s.force_n / s.gap_m.max(f64::MIN_POSITIVE);
        xt += s.travel_error_m;
        vm += s.dt * (s.force_bound_n - c * vm - stiffness * xm) / m;
        xm += s.dt * vm;
        vt += s.dt * (-c * vt - stiffness * xt) / m;
        xt += s.dt * vt;
    }
    (xm.abs(), xt.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plate on its spring, critically damped twice over (settles in a few ms).
    fn plate() -> Plate {
        let (m, k) = (1e-3, 2000.0);
        Plate {
            mass_kg: m,
            stiffness_n_per_m: k,
            damping_n_s_per_m: 4.0 * (k * m).sqrt(),
            gap0_m: 100e-6,
            clearance_m: 50e-6,
        }
    }

    /// The mesh part carries the force's absolute bound: with no force at all yet (the start
    /// of a step response, where a bound relative to the force at the step would be 0) a
    /// constant bound dF settles to the spring's static deflection dF / k, as the closed form
    /// of m e'' + c e' + k e = dF says.
    #[test]
    fn a_constant_force_bound_settles_to_the_static_deflection_even_at_zero_force() {
        let p = plate();
        let df = 1e-3;
        let steps = (0..20_000).map(|_| Step {
            dt: 1e-6,
            force_n: 0.0,
            gap_m: 100e-6,
            force_bound_n: df,
            travel_error_m: 0.0,
        });
        let (mesh, time) = travel_errors(&p, steps);
        let exact = df / p.stiffness_n_per_m;
        assert!((mesh / exact - 1.0).abs() < 1e-3, "{mesh} vs {exact}");
        assert_eq!(time, 0.0);
    }

    /// The magnetic stiffness 2 F / g softens the spring: the same bound with a force F
    /// settles to dF / (k - 2 F / g), larger.
    #[test]
    fn the_magnetic_stiffness_enlarges_the_carried_force_bound() {
        let p = plate();
        let (df, f, g) = (1e-3, 0.04, 100e-6);
        let steps = (0..40_000).map(|_| Step {
            dt: 1e-6,
            force_n: f,
            gap_m: g,
            force_bound_n: df,
            travel_error_m: 0.0,
        });
        let (mesh, _) = travel_errors(&p, steps);
        let exact = df / (p.stiffness_n_per_m - 2.0 * f / g);
        assert!((mesh / exact - 1.0).abs() < 1e-3, "{mesh} vs {exact}");
    }
}
