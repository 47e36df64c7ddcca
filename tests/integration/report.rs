//! What a user of FEMM, GetDP or pandas reads in stiffact's outputs: the file's spellings (no
//! Rust names), units on every column by one rule, K(z) in (H/m)^2 and undefined at zero
//! current, numbers with four significant digits, verdicts a script can act on, and a
//! check-force curve that reads Eq. 10 one way and never shows a negative contact force.
//!
//! One design run of the coarse prototype (with `--check`) is shared by the tests that only
//! read its outputs.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn stiffact(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_stiffact"))
        .args(args)
        .output()
        .expect("the stiffact binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "stiffact-report-test-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The bundled prototype on a coarse linear mesh with `extra` appended.
fn coarse_prototype(dir: &Path, extra: &str) -> PathBuf {
    let text = super::bundled::hand_tuned_text("prototype.toml");
    let p = dir.join("prototype-coarse.toml");
    std::fs::write(
        &p,
        format!("{text}\n[design]\nmesh_scale = 2.5\nelement_order = \"linear\"\n{extra}"),
    )
    .unwrap();
    p
}

/// A finished design run: its output directory, stdout, stderr and exit code.
pub struct Run {
    /// The `--out` directory.
    pub out: PathBuf,
    /// What it printed.
    pub stdout: String,
    /// Its error output.
    pub stderr: String,
    /// Its exit code.
    pub code: Option<i32>,
}

fn design_run(name: &str, extra: &str, flags: &[&str]) -> Run {
    let dir = scratch(name);
    let geom = coarse_prototype(&dir, extra);
    let out = dir.join("out");
    let mut args = vec![
        "design",
        geom.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(flags);
    let o = stiffact(&args);
    Run {
        out,
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        code: o.status.code(),
    }
}

/// The shared run: the coarse prototype, `design --check` (every default requirement passes).
pub fn shared_design() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| {
        // a slanted line through the gap for the B_n / B_t columns
        let line = "[[report.lines]]\nname = \"slant\"\nfrom_mm = [2.0, 3.0]\nto_mm = [3.0, 3.4]\n";
        let r = design_run("shared", line, &["--check"]);
        assert_eq!(r.code, Some(0), "stdout {}\nstderr {}", r.stdout, r.stderr);
        r
    })
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Every string value of a JSON document with its path, and every array whose elements are
/// arrays holding both text and numbers (a tuple).
fn strings_and_tuples(
    v: &serde_json::Value,
    path: &str,
    s: &mut Vec<(String, String)>,
    t: &mut Vec<String>,
) {
    use serde_json::Value as V;
    match v {
        V::String(x) => s.push((path.to_string(), x.clone())),
        V::Array(a) => {
            if a.iter().any(|e| {
                e.as_array().is_some_and(|x| {
                    x.iter().any(|y| y.is_string()) && x.iter().any(|y| y.is_number())
                })
            }) {
                t.push(path.to_string());
            }
            for (i, e) in a.iter().enumerate() {
                strings_and_tuples(e, &format!("{path}[{i}]"), s, t);
            }
        }
        V::Object(m) => {
            for (k, e) in m {
                strings_and_tuples(e, &format!("{path}.{k}"), s, t);
            }
        }
        _ => {}
    }
}

/// A Rust variant name: one or more capitalised words run together, no space or punctuation
/// (`Quadratic`, `LiteralRestGap`, `FromGeometry`, `Bdf2`).
fn is_variant_name(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_uppercase())
        && s.len() > 2
        && s.chars().all(|c| c.is_ascii_alphanumeric())
        && s.chars().skip(1).any(|c| c.is_ascii_lowercase())
}

