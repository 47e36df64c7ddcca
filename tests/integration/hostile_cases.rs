//! Hostile cases by class: nothing lost, no panic, no unbounded allocation, no absurd success,
//! bounded time, clear and consistent exits. Each case runs the binary and returns why it
//! failed; one test per class runs its cases and prints one line per case
//! (`CASE <class> <name> ok|FAILED: why`), so the same table measured against another binary
//! (`STIFFACT_HOSTILE_BIN=/path/to/stiffact cargo test --test integration hostile_cases --
//! --nocapture`) gives its counts per class (validation/hostile.md).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test: `STIFFACT_HOSTILE_BIN` when set, else this build's.
fn bin() -> String {
    std::env::var("STIFFACT_HOSTILE_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_stiffact").into())
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stiffact-cases-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run_in(cwd: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(bin());
    c.args(args)
        .current_dir(cwd)
        .env_remove("STIFFACT_MEMORY_LIMIT_GB")
        .env_remove("RAYON_NUM_THREADS");
    for (k, v) in env {
        c.env(k, v);
    }
    output_within(c)
}

/// The longest a case's command may run, s (`STIFFACT_HOSTILE_TIMEOUT`, default 300): a
/// command still running then is killed and reported with exit code [`TIMED_OUT`].
fn timeout_s() -> f64 {
    std::env::var("STIFFACT_HOSTILE_TIMEOUT")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(300.0)
}

/// The exit code reported for a command killed at the time limit (not one stiffact uses).
const TIMED_OUT: i32 = 124;

/// Runs `c` to its end, or kills it after [`timeout_s`] (then exit code [`TIMED_OUT`]).
fn output_within(mut c: Command) -> Output {
    use std::io::Read;
    let mut child = c
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the stiffact binary runs");
    let (mut so, mut se) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let out = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = so.read_to_end(&mut v);
        v
    });
    let err = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = se.read_to_end(&mut v);
        v
    });
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if t0.elapsed().as_secs_f64() > timeout_s() {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let (stdout, stderr) = (out.join().unwrap(), err.join().unwrap());
    match status {
        Some(status) => Output {
            status,
            stdout,
            stderr,
        },
        None => {
            #[cfg(unix)]
            let status = {
                use std::os::unix::process::ExitStatusExt;
                std::process::ExitStatus::from_raw(TIMED_OUT << 8)
            };
            #[cfg(not(unix))]
            let status = Command::new("false").status().unwrap();
            let mut stderr = stderr;
            stderr.extend_from_slice(
                format!("\n(killed after {} s: timed out)", timeout_s()).as_bytes(),
            );
            Output {
                status,
                stdout,
                stderr,
            }
        }
    }
}

fn run(args: &[&str]) -> Output {
    run_in(&root(), args, &[])
}

type Check = Result<(), String>;

/// The exit code is `code`, stderr holds every needle and no panic.
fn expect(o: &Output, code: i32, needles: &[&str]) -> Check {
    let err = String::from_utf8_lossy(&o.stderr);
    if err.contains("panicked") {
        return Err(format!("panicked: {}", first_line(&err)));
    }
    if o.status.code() != Some(code) {
        return Err(format!(
            "exit {:?}, want {code}: {}",
            o.status.code(),
            first_line(&err)
        ));
    }
    for n in needles {
        if !err.contains(n) {
            return Err(format!("stderr lacks {n:?}: {}", first_line(&err)));
        }
    }
    Ok(())
}

fn first_line(s: &str) -> String {
    s.lines()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("")
        .chars()
        .take(300)
        .collect()
}

fn ensure(cond: bool, why: impl FnOnce() -> String) -> Check {
    if cond {
        Ok(())
    } else {
        Err(why())
    }
}

/// The prototype with its hand-tuned mesh on a coarse linear mesh (fast), with `edits`
/// (`from` replaced by `to`, each present) and `extra` appended, written to `dir/name`.
fn design_file(dir: &Path, name: &str, edits: &[(&str, &str)], extra: &str) -> String {
    let mut text = super::bundled::hand_tuned_text("prototype.toml");
    for (from, to) in edits {
        assert!(text.contains(from), "the prototype has no {from:?}");
        text = text.replacen(from, to, 1);
    }
    text.push_str("\n[design]\nmesh_scale = 2.5\nelement_order = \"linear\"\n");
    text.push_str(extra);
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// Every entry below `dir`, relative, sorted (directories end in '/').
fn listing(dir: &Path) -> Vec<String> {
    fn walk(d: &Path, rel: &str, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let name = format!("{rel}{}", e.file_name().to_string_lossy());
            let t = e.file_type().unwrap();
            if t.is_dir() {
                out.push(format!("{name}/"));
                walk(&e.path(), &format!("{name}/"), out);
            } else {
                out.push(name);
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, "", &mut v);
    v.sort();
    v
}

fn sha(path: &Path) -> String {
    stiffact::design::provenance::sha256_hex(&std::fs::read(path).unwrap())
}

/// A case: its name and the check it runs in its own scratch directory.
struct Case {
    name: &'static str,
    check: fn(&Path) -> Check,
}

/// Runs `cases`, prints one line per case, and fails listing the failed ones.
fn run_class(class: &str, cases: &[Case]) {
    let mut failed = Vec::new();
    for c in cases {
        let dir = scratch(&format!("{class}-{}", c.name));
        let r = (c.check)(&dir);
        match &r {
            Ok(()) => println!("CASE {class} {} ok", c.name),
            Err(why) => {
                println!("CASE {class} {} FAILED: {why}", c.name);
                failed.push(format!("{}: {why}", c.name));
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    println!(
        "CLASS {class}: {} of {} cases ok",
        cases.len() - failed.len(),
        cases.len()
    );
    assert!(failed.is_empty(), "{class}: {}", failed.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// Study records written by hand (the format of `study --shard I/N --out`), for `merge`.

const SHA: &str = "2a1aa43665967b6bae4d366027a8ec2db93af1e48d828ac5d0930b01f09d7db9";

/// The value of point `k` of the records' grid: `spring.thickness_mm` from 0.05 by 0.01 per
/// point, by the grid's own formula (FROM + (TO - FROM) k / (N - 1) with N = 2), so that the
/// points of a 2-point study lie on its grid as `merge` checks.
fn grid_value(k: usize) -> f64 {
    0.05 + (0.06 - 0.05) * k as f64
}

pub(crate) fn evaluated(k: usize) -> String {
    format!(
        r#"{{"index": {k}, "values": [{v}], "status": "evaluated", "row": {{"f1_hz": 1325.5,
        "contact_force_n": 2.52, "operating_time_s": 0.00058, "stroke_reduction_pct": 69.6,
        "nrpe_reduction_pct": 28.2, "current_120hz_ratio": 136.9, "stick_margin": 2.9,
        "all_requirements_pass": false, "failed_requirements": ["120 Hz current ratio"]}}}}"#,
        v = grid_value(k)
    )
}

fn failed(k: usize) -> String {
    format!(
        r#"{{"index": {k}, "values": [{}], "status": "failed", "stage": "mechanics",
        "error": "clearance too large"}}"#,
        grid_value(k)
    )
}

/// `study.json` of shard `shard` (`"{...}"` or `null`) of a `total`-point study with `points`.
pub(crate) fn study_json(shard: &str, total: u64, points: &[String]) -> String {
    format!(
        r#"{{"format_version": 2, "input_sha256": "{SHA}", "total_points": {total},
        "shard": {shard}, "vary": [{{"path": "spring.thickness_mm", "from": 0.05, "to": 0.06,
        "n": {total}}}], "points": [{}]}}"#,
        points.join(", ")
    )
}

/// A manifest listing `files` (path, name relative to the folder) as stiffact lists them:
/// `HASH  NAME` lines, and the bare names of the format before hashes (which this version
/// ignores, so the same folder tests a binary of either format).
fn own_manifest(files: &[(&Path, &str)]) -> String {
    let mut m = String::from("# written by stiffact\n");
    for (path, name) in files {
        m.push_str(&format!("{}  {name}\n{name}\n", sha(path)));
    }
    m
}

/// A shard folder `dir/name` holding `study.json` with a manifest listing it (as a run of
/// `study --out` leaves it).
pub(crate) fn shard_dir(dir: &Path, name: &str, json: &str) -> PathBuf {
    let d = dir.join(name);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("study.json"), json).unwrap();
    let manifest = own_manifest(&[(&d.join("study.json"), "study.json")]);
    std::fs::write(d.join(".stiffact-manifest"), manifest).unwrap();
    d
}

