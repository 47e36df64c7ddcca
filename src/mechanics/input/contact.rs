//! `[contact]`: the rest gap and clearance, the tip, friction, elastic constants and the Eq. 10
//! reading, in SI.

use super::{elastic, ContactInput, Eq10Reading, TipShape};
use crate::geometry::Geometry;
use crate::limits::{self, Source};
use crate::mechanics::MechanicsError;
use crate::schema::ContactFile;

pub(super) fn parse_contact(
    f: &ContactFile,
    s: Source,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<ContactInput, MechanicsError> {
    let s = &s;
    let (gap, c) = rest_gap_and_clearance(s, f, geo, notes)?;
    let tip_shape = f.tip_shape.unwrap_or_else(|| {
        notes.push(
            "contact.tip_shape = \"flat\" (assumed: full-face contact of the shaft's top surface)"
                .into(),
        );
        TipShape::Flat
    });
    let (r, face) = tip_radii(s, f, tip_shape, notes)?;
    let mu = s.or_default(
        &limits::mechanics::FRICTION,
        "friction_coefficient",
        f.friction_coefficient,
        notes,
    )?;
    let tip = elastic(
        s,
        (&limits::mechanics::TIP_E_GPA, f.tip_youngs_modulus_gpa),
        (&limits::mechanics::TIP_POISSON, f.tip_poisson),
        notes,
    )?;
    let car = elastic(
        s,
        (
            &limits::mechanics::CARRIAGE_E_GPA,
            f.carriage_youngs_modulus_gpa,
        ),
        (&limits::mechanics::CARRIAGE_POISSON, f.carriage_poisson),
        notes,
    )?;
    let rc = s.or_default(
        &limits::mechanics::RADIUS_FROM_PIVOT_MM,
        "radius_from_pivot_mm",
        f.radius_from_pivot_mm,
        notes,
    )?;
    let reading = f.eq10_reading.unwrap_or_else(|| {
        notes.push("contact.eq10_reading = \"remaining-gap\" (assumed: K(z) at the remaining gap, spring force k x clearance)".into());
        Eq10Reading::RemainingGap
    });
    let amp = s.or_default(
        &limits::mechanics::AIRFLOW_NM,
        "airflow_amplitude_nm",
        f.airflow_amplitude_nm,
        notes,
    )?;
    let eta = s.or_default(
        &limits::mechanics::LOSS_FACTOR,
        "loss_factor",
        f.loss_factor,
        notes,
    )?;
    Ok(ContactInput {
        gap_m: gap,
        clearance_m: c,
        tip_shape,
        tip_radius_m: r * 1e-3,
        face_radius_m: face,
        friction_coefficient: mu,
        tip,
        carriage_surface: car,
        radius_from_pivot_m: rc * 1e-3,
        eq10_reading: reading,
        airflow_amplitude_m: amp * 1e-9,
        loss_factor: eta,
    })
}

/// The rest gap and the clearance (travel to the carriage, smaller than the gap), m.
fn rest_gap_and_clearance(
    s: &Source,
    f: &ContactFile,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<(f64, f64), MechanicsError> {
    // The rest gap is the geometry's `gap.nominal_um` (its one key); without a geometry the
    // paper's measured 62.4 um. Taken through um as before (`* 1e6 * 1e-6`, which can move it
    // by one ulp) so that reports stay bit-identical.
    let gap = geo.map_or(62.4, |g| g.gap.nominal_m * 1e6) * 1e-6;
    let c = s.or_default(
        &limits::mechanics::CLEARANCE_UM,
        "clearance_um",
        f.clearance_um,
        notes,
    )? * 1e-6;
    if c >= gap {
        return Err(s
            .err(
                "clearance_um",
                format!(
                    "clearance {} um must be smaller than the gap {} um (gap.nominal_um)",
                    c * 1e6,
                    gap * 1e6
                ),
            )
            .into());
    }
    Ok((gap, c))
}

/// The tip radius (mm) and the flat tip's face radius (m).
fn tip_radii(
    s: &Source,
    f: &ContactFile,
    tip_shape: TipShape,
    notes: &mut Vec<String>,
) -> Result<(f64, Option<f64>), MechanicsError> {
    let r = match f.tip_radius_mm {
        Some(r) => s.check(&limits::mechanics::TIP_RADIUS_MM, "tip_radius_mm", r)?,
        None if tip_shape == TipShape::Sphere => s.or_default(
            &limits::mechanics::TIP_RADIUS_MM,
            "tip_radius_mm",
            None,
            notes,
        )?,
        None => s.or_default(
            &limits::mechanics::TIP_RADIUS_MM,
            "tip_radius_mm",
            None,
            &mut Vec::new(),
        )?,
    };
    let face = match s.check_opt(
        &limits::mechanics::FACE_RADIUS_MM,
        "face_radius_mm",
        f.face_radius_mm,
    )? {
        Some(r) if tip_shape == TipShape::Flat => Some(r * 1e-3),
        Some(_) => {
            return Err(s
                .err(
                    "face_radius_mm",
                    "applies to tip_shape = \"flat\" only (a sphere has tip_radius_mm)",
                )
                .into())
        }
        None => None,
    };
    Ok((r, face))
}
