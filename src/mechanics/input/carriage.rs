//! `[carriage]`: the carriage inertia and its own mode, in SI.

use super::CarriageInput;
use crate::limits::{self, Source};
use crate::mechanics::MechanicsError;
use crate::schema::CarriageFile;

pub(super) fn parse_carriage(
    f: &CarriageFile,
    s: Source,
    notes: &mut Vec<String>,
) -> Result<CarriageInput, MechanicsError> {
    let s = &s;
    let j = match (
        s.check_opt(
            &limits::mechanics::CARRIAGE_INERTIA,
            "inertia_kg_m2",
            f.inertia_kg_m2,
        )?,
        s.check_opt(
            &limits::mechanics::CARRIAGE_MASS_KG,
            "equivalent_mass_kg",
            f.equivalent_mass_kg,
        )?,
        s.check_opt(
            &limits::mechanics::HEAD_RADIUS_MM,
            "head_radius_mm",
            f.head_radius_mm,
        )?,
    ) {
        (Some(j), None, None) => j,
        (None, Some(m), Some(r)) => m * (r * 1e-3).powi(2),
        (None, None, None) => {
            notes.push("carriage.inertia_kg_m2 = 6.4e-6 (assumed: textbook 3.5-inch carriage; the paper gives no J)".into());
            6.4e-6
        }
        _ => {
            return Err(s
                .err(
                    "inertia_kg_m2",
                    "give either inertia_kg_m2 or both equivalent_mass_kg and head_radius_mm",
                )
                .into())
        }
    };
    let f0 = s.or_default(
        &limits::mechanics::CARRIAGE_MODE_HZ,
        "own_mode_hz",
        f.own_mode_hz,
        notes,
    )?;
    let z0 = s.or_default(
        &limits::mechanics::CARRIAGE_DAMPING,
        "own_damping_ratio",
        f.own_damping_ratio,
        notes,
    )?;
    Ok(CarriageInput {
        inertia_kg_m2: j,
        own_mode_hz: f0,
        own_damping_ratio: z0,
    })
}