fn two_shards(dir: &Path) -> (PathBuf, PathBuf) {
    let a = shard_dir(
        dir,
        "a",
        &study_json(r#"{"index": 1, "count": 2}"#, 2, &[evaluated(0)]),
    );
    let b = shard_dir(
        dir,
        "b",
        &study_json(r#"{"index": 2, "count": 2}"#, 2, &[evaluated(1)]),
    );
    (a, b)
}

fn merge_one(dir: &Path, json: &str) -> Output {
    let d = shard_dir(dir, "s", json);
    run(&[
        "merge",
        d.to_str().unwrap(),
        "--out",
        dir.join("m").to_str().unwrap(),
    ])
}

/// Address space a read-back parse may use, bytes: the binary with two threads maps about
/// 150 MB before it reads anything; a parse that sized anything by a hostile header, or held
/// a JSON tree of a large file, would need more.
#[cfg(unix)]
const PARSE_ADDRESS_SPACE: u64 = 768 << 20;

/// Runs the binary under an address-space limit of [`PARSE_ADDRESS_SPACE`] (two rayon threads,
/// two malloc arenas): an allocation beyond it fails and the run aborts, so the exit code
/// tells whether the parse stayed bounded. (The child's peak RSS cannot be read from the
/// parent: it counts the forked test process.)
#[cfg(unix)]
fn run_bounded(args: &[&str]) -> Output {
    use std::os::unix::process::CommandExt;
    let mut c = Command::new(bin());
    c.args(args)
        .current_dir(root())
        .env("RAYON_NUM_THREADS", "2")
        .env("MALLOC_ARENA_MAX", "2");
    // SAFETY: setrlimit is async-signal-safe; it runs in the child before exec.
    unsafe {
        c.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: PARSE_ADDRESS_SPACE as libc::rlim_t,
                rlim_max: PARSE_ADDRESS_SPACE as libc::rlim_t,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    output_within(c)
}

// ---------------------------------------------------------------------------------------------
// Pareto front records written by hand (the format of `optimize --pareto --shard I/S --out`),
// for `merge`: a 3-point front of magnet_volume_mm3 (min) against contact_force_n (max).

/// Point `k` of the front: A = 409 + 2k mm^3, B = 1.94 + 0.1k N, feasible.
pub(crate) fn front_point(k: usize) -> serde_json::Value {
    let (a, b) = (409.0 + 2.0 * k as f64, 1.94 + 0.1 * k as f64);
    let mut quantities = vec![serde_json::json!(1.0); 16];
    quantities[0] = b.into();
    quantities[15] = a.into();
    let role = ["anchor_a", "epsilon", "anchor_b"][k];
    serde_json::json!({
        "k": k,
        "role": role,
        "level": if k == 1 { serde_json::json!(2.04) } else { serde_json::Value::Null },
        "start_from": if k == 1 { serde_json::json!(0) } else { serde_json::Value::Null },
        "status": "feasible",
        "x": [2.4 + 0.05 * k as f64],
        "a": a,
        "b": b,
        "evaluations": 3,
        "message": "by hand",
        "dominated_by": null,
        "detail": {
            "quantities": quantities,
            "constraints": [b - 0.03],
            "active": [],
            "rounds": 1,
            "transient_runs": 0,
            "elapsed_s": 1.0
        }
    })
}

/// `pareto.json` of shard `index` of 2 holding `points`.
pub(crate) fn front_json(index: usize, points: Vec<serde_json::Value>) -> serde_json::Value {
    serde_json::json!({
        "format_version": 2,
        "input_sha256": SHA,
        "total_points": 3,
        "shard": {"index": index, "count": 2},
        "request": {
            "variables": [{"paths": ["region.bobbin.rect.1"], "unit": "mm", "lo": 2.0,
                           "hi": 2.6, "file_value": 2.6}],
            "constraints": ["contact_force_n >= 0.03 (default requirements.contact_force_min_n)"],
            "max_evaluations": 3,
            "max_rounds": 1,
            "move_limit": 0.2
        },
        "front": {
            "a": {"quantity": "magnet_volume_mm3", "direction": "min", "unit": "mm^3"},
            "b": {"quantity": "contact_force_n", "direction": "max", "unit": "N"},
            "n": 3,
            "anchors": {"at_a": [409.0, 1.94], "at_b": [413.0, 2.14]},
            "levels": [2.04],
            "points": points
        }
    })
}

/// A shard folder `dir/name` holding `json` as pareto.json and a point file per point of
/// `ks`, with a manifest listing them.
fn front_dir(dir: &Path, name: &str, json: &str, ks: &[usize]) -> PathBuf {
    let d = dir.join(name);
    std::fs::create_dir_all(d.join("points")).unwrap();
    std::fs::write(d.join("pareto.json"), json).unwrap();
    let mut files = vec![(d.join("pareto.json"), "pareto.json".to_string())];
    for k in ks {
        let rel = format!("points/point-{k}.toml");
        std::fs::write(d.join(&rel), format!("# point {k}\n")).unwrap();
        files.push((d.join(&rel), rel));
    }
    let listed: Vec<(&Path, &str)> = files
        .iter()
        .map(|(p, n)| (p.as_path(), n.as_str()))
        .collect();
    std::fs::write(d.join(".stiffact-manifest"), own_manifest(&listed)).unwrap();
    d
}

/// The two shards of the front, shard 1 (points 0 and 2) changed by `edit`.
fn two_front_shards(dir: &Path, edit: fn(&mut serde_json::Value)) -> (PathBuf, PathBuf) {
    let mut one = front_json(1, vec![front_point(0), front_point(2)]);
    edit(&mut one);
    let a = front_dir(dir, "a", &one.to_string(), &[0, 2]);
    let b = front_dir(
        dir,
        "b",
        &front_json(2, vec![front_point(1)]).to_string(),
        &[1],
    );
    (a, b)
}

/// `merge` of the two shards (shard 1 changed by `edit`) into `dir/m`.
/// `merge A B --out OUT`, for [`run`] or [`run_bounded`].
fn merge_args<'a>(a: &'a Path, b: &'a Path, out: &'a Path) -> [&'a str; 5] {
    let s = |p: &'a Path| p.to_str().unwrap();
    ["merge", s(a), s(b), "--out", s(out)]
}

pub(crate) fn merge_fronts(dir: &Path, edit: fn(&mut serde_json::Value)) -> Output {
    let (a, b) = two_front_shards(dir, edit);
    let m = dir.join("m");
    run(&merge_args(&a, &b, &m))
}

// ---------------------------------------------------------------------------------------------
// Refusals of the newer commands' flags (optimize, --pareto, sensitivities, probe): each exits 2
// before any solve, naming the flag; `(name, args after the command's geometry, needles)`.

/// A flag refusal: `(name, command and flags, needles of its exit-2 message)`.
type FlagCase = (
    &'static str,
    &'static [&'static str],
    &'static [&'static str],
);

/// `optimize` of the prototype with one valid variable and objective, then the case's flags.
const OPT: &[&str] = &[
    "optimize",
    "geometries/prototype.toml",
    "--vary",
    "region.bobbin.rect.1=2.0:2.6",
];

const ABSURD_FLAG_CASES: &[FlagCase] = &[
    (
        "optimize_vary_range_outside_the_plausible_one",
        &[
            "--vary",
            "spring.thickness_mm=0.001:0.2",
            "--minimize",
            "magnet_volume_mm3",
        ],
        &[
            "--vary spring.thickness_mm=0.001:0.2",
            "0.001 mm",
            "[0.005, 5]",
        ],
    ),
    (
        "optimize_vary_a_coordinate_of_2_m",
        &[
            "--vary",
            "region.coil.rect.1=6.0:2000",
            "--minimize",
            "magnet_volume_mm3",
        ],
        &["--vary region.coil.rect.1=6.0:2000", "[-1000, 1000]"],
    ),
    (
        "optimize_vary_a_whole_number",
        &[
            "--vary",
            "region.coil.coil.turns=200:300",
            "--minimize",
            "magnet_volume_mm3",
        ],
        &["--vary region.coil.coil.turns=200:300", "whole number"],
    ),
    (
        "optimize_require_a_negative_contact_force",
        &[
            "--minimize",
            "magnet_volume_mm3",
            "--require",
            "contact_force_n>=-5",
        ],
        &["--require contact_force_n>=-5", "[0, 1000] N"],
    ),
    (
        "optimize_require_a_force_of_1e300_n",
        &[
            "--minimize",
            "magnet_volume_mm3",
            "--require",
            "contact_force_n>=1e300",
        ],
        &["--require contact_force_n>=1e300", "[0, 1000] N"],
    ),
    (
        "optimize_require_an_operating_time_of_0",
        &[
            "--minimize",
            "magnet_volume_mm3",
            "--require",
            "operating_time_s<=0",
        ],
        &["--require operating_time_s<=0", "(0, 1] s"],
    ),
    (
        "optimize_require_nan",
        &[
            "--minimize",
            "magnet_volume_mm3",
            "--require",
            "contact_force_n>=NaN",
        ],
        &["--require contact_force_n>=NaN", "not a finite number"],
    ),
];

