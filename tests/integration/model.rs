//! Integration tests: every command reads the one magnetic model of a file, so the numbers
//! they print for the same quantity agree (to the design's printed precision: 4 decimals of N,
//! 3 of ms, 4 of A).

use std::path::{Path, PathBuf};

use super::util::{json_stdout as run, scratch};

fn num(v: &serde_json::Value, what: &str) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{what}: {v}"))
}

/// `geometries/<name>` with its mesh target loosened to 2e-3 (the consistency holds at any
/// tolerance; a loose one keeps the five model builds of this test short).
fn loose(name: &str, dir: &Path) -> PathBuf {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/geometries/{name}")).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("target_error = "))
        .expect("the bundled file adapts");
    let p = dir.join(name);
    std::fs::write(&p, text.replacen(line, "target_error = 2e-3", 1)).unwrap();
    p
}

/// Agreement to half a unit of `decimals` decimals (what the design prints).
fn agree(what: &str, a: f64, b: f64, decimals: i32) {
    let tol = 0.5 * 10f64.powi(-decimals);
    assert!(
        (a - b).abs() <= tol,
        "{what}: {a} vs {b} (printed to {decimals} decimals)"
    );
}

fn consistent(name: &str) {
    let dir = scratch(&format!("model-{}", name.trim_end_matches(".toml")));
    let file = loose(name, &dir);
    let f = file.to_str().unwrap();
    let out = dir.join("design");
    let design = run(&["design", f, "--json", "--out", out.to_str().unwrap()]);
    let mech = run(&["mechanics", f, "--json"]);
    let m = &design["mechanics"];
    let g0 = num(&design["operating_point"]["gap_m"], "rest gap");
    let i_c = num(&m["contact_current_a"], "contact current");
    let k = num(&m["stiffness_used_n_per_m"], "k");
    let reading: String = m["eq10_reading"]
        .as_str()
        .unwrap_or("")
        .to_lowercase()
        .chars()
        .filter(char::is_ascii_alphabetic)
        .collect();
    // contact force, magnetic force at the rest gap, pull-in, release, operating time
    let fc = num(&design["contact_force_n"], "design contact force");
    let fr = num(&design["magnetic_force_rest_n"], "design rest force");
    agree(
        "contact force: design vs mechanics",
        fc,
        num(&mech["contact_force_n"], "m"),
        4,
    );
    agree(
        "rest-gap force: design vs mechanics",
        fr,
        num(&mech["magnetic_force_rest_n"], "m"),
        4,
    );
    let key = "pull_in_current_a";
    agree(key, num(&design[key], key), num(&mech[key], key), 4);
    for key in ["release_time_s", "operating_time_s"] {
        agree(
            key,
            1e3 * num(&design[key], key),
            1e3 * num(&mech[key], key),
            3,
        );
    }
    // check-force at the contact current
    let csv = dir.join("measured.csv");
    std::fs::write(&csv, format!("current_a,force_n\n{i_c},1.0\n")).unwrap();
    let check = run(&[
        "check-force",
        f,
        "--measured",
        csv.to_str().unwrap(),
        "--json",
    ]);
    agree(
        "contact force: design vs check-force",
        fc,
        num(&check["points"][0]["computed_n"], "c"),
        4,
    );
    // calibrate's model values at the file's parameters (its first evaluation, on the model's mesh)
    let cal = run(&[
        "calibrate",
        f,
        // one target, one fitted value: the fit converges (a fit that misses exits 1)
        "--target",
        &format!("contact_force_n={fc:.4}@{i_c}A"),
        "--fit",
        "gap.nominal_um",
        "--mesh-scale",
        "1",
        "--max-iterations",
        "10",
        "--json",
    ]);
    agree(
        "contact force: design vs calibrate",
        fc,
        num(&cal["targets"][0]["initial"], "cal"),
        4,
    );
    // a direct solve at the rest gap and the contact current
    let solve = run(&[
        "solve",
        f,
        "--gap-um",
        &format!("{}", g0 * 1e6),
        "--current-a",
        &format!("{i_c}"),
        "--json",
    ]);
    let fs = num(&solve["force_n"], "solve force");
    agree("rest-gap force: design vs solve", fr, fs, 4);
    if reading == "literalrestgap" {
        agree(
            "contact force: design vs solve F(g0) - k g0",
            fc,
            fs - k * g0,
            4,
        );
    }
    // every headline carries its bound
    for key in [
        "contact_force_bound_n",
        "magnetic_force_rest_bound_n",
        "pull_in_current_bound_a",
        "release_time_bound_s",
        "operating_time_bound_s",
        "f1_bound_hz",
        "stick_margin_bound",
    ] {
        let b = num(&design[key], key);
        assert!(b.is_finite() && b >= 0.0, "{key}: {b}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_command_prints_the_models_numbers_on_the_prototype() {
    consistent("prototype.toml");
}

#[test]
fn every_command_prints_the_models_numbers_on_the_calibrated_prototype() {
    consistent("prototype-calibrated.toml");
}