#[test]
fn report_json_spells_settings_as_the_file_does_and_has_no_rust_names_or_tuples() {
    let run = shared_design();
    let r = json(&run.out.join("report.json"));
    assert_eq!(r["format_version"], 2);
    let (mut strings, mut tuples) = (Vec::new(), Vec::new());
    strings_and_tuples(&r, "", &mut strings, &mut tuples);
    let rust: Vec<_> = strings.iter().filter(|(_, s)| is_variant_name(s)).collect();
    assert!(
        rust.is_empty(),
        "Rust variant names in report.json: {rust:?}"
    );
    assert!(tuples.is_empty(), "tuples in report.json: {tuples:?}");
    assert_eq!(r["config"]["order"], "linear");
    assert_eq!(r["mechanics"]["eq10_reading"], "literal-rest-gap");
    assert_eq!(r["mechanics"]["chain"]["tip_condition"], "guided");
    assert_eq!(r["fem_settings"]["outer"], "file");
    assert_eq!(
        r["transient"]["with_eddy"]["result"]["scheme"], "bdf2",
        "the transient's scheme as --scheme spells it"
    );
    let c = &r["transient"]["conducting_regions"][0];
    assert!(
        c["region"].is_string() && c["conductivity_s_per_m"].is_number(),
        "{c}"
    );
    for line in run.stdout.lines() {
        assert!(
            !line
                .split(|c: char| !c.is_ascii_alphanumeric())
                .any(is_variant_name_in_text),
            "a Rust name in the summary: {line}"
        );
    }
}

/// In running text only names that are not English words count: two capitals inside a word
/// (`LiteralRestGap`, `FromGeometry`) or a capitalised setting name.
fn is_variant_name_in_text(w: &str) -> bool {
    is_variant_name(w) && w.chars().skip(1).any(|c| c.is_ascii_uppercase())
        || [
            "Quadratic",
            "Linear",
            "Guided",
            "Pinned",
            "Restrained",
            "Bdf2",
        ]
        .contains(&w)
}

#[test]
fn k_is_in_henry_squared_per_metre_squared_and_undefined_at_zero_current() {
    let run = shared_design();
    let r = json(&run.out.join("report.json"));
    let text = std::fs::read_to_string(run.out.join("magnetics_sweep.csv")).unwrap();
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let h: Vec<String> = rd.headers().unwrap().iter().map(str::to_string).collect();
    assert!(!h.contains(&"k_permeance_m".to_string()), "{h:?}");
    let col = |n: &str| {
        h.iter()
            .position(|c| c == n)
            .unwrap_or_else(|| panic!("{n}: {h:?}"))
    };
    let (ic, ik, id, iforce) = (
        col("current_a"),
        col("k_permeance_h2_per_m2"),
        col("force_disagreement_ratio"),
        col("force_n"),
    );
    let mut zero = 0;
    for rec in rd.records() {
        let rec = rec.unwrap();
        let i: f64 = rec[ic].parse().unwrap();
        if i == 0.0 {
            zero += 1;
            assert!(rec[ik].is_empty() && rec[id].is_empty(), "{rec:?}");
        } else {
            let k: f64 = rec[ik].parse().unwrap();
            let f: f64 = rec[iforce].parse().unwrap();
            let ni = 252.0 * i;
            let expect = 2.0 * stiffact::materials::MU0 * f / (ni * ni);
            assert!(
                (k - expect).abs() <= 1e-12 * expect.abs(),
                "{k} vs {expect}"
            );
        }
    }
    assert!(zero > 0, "the sweep has a zero-current row");
    for p in r["magnetics"]["points"].as_array().unwrap() {
        if p["current_a"] == 0.0 {
            assert!(
                p["k_permeance"].is_null() && p["force_disagreement"].is_null(),
                "{p}"
            );
        }
    }
    let readme = std::fs::read_to_string(run.out.join("README.txt")).unwrap();
    assert!(
        readme.lines().any(
            |l| l.trim_start().starts_with("k_permeance_h2_per_m2 ") && l.contains("[(H/m)^2]")
        ),
        "README unit of K"
    );
    let svg = std::fs::read_to_string(run.out.join("plots/magnetics_k_vs_gap.svg")).unwrap();
    assert!(svg.contains("(H/m)^2"), "the K axis names its unit");
    assert!(!svg.contains("I = 0 A"), "K is not plotted at zero current");
    assert!(svg.contains("I = "), "K is plotted at the other currents");
}