const EXIT_FLAG_CASES: &[FlagCase] = &[
    (
        "optimize_a_variable_given_twice",
        &[
            "--vary",
            "region.bobbin.rect.1=2.0:2.6",
            "--minimize",
            "magnet_volume_mm3",
        ],
        &["--vary region.bobbin.rect.1=2.0:2.6", "given twice"],
    ),
    (
        "optimize_a_quantity_bounded_twice_from_one_side",
        &[
            "--minimize",
            "magnet_volume_mm3",
            "--require",
            "contact_force_n>=1",
            "--require",
            "contact_force_n>=2",
        ],
        &[
            "--require contact_force_n>=2",
            "twice",
            "contact_force_n>=1",
        ],
    ),
    (
        "optimize_vary_lo_above_hi",
        &[
            "--vary",
            "region.coil.rect.1=6.1:6.0",
            "--minimize",
            "magnet_volume_mm3",
        ],
        &["--vary region.coil.rect.1=6.1:6.0", "LO must be below HI"],
    ),
    (
        "optimize_vary_lo_equal_to_hi",
        &[
            "--vary",
            "region.coil.rect.1=6.1:6.1",
            "--minimize",
            "magnet_volume_mm3",
        ],
        &["--vary region.coil.rect.1=6.1:6.1", "LO must be below HI"],
    ),
    (
        "optimize_vary_inf",
        &[
            "--vary",
            "region.coil.rect.1=6.0:inf",
            "--minimize",
            "magnet_volume_mm3",
        ],
        &["--vary region.coil.rect.1=6.0:inf", "not a finite number"],
    ),
    (
        "optimize_vary_an_unknown_path",
        &[
            "--vary",
            "region.nothing.rect.1=1:2",
            "--minimize",
            "magnet_volume_mm3",
        ],
        &["--vary region.nothing.rect.1", "no value"],
    ),
    (
        "optimize_vary_a_text_value",
        &[
            "--vary",
            "region.bobbin.material=1:2",
            "--minimize",
            "magnet_volume_mm3",
        ],
        &["--vary region.bobbin.material", "neither a number"],
    ),
    (
        "optimize_minimize_an_unknown_quantity",
        &["--minimize", "bogus_q"],
        &["--minimize", "\"bogus_q\" is not a quantity"],
    ),
    (
        "optimize_require_without_a_bound",
        &[
            "--minimize",
            "magnet_volume_mm3",
            "--require",
            "contact_force_n=2",
        ],
        &["--require contact_force_n=2", "NAME<=VALUE"],
    ),
    (
        "optimize_require_a_fill_factor_above_the_densest_packing_of_round_wire",
        &[
            "--minimize",
            "magnet_volume_mm3",
            "--require",
            "coil_fill_factor<=0.95",
        ],
        &["--require coil_fill_factor<=0.95", "0.9069", "hexagonally"],
    ),
    (
        "optimize_require_an_unknown_quantity",
        &["--minimize", "magnet_volume_mm3", "--require", "bogus>=2"],
        &["--require bogus>=2", "not a quantity"],
    ),
    (
        "optimize_max_evaluations_1e12",
        &[
            "--minimize",
            "magnet_volume_mm3",
            "--max-evaluations",
            "1000000000000",
        ],
        &["--max-evaluations", "2-10000"],
    ),
    (
        "optimize_max_rounds_21_is_refused_by_the_table",
        &["--minimize", "magnet_volume_mm3", "--max-rounds", "21"],
        &["--max-rounds", "21 is outside 1-20", "re-adapts the mesh"],
    ),
    (
        "optimize_move_limit_0",
        &["--minimize", "magnet_volume_mm3", "--move-limit", "0"],
        &["--move-limit", "(0, 1]"],
    ),
    (
        "optimize_move_limit_above_1",
        &["--minimize", "magnet_volume_mm3", "--move-limit", "1.5"],
        &["--move-limit", "(0, 1]"],
    ),
    (
        "pareto_of_one_quantity_against_itself",
        &["--pareto", "contact_force_n:max,contact_force_n:min"],
        &["--pareto", "both contact_force_n"],
    ),
    (
        "pareto_without_a_direction",
        &["--pareto", "contact_force_n,magnet_volume_mm3:min"],
        &["--pareto", "QUANTITY:min or QUANTITY:max"],
    ),
    (
        "pareto_of_1_point",
        &[
            "--pareto",
            "contact_force_n:max,magnet_volume_mm3:min",
            "--points",
            "1",
        ],
        &["--points", "2-100"],
    ),
    (
        "pareto_of_1e9_points",
        &[
            "--pareto",
            "contact_force_n:max,magnet_volume_mm3:min",
            "--points",
            "1000000000",
        ],
        &["--points", "2-100"],
    ),
    (
        "pareto_shard_0_of_2",
        &[
            "--pareto",
            "contact_force_n:max,magnet_volume_mm3:min",
            "--shard",
            "0/2",
        ],
        &["--shard", "1 <= I <= N"],
    ),
    (
        "pareto_shard_1_of_0",
        &[
            "--pareto",
            "contact_force_n:max,magnet_volume_mm3:min",
            "--shard",
            "1/0",
        ],
        &["--shard", "1 <= I <= N"],
    ),
    (
        "pareto_shard_without_pareto",
        &["--minimize", "magnet_volume_mm3", "--shard", "1/2"],
        &["--shard", "only with --pareto"],
    ),
];

/// `optimize` ([`OPT`]) with `c`'s flags exits 2 with its needles.
fn flag_case(dir: &Path, c: &FlagCase) -> Check {
    let (_, flags, needles) = *c;
    let out = dir.join("o");
    let mut args: Vec<&str> = OPT.to_vec();
    args.extend(flags);
    args.extend(["--out", out.to_str().unwrap()]);
    expect(&run(&args), 2, needles)?;
    ensure(!out.exists(), || "a refused run wrote --out".into())
}

/// A `stiffact` command other than `optimize` that exits 2 with `needles`.
fn refused(args: &[&str], needles: &[&str]) -> Check {
    expect(&run(args), 2, needles)
}

// ---------------------------------------------------------------------------------------------
// Nothing lost

fn calibrate_of_a_file_inside_out(dir: &Path) -> Check {
    let g = design_file(dir, "p.toml", &[], "");
    let d = dir.join("D");
    let ds = d.to_str().unwrap();
    let first = run(&[
        "calibrate",
        &g,
        "--target",
        "spring_k_n_per_m=5000",
        "--fit",
        "spring.arm_width_mm=1.0:2.0",
        "--out",
        ds,
    ]);
    expect(&first, 0, &[])?;
    let f = d.join("calibrated.toml");
    let before = std::fs::read(&f).unwrap();
    let o = run(&[
        "calibrate",
        f.to_str().unwrap(),
        "--target",
        "spring_k_n_per_m=6000",
        "--fit",
        "spring.arm_width_mm=1.0:2.0",
        "--out",
        ds,
    ]);
    expect(&o, 2, &["calibrated.toml", "input"])?;
    ensure(std::fs::read(&f).unwrap() == before, || {
        "the input calibrated.toml changed".into()
    })
}

fn mechanics_map_inside_out(dir: &Path) -> Check {
    let g = design_file(dir, "p.toml", &[], "");
    let d = dir.join("D");
    let ds = d.to_str().unwrap();
    let first = ["mechanics", &g, "--out", ds, "--mesh-scale", "4"];
    expect(&run(&first), 0, &[])?;
    let map = d.join("magnetic_model.json");
    let before = std::fs::read(&map).unwrap();
    let o = run(&["mechanics", &g, "--map", map.to_str().unwrap(), "--out", ds]);
    expect(&o, 2, &["magnetic_model.json", "input"])?;
    ensure(std::fs::read(&map).unwrap() == before, || {
        "the input map changed".into()
    })
}

fn merge_into_one_of_its_shards(dir: &Path) -> Check {
    let (a, b) = two_shards(dir);
    let before = std::fs::read(a.join("study.json")).unwrap();
    let o = run(&merge_args(&a, &b, &a));
    expect(&o, 2, &["input"])?;
    ensure(
        std::fs::read(a.join("study.json")).unwrap() == before,
        || "shard a's study.json changed".into(),
    )
}

