//! A [`ServoEvaluation`] as files: full JSON, a summary JSON, CSV data of every figure and table
//! (fixed column names, long format for Bode families), and PNG + SVG plots, drawn from the
//! evaluation only (never recomputed). Each group of files is one function returning its
//! [`OutFile`]s; [`outputs`] collects them and [`write_outputs`] writes them with a README.

use crate::report::data::{col, Cell, Column, Table};
use crate::report::plot::{BodeCurve, Figure, LinePlot, Series};
use crate::report::section::{write_files, OutFile, SectionOutput};
use crate::report::ReportError;
use crate::servo::evaluate::{BodeData, DsaPoint, NoiseTable, ServoEvaluation};
use crate::servo::summary;
use std::path::{Path, PathBuf};

/// Columns of every Bode CSV (one row per curve and frequency).
fn bode_columns() -> Vec<Column> {
    vec![
        col("curve", "", "curve name (as in the plot legend)"),
        col(
            "f1_hz",
            "Hz",
            "first carriage resonance of the curve's loop (empty where the curve has none)",
        ),
        col("frequency_hz", "Hz", "frequency"),
        col("magnitude_db", "dB", "20 log10 |G|"),
        col("phase_deg", "deg", "phase of G"),
    ]
}

/// A Bode family in long format; `f1[i]` is curve i's f1 if any.
fn bode_table(about: &str, curves: &[&BodeData], f1: &[Option<f64>]) -> Table {
    let mut t = Table::new(about, bode_columns());
    for (k, c) in curves.iter().enumerate() {
        for i in 0..c.frequency_hz.len() {
            t.row(vec![
                c.name.as_str().into(),
                f1.get(k).copied().flatten().into(),
                c.frequency_hz[i].into(),
                c.magnitude_db[i].into(),
                c.phase_deg[i].into(),
            ]);
        }
    }
    t
}

/// Legend label of a curve: f1 with one decimal instead of every digit.
fn label(c: &BodeData, f1: Option<f64>) -> String {
    match f1 {
        Some(f) => format!("f1 = {f:.1} Hz"),
        None => c.name.clone(),
    }
}

/// The margins of the dual-stage loop with first resonance `f1`, if evaluated.
fn dsa_at(e: &ServoEvaluation, f1: f64) -> Option<&DsaPoint> {
    let same = |p: &&DsaPoint| (p.f1_hz - f1).abs() <= 1e-9 * f1.abs().max(1.0);
    e.dsa
        .iter()
        .find(same)
        .or_else(|| Some(&e.dsa_nominal).filter(same))
}

/// Linear interpolation of `y` at `x` on increasing `xs` (log-frequency grid: in log x).
fn at_frequency(xs: &[f64], ys: &[f64], x: f64) -> Option<f64> {
    let i = xs.windows(2).position(|w| w[0] <= x && x <= w[1])?;
    let (a, b) = (xs[i].ln(), xs[i + 1].ln());
    let s = if b > a { (x.ln() - a) / (b - a) } else { 0.0 };
    Some(ys[i] + s * (ys[i + 1] - ys[i]))
}

/// Margin markers on a Bode figure of an open loop: the gain crossover (|L| = 0 dB) on the
/// magnitude panel labelled with the phase margin, the phase crossover on the phase panel
/// labelled with the gain margin.
struct Margins {
    gain_margin_db: Option<f64>,
    phase_margin_deg: Option<f64>,
    gain_crossover_hz: Option<f64>,
    phase_crossover_hz: Option<f64>,
}

fn add_margin_markers(fig: &mut Figure, c: &BodeData, m: &Margins, who: &str) {
    let fmt = |v: Option<f64>, d: usize| v.map_or("none".into(), |x| format!("{x:.d$}"));
    if let Some(fc) = m.gain_crossover_hz {
        if let Some(y) = at_frequency(&c.frequency_hz, &c.magnitude_db, fc) {
            fig.panels[0].series.push(Series::points(
                format!(
                    "{who}: gain crossover {fc:.0} Hz, phase margin {} deg",
                    fmt(m.phase_margin_deg, 1)
                ),
                vec![fc],
                vec![y],
            ));
        }
    }
    if let Some(fp) = m.phase_crossover_hz {
        if let Some(y) = at_frequency(&c.frequency_hz, &c.phase_deg, fp) {
            fig.panels[1].series.push(Series::points(
                format!(
                    "{who}: phase crossover {fp:.0} Hz, gain margin {} dB",
                    fmt(m.gain_margin_db, 1)
                ),
                vec![fp],
                vec![y],
            ));
        }
    }
}

