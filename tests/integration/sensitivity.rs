//! Integration tests: `stiffact sensitivities` prints the design's own numbers and derivatives
//! that central differences of other commands' runs reproduce; `stiffact optimize` returns a
//! point that meets its constraints and improves its objective; bad flags exit 2 naming them.
//!
//! Every run uses the bundled prototype on a coarse model (linear elements, the adaptation's
//! target loosened to 2e-2): the properties hold on any mesh, a coarse one keeps each model
//! build to a few seconds.

use std::path::{Path, PathBuf};

use super::util::{json_stdout, scratch, stiffact};

/// `geometries/prototype.toml` with its mesh target loosened to 2e-2, linear elements, and the
/// file value `edit.0` set to `edit.1` (a whole `key = value` line replaced), in `dir` as
/// `name`.
fn coarse(dir: &Path, name: &str, edit: Option<(&str, &str)>) -> PathBuf {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/geometries/prototype.toml")).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        let key = line.split('=').next().unwrap_or("").trim();
        if key == "target_error" {
            out.push_str("target_error = 2e-2\n");
        } else if let Some((k, v)) = edit.filter(|(k, _)| *k == key) {
            out.push_str(&format!("{k} = {v}\n"));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    if let Some((k, _)) = edit {
        assert!(
            out.lines().any(|l| l.starts_with(&format!("{k} = "))),
            "{k} is in the file"
        );
    }
    out.push_str("\n[design]\nelement_order = \"linear\"\n");
    let p = dir.join(name);
    std::fs::write(&p, out).unwrap();
    p
}

fn num(v: &serde_json::Value, what: &str) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{what}: {v}"))
}