#[cfg(unix)]
fn a_users_folder_with_the_runs_own_staging_name(dir: &Path) -> Check {
    // `exec` keeps the shell's PID: the folder has the run's own staging name.
    let script = format!(
        "mkdir .o.partial-$$ && echo mine > .o.partial-$$/thesis.txt && exec '{}' servo --out o",
        bin()
    );
    let o = Command::new("sh")
        .args(["-c", &script])
        .current_dir(dir)
        .output()
        .unwrap();
    expect(&o, 2, &["partial", "not a staging directory", "left alone"])?;
    let kept = listing(dir);
    ensure(
        kept.len() == 2 && kept[0].starts_with(".o.partial-") && kept[1].ends_with("thesis.txt"),
        || format!("left {kept:?}"),
    )
}

fn an_edited_output_file_is_the_users(dir: &Path) -> Check {
    let d = dir.join("D");
    let ds = d.to_str().unwrap();
    expect(&run(&["servo", "--out", ds]), 0, &[])?;
    std::fs::write(d.join("margins.csv"), "my edited margins\n").unwrap();
    expect(
        &run(&["servo", "--out", ds]),
        2,
        &["margins.csv", "--force"],
    )?;
    // With --force the name clashes: nothing is moved, the edit stays.
    expect(
        &run(&["servo", "--out", ds, "--force"]),
        2,
        &["margins.csv"],
    )?;
    ensure(
        std::fs::read_to_string(d.join("margins.csv")).unwrap() == "my edited margins\n",
        || "the edited file was replaced".into(),
    )
}

fn a_line_added_to_the_manifest_protects_nothing(dir: &Path) -> Check {
    let d = dir.join("D");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("thesis.txt"), "mine").unwrap();
    // A bare path (the old format, or a user's line) and a wrong hash list nothing.
    std::fs::write(
        d.join(".stiffact-manifest"),
        format!("thesis.txt\n{}  thesis.txt\n", "0".repeat(64)),
    )
    .unwrap();
    expect(
        &run(&["servo", "--out", d.to_str().unwrap()]),
        2,
        &["thesis.txt"],
    )?;
    ensure(
        std::fs::read_to_string(d.join("thesis.txt")).unwrap() == "mine",
        || "thesis.txt was deleted".into(),
    )
}

#[cfg(unix)]
fn force_never_writes_through_a_linked_folder(dir: &Path) -> Check {
    let g = design_file(dir, "p.toml", &[], "");
    let outside = dir.join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::write(outside.join("j_0p2ms.png"), "precious").unwrap();
    let d = dir.join("D");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("notes.txt"), "mine").unwrap();
    std::os::unix::fs::symlink(&outside, d.join("snapshots")).unwrap();
    let o = run(&[
        "transient",
        &g,
        "--current-a",
        "0.1",
        "--fixed",
        "--t-end-ms",
        "0.5",
        "--snapshots-ms",
        "0.2",
        "--out",
        d.to_str().unwrap(),
        "--force",
    ]);
    expect(&o, 2, &["symbolic link", "snapshots"])?;
    ensure(listing(&outside) == vec!["j_0p2ms.png"], || {
        format!("outside: {:?}", listing(&outside))
    })?;
    ensure(
        std::fs::read_to_string(outside.join("j_0p2ms.png")).unwrap() == "precious",
        || "a file outside --out was replaced".into(),
    )
}

#[cfg(unix)]
fn force_never_deletes_through_a_link(dir: &Path) -> Check {
    let outside = dir.join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::write(outside.join("old.csv"), "precious").unwrap();
    let d = dir.join("D");
    std::fs::create_dir_all(&d).unwrap();
    std::os::unix::fs::symlink(&outside, d.join("link")).unwrap();
    // A manifest that lists the linked file with its true hash, as if stiffact wrote it.
    std::fs::write(
        d.join(".stiffact-manifest"),
        own_manifest(&[(&outside.join("old.csv"), "link/old.csv")]),
    )
    .unwrap();
    expect(
        &run(&["servo", "--out", d.to_str().unwrap(), "--force"]),
        0,
        &[],
    )?;
    ensure(outside.join("old.csv").is_file(), || {
        "a file outside --out was deleted through a link".into()
    })
}

fn optimize_of_a_file_inside_out(dir: &Path) -> Check {
    // D/p.toml listed in D's manifest as stiffact's own (as an earlier run's optimized.toml)
    let d = dir.join("D");
    std::fs::create_dir_all(&d).unwrap();
    let g = design_file(&d, "p.toml", &[], "");
    let before = std::fs::read(&g).unwrap();
    std::fs::write(
        d.join(".stiffact-manifest"),
        own_manifest(&[(Path::new(&g), "p.toml")]),
    )
    .unwrap();
    let o = run(&[
        "optimize",
        &g,
        "--vary",
        "region.bobbin.rect.1=2.0:2.6",
        "--minimize",
        "magnet_volume_mm3",
        "--out",
        d.to_str().unwrap(),
        "--force",
    ]);
    expect(&o, 2, &["p.toml", "input"])?;
    ensure(std::fs::read(&g).unwrap() == before, || {
        "the input p.toml changed".into()
    })
}

#[test]
fn nothing_lost() {
    let mut cases = vec![
        Case {
            name: "calibrate_of_a_file_inside_out",
            check: calibrate_of_a_file_inside_out,
        },
        Case {
            name: "mechanics_map_inside_out",
            check: mechanics_map_inside_out,
        },
        Case {
            name: "merge_into_one_of_its_shards",
            check: merge_into_one_of_its_shards,
        },
        Case {
            name: "merge_of_pareto_shards_into_one_of_them",
            check: |d| {
                let (a, b) = two_front_shards(d, |_| {});
                let before = std::fs::read(a.join("pareto.json")).unwrap();
                let (sa, sb) = (a.to_str().unwrap(), b.to_str().unwrap());
                expect(&run(&["merge", sa, sb, "--out", sa]), 2, &["input"])?;
                ensure(
                    std::fs::read(a.join("pareto.json")).unwrap() == before,
                    || "shard a's pareto.json changed".into(),
                )
            },
        },
        Case {
            name: "optimize_of_a_file_inside_out",
            check: optimize_of_a_file_inside_out,
        },
        Case {
            name: "an_edited_output_file_is_the_users",
            check: an_edited_output_file_is_the_users,
        },
        Case {
            name: "a_line_added_to_the_manifest_protects_nothing",
            check: a_line_added_to_the_manifest_protects_nothing,
        },
    ];
    #[cfg(unix)]
    cases.extend([
        Case {
            name: "a_users_folder_with_the_runs_own_staging_name",
            check: a_users_folder_with_the_runs_own_staging_name,
        },
        Case {
            name: "force_never_writes_through_a_linked_folder",
            check: force_never_writes_through_a_linked_folder,
        },
        Case {
            name: "force_never_deletes_through_a_link",
            check: force_never_deletes_through_a_link,
        },
    ]);
    run_class("data-loss", &cases);
}

// ---------------------------------------------------------------------------------------------
// Interrupted runs leave nothing (the staging directory is created marked, in one step, and
// removed only once no writer can recreate it)

#[cfg(unix)]
fn sigterm_at_random_times_during_snapshot_pictures(dir: &Path) -> Check {
    let g = design_file(dir, "p.toml", &[], "");
    // Kill times spread over the run (about 1 s on a quiet machine): the staging creation,
    // the solve and the snapshot pictures all get hit.
    for k in 0..8u64 {
        let out = dir.join("o");
        let child = Command::new(bin())
            .args([
                "transient",
                &g,
                "--current-a",
                "0.1",
                "--fixed",
                "--t-end-ms",
                "0.5",
                "--snapshots-ms",
                "0.1,0.2,0.3,0.4",
                "--out",
                out.to_str().unwrap(),
            ])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20 + 150 * k));
        let pid = libc::pid_t::try_from(child.id()).unwrap();
        // SAFETY: signalling our own child.
        unsafe { libc::kill(pid, libc::SIGTERM) };
        let o = child.wait_with_output().unwrap();
        let left: Vec<String> = listing(dir).into_iter().filter(|e| e != "p.toml").collect();
        match o.status.code() {
            Some(130) => {
                let whole = String::from_utf8_lossy(&o.stderr).contains("written whole");
                let ok = if whole {
                    left.iter().all(|e| e.starts_with("o/"))
                } else {
                    left.is_empty()
                };
                ensure(ok, || format!("try {k}: exit 130 left {left:?}"))?;
            }
            Some(0) => ensure(left.iter().all(|e| e.starts_with("o/")), || {
                format!("try {k}: exit 0 left {left:?}")
            })?,
            c => return Err(format!("try {k}: exit {c:?}")),
        }
        let _ = std::fs::remove_dir_all(&out);
    }
    Ok(())
}