fn bode_figure(title: &str, curves: &[&BodeData], f1: &[Option<f64>]) -> Figure {
    let curves: Vec<BodeCurve> = curves
        .iter()
        .enumerate()
        .map(|(k, c)| BodeCurve {
            name: label(c, f1.get(k).copied().flatten()),
            frequency_hz: c.frequency_hz.clone(),
            magnitude_db: c.magnitude_db.clone(),
            phase_deg: c.phase_deg.clone(),
        })
        .collect();
    Figure::bode(title, &curves)
}

fn figure_files(
    out: &mut SectionOutput,
    name: &str,
    about: &str,
    fig: &Figure,
) -> Result<(), ReportError> {
    out.file(
        &format!("{name}.png"),
        fig.to_png()?,
        &format!("{about} (PNG)"),
    );
    out.file(
        &format!("{name}.svg"),
        fig.to_svg()?.into_bytes(),
        &format!("{about} (SVG)"),
    );
    Ok(())
}

/// (file stem, title, curves, f1 of each curve).
type BodeGroup<'a> = (&'a str, &'a str, Vec<&'a BodeData>, &'a [Option<f64>]);

/// Bode families: Figs. 3-6, 17, 18 (CSV, PNG, SVG), with margin markers on the open loops.
pub fn bode_files(e: &ServoEvaluation) -> Result<Vec<OutFile>, ReportError> {
    let mut out = SectionOutput::new("bode");
    let f1s: Vec<Option<f64>> = e.config.bode_f1_hz.iter().map(|&f| Some(f)).collect();
    let fig3: Vec<&BodeData> = e.fig3_pv.iter().collect();
    let fig5: Vec<&BodeData> = e.fig5_dsa_open_loop.iter().collect();
    let fig6: Vec<&BodeData> = e.fig6_ym_over_d.iter().collect();
    let fig18: Vec<&BodeData> = e.fig18_sensitivity.iter().collect();
    let sas_f1 = [Some(e.config.sas_mode.f1_hz)];
    let groups: [BodeGroup; 6] = [
        ("fig3_pv", "Fig. 3: VCM plant P_v versus f1", fig3, &f1s),
        (
            "fig4_pm",
            "Fig. 4: secondary-actuator plant P_m",
            vec![&e.fig4_pm],
            &[],
        ),
        (
            "fig5_dsa_open_loop",
            "Fig. 5: dual-stage open loop versus f1",
            fig5,
            &f1s,
        ),
        (
            "fig6_ym_over_d",
            "Fig. 6: y_m / d versus f1 (m per unit acceleration)",
            fig6,
            &f1s,
        ),
        (
            "fig17_sas_open_loop",
            "Fig. 17: SAS open loop",
            vec![&e.fig17_sas_open_loop],
            &sas_f1,
        ),
        (
            "fig18_sensitivity",
            "Fig. 18: sensitivity functions",
            fig18,
            &[],
        ),
    ];
    for (name, title, curves, f1) in groups {
        out.table(
            &format!("{name}.csv"),
            &bode_table(
                &format!("{title}: one row per curve and frequency"),
                &curves,
                f1,
            ),
        )?;
        let mut fig = bode_figure(title, &curves, f1);
        if name == "fig5_dsa_open_loop" {
            for (k, c) in curves.iter().enumerate() {
                if let Some(p) = f1.get(k).copied().flatten().and_then(|f| dsa_at(e, f)) {
                    let m = Margins {
                        gain_margin_db: p.gain_margin_db,
                        phase_margin_deg: p.phase_margin_deg,
                        gain_crossover_hz: p.gain_crossover_hz,
                        phase_crossover_hz: p.phase_crossover_hz,
                    };
                    add_margin_markers(&mut fig, c, &m, &label(c, Some(p.f1_hz)));
                }
            }
        }
        if name == "fig17_sas_open_loop" {
            let s = &e.sas;
            let m = Margins {
                gain_margin_db: s.gain_margin_db,
                phase_margin_deg: s.phase_margin_deg,
                gain_crossover_hz: s.gain_crossover_hz,
                phase_crossover_hz: s.phase_crossover_hz,
            };
            add_margin_markers(&mut fig, curves[0], &m, "SAS");
        }
        figure_files(&mut out, name, title, &fig)?;
    }
    Ok(out.files)
}

