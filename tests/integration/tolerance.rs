//! Error control by default, one knob: a file without `mesh.target_error` adapts to the default
//! tolerance, `[mesh] adapt = false` opts out, `--tolerance` sets the accuracy of a run and
//! `stiffact mesh` shows the adapted mesh. On the reference geometry at one point (62.4 um,
//! 0.15 A) and coarse tolerances, so each solve takes about a second.

use std::path::{Path, PathBuf};
use stiffact::geometry::{Geometry, MeshControls, DEFAULT_TARGET_ERROR};

use super::util::{json_stdout, root, scratch, stiffact, success};

/// `geometries/reference.toml` without its `refine` and `target_error` lines (asserted
/// present), with `extra` after `[mesh]`, written to `dir/name`.
fn reference_without_keys(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("geometries/reference.toml")).unwrap();
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with("refine = ") && !l.starts_with("target_error = "))
        .collect();
    assert_eq!(
        text.lines().count(),
        kept.len() + 2,
        "refine and target_error"
    );
    let text = (kept.join("\n") + "\n").replacen("\n[mesh]\n", &format!("\n[mesh]\n{extra}"), 1);
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn solve(file: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "solve",
        file,
        "--gap-um",
        "62.4",
        "--current-a",
        "0.15",
        "--json",
    ];
    args.extend_from_slice(extra);
    json_stdout(&args)
}

fn nodes(v: &serde_json::Value, key: &str) -> usize {
    v[key].as_u64().unwrap_or_else(|| panic!("{key} in {v}")) as usize
}

/// The worst of the two relative bounds of a solve, and its method.
fn bound(v: &serde_json::Value) -> (f64, String) {
    let e = &v["estimated_error"];
    let f = e["force_bound_rel"].as_f64().unwrap();
    let l = e["flux_linkage_bound_rel"].as_f64().unwrap();
    (f.max(l), e["method"].as_str().unwrap().to_string())
}

#[test]
fn a_file_without_target_error_adapts_to_the_default_tolerance_from_6x_its_sizes() {
    let dir = scratch("tolerance-default");
    let keyless = reference_without_keys(&dir, "keyless.toml", "");
    let fixed = reference_without_keys(&dir, "fixed.toml", "adapt = false\n");
    let g = Geometry::from_file(&keyless).unwrap();
    assert_eq!(g.mesh.target_error, Some(DEFAULT_TARGET_ERROR));
    assert_eq!(g.mesh.start_factor, 6.0);
    let s = solve(&keyless.to_string_lossy(), &[]);
    let (b, method) = bound(&s);
    assert_eq!(method, "two-level");
    assert!(b > 0.0 && b <= DEFAULT_TARGET_ERROR, "bound {b}");
    // the file's sizes as a fixed mesh (P2, at the same gap): a different, larger mesh
    let m = json_stdout(&[
        "mesh",
        &fixed.to_string_lossy(),
        "--gap-um",
        "62.4",
        "--order",
        "quadratic",
        "--json",
    ]);
    assert_eq!(m["shown"], "fixed");
    let (adapted, sizes) = (nodes(&s, "nodes"), nodes(&m, "nodes"));
    assert!(adapted < sizes, "adapted {adapted} vs the sizes' {sizes}");
}

