//! Integration tests: the design loop end to end, studies, the force check, and the
//! validation suite.

use std::path::{Path, PathBuf};
use std::process::Command;

fn stiffact(args: &[&str], threads: Option<usize>) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_stiffact"));
    c.args(args);
    if let Some(n) = threads {
        c.env("RAYON_NUM_THREADS", n.to_string());
    }
    c.output().expect("the stiffact binary runs")
}

/// Runs a command that must succeed and print JSON; returns the parsed stdout.
fn stiffact_json(args: &[&str]) -> serde_json::Value {
    let o = stiffact(args, None);
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("stdout is JSON")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stiffact-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The bundled prototype on a coarse linear mesh (fast; the physics is the same).
fn coarse_prototype(dir: &Path, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string("geometries/prototype.toml").unwrap();
    let p = dir.join("prototype-coarse.toml");
    std::fs::write(
        &p,
        format!("{text}\n[design]\nmesh_scale = 2.5\nelement_order = \"linear\"\n{extra}"),
    )
    .unwrap();
    p
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn every_validation_case_passes() {
    let rows = stiffact::validation::run_all();
    let failed: Vec<_> = rows.iter().filter(|r| !r.pass).collect();
    assert!(
        failed.is_empty(),
        "{}",
        stiffact::validation::format_table(&rows)
    );
}

#[test]
fn design_report_is_complete_and_independent_of_thread_count() {
    let dir = scratch("design");
    let geom = coarse_prototype(&dir, "");
    let mut reports = Vec::new();
    for threads in [1, 2] {
        let out = dir.join(format!("out{threads}"));
        let o = stiffact(
            &[
                "design",
                geom.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            Some(threads),
        );
        assert!(
            o.status.success(),
            "stderr: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(stdout.contains("new first resonance f1"), "{stdout}");
        let html = std::fs::read_to_string(out.join("report.html")).unwrap();
        // Every plot inline: mesh, 5 sweep plots, field, 2 mechanics, 7 servo figures.
        assert!(
            html.matches("<svg").count() >= 16,
            "{} svg",
            html.matches("<svg").count()
        );
        assert!(html.contains("Requirement verdicts") && html.contains("Provenance"));
        for f in [
            "report.json",
            "requirements.csv",
            "magnetics_sweep.csv",
            "plots/field.png",
            "plots/mesh.png",
            "servo/fig7_ym_rms_vs_f1.png",
        ] {
            assert!(out.join(f).exists(), "{f} missing");
        }
        let r = json(&out.join("report.json"));
        for key in [
            "f1_hz",
            "contact_force_n",
            "operating_time_s",
            "stroke_reduction_pct",
            "nrpe_reduction_pct",
            "current_120hz_ratio",
            "dsa_gain_margin_db",
            "dsa_phase_margin_deg",
        ] {
            assert!(r[key].is_number(), "{key}: {}", r[key]);
        }
        let reqs = r["requirements"].as_array().unwrap();
        assert!(reqs
            .iter()
            .all(|q| q["name"].is_string() && q["pass"].is_boolean()));
        reports.push(r);
    }
    for key in [
        "f1_hz",
        "contact_force_n",
        "operating_time_s",
        "stroke_reduction_pct",
        "current_120hz_ratio",
    ] {
        assert_eq!(
            reports[0][key], reports[1][key],
            "{key} differs between 1 and 2 threads"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_design_failing_in_mechanics_names_the_stage_and_writes_nothing() {
    let dir = scratch("bad");
    let text = std::fs::read_to_string("geometries/prototype.toml").unwrap();
    let bad = text.replace("friction_coefficient = 0.3", "friction_coefficient = -0.3");
    assert_ne!(bad, text, "the prototype file changed: update this test");
    let geom = dir.join("bad.toml");
    std::fs::write(&geom, bad).unwrap();
    let out = dir.join("out");
    let o = stiffact(
        &[
            "design",
            geom.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        None,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(
        err.contains("mechanics") && err.contains("friction_coefficient"),
        "{err}"
    );
    assert!(!out.exists(), "a failed run left {out:?}");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn study_over_spring_arm_width_shows_the_stroke_versus_current_trade_off() {
    let dir = scratch("study");
    let geom = coarse_prototype(&dir, "");
    let out = dir.join("study");
    let pts = stiffact_json(&[
        "study",
        geom.to_str().unwrap(),
        "--vary",
        "spring.arm_width_mm=0.5:1.5:3",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let rows: Vec<&serde_json::Value> = pts
        .as_array()
        .unwrap()
        .iter()
        .map(|p| &p["outcome"]["Ok"])
        .collect();
    assert_eq!(rows.len(), 3);
    let f = |k: &str| {
        rows.iter()
            .map(|r| r[k].as_f64().unwrap())
            .collect::<Vec<_>>()
    };
    let (f1, stroke, current) = (
        f("f1_hz"),
        f("stroke_reduction_pct"),
        f("current_120hz_ratio"),
    );
    // Wider arms: stiffer spring, higher f1, more stroke saved, more 120 Hz current.
    for k in 0..2 {
        assert!(f1[k + 1] > f1[k], "f1 {f1:?}");
        assert!(stroke[k + 1] > stroke[k], "stroke {stroke:?}");
        assert!(current[k + 1] > current[k], "current {current:?}");
    }
    assert!(
        out.join("study.csv").exists()
            && out.join("pareto.png").exists()
            && out.join("pareto.svg").exists()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn check_force_reports_the_error_against_the_papers_number() {
    let dir = scratch("check");
    let geom = coarse_prototype(&dir, "");
    let r = stiffact_json(&[
        "check-force",
        geom.to_str().unwrap(),
        "--measured",
        "validation/design/paper_text_forces.csv",
        "--mesh-scale",
        "2",
        "--json",
    ]);
    let p = &r["points"][0];
    assert_eq!(p["current_a"].as_f64(), Some(0.15));
    assert_eq!(p["measured_n"].as_f64(), Some(1.24));
    let computed = p["computed_n"].as_f64().unwrap();
    assert!(
        computed > 0.03,
        "the prototype must meet the 30 mN requirement: {computed}"
    );
    assert!((p["error_n"].as_f64().unwrap() - (computed - 1.24)).abs() < 1e-12);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn monte_carlo_tolerance_study_gives_distributions() {
    let dir = scratch("mc");
    let geom = coarse_prototype(&dir, "");
    let out = dir.join("mc");
    let d = stiffact_json(&[
        "study",
        geom.to_str().unwrap(),
        "--monte-carlo",
        "4",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let names: Vec<&str> = d
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["quantity"].as_str().unwrap())
        .collect();
    assert!(
        names.contains(&"contact_force_n") && names.contains(&"f1_hz"),
        "{names:?}"
    );
    for x in d.as_array().unwrap() {
        let (p05, p50, p95) = (
            x["p05"].as_f64().unwrap(),
            x["p50"].as_f64().unwrap(),
            x["p95"].as_f64().unwrap(),
        );
        assert!(p05 <= p50 && p50 <= p95, "{x}");
    }
    let csv = std::fs::read_to_string(out.join("monte_carlo.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    let _ = std::fs::remove_dir_all(&dir);
}
