//! A fuzz suite (proptest, a few seconds each in `cargo test`) of the four readers of files a
//! user or another stiffact run hands over: the geometry-file reader, the shard record readers
//! of `merge` (study records and Pareto front records) and `compare`'s report reader. On arbitrary bytes and on hostile mutations of valid
//! documents each returns a value or an error, never panics, and what it returns stays within
//! the plausibility table's bounds (so the memory a parse holds is bounded by the table, not by
//! the input; the binary's peak memory on the largest inputs is measured in `hostile_cases`).

use proptest::prelude::*;
use stiffact::design::pareto_record;
use stiffact::design::shard::{self, ShardRecord};
use stiffact::geometry::Geometry;

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Values that break readers: extremes, non-numbers, wrong types, multi-byte text.
const HOSTILE: &[&str] = &[
    "1e300",
    "-1e300",
    "0",
    "-0",
    "-1",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "2.5",
    "1e12",
    "\"3 + 2*g\"",
    "\"3 - g\"",
    "\"g\"",
    "\"\"",
    "\"Ä\"",
    "[]",
    "{}",
    "[[0, 0]]",
    "true",
    "18446744073709551616",
    "null",
];

/// `text` with its `k`-th number (counting from the start, cyclically) replaced by `value`.
fn replace_number(text: &str, k: usize, value: &str) -> String {
    let bytes = text.as_bytes();
    let mut starts = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let prev_ok = i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_');
        if prev_ok
            && (c.is_ascii_digit()
                || (c == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit)))
        {
            let mut j = i + 1;
            while j < bytes.len() && (bytes[j].is_ascii_digit() || b".eE+-".contains(&bytes[j])) {
                j += 1;
            }
            starts.push((i, j));
            i = j;
        } else {
            i += 1;
        }
    }
    if starts.is_empty() {
        return text.to_string();
    }
    let (a, b) = starts[k % starts.len()];
    format!("{}{value}{}", &text[..a], &text[b..])
}

/// A mutation of a valid document: a number replaced, a line dropped or doubled, the text cut.
#[derive(Debug, Clone)]
enum Mutation {
    Number(usize, usize),
    DropLine(usize),
    DoubleLine(usize),
    Cut(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), 0..HOSTILE.len()).prop_map(|(k, v)| Mutation::Number(k, v)),
        1 => any::<usize>().prop_map(Mutation::DropLine),
        1 => any::<usize>().prop_map(Mutation::DoubleLine),
        1 => any::<usize>().prop_map(Mutation::Cut),
    ]
}

fn mutate(text: &str, ms: &[Mutation]) -> String {
    let mut t = text.to_string();
    for m in ms {
        t = match m {
            Mutation::Number(k, v) => replace_number(&t, *k, HOSTILE[*v]),
            Mutation::DropLine(k) | Mutation::DoubleLine(k) => {
                let mut lines: Vec<&str> = t.lines().collect();
                if lines.is_empty() {
                    continue;
                }
                let i = k % lines.len();
                if matches!(m, Mutation::DropLine(_)) {
                    lines.remove(i);
                } else {
                    lines.insert(i, lines[i]);
                }
                lines.join("\n")
            }
            Mutation::Cut(k) => {
                let chars: Vec<char> = t.chars().collect();
                let n = k % (chars.len() + 1);
                chars[..n].iter().collect()
            }
        };
    }
    t
}

/// A geometry the reader accepted keeps to the table: finite coordinates within it, whole
/// turns, gap factors 0 or 1, polygons within the vertex limit.
fn assert_plausible(g: &Geometry) -> Result<(), TestCaseError> {
    use stiffact::limits::geometry as lim;
    for r in &g.regions {
        let v = r.shape.vertices();
        prop_assert!(v.len() <= lim::POLYGON_VERTICES.max_count());
        for c in r.shape.coords() {
            prop_assert!(c.base_m.is_finite() && c.base_m.abs() <= 1.0);
            prop_assert!(c.gap_factor == 0.0 || c.gap_factor == 1.0);
        }
        if let Some(c) = &r.coil {
            prop_assert!(c.turns >= 1.0 && c.turns.fract() == 0.0);
        }
    }
    prop_assert!(g.gap.min_m > 0.0 && g.gap.max_m <= 1e-2);
    Ok(())
}

