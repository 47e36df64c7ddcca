//! Contact of the shaft tip with the carriage, the lateral stiffness chain and the carriage's
//! new first resonance.
//!
//! Hertz (sphere of radius R on a flat, Johnson, *Contact Mechanics*, 1985, Sect. 4.2):
//! 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2, contact radius a = (3 F R / (4 E*))^(1/3), approach
//! delta = a^2 / R, peak pressure p0 = 3 F / (2 pi a^2), normal stiffness dF/d delta = 2 E* a.
//! Mindlin (Johnson Sect. 7.2): no-slip tangential stiffness k_t = 8 G* a with
//! 1/G* = (2 - nu1)/G1 + (2 - nu2)/G2; with a tangential load Q < mu F the partial-slip
//! stiffness is k_t (1 - Q/(mu F))^(1/3); gross slip at Q = mu F (Coulomb).
//!
//! Chain at the contact point (springs in series): contact (Mindlin) -> shaft bending
//! (Timoshenko cantilever from the hub) -> spring hub (lateral translation, rocking through the
//! tip height h and their coupling, from the 6x6 hub matrix) -> stator (rigid).
//! Rotational stiffness imparted to the carriage: K_theta = r_c^2 k_chain (r_c the contact radius
//! from the pivot). New first mode: K_pivot = J (2 pi f0)^2 from the carriage's own mode,
//! J_eff = J + m_moving r_c^2 (the moving part moves laterally with the contact point; an upper
//! bound, since rocking lets its centre of mass move less), f1 = sqrt((K_pivot + K_theta)/J_eff)
//! / 2 pi. Damping: the carriage's own viscous coefficient c0 = 2 zeta0 sqrt(K_pivot J) is kept,
//! and the new path adds a hysteretic loss factor eta (assumed) as c = eta K_theta / omega1:
//! zeta1 = (c0 + eta K_theta / omega1) / (2 sqrt(K_total J_eff)).
//! Elastic face (partial rotational restraint, a calibration degree of freedom): the flat end
//! face, of land radius a (the shaft radius minus its edge chamfer), pressed on the elastic
//! carriage does not hold the tip's rotation rigidly: a rigid circular punch tilted by theta on
//! an elastic half-space carries M = (4/3) E* a^3 theta (Johnson, *Contact Mechanics*, Sect. 3.8;
//! the same as the rocking stiffness 8 G a^3 / (3 (1 - nu)) of a circular footing, Richart, Hall
//! and Woods 1970, Gazetas 1991), so K_rot = (4/3) E* a^3, with E* of the tip and carriage pair.
//! K_rot = 0 is the free tip (point contact, 111.5 Hz for the prototype), K_rot -> infinity the
//! rigidly guided tip (1507 Hz). With the tip restrained by K_rot, tip loads (F, M = -K_rot
//! theta) give u/F = C_uu - C_ut^2 K_rot / (1 + K_rot C_tt) from the tip compliance C (hub,
//! rocking lever and shaft): C_uu at K_rot = 0 and the guided C_uu - C_ut^2 / C_tt as K_rot ->
//! infinity. The land radius's plausible range for the prototype's 2 mm aluminium shaft: 0.5 to
//! 1.0 mm (edge breaks C0.2-C0.5, the usual default chamfers of turned parts, e.g. ISO 13715 /
//! JIS B 0701 edge conventions; 1.0 mm is a sharp edge). The punch is full-face (no lift-off:
//! the moment stays below F_n a / 3, checked by the stick margin).
//! Stick: the chain's tangential force at a carriage amplitude x (at the contact) is k_chain x;
//! it sticks while k_chain x < mu F_n: x_stick = mu F_n / k_chain, margin = x_stick / x_expected.

use serde::{Deserialize, Serialize};

use super::spring::SpringStiffness;

/// Elastic constants of one body (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Elastic {
    /// Young's modulus E, Pa.
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio nu.
    pub poisson: f64,
}

impl Elastic {
    /// Shear modulus G = E / (2 (1 + nu)), Pa.
    pub fn shear_modulus_pa(&self) -> f64 {
        self.youngs_modulus_pa / (2.0 * (1.0 + self.poisson))
    }
}

