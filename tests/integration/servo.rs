//! Integration tests: servo (library API and the `stiffact servo` command).

use super::util::{json_stdout, scratch};
use stiffact::servo::evaluate::ServoConfig;
use stiffact::servo::loops::{DsaLoop, SasLoop};
use stiffact::servo::models::Eq11Form;
use stiffact::servo::spectrum::{PsdTable, VibrationSpectra};
use stiffact::servo::{evaluate, ServoError};

fn short_config() -> ServoConfig {
    ServoConfig {
        f1_sweep_hz: vec![90.0, 400.0],
        damping_study: vec![0.05],
        ..ServoConfig::default()
    }
}

#[test]
fn json_summary_has_the_documented_fields_one_entry_per_f1() {
    let v = json_stdout(&["servo", "--json", "--f1", "90,400", "--f1", "1000"]);
    let dsa = v["dsa"].as_array().expect("dsa array");
    assert_eq!(dsa.len(), 3);
    for key in [
        "f1_hz",
        "gain_margin_db",
        "phase_margin_deg",
        "gain_crossover_hz",
        "phase_crossover_hz",
        "ym_rms_normalized",
        "stiffness_120hz_normalized",
    ] {
        assert!(dsa[0][key].is_number(), "dsa missing {key}");
    }
    for key in [
        "gain_margin_db",
        "phase_margin_deg",
        "gain_crossover_hz",
        "rro_current_ratio",
    ] {
        assert!(v["sas"][key].is_number(), "sas missing {key}");
    }
    // Normalised to f1 = 90 Hz: increasing f1 lowers the stroke and raises the stiffness.
    let ym: Vec<f64> = dsa
        .iter()
        .map(|p| p["ym_rms_normalized"].as_f64().unwrap_or(f64::NAN))
        .collect();
    assert!((ym[0] - 1.0).abs() < 1e-12 && ym[1] < ym[0] && ym[2] < ym[1]);
}

#[test]
fn default_sweep_is_90_to_1000_hz_in_10_hz_steps() {
    let cfg = ServoConfig::default();
    assert_eq!(cfg.f1_sweep_hz.len(), 92);
    assert_eq!(cfg.f1_sweep_hz[0], 90.0);
    assert_eq!(cfg.f1_sweep_hz[91], 1000.0);
}

// Refused flags (bad --f1, unknown --loop, missing spectrum files): the table in `cli`.

