//! `[spring]` and its `[[spring.arm]]` tables: the material, the cross or polyline arms and
//! the frame model's size, in SI.

use super::{frame_bytes, given_or, MAX_FRAME_NODES};
use crate::geometry::Geometry;
use crate::limits::{self, Source};
use crate::mechanics::spring::{Arm, Spring, SpringMaterial};
use crate::mechanics::MechanicsError;
use crate::schema::{ArmFile, SpringFile, SpringKind};

fn spring_material(
    s: &Source,
    f: &SpringFile,
    geo: Option<&Geometry>,
) -> Result<SpringMaterial, MechanicsError> {
    let mat_name = f.material.clone().unwrap_or_else(|| "C5191P-H".to_string());
    let mut mat = SpringMaterial::c5191p_h();
    mat.name = mat_name.clone();
    if let Some(m) = geo.and_then(|g| g.materials.get(&mat_name).ok()) {
        mat.youngs_modulus_pa = m.youngs_modulus;
        mat.poisson = m.poisson;
        mat.proof_strength_pa = m.yield_strength;
        mat.fatigue_strength_pa = m.fatigue_strength;
        mat.density_kg_m3 = m.density;
    } else if mat_name != "C5191P-H" && geo.is_some() {
        return Err(s
            .err("material", format!("unknown material {mat_name:?}"))
            .into());
    }
    let e = given_or(
        s,
        &limits::mechanics::SPRING_E_GPA,
        "youngs_modulus_gpa",
        f.youngs_modulus_gpa,
        mat.youngs_modulus_pa * 1e-9,
    )?;
    mat.youngs_modulus_pa =
        s.check(&limits::mechanics::SPRING_E_GPA, "youngs_modulus_gpa", e)? * 1e9;
    let nu = given_or(
        s,
        &limits::mechanics::SPRING_POISSON,
        "poisson",
        f.poisson,
        mat.poisson,
    )?;
    mat.poisson = s.check(&limits::mechanics::SPRING_POISSON, "poisson", nu)?;
    for (key, value, slot, limit) in [
        (
            "proof_strength_mpa",
            f.proof_strength_mpa,
            &mut mat.proof_strength_pa,
            &limits::mechanics::SPRING_STRENGTH_MPA,
        ),
        (
            "fatigue_strength_mpa",
            f.fatigue_strength_mpa,
            &mut mat.fatigue_strength_pa,
            &limits::mechanics::SPRING_STRENGTH_MPA,
        ),
        (
            "tensile_strength_mpa",
            f.tensile_strength_mpa,
            &mut mat.tensile_strength_pa,
            &limits::mechanics::SPRING_TENSILE_MPA,
        ),
    ] {
        let v = given_or(s, limit, key, value, *slot * 1e-6)?;
        *slot = s.check(limit, key, v)? * 1e6;
    }
    let rho = given_or(
        s,
        &limits::geometry::DENSITY_KG_M3,
        "density_kg_m3",
        f.density_kg_m3,
        mat.density_kg_m3,
    )?;
    mat.density_kg_m3 = s.check(&limits::geometry::DENSITY_KG_M3, "density_kg_m3", rho)?;
    Ok(mat)
}

