//! `[moving]`: the moving mass and inertia (explicit or from the geometry's moving regions),
//! the shaft and the damping, in SI.

use super::{elastic, MovingInput};
use crate::geometry::Geometry;
use crate::limits::{self, Source};
use crate::mechanics::MechanicsError;
use crate::schema::MovingFile;

/// Moving mass (kg), its source and diametral inertia: explicit, or from the geometry.
fn moving_mass(
    s: &Source,
    f: &MovingFile,
    geo: Option<&Geometry>,
) -> Result<(f64, String, Option<f64>), MechanicsError> {
    let names = f.regions.clone().unwrap_or_default();
    match (
        s.check_opt(&limits::mechanics::MOVING_MASS_G, "mass_g", f.mass_g)?,
        geo,
    ) {
        (Some(m), _) => Ok((m * 1e-3, "explicit".to_string(), None)),
        (None, Some(g)) => {
            let mp = crate::mechanics::moving::from_geometry(g, &names)?;
            let list: Vec<&str> = mp.regions.iter().map(|r| r.0.as_str()).collect();
            Ok((
                mp.mass_kg,
                format!("geometry regions: {}", list.join(", ")),
                Some(mp.diametral_inertia_kg_m2),
            ))
        }
        (None, None) => Err(s.err("mass_g", "needed when no geometry is given").into()),
    }
}

pub(super) fn parse_moving(
    f: &MovingFile,
    s: Source,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<MovingInput, MechanicsError> {
    let s = &s;
    let extra = s.or_default(
        &limits::mechanics::MOVING_EXTRA_MASS_G,
        "extra_mass_g",
        f.extra_mass_g,
        notes,
    )?;
    let extra = extra * 1e-3;
    let (mass, source, jxx) = moving_mass(s, f, geo)?;
    let jxx = match s.check_opt(
        &limits::mechanics::MOVING_INERTIA_KG_MM2,
        "diametral_inertia_kg_mm2",
        f.diametral_inertia_kg_mm2,
    )? {
        Some(j) => Some(j * 1e-6),
        None => jxx,
    };
    let shaft_r = geo.and_then(|g| g.region("shaft")).map(|r| {
        r.shape
            .polygon_at(0.0)
            .iter()
            .map(|p| p[0])
            .fold(0.0, f64::max)
    });
    let d = match (
        s.check_opt(
            &limits::mechanics::SHAFT_DIAMETER_MM,
            "shaft_diameter_mm",
            f.shaft_diameter_mm,
        )?,
        shaft_r,
    ) {
        (Some(d), _) => d,
        (None, Some(r)) => 2e3 * r,
        (None, None) => {
            notes.push("moving.shaft_diameter_mm = 2.0 (assumed: no shaft region)".into());
            2.0
        }
    };
    let h = s.or_default(
        &limits::mechanics::TIP_HEIGHT_MM,
        "tip_height_mm",
        f.tip_height_mm,
        notes,
    )?;
    let shaft = elastic(
        s,
        (&limits::mechanics::SHAFT_E_GPA, f.shaft_youngs_modulus_gpa),
        (&limits::mechanics::SHAFT_POISSON, f.shaft_poisson),
        notes,
    )?;
    let zeta = s.or_default(
        &limits::mechanics::MOVING_DAMPING,
        "damping_ratio",
        f.damping_ratio,
        notes,
    )?;
    Ok(MovingInput {
        mass_kg: mass + extra,
        mass_source: source,
        diametral_inertia_kg_m2: jxx,
        shaft_diameter_m: s.check(
            &limits::mechanics::SHAFT_DIAMETER_MM,
            "shaft_diameter_mm",
            d,
        )? * 1e-3,
        tip_height_m: h * 1e-3,
        shaft,
        damping_ratio: zeta,
    })
}
