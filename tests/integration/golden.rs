//! The coarse prototype design against its stored golden summary
//! (`tests/reference/coarse_prototype_design.toml`: headline numbers with their tolerances; the
//! file says how it is made and regenerated). A drift of 1 % in f1 or the contact force fails.

use super::bundled::coarse_prototype;
use super::util::{scratch, success};
use std::path::PathBuf;

fn golden_path() -> PathBuf {
    super::util::root().join("tests/reference/coarse_prototype_design.toml")
}

/// The value at a dotted path of report.json (`transient.operating_time_s`).
fn at<'a>(report: &'a serde_json::Value, path: &str) -> Option<&'a serde_json::Value> {
    path.split('.').try_fold(report, |v, key| v.get(key))
}

/// The quantities of the golden file that `report` misses: one line each, naming the path,
/// the stored and the computed value and the relative difference against the tolerance.
fn misses(golden: &toml::Table, report: &serde_json::Value) -> Vec<String> {
    let quantities = golden["quantity"]
        .as_table()
        .expect("[quantity.NAME] tables");
    let mut out = Vec::new();
    for (path, q) in quantities {
        let stored = q["value"]
            .as_float()
            .or_else(|| q["value"].as_integer().map(|i| i as f64))
            .unwrap_or_else(|| panic!("{path}: value is not a number"));
        let tol = q["rel_tol"]
            .as_float()
            .or_else(|| q["rel_tol"].as_integer().map(|i| i as f64))
            .unwrap_or_else(|| panic!("{path}: rel_tol is not a number"));
        let Some(computed) = at(report, path).and_then(serde_json::Value::as_f64) else {
            out.push(format!("{path}: not a number in report.json"));
            continue;
        };
        let rel = (computed - stored).abs() / stored.abs();
        // NaN (a stored 0 or a NaN computed) is a miss too.
        if rel.is_nan() || rel > tol {
            out.push(format!(
                "{path}: stored {stored:e}, computed {computed:e}, relative difference \
                 {rel:.3e} > {tol:e}"
            ));
        }
    }
    out
}

fn golden() -> toml::Table {
    std::fs::read_to_string(golden_path())
        .expect("tests/reference/coarse_prototype_design.toml")
        .parse()
        .expect("the golden file is TOML")
}

/// Writes the computed values into the golden file, keeping its comments and tolerances.
fn bless(report: &serde_json::Value) {
    let path = golden_path();
    let mut doc: toml_edit::DocumentMut = std::fs::read_to_string(&path).unwrap().parse().unwrap();
    doc["input_sha256"] = toml_edit::value(report["provenance"]["input_sha256"].as_str().unwrap());
    let names: Vec<String> = doc["quantity"]
        .as_table()
        .unwrap()
        .iter()
        .map(|(k, _)| k.to_string())
        .collect();
    for name in names {
        let v = at(report, &name).unwrap_or_else(|| panic!("{name} not in report.json"));
        let item = match v.as_i64() {
            Some(i) => toml_edit::value(i),
            None => toml_edit::value(v.as_f64().unwrap()),
        };
        doc["quantity"][&name]["value"] = item;
    }
    std::fs::write(&path, doc.to_string()).unwrap();
    eprintln!("golden summary rewritten: {}", path.display());
}

#[test]
fn coarse_prototype_design_matches_its_golden_summary() {
    let dir = scratch("golden");
    let geom = coarse_prototype(&dir, "");
    let out = dir.join("out");
    success(&[
        "design",
        geom.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    if std::env::var_os("STIFFACT_BLESS").is_some() {
        bless(&report);
    }
    let golden = golden();
    let missed = misses(&golden, &report);
    let stored_sha = golden["input_sha256"].as_str().unwrap_or("");
    let sha = report["provenance"]["input_sha256"].as_str().unwrap_or("");
    let input = if stored_sha == sha {
        "the same input file as stored".to_string()
    } else {
        format!("the input changed: SHA-256 {sha}, stored {stored_sha}")
    };
    assert!(
        missed.is_empty(),
        "the coarse prototype design moved ({input}):\n{}\nIf the change is intended, \
         regenerate with STIFFACT_BLESS=1 cargo test --test integration golden and say why in \
         the commit message (tests/reference/coarse_prototype_design.toml).",
        missed.join("\n")
    );
}

#[test]
fn a_one_percent_drift_in_f1_or_the_contact_force_fails_the_golden_check() {
    let golden = golden();
    let q = golden["quantity"].as_table().unwrap();
    // A report that is the golden file itself passes.
    let mut report = serde_json::json!({});
    for (path, entry) in q {
        let keys: Vec<&str> = path.split('.').collect();
        let mut v = &mut report;
        for k in &keys[..keys.len() - 1] {
            v = v
                .as_object_mut()
                .unwrap()
                .entry(k.to_string())
                .or_insert(serde_json::json!({}));
        }
        v[keys[keys.len() - 1]] = serde_json::to_value(&entry["value"]).unwrap();
    }
    assert!(misses(&golden, &report).is_empty(), "{report}");
    for key in ["f1_hz", "contact_force_n"] {
        let tol = q[key]["rel_tol"].as_float().unwrap();
        assert!(tol < 0.01, "{key}: rel_tol {tol} lets a 1 % drift pass");
        for factor in [1.01, 0.99] {
            let mut drifted = report.clone();
            drifted[key] = serde_json::json!(q[key]["value"].as_float().unwrap() * factor);
            let m = misses(&golden, &drifted);
            assert!(
                m.len() == 1 && m[0].starts_with(key),
                "{key} x {factor}: {m:?}"
            );
        }
    }
}