/// The printed value and the derivative with respect to the parameter `path` of the quantity
/// `key` in the JSON of `stiffact sensitivities`.
fn printed(s: &serde_json::Value, key: &str, path: &str) -> (f64, f64) {
    let qs = s["quantities"].as_array().unwrap();
    let i = qs
        .iter()
        .position(|q| q["key"] == key)
        .unwrap_or_else(|| panic!("{key} is a quantity"));
    let row = s["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["parameter"]["paths"][0] == path)
        .unwrap_or_else(|| panic!("{path} is a parameter"));
    (
        num(&qs[i]["value"], key),
        num(&row["derivative"][i], &format!("d {key} / d {path}")),
    )
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn sensitivities_print_the_model_numbers_and_derivatives_central_differences_reproduce() {
    let dir = scratch("sensitivities-fd");
    let file = coarse(&dir, "p.toml", None);
    let f = file.to_str().unwrap();
    let s = json_stdout(&[
        "sensitivities",
        f,
        "--of",
        "contact_force_n,f1_hz",
        "--json",
    ]);
    let mech = json_stdout(&["mechanics", f, "--json"]);
    // one number per quantity: the table's values are the mechanics' (the same model), exactly
    for key in ["contact_force_n", "f1_hz", "stick_margin"] {
        let (v, _) = printed(&s, key, "spring.thickness_mm");
        assert_eq!(v, num(&mech[key], key), "{key}: sensitivities vs mechanics");
    }
    // the gap derivative of the magnetic force (adjoint through the gap's velocity field) is a
    // central difference of two solves on the model's mesh, +-0.1 um around the reading's gap
    let m = &s["magnetic"];
    let (g_um, i_a) = (1e6 * num(&m["gap_m"], "gap"), num(&m["current_a"], "I"));
    let solve = |g: f64| {
        let gap = format!("{g}");
        let cur = format!("{i_a}");
        let r = json_stdout(&["solve", f, "--gap-um", &gap, "--current-a", &cur, "--json"]);
        num(&r["force_n"], "solve force")
    };
    let h = 0.1;
    let fd = (solve(g_um + h) - solve(g_um - h)) / (2.0 * h);
    let adjoint = num(&m["d_force_d_gap_um"], "dF/dg");
    eprintln!("dF/dg: adjoint {adjoint} N/um, central difference {fd} N/um");
    assert!(relative(adjoint, fd) < 1e-3, "dF/dg {adjoint} vs {fd}");
    // the field depends on N I alone: N dQ/dN = I dQ/dI for the contact force (the spring term
    // moves with neither)
    let (_, d_turns) = printed(&s, "contact_force_n", "region.coil.coil.turns");
    let (_, d_current) = printed(&s, "contact_force_n", "drive.contact_current_a");
    let n_turns = 252.0;
    assert!(
        relative(n_turns * d_turns, i_a * d_current) < 1e-6,
        "N dF/dN {} vs I dF/dI {}",
        n_turns * d_turns,
        i_a * d_current
    );
    // the chain through the mechanics at the fixed magnetic force: a spring value moves the
    // contact force and f1; central differences of two mechanics runs with the file edited
    let t0 = 0.1;
    let ht = 1e-3;
    let at = |t: f64, name: &str| {
        let p = coarse(&dir, name, Some(("thickness_mm", &format!("{t}"))));
        json_stdout(&["mechanics", p.to_str().unwrap(), "--json"])
    };
    let (plus, minus) = (at(t0 + ht, "plus.toml"), at(t0 - ht, "minus.toml"));
    for key in ["contact_force_n", "f1_hz"] {
        let (_, d) = printed(&s, key, "spring.thickness_mm");
        let fd = (num(&plus[key], key) - num(&minus[key], key)) / (2.0 * ht);
        eprintln!("d {key} / d spring.thickness_mm: chain {d}, central difference {fd}");
        assert!(relative(d, fd) < 1e-3, "{key}: {d} vs {fd}");
    }
}

#[test]
fn optimize_meets_its_constraint_improves_its_objective_and_writes_its_files() {
    let dir = scratch("optimize-run");
    let file = coarse(&dir, "p.toml", None);
    let out = dir.join("out");
    let limit = 2.2;
    let r = json_stdout(&[
        "optimize",
        file.to_str().unwrap(),
        "--vary",
        "region.bobbin.rect.1=2.0:2.6",
        "--minimize",
        "magnet_volume_mm3",
        "--require",
        &format!("contact_force_n>={limit}"),
        "--max-evaluations",
        "15",
        "--max-rounds",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    for f in ["optimized.toml", "history.csv", "history.json"] {
        assert!(out.join(f).is_file(), "{f} written");
    }
    // the constraint holds on the run's fixed mesh and in the full design loop on the file
    let g_fixed = num(
        &r["optimum"]["constraints_fixed_mesh"][0],
        "g on the fixed mesh",
    );
    let g_full = num(&r["constraints_full_loop"][0], "g in the full loop");
    eprintln!("contact_force_n - {limit}: {g_fixed} N (fixed mesh), {g_full} N (full loop)");
    assert!(g_fixed >= 0.0 && g_full >= 0.0, "{g_fixed}, {g_full}");
    // the objective improved: the full loop's volume (the last quantity) below the start's
    // (the first evaluation of history.csv)
    let csv = std::fs::read_to_string(out.join("history.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "objective").unwrap();
    let start: f64 = lines
        .next()
        .unwrap()
        .split(',')
        .nth(col)
        .unwrap()
        .parse()
        .unwrap();
    let full = r["full_loop"].as_array().unwrap();
    let end = num(full.last().unwrap(), "full-loop magnet volume");
    eprintln!("magnet_volume_mm3: {start} -> {end}");
    assert!(end < start, "{end} < {start}");
    // the written file holds the optimized value, inside the bounds
    let text = std::fs::read_to_string(out.join("optimized.toml")).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("rect = [1.2,") && l.contains("OPTIMIZED"))
        .expect("the bobbin's line is marked");
    let r1: f64 = line.split(',').nth(1).unwrap().trim().parse().unwrap();
    assert!((2.0..2.6).contains(&r1), "bobbin outer radius {r1}");
}

#[test]
fn a_bad_vary_path_or_quantity_exits_2_naming_the_flag() {
    let cases: [(&[&str], &str); 3] = [
        (
            &[
                "--vary",
                "region.nosuch.rect.1=1:2",
                "--minimize",
                "magnet_volume_mm3",
            ],
            "--vary",
        ),
        (
            &[
                "--vary",
                "region.bobbin.rect.1=2.0:2.6",
                "--minimize",
                "no_such_quantity",
            ],
            "--minimize",
        ),
        (
            &[
                "--vary",
                "region.bobbin.rect.1=2.0:2.6",
                "--minimize",
                "magnet_volume_mm3",
                "--require",
                "contact_force_n=>1",
            ],
            "--require",
        ),
    ];
    for (args, flag) in cases {
        let mut all = vec!["optimize", "geometries/prototype.toml"];
        all.extend_from_slice(args);
        let o = stiffact(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{all:?}: stderr {err}");
        assert!(err.contains(flag), "{all:?}: stderr names {flag}: {err}");
    }
    let o = stiffact(&[
        "sensitivities",
        "geometries/prototype.toml",
        "--of",
        "nothing",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr {err}");
    assert!(err.contains("--of"), "stderr names --of: {err}");
}
