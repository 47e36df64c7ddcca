//! Integration tests of `stiffact calibrate` on targets that need no FEM solve (fast), so the
//! expected values come from closed forms: the out-of-plane stiffness of guided arms is
//! proportional to the arm width w (k_z = 4 E w t^3 / L^3, and the Timoshenko shear term of
//! out-of-plane bending depends on t / L only), so the width that gives 5000 N/m is
//! w0 * 5000 / k(w0).

use super::util::{scratch, stiffact};

fn calibrate_json(extra: &[&str]) -> serde_json::Value {
    calibrate_json_exiting(extra, 0)
}

/// The JSON a calibration prints, which must exit with `code` (1: it failed its checks).
fn calibrate_json_exiting(extra: &[&str], code: i32) -> serde_json::Value {
    let mut args = vec!["calibrate", "geometries/prototype.toml", "--json"];
    args.extend_from_slice(extra);
    let o = stiffact(&args);
    assert_eq!(
        o.status.code(),
        Some(code),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("stdout is JSON")
}

#[test]
fn calibrate_fits_the_arm_width_to_k_as_the_linear_closed_form_says_and_marks_the_file() {
    let scratch = scratch("calibrate");
    let dir = scratch.join("out");
    let out = dir.to_string_lossy().to_string();
    let c = calibrate_json(&[
        "--target",
        "spring_k_n_per_m=5000",
        "--fit",
        "spring.arm_width_mm=1.0:2.0",
        "--out",
        &out,
    ]);
    let k0 = c["targets"][0]["initial"].as_f64().unwrap();
    let w = c["params"][0]["value"].as_f64().unwrap();
    let expect = 1.5 * 5000.0 / k0;
    assert!(
        (w / expect - 1.0).abs() < 1e-4,
        "w = {w}, closed form {expect}"
    );
    assert!((c["targets"][0]["fitted"].as_f64().unwrap() / 5000.0 - 1.0).abs() < 1e-4);
    assert_eq!(c["params"][0]["at_bound"], false);
    assert!(c["params"][0]["std_error"].as_f64().unwrap() > 0.0);
    // The written file carries the fitted value, marked, and reads back to the same k.
    let text = std::fs::read_to_string(dir.join("calibrated.toml")).unwrap();
    assert!(text.contains("# CALIBRATED: spring.arm_width_mm"), "{text}");
    let t: toml::Table = text.parse().unwrap();
    let w_file = t["spring"]["arm_width_mm"].as_float().unwrap();
    assert!((w_file / w - 1.0).abs() < 1e-5);
}

#[test]
fn calibrate_flags_a_bound_and_warns_when_targets_cannot_identify_the_parameters() {
    // 5000 N/m needs w = 1.42 mm: with w >= 1.45 the fit ends on the bound and says so; it
    // misses its target by ~200 sigma, so it is not converged and exits 1.
    let c = calibrate_json_exiting(
        &[
            "--target",
            "spring_k_n_per_m=5000",
            "--fit",
            "spring.arm_width_mm=1.45:2.0",
        ],
        1,
    );
    assert_eq!(c["params"][0]["at_bound"], true);
    assert_eq!(c["params"][0]["value"].as_f64(), Some(1.45));
    assert_eq!(c["converged"], false);
    assert!(c["worst_miss_sigma"].as_f64().unwrap() > 100.0, "{c}");
    // Two parameters, one target: not identifiable; a parameter no target depends on.
    let c = calibrate_json(&[
        "--target",
        "spring_k_n_per_m=5000",
        "--fit",
        "spring.arm_width_mm=1.0:2.0",
        "--fit",
        "spring.thickness_mm=0.08:0.12",
    ]);
    let w: Vec<String> = c["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert!(w.iter().any(|s| s.contains("only 1 targets")), "{w:?}");
    assert!(c["correlation"].is_null());
    let c = calibrate_json(&[
        "--target",
        "spring_k_n_per_m=5000",
        "--target",
        "spring_k_n_per_m=5000+-10",
        "--fit",
        "spring.arm_width_mm=1.0:2.0",
        "--fit",
        "carriage.own_damping_ratio=0.1:0.9",
    ]);
    let w = c["warnings"].to_string();
    assert!(w.contains("no target depends on it"), "{w}");
}

#[test]
fn calibrate_rejects_bad_targets_and_paths_with_exit_2() {
    for args in [
        vec!["--target", "f1=930", "--fit", "spring.arm_width_mm=1:2"],
        vec![
            "--target",
            "f1_hz=930@0.1A",
            "--fit",
            "spring.arm_width_mm=1:2",
        ],
        vec!["--target", "f1_hz=930", "--fit", "spring.arm_widht_mm=1:2"],
        vec!["--target", "f1_hz=930", "--fit", "spring.arm_width_mm=2:1"],
    ] {
        let mut a = vec!["calibrate", "geometries/prototype.toml"];
        a.extend(args.iter());
        let o = stiffact(&a);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{a:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(!String::from_utf8_lossy(&o.stderr).is_empty());
    }
}

#[test]
fn a_material_given_only_like_keeps_its_law_and_takes_the_overridden_resistivity() {
    // The calibration parameter of the steel's resistivity: `[materials.X] like = ...` with
    // only `resistivity_ohm_m` keeps the library material's B-H law.
    let base = std::fs::read_to_string("geometries/prototype.toml").unwrap();
    let text = format!(
        "{}\n[materials.s15c_fit]\nlike = \"S15C\"\nresistivity_ohm_m = 1.5e-7\n",
        base
    );
    let g = stiffact::geometry::Geometry::from_str(&text, "x.toml").unwrap();
    let m = g.materials.get("s15c_fit").unwrap();
    let lib = g.materials.get("S15C").unwrap();
    assert_eq!(m.resistivity, 1.5e-7);
    assert_eq!(format!("{:?}", m.magnetic), format!("{:?}", lib.magnetic));
}

#[test]
fn the_transient_operating_time_target_is_longer_than_the_static_one() {
    // `operating_time_transient_s` is computed through the eddy-current transient: eddy
    // currents in the solid steel can only delay the contact (Lenz), so it exceeds the
    // static-map `operating_time_s` of the same file (both at mesh scale 6).
    let t = |name: &str| stiffact::design::calibrate::Target::parse(&format!("{name}=0.9e-3"));
    let targets = vec![
        t("operating_time_s").unwrap(),
        t("operating_time_transient_s").unwrap(),
    ];
    let raw: toml::Table = super::bundled::hand_tuned_text("prototype.toml")
        .parse()
        .unwrap();
    let v =
        stiffact::design::calibrate::model_values(&raw, "prototype.toml", &targets, 6.0).unwrap();
    eprintln!("static {:e} s, transient {:e} s", v[0], v[1]);
    assert!(v[1] > v[0] && v[1] < 1.3 * v[0], "{v:?}");
}

#[test]
fn a_fit_whose_range_cannot_reach_its_target_fails_naming_the_missed_target() {
    // The file's arm width lies below the range 1.6-2 mm: the fit starts inside it (with a
    // note) and cannot reach f1 = 930 Hz there (stiffer arms raise f1): a computation that
    // failed its own check, exit 1, never a "converged" success.
    let o = stiffact(&[
        "calibrate",
        "geometries/prototype.toml",
        "--target",
        "f1_hz=930",
        "--fit",
        "spring.arm_width_mm=1.6:2",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("f1_hz") && err.contains("missed"), "{err}");
}
