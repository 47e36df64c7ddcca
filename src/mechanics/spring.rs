//! The flat spring: a parametric cross-shaped spring (n radial arms between a rigid hub and a
//! clamped outer ring) or a general spring made of polyline arms (meanders, narrow arms), both
//! modelled as a 3-D Timoshenko frame ([`super::frame`]) and condensed to the hub's 6x6 stiffness.
//!
//! Closed forms for n = 4 straight radial arms of length L = r_ring - r_hub, width w (in the
//! spring plane), thickness t, Euler-Bernoulli (no shear deformation):
//! - axial (out-of-plane) k_z = 4 * 12 E (w t^3 / 12) / L^3 = 4 E w t^3 / L^3 (each arm guided,
//!   the hub does not tilt by symmetry);
//! - in-plane, force along one arm pair: the two arms along the force act axially (E w t / L each)
//!   and the two across it bend about their strong axis as guided beams (E t w^3 / L^3 each):
//!   k_x = 2 E w t / L + 2 E t w^3 / L^3 (the formula of the engineering notes; checked here).
//!   With shear deformation the strong-axis term is divided by (1 + Phi), Phi = E w^2 / (kappa G L^2),
//!   which is not small for stubby arms (w/L = 0.3 gives Phi ~ 0.3);
//! - rocking about x: the arms along y bend with end translation theta r_h and end rotation theta,
//!   K = E I_y / (L^3 (1+Phi)) (12 r_h^2 + 12 L r_h + (4 + Phi) L^2) each, the arms along x twist
//!   (G J / L each).
//!
//! Stress at full stroke: the hub is displaced axially by the stroke with free rotations held at
//! zero (the shaft is guided by symmetry); the largest von Mises stress gives the safety factors
//! against proof strength (static) and, for the 0 -> stroke load cycle, against fatigue with a
//! Goodman line: 1/SF = sigma_a / sigma_f + sigma_m / sigma_uts.

use serde::{Deserialize, Serialize};

use super::frame::{Element, Frame, Mat6, Section, Support};
use super::MechanicsError;

/// Mechanical constants of the spring material (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpringMaterial {
    /// Name of the material (for reports).
    pub name: String,
    /// Young's modulus E, Pa.
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio nu.
    pub poisson: f64,
    /// 0.2 % proof strength, Pa.
    pub proof_strength_pa: f64,
    /// Fatigue strength (fully reversed, high cycle), Pa.
    pub fatigue_strength_pa: f64,
    /// Ultimate tensile strength, Pa.
    pub tensile_strength_pa: f64,
    /// kg/m^3
    pub density_kg_m3: f64,
}

impl SpringMaterial {
    /// Phosphor bronze C5191P-H (JIS H3110). E 110 GPa nominal (105-115), nu 0.33, tensile
    /// 590 MPa (JIS minimum, 590-685). Proof and fatigue strength are NOT published for this
    /// grade: 586 MPa (C51900 H04 yield) and 150 MPa (lower end of C51000 fatigue 150-185 MPa)
    /// are proxies (assumed). Density 8800 kg/m^3 (assumed, typical phosphor bronze).
    pub fn c5191p_h() -> Self {
        SpringMaterial {
            name: "C5191P-H".into(),
            youngs_modulus_pa: 110e9,
            poisson: 0.33,
            proof_strength_pa: 586e6,
            fatigue_strength_pa: 150e6,
            tensile_strength_pa: 590e6,
            density_kg_m3: 8800.0,
        }
    }
}

/// One arm: a polyline in the spring plane (z = 0) from the hub (first point, rigidly linked
/// to the hub) to the ring (last point, clamped), with a width and thickness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Arm {
    /// Points (x, y), m; at least two.
    pub points_m: Vec<[f64; 2]>,
    /// Width in the spring plane, m.
    pub width_m: f64,
    /// Thickness (out of plane), m.
    pub thickness_m: f64,
}

