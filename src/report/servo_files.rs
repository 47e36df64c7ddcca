//! Writes a [`ServoEvaluation`] into a directory: full JSON, a summary JSON, CSV data of every
//! figure and table, and PNG + SVG plots (drawn from the evaluation only, never recomputed).

use crate::report::plot::{BodeCurve, Figure, LinePlot, Series};
use crate::report::{write_atomic, write_json, ReportError};
use crate::servo::evaluate::{BodeData, NoiseTable, ServoEvaluation};
use crate::servo::summary;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| format!("{v}"))
}

fn bode_csv(curves: &[&BodeData]) -> String {
    let mut s = String::from("frequency_hz");
    for c in curves {
        let _ = write!(s, ",{} magnitude_db,{} phase_deg", c.name, c.name);
    }
    s.push('\n');
    let n = curves.first().map_or(0, |c| c.frequency_hz.len());
    for i in 0..n {
        let _ = write!(s, "{}", curves[0].frequency_hz[i]);
        for c in curves {
            let _ = write!(s, ",{},{}", c.magnitude_db[i], c.phase_deg[i]);
        }
        s.push('\n');
    }
    s
}

fn bode_figure(title: &str, curves: &[&BodeData]) -> Figure {
    let curves: Vec<BodeCurve> = curves
        .iter()
        .map(|c| BodeCurve {
            name: c.name.clone(),
            frequency_hz: c.frequency_hz.clone(),
            magnitude_db: c.magnitude_db.clone(),
            phase_deg: c.phase_deg.clone(),
        })
        .collect();
    Figure::bode(title, &curves)
}

fn noise_csv(rows: &[&NoiseTable]) -> String {
    let mut s = String::from(
        "zeta_free,zeta_engaged,acceleration_psd_m2_s4_per_hz,nrpe_3sigma_dsa_nm,nrpe_3sigma_sas_nm,nrpe_reduction_percent,stroke_3sigma_dsa_nm,stroke_3sigma_sas_nm,stroke_reduction_percent\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{}",
            opt(r.zeta_free),
            opt(r.zeta_engaged),
            opt(r.acceleration_psd),
            r.nrpe_3sigma_dsa_m * 1e9,
            r.nrpe_3sigma_sas_m * 1e9,
            r.nrpe_reduction_percent,
            r.stroke_3sigma_dsa_m * 1e9,
            r.stroke_3sigma_sas_m * 1e9,
            r.stroke_reduction_percent
        );
    }
    s
}

