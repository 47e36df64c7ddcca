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

/// `optimize FILE --vary region.bobbin.rect.1=2.0:2.6 --minimize magnet_volume_mm3 FLAGS --out
/// OUT --json`: the least iron over the bobbin's outer radius, its JSON.
fn least_bobbin_iron(file: &Path, out: &Path, flags: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "optimize",
        file.to_str().unwrap(),
        "--vary",
        "region.bobbin.rect.1=2.0:2.6",
        "--minimize",
        "magnet_volume_mm3",
    ];
    args.extend_from_slice(flags);
    args.extend_from_slice(&["--out", out.to_str().unwrap(), "--json"]);
    json_stdout(&args)
}

#[test]
fn optimize_meets_its_constraint_improves_its_objective_and_writes_its_files() {
    let dir = scratch("optimize-run");
    let file = coarse(&dir, "p.toml", None);
    let out = dir.join("out");
    let limit = 2.2;
    let r = least_bobbin_iron(
        &file,
        &out,
        &[
            "--require",
            &format!("contact_force_n>={limit}"),
            "--max-evaluations",
            "15",
            "--max-rounds",
            "2",
        ],
    );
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

/// The rows of a CSV file as header-keyed maps.
fn csv_rows(path: &Path) -> (Vec<String>, Vec<std::collections::HashMap<String, String>>) {
    let mut rd = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = rd.headers().unwrap().iter().map(str::to_string).collect();
    let rows = rd
        .records()
        .map(|r| {
            let r = r.unwrap();
            header
                .iter()
                .cloned()
                .zip(r.iter().map(str::to_string))
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn optimize_pareto_shards_merge_into_a_front_that_trades_volume_for_force_at_its_levels() {
    let dir = scratch("optimize-pareto");
    let file = coarse(&dir, "p.toml", None);
    let f = file.to_str().unwrap();
    // one variable, the bobbin's outer radius: a smaller bobbin has less iron and less force,
    // so the front runs from the lower bound (least volume) to the upper (most force)
    let run = |s: Option<&str>| {
        let out = dir.join(format!("run-{}", s.unwrap_or("whole").replace('/', "-")));
        let mut args = vec![
            "optimize",
            f,
            "--vary",
            "region.bobbin.rect.1=2.0:2.6",
            "--pareto",
            "magnet_volume_mm3:min,contact_force_n:max",
            "--points",
            "3",
            "--require",
            "contact_force_n>=1.0",
            "--max-evaluations",
            "20",
            "--max-rounds",
            "1",
            "--move-limit",
            "1",
            "--out",
            out.to_str().unwrap(),
        ];
        if let Some(s) = s {
            args.extend(["--shard", s]);
        }
        let o = stiffact(&args);
        assert!(
            o.status.success(),
            "shard {s:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        out
    };
    let (s1, s2) = (run(Some("1/2")), run(Some("2/2")));
    let out = dir.join("front");
    let o = stiffact(&[
        "merge",
        s1.to_str().unwrap(),
        s2.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "merge: {err}");
    let (header, rows) = csv_rows(&out.join("pareto.csv"));
    eprintln!(
        "{}",
        std::fs::read_to_string(out.join("pareto.csv")).unwrap()
    );
    // every column carries its unit by the CSV rule
    for c in &header {
        let ok = super::report::NOT_NUMBERS.contains(&c.as_str())
            || super::report::UNITS.iter().any(|u| c.ends_with(u));
        assert!(ok, "pareto.csv: column {c} has no unit suffix");
    }
    assert_eq!(rows.len(), 3, "one row per point");
    let v = |r: &std::collections::HashMap<String, String>, c: &str| -> f64 {
        r[c].parse()
            .unwrap_or_else(|_| panic!("{c} = {:?} is a number", r[c]))
    };
    let x = "region.bobbin.rect.1_mm";
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r["point"], k.to_string());
        assert_eq!(r["status"], "feasible", "point {k}: {}", r["message"]);
        assert!(
            v(r, "contact_force_n") >= 1.0,
            "the --require holds throughout"
        );
    }
    // the anchors sit on the bounds; the level point between them, its force at its level
    assert_eq!(v(&rows[0], x), 2.0, "least volume at the smallest bobbin");
    assert_eq!(v(&rows[2], x), 2.6, "most force at the largest bobbin");
    let level = v(&rows[1], "level_contact_force_n");
    let mid = (v(&rows[0], "contact_force_n") + v(&rows[2], "contact_force_n")) / 2.0;
    assert!(
        (level - mid).abs() < 1e-12 * mid,
        "the level halfway: {level} vs {mid}"
    );
    let force = v(&rows[1], "contact_force_n");
    assert!(
        force >= level && force < level * (1.0 + 1e-3),
        "{force} at level {level}"
    );
    // monotone: volume worsens (grows) as the force improves (grows)
    for w in rows.windows(2) {
        assert!(v(&w[1], "magnet_volume_mm3") > v(&w[0], "magnet_volume_mm3"));
        assert!(v(&w[1], "contact_force_n") > v(&w[0], "contact_force_n"));
        assert!(v(&w[1], x) > v(&w[0], x));
    }
    // the level point started from the anchor of A (shard 2's last feasible point)
    assert_eq!(rows[1]["start_from"], "0");
    // each point's file holds its value; README lists every file
    let text = std::fs::read_to_string(out.join("points/point-1.toml")).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("rect = [1.2,") && l.contains("OPTIMIZED"))
        .expect("the bobbin's line is marked");
    let r1: f64 = line.split(',').nth(1).unwrap().trim().parse().unwrap();
    assert_eq!(r1, v(&rows[1], x));
    let readme = std::fs::read_to_string(out.join("README.txt")).unwrap();
    for name in [
        "pareto.csv",
        "pareto.json",
        "pareto.svg",
        "pareto.png",
        "points/point-2.toml",
    ] {
        assert!(readme.contains(name), "README lists {name}");
        assert!(out.join(name).is_file(), "{name} written");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("pareto.json")).unwrap()).unwrap();
    assert!(json.get("shard").is_none(), "the merged front is whole");
    assert_eq!(json["front"]["points"].as_array().unwrap().len(), 3);
    // the level's warm start is the anchor of A in one run too: the same front, byte for byte
    let whole = run(None);
    let read = |d: &Path| std::fs::read_to_string(d.join("pareto.csv")).unwrap();
    assert_eq!(read(&whole), read(&out), "the merged front is one run's");
}

#[test]
fn optimize_pareto_refuses_bad_specs_with_exit_2_naming_the_flag() {
    let vary = "region.bobbin.rect.1=2.0:2.6";
    let cases: [(&[&str], &str); 6] = [
        (
            &["--pareto", "magnet_volume_mm3:min,nothing:max"],
            "not a quantity",
        ),
        (
            &["--pareto", "magnet_volume_mm3:min,magnet_volume_mm3:max"],
            "both magnet_volume_mm3",
        ),
        (
            &["--pareto", "magnet_volume_mm3,contact_force_n:max"],
            "QUANTITY:min",
        ),
        (
            &[
                "--pareto",
                "magnet_volume_mm3:min,contact_force_n:max",
                "--points",
                "1",
            ],
            "--points",
        ),
        (
            &[
                "--pareto",
                "magnet_volume_mm3:min,contact_force_n:max",
                "--minimize",
                "f1_hz",
            ],
            "--minimize",
        ),
        (
            &["--minimize", "f1_hz", "--points", "3"],
            "only with --pareto",
        ),
    ];
    for (args, words) in cases {
        let mut all = vec!["optimize", "geometries/prototype.toml", "--vary", vary];
        all.extend_from_slice(args);
        let o = stiffact(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{all:?}: stderr {err}");
        assert!(err.contains(words), "{all:?}: stderr names {words}: {err}");
    }
}

#[test]
fn optimize_ends_at_the_round_that_confirms_its_optimum() {
    let dir = scratch("optimize-rounds");
    let file = coarse(&dir, "p.toml", None);
    let out = dir.join("out");
    // the least iron is at the bobbin's lower bound: round 1 reaches it (move limit 1), round 2
    // on the re-adapted mesh stays there and meets the constraint, so it ends the run
    let r = least_bobbin_iron(
        &file,
        &out,
        &[
            "--require",
            "contact_force_n>=1.0",
            "--move-limit",
            "1",
            "--max-rounds",
            "6",
        ],
    );
    let rounds = r["optimum"]["rounds"].as_array().unwrap();
    let ends: Vec<f64> = rounds
        .iter()
        .map(|x| num(&x["end"][0], "round end"))
        .collect();
    eprintln!("round ends {ends:?}");
    assert_eq!(ends[0], 2.0, "round 1 reaches the lower bound");
    assert_eq!(
        rounds.len(),
        2,
        "round 2 confirms it and ends the run: {ends:?}"
    );
}

#[test]
fn optimize_reaches_one_optimum_from_a_feasible_and_an_infeasible_start_and_design_confirms_it() {
    let dir = scratch("optimize-two-starts");
    let limit = 2.2;
    let require = format!("contact_force_n>={limit}");
    let a = coarse(&dir, "a.toml", None);
    // the second start: the bobbin radius 2.1 mm, where the contact force is about 1.8 N, short
    // of the requirement (the run has to reach feasibility first)
    let text = std::fs::read_to_string(&a).unwrap();
    let (from, to) = ("rect = [1.2, 2.6, 0.7, 3.2]", "rect = [1.2, 2.1, 0.7, 3.2]");
    assert!(text.contains(from), "the bobbin's line");
    let b = dir.join("b.toml");
    std::fs::write(&b, text.replace(from, to)).unwrap();
    let mut ends = Vec::new();
    for (file, name) in [(&a, "out-a"), (&b, "out-b")] {
        let out = dir.join(name);
        let r = least_bobbin_iron(file, &out, &["--require", &require]);
        let r1 = num(&r["optimum"]["values"][0], "bobbin outer radius");
        let g_full = num(&r["constraints_full_loop"][0], "g in the full loop");
        // the optimum re-evaluated by `stiffact design` on the written file
        let optimized = out.join("optimized.toml");
        let d = json_stdout(&["design", optimized.to_str().unwrap(), "--json"]);
        let force = num(&d["contact_force_n"], "design's contact force");
        eprintln!("{name}: radius {r1} mm, full loop g {g_full} N, design {force} N");
        assert!(
            g_full >= 0.0,
            "{name}: the full loop meets the requirement ({g_full})"
        );
        assert!(force >= limit, "{name}: design's {force} N >= {limit} N");
        ends.push(r1);
    }
    // the optimum is the requirement's boundary, interior to the range: both starts reach it to
    // the discretisation's jitter between their meshes (measured 3e-6 relative)
    assert!(
        relative(ends[1], ends[0]) < 1e-4,
        "the same optimum from both starts: {ends:?}"
    );
}