/// A flat spring made of arms between a rigid hub (centre at the origin) and a clamped ring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Spring {
    /// The arms, each a polyline from the hub to the ring.
    pub arms: Vec<Arm>,
    /// The spring's material.
    pub material: SpringMaterial,
    /// Elements per polyline segment.
    pub elements_per_segment: usize,
    /// Timoshenko shear deformation (true) or Euler-Bernoulli (false).
    pub shear_deformation: bool,
}

/// Hub stiffness of a spring (SI), dof order (u_x, u_y, u_z, theta_x, theta_y, theta_z).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SpringStiffness {
    /// The condensed 6x6 matrix, row-major.
    pub matrix: [[f64; 6]; 6],
    /// Out-of-plane (axial) k_z, N/m: `K[2][2]`.
    pub axial_n_per_m: f64,
    /// In-plane k_x with rotations free (1 / `C[0][0]`, C = K^-1), N/m.
    pub lateral_n_per_m: f64,
    /// Rocking stiffness about x with the translations free (1 / `C[3][3]`), N m/rad.
    pub rocking_nm_per_rad: f64,
    /// Torsion about the axis, N m/rad: `K[5][5]`.
    pub torsion_nm_per_rad: f64,
}

/// Stress at a given axial stroke.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SpringStress {
    /// Axial hub displacement, m.
    pub stroke_m: f64,
    /// Largest von Mises stress, Pa.
    pub max_von_mises_pa: f64,
    /// proof strength / max stress.
    pub safety_factor_proof: f64,
    /// Goodman safety factor for the 0 -> stroke cycle.
    pub safety_factor_fatigue: f64,
}

impl Spring {
    /// A cross-shaped spring: `n_arms` straight radial arms from `hub_radius_m` to
    /// `ring_radius_m`, the first along +x.
    pub fn cross(
        n_arms: usize,
        hub_radius_m: f64,
        ring_radius_m: f64,
        width_m: f64,
        thickness_m: f64,
        material: SpringMaterial,
    ) -> Self {
        let arms = (0..n_arms)
            .map(|k| {
                let a = 2.0 * std::f64::consts::PI * k as f64 / n_arms as f64;
                let (c, s) = (a.cos(), a.sin());
                Arm {
                    points_m: vec![
                        [hub_radius_m * c, hub_radius_m * s],
                        [ring_radius_m * c, ring_radius_m * s],
                    ],
                    width_m,
                    thickness_m,
                }
            })
            .collect();
        Spring {
            arms,
            material,
            elements_per_segment: 6,
            shear_deformation: true,
        }
    }