#[test]
fn adapt_false_solves_on_the_file_sizes_and_is_refused_with_target_error() {
    let dir = scratch("tolerance-off");
    let fixed = reference_without_keys(&dir, "fixed.toml", "adapt = false\n");
    let f = fixed.to_string_lossy().to_string();
    let s = solve(&f, &["--order", "linear"]);
    assert_eq!(
        bound(&s).1,
        "recovered",
        "no adaptation: an estimate, not a bound"
    );
    // the solve's mesh is the file's sizes as given, built where the solve builds it
    let input = stiffact::design::input::DesignInput::from_file(&fixed).unwrap();
    let settings = stiffact::fem::FemSettings {
        order: stiffact::mesh::Order::Linear,
        ..stiffact::design::model::fem_settings(&input)
    };
    let p =
        stiffact::design::model::problem_covering(&input, &settings, &[62.4e-6], &[0.15]).unwrap();
    assert!(p.adaptation.is_empty());
    assert_eq!(p.nodes(), nodes(&s, "nodes"));
    let g = &input.geometry;
    let sizes = stiffact::mesh::build_with(g, &g.mesh, settings.order, p.morph.base.gap_m);
    assert_eq!(sizes.unwrap().base.points.len(), p.nodes());
    let m = json_stdout(&["mesh", &f, "--order", "linear", "--json"]);
    assert_eq!(m["shown"], "fixed");
    assert!(m["target_error"].is_null() && m["adapted_nodes"].is_null());
    let both = reference_without_keys(&dir, "both.toml", "adapt = false\ntarget_error = 1e-3\n");
    let o = stiffact(&["mesh", &both.to_string_lossy()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("mesh.adapt") && err.contains("target_error"),
        "{err}"
    );
}

#[test]
fn a_looser_tolerance_gives_a_coarser_mesh_both_bounds_hold_and_mesh_shows_it() {
    let file = "geometries/reference.toml";
    let loose = solve(file, &["--tolerance", "1e-2"]);
    let tight = solve(file, &["--tolerance", "2e-3"]);
    let (bl, ml) = bound(&loose);
    let (bt, mt) = bound(&tight);
    assert!(ml == "two-level" && mt == "two-level");
    assert!(bl <= 1e-2 && bt <= 2e-3, "bounds {bl} {bt}");
    let (nl, nt) = (nodes(&loose, "nodes"), nodes(&tight, "nodes"));
    assert!(nl < nt, "1e-2: {nl} nodes, 2e-3: {nt}");
    // `stiffact mesh` shows the mesh the 1e-2 solve ran on (P2, the file's order), and the
    // node counts of both meshes
    let args = ["mesh", file, "--gap-um", "62.4", "--tolerance", "1e-2"];
    let m = json_stdout(&[&args[..], &["--json"]].concat());
    assert_eq!(m["shown"], "adapted");
    assert_eq!(nodes(&m, "adapted_nodes"), nl);
    assert_eq!(nodes(&m, "nodes"), nl);
    let start = nodes(&m, "start_nodes");
    assert!(start <= nl);
    let text = String::from_utf8_lossy(&success(&args).stdout).to_string();
    assert!(
        text.contains(&format!("start mesh {start} nodes, adapted {nl} nodes")),
        "{text}"
    );
    // --start: the start mesh, built at --gap-um (the adaptation builds it at the smallest gap
    // it adapts over, so its node count differs by the gap layers' columns)
    let s = json_stdout(&[&args[..], &["--start", "--order", "quadratic", "--json"]].concat());
    assert_eq!(s["shown"], "start");
    let n = nodes(&s, "nodes") as f64;
    assert!((n / start as f64 - 1.0).abs() < 0.05, "{n} vs {start}");
    assert!(s["adapted_nodes"].is_null());
}

#[test]
fn the_tolerance_flag_keeps_the_start_mesh_and_reaches_the_model() {
    let dir = scratch("tolerance-start");
    let keyless = Geometry::from_file(reference_without_keys(&dir, "k.toml", "")).unwrap();
    let fixed =
        Geometry::from_file(reference_without_keys(&dir, "f.toml", "adapt = false\n")).unwrap();
    // the start mesh's controls but the tolerance
    let sizes = |c: MeshControls| MeshControls {
        target_error: None,
        ..c
    };
    for g in [&keyless, &fixed] {
        let t = g.with_tolerance(1e-2).unwrap();
        assert_eq!(t.mesh.target_error, Some(1e-2));
        assert_eq!(
            sizes(t.mesh.start()),
            sizes(keyless.mesh.start()),
            "{}",
            g.source
        );
    }
    let p =
        stiffact::design::input::DesignInput::from_file(root().join("geometries/prototype.toml"))
            .unwrap();
    let t = p.with_tolerance(2e-3).unwrap();
    assert_eq!(
        sizes(t.geometry.mesh.start()),
        sizes(p.geometry.mesh.start())
    );
    assert_eq!(
        stiffact::design::model::response_settings(&t).tolerance,
        2e-3
    );
}

#[test]
fn tolerance_0_nan_and_2_exit_2_naming_the_flag() {
    let p = "geometries/prototype.toml";
    let point = ["--gap-um", "62.4", "--current-a", "0.15"];
    for v in ["0", "nan", "2"] {
        let o = stiffact(&[&["solve", p][..], &point, &["--tolerance", v]].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{v}: {err}");
        assert!(err.contains("--tolerance"), "{v}: {err}");
    }
    let cases: [&[&str]; 7] = [
        &["sweep", p, "--gaps-um", "62.4", "--currents-a", "0.15"],
        &["mesh", p],
        &["design", p],
        &["mechanics", p],
        &["study", p, "--vary", "gap.nominal_um=60:70:2"],
        &["transient", p, "--voltage-v", "5"],
        &[
            "probe",
            p,
            "--gap-um",
            "62.4",
            "--current-a",
            "0.15",
            "--at",
            "1,3",
        ],
    ];
    for args in cases {
        let o = stiffact(&[args, &["--tolerance", "0"]].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("--tolerance"), "{args:?}: {err}");
    }
}