/// The unit suffixes of the column rule (`src/report/data.rs`).
pub(super) const UNITS: &[&str] = &[
    "_um", "_m", "_mm", "_nm", "_n", "_a", "_hz", "_db", "_deg", "_s", "_t", "_wb", "_h", "_j",
    "_pct", "_v", "_w", "_ratio", "_per_m", "_per_hz", "_per_m2", "_per_s", "_per_rad", "_mm3",
];
/// Columns that hold text, true/false or a count, or carry their unit in another column.
pub(super) const NOT_NUMBERS: &[&str] = &[
    "curve",
    "loop",
    "region",
    "name",
    "bound",
    "unit",
    "pass",
    "source",
    "basis",
    "stage",
    "eddy",
    "closed_loop_stable",
    "newton_iterations",
    "value",
    "limit",
    // a sensitivity table: text, and values whose unit is in the *_unit column beside them
    "quantity",
    "quantity_unit",
    "quantity_value",
    "parameter",
    "parameter_unit",
    "parameter_value",
    "derivative",
    // a Pareto front: the point's index, role, status, counts and message
    "point",
    "role",
    "status",
    "evaluations",
    "start_from",
    "dominated_by",
    "message",
];

#[test]
fn every_csv_column_carries_its_unit_or_ratio_by_one_rule_and_gaps_have_no_round_off() {
    let run = shared_design();
    let mut files = Vec::new();
    let mut stack = vec![run.out.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "csv") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 10, "{files:?}");
    for f in &files {
        let mut rd = csv::Reader::from_path(f).unwrap();
        let h: Vec<String> = rd.headers().unwrap().iter().map(str::to_string).collect();
        for c in &h {
            assert!(
                NOT_NUMBERS.contains(&c.as_str()) || UNITS.iter().any(|u| c.ends_with(u)),
                "{}: column {c} has no unit suffix and no _ratio",
                f.display()
            );
        }
        // the sweep's gaps are the gaps asked for (a transient's gap is a computed state)
        let sweep = f.ends_with("magnetics_sweep.csv");
        if let Some(g) = h.iter().position(|c| c == "gap_um").filter(|_| sweep) {
            for rec in rd.records() {
                let cell = rec.unwrap()[g].to_string();
                // at most 12 significant digits: 12.400000000000004 (17) is binary round-off
                let digits: String = cell.chars().filter(char::is_ascii_digit).collect();
                assert!(
                    digits.trim_start_matches('0').trim_end_matches('0').len() <= 12,
                    "{}: gap {cell} carries round-off",
                    f.display()
                );
            }
        }
    }
    let timings = std::fs::read_to_string(run.out.join("timings.csv")).unwrap();
    assert!(timings.starts_with("stage,wall_time_s\n"), "{timings}");
    let readme = std::fs::read_to_string(run.out.join("README.txt")).unwrap();
    assert!(
        readme.contains("at gap 12.4 um"),
        "gap names without round-off"
    );
    assert!(!readme.contains("12.40000"), "gap names without round-off");
}

#[test]
fn the_summary_prints_four_significant_digits_and_names_each_verdicts_basis() {
    let run = shared_design();
    let s = &run.stdout;
    // no decimal number with more than four significant digits, no "-0.0"
    let long = s
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter(|w| w.contains('.') && w.parse::<f64>().is_ok())
        .find(|w| {
            let digits: String = w.chars().filter(char::is_ascii_digit).collect();
            digits.trim_start_matches('0').len() > 4
        });
    assert!(long.is_none(), "{long:?} in {s}");
    assert!(!s.contains("-0.0 ") && !s.contains("-0 "), "{s}");
    let f1 = s
        .lines()
        .find(|l| l.trim_start().starts_with("new first resonance f1"))
        .unwrap();
    let value = f1.split_whitespace().nth(4).unwrap();
    assert!(value.parse::<f64>().is_ok() && !value.contains('.'), "{f1}");
    for basis in ["paper", "physical", "convention"] {
        assert!(s.contains(basis), "{s}");
    }
    // the 120 Hz ratio is reported beside the paper's 60x, not judged without a file limit
    assert!(s.contains("60x"), "{s}");
    let r = json(&run.out.join("report.json"));
    let names: Vec<&str> = r["requirements"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| q["name"].as_str().unwrap())
        .collect();
    assert!(!names.contains(&"120 Hz current ratio"), "{names:?}");
    for n in [
        "contact force",
        "total height",
        "outer diameter",
        "stick margin",
    ] {
        assert!(names.contains(&n), "{n}: {names:?}");
    }
    // the requirement names are left-aligned: every verdict line starts at the same column
    let starts: Vec<usize> = s
        .lines()
        .filter(|l| l.contains(" pass ") || l.contains(" FAIL "))
        .map(|l| l.len() - l.trim_start().len())
        .collect();
    assert!(
        starts.len() >= 8 && starts.iter().all(|&x| x == starts[0]),
        "{s}"
    );
}