    /// Checks the values, naming the first bad one.
    pub fn validate(&self) -> Result<(), MechanicsError> {
        let bad = |field: &str, problem: &str| {
            Err(MechanicsError::field("spring", field, problem.to_string()))
        };
        if self.arms.is_empty() {
            return bad("arms", "a spring needs at least one arm");
        }
        if self.elements_per_segment == 0 {
            return bad("elements_per_segment", "must be at least 1");
        }
        let m = &self.material;
        for (name, v) in [
            ("youngs_modulus_gpa", m.youngs_modulus_pa),
            ("proof_strength_mpa", m.proof_strength_pa),
            ("fatigue_strength_mpa", m.fatigue_strength_pa),
            ("tensile_strength_mpa", m.tensile_strength_pa),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, &format!("must be positive and finite, got {v}"));
            }
        }
        if !(m.poisson > -1.0 && m.poisson < 0.5) {
            return bad(
                "poisson",
                &format!("must lie in (-1, 0.5), got {}", m.poisson),
            );
        }
        for (i, a) in self.arms.iter().enumerate() {
            if a.points_m.len() < 2 {
                return bad(&format!("arm[{i}].points_mm"), "needs at least two points");
            }
            for (n, v) in [("width_mm", a.width_m), ("thickness_mm", a.thickness_m)] {
                if !(v.is_finite() && v > 0.0) {
                    return bad(
                        &format!("arm[{i}].{n}"),
                        &format!("must be positive, got {v}"),
                    );
                }
            }
            for w in a.points_m.windows(2) {
                let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
                if !(d.is_finite() && d > 0.0) {
                    return bad(
                        &format!("arm[{i}].points_mm"),
                        "repeated or non-finite point",
                    );
                }
            }
        }
        Ok(())
    }

    /// The frame model: each arm's first point is linked to the hub, its last point clamped.
    pub fn frame(&self) -> Result<Frame, MechanicsError> {
        self.validate()?;
        let m = &self.material;
        let mut f = Frame {
            nodes: vec![],
            supports: vec![],
            elements: vec![],
            master_m: [0.0; 3],
        };
        for a in &self.arms {
            let s = Section::rectangle(
                m.youngs_modulus_pa,
                m.poisson,
                a.width_m,
                a.thickness_m,
                self.shear_deformation,
            );
            let mut prev = f.nodes.len();
            f.nodes.push([a.points_m[0][0], a.points_m[0][1], 0.0]);
            f.supports.push(Support::Hub);
            let nseg = a.points_m.len() - 1;
            for (iseg, w) in a.points_m.windows(2).enumerate() {
                let ne = self.elements_per_segment;
                for k in 1..=ne {
                    let u = k as f64 / ne as f64;
                    let p = [
                        w[0][0] + u * (w[1][0] - w[0][0]),
                        w[0][1] + u * (w[1][1] - w[0][1]),
                        0.0,
                    ];
                    let last = iseg + 1 == nseg && k == ne;
                    f.nodes.push(p);
                    f.supports.push(if last {
                        Support::Clamped
                    } else {
                        Support::Free
                    });
                    let cur = f.nodes.len() - 1;
                    f.elements.push(Element {
                        a: prev,
                        b: cur,
                        section: s,
                        z_ref: [0.0, 0.0, 1.0],
                    });
                    prev = cur;
                }
            }
        }
        Ok(f)
    }

    /// Hub stiffness from the frame model.
    pub fn stiffness(&self) -> Result<SpringStiffness, MechanicsError> {
        let k = self.frame()?.hub_stiffness()?;
        summarize(&k)
    }

    /// Stress with the hub moved axially by `stroke_m` (rotations and in-plane motion held).
    pub fn stress_at_stroke(&self, stroke_m: f64) -> Result<SpringStress, MechanicsError> {
        let st = self
            .frame()?
            .stresses(&[0.0, 0.0, stroke_m, 0.0, 0.0, 0.0])?;
        let smax = st.iter().map(|s| s.von_mises_pa).fold(0.0, f64::max);
        let m = &self.material;
        let sa = 0.5 * smax;
        let goodman = sa / m.fatigue_strength_pa + sa / m.tensile_strength_pa;
        let inf_if_zero = |x: f64, y: f64| if y > 0.0 { x / y } else { f64::INFINITY };
        Ok(SpringStress {
            stroke_m,
            max_von_mises_pa: smax,
            safety_factor_proof: inf_if_zero(m.proof_strength_pa, smax),
            safety_factor_fatigue: inf_if_zero(1.0, goodman),
        })
    }

    /// Arm mass (all arms), kg, from the material density.
    pub fn arm_mass_kg(&self) -> f64 {
        self.arms
            .iter()
            .map(|a| {
                let len: f64 = a
                    .points_m
                    .windows(2)
                    .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
                    .sum();
                len * a.width_m * a.thickness_m * self.material.density_kg_m3
            })
            .sum()
    }
}

/// CALIBRATION helper (an explicit, reported fit, never applied silently): the common arm
/// width (m) for which the frame model's axial stiffness equals `target_n_per_m`, by bisection
/// on [w/10, 10 w] (k_z grows monotonically with the width).
pub fn fit_arm_width(spring: &Spring, target_n_per_m: f64) -> Result<f64, MechanicsError> {
    let with = |w: f64| -> Result<f64, MechanicsError> {
        let mut s = spring.clone();
        for a in s.arms.iter_mut() {
            a.width_m = w;
        }
        Ok(s.stiffness()?.axial_n_per_m - target_n_per_m)
    };
    let w0 = spring.arms.first().map_or(1e-3, |a| a.width_m);
    let (mut a, mut b) = (0.1 * w0, 10.0 * w0);
    if with(a)? > 0.0 || with(b)? < 0.0 {
        return Err(MechanicsError::NoArmWidth {
            lo_m: a,
            hi_m: b,
            target_n_per_m,
        });
    }
    for _ in 0..80 {
        let m = 0.5 * (a + b);
        if with(m)? > 0.0 {
            b = m;
        } else {
            a = m;
        }
    }
    Ok(0.5 * (a + b))
}