pub(super) fn parse_spring(
    f: &SpringFile,
    s: Source,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<(Spring, Option<f64>), MechanicsError> {
    let s = &s;
    let kind = f.kind.unwrap_or(SpringKind::Cross);
    let mat = spring_material(s, f, geo)?;
    let dims = spring_dims(s, f, notes)?;
    let n_arms = s.or_default(&limits::mechanics::SPRING_ARMS, "arms", f.arms, notes)?;
    let ne = s.or_default(
        &limits::mechanics::SPRING_ELEMENTS,
        "elements_per_segment",
        f.elements_per_segment,
        notes,
    )?;
    let k_override = s.check_opt(
        &limits::mechanics::SPRING_AXIAL_K,
        "axial_stiffness_n_per_m",
        f.axial_stiffness_n_per_m,
    )?;
    let mut spring = match kind {
        SpringKind::Cross => cross_spring(s, n_arms, &dims, mat)?,
        SpringKind::Polyline => polyline_spring(s, f, &dims, mat)?,
    };
    spring.elements_per_segment = ne as usize;
    check_frame_size(s, &spring)?;
    spring.shear_deformation = f.shear_deformation.unwrap_or(true);
    spring.validate().map_err(|e| e.in_file(s.file_name()))?;
    Ok((spring, k_override))
}

/// The cross spring's radii and the arms' default section, m.
struct SpringDims {
    hub_radius_m: f64,
    ring_radius_m: f64,
    arm_width_m: f64,
    thickness_m: f64,
}

fn spring_dims(
    s: &Source,
    f: &SpringFile,
    notes: &mut Vec<String>,
) -> Result<SpringDims, MechanicsError> {
    let rh = s.or_default(
        &limits::mechanics::SPRING_HUB_RADIUS_MM,
        "hub_radius_mm",
        f.hub_radius_mm,
        notes,
    )?;
    let ro = s.or_default(
        &limits::mechanics::SPRING_RING_RADIUS_MM,
        "ring_radius_mm",
        f.ring_radius_mm,
        notes,
    )?;
    let w = s.or_default(
        &limits::mechanics::SPRING_ARM_WIDTH_MM,
        "arm_width_mm",
        f.arm_width_mm,
        notes,
    )?;
    let t = s.or_default(
        &limits::mechanics::SPRING_THICKNESS_MM,
        "thickness_mm",
        f.thickness_mm,
        notes,
    )?;
    Ok(SpringDims {
        hub_radius_m: rh * 1e-3,
        ring_radius_m: ro * 1e-3,
        arm_width_m: w * 1e-3,
        thickness_m: t * 1e-3,
    })
}

/// `n_arms` straight arms from the hub to the ring.
fn cross_spring(
    s: &Source,
    n_arms: f64,
    d: &SpringDims,
    mat: SpringMaterial,
) -> Result<Spring, MechanicsError> {
    if d.ring_radius_m <= d.hub_radius_m {
        return Err(s
            .err(
                "ring_radius_mm",
                format!("must exceed hub_radius_mm ({} mm)", d.hub_radius_m * 1e3),
            )
            .into());
    }
    Ok(Spring::cross(
        n_arms as usize,
        d.hub_radius_m,
        d.ring_radius_m,
        d.arm_width_m,
        d.thickness_m,
        mat,
    ))
}

/// The arms of the `[[spring.arm]]` tables (section defaults from `d`).
fn polyline_spring(
    s: &Source,
    f: &SpringFile,
    d: &SpringDims,
    mat: SpringMaterial,
) -> Result<Spring, MechanicsError> {
    let arms = f
        .arm
        .as_ref()
        .ok_or_else(|| s.err("arm", "kind = \"polyline\" needs [[spring.arm]] tables"))?;
    s.count(
        &limits::mechanics::SPRING_ARM_TABLES,
        "arm (tables)",
        arms.len(),
    )?;
    let arms = arms
        .iter()
        .enumerate()
        .map(|(i, a)| parse_arm(s, i, a, d.arm_width_m, d.thickness_m))
        .collect::<Result<_, _>>()?;
    Ok(Spring {
        arms,
        material: mat,
        elements_per_segment: 6,
        shear_deformation: true,
    })
}

/// Refuses a frame model above [`MAX_FRAME_NODES`] nodes (its dense stiffness).
fn check_frame_size(s: &Source, spring: &Spring) -> Result<(), MechanicsError> {
    let nodes: usize = spring
        .arms
        .iter()
        .map(|a| a.points_m.len().saturating_sub(1) * spring.elements_per_segment)
        .sum();
    if nodes > MAX_FRAME_NODES {
        return Err(s
            .err(
                "elements_per_segment",
                format!(
                    "the frame model would have {nodes} nodes ({} arms x segments x {} elements \
                     per segment), above {MAX_FRAME_NODES}: its dense stiffness would need about \
                     {:.2} GB (6 elements per segment already converge the stiffness)",
                    spring.arms.len(),
                    spring.elements_per_segment,
                    frame_bytes(nodes) / 1e9
                ),
            )
            .into());
    }
    Ok(())
}

fn parse_arm(s: &Source, i: usize, a: &ArmFile, w: f64, t: f64) -> Result<Arm, MechanicsError> {
    let field = |k: &str| format!("arm[{i}].{k}");
    s.count(
        &limits::mechanics::SPRING_ARM_POINTS,
        &field("points_mm (points)"),
        a.points_mm.len(),
    )?;
    let mut points_m = Vec::with_capacity(a.points_mm.len());
    for (k, p) in a.points_mm.iter().enumerate() {
        let [x, y] = p[..] else {
            return Err(s
                .err(
                    field("points_mm"),
                    format!("bad point {p:?}: write [x, y] in mm"),
                )
                .into());
        };
        let key = field(&format!("points_mm[{k}]"));
        let x = s.check(&limits::mechanics::SPRING_ARM_POINT_MM, &key, x)?;
        let y = s.check(&limits::mechanics::SPRING_ARM_POINT_MM, &key, y)?;
        points_m.push([x * 1e-3, y * 1e-3]);
    }
    let width = s.check_opt(
        &limits::mechanics::SPRING_ARM_WIDTH_MM,
        &field("width_mm"),
        a.width_mm,
    )?;
    let thickness = s.check_opt(
        &limits::mechanics::SPRING_THICKNESS_MM,
        &field("thickness_mm"),
        a.thickness_mm,
    )?;
    Ok(Arm {
        points_m,
        width_m: width.map_or(w, |x| x * 1e-3),
        thickness_m: thickness.map_or(t, |x| x * 1e-3),
    })
}
