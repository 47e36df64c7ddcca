//! Validation cases of the magnetic solver (documented in `validation/fem.md`): closed-form
//! magnetostatics (Biot-Savart on the axis of a thin loop and of a finite thick solenoid, the
//! reluctance model of a high-permeability gapped pot core), a manufactured solution, and the
//! force consistency between the two force methods and the co-energy derivative.

use std::f64::consts::PI;

use super::testmesh::{graded, lines, pot_core, structured, PotCoreMesh};
use super::*;
use crate::case::CaseResult;
use crate::materials::{MagneticLaw, MU0};
use crate::mesh::{Mesh, Order};

/// On-axis B_z of a uniform-current-density coil of rectangular cross-section r in [a1, a2],
/// z in [z1, z2], total ampere-turns `ni`, at axial position z0 (Biot-Savart, closed form).
pub fn thick_solenoid_axis_bz(a1: f64, a2: f64, z1: f64, z2: f64, ni: f64, z0: f64) -> f64 {
    let j = ni / ((a2 - a1) * (z2 - z1));
    let f = |t: f64| t * ((a2 + (a2 * a2 + t * t).sqrt()) / (a1 + (a1 * a1 + t * t).sqrt())).ln();
    0.5 * MU0 * j * (f(z2 - z0) - f(z1 - z0))
}

/// On-axis B_z of a thin loop of radius a carrying `i` at axial distance z.
pub fn loop_axis_bz(a: f64, i: f64, z: f64) -> f64 {
    MU0 * i * a * a / (2.0 * (a * a + z * z).powf(1.5))
}

/// An air mesh with one coil block r in [a1, a2], z in [z1, z2] (regions: air, coil).
fn coil_in_air(a1: f64, a2: f64, z1: f64, z2: f64, h: f64, extent: f64, order: Order) -> Mesh {
    let nseg = |a: f64, b: f64| ((b - a) / h).ceil().max(2.0) as usize;
    let mut rs = lines(&[(0.0, a1, nseg(0.0, a1)), (a1, a2, nseg(a1, a2))]);
    rs.extend_from_slice(&graded(a2, extent, h, 1.12, extent / 8.0)[1..]);
    let mut zs: Vec<f64> = graded(z1, -extent, h, 1.12, extent / 8.0)
        .into_iter()
        .rev()
        .collect();
    zs.pop();
    zs.extend(lines(&[(z1, z2, nseg(z1, z2))]));
    zs.extend_from_slice(&graded(z2, extent, h, 1.12, extent / 8.0)[1..]);
    structured(
        &rs,
        &zs,
        order,
        &["air", "coil"],
        |r, z| usize::from(r > a1 && r < a2 && z > z1 && z < z2),
        |_, _| 0.0,
    )
}

/// Solves the coil-in-air problem and returns the on-axis B_z (T) at the given z values.
fn coil_axis_field(
    mesh: &Mesh,
    turns: f64,
    current: f64,
    zs: &[f64],
) -> Result<Vec<f64>, FemError> {
    let air = MagneticLaw::Linear { mu_r: 1.0 };
    let model = MagneticModel {
        laws: vec![air.clone(), air],
        coils: vec![CoilSpec { region: 1, turns }],
        body: vec![false, false],
        moving: vec![false, false],
    };
    let eng = Engine::new(
        mesh,
        model,
        OuterCondition::Asymptotic { center_z_m: 0.0 },
        NewtonSettings::default(),
    )?;
    let prep = eng.prepare(mesh)?;
    let mut ls = eng.linear_solver();
    let sol = eng.solve(&prep, current, None, &mut ls)?;
    // On the axis B_z = lim 2 A / r. The mean B_z over a disc of radius rho is 2 A(rho) / rho
    // = B_z0 - rho^2 B_z0'' / 8 + O(rho^4); Richardson over rho and 2 rho removes the rho^2 term.
    let rho = 0.25e-3;
    zs.iter()
        .map(|&z| {
            let mean = |r: f64| -> Result<f64, FemError> {
                let (c, l) =
                    post::locate(mesh, [r, z]).ok_or(FemError::OutsideMesh { r_m: r, z_m: z })?;
                Ok(2.0 * post::a_at(mesh, &eng.topo.cells[c], &sol.a_phi, &l) / r)
            };
            Ok((4.0 * mean(rho)? - mean(2.0 * rho)?) / 3.0)
        })
        .collect()
}

fn finite_solenoid_cases() -> Vec<CaseResult> {
    let (a1, a2, z1, z2) = (2e-3, 3e-3, -1e-3, 1e-3);
    let (turns, current) = (100.0, 1.0);
    let zs = [0.0, 2e-3, 5e-3];
    let mesh = coil_in_air(a1, a2, z1, z2, 0.1e-3, 40e-3, Order::Quadratic);
    let computed = coil_axis_field(&mesh, turns, current, &zs);
    zs.iter()
        .enumerate()
        .map(|(k, &z)| {
            let exact = thick_solenoid_axis_bz(a1, a2, z1, z2, turns * current, z);
            let c = computed.as_ref().map(|v| v[k]).unwrap_or(f64::NAN);
            CaseResult::relative(
                &format!("fem/finite_solenoid_axis_z{:.0}mm", z * 1e3),
                "Biot-Savart closed form, thick solenoid on axis",
                "B_z on axis, T",
                exact,
                c,
                1e-3,
            )
        })
        .collect()
}

