//! The report's mechanics section: spring, moving part, contact, carriage and drive, the
//! static-map voltage-step transient and the sinusoidal-current response.

use super::{g, opt_with_bound, readable, with_bound};
use crate::design::evaluate::Evaluation;
use crate::report::data::{col, Table};
use crate::report::html::{kv, Block};
use crate::report::plot::{Figure, LinePlot, Series};
use crate::report::section::{Plot, SectionOutput};
use crate::report::ReportError;

/// Mechanics: spring, contact, transient and sine response.
pub(super) fn mechanics_section(eval: &Evaluation) -> Result<SectionOutput, ReportError> {
    let mut out = SectionOutput::new("Mechanics");
    let m = &eval.mechanics;
    out.block(kv(
        "Spring, moving part, contact, carriage",
        mechanics_rows(m),
    ));
    transient_outputs(&mut out, m)?;
    sine_plot(&mut out, m)?;
    if !m.assumptions.is_empty() {
        out.block(Block::Paragraph(
            "Assumptions (values not given by the paper):".into(),
        ));
        out.block(Block::Pre(m.assumptions.join("\n")));
    }
    Ok(out)
}

/// The mechanics key-value table: spring, moving part, contact, carriage, drive.
fn mechanics_rows(m: &crate::mechanics::MechanicsReport) -> Vec<(&'static str, String)> {
    let mut rows = spring_rows(m);
    rows.extend(contact_rows(m));
    rows.extend(drive_rows(m));
    rows
}

/// The spring's stiffnesses and the moving part.
fn spring_rows(m: &crate::mechanics::MechanicsReport) -> Vec<(&'static str, String)> {
    vec![
        (
            "spring out-of-plane stiffness (N/m)",
            g(m.spring.axial_n_per_m),
        ),
        (
            "out-of-plane stiffness used (N/m)",
            format!("{} ({})", g(m.stiffness_used_n_per_m), m.stiffness_origin),
        ),
        (
            "spring in-plane (lateral) stiffness (N/m)",
            g(m.spring.lateral_n_per_m),
        ),
        (
            "spring rocking stiffness (N m/rad)",
            g(m.spring.rocking_nm_per_rad),
        ),
        (
            "shaft-tip lateral stiffness (N/m)",
            format!(
                "{} (dominant: {})",
                g(m.chain.tip_lateral_n_per_m),
                m.chain.dominant
            ),
        ),
        (
            "moving mass",
            format!(
                "{} ({})",
                crate::format::si(m.moving_mass_kg * 1e3, "g"),
                m.mass_source
            ),
        ),
    ]
}

/// The contact, the carriage and the spring's fatigue at full stroke.
fn contact_rows(m: &crate::mechanics::MechanicsReport) -> Vec<(&'static str, String)> {
    vec![
        ("contact current (A)", readable(m.contact_current_a)),
        (
            "contact force (N)",
            with_bound(m.contact_force_n, m.bounds.contact_force_bound_n),
        ),
        (
            "Eq. 10, F(g0 - c) - k c (N)",
            readable(m.eq10.remaining_gap_n),
        ),
        (
            "Eq. 10, F(g0 - c) - k (g0 - c) (N)",
            readable(m.eq10.literal_remaining_gap_n),
        ),
        (
            "Eq. 10, F(g0) - k g0 (N)",
            readable(m.eq10.literal_rest_gap_n),
        ),
        (
            "contact tangential stiffness (N/m)",
            g(m.hertz.tangential_stiffness_n_per_m),
        ),
        (
            "imparted rotational stiffness (N m/rad)",
            g(m.carriage.rotational_stiffness_nm_per_rad),
        ),
        ("carriage own first mode (Hz)", readable(m.carriage.f0_hz)),
        ("new first mode f1 (Hz)", readable(m.carriage.f1_hz)),
        (
            "stick: limiting / expected amplitude",
            format!(
                "{} / {}",
                crate::format::si(m.stick.limiting_amplitude_m, "m"),
                crate::format::si(m.stick.expected_amplitude_m, "m")
            ),
        ),
        (
            "spring fatigue safety factor at full stroke",
            readable(m.spring_stress_full.safety_factor_fatigue),
        ),
    ]
}