/// Hertz-Mindlin contact state.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct HertzContact {
    /// Normal force F (negative inputs taken as 0), N.
    pub normal_force_n: f64,
    /// Effective modulus E* of the pair, 1/E* = (1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b, Pa.
    pub effective_modulus_pa: f64,
    /// Effective shear modulus G* of the pair, 1/G* = (2 - nu_a)/G_a + (2 - nu_b)/G_b, Pa.
    pub effective_shear_modulus_pa: f64,
    /// Radius a of the contact circle, m.
    pub contact_radius_m: f64,
    /// Normal approach (indentation) delta, m.
    pub approach_m: f64,
    /// Peak pressure 3 F / (2 pi a^2) (the mean pressure for a flat punch, see [`flat_punch`]), Pa.
    pub peak_pressure_pa: f64,
    /// Normal contact stiffness 2 E* a, N/m.
    pub normal_stiffness_n_per_m: f64,
    /// Mindlin no-slip tangential stiffness, N/m.
    pub tangential_stiffness_n_per_m: f64,
}

/// Hertz contact of a sphere of radius `tip_radius_m` on a flat under `force_n` (> 0).
pub fn hertz(force_n: f64, tip_radius_m: f64, a: &Elastic, b: &Elastic) -> HertzContact {
    let e_star = 1.0
        / ((1.0 - a.poisson * a.poisson) / a.youngs_modulus_pa
            + (1.0 - b.poisson * b.poisson) / b.youngs_modulus_pa);
    let g_star =
        1.0 / ((2.0 - a.poisson) / a.shear_modulus_pa() + (2.0 - b.poisson) / b.shear_modulus_pa());
    let f = force_n.max(0.0);
    let r = (3.0 * f * tip_radius_m / (4.0 * e_star)).cbrt();
    HertzContact {
        normal_force_n: f,
        effective_modulus_pa: e_star,
        effective_shear_modulus_pa: g_star,
        contact_radius_m: r,
        approach_m: r * r / tip_radius_m,
        peak_pressure_pa: if r > 0.0 {
            3.0 * f / (2.0 * std::f64::consts::PI * r * r)
        } else {
            0.0
        },
        normal_stiffness_n_per_m: 2.0 * e_star * r,
        tangential_stiffness_n_per_m: 8.0 * g_star * r,
    }
}

/// A rigid flat circular face of radius `a_m` pressed with `force_n` (full-face contact):
/// Sneddon's normal stiffness 2 E* a and the no-slip tangential stiffness 8 G* a of the same
/// form as Mindlin's (Johnson Sect. 2.8 and 7.2); the edge pressure is singular, so
/// `peak_pressure_pa` holds the mean pressure F / (pi a^2).
pub fn flat_punch(force_n: f64, a_m: f64, a: &Elastic, b: &Elastic) -> HertzContact {
    let h = hertz(1.0, 1.0, a, b);
    let f = force_n.max(0.0);
    let (e_star, g_star) = (h.effective_modulus_pa, h.effective_shear_modulus_pa);
    HertzContact {
        normal_force_n: f,
        effective_modulus_pa: e_star,
        effective_shear_modulus_pa: g_star,
        contact_radius_m: a_m,
        approach_m: f / (2.0 * e_star * a_m),
        peak_pressure_pa: f / (std::f64::consts::PI * a_m * a_m),
        normal_stiffness_n_per_m: 2.0 * e_star * a_m,
        tangential_stiffness_n_per_m: if f > 0.0 { 8.0 * g_star * a_m } else { 0.0 },
    }
}

/// Mindlin partial-slip tangential stiffness at tangential load `q_n` (0 beyond gross slip).
pub fn partial_slip_stiffness(c: &HertzContact, mu: f64, q_n: f64) -> f64 {
    let ratio = q_n.abs() / (mu * c.normal_force_n);
    if ratio >= 1.0 || !ratio.is_finite() {
        0.0
    } else {
        c.tangential_stiffness_n_per_m * (1.0 - ratio).cbrt()
    }
}

/// Tip compliance matrix of a round shaft of diameter `d_m`, free length `h_m` (Timoshenko
/// cantilever from the hub), for tip loads (F_x, M_y) -> (u_x, theta_y):
/// [[h^3/(3EI) + h/(kappa G A), h^2/(2EI)], [h^2/(2EI), h/(EI)]], kappa = 6 (1 + nu)/(7 + 6 nu)
/// (Cowper 1966, solid circle).
pub fn shaft_tip_compliance(d_m: f64, h_m: f64, mat: &Elastic) -> [[f64; 2]; 2] {
    let i = std::f64::consts::PI * d_m.powi(4) / 64.0;
    let a = std::f64::consts::PI * d_m * d_m / 4.0;
    let kappa = 6.0 * (1.0 + mat.poisson) / (7.0 + 6.0 * mat.poisson);
    let ei = mat.youngs_modulus_pa * i;
    [
        [
            h_m.powi(3) / (3.0 * ei) + h_m / (kappa * mat.shear_modulus_pa() * a),
            h_m * h_m / (2.0 * ei),
        ],
        [h_m * h_m / (2.0 * ei), h_m / ei],
    ]
}

