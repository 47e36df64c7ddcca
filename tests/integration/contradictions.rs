//! Inputs far outside their range or contradicting another input, each refused with exit 2
//! before any computation, naming the flag or the record and the problem in a readable form: a
//! gap flag of 1e308 um, a drive switched off after the run's end, a study axis given twice or
//! of N equal values, a merged Pareto point that is not what its index makes it, a whole
//! number moved by an optimiser's step, a study grid value outside its path's limits, a merged
//! study point whose values are not its grid's.

use super::hostile::expect;
use super::hostile_cases::{evaluated, merge_fronts, shard_dir, study_json};
use super::util::{scratch, stiffact};

#[test]
fn a_gap_flag_far_outside_the_range_is_named_in_shortest_form() {
    for cmd in [
        &[
            "mesh",
            "geometries/prototype.toml",
            "--start",
            "--gap-um",
            "1e308",
        ][..],
        &[
            "solve",
            "geometries/prototype.toml",
            "--gap-um",
            "1e308",
            "--current-a",
            "0.1",
        ],
    ] {
        let err = expect(
            &stiffact(cmd),
            2,
            &[
                "--gap-um",
                "gap 1e308 um is outside the declared range [10, 200] um",
                "gap.min_um .. gap.max_um",
            ],
        );
        assert!(
            err.len() < 300,
            "{cmd:?}: the message is {} bytes: {err}",
            err.len()
        );
    }
    expect(
        &stiffact(&[
            "mesh",
            "geometries/prototype.toml",
            "--start",
            "--gap-um",
            "300",
        ]),
        2,
        &["gap 300 um is outside the declared range [10, 200] um"],
    );
}