/// The drive and the times and current it gives.
fn drive_rows(m: &crate::mechanics::MechanicsReport) -> Vec<(&'static str, String)> {
    vec![
        (
            "supply (V) / coil resistance (ohm) / steady current (A)",
            format!(
                "{} / {} / {}",
                readable(m.drive.supply_voltage_v),
                readable(m.drive.coil_resistance_ohm),
                readable(m.drive.steady_current_a)
            ),
        ),
        (
            "operating time (ms)",
            opt_with_bound(
                m.transient.operating_time_s,
                m.bounds.operating_time_bound_s,
                1e3,
            ),
        ),
        (
            "release time (ms)",
            opt_with_bound(
                m.transient.release_time_s,
                m.bounds.release_time_bound_s,
                1e3,
            ),
        ),
        (
            "pull-in current (A)",
            opt_with_bound(
                m.statics.pull_in_current_a,
                m.bounds.pull_in_current_bound_a,
                1.0,
            ),
        ),
    ]
}

/// The static-map voltage-step transient: its CSV and the travel/current figure.
fn transient_outputs(
    out: &mut SectionOutput,
    m: &crate::mechanics::MechanicsReport,
) -> Result<(), ReportError> {
    let tr = &m.transient.trace;
    if tr.len() >= 2 {
        let mut t = Table::new(
            "voltage-step transient (operating and release time): one row per time step",
            vec![
                col("t_s", "s", "time"),
                col("voltage_v", "V", "supply voltage"),
                col("current_a", "A", "coil current"),
                col("flux_linkage_wb", "Wb", "flux linkage"),
                col("travel_um", "um", "plate travel towards the stator"),
                col("velocity_m_per_s", "m/s", "plate velocity"),
                col("force_n", "N", "magnetic force on the plate"),
            ],
        );
        for p in tr {
            t.row(vec![
                p.t_s.into(),
                p.voltage_v.into(),
                p.current_a.into(),
                p.flux_linkage_wb.into(),
                (p.position_m * 1e6).into(),
                p.velocity_m_per_s.into(),
                p.force_n.into(),
            ]);
        }
        out.table("mechanics_transient.csv", &t)?;
        let t_ms: Vec<f64> = tr.iter().map(|p| p.t_s * 1e3).collect();
        let fig =
            Figure::stacked(
                "Voltage step: plate travel and coil current",
                vec![
                    LinePlot::new(
                        "Plate travel towards the stator",
                        "Time (ms)",
                        "Travel (um)",
                    )
                    .with_series(Series::new(
                        "travel",
                        t_ms.clone(),
                        tr.iter().map(|p| p.position_m * 1e6).collect(),
                    )),
                    LinePlot::new("Coil current", "Time (ms)", "Current (A)").with_series(
                        Series::new("current", t_ms, tr.iter().map(|p| p.current_a).collect()),
                    ),
                ],
            );
        out.plot(
            "mechanics_transient",
            &Plot::Fig(fig),
            "Operating-time transient (voltage step to contact and release).",
        )?;
    }
    Ok(())
}

/// The sinusoidal-current response (paper Fig. 12).
fn sine_plot(
    out: &mut SectionOutput,
    m: &crate::mechanics::MechanicsReport,
) -> Result<(), ReportError> {
    let st = &m.sine.trace;
    if st.len() >= 2 {
        let t_ms: Vec<f64> = st.iter().map(|p| p.t_s * 1e3).collect();
        let fig = Figure::stacked(
            format!(
                "{} Hz sinusoidal current (paper Fig. 12)",
                m.sine.frequency_hz
            ),
            vec![
                LinePlot::new("Plate travel", "Time (ms)", "Travel (um)").with_series(Series::new(
                    "travel",
                    t_ms.clone(),
                    st.iter().map(|p| p.position_m * 1e6).collect(),
                )),
                LinePlot::new("Coil current", "Time (ms)", "Current (A)").with_series(Series::new(
                    "current",
                    t_ms,
                    st.iter().map(|p| p.current_a).collect(),
                )),
            ],
        );
        out.plot(
            "mechanics_sine",
            &Plot::Fig(fig),
            &format!(
                "Travel under a sinusoidal current: Fourier amplitude at f {} m, at 2f {} m (the force goes with I^2).",
                g(m.sine.amplitude_at_f_m),
                g(m.sine.amplitude_at_2f_m)
            ),
        )?;
    }
    Ok(())
}
