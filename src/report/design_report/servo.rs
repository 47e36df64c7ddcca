//! The report's servo section: the paper's evaluator fed with this design's carriage mode.

use super::{readable, readable_opt};
use crate::design::evaluate::Evaluation;
use crate::report::html::{table, Block};
use crate::report::section::SectionOutput;
use crate::report::ReportError;

/// Servo: the paper's evaluator fed with this design's carriage mode (files under `servo/`).
pub(super) fn servo_section(eval: &Evaluation) -> Result<SectionOutput, ReportError> {
    let mut out = SectionOutput::new("Servo");
    let s = &eval.summary;
    let servo_files = crate::report::servo_files::outputs(&eval.servo)?;
    out.block(Block::Paragraph(format!(
        "The paper's servo evaluator fed with this design's carriage mode: the conventional dual-stage loop (DSA, \
         benchmark carriage with f1 = {} Hz) against the secondary-actuator servo (SAS) with the stiffness actuator \
         engaged (f1 = {:.1} Hz, zeta = {:.3}). Stroke and NRPE use the carriage-vibration model (white acceleration \
         through the carriage mode; free mode of the LDV spring, engaged at the computed f1).",
        eval.servo.config.dsa_mode.f1_hz, s.f1_hz, s.zeta1
    )));
    out.block(noise_table(eval));
    out.block(margins_table(eval));
    for (file, cap) in [
        ("fig5_dsa_open_loop.svg", "Fig. 5 form: dual-stage open loop for the benchmark and this design's f1, margins marked."),
        ("fig6_ym_over_d.svg", "Fig. 6 form: |y_m/d| for the benchmark and this design's f1."),
        ("fig7_ym_rms_vs_f1.svg", "Fig. 7 form: secondary-actuator displacement versus f1 (normalised to 90 Hz)."),
        ("fig8_stiffness_120hz_vs_f1.svg", "Fig. 8 form: stiffness at 120 Hz versus f1 (normalised), the current penalty."),
        ("fig17_sas_open_loop.svg", "Fig. 17 form: SAS open loop, margins marked."),
        ("fig18_sensitivity.svg", "Fig. 18 form: sensitivity functions of the DSA and the SAS."),
        ("fig19_fig20_psd.svg", "Figs. 19-20 form: PSDs of the position error and of the secondary-actuator displacement."),
    ] {
        if let Some(svg) = servo_files.iter().find(|x| x.name == file) {
            out.block(Block::Figure {
                svg: String::from_utf8_lossy(&svg.bytes).into_owned(),
                caption: cap.into(),
            });
        }
    }
    out.take_files("servo", servo_files);
    if !eval.servo.damping_sensitivity.is_empty() {
        out.block(damping_table(eval));
    }
    Ok(out)
}

/// Stroke and NRPE, suspended and engaged.
fn noise_table(eval: &Evaluation) -> Block {
    let n = &eval.servo.noise;
    table(
        "Stroke and NRPE (3 sigma), actuator suspended (DSA) and engaged (SAS)",
        &["quantity", "DSA (nm)", "SAS (nm)", "reduction (%)"],
        vec![
            vec![
                "NRPE".into(),
                readable(n.nrpe_3sigma_dsa_m * 1e9),
                readable(n.nrpe_3sigma_sas_m * 1e9),
                readable(n.nrpe_reduction_percent),
            ],
            vec![
                "secondary-actuator stroke".into(),
                readable(n.stroke_3sigma_dsa_m * 1e9),
                readable(n.stroke_3sigma_sas_m * 1e9),
                readable(n.stroke_reduction_percent),
            ],
        ],
    )
}

/// The margins and crossovers of both loops.
fn margins_table(eval: &Evaluation) -> Block {
    let d = &eval.servo.dsa_nominal;
    let a = &eval.servo.sas;
    table(
        "Stability margins and crossover frequencies",
        &[
            "loop",
            "gain margin (dB)",
            "phase margin (deg)",
            "gain crossover (Hz)",
            "phase crossover (Hz)",
        ],
        vec![
            vec![
                "DSA".into(),
                readable_opt(d.gain_margin_db),
                readable_opt(d.phase_margin_deg),
                readable_opt(d.gain_crossover_hz),
                readable_opt(d.phase_crossover_hz),
            ],
            vec![
                "SAS".into(),
                readable_opt(a.gain_margin_db),
                readable_opt(a.phase_margin_deg),
                readable_opt(a.gain_crossover_hz),
                readable_opt(a.phase_crossover_hz),
            ],
        ],
    )
}

/// The reductions against the assumed carriage-mode damping.
fn damping_table(eval: &Evaluation) -> Block {
    let rows = eval
        .servo
        .damping_sensitivity
        .iter()
        .map(|t| {
            vec![
                readable_opt(t.zeta_free),
                readable_opt(t.zeta_engaged),
                readable(t.nrpe_reduction_percent),
                readable(t.stroke_reduction_percent),
            ]
        })
        .collect();
    table(
        "Dependence on the assumed carriage-mode damping",
        &[
            "zeta free",
            "zeta engaged",
            "NRPE reduction (%)",
            "stroke reduction (%)",
        ],
        rows,
    )
}
