//! Integration tests: the binary's exit codes and messages.

use super::util::{files_below, scratch, stiffact};

/// Invocations refused before any work: (arguments, what stderr must name). Each exits 2
/// without a panic.
const REFUSED: &[(&[&str], &[&str])] = &[
    (&["frobnicate"], &["frobnicate"]),
    (&["design", "no/such/file.toml"], &["no/such/file.toml"]),
    (
        &[
            "study",
            "geometries/prototype.toml",
            "--vary",
            "spring.arm_width_mm=1:2",
        ],
        &["--vary", "FROM:TO:N"],
    ),
    (&["servo", "--f1", "0"], &["--f1"]),
    (&["servo", "--f1", "-90"], &["--f1"]),
    (&["servo", "--f1", "nan"], &["--f1"]),
    (&["servo", "--f1", "inf"], &["--f1"]),
    (&["servo", "--loop", "triple"], &["--loop", "triple"]),
    (&["servo", "--zeta-engaged", "-1"], &["--zeta-engaged"]),
    (
        &[
            "servo",
            "--spectrum-free",
            "/nonexistent/free.csv",
            "--spectrum-engaged",
            "/nonexistent/eng.csv",
        ],
        &["/nonexistent/free.csv"],
    ),
];

#[test]
fn refused_invocations_exit_2_naming_the_culprit() {
    for (args, needles) in REFUSED {
        let out = stiffact(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: stderr: {err}");
        for n in *needles {
            assert!(err.contains(n), "{args:?}: stderr lacks {n:?}: {err}");
        }
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

fn assert_readme_names_every_file(dir: &std::path::Path, what: &str) {
    let readme = std::fs::read_to_string(dir.join("README.txt"))
        .unwrap_or_else(|e| panic!("{what}: no README.txt in {}: {e}", dir.display()));
    let files = files_below(dir);
    assert!(files.len() > 2, "{what}: {files:?}");
    for f in files {
        assert!(
            readme.lines().any(|l| l == f),
            "{what}: README.txt does not name {f}:\n{readme}"
        );
    }
}

#[test]
fn every_out_of_solve_mesh_mechanics_and_calibrate_gets_a_readme_naming_each_file() {
    let dir = scratch("readme");
    // the hand-tuned sizes: --mesh-scale 4 of them is the coarse, fast mesh
    let g = super::bundled::hand_tuned_file("prototype.toml", &dir.join("in"));
    let g = g.to_str().unwrap();
    let runs: Vec<(&str, Vec<&str>)> = vec![
        (
            "solve",
            vec![
                "solve",
                g,
                "--gap-um",
                "62.4",
                "--current-a",
                "0.1",
                "--mesh-scale",
                "4",
            ],
        ),
        ("mesh", vec!["mesh", g]),
        ("mechanics", vec!["mechanics", g, "--mesh-scale", "4"]),
        (
            "calibrate",
            vec![
                "calibrate",
                g,
                "--target",
                "spring_k_n_per_m=5000",
                "--fit",
                "spring.arm_width_mm=1.0:2.0",
            ],
        ),
    ];
    for (name, mut args) in runs {
        let out = dir.join(name);
        let o = out.to_str().unwrap().to_string();
        args.extend(["--out", &o]);
        let r = stiffact(&args);
        assert_eq!(
            r.status.code(),
            Some(0),
            "{name}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        assert_readme_names_every_file(&out, name);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_calibration_that_stops_at_a_bound_says_which_bound_in_text_and_json() {
    // 5000 N/m needs an arm width of 1.42 mm: with the range 1.45..2.0 the fit stops on 1.45.
    let args = [
        "calibrate",
        "geometries/prototype.toml",
        "--target",
        "spring_k_n_per_m=5000",
        "--fit",
        "spring.arm_width_mm=1.45:2.0",
    ];
    // The fit misses the target by ~200 sigma: a failure (exit 1, nothing written) that
    // still prints the table and names the target and the bound that held the parameter.
    let o = stiffact(&args);
    let text = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{text}{err}");
    assert!(
        err.contains("spring_k_n_per_m=5000") && err.contains("missed by"),
        "{err}"
    );
    assert!(
        err.contains("spring.arm_width_mm = 1.45 on its bound"),
        "{err}"
    );
    let row = text
        .lines()
        .find(|l| l.starts_with("spring.arm_width_mm"))
        .unwrap_or_else(|| panic!("no parameter row: {text}"));
    assert!(row.contains("hit lower bound"), "{row}");
    let mut json_args = args.to_vec();
    json_args.push("--json");
    let o = stiffact(&json_args);
    let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(c["params"][0]["bound_hit"], "hit lower bound");
    let w: Vec<String> = c["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert!(
        w.iter()
            .any(|w| w.contains("spring.arm_width_mm hit its lower bound 1.45")),
        "{w:?}"
    );
}

#[test]
fn a_line_given_in_the_file_is_plotted_and_tabulated_and_verdicts_read_as_decimals() {
    let dir = scratch("report-lines");
    let text = super::bundled::hand_tuned_text("prototype.toml");
    // A radial line through the plate 0.3 mm above the gap (z = 3.2 mm + g + 0.3 mm at the
    // rest gap 62.4 um), 31 samples.
    let g = dir.join("p.toml");
    std::fs::write(
        &g,
        format!(
            "{text}\n[design]\nmesh_scale = 4.0\nelement_order = \"linear\"\n\n\
             [[report.lines]]\nname = \"plate-mid\"\nfrom_mm = [1.5, 3.5624]\nto_mm = [7.0, 3.5624]\npoints = 31\n"
        ),
    )
    .unwrap();
    let out = dir.join("o");
    let r = stiffact(&[
        "design",
        g.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&r.stdout).into_owned();
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let files = files_below(&out);
    let csv = files
        .iter()
        .find(|f| f.ends_with("b_line_plate-mid_rest_gap.csv"))
        .unwrap_or_else(|| panic!("no CSV of the line: {files:?}"));
    let table = std::fs::read_to_string(out.join(csv)).unwrap();
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 31);
    for row in &rows {
        let (br, bz, b): (f64, f64, f64) = (
            row[col("b_r_t")].parse().unwrap(),
            row[col("b_z_t")].parse().unwrap(),
            row[col("b_abs_t")].parse().unwrap(),
        );
        assert!((br.hypot(bz) - b).abs() <= 1e-12 * b.max(1.0));
        assert_eq!(row[col("region")], "plate");
    }
    // Inside the plate, above the pole, the field is well above the air gap's.
    let bmax = rows
        .iter()
        .map(|r| r[col("b_abs_t")].parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    assert!(bmax > 0.05, "|B| in the plate {bmax} T");
    assert!(
        files.iter().any(|f| f.ends_with("b_line_plate-mid.svg")),
        "{files:?}"
    );
    let readme = std::fs::read_to_string(out.join("README.txt")).unwrap();
    assert!(readme.contains(csv.as_str()), "{readme}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("B along the line &#39;plate-mid&#39;")
            || html.contains("B along the line 'plate-mid'")
    );
    // Verdicts for people: no exponent notation such as 1.3019e1 in the requirement rows.
    let req: Vec<&str> = stdout
        .lines()
        .skip_while(|l| !l.contains("requirements:"))
        .skip(1)
        .take_while(|l| l.starts_with("    "))
        .collect();
    assert!(req.len() >= 5, "{stdout}");
    for l in &req {
        // no digit followed by an exponent (1.3019e1, 6.476e-4)
        let b = l.as_bytes();
        let exponent = b.windows(2).any(|w| w[0].is_ascii_digit() && w[1] == b'e');
        assert!(!exponent, "{l}");
    }
    // times under a second read in ms (the operating time: 0.6 ms, not 6e-4 s)
    let op = req
        .iter()
        .find(|l| l.contains("operating time"))
        .expect("an operating-time row");
    assert!(op.contains(" ms "), "{op}");
    let _ = std::fs::remove_dir_all(&dir);
}