/// Writes everything into `dir` (created if needed); returns the files written.
pub fn write_outputs(e: &ServoEvaluation, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let mut files = Vec::new();
    let mut text = |name: &str, body: String| -> Result<(), ReportError> {
        let p = dir.join(name);
        write_atomic(&p, body.as_bytes())?;
        files.push(p);
        Ok(())
    };
    let fig3: Vec<&BodeData> = e.fig3_pv.iter().collect();
    let fig5: Vec<&BodeData> = e.fig5_dsa_open_loop.iter().collect();
    let fig6: Vec<&BodeData> = e.fig6_ym_over_d.iter().collect();
    let fig18: Vec<&BodeData> = e.fig18_sensitivity.iter().collect();
    text("fig3_pv.csv", bode_csv(&fig3))?;
    text("fig4_pm.csv", bode_csv(&[&e.fig4_pm]))?;
    text("fig5_dsa_open_loop.csv", bode_csv(&fig5))?;
    text("fig6_ym_over_d.csv", bode_csv(&fig6))?;
    text(
        "fig17_sas_open_loop.csv",
        bode_csv(&[&e.fig17_sas_open_loop]),
    )?;
    text("fig18_sensitivity.csv", bode_csv(&fig18))?;
    let mut s = String::from("f1_hz,zeta1,closed_loop_stable,gain_margin_db,phase_margin_deg,gain_crossover_hz,phase_crossover_hz,ym_rms_normalized,ym_peak_normalized,ym_peak_hz,stiffness_120hz_normalized\n");
    for p in &e.dsa {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            p.f1_hz,
            p.zeta1,
            p.closed_loop_stable,
            opt(p.gain_margin_db),
            opt(p.phase_margin_deg),
            opt(p.gain_crossover_hz),
            opt(p.phase_crossover_hz),
            p.ym_rms_normalized,
            p.ym_peak_normalized,
            p.ym_peak_hz,
            p.stiffness_120hz_normalized
        );
    }
    text("fig7_fig8_vs_f1.csv", s)?;
    text("tables5_6.csv", noise_csv(&[&e.noise]))?;
    let rows: Vec<&NoiseTable> = e.damping_sensitivity.iter().collect();
    text("damping_sensitivity.csv", noise_csv(&rows))?;
    let mut s = String::from("frequency_hz,nrpe_dsa_m2_per_hz,nrpe_sas_m2_per_hz,stroke_dsa_m2_per_hz,stroke_sas_m2_per_hz\n");
    for i in 0..e.psd_frequency_hz.len() {
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            e.psd_frequency_hz[i],
            e.psd_nrpe_dsa[i],
            e.psd_nrpe_sas[i],
            e.psd_stroke_dsa[i],
            e.psd_stroke_sas[i]
        );
    }
    text("fig19_fig20_psd.csv", s)?;
    let mut s = String::from("quantity,dual_stage,sas\n");
    let m = &e.dsa_nominal;
    let _ = writeln!(
        s,
        "closed_loop_stable,{},{}",
        m.closed_loop_stable, e.sas.closed_loop_stable
    );
    let sas = &e.sas;
    for (name, dsa, sas) in [
        ("gain_margin_db", m.gain_margin_db, sas.gain_margin_db),
        ("phase_margin_deg", m.phase_margin_deg, sas.phase_margin_deg),
        (
            "gain_crossover_hz",
            m.gain_crossover_hz,
            sas.gain_crossover_hz,
        ),
        (
            "phase_crossover_hz",
            m.phase_crossover_hz,
            sas.phase_crossover_hz,
        ),
    ] {
        let _ = writeln!(s, "{name},{},{}", opt(dsa), opt(sas));
    }
    let _ = writeln!(s, "rro_current_ratio,,{}", e.sas.rro_current_ratio);
    text("margins.csv", s)?;

    let full = dir.join("servo.json");
    write_json(&full, e)?;
    files.push(full);
    let short = dir.join("summary.json");
    write_json(&short, &summary(e))?;
    files.push(short);

    let mut figures: Vec<(&str, Figure)> = vec![
        (
            "fig3_pv",
            bode_figure("Fig. 3: VCM plant P_v versus f1", &fig3),
        ),
        (
            "fig4_pm",
            bode_figure("Fig. 4: secondary-actuator plant P_m", &[&e.fig4_pm]),
        ),
        (
            "fig5_dsa_open_loop",
            bode_figure("Fig. 5: dual-stage open loop versus f1", &fig5),
        ),
        (
            "fig6_ym_over_d",
            bode_figure("Fig. 6: y_m / d versus f1 (m per unit acceleration)", &fig6),
        ),
        (
            "fig17_sas_open_loop",
            bode_figure("Fig. 17: SAS open loop", &[&e.fig17_sas_open_loop]),
        ),
        (
            "fig18_sensitivity",
            bode_figure("Fig. 18: sensitivity functions", &fig18),
        ),
    ];
    let f1: Vec<f64> = e.dsa.iter().map(|p| p.f1_hz).collect();
    let reference = e.config.f1_reference_hz;
    figures.push((
        "fig7_ym_rms_vs_f1",
        Figure::stacked(
            "",
            vec![LinePlot::new(
                format!(
                    "Fig. 7: secondary-actuator displacement, normalised to f1 = {reference} Hz"
                ),
                "First resonant frequency f1 (Hz)",
                "Normalised y_m (1)",
            )
            .with_series(Series::new(
                "RMS y_m, white d (Fig. 7 as described)",
                f1.clone(),
                e.dsa.iter().map(|p| p.ym_rms_normalized).collect(),
            ))
            .with_series(Series::new(
                "peak |y_m/d| (alternative reading)",
                f1.clone(),
                e.dsa.iter().map(|p| p.ym_peak_normalized).collect(),
            ))],
        ),
    ));
    figures.push((
        "fig8_stiffness_120hz_vs_f1",
        Figure::stacked(
            "",
            vec![LinePlot::new(
                format!(
                    "Fig. 8: stiffness 1/|P_v| at {} Hz, normalised to f1 = {reference} Hz",
                    e.config.rro_frequency_hz
                ),
                "First resonant frequency f1 (Hz)",
                "Normalised stiffness (1)",
            )
            .with_series(Series::new(
                "1/|P_v|",
                f1,
                e.dsa.iter().map(|p| p.stiffness_120hz_normalized).collect(),
            ))],
        ),
    ));
    let psd_plot = |title: &str, y: &str, a: &[f64], b: &[f64]| {
        LinePlot::new(title, "Frequency (Hz)", y)
            .log_axes(true, true)
            .with_series(Series::new(
                "dual-stage",
                e.psd_frequency_hz.clone(),
                a.to_vec(),
            ))
            .with_series(Series::new("SAS", e.psd_frequency_hz.clone(), b.to_vec()))
    };
    figures.push((
        "fig19_fig20_psd",
        Figure::stacked(
            "",
            vec![
                psd_plot(
                    "Fig. 19 analogue: NRPE PSD (model spectra)",
                    "PSD (m^2/Hz)",
                    &e.psd_nrpe_dsa,
                    &e.psd_nrpe_sas,
                ),
                psd_plot(
                    "Fig. 20 analogue: secondary-actuator displacement PSD",
                    "PSD (m^2/Hz)",
                    &e.psd_stroke_dsa,
                    &e.psd_stroke_sas,
                ),
            ],
        ),
    ));
    for (name, fig) in &figures {
        let png = dir.join(format!("{name}.png"));
        fig.write_png(&png)?;
        files.push(png);
        let svg = dir.join(format!("{name}.svg"));
        fig.write_svg(&svg)?;
        files.push(svg);
    }
    Ok(files)
}
