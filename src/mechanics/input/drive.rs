//! `[drive]`: supply, coil and series resistance, and the test signals, in SI.

use super::{DriveInput, COPPER_RESISTIVITY_OHM_M};
use crate::geometry::Geometry;
use crate::limits::{self, Source};
use crate::mechanics::MechanicsError;
use crate::schema::DriveFile;

/// The coil resistance the geometry states or implies (copper wire over the mean turn), ohm.
fn geometry_coil_resistance(geo: Option<&Geometry>) -> Option<f64> {
    let reg = geo.and_then(|g| g.coils().next())?;
    let c = reg.coil.as_ref()?;
    if let Some(r) = c.resistance_ohm {
        return Some(r);
    }
    let d = c.wire_diameter_m?;
    let poly = reg.shape.polygon_at(0.0);
    let r_mean = 0.5
        * (poly.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min)
            + poly.iter().map(|p| p[0]).fold(0.0, f64::max));
    let len = c.turns * 2.0 * std::f64::consts::PI * r_mean;
    Some(COPPER_RESISTIVITY_OHM_M * len / (std::f64::consts::PI * d * d / 4.0))
}

fn coil_resistance(
    s: &Source,
    f: &DriveFile,
    v: f64,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<f64, MechanicsError> {
    let stated = geo
        .and_then(|g| g.coils().next())
        .and_then(|r| r.coil.as_ref())
        .is_some_and(|c| c.resistance_ohm.is_some());
    let limit = &limits::geometry::COIL_RESISTANCE_OHM;
    let r = match (
        s.check_opt(limit, "coil_resistance_ohm", f.coil_resistance_ohm)?,
        geometry_coil_resistance(geo),
    ) {
        (Some(_), Some(_)) if stated => {
            return Err(s
                .err(
                    "coil_resistance_ohm",
                    "the coil region already states resistance_ohm: the coil resistance has \
                     one key, coil.resistance_ohm of the coil region",
                )
                .into())
        }
        (Some(r), _) | (None, Some(r)) => r,
        (None, None) => {
            // No resistance anywhere: the whole circuit resistance is the coil's, chosen so
            // that the paper's 5 V / 145 mA operating point holds.
            let r = v / 0.145;
            notes.push(format!(
                "drive.coil_resistance_ohm = {r:.3} (assumed: V / 0.145 A, no coil resistance or wire in the file)"
            ));
            r
        }
    };
    Ok(s.check(limit, "coil_resistance_ohm", r)?)
}

pub(super) fn parse_drive(
    f: &DriveFile,
    s: Source,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<DriveInput, MechanicsError> {
    let s = &s;
    let v = s.or_default(
        &limits::mechanics::SUPPLY_VOLTAGE_V,
        "supply_voltage_v",
        f.supply_voltage_v,
        notes,
    )?;
    let r_coil = coil_resistance(s, f, v, geo, notes)?;
    let series = series_resistance(s, f, v, r_coil)?;
    let ic = s.or_default(
        &limits::mechanics::CONTACT_CURRENT_A,
        "contact_current_a",
        f.contact_current_a,
        notes,
    )?;
    let fs = s.or_default(
        &limits::mechanics::SINE_FREQUENCY_HZ,
        "sine_frequency_hz",
        f.sine_frequency_hz,
        notes,
    )?;
    let amp = s.check_opt(
        &limits::mechanics::SINE_AMPLITUDE_A,
        "sine_amplitude_a",
        f.sine_amplitude_a,
    )?;
    if amp.is_none() {
        notes.push(
            "drive.sine_amplitude_a = 0.5 x pull-in current (assumed: Fig. 12 gives no amplitude)"
                .into(),
        );
    }
    let hold = s.check_opt(&limits::mechanics::HOLD_MS, "hold_ms", f.hold_ms)?;
    Ok(DriveInput {
        supply_voltage_v: v,
        coil_resistance_ohm: r_coil,
        series_resistance_ohm: series,
        contact_current_a: ic,
        sine_frequency_hz: fs,
        sine_amplitude_a: amp,
        hold_s: hold.map(|h| h * 1e-3),
    })
}

/// The series resistance (ohm): given, or what the operating current (default 0.145 A) at the
/// supply voltage `v` (V) needs beyond the coil's `r_coil` (ohm).
fn series_resistance(
    s: &Source,
    f: &DriveFile,
    v: f64,
    r_coil: f64,
) -> Result<f64, MechanicsError> {
    let series = match (f.series_resistance_ohm, f.operating_current_a) {
        (Some(_), Some(_)) => {
            return Err(s
                .err(
                    "series_resistance_ohm",
                    "give series_resistance_ohm or operating_current_a, not both",
                )
                .into())
        }
        (Some(r), None) => s.check(
            &limits::mechanics::SERIES_RESISTANCE_OHM,
            "series_resistance_ohm",
            r,
        )?,
        (None, i) => {
            let i = s.or_default(
                &limits::mechanics::OPERATING_CURRENT_A,
                "operating_current_a",
                i,
                &mut Vec::new(),
            )?;
            let r = v / i - r_coil;
            if r < -1e-9 * r_coil {
                return Err(s
                    .err(
                        "operating_current_a",
                        format!(
                            "{i} A needs {} ohm in total, less than the coil's {r_coil} ohm",
                            v / i
                        ),
                    )
                    .into());
            }
            r.max(0.0)
        }
    };
    Ok(series)
}