/// Lateral bending compliance of the shaft under a tip force with the tip free to rotate, m/N.
pub fn shaft_compliance(d_m: f64, h_m: f64, mat: &Elastic) -> f64 {
    shaft_tip_compliance(d_m, h_m, mat)[0][0]
}

/// How the carriage holds the shaft tip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TipCondition {
    /// Point contact (crowned tip): the tip is free to rotate (no moment).
    #[serde(alias = "Pinned")]
    Pinned,
    /// Flat face pressed on the carriage: the tip's rotation is held (a moment is transmitted,
    /// up to lift-off of the face edge at M = F_n a / 3 for a rigid flat punch).
    #[serde(alias = "Guided")]
    Guided,
    /// Elastic flat face: the tip's rotation is restrained by a rotational spring K_rot (N m/rad,
    /// `LateralChain::tip_rotational_stiffness_nm_per_rad`), between `Pinned` and `Guided`.
    #[serde(alias = "Restrained")]
    Restrained,
}

/// A flat face pressed on the carriage with elastic tilt: its contact and rotational restraint.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct ElasticFace {
    /// The face's normal and tangential contact (flat punch of the face radius).
    pub contact: HertzContact,
    /// Land radius of the face, m.
    pub face_radius_m: f64,
    /// K_rot = (4/3) E* a^3, N m/rad.
    pub rotational_stiffness_nm_per_rad: f64,
}

/// Flat face of land radius `face_radius_m` pressed with `force_n` (module docs).
pub fn elastic_face(force_n: f64, face_radius_m: f64, a: &Elastic, b: &Elastic) -> ElasticFace {
    let c = flat_punch(force_n, face_radius_m, a, b);
    ElasticFace {
        contact: c,
        face_radius_m,
        rotational_stiffness_nm_per_rad: 4.0 / 3.0 * c.effective_modulus_pa * face_radius_m.powi(3),
    }
}

/// The series chain at the contact point, compliances in m/N.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LateralChain {
    /// How the tip is held against rotation (pinned, guided or restrained).
    pub tip_condition: TipCondition,
    /// Spring lateral translation alone, `C[0][0]` (tip free to rotate).
    pub spring_lateral_m_per_n: f64,
    /// Spring rocking through the tip height, h^2 `C[4][4]` (tip free to rotate).
    pub spring_rocking_m_per_n: f64,
    /// Translation-rocking coupling, 2 h `C[0][4]` (may be negative).
    pub spring_coupling_m_per_n: f64,
    /// Shaft bending, tip free to rotate.
    pub shaft_bending_m_per_n: f64,
    /// Contact tangential compliance, m/N.
    pub contact_m_per_n: f64,
    /// Tip stiffness without the contact, tip free to rotate, N/m.
    pub tip_lateral_pinned_n_per_m: f64,
    /// Tip stiffness without the contact, tip rotation held, N/m.
    pub tip_lateral_guided_n_per_m: f64,
    /// Moment at the tip per unit lateral force in the guided case, m (M = ratio x F).
    pub guided_moment_arm_m: f64,
    /// `Restrained` only: the tip's rotational restraint K_rot, N m/rad.
    pub tip_rotational_stiffness_nm_per_rad: Option<f64>,
    /// Moment at the tip per unit lateral force for `tip_condition`, m (0 when pinned).
    pub moment_arm_m: f64,
    /// Tip stiffness for `tip_condition`, without the contact, N/m.
    pub tip_lateral_n_per_m: f64,
    /// Whole chain including the contact, N/m.
    pub chain_n_per_m: f64,
    /// Which path dominates the compliance for `tip_condition`: "spring lateral", "spring
    /// rocking", "shaft bending" or "contact".
    pub dominant: String,
}