fn thin_loop_cases() -> Vec<CaseResult> {
    let (a, d) = (5e-3, 0.2e-3);
    let zs = [0.0, 5e-3];
    let mesh = coil_in_air(
        a - d / 2.0,
        a + d / 2.0,
        -d / 2.0,
        d / 2.0,
        0.1e-3,
        50e-3,
        Order::Quadratic,
    );
    let computed = coil_axis_field(&mesh, 1.0, 1.0, &zs);
    zs.iter()
        .enumerate()
        .map(|(k, &z)| {
            let c = computed.as_ref().map(|v| v[k]).unwrap_or(f64::NAN);
            CaseResult::relative(
                &format!("fem/thin_loop_axis_z{:.0}mm", z * 1e3),
                "Biot-Savart, circular loop on axis: mu0 I a^2 / (2 (a^2 + z^2)^1.5)",
                "B_z on axis, T",
                loop_axis_bz(a, 1.0, z),
                c,
                5e-3,
            )
        })
        .collect()
}

/// Reluctance model of the pot core in the high-permeability, small-gap limit: two gaps in
/// series (centre pole and outer wall faces); L = N^2 / R, F = Phi^2 / (2 mu0) (1/A1 + 1/A2).
pub fn pot_core_reluctance(gap: f64, turns: f64, current: f64) -> (f64, f64) {
    let mm: f64 = 1e-3;
    let a1 = PI * ((2.5 * mm).powi(2) - (1.2 * mm).powi(2));
    let a2 = PI * ((7.5 * mm).powi(2) - (6.0 * mm).powi(2));
    let rel = gap / (MU0 * a1) + gap / (MU0 * a2);
    let phi = turns * current / rel;
    (
        turns * turns / rel,
        phi * phi / (2.0 * MU0) * (1.0 / a1 + 1.0 / a2),
    )
}

/// (computed inductance, computed force) of the mu_r = 1e6 pot core at `gap` and 0.01 A.
pub fn gapped_core_solve(gap: f64) -> Result<(f64, f64), FemError> {
    let c = PotCoreMesh {
        h_device_m: 0.1e-3,
        gap_layers: 2,
        extent_m: 20e-3,
    };
    let mesh = pot_core(Order::Quadratic, gap, &c);
    let steel = MagneticLaw::Linear { mu_r: 1e6 };
    let air = MagneticLaw::Linear { mu_r: 1.0 };
    let model = MagneticModel {
        laws: vec![air.clone(), steel.clone(), air.clone(), steel, air],
        coils: vec![CoilSpec {
            region: testmesh::POT_COIL,
            turns: 252.0,
        }],
        body: vec![false, false, false, true, true],
        moving: vec![false, false, false, true, true],
    };
    let eng = Engine::new(
        &mesh,
        model,
        OuterCondition::Asymptotic { center_z_m: 2.5e-3 },
        NewtonSettings::default(),
    )?;
    let prep = eng.prepare(&mesh)?;
    let mut ls = eng.linear_solver();
    let s = eng.solve(&prep, 0.01, None, &mut ls)?;
    Ok((s.report.inductance_h, s.report.force_n))
}

fn gapped_core_cases() -> Vec<CaseResult> {
    let gap = 5e-6;
    let (l_exact, f_exact) = pot_core_reluctance(gap, 252.0, 0.01);
    let (l, f) = gapped_core_solve(gap).unwrap_or((f64::NAN, f64::NAN));
    vec![
        CaseResult::relative(
            "fem/gapped_core_inductance_5um",
            "reluctance model, mu_r = 1e6, two gaps in series",
            "inductance, H",
            l_exact,
            l,
            0.03,
        ),
        CaseResult::relative(
            "fem/gapped_core_force_5um",
            "reluctance model, mu_r = 1e6, two gaps in series",
            "force, N",
            f_exact,
            f,
            0.03,
        ),
    ]
}

/// All fem validation cases (fast).
pub fn validation_cases() -> Vec<CaseResult> {
    let mut v = finite_solenoid_cases();
    v.extend(thin_loop_cases());
    v.extend(gapped_core_cases());
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reluctance model is a small-gap limit: the FEM deviation (leakage and fringing,
    /// both O(g) relative to the gap terms) shrinks as the gap closes.
    #[test]
    fn gapped_core_approaches_the_reluctance_model_as_the_gap_closes() {
        let dev = |g: f64| {
            let (l, f) = gapped_core_solve(g).unwrap();
            let (le, fe) = pot_core_reluctance(g, 252.0, 0.01);
            ((l / le - 1.0).abs(), (f / fe - 1.0).abs())
        };
        let (l5, f5) = dev(5e-6);
        let (l20, f20) = dev(20e-6);
        assert!(
            l5 < 0.6 * l20,
            "inductance deviation 5 um {l5:e}, 20 um {l20:e}"
        );
        assert!(
            f5 < 0.01 && f20 < 0.03,
            "force deviation 5 um {f5:e}, 20 um {f20:e}"
        );
    }
}