#[test]
fn design_check_exits_4_naming_the_failed_requirement_and_the_values_that_move_it() {
    let run = design_run(
        "check",
        "[requirements]\ncontact_force_min_n = 100\ncurrent_120hz_ratio_max = 60\n",
        &["--check"],
    );
    assert_eq!(
        run.code,
        Some(4),
        "stdout {}\nstderr {}",
        run.stdout,
        run.stderr
    );
    assert!(
        run.stderr.contains("contact force") && run.stderr.contains("design --check"),
        "{}",
        run.stderr
    );
    assert!(
        run.stdout.contains("FAIL contact force") && run.stdout.contains("gap.nominal_um"),
        "{}",
        run.stdout
    );
    // the report is written whole before the verdict
    let r = json(&run.out.join("report.json"));
    let ratio = r["requirements"]
        .as_array()
        .unwrap()
        .iter()
        .find(|q| q["name"] == "120 Hz current ratio")
        .expect("judged once the file sets a limit");
    assert_eq!(ratio["basis"], "file");
    assert!(run.out.join("report.html").exists());
}

#[test]
fn check_force_reads_eq10_one_way_and_never_reports_a_negative_contact_force() {
    let dir = scratch("check-force");
    let geom = coarse_prototype(&dir, "");
    let measured = dir.join("m.csv");
    std::fs::write(
        &measured,
        "current_a,force_n\n0,0\n0.0125,0\n0.05,0.2\n0.15,1.24\n",
    )
    .unwrap();
    let args = [
        "check-force",
        geom.to_str().unwrap(),
        "--measured",
        measured.to_str().unwrap(),
        "--mesh-scale",
        "2",
    ];
    let o = stiffact(&[&args[..], &["--json"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["eq10_reading"], "literal-rest-gap");
    let points = r["points"].as_array().unwrap();
    let mut last = f64::NEG_INFINITY;
    for p in points {
        let c = p["computed_n"].as_f64().unwrap();
        let e = p["eq10_balance_n"].as_f64().unwrap();
        assert!(c >= 0.0, "a negative contact force: {p}");
        assert_eq!(p["contact"].as_bool().unwrap(), e > 0.0, "{p}");
        // one reading: the magnetic term only adds as the current grows
        assert!(e >= last, "Eq. 10 falls with the current: {e} after {last}");
        last = e;
    }
    assert_eq!(points[0]["contact"], false);
    assert!(points[3]["contact"].as_bool().unwrap());
    assert!(r["curve_force_n"]
        .as_array()
        .unwrap()
        .iter()
        .all(|f| f.as_f64().unwrap() >= 0.0));
    let o = stiffact(&args);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("no contact") && text.contains("literal-rest-gap"),
        "{text}"
    );
    // the sample measured file of geometries/ reads as a measured file
    let sample = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/paper-fig13-points.csv"),
    )
    .unwrap();
    let m = stiffact::design::measured::parse_measured(&sample, "paper-fig13-points.csv").unwrap();
    assert_eq!((m[0].current_a, m[0].force_n), (0.15, 1.24));
    assert!(sample.contains("MODEL") && sample.contains("not a load-cell"));
}