/// Reduces a 6x6 hub matrix to the named stiffnesses.
pub fn summarize(k: &Mat6) -> Result<SpringStiffness, MechanicsError> {
    let c = k.try_inverse().ok_or(MechanicsError::Singular {
        matrix: "spring hub stiffness",
        meaning: "a free rigid-body mode",
    })?;
    let mut matrix = [[0.0; 6]; 6];
    for (i, row) in matrix.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = k[(i, j)];
        }
    }
    Ok(SpringStiffness {
        matrix,
        axial_n_per_m: k[(2, 2)],
        lateral_n_per_m: 1.0 / c[(0, 0)],
        rocking_nm_per_rad: 1.0 / c[(3, 3)],
        torsion_nm_per_rad: k[(5, 5)],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    fn four_arm(shear: bool) -> (Spring, f64, f64, f64, f64) {
        let (rh, ro, w, t) = (1.5e-3, 6.5e-3, 1.2e-3, 0.1e-3);
        let mut s = Spring::cross(4, rh, ro, w, t, SpringMaterial::c5191p_h());
        s.shear_deformation = shear;
        (s, rh, ro - rh, w, t)
    }

    #[test]
    fn four_arm_axial_stiffness_is_4_e_w_t3_over_l3() {
        let (s, _, l, w, t) = four_arm(false);
        let e = s.material.youngs_modulus_pa;
        let k = s.stiffness().unwrap();
        assert!(rel(k.axial_n_per_m, 4.0 * e * w * t.powi(3) / l.powi(3)) < 1e-6);
    }

    #[test]
    fn four_arm_in_plane_stiffness_matches_axial_plus_strong_bending() {
        let (s, _, l, w, t) = four_arm(false);
        let e = s.material.youngs_modulus_pa;
        let k = s.stiffness().unwrap();
        let kx = 2.0 * e * w * t / l + 2.0 * e * t * w.powi(3) / l.powi(3);
        // K[0][0] is the in-plane stiffness with the hub's rotations held; by symmetry the
        // rotations do not couple to u_x, so 1/C[0][0] is the same.
        assert!(rel(k.matrix[0][0], kx) < 1e-6);
        assert!(rel(k.lateral_n_per_m, kx) < 1e-6);
    }

    #[test]
    fn four_arm_timoshenko_strong_bending_term_is_divided_by_one_plus_phi() {
        let (s, _, l, w, t) = four_arm(true);
        let m = &s.material;
        let e = m.youngs_modulus_pa;
        let g = e / (2.0 * (1.0 + m.poisson));
        let phi = 12.0 * e * (t * w.powi(3) / 12.0) / (5.0 / 6.0 * g * w * t * l * l);
        let phi_z = 12.0 * e * (w * t.powi(3) / 12.0) / (5.0 / 6.0 * g * w * t * l * l);
        let k = s.stiffness().unwrap();
        let kx = 2.0 * e * w * t / l + 2.0 * e * t * w.powi(3) / (l.powi(3) * (1.0 + phi));
        assert!(rel(k.lateral_n_per_m, kx) < 1e-6);
        let kz = 4.0 * e * w * t.powi(3) / (l.powi(3) * (1.0 + phi_z));
        assert!(rel(k.axial_n_per_m, kz) < 1e-6);
        // The shear correction is not negligible for these arms (w/L = 0.24).
        assert!(phi > 0.1, "phi = {phi}");
    }

    #[test]
    fn four_arm_rocking_and_torsion_match_closed_forms() {
        for shear in [false, true] {
            let (s, rh, l, w, t) = four_arm(shear);
            let m = &s.material;
            let sec = Section::rectangle(m.youngs_modulus_pa, m.poisson, w, t, shear);
            let e = m.youngs_modulus_pa;
            let k = s.stiffness().unwrap();
            let pz = sec.phi(sec.iy_m4, l);
            let cz = e * sec.iy_m4 / (l.powi(3) * (1.0 + pz));
            let rock_arm = cz * (12.0 * rh * rh + 12.0 * l * rh + (4.0 + pz) * l * l);
            let twist = sec.shear_modulus_pa * sec.torsion_j_m4 / l;
            let rock = 2.0 * rock_arm + 2.0 * twist;
            assert!(
                rel(k.matrix[3][3], rock) < 1e-6,
                "{} {rock}",
                k.matrix[3][3]
            );
            let py = sec.phi(sec.iz_m4, l);
            let cy = e * sec.iz_m4 / (l.powi(3) * (1.0 + py));
            let tors = 4.0 * cy * (12.0 * rh * rh + 12.0 * l * rh + (4.0 + py) * l * l);
            assert!(rel(k.torsion_nm_per_rad, tors) < 1e-6);
        }
    }

    #[test]
    fn meandering_arm_is_softer_than_straight_arm() {
        let (straight, rh, _, w, t) = four_arm(true);
        let mut meander = straight.clone();
        for a in meander.arms.iter_mut() {
            let (p0, p1) = (a.points_m[0], a.points_m[1]);
            let d = [p1[0] - p0[0], p1[1] - p0[1]];
            let n = [-d[1] * 0.3, d[0] * 0.3];
            let mid = |u: f64, s: f64| [p0[0] + u * d[0] + s * n[0], p0[1] + u * d[1] + s * n[1]];
            a.points_m = vec![
                p0,
                mid(0.25, 0.0),
                mid(0.25, 1.0),
                mid(0.75, 1.0),
                mid(0.75, 0.0),
                p1,
            ];
        }
        let ks = straight.stiffness().unwrap();
        let km = meander.stiffness().unwrap();
        assert!(km.axial_n_per_m < ks.axial_n_per_m);
        assert!(km.lateral_n_per_m < ks.lateral_n_per_m);
        let _ = (rh, w, t);
    }

    #[test]
    fn stroke_stress_matches_guided_beam_root_moment() {
        // Guided beam, end deflection d: M = 6 E I d / L^2 at both ends, sigma = M (t/2) / I.
        let (s, _, l, _, t) = four_arm(false);
        let e = s.material.youngs_modulus_pa;
        let d = 50e-6;
        let st = s.stress_at_stroke(d).unwrap();
        let sigma = 6.0 * e * d / (l * l) * (t / 2.0);
        assert!(rel(st.max_von_mises_pa, sigma) < 1e-6);
        assert!(st.safety_factor_proof > 1.0 && st.safety_factor_fatigue > 1.0);
        assert!(st.safety_factor_fatigue < st.safety_factor_proof);
    }

    #[test]
    fn width_fit_reproduces_the_target_axial_stiffness() {
        let s = Spring::cross(
            4,
            1.5e-3,
            6.5e-3,
            1.5e-3,
            0.1e-3,
            SpringMaterial::c5191p_h(),
        );
        let w = fit_arm_width(&s, 5000.0).unwrap();
        let mut f = s.clone();
        for a in f.arms.iter_mut() {
            a.width_m = w;
        }
        assert!((f.stiffness().unwrap().axial_n_per_m / 5000.0 - 1.0).abs() < 1e-9);
        // Nearly linear in w: about 1.5 mm x 5000 / 5273.
        assert!((w - 1.5e-3 * 5000.0 / 5273.27).abs() < 2e-6, "{w}");
    }

    #[test]
    fn bad_spring_values_are_rejected_with_the_field_name() {
        let (mut s, ..) = four_arm(true);
        s.arms[1].thickness_m = -1e-4;
        let e = s.stiffness().unwrap_err().to_string();
        assert!(e.contains("arm[1].thickness_mm"), "{e}");
        let (mut s, ..) = four_arm(true);
        s.material.youngs_modulus_pa = f64::NAN;
        assert!(s
            .stiffness()
            .unwrap_err()
            .to_string()
            .contains("youngs_modulus_gpa"));
    }
}
