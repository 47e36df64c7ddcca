//! Hostile inputs: each refused or failing case with its exit code and message, a user's
//! files surviving every command, interrupted runs leaving nothing behind, and a fuzz of the
//! command-line arguments. Cases that would run the FEM are refused before it, so most tests
//! take milliseconds; the ones that compute use a coarse linear mesh.

use super::util::{listing, root, scratch, stiffact, stiffact_in};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The prototype on its hand-tuned mesh, written once per test process (the bundled file
/// adapts from a 6x coarser mesh; these limits are about the sizes as written: see `bundled`).
fn prototype() -> String {
    static PATH: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    PATH.get_or_init(|| {
        let dir =
            std::env::temp_dir().join(format!("stiffact-hostile-{}-bundled", std::process::id()));
        super::bundled::hand_tuned_file("prototype.toml", &dir)
            .display()
            .to_string()
    })
    .clone()
}

/// Asserts the exit code, that stderr contains every needle and that nothing panicked.
pub(super) fn expect(out: &Output, code: i32, needles: &[&str]) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(code), "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks {n:?}: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// The prototype with `from` replaced by `to` (each pair), written to `dir/name`.
fn edited(dir: &Path, name: &str, edits: &[(&str, &str)]) -> String {
    let mut text = std::fs::read_to_string(prototype()).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "the prototype has no {from:?}");
        text = text.replacen(from, to, 1);
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// The prototype on a coarse linear mesh (fast).
fn coarse(dir: &Path) -> String {
    let text = std::fs::read_to_string(prototype()).unwrap();
    let p = dir.join("coarse.toml");
    std::fs::write(
        &p,
        format!("{text}\n[design]\nmesh_scale = 2.5\nelement_order = \"linear\"\n"),
    )
    .unwrap();
    p.display().to_string()
}

// ---------------------------------------------------------------------------------------------
// Data loss

/// A directory holding a user's notes and a subfolder of theirs.
fn users_dir(dir: &Path) -> PathBuf {
    let d = dir.join("d");
    std::fs::create_dir_all(d.join("thesis")).unwrap();
    std::fs::write(d.join("notes.txt"), "my notes").unwrap();
    std::fs::write(d.join("thesis/ch1.tex"), "chapter 1").unwrap();
    d
}

fn assert_users_files_intact(d: &Path) {
    assert_eq!(
        std::fs::read_to_string(d.join("notes.txt")).unwrap(),
        "my notes"
    );
    assert_eq!(
        std::fs::read_to_string(d.join("thesis/ch1.tex")).unwrap(),
        "chapter 1"
    );
}

#[test]
fn a_non_empty_out_with_a_users_file_survives_every_command() {
    let dir = scratch("every");
    let d = users_dir(&dir);
    let ds = d.to_str().unwrap();
    let g = prototype();
    let csv = dir.join("m.csv");
    std::fs::write(&csv, "current_a,force_n\n0.1,0.5\n").unwrap();
    let m = csv.to_str().unwrap();
    let commands: Vec<Vec<&str>> = vec![
        vec!["design", &g, "--out", ds],
        vec![
            "sweep",
            &g,
            "--gaps-um",
            "80",
            "--currents-a",
            "0.1",
            "--out",
            ds,
        ],
        vec![
            "solve",
            &g,
            "--gap-um",
            "80",
            "--current-a",
            "0.1",
            "--out",
            ds,
        ],
        vec!["mesh", &g, "--out", ds],
        vec!["servo", "--out", ds],
        vec!["mechanics", &g, "--out", ds],
        vec!["check-force", &g, "--measured", m, "--out", ds],
        vec![
            "study",
            &g,
            "--vary",
            "spring.thickness_mm=0.05:0.06:2",
            "--out",
            ds,
        ],
        vec!["study", &g, "--monte-carlo", "4", "--out", ds],
        vec!["transient", &g, "--current-a", "0.1", "--out", ds],
        vec![
            "calibrate",
            &g,
            "--target",
            "spring_k_n_per_m=5000",
            "--fit",
            "spring.arm_width_mm=1.0:2.0",
            "--out",
            ds,
        ],
    ];
    for args in &commands {
        let out = stiffact(args);
        expect(&out, 2, &["--out", ds, "notes.txt", "--force"]);
        assert_users_files_intact(&d);
        assert_eq!(
            listing(&d),
            vec!["notes.txt", "thesis/", "thesis/ch1.tex"],
            "{args:?} wrote or left something"
        );
    }
    assert_eq!(
        listing(&dir),
        vec![
            "d/",
            "d/notes.txt",
            "d/thesis/",
            "d/thesis/ch1.tex",
            "m.csv"
        ]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn force_writes_beside_a_users_files_and_replaces_only_its_own() {
    let dir = scratch("force");
    let d = users_dir(&dir);
    let ds = d.to_str().unwrap();
    for _ in 0..2 {
        let out = stiffact(&["servo", "--f1", "90", "--out", ds, "--force"]);
        expect(&out, 0, &[]);
        assert_users_files_intact(&d);
        assert!(d.join("summary.json").is_file() && d.join(".stiffact-manifest").is_file());
    }
    let manifest = std::fs::read_to_string(d.join(".stiffact-manifest")).unwrap();
    assert!(manifest.contains("summary.json") && !manifest.contains("notes.txt"));
    // The mesh command replaces the servo files it does not write again (they are listed) and
    // keeps the user's.
    let out = stiffact(&["mesh", &prototype(), "--out", ds, "--force"]);
    expect(&out, 0, &[]);
    assert_users_files_intact(&d);
    assert!(d.join("mesh.msh").is_file() && !d.join("summary.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn design_with_force_keeps_a_users_files_beside_the_report() {
    let dir = scratch("design-force");
    let d = users_dir(&dir);
    let g = coarse(&dir);
    let out = stiffact(&["design", &g, "--out", d.to_str().unwrap(), "--force"]);
    expect(&out, 0, &[]);
    assert_users_files_intact(&d);
    assert!(d.join("report.html").is_file() && d.join("plots").is_dir());
    let left: Vec<String> = listing(&dir)
        .into_iter()
        .filter(|e| e.contains("partial") || e.contains(".old-"))
        .collect();
    assert!(left.is_empty(), "leftovers {left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_forced_run_never_replaces_a_users_file_or_folder_of_an_output_name() {
    let dir = scratch("clash");
    let d = dir.join("d");
    // A folder named like an output file (it stopped `sweep` after 8 files before) and a user's
    // file named like another.
    std::fs::create_dir_all(d.join("summary.json")).unwrap();
    std::fs::write(d.join("servo.json"), "mine").unwrap();
    let out = stiffact(&[
        "servo",
        "--f1",
        "90",
        "--out",
        d.to_str().unwrap(),
        "--force",
    ]);
    expect(&out, 2, &["--out", "not replaced"]);
    assert_eq!(
        std::fs::read_to_string(d.join("servo.json")).unwrap(),
        "mine"
    );
    assert_eq!(
        listing(&dir),
        vec!["d/", "d/servo.json", "d/summary.json/"],
        "nothing written"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn out_naming_a_regular_file_is_refused_and_the_file_kept() {
    let dir = scratch("file");
    let f = dir.join("f");
    std::fs::write(&f, "mine").unwrap();
    for force in [false, true] {
        let mut args = vec!["servo", "--out", f.to_str().unwrap()];
        if force {
            args.push("--force");
        }
        expect(
            &stiffact(&args),
            2,
            &["--out", "is a file, not a directory"],
        );
    }
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "mine");
    assert_eq!(listing(&dir), vec!["f"], "no .f.old or partial left");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn out_dot_and_the_inputs_directory_are_refused_before_computing_and_safe_with_force() {
    let dir = scratch("dot");
    let g = dir.join("p.toml");
    std::fs::copy(prototype(), &g).unwrap();
    let before = std::fs::read(&g).unwrap();
    // `--out .` in the input's directory, and `--out DIR` naming it: refused without --force
    // (the mesh command is used: it computes in milliseconds, so a refusal after computing
    // would still show as a written file).
    for out in [".", dir.to_str().unwrap()] {
        let o = stiffact_in(&dir, &["mesh", "p.toml", "--out", out]);
        expect(&o, 2, &["--out", "p.toml", "--force"]);
        assert_eq!(listing(&dir), vec!["p.toml"]);
    }
    let o = stiffact_in(&dir, &["mesh", "p.toml", "--out", ".", "--force"]);
    expect(&o, 0, &[]);
    assert_eq!(std::fs::read(&g).unwrap(), before, "the input is untouched");
    let l = listing(&dir);
    assert!(l.contains(&"mesh.msh".to_string()) && l.contains(&".stiffact-manifest".into()));
    assert!(!l.iter().any(|e| e.contains("partial")), "{l:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn leftovers_of_killed_runs_are_removed_or_named() {
    let dir = scratch("leftovers");
    // Process ids above any pid_max: these runs are over.
    let ours = dir.join(".o.partial-2147483600");
    std::fs::create_dir_all(&ours).unwrap();
    std::fs::write(ours.join(".stiffact-staging"), "").unwrap();
    std::fs::write(ours.join("report.html"), "half").unwrap();
    let unmarked = dir.join(".o.partial-2147483601");
    std::fs::create_dir_all(&unmarked).unwrap();
    std::fs::write(unmarked.join("notes"), "mine?").unwrap();
    let o = dir.join("o");
    let out = stiffact(&["servo", "--f1", "90", "--out", o.to_str().unwrap()]);
    let err = expect(
        &out,
        0,
        &["removed", "2147483600", "2147483601", "not removed"],
    );
    assert!(!ours.exists(), "{err}");
    assert!(
        unmarked.join("notes").is_file(),
        "an unmarked directory is only named"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
fn interrupted_design_leaves_nothing(signal: i32, name: &str) {
    let dir = scratch(name);
    let g = coarse(&dir);
    let out = dir.join("o");
    let mut child = Command::new(env!("CARGO_BIN_EXE_stiffact"))
        .args(["design", &g, "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let staging = dir.join(format!(".o.partial-{}", child.id()));
    // Wait (without a time limit in the assertion) for the staging directory.
    let mut seen = false;
    for _ in 0..6000 {
        if staging.exists() {
            seen = true;
            break;
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(seen, "the staging directory {staging:?} never appeared");
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: sending a signal to our own child process.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "stderr: {err}");
    assert!(err.contains("interrupted"), "{err}");
    assert_eq!(
        listing(&dir),
        vec!["coarse.toml"],
        "something was left behind"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn sigint_during_a_design_run_leaves_nothing_behind() {
    interrupted_design_leaves_nothing(libc::SIGINT, "sigint");
}

#[cfg(unix)]
#[test]
fn sigterm_during_a_design_run_leaves_nothing_behind() {
    interrupted_design_leaves_nothing(libc::SIGTERM, "sigterm");
}

// ---------------------------------------------------------------------------------------------
// Memory: refused before allocating

#[test]
fn p2_nodes_count_against_mesh_max_nodes() {
    let dir = scratch("p2");
    // The prototype's linear mesh has ~13.5 k vertices, its quadratic one ~54 k nodes.
    let g = edited(
        &dir,
        "p.toml",
        &[("[mesh]\n", "[mesh]\nmax_nodes = 30000\n")],
    );
    expect(&stiffact(&["mesh", &g, "--order", "linear"]), 0, &[]);
    expect(
        &stiffact(&["mesh", &g, "--order", "quadratic"]),
        2,
        &["nodes", "30000", "mesh.max_nodes"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_mesh_beyond_the_memory_limit_is_refused_and_the_limit_is_settable() {
    // solve --mesh-scale 0.2 is inside the flag's range and below mesh.max_nodes, but one solve
    // would take ~2.3 GB (one gap, one current: one solve at a time whatever the pool).
    let g = prototype();
    let args = [
        "solve",
        &g,
        "--gap-um",
        "80",
        "--current-a",
        "0.1",
        "--mesh-scale",
        "0.2",
    ];
    let o = Command::new(env!("CARGO_BIN_EXE_stiffact"))
        .args(args)
        .current_dir(root())
        .env("RAYON_NUM_THREADS", "2")
        .env_remove("STIFFACT_MEMORY_LIMIT_GB")
        .output()
        .unwrap();
    expect(
        &o,
        2,
        &["GB", "memory limit of 2 GB", "STIFFACT_MEMORY_LIMIT_GB"],
    );
    let o = Command::new(env!("CARGO_BIN_EXE_stiffact"))
        .args(["mesh", &g])
        .current_dir(root())
        .env("STIFFACT_MEMORY_LIMIT_GB", "0.01")
        .output()
        .unwrap();
    expect(&o, 2, &["memory limit of 0.01 GB"]);
    let o = Command::new(env!("CARGO_BIN_EXE_stiffact"))
        .args(["mesh", &g])
        .current_dir(root())
        .env("STIFFACT_MEMORY_LIMIT_GB", "lots")
        .output()
        .unwrap();
    expect(&o, 2, &["STIFFACT_MEMORY_LIMIT_GB", "lots"]);
}

#[test]
fn solve_mesh_scale_0_1_is_refused_before_meshing() {
    let g = prototype();
    let o = stiffact(&[
        "solve",
        &g,
        "--gap-um",
        "80",
        "--current-a",
        "0.1",
        "--mesh-scale",
        "0.1",
    ]);
    expect(&o, 2, &["nodes"]);
}

#[test]
fn elements_per_segment_1e9_is_refused() {
    let dir = scratch("eps");
    let g = edited(
        &dir,
        "p.toml",
        &[(
            "elements_per_segment = 6",
            "elements_per_segment = 1000000000",
        )],
    );
    expect(
        &stiffact(&["mechanics", &g]),
        2,
        &["elements_per_segment", "1000"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_geometry_file_above_1_mib_is_refused_before_parsing() {
    let dir = scratch("big");
    let mut text = std::fs::read_to_string(prototype()).unwrap();
    text.push_str(&"# padding padding padding padding padding padding padding\n".repeat(40_000));
    let p = dir.join("big.toml");
    std::fs::write(&p, text).unwrap();
    let g = p.to_str().unwrap();
    for args in [
        vec!["study", g, "--vary", "spring.thickness_mm=0.05:0.06:2"],
        vec!["mesh", g],
    ] {
        expect(
            &stiffact(&args),
            2,
            &["big.toml", "bytes", "at most 1048576"],
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// Absurd but accepted before

#[test]
fn turns_1e12_are_refused_by_the_winding_window() {
    let dir = scratch("turns");
    let g = edited(&dir, "p.toml", &[("turns = 252,", "turns = 1e12,")]);
    expect(
        &stiffact(&["solve", &g, "--gap-um", "80", "--current-a", "0.1"]),
        2,
        &["coil.turns", "window", "10 um wire"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fine_size_1e_12_mm_is_refused() {
    let dir = scratch("fine");
    let g = edited(
        &dir,
        "p.toml",
        &[(
            "fine_size_mm = 0.025",
            "fine_size_mm = 1e-12\nmax_nodes = 50000000",
        )],
    );
    expect(
        &stiffact(&["mesh", &g]),
        2,
        &["mesh.fine_size_mm", "0.1 um"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_b_h_point_of_1e6_tesla_is_not_steel() {
    let dir = scratch("bh");
    let g = edited(
        &dir,
        "p.toml",
        &[(
            "[[region]]",
            "[materials.fake]\nbh = [[0.0, 0.0], [100.0, 1.0], [1000.0, 1000000.0]]\n\n[[region]]",
        )],
    );
    expect(
        &stiffact(&["mesh", &g]),
        2,
        &["materials.fake.bh[2]", "polarisation", "no steel"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mesh_refine_in_the_file_has_the_flags_range() {
    let dir = scratch("refine");
    for v in ["1e-9", "1000"] {
        let g = edited(
            &dir,
            "p.toml",
            &[("[mesh]\n", &format!("[mesh]\nrefine = {v}\n"))],
        );
        expect(
            &stiffact(&["mesh", &g]),
            2,
            &["mesh.refine", "is not a mesh scale factor in [0.01, 100]"],
        );
        expect(
            &stiffact(&["mesh", &prototype(), "--refine", v]),
            2,
            &["--refine", "is not a mesh scale factor in [0.01, 100]"],
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn servo_zeta_free_1e12_is_refused_as_overdamped() {
    expect(
        &stiffact(&["servo", "--zeta-free", "1e12"]),
        2,
        &["--zeta-free", "overdamped"],
    );
    expect(
        &stiffact(&["servo", "--zeta-engaged", "2"]),
        2,
        &["--zeta-engaged", "overdamped"],
    );
}

#[test]
fn a_psd_of_1e300_is_refused() {
    let dir = scratch("psd");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "frequency_hz,psd_m2_per_hz\n10,1e-20\n100,1e300\n").unwrap();
    let ok = dir.join("ok.csv");
    std::fs::write(&ok, "frequency_hz,psd_m2_per_hz\n10,1e-20\n100,1e-21\n").unwrap();
    let o = stiffact(&[
        "servo",
        "--spectrum-free",
        bad.to_str().unwrap(),
        "--spectrum-engaged",
        ok.to_str().unwrap(),
    ]);
    expect(&o, 2, &["--spectrum-free", "bad.csv", "row 1", "m^2/Hz"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_study_where_every_point_failed_exits_1_naming_why() {
    let dir = scratch("allfail");
    // 100 nodes (the smallest budget) cannot mesh the prototype: every point fails at meshing.
    let g = edited(&dir, "p.toml", &[("[mesh]\n", "[mesh]\nmax_nodes = 100\n")]);
    let out = dir.join("s");
    let o = stiffact(&[
        "study",
        &g,
        "--vary",
        "spring.thickness_mm=0.05:0.06:2",
        "--out",
        out.to_str().unwrap(),
    ]);
    expect(
        &o,
        1,
        &["every one of the 2 study points failed", "mesh.max_nodes"],
    );
    assert!(
        out.join("study.csv").is_file(),
        "the table of failures is kept"
    );
    let o = stiffact(&[
        "study",
        &g,
        "--monte-carlo",
        "3",
        "--out",
        dir.join("mc").to_str().unwrap(),
    ]);
    expect(&o, 1, &["every one of the 3 Monte Carlo samples failed"]);
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// Hangs: long lists refused at once

#[test]
fn long_lists_are_refused_with_their_maximum() {
    let g = prototype();
    let many: String = (1..=10_000)
        .map(|i| format!("{}", 0.001 * i as f64))
        .collect::<Vec<_>>()
        .join(",");
    let gaps: String = (0..10_000).map(|_| "80").collect::<Vec<_>>().join(",");
    expect(
        &stiffact(&["sweep", &g, "--gaps-um", "80", "--currents-a", &many]),
        2,
        &["--currents-a", "10000 values", "at most 100"],
    );
    expect(
        &stiffact(&["sweep", &g, "--gaps-um", &gaps, "--currents-a", "0.1"]),
        2,
        &["--gaps-um", "10000 values"],
    );
    expect(
        &stiffact(&["servo", "--f1", &many]),
        2,
        &["--f1", "10000 values", "at most 1000"],
    );
}

#[test]
fn a_100000_row_measured_csv_is_refused() {
    let dir = scratch("rows");
    let mut text = String::from("current_a,force_n\n");
    for k in 0..100_000 {
        text.push_str(&format!("{},{}\n", 1e-6 * k as f64, 0.1));
    }
    let p = dir.join("m.csv");
    std::fs::write(&p, &text).unwrap();
    let g = prototype();
    expect(
        &stiffact(&["check-force", &g, "--measured", p.to_str().unwrap()]),
        2,
        &["--measured", "m.csv"],
    );
    // A smaller file with too many rows: named by line.
    let short: String = text.lines().take(300).collect::<Vec<_>>().join("\n");
    std::fs::write(&p, short).unwrap();
    expect(
        &stiffact(&["check-force", &g, "--measured", p.to_str().unwrap()]),
        2,
        &["m.csv", "line 202", "more than 200 data rows"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// Unclear errors: now exit 2 naming the flag, file and field

#[test]
fn solve_current_1e5_and_nan_name_the_flag() {
    let g = prototype();
    for v in ["1e5", "NaN", "inf"] {
        expect(
            &stiffact(&["solve", &g, "--gap-um", "80", "--current-a", v]),
            2,
            &["--current-a", "10000 A"],
        );
    }
    expect(
        &stiffact(&["sweep", &g, "--gaps-um", "80", "--currents-a", "0.1,1e5"]),
        2,
        &["--currents-a"],
    );
}

#[test]
fn mechanics_current_nan_is_refused_before_any_fem() {
    // Before: refused after 45 s of FEM. The flag is checked before the file is even read, so a
    // missing file is not reported.
    let o = stiffact(&["mechanics", "no/such/file.toml", "--current-a", "NaN"]);
    expect(&o, 2, &["--current-a", "NaN"]);
}

#[test]
fn mechanics_mesh_scale_0_names_the_flag_like_solve() {
    let g = prototype();
    for cmd in ["mechanics", "solve"] {
        let mut args = vec![cmd, &g, "--mesh-scale", "0"];
        if cmd == "solve" {
            args.extend(["--gap-um", "80", "--current-a", "0.1"]);
        }
        expect(&stiffact(&args), 2, &["--mesh-scale"]);
    }
}

#[test]
fn a_contact_current_of_1e6_names_the_field() {
    let dir = scratch("contact");
    let g = edited(
        &dir,
        "p.toml",
        &[("contact_current_a = 0.15", "contact_current_a = 1e6")],
    );
    expect(
        &stiffact(&["mechanics", &g]),
        2,
        &["p.toml", "contact_current_a", "1e6 A"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_measured_row_of_1e5_a_names_file_and_line() {
    let dir = scratch("row");
    let p = dir.join("m.csv");
    std::fs::write(&p, "current_a,force_n\n0.1,0.5\n100000,1.0\n").unwrap();
    expect(
        &stiffact(&[
            "check-force",
            &prototype(),
            "--measured",
            p.to_str().unwrap(),
        ]),
        2,
        &["m.csv", "line 3", "current_a"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_map_with_wrong_table_sizes_names_the_flag_and_file() {
    let dir = scratch("map");
    let p = dir.join("map.json");
    std::fs::write(
        &p,
        r#"{"gaps_m":[5e-5,1e-4],"currents_a":[0.0,0.1],"force_n":[0.0,1.0,2.0],"flux_linkage_wb":[0.0,1e-4,2e-4,3e-4]}"#,
    )
    .unwrap();
    expect(
        &stiffact(&["mechanics", &prototype(), "--map", p.to_str().unwrap()]),
        2,
        &["--map", "map.json"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_gap_of_1e_9_um_and_an_extent_of_1e12_mm_name_their_fields() {
    let dir = scratch("gapext");
    let g = edited(&dir, "p.toml", &[("min_um = 10.0", "min_um = 1e-9")]);
    expect(&stiffact(&["mesh", &g]), 2, &["gap.min_um", "roughness"]);
    let g = edited(&dir, "p.toml", &[("extent_mm = 60.0", "extent_mm = 1e12")]);
    expect(
        &stiffact(&["mesh", &g]),
        2,
        &["outer.extent_mm", "units mistake"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// Computed failures: exit 1 naming the stage and the material, region or quantity involved

/// The prototype with its steel replaced by `odd`, a valid B-H table whose permeability
/// collapses from mu_r ~ 1.2e6 to ~ mu0 at 1.5 T, on a coarse linear mesh.
fn odd_steel(dir: &Path) -> String {
    let text = std::fs::read_to_string(prototype())
        .unwrap()
        .replace("material = \"S15C\"", "material = \"odd\"");
    let p = dir.join("odd.toml");
    std::fs::write(
        &p,
        format!(
            "{text}\n[materials.odd]\nbh = [[0, 0], [1, 1.5], [1e5, 1.63]]\n\
             [design]\nmesh_scale = 2.5\nelement_order = \"linear\"\n"
        ),
    )
    .unwrap();
    p.display().to_string()
}

#[test]
fn a_newton_failure_names_gap_current_residual_region_and_the_b_h_table() {
    // Before: "magnetic solver: Newton did not converge after 40 steps (iteration limit):
    // relative residual 7.659925976853373e-4, relative update 3.856788150203498e-4".
    let dir = scratch("newton");
    let g = odd_steel(&dir);
    let o = stiffact(&[
        "solve",
        &g,
        "--gap-um",
        "62.4",
        "--current-a",
        "1",
        "--mesh-scale",
        "2.5",
        // quadratic elements, as the solve of this case ran before `solve` took the file's
        // [design] element_order (linear converges here)
        "--order",
        "quadratic",
    ]);
    let err = expect(
        &o,
        1,
        &[
            "magnetic solver",
            "gap 62.4000 um",
            "current 1 A",
            "Newton did not converge",
            "relative residual",
            "largest residual in region",
            "(odd)",
            "beyond its B-H table",
            "last point 1.630 T",
        ],
    );
    assert!(!err.contains("7.659925976853373e-4"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unstable_servo_loop_names_the_loop_and_its_gain() {
    let o = stiffact(&["servo", "--k-estimator", "50"]);
    expect(
        &o,
        1,
        &[
            "servo",
            "dual-stage loop at f1 = 90 Hz",
            "K = 50",
            "unstable",
        ],
    );
}

#[test]
fn a_map_that_does_not_cover_the_travel_names_the_flag_and_the_gaps() {
    // Before: exit 1, "magnetic map: gaps [1e-4, 2e-4] m do not cover the travel ...".
    let dir = scratch("mapcover");
    let p = dir.join("map.json");
    std::fs::write(
        &p,
        r#"{"gaps_m":[1e-4,2e-4],"currents_a":[0.0,1.0],"force_n":[0.0,1.0,0.0,0.5],"flux_linkage_wb":[0.0,1e-3,0.0,5e-4]}"#,
    )
    .unwrap();
    expect(
        &stiffact(&["mechanics", &prototype(), "--map", p.to_str().unwrap()]),
        2,
        &[
            "--map",
            "map.json",
            "do not cover",
            "12.4000 um",
            "100.0000 to 200.0000 um",
        ],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_without_a_magnetic_plate_is_bad_input_naming_the_file() {
    // Before: exit 1, "magnetic solver: p.toml: no moving magnetic region (plate)".
    let dir = scratch("noplate");
    let g = edited(
        &dir,
        "p.toml",
        &[(
            "name = \"plate\"                          # moving plate, S15C, 0.7 thick (assumed)\nmaterial = \"S15C\"",
            "name = \"plate\"\nmaterial = \"aluminium\"",
        )],
    );
    expect(
        &stiffact(&[
            "solve",
            &g,
            "--gap-um",
            "62.4",
            "--current-a",
            "0.1",
            "--mesh-scale",
            "4",
        ]),
        2,
        &["p.toml", "(plate)", "moving", "magnetic"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fit_and_target_counts_are_capped() {
    let g = prototype();
    let mut args = vec!["calibrate", &g, "--target", "spring_k_n_per_m=5000"];
    for _ in 0..21 {
        args.extend(["--fit", "spring.arm_width_mm=1.0:2.0"]);
    }
    expect(
        &stiffact(&args),
        2,
        &["--fit", "21 parameters", "at most 20"],
    );
    let mut args = vec!["check-force", &g, "--measured", "no-such.csv"];
    for _ in 0..21 {
        args.extend(["--fit", "spring.arm_width_mm"]);
    }
    expect(&stiffact(&args), 2, &["--fit", "at most 20"]);
}

// ---------------------------------------------------------------------------------------------
// Caps of the [drive] and [spring] counts and sizes (exit 2 before any FEM)

#[test]
fn drive_values_that_would_exhaust_the_transient_are_refused_naming_the_key() {
    let dir = scratch("drive");
    for (from, to, needles) in [
        (
            "sine_frequency_hz = 50.0",
            "sine_frequency_hz = 1e-6",
            ["drive", "sine_frequency_hz", "[1, 1e5] Hz"],
        ),
        (
            "sine_frequency_hz = 50.0",
            "sine_frequency_hz = 1e9",
            ["drive", "sine_frequency_hz", "rigid plate"],
        ),
        (
            "supply_voltage_v = 5.0",
            "supply_voltage_v = 1e6",
            ["drive", "supply_voltage_v", "(0, 1000] V"],
        ),
        (
            "sine_frequency_hz = 50.0",
            "sine_frequency_hz = 50.0\nhold_ms = 1e9",
            ["drive", "hold_ms", "(0, 1000] ms"],
        ),
    ] {
        let g = edited(&dir, "p.toml", &[(from, to)]);
        expect(&stiffact(&["mechanics", &g]), 2, &needles);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn spring_counts_are_capped_by_the_dense_frame_models_size() {
    let dir = scratch("frame");
    let g = edited(&dir, "p.toml", &[("arms = 4 ", "arms = 1e9 ")]);
    expect(
        &stiffact(&["mechanics", &g]),
        2,
        &["spring", "arms", "2-64"],
    );
    // 1000 elements per segment is inside its own range, but 4 arms x 1000 nodes make a dense
    // frame stiffness of 24006^2 entries (2 x 4.6 GB).
    let g = edited(
        &dir,
        "p.toml",
        &[("elements_per_segment = 6", "elements_per_segment = 1000")],
    );
    expect(
        &stiffact(&["mechanics", &g]),
        2,
        &[
            "elements_per_segment",
            "4000 nodes",
            "above 1000",
            "9.22 GB",
        ],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_lines_outside_the_domain_or_with_too_many_points_are_refused() {
    let dir = scratch("lines");
    let line = |from: &str, to: &str, points: &str| {
        let text = std::fs::read_to_string(prototype()).unwrap();
        let p = dir.join("l.toml");
        std::fs::write(
            &p,
            format!(
                "{text}\n[[report.lines]]\nname = \"pole\"\nfrom_mm = {from}\nto_mm = {to}\npoints = {points}\n"
            ),
        )
        .unwrap();
        p.display().to_string()
    };
    let g = line("[1.2, 3.0]", "[70.0, 3.0]", "11");
    expect(
        &stiffact(&["mechanics", &g]),
        2,
        &[
            "l.toml",
            "report.lines[0].to_mm",
            "outside the domain",
            "outer.extent_mm",
        ],
    );
    let g = line("[1.2, 3.0]", "[2.6, 3.0]", "1000000");
    expect(
        &stiffact(&["mechanics", &g]),
        2,
        &["report.lines[0].points", "2 to 2000"],
    );
    let g = line("[1.2, 3.0]", "[2.6, 3.0]", "11");
    let text = std::fs::read_to_string(&g)
        .unwrap()
        .replace("name = \"pole\"", "name = \"a b\"");
    std::fs::write(&g, text).unwrap();
    expect(&stiffact(&["mechanics", &g]), 2, &["report.lines[0].name"]);
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// Fuzz: whatever the arguments, a user's directory given as --out (without --force) is
// refused or the argument is, with exit 2, before any computation, and nothing is touched.

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    const HOSTILE: &[&str] = &[
        "NaN", "inf", "-inf", "-1", "0", "1e300", "-1e-300", "abc", "", "1,2,NaN", "0.1", "80",
        "1e5", "--", "-0",
    ];

    fn command() -> impl Strategy<Value = (&'static str, &'static str)> {
        prop::sample::select(vec![
            ("servo", "--f1"),
            ("servo", "--zeta-free"),
            ("servo", "--zeta-engaged"),
            ("servo", "--k-estimator"),
            ("solve", "--current-a"),
            ("solve", "--gap-um"),
            ("solve", "--mesh-scale"),
            ("sweep", "--currents-a"),
            ("sweep", "--gaps-um"),
            ("mesh", "--refine"),
            ("mesh", "--gap-um"),
            ("mechanics", "--current-a"),
            ("mechanics", "--gaps"),
            ("mechanics", "--currents"),
            ("mechanics", "--mesh-scale"),
            ("check-force", "--mesh-scale"),
            ("study", "--monte-carlo"),
            ("study", "--vary"),
            ("design", "--out"),
        ])
    }

    proptest! {
        // A fixed seed: the same 24 cases on every run (a failure reproduces).
        #![proptest_config(ProptestConfig {
            cases: 24,
            failure_persistence: None,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x0571_7ac7),
            ..ProptestConfig::default()
        })]
        #[test]
        fn hostile_arguments_exit_2_and_touch_no_user_file(
            (cmd, flag) in command(),
            value in prop::sample::select(HOSTILE.to_vec()),
        ) {
            let dir = scratch("fuzz");
            let d = users_dir(&dir);
            let g = prototype();
            let ds = d.to_str().unwrap();
            let mut args: Vec<&str> = vec![cmd];
            if cmd != "servo" {
                args.push(&g);
            }
            // Required flags, valid, then the hostile one (clap takes the last value).
            match cmd {
                "solve" => args.extend(["--gap-um", "80", "--current-a", "0.1"]),
                "sweep" => args.extend(["--gaps-um", "80", "--currents-a", "0.1"]),
                "check-force" => args.extend(["--measured", "no-such.csv"]),
                "study" => args.extend(["--vary", "spring.thickness_mm=0.05:0.06:2"]),
                _ => {}
            }
            let hostile = format!("{flag}={value}");
            if flag != "--out" {
                args.push(&hostile);
                args.extend(["--out", ds]);
            } else {
                // --out given twice, the hostile value attached (`--out=-inf`, so clap does not
                // read it as flags): clap refuses, or the last (the user's) is used.
                args.push(&hostile);
                args.extend(["--out", ds]);
            }
            let out = stiffact(&args);
            let err = String::from_utf8_lossy(&out.stderr).into_owned();
            prop_assert_eq!(out.status.code(), Some(2), "{:?}: {}", args, err);
            prop_assert!(!err.contains("panicked"), "{}", err);
            // Every refusal names its culprit: the hostile flag, or (a value it accepts) --out
            // or check-force's missing measured file.
            prop_assert!(
                err.contains(flag) || err.contains("--out") || err.contains("no-such.csv"),
                "{:?}: the message names neither {} nor --out: {}", args, flag, err
            );
            assert_users_files_intact(&d);
            prop_assert_eq!(
                listing(&dir),
                vec!["d/", "d/notes.txt", "d/thesis/", "d/thesis/ch1.tex"]
            );
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}