/// Builds the chain for a tip force along x at height `h_m` above the spring's hub
/// (`shaft` the shaft's tip compliance from [`shaft_tip_compliance`]).
pub fn lateral_chain(
    spring: &SpringStiffness,
    h_m: f64,
    shaft: [[f64; 2]; 2],
    contact_k_t: f64,
    tip: TipCondition,
) -> Option<LateralChain> {
    lateral_chain_restrained(spring, h_m, shaft, contact_k_t, tip, None)
}

/// As [`lateral_chain`]; with `tip = Restrained`, `k_rot` (N m/rad, >= 0) restrains the tip's
/// rotation (module docs). `k_rot` is ignored for `Pinned` and `Guided`.
pub fn lateral_chain_restrained(
    spring: &SpringStiffness,
    h_m: f64,
    shaft: [[f64; 2]; 2],
    contact_k_t: f64,
    tip: TipCondition,
    k_rot: Option<f64>,
) -> Option<LateralChain> {
    let kr = match tip {
        TipCondition::Restrained => Some(k_rot?.max(0.0)),
        _ => None,
    };
    let k = nalgebra::Matrix6::from_fn(|i, j| spring.matrix[i][j]);
    let c = k.try_inverse()?;
    // Tip (u, theta) = B Ch B^T (F, M) with B = [[1, h], [0, 1]], Ch the hub's (u_x, theta_y)
    // compliance block; the shaft's cantilever compliance adds in series.
    let ch = nalgebra::Matrix2::new(c[(0, 0)], c[(0, 4)], c[(4, 0)], c[(4, 4)]);
    let b = nalgebra::Matrix2::new(1.0, h_m, 0.0, 1.0);
    let cs = nalgebra::Matrix2::new(shaft[0][0], shaft[0][1], shaft[1][0], shaft[1][1]);
    let ct = b * ch * b.transpose() + cs;
    let pinned = 1.0 / ct[(0, 0)];
    let guided = 1.0 / (ct[(0, 0)] - ct[(0, 1)] * ct[(1, 0)] / ct[(1, 1)]);
    // Restrained: u/F = C_uu - C_ut C_tu K / (1 + K C_tt); M/F = -K C_tu / (1 + K C_tt).
    let restrained = kr.map(|k| {
        let d = 1.0 + k * ct[(1, 1)];
        (
            1.0 / (ct[(0, 0)] - ct[(0, 1)] * ct[(1, 0)] * k / d),
            -k * ct[(1, 0)] / d,
        )
    });
    let lat = c[(0, 0)];
    let rock = h_m * h_m * c[(4, 4)];
    let coup = 2.0 * h_m * c[(0, 4)];
    let contact = if contact_k_t > 0.0 {
        1.0 / contact_k_t
    } else {
        f64::INFINITY
    };
    let dominant = dominant_part(
        tip,
        shaft,
        kr,
        (lat, rock, coup, contact),
        (guided, restrained),
    );
    let guided_arm = -ct[(1, 0)] / ct[(1, 1)];
    let (tip_k, arm) = match (tip, restrained) {
        (TipCondition::Restrained, Some(r)) => r,
        (TipCondition::Guided, _) => (guided, guided_arm),
        _ => (pinned, 0.0),
    };
    Some(LateralChain {
        tip_condition: tip,
        spring_lateral_m_per_n: lat,
        spring_rocking_m_per_n: rock,
        spring_coupling_m_per_n: coup,
        shaft_bending_m_per_n: shaft[0][0],
        contact_m_per_n: contact,
        tip_lateral_pinned_n_per_m: pinned,
        tip_lateral_guided_n_per_m: guided,
        guided_moment_arm_m: guided_arm,
        tip_rotational_stiffness_nm_per_rad: kr,
        moment_arm_m: arm,
        tip_lateral_n_per_m: tip_k,
        chain_n_per_m: 1.0 / (1.0 / tip_k + contact),
        dominant,
    })
}