#[test]
fn out_dir_gets_plots_csv_and_json() {
    let scratch = scratch("servo-out");
    let dir = scratch.join("out");
    super::util::success(&[
        "servo",
        "--f1",
        "90,200,400",
        "--out",
        dir.to_str().unwrap(),
    ]);
    for name in [
        "servo.json",
        "summary.json",
        "fig3_pv.png",
        "fig3_pv.svg",
        "fig5_dsa_open_loop.png",
        "fig7_ym_rms_vs_f1.svg",
        "fig8_stiffness_120hz_vs_f1.png",
        "fig17_sas_open_loop.png",
        "fig18_sensitivity.svg",
        "fig7_fig8_vs_f1.csv",
        "tables5_6.csv",
        "damping_sensitivity.csv",
    ] {
        let len = std::fs::metadata(dir.join(name))
            .map(|m| m.len())
            .unwrap_or(0);
        assert!(len > 100, "{name}: {len} bytes");
    }
    let csv = std::fs::read_to_string(dir.join("fig7_fig8_vs_f1.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 4);
    let svg = std::fs::read_to_string(dir.join("fig5_dsa_open_loop.svg")).expect("svg");
    assert!(svg.contains("Frequency (Hz)") && svg.contains("Magnitude (dB)"));
}

#[test]
fn printed_eq11_destroys_the_sas_margins() {
    // Evidence for the Eq. 11 misprint: the printed (4000 pi)^2 gives a loop far from the
    // printed 19.8 dB / 70 deg; the corrected form is within 0.05 dB / 0.5 deg.
    let grid = stiffact::servo::tf::log_grid_hz(1.0, 1.0e5, 2000);
    let pm = |form| {
        let l = SasLoop::paper(form);
        stiffact::servo::margins::margins(&|w| l.open_loop(w), &grid)
    };
    let printed = pm(Eq11Form::Printed);
    let corrected = pm(Eq11Form::Corrected);
    assert!((corrected.gain_margin_db.unwrap_or(0.0) - 19.8).abs() < 0.05);
    assert!(printed.phase_margin_deg.unwrap_or(0.0) < 20.0);
}

#[test]
fn k_zero_misses_the_printed_4khz_crossover() {
    // Evidence for K = 1: with K = 0 the dual-stage crossover is ~3.6 kHz, not 4 kHz.
    let grid = stiffact::servo::tf::log_grid_hz(1.0, 1.0e5, 2000);
    let wgc = |k| {
        let l = DsaLoop::paper(90.0, 0.5, k).expect("loop");
        stiffact::servo::margins::margins(&|w| l.open_loop(w), &grid)
            .gain_crossover_hz
            .unwrap_or(0.0)
    };
    assert!((wgc(1.0) - 4000.0).abs() < 50.0);
    assert!((wgc(0.0) - 4000.0).abs() > 300.0);
}

#[test]
fn tabulated_spectra_agree_with_the_model_spectra() {
    // The CSV path (trapezoid on a table) and the model path (Lyapunov) must agree when the
    // table samples the model spectrum densely.
    let cfg = short_config();
    let model = evaluate(&cfg).expect("model");
    let s0 = model.noise.acceleration_psd.expect("level");
    let VibrationSpectra::Model { free, engaged, .. } = &cfg.vibration else {
        panic!("default is the model");
    };
    let table = |m: &stiffact::servo::spectrum::CarriageMode| {
        let g = m.tf().expect("tf");
        let f = stiffact::servo::tf::log_grid_hz(0.1, 2.0e5, 4000);
        let p = f
            .iter()
            .map(|&f| s0 * g.at(2.0 * std::f64::consts::PI * f).norm_sqr())
            .collect();
        PsdTable {
            frequency_hz: f,
            psd_m2_per_hz: p,
        }
    };
    let cfg_t = ServoConfig {
        vibration: VibrationSpectra::Tables {
            free: table(free),
            engaged: table(engaged),
        },
        ..cfg.clone()
    };
    let tab = evaluate(&cfg_t).expect("tables");
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    assert!(rel(tab.noise.nrpe_3sigma_dsa_m, model.noise.nrpe_3sigma_dsa_m) < 1e-3);
    assert!(rel(tab.noise.nrpe_3sigma_sas_m, model.noise.nrpe_3sigma_sas_m) < 1e-3);
    assert!(
        rel(
            tab.noise.stroke_3sigma_dsa_m,
            model.noise.stroke_3sigma_dsa_m
        ) < 1e-3
    );
    assert!(
        rel(
            tab.noise.stroke_3sigma_sas_m,
            model.noise.stroke_3sigma_sas_m
        ) < 1e-3
    );
}

#[test]
fn csv_spectrum_parser_rejects_bad_rows() {
    let ok = PsdTable::parse_csv("frequency_hz,psd\n10,1e-20\n20,2e-20\n", "t").expect("ok");
    assert_eq!(ok.frequency_hz, vec![10.0, 20.0]);
    for bad in ["10,1\n5,1\n", "10,-1\n20,1\n", "10,1\nabc,1\n", "10,1\n"] {
        assert!(
            matches!(PsdTable::parse_csv(bad, "t"), Err(ServoError::Csv { .. })),
            "{bad}"
        );
    }
}

#[test]
fn invalid_config_is_a_typed_error_not_a_panic() {
    let mut cfg = short_config();
    cfg.f1_sweep_hz = vec![90.0, f64::NAN];
    assert!(matches!(
        evaluate(&cfg),
        Err(ServoError::InvalidParameter { .. })
    ));
    let mut cfg = short_config();
    cfg.sas_mode.zeta = 0.0;
    assert!(evaluate(&cfg).is_err());
}

#[test]
fn unstable_loop_is_refused() {
    // A large estimator gain destabilises the dual-stage loop: evaluate must not report
    // margins as if the loop were fine.
    let mut cfg = short_config();
    cfg.k_estimator = 200.0;
    let err = evaluate(&cfg).expect_err("K = 200 must destabilise the loop");
    assert!(matches!(err, ServoError::Unstable { .. }), "{err}");
    // The margins alone would look fine-ish; the closed-loop verdict is what refuses it.
    let l = DsaLoop::paper(90.0, 0.5, 200.0).expect("loop");
    let poles = l.closed_loop(None).and_then(|c| c.poles()).expect("poles");
    let grid = stiffact::servo::tf::log_grid_hz(1.0, 1.0e5, 2000);
    let m = stiffact::servo::margins::margins(&|w| l.open_loop(w), &grid);
    let lm = stiffact::servo::margins::LoopMargins::new(m, &poles);
    assert!(!lm.closed_loop_stable && lm.margins.phase_margin_deg.is_none());
}

#[test]
fn bundled_example_spectra_reproduce_the_model_tables_through_the_cli() {
    // validation/servo/example_spectrum_*.csv sample the default model at 100 points/decade.
    let dir = super::util::root().join("validation/servo");
    let run = |extra: &[&str]| {
        let mut args = vec!["servo", "--json", "--f1", "90"];
        args.extend_from_slice(extra);
        let v = json_stdout(&args);
        let t = &v["tables_5_6"];
        [
            t["nrpe_reduction_percent"].as_f64().unwrap_or(f64::NAN),
            t["stroke_reduction_percent"].as_f64().unwrap_or(f64::NAN),
            t["nrpe_3sigma_dsa_m"].as_f64().unwrap_or(f64::NAN),
        ]
    };
    let model = run(&[]);
    let free = dir.join("example_spectrum_free.csv");
    let engaged = dir.join("example_spectrum_engaged.csv");
    let (free, engaged) = (free.to_string_lossy(), engaged.to_string_lossy());
    let table = run(&["--spectrum-free", &free, "--spectrum-engaged", &engaged]);
    assert!((model[0] - table[0]).abs() < 0.5, "{model:?} vs {table:?}");
    assert!((model[1] - table[1]).abs() < 0.5, "{model:?} vs {table:?}");
    assert!(
        (model[2] / table[2] - 1.0).abs() < 0.01,
        "{model:?} vs {table:?}"
    );
}