fn prototype() -> &'static str {
    static T: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    T.get_or_init(|| super::bundled::hand_tuned_text("prototype.toml"))
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn the_geometry_reader_never_panics_on_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..2048)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = Geometry::from_str(&text, "fuzz.toml");
    }

    #[test]
    fn the_geometry_reader_refuses_or_keeps_to_the_table_on_mutated_files(ms in prop::collection::vec(mutation(), 1..4)) {
        let text = mutate(prototype(), &ms);
        if let Ok(g) = Geometry::from_str(&text, "fuzz.toml") {
            assert_plausible(&g)?;
            // The mechanics sections of an accepted file are read by the same table.
            let _ = stiffact::mechanics::MechanicsInput::from_geometry(&g);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Shard records

fn point(k: u64) -> serde_json::Value {
    serde_json::json!({"index": k, "values": [0.05], "status": "failed", "stage": "mechanics", "error": "x"})
}

fn record(index: u64, count: u64, total: u64) -> serde_json::Value {
    let pts: Vec<serde_json::Value> = (0..total)
        .filter(|k| count > 0 && k % count == index.wrapping_sub(1))
        .map(point)
        .collect();
    serde_json::json!({
        "format_version": stiffact::report::data::FORMAT_VERSION,
        "input_sha256": "2a1aa43665967b6bae4d366027a8ec2db93af1e48d828ac5d0930b01f09d7db9",
        "total_points": total,
        "shard": {"index": index, "count": count},
        "vary": [{"path": "spring.thickness_mm", "from": 0.05, "to": 0.06, "n": total}],
        "points": pts,
    })
}

/// Any JSON value, a few levels deep.
fn json_value() -> impl Strategy<Value = serde_json::Value> {
    let leaf = prop_oneof![
        Just(serde_json::Value::Null),
        any::<bool>().prop_map(serde_json::Value::from),
        any::<i64>().prop_map(serde_json::Value::from),
        any::<f64>().prop_map(|f| serde_json::json!(f)),
        "[a-zÄ0-9_ ]{0,12}".prop_map(serde_json::Value::from),
    ];
    leaf.prop_recursive(4, 64, 8, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..8).prop_map(serde_json::Value::from),
            prop::collection::btree_map("[a-z_]{1,12}", inner, 0..8)
                .prop_map(|m| serde_json::Value::Object(m.into_iter().collect())),
        ]
    })
}

/// The keys a record holds, to overwrite with hostile values.
const RECORD_KEYS: &[&str] = &[
    "format_version",
    "input_sha256",
    "total_points",
    "shard",
    "vary",
    "points",
    "samples",
    "seed",
    "paths",
];

fn parse(bytes: &[u8]) -> Result<ShardRecord, shard::MergeError> {
    ShardRecord::parse(
        bytes,
        "fuzz",
        ("study.json", "points"),
        stiffact::report::data::FORMAT_VERSION,
    )
}