/// The dual-stage sweep over f1: Figs. 7, 8 (CSV, PNG, SVG).
pub fn f1_sweep_files(e: &ServoEvaluation) -> Result<Vec<OutFile>, ReportError> {
    let mut out = SectionOutput::new("f1 sweep");
    out.table("fig7_fig8_vs_f1.csv", &f1_sweep_table(e))?;
    let f1: Vec<f64> = e.dsa.iter().map(|p| p.f1_hz).collect();
    let reference = e.config.f1_reference_hz;
    let fig7 = Figure::stacked(
        "",
        vec![LinePlot::new(
            format!("Fig. 7: secondary-actuator displacement, normalised to f1 = {reference} Hz"),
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
    );
    figure_files(
        &mut out,
        "fig7_ym_rms_vs_f1",
        "Fig. 7: y_m versus f1",
        &fig7,
    )?;
    let fig8 = Figure::stacked(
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
    );
    figure_files(
        &mut out,
        "fig8_stiffness_120hz_vs_f1",
        "Fig. 8: stiffness at the RRO frequency versus f1",
        &fig8,
    )?;
    Ok(out.files)
}

/// `fig7_fig8_vs_f1.csv`: the dual-stage loop at each f1 of the sweep.
fn f1_sweep_table(e: &ServoEvaluation) -> Table {
    let mut t = Table::new(
        "dual-stage loop at each f1 of the sweep (Figs. 7, 8): one row per f1",
        vec![
            col("f1_hz", "Hz", "first carriage resonance"),
            col("zeta1_ratio", "1", "its damping ratio"),
            col("closed_loop_stable", "", "true or false"),
            col("gain_margin_db", "dB", "gain margin (empty: none)"),
            col("phase_margin_deg", "deg", "phase margin (empty: none)"),
            col("gain_crossover_hz", "Hz", "where |L| = 0 dB"),
            col(
                "phase_crossover_hz",
                "Hz",
                "where the phase of L is -180 deg",
            ),
            col(
                "ym_rms_ratio",
                "1",
                "RMS y_m, white d, over its value at the reference f1 (Fig. 7)",
            ),
            col(
                "ym_peak_ratio",
                "1",
                "peak |y_m/d| over its value at the reference f1",
            ),
            col("ym_peak_hz", "Hz", "frequency of the peak of |y_m/d|"),
            col(
                "stiffness_120hz_ratio",
                "1",
                "1/|P_v| at the RRO frequency over its value at the reference f1 (Fig. 8)",
            ),
        ],
    );
    for p in &e.dsa {
        t.row(vec![
            p.f1_hz.into(),
            p.zeta1.into(),
            p.closed_loop_stable.into(),
            p.gain_margin_db.into(),
            p.phase_margin_deg.into(),
            p.gain_crossover_hz.into(),
            p.phase_crossover_hz.into(),
            p.ym_rms_normalized.into(),
            p.ym_peak_normalized.into(),
            p.ym_peak_hz.into(),
            p.stiffness_120hz_normalized.into(),
        ]);
    }
    t
}

fn noise_table(about: &str, rows: &[&NoiseTable]) -> Table {
    let mut t = Table::new(
        about,
        vec![
            col(
                "zeta_free_ratio",
                "1",
                "damping of the free carriage mode (empty: configured spectra)",
            ),
            col("zeta_engaged_ratio", "1", "damping of the engaged mode"),
            col(
                "acceleration_psd_m2_s4_per_hz",
                "(m/s^2)^2/Hz",
                "one-sided white acceleration PSD (model spectra)",
            ),
            col("nrpe_3sigma_dsa_nm", "nm", "NRPE, 3 sigma, dual-stage loop"),
            col("nrpe_3sigma_sas_nm", "nm", "NRPE, 3 sigma, SAS"),
            col("nrpe_reduction_pct", "%", "1 - SAS / DSA (Table 5)"),
            col(
                "stroke_3sigma_dsa_nm",
                "nm",
                "secondary-actuator stroke, 3 sigma, DSA",
            ),
            col(
                "stroke_3sigma_sas_nm",
                "nm",
                "secondary-actuator stroke, 3 sigma, SAS",
            ),
            col("stroke_reduction_pct", "%", "1 - SAS / DSA (Table 6)"),
        ],
    );
    for r in rows {
        t.row(vec![
            r.zeta_free.into(),
            r.zeta_engaged.into(),
            r.acceleration_psd.into(),
            (r.nrpe_3sigma_dsa_m * 1e9).into(),
            (r.nrpe_3sigma_sas_m * 1e9).into(),
            r.nrpe_reduction_percent.into(),
            (r.stroke_3sigma_dsa_m * 1e9).into(),
            (r.stroke_3sigma_sas_m * 1e9).into(),
            r.stroke_reduction_percent.into(),
        ]);
    }
    t
}

/// Tables 5, 6 and their dependence on the assumed damping; the PSDs (Figs. 19, 20).
pub fn noise_files(e: &ServoEvaluation) -> Result<Vec<OutFile>, ReportError> {
    let mut out = SectionOutput::new("noise");
    out.table(
        "tables5_6.csv",
        &noise_table(
            "Tables 5, 6 with the configured spectra (one row)",
            &[&e.noise],
        ),
    )?;
    let rows: Vec<&NoiseTable> = e.damping_sensitivity.iter().collect();
    out.table(
        "damping_sensitivity.csv",
        &noise_table(
            "Tables 5, 6 per assumed carriage-mode damping (one row per case)",
            &rows,
        ),
    )?;
    let mut t = Table::new(
        "position-error and stroke PSDs (Figs. 19, 20 analogues): one row per frequency",
        vec![
            col("frequency_hz", "Hz", "frequency"),
            col("nrpe_dsa_m2_per_hz", "m^2/Hz", "NRPE PSD, dual-stage"),
            col("nrpe_sas_m2_per_hz", "m^2/Hz", "NRPE PSD, SAS"),
            col("stroke_dsa_m2_per_hz", "m^2/Hz", "stroke PSD, dual-stage"),
            col("stroke_sas_m2_per_hz", "m^2/Hz", "stroke PSD, SAS"),
        ],
    );
    for i in 0..e.psd_frequency_hz.len() {
        t.row(vec![
            e.psd_frequency_hz[i].into(),
            e.psd_nrpe_dsa[i].into(),
            e.psd_nrpe_sas[i].into(),
            e.psd_stroke_dsa[i].into(),
            e.psd_stroke_sas[i].into(),
        ]);
    }
    out.table("fig19_fig20_psd.csv", &t)?;
    let psd_plot = |title: &str, a: &[f64], b: &[f64]| {
        LinePlot::new(title, "Frequency (Hz)", "PSD (m^2/Hz)")
            .log_axes(true, true)
            .with_series(Series::new(
                "dual-stage",
                e.psd_frequency_hz.clone(),
                a.to_vec(),
            ))
            .with_series(Series::new("SAS", e.psd_frequency_hz.clone(), b.to_vec()))
    };
    let fig = Figure::stacked(
        "",
        vec![
            psd_plot(
                "Fig. 19 analogue: NRPE PSD (model spectra)",
                &e.psd_nrpe_dsa,
                &e.psd_nrpe_sas,
            ),
            psd_plot(
                "Fig. 20 analogue: secondary-actuator displacement PSD",
                &e.psd_stroke_dsa,
                &e.psd_stroke_sas,
            ),
        ],
    );
    figure_files(&mut out, "fig19_fig20_psd", "Figs. 19-20: PSDs", &fig)?;
    Ok(out.files)
}

/// Stability margins and crossovers of both loops, the 120 Hz current ratio (margins.csv).
pub fn margin_files(e: &ServoEvaluation) -> Result<Vec<OutFile>, ReportError> {
    let mut out = SectionOutput::new("margins");
    let mut t = Table::new(
        "stability margins of the conventional dual-stage loop and the SAS: one row per loop",
        vec![
            col("loop", "", "dual_stage or sas"),
            col(
                "f1_hz",
                "Hz",
                "first carriage resonance of the loop's plant",
            ),
            col("closed_loop_stable", "", "true or false"),
            col("gain_margin_db", "dB", "gain margin (empty: none)"),
            col("phase_margin_deg", "deg", "phase margin (empty: none)"),
            col("gain_crossover_hz", "Hz", "where |L| = 0 dB"),
            col(
                "phase_crossover_hz",
                "Hz",
                "where the phase of L is -180 deg",
            ),
            col(
                "rro_current_ratio",
                "1",
                "120 Hz RRO current relative to a typical VCM servo (SAS only)",
            ),
        ],
    );
    let m = &e.dsa_nominal;
    t.row(vec![
        "dual_stage".into(),
        m.f1_hz.into(),
        m.closed_loop_stable.into(),
        m.gain_margin_db.into(),
        m.phase_margin_deg.into(),
        m.gain_crossover_hz.into(),
        m.phase_crossover_hz.into(),
        Cell::Empty,
    ]);
    let s = &e.sas;
    t.row(vec![
        "sas".into(),
        e.config.sas_mode.f1_hz.into(),
        s.closed_loop_stable.into(),
        s.gain_margin_db.into(),
        s.phase_margin_deg.into(),
        s.gain_crossover_hz.into(),
        s.phase_crossover_hz.into(),
        s.rro_current_ratio.into(),
    ]);
    out.table("margins.csv", &t)?;
    out.json(
        "servo.json",
        "the whole servo evaluation (every curve and table)",
        e,
    )?;
    out.json("summary.json", "the servo headline numbers", &summary(e))?;
    Ok(out.files)
}

/// Every servo file.
pub fn outputs(e: &ServoEvaluation) -> Result<Vec<OutFile>, ReportError> {
    let mut files = bode_files(e)?;
    files.extend(f1_sweep_files(e)?);
    files.extend(noise_files(e)?);
    files.extend(margin_files(e)?);
    Ok(files)
}

/// Writes everything into `dir` (created if needed) with its README.txt; returns the files
/// written.
pub fn write_outputs(e: &ServoEvaluation, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    write_files(dir, "stiffact servo evaluation", &outputs(e)?)
}
