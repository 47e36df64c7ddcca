//! Integration tests: the design loop end to end, studies, the force check, and the
//! validation suite.

use super::bundled::coarse_prototype;
use super::util::{command, files_below, json_stdout, scratch, stiffact};
use std::path::Path;

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Every stage's validation cases, what `stiffact validate` runs (`validation::run_all`: the
/// stages in parallel). This is the one place `cargo test` runs them; at least as many per
/// stage as there are today, so a case that disappears fails too.
#[test]
fn every_validation_case_of_every_stage_passes() {
    let providers = stiffact::validation::providers();
    let stages: Vec<&str> = providers.iter().map(|p| p.stage).collect();
    assert_eq!(stages, ["mesh", "fem", "mechanics", "servo", "design"]);
    let results: Vec<(&str, Vec<stiffact::validation::CaseResult>)> = std::thread::scope(|s| {
        let running: Vec<_> = providers
            .iter()
            .map(|p| (p.stage, s.spawn(p.cases)))
            .collect();
        running
            .into_iter()
            .map(|(stage, h)| (stage, h.join().expect("a validation stage panicked")))
            .collect()
    });
    let mut problems = Vec::new();
    for (stage, rows) in &results {
        let at_least = match *stage {
            "mesh" => 9,
            "fem" => 7,
            "mechanics" => 8,
            "servo" => 26,
            "design" => 3,
            other => panic!("stage {other}: add its case count here"),
        };
        if rows.len() < at_least {
            problems.push(format!(
                "{stage}: {} cases, expected at least {at_least}",
                rows.len()
            ));
        }
        if rows.iter().any(|r| !r.pass) {
            problems.push(format!(
                "{stage}: failed cases\n{}",
                stiffact::validation::format_table(rows)
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn design_report_is_complete_and_independent_of_thread_count() {
    let dir = scratch("design");
    let geom = coarse_prototype(&dir, "");
    let mut reports = Vec::new();
    for threads in [1, 2] {
        let out = dir.join(format!("out{threads}"));
        let o = command(&[
            "design",
            geom.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .unwrap();
        assert!(
            o.status.success(),
            "stderr: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(stdout.contains("new first resonance f1"), "{stdout}");
        let html = std::fs::read_to_string(out.join("report.html")).unwrap();
        // Every plot embedded: mesh, 5 sweep plots, field, 2 mechanics, 7 servo figures; the
        // line plots as inline SVG, the mesh and field pictures as PNG data URIs.
        check_embedded_figures(&html, &out);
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
        assert_eq!(r["format_version"], 2);
        if threads == 1 {
            csvs_load_by_fixed_column_names(&out, &r);
        }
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
}

/// Reads a CSV file with the `csv` crate into (header, rows of strings).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect();
    (header, rows)
}

/// The column `name` of a CSV file as numbers (empty cells are NaN); panics if absent.
fn column(path: &Path, name: &str) -> Vec<f64> {
    let (h, rows) = read_csv(path);
    let i = h
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("{}: no column {name} in {h:?}", path.display()));
    rows.iter()
        .map(|r| {
            if r[i].is_empty() {
                f64::NAN
            } else {
                r[i].parse().unwrap_or_else(|_| {
                    panic!("{}: {name} {:?} is not a number", path.display(), r[i])
                })
            }
        })
        .collect()
}

/// A design run's CSVs load by fixed column names (what a pandas script would do), their
/// values agree with report.json, no header holds a computed number, every number reads back,
/// and README.txt names every file written.
fn csvs_load_by_fixed_column_names(out: &Path, report: &serde_json::Value) {
    let sweep = out.join("magnetics_sweep.csv");
    let gaps = column(&sweep, "gap_um");
    let json_gaps: Vec<f64> = report["magnetics"]["gaps_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g.as_f64().unwrap() * 1e6)
        .collect();
    for g in &json_gaps {
        assert!(
            gaps.iter().any(|x| (x - g).abs() <= 1e-9 * g),
            "gap {g} um not in the CSV"
        );
    }
    assert!(column(&sweep, "force_n").iter().all(|f| f.is_finite()));
    assert!(column(&sweep, "current_a").iter().all(|f| f.is_finite()));
    let f1 = column(&out.join("servo/fig5_dsa_open_loop.csv"), "f1_hz");
    let design_f1 = report["f1_hz"].as_f64().unwrap();
    assert!(
        f1.contains(&design_f1),
        "the design's f1 is a value of the f1_hz column"
    );
    let m = out.join("servo/margins.csv");
    assert!(column(&m, "gain_margin_db")[0].is_finite());
    let req = out.join("requirements.csv");
    let limits = column(&req, "limit");
    assert_eq!(
        limits.len(),
        report["requirements"].as_array().unwrap().len()
    );
    let readme = std::fs::read_to_string(out.join("README.txt")).unwrap();
    for rel in files_below(out) {
        let entry = out.join(&rel);
        assert!(
            readme.contains(&rel) || rel.starts_with("servo/README"),
            "README.txt does not name {rel}"
        );
        if rel.ends_with(".csv") {
            let (h, rows) = read_csv(&entry);
            for c in &h {
                assert!(
                    !c.contains(' ') && !c.contains('=') && c.parse::<f64>().is_err(),
                    "{rel}: header {c:?} is not a fixed name"
                );
                assert!(
                    readme.contains(c.as_str()),
                    "README.txt does not list column {c} of {rel}"
                );
            }
            for r in rows.iter().take(50) {
                for cell in r.iter().filter(|c| c.parse::<f64>().is_ok()) {
                    assert!(
                        !cell.ends_with("e0") && cell.len() < 30,
                        "{rel}: odd number {cell:?}"
                    );
                }
            }
        }
    }
}

/// Standard base64 (RFC 4648) decoding, written here independently of the encoder under test.
fn base64_decode(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {:?}", c as char),
    };
    let body = text.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(body.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0);
    for &c in body {
        acc = acc << 6 | value(c) as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    out
}

/// The report's figures: at least 16, the line plots as inline SVG and exactly the mesh,
/// field and eddy-current pictures as PNG data URIs that decode to whole PNG images, each linked to its SVG file
/// beside the report; every `src` is a data URI (the file stands alone). Returns the PNGs.
fn check_embedded_figures(html: &str, out: &Path) -> Vec<Vec<u8>> {
    let figures = html.matches("<figure>").count();
    let svgs = html.matches("<svg").count();
    assert!(figures >= 16 && svgs >= 14, "{figures} figures, {svgs} svg");
    assert_eq!(
        html.matches(" src=").count(),
        html.matches(" src=\"data:image/png;base64,").count(),
        "a src that is not an embedded PNG"
    );
    let mut pngs = Vec::new();
    for part in html.split("src=\"data:image/png;base64,").skip(1) {
        let b64 = &part[..part.find('"').expect("closing quote")];
        let png = base64_decode(b64);
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        let mut reader = png::Decoder::new(png.as_slice())
            .read_info()
            .expect("PNG header");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("PNG image data");
        assert!(info.width >= 800 && info.height >= 300, "{info:?}");
        pngs.push(png);
    }
    assert_eq!(
        pngs.len(),
        4,
        "mesh and field pictures (rest and contact gap) and the eddy-current density picture \
         (transient section) as PNG"
    );
    for stem in ["mesh", "field", "field_contact", "transient_eddy_current"] {
        assert!(html.contains(&format!("<a href=\"plots/{stem}.svg\"><img ")));
        let svg = std::fs::read_to_string(out.join(format!("plots/{stem}.svg"))).unwrap();
        // the mesh is drawn as polygons; a field's colour is a per-pixel raster embedded as a
        // PNG <image> under the vector outlines and flux lines
        let drawn = if stem == "mesh" {
            svg.contains("<polygon")
        } else {
            svg.contains("<image") && svg.contains("<polyline")
        };
        assert!(svg.contains("<svg") && drawn, "{stem}.svg");
        let png = std::fs::read(out.join(format!("plots/{stem}.png"))).unwrap();
        assert!(
            pngs.contains(&png),
            "embedded {stem} PNG is not plots/{stem}.png"
        );
    }
    pngs
}

/// The report of the bundled prototype (full mesh, 55k nodes) is what gets emailed: it must stay
/// small and self-contained. Measured 1.04 MB (validation/design.md, section on the report
/// size); the inline-SVG form was 6.1 MB, its mesh picture alone 3.4 MB and the field picture
/// 2.1 MB. The 1.5 MB limit leaves 45 % for growth (more plots, a finer mesh changes only the
/// PNGs' compressibility) and catches a return to SVG for either big picture.
#[test]
fn prototype_report_is_small_and_self_contained() {
    let dir = scratch("size");
    let out = dir.join("out");
    let o = stiffact(&[
        "design",
        "geometries/prototype.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    const LIMIT: usize = 1_500_000;
    assert!(html.len() < LIMIT, "report.html is {} bytes", html.len());
    check_embedded_figures(&html, &out);
    // No NaN in the text (the base64 payloads may spell it by chance).
    let text: String = html
        .split("data:image/png;base64,")
        .enumerate()
        .map(|(i, p)| {
            if i == 0 {
                p
            } else {
                &p[p.find('"').unwrap()..]
            }
        })
        .collect();
    assert!(!text.contains("NaN"), "NaN in report.html");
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
    let o = stiffact(&[
        "design",
        geom.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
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
}

#[test]
fn study_over_spring_arm_width_shows_the_stroke_versus_current_trade_off() {
    let dir = scratch("study");
    let geom = coarse_prototype(&dir, "");
    let out = dir.join("study");
    let pts = json_stdout(&[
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
        .map(|p| {
            assert_eq!(p["status"], "evaluated", "{p}");
            &p["row"]
        })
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
}

#[test]
fn check_force_reports_the_error_against_the_papers_number() {
    let dir = scratch("check");
    let geom = coarse_prototype(&dir, "");
    let r = json_stdout(&[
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
}

#[test]
fn monte_carlo_tolerance_study_gives_distributions() {
    let dir = scratch("mc");
    let geom = coarse_prototype(&dir, "");
    let out = dir.join("mc");
    let d = json_stdout(&[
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
    let names: Vec<&str> = d["distributions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["quantity"].as_str().unwrap())
        .collect();
    assert!(
        names.contains(&"contact_force_n") && names.contains(&"f1_hz"),
        "{names:?}"
    );
    for x in d["distributions"].as_array().unwrap() {
        let (p05, p50, p95) = (
            x["p05"].as_f64().unwrap(),
            x["p50"].as_f64().unwrap(),
            x["p95"].as_f64().unwrap(),
        );
        assert!(p05 <= p50 && p50 <= p95, "{x}");
    }
    assert_eq!(d["yield"]["samples"], 4, "{d}");
    let csv = std::fs::read_to_string(out.join("monte_carlo.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
}
