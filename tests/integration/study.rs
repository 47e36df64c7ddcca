//! Studies: a split into shards merges into the same bytes as one run, and a study that varies
//! only mechanical values reuses the magnetic map without changing any number.

use super::bundled::coarse_prototype;
use super::util::{scratch, stiffact, success};
use std::path::Path;

#[test]
fn a_study_split_into_shards_and_merged_gives_the_same_bytes_as_one_run() {
    let dir = scratch("shards");
    let geom = coarse_prototype(&dir, "");
    let g = geom.to_str().unwrap();
    let out = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let study = [
        "study",
        g,
        "--vary",
        "spring.arm_width_mm=0.5:1.5:3",
        "--monte-carlo",
        "3",
        "--seed",
        "5",
    ];
    let run = |o: &str, shard: Option<&str>| {
        let mut a: Vec<&str> = study.to_vec();
        a.extend(["--out", o]);
        if let Some(s) = shard {
            a.extend(["--shard", s]);
        }
        success(&a);
    };
    let (whole, s1, s2, s3, merged) =
        (out("whole"), out("s1"), out("s2"), out("s3"), out("merged"));
    run(&whole, None);
    run(&s2, Some("2/2"));
    run(&s1, Some("1/2"));
    success(&["merge", &s2, &s1, "--out", &merged]);
    let points = |d: &str| {
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(Path::new(d).join("study.json")).unwrap())
                .unwrap();
        v["points"].as_array().unwrap().len()
    };
    assert_eq!((points(&s1), points(&s2), points(&whole)), (2, 1, 3));
    for f in [
        "study.json",
        "study.csv",
        "pareto.svg",
        "monte_carlo.json",
        "monte_carlo.csv",
    ] {
        let a = std::fs::read(Path::new(&whole).join(f)).unwrap();
        let b = std::fs::read(Path::new(&merged).join(f)).unwrap();
        assert!(a == b, "{f} of the merged shards differs from one run's");
    }
    // A shard missing, a shard of another split, and a shard of another study are refused.
    let refused = |args: &[&str], says: &str| {
        let o = stiffact(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    };
    refused(&["merge", &s1, "--out", &out("m1")], "shards missing: 2/2");
    refused(
        &["merge", &s1, &whole, "--out", &out("m2")],
        "of a 1-way split",
    );
    // The same grid with a Monte Carlo study of another seed: its shard 2/2 does not merge
    // with shard 1/2 above (whether its one sample passes or not, its outputs are written).
    let mut other: Vec<&str> = study[..6].to_vec();
    other.extend(["--seed", "8", "--out", &s3, "--shard", "2/2"]);
    let _ = stiffact(&other);
    assert!(Path::new(&s3).join("monte_carlo.json").is_file());
    refused(
        &["merge", &s1, &s3, "--out", &out("m3")],
        "a different study",
    );
    assert!(!Path::new(&out("m3")).exists(), "a refused merge wrote m3");
}

#[test]
fn a_study_varying_only_mechanics_reuses_the_magnetic_model_and_changes_no_number() {
    use stiffact::design::evaluate::{evaluate, EvalOptions};
    use stiffact::design::input::DesignInput;
    use stiffact::design::model::ModelCache;
    let dir = scratch("reuse");
    let geom = coarse_prototype(&dir, "");
    let text = std::fs::read_to_string(&geom).unwrap();
    let with = |from: &str, to: &str| {
        assert!(text.contains(from), "{from}");
        DesignInput::from_text(&text.replacen(from, to, 1), "p.toml").unwrap()
    };
    let base = DesignInput::from_text(&text, "p.toml").unwrap();
    let stages = |e: &stiffact::design::evaluate::Evaluation| {
        e.timings
            .iter()
            .map(|t| t.stage.clone())
            .collect::<Vec<_>>()
    };
    let cache = ModelCache::new();
    let first = evaluate(&base, b"a", EvalOptions::STUDY, Some(&cache), &|_| {}).unwrap();
    // A spring change (mechanics only): the model is reused ...
    let arm = text
        .lines()
        .find(|l| l.trim_start().starts_with("arm_width_mm"))
        .expect("the prototype states spring.arm_width_mm")
        .to_string();
    let wider = with(&arm, "arm_width_mm = 1.3");
    let reused = evaluate(&wider, b"b", EvalOptions::STUDY, Some(&cache), &|_| {}).unwrap();
    assert!(
        stages(&reused).contains(&"magnetic model (reused)".to_string()),
        "{:?}",
        stages(&reused)
    );
    // ... and gives bitwise the numbers of a fresh evaluation.
    let fresh = evaluate(&wider, b"b", EvalOptions::STUDY, None, &|_| {}).unwrap();
    assert!(stages(&fresh).contains(&"magnetic model".to_string()));
    let summary = |e: &stiffact::design::evaluate::Evaluation| {
        serde_json::to_string(&(&e.summary, &e.magnetics.points)).unwrap()
    };
    assert_eq!(summary(&reused), summary(&fresh));
    assert_ne!(summary(&first), summary(&reused), "the spring change shows");
    // A magnetic change (coil turns) is never served the stale model.
    let more_turns = with("turns = 252", "turns = 260");
    let other = evaluate(&more_turns, b"c", EvalOptions::STUDY, Some(&cache), &|_| {}).unwrap();
    assert!(stages(&other).contains(&"magnetic model".to_string()));
    assert_ne!(
        serde_json::to_string(&other.magnetics.points).unwrap(),
        serde_json::to_string(&first.magnetics.points).unwrap()
    );
}