#[test]
fn an_off_time_after_the_end_time_is_refused_naming_both_flags() {
    let args = |off: &'static str| {
        [
            "transient",
            "geometries/prototype.toml",
            "--current-a",
            "0.1",
            "--no-adapt",
            "--t-end-ms",
            "0.5",
            "--off-ms",
            off,
        ]
    };
    let t0 = std::time::Instant::now();
    expect(
        &stiffact(&args("0.7")),
        2,
        &[
            "--off-ms",
            "0.7 ms is after the end time 0.5 ms",
            "--t-end-ms",
        ],
    );
    assert!(t0.elapsed().as_secs_f64() < 5.0, "refused before the run");
    // switching off at the end time itself is a run
    let o = stiffact(&args("0.5"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_path_varied_twice_in_a_study_is_refused_before_any_point() {
    let dir = scratch("contradictions-vary-twice");
    let out = dir.join("study");
    let o = stiffact(&[
        "study",
        "geometries/prototype.toml",
        "--vary",
        "spring.arm_width_mm=0.8:1.8:2",
        "--vary",
        "gap.nominal_um=50:80:2",
        "--vary",
        "spring.arm_width_mm=1.0:1.2:2",
        "--out",
        out.to_str().unwrap(),
    ]);
    expect(
        &o,
        2,
        &["--vary spring.arm_width_mm", "given in two --vary flags"],
    );
    assert!(!out.exists(), "nothing written");
}

#[test]
fn a_study_axis_of_n_equal_values_is_refused() {
    let dir = scratch("contradictions-equal-axis");
    let out = dir.join("study");
    let o = stiffact(&[
        "study",
        "geometries/prototype.toml",
        "--vary",
        "spring.arm_width_mm=0.8:0.8:3",
        "--out",
        out.to_str().unwrap(),
    ]);
    expect(
        &o,
        2,
        &[
            "--vary spring.arm_width_mm=0.8:0.8:3",
            "N = 3 needs FROM != TO",
        ],
    );
    assert!(!out.exists(), "nothing written");
}

/// A name, an edit of shard 1's record and what the refusal says.
type FrontCase = (
    &'static str,
    fn(&mut serde_json::Value),
    &'static [&'static str],
);

#[test]
fn a_merged_pareto_point_must_be_what_its_index_makes_it() {
    // shard 1 holds points 0 (anchor of A) and 2 (anchor of B); shard 2 the epsilon point 1
    let cases: [FrontCase; 5] = [
        (
            "role",
            |j| j["front"]["points"][0]["role"] = "epsilon".into(),
            &["point 0 of 3 is recorded as epsilon", "anchor_a"],
        ),
        (
            "level",
            |j| j["front"]["points"][1]["level"] = 2.04.into(),
            &["point 2 of 3 is recorded as anchor_b at level 2.04"],
        ),
        (
            "start",
            |j| j["front"]["points"][0]["start_from"] = 1.into(),
            &["point 0 of 3 is recorded as started from point 1"],
        ),
        (
            "bounds",
            |j| j["front"]["points"][1]["x"] = serde_json::json!([99.0]),
            &["point 2 of 3 has region.bobbin.rect.1 = 99 outside its bounds [2, 2.6]"],
        ),
        (
            "swapped",
            |j| {
                let p = &mut j["front"]["points"];
                p[0]["role"] = "anchor_b".into();
                p[1]["role"] = "anchor_a".into();
            },
            &["is recorded as anchor_b", "but is the anchor_a"],
        ),
    ];
    for (name, edit, needles) in cases {
        let dir = scratch(&format!("contradictions-front-{name}"));
        let o = merge_fronts(&dir, edit);
        let err = expect(&o, 2, needles);
        assert!(err.contains("pareto.json"), "{name}: {err}");
        assert!(!dir.join("m").exists(), "{name}: merge wrote --out");
    }
    // the records as written merge
    let dir = scratch("contradictions-front-whole");
    let o = merge_fronts(&dir, |_| {});
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_whole_number_moved_with_another_path_is_refused_naming_the_flag() {
    // the second path of PATH,PATH=LO:HI moves by the first one's step: 4 arms would become 4.03
    for (second, needle) in [
        ("spring.arms", "spring.arms is a whole number"),
        (
            "region.coil.coil.turns",
            "region.coil.coil.turns is a whole number",
        ),
    ] {
        let spec = format!("region.bobbin.rect.1,{second}=2.0:2.6");
        let t0 = std::time::Instant::now();
        let o = stiffact(&[
            "optimize",
            "geometries/prototype.toml",
            "--vary",
            &spec,
            "--minimize",
            "magnet_volume_mm3",
            "--max-evaluations",
            "2",
        ]);
        expect(&o, 2, &[&format!("--vary {spec}"), needle, "fractional"]);
        assert!(t0.elapsed().as_secs_f64() < 2.0, "refused before any solve");
    }
}

#[test]
fn a_study_grid_value_outside_the_paths_limits_is_refused_naming_the_flag() {
    let dir = scratch("contradictions-grid-limits");
    let out = dir.join("study");
    for (spec, needle) in [
        (
            "spring.arms=2:5:3",
            "spring.arms: 3.5 is not a whole number",
        ),
        (
            "spring.arm_width_mm=0.001:1:2",
            "spring.arm_width_mm: 0.001 mm is outside [0.01, 100] mm",
        ),
    ] {
        let o = stiffact(&[
            "study",
            "geometries/prototype.toml",
            "--vary",
            spec,
            "--out",
            out.to_str().unwrap(),
        ]);
        expect(&o, 2, &[&format!("--vary {spec}"), needle]);
        assert!(!out.exists(), "{spec}: nothing written");
    }
}

#[test]
fn a_merged_study_point_off_its_grid_value_is_refused_naming_the_shard() {
    let dir = scratch("contradictions-off-grid");
    // the 2-point grid spring.thickness_mm = 0.05, 0.06: point 1 recorded at 0.99
    let off = evaluated(1).replacen("[0.06]", "[0.99]", 1);
    assert_ne!(off, evaluated(1));
    let a = shard_dir(
        &dir,
        "a",
        &study_json(r#"{"index": 1, "count": 2}"#, 2, &[evaluated(0)]),
    );
    let b = shard_dir(
        &dir,
        "b",
        &study_json(r#"{"index": 2, "count": 2}"#, 2, &[off]),
    );
    let m = dir.join("m");
    let args = ["merge", a.to_str().unwrap(), b.to_str().unwrap(), "--out"];
    let o = stiffact(&[&args[..], &[m.to_str().unwrap()]].concat());
    expect(
        &o,
        2,
        &[
            b.to_str().unwrap(),
            "study.json: point 1 records the values [0.99], but the grid of \"vary\" has [0.06]",
        ],
    );
    assert!(!m.exists(), "nothing written");
}