fn assert_bounded(r: &ShardRecord) -> Result<(), TestCaseError> {
    let lim = &stiffact::limits::flags::STUDY_POINTS;
    prop_assert!(r.header.total_points <= lim.max_count());
    prop_assert!(r.points.len() <= lim.max_count());
    if let Some(s) = r.header.shard {
        prop_assert!(s.index >= 1 && s.index <= s.count && s.count <= shard::MAX_SHARDS);
    }
    for p in &r.points {
        prop_assert!(p.index < r.header.total_points);
        prop_assert!(p.values.len() <= stiffact::limits::files::STUDY_POINT_VALUES.max_count());
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn the_shard_reader_never_panics_on_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..2048)) {
        if let Ok(r) = parse(&bytes) {
            assert_bounded(&r)?;
        }
    }

    #[test]
    fn the_shard_reader_and_merge_hold_on_hostile_headers(
        index in prop_oneof![Just(0u64), Just(1), Just(2), Just(3), Just(u64::MAX), any::<u64>()],
        count in prop_oneof![Just(0u64), Just(1), Just(2), Just(10_001), Just(u64::MAX), any::<u64>()],
        total in 0u64..6,
        key in 0..RECORD_KEYS.len(),
        value in json_value(),
        replace in any::<bool>(),
    ) {
        let mut r = record(index, count, total);
        if replace {
            r[RECORD_KEYS[key]] = value;
        }
        let bytes = serde_json::to_vec(&r).unwrap();
        if let Ok(rec) = parse(&bytes) {
            assert_bounded(&rec)?;
            let other = parse(&serde_json::to_vec(&record(2, 2, total)).unwrap());
            let mut set = vec![rec];
            set.extend(other.ok());
            let _ = shard::merge(set);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// compare's report reader

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn the_report_reader_never_panics_on_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..2048)) {
        let _ = stiffact::cli::compare::parse_report(&bytes);
    }

    #[test]
    fn comparing_any_two_reports_never_panics(a in json_value(), b in json_value(), text in "[aÄ€😀/._ ]{0,40}") {
        let wrap = |v: serde_json::Value| serde_json::json!({"f1_hz": 930.0, "source": text.clone(), "x": v});
        let (a, b) = (wrap(a), wrap(b));
        for v in [&a, &b] {
            let bytes = serde_json::to_vec(v).unwrap();
            prop_assert!(stiffact::cli::compare::parse_report(&bytes).is_ok());
        }
        let c = stiffact::report::compare::compare(&a, &b);
        let _ = stiffact::report::compare::comparison_text(&c, &text, "b.json");
    }
}

// ---------------------------------------------------------------------------------------------
// Pareto front records (`pareto.json` of `optimize --pareto --shard I/S`)

fn parse_front(
    bytes: &[u8],
) -> Result<pareto_record::FrontRecord<stiffact::design::pareto::PointDetail>, shard::MergeError> {
    pareto_record::parse_record(bytes, "fuzz", stiffact::report::data::FORMAT_VERSION)
}

/// Paths into a front record to overwrite with hostile values.
const FRONT_KEYS: &[&[&str]] = &[
    &["format_version"],
    &["total_points"],
    &["shard"],
    &["request"],
    &["front", "n"],
    &["front", "a"],
    &["front", "levels"],
    &["front", "anchors"],
    &["front", "points"],
    &["front", "points", "0", "k"],
    &["front", "points", "0", "x"],
    &["front", "points", "0", "a"],
    &["front", "points", "0", "status"],
    &["front", "points", "0", "detail"],
];

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn the_front_reader_never_panics_on_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..2048)) {
        let _ = parse_front(&bytes);
    }

    #[test]
    fn the_front_reader_and_merge_hold_on_hostile_values(
        key in 0..FRONT_KEYS.len(),
        value in json_value(),
        replace in any::<bool>(),
    ) {
        use super::hostile_cases::{front_json, front_point};
        let mut r = front_json(1, vec![front_point(0), front_point(2)]);
        if replace {
            let mut at = &mut r;
            for k in FRONT_KEYS[key] {
                at = match k.parse::<usize>() {
                    Ok(i) => &mut at[i],
                    Err(_) => &mut at[*k],
                };
            }
            *at = value;
        }
        if let Ok(rec) = parse_front(&serde_json::to_vec(&r).unwrap()) {
            let n = rec.front.n;
            prop_assert!((2..=100).contains(&n) && rec.front.levels.len() == n - 2);
            prop_assert!(rec.front.points.iter().all(|p| p.k < n));
            let other = parse_front(&serde_json::to_vec(&front_json(2, vec![front_point(1)])).unwrap());
            prop_assert!(other.is_ok());
            let set = vec![("a".to_string(), rec), ("b".to_string(), other.unwrap())];
            let _ = pareto_record::merge(set);
        }
    }
}