/// The largest part of the chosen tip condition's compliance, by name: "spring lateral",
/// "spring rocking", "shaft bending" or "contact" (the spring's lateral, rocking and coupling
/// compliances and the contact's as given; the tip stiffness guided and restrained).
fn dominant_part(
    tip: TipCondition,
    shaft: [[f64; 2]; 2],
    kr: Option<f64>,
    (lat, rock, coup, contact): (f64, f64, f64, f64),
    (guided, restrained): (f64, Option<(f64, f64)>),
) -> String {
    // Breakdown of the chosen condition's compliance. Guided: the shaft bends as a guided
    // beam (cs00 - cs01^2/cs11) and "spring rocking" is the remainder of the tip compliance.
    let shaft_g = shaft[0][0] - shaft[0][1] * shaft[1][0] / shaft[1][1];
    let parts = match tip {
        TipCondition::Pinned => [
            ("spring lateral", lat),
            ("spring rocking", rock + coup),
            ("shaft bending", shaft[0][0]),
            ("contact", contact),
        ],
        TipCondition::Guided => [
            ("spring lateral", lat),
            ("spring rocking", 1.0 / guided - lat - shaft_g),
            ("shaft bending", shaft_g),
            ("contact", contact),
        ],
        TipCondition::Restrained => {
            // The shaft alone under the same restraint; the rest of the tip compliance is the
            // hub's rocking.
            let k = kr.unwrap_or(0.0);
            let shaft_r = shaft[0][0] - shaft[0][1] * shaft[1][0] * k / (1.0 + k * shaft[1][1]);
            let tip_c = restrained.map_or(0.0, |r| 1.0 / r.0);
            [
                ("spring lateral", lat),
                ("spring rocking", tip_c - lat - shaft_r),
                ("shaft bending", shaft_r),
                ("contact", contact),
            ]
        }
    };
    parts
        .iter()
        .fold(
            ("", f64::NEG_INFINITY),
            |b, p| if p.1 > b.1 { *p } else { b },
        )
        .0
        .to_string()
}

/// The carriage and its new first mode.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct CarriageMode {
    /// Carriage moment of inertia about the pivot, kg m^2.
    pub inertia_kg_m2: f64,
    /// Inertia including the moving part at the contact radius, kg m^2.
    pub effective_inertia_kg_m2: f64,
    /// Own pivot stiffness J (2 pi f0)^2, N m/rad.
    pub pivot_stiffness_nm_per_rad: f64,
    /// Imparted rotational stiffness r_c^2 k_chain, N m/rad.
    pub rotational_stiffness_nm_per_rad: f64,
    /// Own first mode (actuator suspended), Hz.
    pub f0_hz: f64,
    /// New first mode (actuator activated), Hz.
    pub f1_hz: f64,
    /// Damping ratio of the new first mode: the pivot damping (ratio `zeta0` of the own mode) plus
    /// the contact's loss factor on the imparted stiffness.
    pub zeta1: f64,
}