#[test]
fn compare_lists_inputs_first_hides_round_off_and_shows_full_values_by_named_paths() {
    let run = shared_design();
    let a_path = run.out.join("report.json");
    let mut b = json(&a_path);
    assert!(
        b["inputs"]["gap"]["nominal_um"].is_number(),
        "report.json records the inputs"
    );
    b["inputs"]["gap"]["nominal_um"] = serde_json::json!(50.0);
    let f1 = b["f1_hz"].as_f64().unwrap();
    b["f1_hz"] = serde_json::json!(f1 * 1.01);
    // round-off on a matrix entry: 1e-17 against entries of order 1e3
    let m01 = b["mechanics"]["spring"]["matrix"][0][1].as_f64().unwrap();
    b["mechanics"]["spring"]["matrix"][0][1] = serde_json::json!(m01 + 1e-12);
    let dir = scratch("compare");
    let b_path = dir.join("b.json");
    std::fs::write(&b_path, serde_json::to_string_pretty(&b).unwrap()).unwrap();
    let (a, bp) = (a_path.to_str().unwrap(), b_path.to_str().unwrap());
    let o = stiffact(&["compare", a, bp]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = String::from_utf8_lossy(&o.stdout);
    let (i, h) = (
        t.find("inputs (geometry-file values that differ)")
            .expect("inputs section"),
        t.find("headline numbers").expect("headline section"),
    );
    assert!(i < h, "{t}");
    assert!(t.contains("inputs.gap.nominal_um"), "{t}");
    // the full value, not cut to 11 characters
    assert!(t.contains(&stiffact::report::data::num(f1 * 1.01)), "{t}");
    assert!(
        !t.contains("mechanics.spring.matrix"),
        "round-off listed: {t}"
    );
    assert!(!t.contains("]["), "an index pair instead of a name: {t}");
    let o = stiffact(&["compare", a, bp, "--rtol", "0"]);
    let strict = String::from_utf8_lossy(&o.stdout);
    assert!(
        strict.contains("mechanics.spring.matrix[u_x][u_y]"),
        "named matrix entries: {strict}"
    );
    let o = stiffact(&["compare", a, a]);
    assert!(String::from_utf8_lossy(&o.stdout).contains(", 0 differ"));
    let o = stiffact(&["compare", a, bp, "--rtol", "-1"]);
    assert_eq!(o.status.code(), Some(2));
}

/// Reads files with meshio (PyPI, `pip install meshio`; `.ci/run` installs it) and prints, per
/// file, its cell types, array names, point count and the arrays' extreme values as JSON;
/// a `.pvd` is parsed as XML and each of its data sets read. None (with a message) where
/// python3 or meshio is missing.
fn meshio_summary(files: &[PathBuf]) -> Option<serde_json::Value> {
    const SCRIPT: &str = r#"
import json, sys, os
import xml.etree.ElementTree as ET
import meshio, numpy as np
def summary(m):
    arr = lambda d: {k: [float(np.min(v)), float(np.max(v)), int(np.size(v))] for k, v in d.items()}
    return {"cells": [c.type for c in m.cells], "points": int(len(m.points)),
            "point_data": arr(m.point_data),
            "cell_data": {k: [float(min(np.min(x) for x in v)), float(max(np.max(x) for x in v))] for k, v in m.cell_data.items()},
            "field_data": {k: np.asarray(v).ravel().tolist() for k, v in m.field_data.items()},
            "a_first": [float(x) for x in np.asarray(m.point_data.get("A_phi", m.point_data.get("A_phi (Wb/m)", [0]))).ravel()[:5]]}
out = {}
for f in sys.argv[1:]:
    if f.endswith(".pvd"):
        sets = ET.parse(f).getroot().find("Collection").findall("DataSet")
        base = os.path.dirname(f)
        out[f] = {"times": [float(d.get("timestep")) for d in sets],
                  "sets": [summary(meshio.read(os.path.join(base, d.get("file")))) for d in sets]}
    else:
        out[f] = summary(meshio.read(f))
print(json.dumps(out))
"#;
    let probe = Command::new("python3")
        .args(["-c", "import meshio"])
        .output();
    if !probe.is_ok_and(|o| o.status.success()) {
        println!(
            "SKIPPED the meshio read-back: python3 with meshio not found (pip install meshio; \
             .ci/run installs it)"
        );
        return None;
    }
    let mut args = vec!["-c".to_string(), SCRIPT.to_string()];
    args.extend(files.iter().map(|f| f.to_string_lossy().into_owned()));
    let o = Command::new("python3").args(&args).output().unwrap();
    assert!(
        o.status.success(),
        "meshio could not read the exports: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    Some(serde_json::from_slice(&o.stdout).expect("the script prints JSON"))
}

#[test]
fn field_exports_read_back_with_meshio_and_the_snapshots_form_one_time_series() {
    let run = shared_design();
    let r = json(&run.out.join("report.json"));
    let vtu = run.out.join("field.vtu");
    let msh = run.out.join("field.msh");
    let eddy = run.out.join("transient_eddy_current.vtu");
    // the snapshots of a transient run, one time series
    let dir = scratch("snapshots");
    let geom = coarse_prototype(&dir, "");
    let tout = dir.join("t");
    let o = stiffact(&[
        "transient",
        geom.to_str().unwrap(),
        "--voltage-v",
        "5",
        "--t-end-ms",
        "0.4",
        "--snapshots-ms",
        "0.3,0.1",
        "--out",
        tout.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pvd = tout.join("snapshots/snapshots.pvd");
    let text = std::fs::read_to_string(&pvd).unwrap();
    assert!(text.contains("type=\"Collection\"") && text.matches("<DataSet").count() == 2);
    let Some(m) = meshio_summary(&[vtu.clone(), msh.clone(), eddy.clone(), pvd.clone()]) else {
        return;
    };
    let key = |p: &PathBuf| p.to_string_lossy().into_owned();
    let v = &m[key(&vtu)];
    let order_cells = if r["config"]["order"] == "linear" {
        "triangle"
    } else {
        "triangle6"
    };
    assert!(
        v["cells"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c == order_cells),
        "{v}"
    );
    assert_eq!(
        v["points"], r["operating_point"]["nodes"],
        "every node of the solve"
    );
    for a in ["A_phi", "B_r", "B_z", "|B|", "flux"] {
        assert!(v["point_data"].get(a).is_some(), "{a}: {v}");
    }
    assert!(v["cell_data"].get("region").is_some(), "{v}");
    assert!(v["field_data"].get("region:yoke").is_some(), "{v}");
    // nodal |B| (means of the cells' own B) lies below the peak over the quadrature points
    let bmax = v["point_data"]["|B|"][1].as_f64().unwrap();
    let peak = r["operating_point"]["b_max_t"].as_f64().unwrap();
    assert!(
        bmax > 0.3 * peak && bmax <= peak * 1.0001,
        "{bmax} vs {peak}"
    );
    let g = &m[key(&msh)];
    assert_eq!(g["points"], v["points"]);
    assert_eq!(
        g["a_first"], v["a_first"],
        "the same A_phi at the same nodes"
    );
    assert!(g["cell_data"].get("|B| peak (T)").is_some(), "{g}");
    let e = &m[key(&eddy)];
    assert!(e["cell_data"].get("j_phi_a_per_m2").is_some(), "{e}");
    let p = &m[key(&pvd)];
    let times: Vec<f64> = p["times"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect();
    assert_eq!(times.len(), 2);
    assert!(times[0] < times[1], "in time order: {times:?}");
    assert!(
        (times[0] - 1e-4).abs() < 2e-5 && (times[1] - 3e-4).abs() < 2e-5,
        "{times:?}"
    );
    assert!(p["sets"][1]["cell_data"].get("j_phi_a_per_m2").is_some());
}

#[test]
fn probe_gives_b_h_mu_at_points_and_block_integrals_that_add_up_to_the_solve() {
    let dir = scratch("probe");
    let geom = coarse_prototype(&dir, "");
    let g = geom.to_str().unwrap();
    let base = [
        "probe",
        g,
        "--gap-um",
        "62.4",
        "--current-a",
        "0.15",
        "--order",
        "linear",
        "--mesh-scale",
        "2.5",
    ];
    let out = dir.join("p");
    let o = stiffact(
        &[
            &base[..],
            &[
                "--at",
                "2.0,2.0",
                "--at",
                "2.0,3.23",
                "--integrals",
                "--json",
                "--out",
                out.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let bobbin = &r["points"][0];
    assert_eq!(bobbin["region"], "bobbin");
    let (b, h, mu_r) = (
        bobbin["b_abs_t"].as_f64().unwrap(),
        bobbin["h_abs_a_per_m"].as_f64().unwrap(),
        bobbin["mu_r_ratio"].as_f64().unwrap(),
    );
    assert!(mu_r > 50.0, "steel: {bobbin}");
    let mu0 = stiffact::materials::MU0;
    assert!(
        (b / h - mu_r * mu0).abs() < 1e-9 * b / h,
        "H = B / mu: {bobbin}"
    );
    assert_eq!(r["points"][1]["region"], "air", "mid-gap point");
    assert!((r["points"][1]["mu_r_ratio"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    let ints = r["integrals"].as_array().unwrap();
    let energy: f64 = ints.iter().map(|x| x["energy_j"].as_f64().unwrap()).sum();
    let solve = r["energy_j"].as_f64().unwrap();
    assert!(
        (energy - solve).abs() < 1e-9 * solve,
        "regions {energy} vs solve {solve}"
    );
    let plate = ints.iter().find(|x| x["region"] == "plate").unwrap();
    let fz = plate["force_z_n"].as_f64().unwrap();
    let mst = r["force_stress_tensor_n"].as_f64().unwrap();
    assert!(
        (fz + mst).abs() < 1e-9 * mst.abs(),
        "the plate's stress-tensor force {fz} (+z) is the solve's {mst} (attraction)"
    );
    for f in ["probe.json", "points.csv", "integrals.csv", "README.txt"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let o = stiffact(&[&base[..], &["--at", "100,0"]].concat());
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("outside the mesh"));
}

#[test]
fn lines_carry_normal_and_tangential_b_and_the_report_plots_the_b_h_curves() {
    let run = shared_design();
    let f = run.out.join("b_line_slant_rest_gap.csv");
    let mut rd = csv::Reader::from_path(&f).unwrap();
    let h: Vec<String> = rd.headers().unwrap().iter().map(str::to_string).collect();
    let col = |n: &str| {
        h.iter()
            .position(|c| c == n)
            .unwrap_or_else(|| panic!("{n}: {h:?}"))
    };
    let (ir, iz, it, inn) = (col("b_r_t"), col("b_z_t"), col("b_t_t"), col("b_n_t"));
    let t = [1.0 / 0.4f64.hypot(1.0), 0.4 / 0.4f64.hypot(1.0)];
    let mut n = 0;
    for rec in rd.records() {
        let rec = rec.unwrap();
        let v = |i: usize| rec[i].parse::<f64>().unwrap();
        let (br, bz, bt, bn) = (v(ir), v(iz), v(it), v(inn));
        assert!((bt - (br * t[0] + bz * t[1])).abs() < 1e-12 + 1e-9 * bt.abs());
        assert!((bn - (-br * t[1] + bz * t[0])).abs() < 1e-12 + 1e-9 * bn.abs());
        n += 1;
    }
    assert!(n > 10);
    let svg = std::fs::read_to_string(run.out.join("plots/magnetics_bh_curves.svg")).unwrap();
    for needle in [
        "S15C (B-H)",
        "yoke at the rest gap",
        "plate at the contact gap",
        "H (A/m)",
    ] {
        assert!(svg.contains(needle), "{needle} not in the B-H plot");
    }
    let html = std::fs::read_to_string(run.out.join("report.html")).unwrap();
    assert!(html.contains("B-H curves of the nonlinear materials"));
}

#[test]
fn report_json_is_documented_key_by_key() {
    let run = shared_design();
    let r = json(&run.out.join("report.json"));
    let mut keys = std::collections::BTreeSet::new();
    for (k, v) in r.as_object().unwrap() {
        keys.insert(k.clone());
        if k == "inputs" {
            continue; // the file's own keys
        }
        if let Some(m) = v.as_object() {
            keys.extend(m.keys().map(|c| format!("{k}.{c}")));
        }
        if let Some(m) = v
            .as_array()
            .and_then(|a| a.first())
            .and_then(|e| e.as_object())
        {
            keys.extend(m.keys().map(|c| format!("{k}[].{c}")));
        }
    }
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/report-json.md"))
            .unwrap();
    let documented: std::collections::BTreeSet<String> = doc
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once('`').map(|(k, _)| k.to_string()))
        .collect();
    let missing: Vec<_> = keys.difference(&documented).collect();
    let stale: Vec<_> = documented.difference(&keys).collect();
    assert!(
        missing.is_empty() && stale.is_empty(),
        "docs/report-json.md: undocumented keys {missing:?}; documented keys report.json lacks {stale:?}"
    );
}

#[test]
fn the_fit_ranges_of_geometries_readme_are_accepted_as_written() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("geometries/README.md")).unwrap();
    let section = readme
        .split("### Calibration degrees of freedom")
        .nth(1)
        .and_then(|s| s.split("\n### ").next())
        .expect("the calibration section");
    let specs: Vec<&str> = section
        .split('`')
        .skip(1)
        .step_by(2)
        .filter(|t| t.contains('=') && t.contains(':') && !t.contains(' '))
        .collect();
    assert!(specs.len() >= 4, "{specs:?}");
    let calibrated = std::fs::read_to_string(root.join("geometries/prototype-calibrated.toml"))
        .unwrap()
        .parse::<toml::Table>()
        .unwrap();
    for spec in specs {
        let p = stiffact::design::calibrate::FitParam::parse(spec)
            .unwrap_or_else(|e| panic!("{spec}: {e}"));
        let v = stiffact::design::params::get(&calibrated, &p.path, "prototype-calibrated.toml")
            .unwrap_or_else(|e| panic!("{spec}: {e}"));
        assert!(
            p.lo <= v && v <= p.hi,
            "{spec}: the calibrated file's {v} is outside"
        );
    }
}

#[test]
fn the_reports_what_moves_section_is_the_sensitivities_commands_table_at_the_designs_numbers() {
    let run = shared_design();
    let r = json(&run.out.join("report.json"));
    let w = &r["what_moves"];
    assert!(w["error"].is_null(), "{}", w["error"]);
    let heads = w["headlines"].as_array().unwrap();
    let geom = run.out.parent().unwrap().join("prototype-coarse.toml");
    let o = stiffact(&[
        "sensitivities",
        geom.to_str().unwrap(),
        "--of",
        "contact_force_n",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let keys: Vec<&str> = s["quantities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| q["key"].as_str().unwrap())
        .collect();
    let mut drivers_seen = 0;
    for h in heads {
        let q = h["quantity"].as_str().unwrap();
        let i = keys.iter().position(|k| *k == q).unwrap();
        // the headline is the design's number, bitwise (the summary's, where it has the key)
        if let Some(v) = r.get(q) {
            assert_eq!(h["value"], *v, "{q}");
        }
        assert_eq!(h["value"], s["quantities"][i]["value"], "{q}");
        // its drivers: the command's rows with the largest |normalised| (same derivative)
        let mut rows: Vec<(String, f64, f64)> = s["rows"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|row| {
                let d = row["derivative"][i].as_f64().filter(|d| *d != 0.0)?;
                let n = row["normalised"][i].as_f64()?;
                let name = row["parameter"]["paths"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|p| p.as_str().unwrap())
                    .collect::<Vec<_>>()
                    .join(" = ");
                Some((name, d, n))
            })
            .collect();
        rows.sort_by(|a, b| b.2.abs().total_cmp(&a.2.abs()));
        for (d, (name, der, _)) in h["drivers"].as_array().unwrap().iter().zip(&rows) {
            assert_eq!(d["parameter"].as_str().unwrap(), name, "{q}");
            assert_eq!(d["derivative"].as_f64().unwrap(), *der, "{q} {name}");
            drivers_seen += 1;
        }
    }
    assert!(drivers_seen >= 10, "{drivers_seen}");
    let contact = heads
        .iter()
        .find(|h| h["quantity"] == "contact_force_n")
        .unwrap();
    assert_eq!(contact["drivers"].as_array().unwrap().len(), 3);
    let html = std::fs::read_to_string(run.out.join("report.html")).unwrap();
    assert!(html.contains("What moves each headline"));
    let csv = std::fs::read_to_string(run.out.join("what_moves.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + drivers_seen, "{csv}");
}