#[cfg(unix)]
fn signal_exit(sig: i32) -> Check {
    // Without --out: the servo study runs a few seconds.
    let child = Command::new(bin())
        .args(["servo"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(300));
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: signalling our own child.
    unsafe { libc::kill(pid, sig) };
    let o = child.wait_with_output().unwrap();
    ensure(o.status.code() == Some(130), || {
        format!("exit {:?}, want 130", o.status)
    })
}

#[cfg(unix)]
#[test]
fn interrupted_runs_leave_nothing_and_exit_130() {
    run_class(
        "leftover-and-exit",
        &[
            Case {
                name: "sigterm_at_random_times_during_snapshot_pictures",
                check: sigterm_at_random_times_during_snapshot_pictures,
            },
            Case {
                name: "sigterm_without_out_exits_130",
                check: |_| signal_exit(libc::SIGTERM),
            },
            Case {
                name: "sighup_without_out_exits_130",
                check: |_| signal_exit(libc::SIGHUP),
            },
            Case {
                name: "sigint_without_out_exits_130",
                check: |_| signal_exit(libc::SIGINT),
            },
        ],
    );
}

// ---------------------------------------------------------------------------------------------
// No panic, no unbounded allocation, from files stiffact writes and reads back

#[test]
fn no_panic_and_bounded_memory_on_read_back_files() {
    run_class(
        "panic-and-memory",
        &[
            Case {
                name: "merge_shard_index_0",
                check: |d| {
                    let j = study_json(r#"{"index": 0, "count": 2}"#, 2, &[evaluated(0)]);
                    expect(&merge_one(d, &j), 2, &["shard.index", "counts from 1"])
                },
            },
            Case {
                name: "merge_shard_index_above_count",
                check: |d| {
                    let j = study_json(r#"{"index": 3, "count": 2}"#, 2, &[evaluated(0)]);
                    expect(&merge_one(d, &j), 2, &["shard.index"])
                },
            },
            Case {
                name: "merge_shard_count_0",
                check: |d| {
                    let j = study_json(r#"{"index": 1, "count": 0}"#, 2, &[evaluated(0)]);
                    expect(&merge_one(d, &j), 2, &["shard.count"])
                },
            },
            Case {
                name: "merge_shard_count_1e12_refused_before_allocating",
                check: |d| {
                    let j = study_json(r#"{"index": 1, "count": 1000000000000}"#, 2, &[]);
                    let s = shard_dir(d, "s", &j);
                    let m = d.join("m");
                    let o =
                        run_bounded(&["merge", s.to_str().unwrap(), "--out", m.to_str().unwrap()]);
                    expect(&o, 2, &["shard.count"])
                },
            },
            Case {
                name: "merge_total_points_1e12",
                check: |d| {
                    let j = study_json("null", 1_000_000_000_000, &[evaluated(0)]);
                    expect(&merge_one(d, &j), 2, &["total_points"])
                },
            },
            Case {
                name: "merge_point_with_the_wrong_number_of_values",
                check: |d| {
                    let p = evaluated(0).replace("[0.05]", "[0.05, 1, 2]");
                    let j = study_json("null", 1, &[p]);
                    expect(&merge_one(d, &j), 2, &["3 values"])
                },
            },
            Case {
                name: "merge_point_array_longer_than_any_study_stops_the_parse",
                check: |d| {
                    let pts: Vec<String> = (0..10_001).map(failed).collect();
                    let j = study_json("null", 10_000, &pts);
                    let s = shard_dir(d, "s", &j);
                    let m = d.join("m");
                    let o =
                        run_bounded(&["merge", s.to_str().unwrap(), "--out", m.to_str().unwrap()]);
                    expect(&o, 2, &["more than 10000"])
                },
            },
            Case {
                name: "merge_values_array_of_a_million_numbers_stops_the_parse",
                check: |d| {
                    let vals = vec!["0"; 1_000_000].join(",");
                    let p = failed(0).replace("[0.05]", &format!("[{vals}]"));
                    let j = study_json("null", 1, &[p]);
                    let s = shard_dir(d, "s", &j);
                    let m = d.join("m");
                    let o =
                        run_bounded(&["merge", s.to_str().unwrap(), "--out", m.to_str().unwrap()]);
                    expect(&o, 2, &["more than 1000"])
                },
            },
            Case {
                name: "merge_study_json_above_the_cap_is_not_read",
                check: |d| {
                    let s = shard_dir(d, "s", "{}");
                    let f = std::fs::File::options()
                        .write(true)
                        .open(s.join("study.json"))
                        .unwrap();
                    f.set_len(80 << 20).unwrap(); // sparse: nothing is written
                    let m = d.join("m");
                    let o =
                        run_bounded(&["merge", s.to_str().unwrap(), "--out", m.to_str().unwrap()]);
                    expect(&o, 2, &["study.json", "bytes"])
                },
            },
            Case {
                name: "merge_pareto_record_above_its_cap_is_not_parsed",
                check: |d| {
                    // a point of 30 million variables (60 MB): parsed whole before (240 MB)
                    let mut one = front_json(1, vec![front_point(0), front_point(2)]);
                    one["front"]["points"][0]["x"] = serde_json::json!([0]);
                    let zeros = vec!["0"; 30_000_000].join(",");
                    let text =
                        one.to_string()
                            .replacen("\"x\":[0]", &format!("\"x\":[{zeros}]"), 1);
                    let a = front_dir(d, "a", &text, &[0, 2]);
                    let b = front_dir(
                        d,
                        "b",
                        &front_json(2, vec![front_point(1)]).to_string(),
                        &[1],
                    );
                    let m = d.join("m");
                    let o = run_bounded(&merge_args(&a, &b, &m));
                    expect(&o, 2, &["pareto.json", "bytes"])
                },
            },
            Case {
                name: "merge_pareto_point_file_larger_than_any_geometry_file",
                check: |d| {
                    let (a, b) = two_front_shards(d, |_| {});
                    let f = std::fs::File::options()
                        .write(true)
                        .open(a.join("points/point-0.toml"))
                        .unwrap();
                    f.set_len(60 << 20).unwrap(); // sparse: nothing is written
                    let m = d.join("m");
                    let o = run_bounded(&merge_args(&a, &b, &m));
                    expect(&o, 2, &["point-0.toml", "bytes"])
                },
            },
            Case {
                name: "merge_pareto_record_of_another_format_version",
                check: |d| {
                    let o = merge_fronts(d, |j| j["format_version"] = 99.into());
                    expect(&o, 2, &["pareto.json", "format_version 99"])
                },
            },
            Case {
                name: "merge_study_record_of_another_format_version",
                check: |d| {
                    let j = study_json("null", 1, &[evaluated(0)]).replacen(
                        "\"format_version\": 2",
                        "\"format_version\": 99",
                        1,
                    );
                    expect(&merge_one(d, &j), 2, &["study.json", "format_version 99"])?;
                    ensure(!d.join("m").exists(), || "merge wrote --out".into())
                },
            },
            Case {
                name: "merge_pareto_record_cut_short",
                check: |d| {
                    let (a, b) = two_front_shards(d, |_| {});
                    let text = std::fs::read_to_string(a.join("pareto.json")).unwrap();
                    std::fs::write(a.join("pareto.json"), &text[..text.len() / 2]).unwrap();
                    let m = d.join("m");
                    let o = run(&merge_args(&a, &b, &m));
                    expect(
                        &o,
                        2,
                        &["pareto.json", "not a stiffact Pareto front record"],
                    )
                },
            },
            Case {
                name: "merge_pareto_shard_given_twice",
                check: |d| {
                    let (a, _) = two_front_shards(d, |_| {});
                    let (sa, m) = (a.to_str().unwrap(), d.join("m"));
                    let o = run(&["merge", sa, sa, "--out", m.to_str().unwrap()]);
                    expect(&o, 2, &["shard 1/2 given twice"])
                },
            },
            Case {
                name: "compare_cuts_text_by_characters",
                check: |d| {
                    let a = d.join("a.json");
                    let b = d.join("b.json");
                    std::fs::write(
                        &a,
                        r#"{"f1_hz": 1, "source": "/tmp/12345Äpfel/proto.toml"}"#,
                    )
                    .unwrap();
                    std::fs::write(&b, r#"{"f1_hz": 1, "source": "/tmp/other/proto.toml"}"#)
                        .unwrap();
                    let o = run(&["compare", a.to_str().unwrap(), b.to_str().unwrap()]);
                    expect(&o, 0, &[])?;
                    let out = String::from_utf8_lossy(&o.stdout);
                    // the text column is shown whole (left-aligned, measured in characters):
                    // nothing is cut, at a character boundary or elsewhere
                    ensure(out.contains("/tmp/12345Äpfel/proto.toml"), || {
                        out.to_string()
                    })
                },
            },
            Case {
                name: "compare_prints_no_terminal_control_characters",
                check: |d| {
                    let a = d.join("a.json");
                    std::fs::write(&a, r#"{"f1_hz": 1, "title": "\u001b[2J\u001b[31mred"}"#)
                        .unwrap();
                    let b = d.join("b.json");
                    std::fs::write(&b, r#"{"f1_hz": 1, "title": "plain"}"#).unwrap();
                    let o = run(&["compare", a.to_str().unwrap(), b.to_str().unwrap()]);
                    expect(&o, 0, &[])?;
                    let out = String::from_utf8_lossy(&o.stdout);
                    ensure(!out.contains('\u{1b}') && out.contains("[31mred"), || {
                        out.to_string()
                    })
                },
            },
            Case {
                name: "compare_a_report_with_a_key_given_twice",
                check: |d| {
                    // serde_json's Value keeps the last of two values of one key without a
                    // word: the value compared was not the first one a reader sees
                    let a = d.join("a.json");
                    let b = d.join("b.json");
                    std::fs::write(&a, r#"{"f1_hz": 930, "servo": {"sas": {"x": 1, "x": 2}}}"#)
                        .unwrap();
                    std::fs::write(&b, r#"{"f1_hz": 930, "servo": {"sas": {"x": 1}}}"#).unwrap();
                    let o = run(&["compare", a.to_str().unwrap(), b.to_str().unwrap()]);
                    expect(&o, 2, &["a.json", "\"servo.sas.x\" twice"])
                },
            },
            Case {
                name: "compare_a_report_above_the_cap_is_not_read",
                check: |d| {
                    let a = d.join("a.json");
                    let f = std::fs::File::create(&a).unwrap();
                    f.set_len(40 << 20).unwrap();
                    let o = run_bounded(&["compare", a.to_str().unwrap(), "README.md"]);
                    expect(&o, 2, &["a.json", "bytes"])
                },
            },
            Case {
                name: "a_memory_estimate_counts_the_threads_that_run",
                check: |d| {
                    // One gap and one current: one solve at a time, whatever the pool. The
                    // limit allows one solve of the coarse mesh, not 64.
                    let g = design_file(d, "p.toml", &[], "");
                    let o = run_in(
                        &root(),
                        &[
                            "solve",
                            &g,
                            "--gap-um",
                            "62.4",
                            "--current-a",
                            "0.1",
                            "--order",
                            "linear",
                            "--mesh-scale",
                            "2",
                        ],
                        &[
                            ("RAYON_NUM_THREADS", "64"),
                            ("STIFFACT_MEMORY_LIMIT_GB", "0.02"),
                        ],
                    );
                    expect(&o, 0, &[])
                },
            },
        ],
    );
}

// ---------------------------------------------------------------------------------------------
// No absurd success: values outside the plausibility table are refused, whatever their source

/// A refusal of an edited design file: `(name, edits, extra text, command, needles)`.
type FileCase = (
    &'static str,
    &'static [(&'static str, &'static str)],
    &'static str,
    &'static str,
    &'static [&'static str],
);

const FILE_CASES: &[FileCase] = &[
    (
        "a_coordinate_moving_with_2g",
        &[("\"3.2 + g\", \"3.9 + g\"", "\"3.2 + 2*g\", \"3.9 + 2*g\"")],
        "",
        "mesh",
        &["plate", "rect[2]", "factor of g", "moves with the plate"],
    ),
    (
        "a_coordinate_moving_against_the_gap",
        &[("\"3.2 + g\", \"3.9 + g\"", "\"3.2 - g\", \"3.9 - g\"")],
        "",
        "mesh",
        &["plate", "factor of g"],
    ),
    (
        "fractional_turns",
        &[("turns = 252,", "turns = 252.5,")],
        "",
        "mesh",
        &["coil.turns", "252.5", "whole number"],
    ),
    (
        "a_resistivity_of_0",
        &[],
        "[materials.mysteel]\nlike = \"S15C\"\nresistivity_ohm_m = 0.0\n",
        "mesh",
        &["materials.mysteel.resistivity_ohm_m", "eddy = false"],
    ),
    (
        "a_spring_1e_9_mm_wide",
        &[("arm_width_mm = 1.5 ", "arm_width_mm = 1e-9")],
        "",
        "mechanics",
        &["[spring] arm_width_mm", "1e-9", "[0.01, 100]"],
    ),
    (
        "a_spring_100_mm_thick",
        &[("thickness_mm = 0.1 ", "thickness_mm = 100")],
        "",
        "mechanics",
        &["[spring] thickness_mm", "100 mm", "[0.005, 5]"],
    ),
    (
        "a_damping_ratio_of_5",
        &[("damping_ratio = 0.02", "damping_ratio = 5")],
        "",
        "mechanics",
        &["[moving] damping_ratio"],
    ),
    (
        "a_carriage_of_10_kg_m2",
        &[("inertia_kg_m2 = 6.4e-6", "inertia_kg_m2 = 10")],
        "",
        "mechanics",
        &["[carriage] inertia_kg_m2"],
    ),
    (
        "a_friction_coefficient_of_1e6",
        &[("friction_coefficient = 0.3", "friction_coefficient = 1e6")],
        "",
        "mechanics",
        &["[contact] friction_coefficient"],
    ),
    (
        "requirements_of_1e300_n",
        &[],
        "[requirements]\ncontact_force_min_n = 1e300\n",
        "sensitivities",
        &["requirements.contact_force_min_n", "1e300 N", "[0, 1000] N"],
    ),
    (
        "mesh_refine_below_the_readmes_range",
        &[("gap_layers = 4", "gap_layers = 4\nrefine = 0.005")],
        "",
        "mesh",
        &["mesh.refine", "0.01"],
    ),
];

fn file_case(dir: &Path, c: &FileCase) -> Check {
    let (_, edits, extra, cmd, needles) = *c;
    let g = design_file(dir, "p.toml", edits, extra);
    expect(&run(&[cmd, &g]), 2, needles)
}

fn a_polygon_of(n: usize) -> String {
    let mut pts: Vec<String> = (0..n - 2)
        .map(|k| format!("[{:.9}, 0.85]", 2.75 + 3.4 * k as f64 / (n - 3) as f64))
        .collect();
    pts.push("[6.15, 3.05]".into());
    pts.push("[2.75, 3.05]".into());
    format!("polygon = [{}]", pts.join(", "))
}

fn map_case(dir: &Path, change: fn(f64) -> f64, needles: &[&str]) -> Check {
    let g = design_file(dir, "p.toml", &[], "");
    let mut map = serde_json::json!({
        "gaps_m": [1e-5, 5e-5, 1e-4, 2e-4],
        "currents_a": [0.0, 0.1, 0.2],
        "force_n": [0.0, 3.0, 9.0, 0.0, 1.5, 5.0, 0.0, 0.5, 2.0, 0.0, 0.2, 0.8],
        "flux_linkage_wb": [0.0, 3e-3, 5e-3, 0.0, 2e-3, 4e-3, 0.0, 1e-3, 2e-3, 0.0, 5e-4, 1e-3],
    });
    let f: Vec<f64> = map["force_n"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| change(v.as_f64().unwrap()))
        .collect();
    map["force_n"] = serde_json::json!(f);
    let p = dir.join("map.json");
    std::fs::write(&p, map.to_string()).unwrap();
    expect(
        &run(&["mechanics", &g, "--map", p.to_str().unwrap()]),
        2,
        needles,
    )
}

fn calibrate(args: &[&str]) -> Output {
    let mut a = vec!["calibrate", "geometries/prototype.toml"];
    a.extend(args);
    run(&a)
}

#[test]
fn no_absurd_success() {
    let mut cases: Vec<Case> = Vec::new();
    // The file refusals, one case each (a fn pointer cannot capture: index the table).
    macro_rules! file_cases {
        ($($i:literal),*) => {
            $(cases.push(Case { name: FILE_CASES[$i].0, check: |d| file_case(d, &FILE_CASES[$i]) });)*
        };
    }
    file_cases!(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10);
    macro_rules! flag_cases {
        ($table:ident: $($i:literal),*) => {
            $(cases.push(Case { name: $table[$i].0, check: |d| flag_case(d, &$table[$i]) });)*
        };
    }
    flag_cases!(ABSURD_FLAG_CASES: 0, 1, 2, 3, 4, 5, 6);
    cases.extend([
        Case {
            name: "merge_pareto_a_feasible_point_with_a_negative_force",
            check: |d| {
                let o = merge_fronts(d, |j| {
                    let p = &mut j["front"]["points"][0];
                    p["b"] = (-5.0).into();
                    p["detail"]["quantities"][0] = (-5.0).into();
                });
                expect(&o, 2, &["point 0", "feasible", "contact_force_n >= 0.03"])
            },
        },
        Case {
            name: "merge_pareto_a_point_whose_a_is_not_its_own",
            check: |d| {
                let o = merge_fronts(d, |j| j["front"]["points"][0]["a"] = 1.0.into());
                expect(&o, 2, &["point 0", "magnet_volume_mm3"])
            },
        },
    ]);
    cases.extend([
        Case {
            name: "a_map_of_1e300_n",
            check: |d| {
                map_case(
                    d,
                    |f| if f > 0.0 { 1e300 } else { f },
                    &["--map", "force_n[1]", "1e300"],
                )
            },
        },
        Case {
            name: "a_repulsive_map",
            check: |d| map_case(d, |f| -f, &["--map", "force_n[1]", "-3 N", "attractive"]),
        },
        Case {
            name: "transient_t_end_1e300_ms",
            check: |_| {
                let o = run(&[
                    "transient",
                    "geometries/prototype.toml",
                    "--current-a",
                    "0.1",
                    "--t-end-ms",
                    "1e300",
                ]);
                expect(&o, 2, &["--t-end-ms", "1e300", "(0, 1000]"])
            },
        },
        Case {
            name: "a_fit_without_bounds_keeps_to_the_plausible_range",
            check: |_| {
                // k = 1e-3 N/m needs an arm far narrower than any spring: the fit stops at the
                // table's 0.01 mm and fails its check instead of writing 2.8e-7 mm.
                let o = calibrate(&[
                    "--target",
                    "spring_k_n_per_m=0.001",
                    "--fit",
                    "spring.arm_width_mm",
                    "--json",
                ]);
                expect(&o, 1, &["missed by", "spring.arm_width_mm = 0.01"])?;
                let v: serde_json::Value = serde_json::from_slice(&o.stdout)
                    .map_err(|e| format!("stdout is not the JSON: {e}"))?;
                ensure(
                    v["params"][0]["lo"] == 0.01 && v["converged"] == false,
                    || format!("{}", v["params"][0]),
                )
            },
        },
        Case {
            name: "a_calibration_that_misses_its_target_is_not_converged",
            check: |d| {
                let out = d.join("o");
                let o = calibrate(&[
                    "--target",
                    "spring_k_n_per_m=50000",
                    "--fit",
                    "spring.arm_width_mm=1.0:2.0",
                    "--out",
                    out.to_str().unwrap(),
                ]);
                expect(
                    &o,
                    1,
                    &["spring_k_n_per_m=50000", "missed by", "no file written"],
                )?;
                ensure(!out.exists(), || {
                    "the failed calibration wrote --out".into()
                })
            },
        },
        Case {
            name: "a_duplicate_fit_path",
            check: |_| {
                let o = calibrate(&[
                    "--target",
                    "spring_k_n_per_m=5000",
                    "--fit",
                    "spring.arm_width_mm=1.0:2.0",
                    "--fit",
                    "spring.arm_width_mm=1.0:2.0",
                ]);
                expect(&o, 2, &["--fit spring.arm_width_mm", "twice"])
            },
        },
        Case {
            name: "a_sigma_of_1e_300",
            check: |_| {
                let o = calibrate(&[
                    "--target",
                    "spring_k_n_per_m=5000+-1e-300",
                    "--fit",
                    "spring.arm_width_mm=1.0:2.0",
                ]);
                expect(&o, 2, &["--target spring_k_n_per_m=5000+-1e-300", "SIGMA"])
            },
        },
        Case {
            name: "fitting_a_whole_number",
            check: |_| {
                let o = calibrate(&["--target", "spring_k_n_per_m=5000", "--fit", "spring.arms"]);
                expect(&o, 2, &["--fit spring.arms", "whole number"])
            },
        },
        Case {
            name: "a_fit_range_outside_the_plausible_one",
            check: |_| {
                let o = calibrate(&[
                    "--target",
                    "spring_k_n_per_m=5000",
                    "--fit",
                    "spring.arm_width_mm=0:2",
                ]);
                expect(&o, 2, &["--fit spring.arm_width_mm=0:2", "[0.01, 100]"])
            },
        },
    ]);
    run_class("absurd", &cases);
}

// ---------------------------------------------------------------------------------------------
// Bounded time: refused up front, or the cost said before starting

#[test]
fn bounded_time() {
    run_class(
        "hang",
        &[
            Case {
                name: "twenty_one_snapshots",
                check: |d| {
                    let t: Vec<String> = (1..=21).map(|k| format!("{}", 0.05 * k as f64)).collect();
                    let o = run(&[
                        "transient",
                        "geometries/prototype.toml",
                        "--current-a",
                        "0.1",
                        "--snapshots-ms",
                        &t.join(","),
                        "--out",
                        d.join("o").to_str().unwrap(),
                    ]);
                    expect(&o, 2, &["--snapshots-ms", "21", "0-20"])
                },
            },
            Case {
                name: "two_snapshots_of_one_file_name",
                check: |d| {
                    let o = run(&[
                        "transient",
                        "geometries/prototype.toml",
                        "--current-a",
                        "0.1",
                        "--snapshots-ms",
                        "0.1,0.1000004",
                        "--out",
                        d.join("o").to_str().unwrap(),
                    ]);
                    expect(&o, 2, &["--snapshots-ms", "0.1000004", "within 0.001 ms"])
                },
            },
            Case {
                name: "a_snapshot_a_nanosecond_after_the_start",
                check: |d| {
                    let o = run(&[
                        "transient",
                        "geometries/prototype.toml",
                        "--current-a",
                        "0.1",
                        "--snapshots-ms",
                        "1e-6",
                        "--out",
                        d.join("o").to_str().unwrap(),
                    ]);
                    expect(&o, 2, &["--snapshots-ms", "of 0 ms"])
                },
            },
            Case {
                name: "a_40007_point_polygon_is_refused_at_once",
                check: |d| {
                    let poly = a_polygon_of(40_007);
                    let g = design_file(
                        d,
                        "p.toml",
                        &[("rect = [2.75, 6.15, 0.85, 3.05]", &poly)],
                        "",
                    );
                    let t0 = std::time::Instant::now();
                    let o = run(&["mesh", &g]);
                    expect(&o, 2, &["polygon (vertices)", "40007", "3-1000"])?;
                    ensure(t0.elapsed().as_secs_f64() < 20.0, || {
                        format!("took {:.1} s", t0.elapsed().as_secs_f64())
                    })
                },
            },
            Case {
                name: "a_fillet_that_makes_too_many_vertices",
                check: |d| {
                    let g = design_file(
                        d,
                        "p.toml",
                        &[(
                            "rect = [2.75, 6.15, 0.85, 3.05]",
                            "rect = [2.75, 6.15, 0.85, 3.05]\nfillets = [{ corner = 0, radius_mm = 0.1, segments = 1000 }, { corner = 1, radius_mm = 0.1, segments = 1000 }]",
                        )],
                        "",
                    );
                    expect(&run(&["mesh", &g]), 2, &["fillet arcs included", "3-1000"])
                },
            },
            Case {
                name: "a_pareto_shard_with_no_point_of_its_own_is_refused",
                check: |d| {
                    // shard 5 of 6 of a 3-point front holds no point: it would run the two
                    // anchors (a minute) for nothing
                    let mut args: Vec<&str> = OPT.to_vec();
                    let out = d.join("o");
                    args.extend([
                        "--pareto",
                        "contact_force_n:max,magnet_volume_mm3:min",
                        "--points",
                        "3",
                        "--shard",
                        "5/6",
                        "--out",
                        out.to_str().unwrap(),
                    ]);
                    expect(&run(&args), 2, &["--shard 5/6", "at most 3 shards"])
                },
            },
            Case {
                name: "a_study_shard_with_no_point_of_its_own_is_refused",
                check: |d| {
                    // shard 5 of 6 of a 2-point grid takes no point: it wrote an empty study
                    // and exited 0
                    let g = design_file(d, "p.toml", &[], "");
                    let out = d.join("o");
                    let o = run(&[
                        "study",
                        &g,
                        "--vary",
                        "contact.clearance_um=40:50:2",
                        "--shard",
                        "5/6",
                        "--out",
                        out.to_str().unwrap(),
                    ]);
                    expect(&o, 2, &["--shard 5/6", "at most 2 shards"])?;
                    ensure(!out.exists(), || "a refused shard wrote --out".into())
                },
            },
            Case {
                name: "a_long_transient_says_its_cost_before_starting",
                check: |d| {
                    let g = d.join("prototype.toml");
                    std::fs::write(&g, super::bundled::hand_tuned_text("prototype.toml")).unwrap();
                    let o = run(&[
                        "transient",
                        g.to_str().unwrap(),
                        "--current-a",
                        "0.1",
                        "--fixed",
                        "--order",
                        "linear",
                        "--mesh-scale",
                        "0.8",
                        "--t-end-ms",
                        "0.002",
                    ]);
                    expect(&o, 0, &["mesh nodes: expect about", "s of CPU"])
                },
            },
        ],
    );
}

// ---------------------------------------------------------------------------------------------
// Clear and consistent exits

#[test]
fn clear_and_consistent_exits() {
    let mut cases: Vec<Case> = Vec::new();
    macro_rules! flag_cases {
        ($($i:literal),*) => {
            $(cases.push(Case {
                name: EXIT_FLAG_CASES[$i].0,
                check: |d| flag_case(d, &EXIT_FLAG_CASES[$i]),
            });)*
        };
    }
    flag_cases!(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21);
    cases.extend(newer_command_refusals());
    cases.push(Case {
        name: "two_hand_written_pareto_shards_merge",
        check: |d| {
            let o = merge_fronts(d, |_| {});
            expect(&o, 0, &[])?;
            let m = d.join("m");
            ensure(
                (0..3).all(|k| m.join(format!("points/point-{k}.toml")).is_file()),
                || format!("merged: {:?}", listing(&m)),
            )
        },
    });
    cases.extend([
        Case {
            name: "a_shard_whose_points_all_fail_exits_0_and_says_so",
            check: |d| {
                let g = design_file(d, "p.toml", &[], "");
                let o = run(&[
                    "study",
                    &g,
                    "--vary",
                    "contact.clearance_um=70:80:2",
                    "--shard",
                    "1/2",
                    "--out",
                    d.join("s1").to_str().unwrap(),
                ]);
                expect(
                    &o,
                    0,
                    &[
                        "shard 1/2",
                        "every one of the 1 study points failed",
                        "merge",
                    ],
                )
            },
        },
        Case {
            name: "a_merged_study_whose_points_all_fail_exits_1",
            check: |d| {
                let a = shard_dir(
                    d,
                    "a",
                    &study_json(r#"{"index": 1, "count": 2}"#, 2, &[failed(0)]),
                );
                let b = shard_dir(
                    d,
                    "b",
                    &study_json(r#"{"index": 2, "count": 2}"#, 2, &[failed(1)]),
                );
                let m = d.join("m");
                let o = run(&merge_args(&a, &b, &m));
                expect(&o, 1, &["every one of the 2 study points failed"])?;
                ensure(m.join("study.json").is_file(), || {
                    "merge wrote nothing".into()
                })
            },
        },
        Case {
            name: "two_hand_written_shards_merge",
            check: |d| {
                let (a, b) = two_shards(d);
                let m = d.join("m");
                let o = run(&merge_args(&a, &b, &m));
                expect(&o, 0, &[])?;
                let csv = std::fs::read_to_string(m.join("study.csv")).unwrap_or_default();
                ensure(csv.lines().count() >= 3, || csv.clone())
            },
        },
        Case {
            name: "a_negative_mechanics_current_names_the_flag",
            check: |_| {
                expect(
                    &run(&["mechanics", "geometries/prototype.toml", "--current-a=-1"]),
                    2,
                    &["--current-a"],
                )
            },
        },
        Case {
            name: "a_voltage_step_of_1e5_v_names_the_flag",
            check: |_| {
                expect(
                    &run(&[
                        "transient",
                        "geometries/prototype.toml",
                        "--voltage-v",
                        "1e5",
                    ]),
                    2,
                    &["--voltage-v", "(0, 1000]"],
                )
            },
        },
        Case {
            name: "a_transient_rtol_of_1_names_the_flag",
            check: |_| {
                expect(
                    &run(&[
                        "transient",
                        "geometries/prototype.toml",
                        "--current-a",
                        "0.1",
                        "--rtol",
                        "1",
                    ]),
                    2,
                    &["--rtol", "[1e-8, 0.1]"],
                )
            },
        },
        Case {
            name: "a_calibrate_max_iterations_of_0_names_the_flag",
            check: |_| {
                expect(
                    &calibrate(&[
                        "--target",
                        "f1_hz=930",
                        "--fit",
                        "spring.arm_width_mm=1:2",
                        "--max-iterations",
                        "0",
                    ]),
                    2,
                    &["--max-iterations", "1-1000"],
                )
            },
        },
        Case {
            name: "a_study_grid_beyond_any_count_is_refused_without_overflow",
            check: |d| {
                let v = "spring.thickness_mm=0.05:0.06:10000";
                let o = run(&[
                    "study",
                    "geometries/prototype.toml",
                    "--vary",
                    v,
                    "--vary",
                    "spring.arm_width_mm=1:2:10000",
                    "--vary",
                    "contact.clearance_um=40:50:10000",
                    "--vary",
                    "gap.nominal_um=60:70:10000",
                    "--vary",
                    "moving.tip_height_mm=3:4:10000",
                    "--out",
                    d.join("o").to_str().unwrap(),
                ]);
                expect(&o, 2, &["--vary", "more than 10000 points"])
            },
        },
    ]);
    run_class("exit", &cases);
}

/// The refusals of `sensitivities` and `probe` (no solve before them).
fn newer_command_refusals() -> Vec<Case> {
    vec![
        Case {
            name: "optimize_a_fill_factor_of_a_file_without_a_wire_diameter",
            check: |d| {
                let f = design_file(d, "nowire.toml", &[("wire_diameter_mm = 0.07, ", "")], "");
                let out = d.join("o");
                let o = run(&[
                    "optimize",
                    &f,
                    "--vary",
                    "region.bobbin.rect.1=2.0:2.6",
                    "--minimize",
                    "magnet_volume_mm3",
                    "--require",
                    "coil_fill_factor<=0.5",
                    "--out",
                    out.to_str().unwrap(),
                ]);
                expect(
                    &o,
                    2,
                    &[
                        "--require coil_fill_factor<=0.5",
                        "nowire.toml",
                        "no coil",
                        "wire_diameter_mm",
                    ],
                )?;
                ensure(!out.exists(), || "a refused run wrote --out".into())
            },
        },
        Case {
            name: "sensitivities_of_an_unknown_quantity",
            check: |_| {
                refused(
                    &[
                        "sensitivities",
                        "geometries/prototype.toml",
                        "--of",
                        "bogus",
                    ],
                    &["--of bogus", "not a quantity"],
                )
            },
        },
        Case {
            name: "sensitivities_of_one_quantity_twice",
            check: |_| {
                refused(
                    &[
                        "sensitivities",
                        "geometries/prototype.toml",
                        "--of",
                        "f1_hz",
                        "--of",
                        "f1_hz",
                    ],
                    &["--of f1_hz", "given twice"],
                )
            },
        },
        Case {
            name: "sensitivities_top_0",
            check: |_| {
                refused(
                    &["sensitivities", "geometries/prototype.toml", "--top", "0"],
                    &["--top", "1-1000"],
                )
            },
        },
        Case {
            name: "probe_at_a_point_outside_the_domain",
            check: |_| {
                refused(
                    &[
                        "probe",
                        "geometries/prototype.toml",
                        "--gap-um",
                        "62.4",
                        "--current-a",
                        "0.1",
                        "--at",
                        "1e6,1",
                    ],
                    &["--at 1e6,1", "outside the mesh"],
                )
            },
        },
        Case {
            name: "probe_at_nan",
            check: |_| {
                refused(
                    &[
                        "probe",
                        "geometries/prototype.toml",
                        "--gap-um",
                        "62.4",
                        "--current-a",
                        "0.1",
                        "--at",
                        "NaN,1",
                    ],
                    &["--at NaN,1", "not finite"],
                )
            },
        },
        Case {
            name: "probe_at_1001_points",
            check: |_| {
                let mut args = vec![
                    "probe".to_string(),
                    "geometries/prototype.toml".into(),
                    "--gap-um".into(),
                    "62.4".into(),
                    "--current-a".into(),
                    "0.1".into(),
                ];
                for k in 0..1001 {
                    args.push(format!("--at={},1", 0.5 + 1e-3 * k as f64));
                }
                let a: Vec<&str> = args.iter().map(String::as_str).collect();
                refused(&a, &["--at", "1001 points", "at most 1000"])
            },
        },
    ]
}