/// New first resonance of the carriage.
#[allow(clippy::too_many_arguments)]
pub fn carriage_mode(
    inertia_kg_m2: f64,
    f0_hz: f64,
    zeta0: f64,
    contact_radius_m: f64,
    chain_n_per_m: f64,
    moving_mass_kg: f64,
    loss_factor: f64,
) -> CarriageMode {
    let w0 = 2.0 * std::f64::consts::PI * f0_hz;
    let kp = inertia_kg_m2 * w0 * w0;
    let kt = contact_radius_m * contact_radius_m * chain_n_per_m;
    let je = inertia_kg_m2 + moving_mass_kg * contact_radius_m * contact_radius_m;
    let w1 = ((kp + kt) / je).sqrt();
    let c0 = 2.0 * zeta0 * (kp * inertia_kg_m2).sqrt();
    let c = c0 + loss_factor * kt / w1;
    CarriageMode {
        inertia_kg_m2,
        effective_inertia_kg_m2: je,
        pivot_stiffness_nm_per_rad: kp,
        rotational_stiffness_nm_per_rad: kt,
        f0_hz,
        f1_hz: w1 / (2.0 * std::f64::consts::PI),
        zeta1: c / (2.0 * ((kp + kt) * je).sqrt()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STEEL: Elastic = Elastic {
        youngs_modulus_pa: 210e9,
        poisson: 0.3,
    };

    #[test]
    fn hertz_load_approach_law_and_stiffness_are_consistent() {
        // F = (4/3) E* R^1/2 delta^3/2, and dF/d delta = 2 E* a (by finite difference).
        let r = 10e-3;
        let c = hertz(100.0, r, &STEEL, &STEEL);
        let f_back = 4.0 / 3.0 * c.effective_modulus_pa * r.sqrt() * c.approach_m.powf(1.5);
        assert!((f_back - 100.0).abs() < 1e-9);
        let (c1, c2) = (
            hertz(100.01, r, &STEEL, &STEEL),
            hertz(99.99, r, &STEEL, &STEEL),
        );
        let kn = 0.02 / (c1.approach_m - c2.approach_m);
        assert!((kn / c.normal_stiffness_n_per_m - 1.0).abs() < 1e-6);
        // Steel on steel (hand calculation): E* = E / (2 (1 - nu^2)) = 115.38 GPa,
        // a = (6.5e-12 m^3)^(1/3) = 0.18663 mm, p0 = 300 N / (2 pi a^2) = 1.3709 GPa.
        assert!((c.effective_modulus_pa - 115.384_615e9).abs() < 1e4);
        assert!(
            (c.contact_radius_m - 1.86626e-4).abs() < 1e-9,
            "{}",
            c.contact_radius_m
        );
        assert!(
            (c.peak_pressure_pa - 1.37088e9).abs() < 1e5,
            "{}",
            c.peak_pressure_pa
        );
    }

    #[test]
    fn mindlin_to_hertz_stiffness_ratio_is_2_1_minus_nu_over_2_minus_nu() {
        // Identical materials: k_t / k_n = 4 G*/E* = 2 (1 - nu) / (2 - nu) (Johnson eq. 7.42).
        let c = hertz(1.24, 1e-3, &STEEL, &STEEL);
        let ratio = c.tangential_stiffness_n_per_m / c.normal_stiffness_n_per_m;
        assert!((ratio - 2.0 * 0.7 / 1.7).abs() < 1e-12);
    }

    #[test]
    fn partial_slip_softens_to_zero_at_the_coulomb_limit() {
        let c = hertz(1.0, 1e-3, &STEEL, &STEEL);
        assert_eq!(
            partial_slip_stiffness(&c, 0.5, 0.0),
            c.tangential_stiffness_n_per_m
        );
        let half = partial_slip_stiffness(&c, 0.5, 0.25);
        assert!((half / c.tangential_stiffness_n_per_m - 0.5f64.cbrt()).abs() < 1e-12);
        assert_eq!(partial_slip_stiffness(&c, 0.5, 0.5), 0.0);
    }

    #[test]
    fn carriage_mode_without_imparted_stiffness_is_its_own_mode() {
        let m = carriage_mode(6.4e-6, 90.0, 0.5, 17e-3, 0.0, 0.0, 0.0);
        assert!((m.f1_hz - 90.0).abs() < 1e-9 && (m.zeta1 - 0.5).abs() < 1e-12);
        // K_theta = J (2 pi f)^2 - K_pivot inverts the formula.
        let k = 6.4e-6 * (2.0 * std::f64::consts::PI * 930.0f64).powi(2);
        let kp = 6.4e-6 * (2.0 * std::f64::consts::PI * 90.0f64).powi(2);
        let chain = (k - kp) / (17e-3f64).powi(2);
        let m = carriage_mode(6.4e-6, 90.0, 0.5, 17e-3, chain, 0.0, 0.0);
        assert!((m.f1_hz - 930.0).abs() < 1e-9);
    }

    #[test]
    fn guided_tip_on_rigid_hub_is_a_guided_cantilever() {
        // A hub that only translates (rocking infinitely stiff) under a guided shaft: the tip
        // sees the spring's lateral stiffness in series with 12 E I / h^3 (Euler-Bernoulli
        // part) plus shear; pinned gives 3 E I / h^3.
        let mut m = [[0.0; 6]; 6];
        for (i, row) in m.iter_mut().enumerate() {
            row[i] = if i == 0 { 2e6 } else { 1e12 };
        }
        let sp = SpringStiffness {
            matrix: m,
            axial_n_per_m: 1e12,
            lateral_n_per_m: 2e6,
            rocking_nm_per_rad: 1e12,
            torsion_nm_per_rad: 1e12,
        };
        let al = Elastic {
            youngs_modulus_pa: 71e9,
            poisson: 0.33,
        };
        let (d, h) = (2e-3, 3.6e-3);
        let cs = shaft_tip_compliance(d, h, &al);
        let ch = lateral_chain(&sp, h, cs, f64::INFINITY, TipCondition::Guided).unwrap();
        let ei = 71e9 * std::f64::consts::PI * d.powi(4) / 64.0;
        let shear = cs[0][0] - h.powi(3) / (3.0 * ei);
        let expect = 1.0 / (1.0 / 2e6 + h.powi(3) / (12.0 * ei) + shear);
        assert!((ch.tip_lateral_guided_n_per_m / expect - 1.0).abs() < 1e-4);
        // Fixed-guided beam: the held tip carries M = -F h / 2.
        assert!((ch.guided_moment_arm_m + h / 2.0).abs() < 1e-3 * h);
        let expect_p = 1.0 / (1.0 / 2e6 + cs[0][0]);
        assert!((ch.tip_lateral_pinned_n_per_m / expect_p - 1.0).abs() < 1e-4);
    }

    fn rocking_spring() -> SpringStiffness {
        // A hub with a soft rocking mode (the prototype's order of magnitude) and lateral
        // translation, uncoupled.
        let mut m = [[0.0; 6]; 6];
        for (i, row) in m.iter_mut().enumerate() {
            row[i] = match i {
                0 => 7e6,
                4 => 0.0556,
                _ => 1e12,
            };
        }
        SpringStiffness {
            matrix: m,
            axial_n_per_m: 1e12,
            lateral_n_per_m: 7e6,
            rocking_nm_per_rad: 0.0556,
            torsion_nm_per_rad: 1e12,
        }
    }

    #[test]
    fn restrained_tip_spans_the_pinned_and_guided_limits_monotonically() {
        let al = Elastic {
            youngs_modulus_pa: 71e9,
            poisson: 0.33,
        };
        let sp = rocking_spring();
        let cs = shaft_tip_compliance(2e-3, 3.6e-3, &al);
        let base = lateral_chain(&sp, 3.6e-3, cs, f64::INFINITY, TipCondition::Pinned).unwrap();
        let at = |k: f64| {
            lateral_chain_restrained(
                &sp,
                3.6e-3,
                cs,
                f64::INFINITY,
                TipCondition::Restrained,
                Some(k),
            )
            .unwrap()
            .tip_lateral_n_per_m
        };
        assert!((at(0.0) / base.tip_lateral_pinned_n_per_m - 1.0).abs() < 1e-12);
        assert!((at(1e12) / base.tip_lateral_guided_n_per_m - 1.0).abs() < 1e-6);
        let mut prev = at(0.0);
        for k in [1e-3, 1e-2, 0.05, 0.2, 1.0, 10.0] {
            let v = at(k);
            assert!(v > prev, "not increasing at K = {k}");
            prev = v;
        }
        // Rigid hub translation, rocking spring K_h, rigid shaft: tip compliance
        // 1/k_x + h^2 / (K_h + K_rot) (rocking and restraint in parallel about the hub).
        let rigid = [[0.0; 2]; 2];
        let ch = lateral_chain_restrained(
            &sp,
            3.6e-3,
            rigid,
            f64::INFINITY,
            TipCondition::Restrained,
            Some(0.1),
        )
        .unwrap();
        let expect = 1.0 / (1.0 / 7e6 + 3.6e-3f64.powi(2) / (0.0556 + 0.1));
        assert!((ch.tip_lateral_n_per_m / expect - 1.0).abs() < 1e-9);
    }

    #[test]
    fn elastic_face_tilt_stiffness_is_the_circular_footing_rocking_stiffness() {
        // Identical materials on both sides: E* = E / (2 (1 - nu^2)); the footing formula
        // 8 G a^3 / (3 (1 - nu)) is for a rigid punch on ONE elastic body (E* = E / (1 - nu^2)),
        // so the pair's value is half of it.
        let al = Elastic {
            youngs_modulus_pa: 71e9,
            poisson: 0.33,
        };
        let a = 0.7e-3;
        let f = elastic_face(1.24, a, &al, &al);
        let g = al.shear_modulus_pa();
        let footing = 8.0 * g * a.powi(3) / (3.0 * (1.0 - al.poisson));
        assert!((f.rotational_stiffness_nm_per_rad / (0.5 * footing) - 1.0).abs() < 1e-12);
        assert_eq!(f.contact.contact_radius_m, a);
    }

    #[test]
    fn shaft_compliance_reduces_to_euler_bernoulli_for_slender_shafts() {
        let al = Elastic {
            youngs_modulus_pa: 71e9,
            poisson: 0.33,
        };
        let (d, h): (f64, f64) = (1e-3, 50e-3);
        let eb = h.powi(3) / (3.0 * 71e9 * std::f64::consts::PI * d.powi(4) / 64.0);
        assert!((shaft_compliance(d, h, &al) / eb - 1.0).abs() < 1e-3);
    }
}
