//! `stiffact compare A.json B.json`: what changed between two design reports (`report.json`),
//! and by how much. Both documents are flattened to dotted paths (`mechanics.carriage.f1_hz`,
//! `requirements[contact force].pass`); numbers that differ are listed with the absolute and
//! relative change, booleans and texts that differ with both values, and keys present in one
//! document only as added or removed. Long arrays (sweep points, traces, curves) are summarised
//! by their length: the headline numbers and the scalars derived from them say what changed.

use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;

/// Arrays longer than this are compared by length only.
const MAX_ARRAY: usize = 16;

/// Keys that change on every run and say nothing about the design.
const VOLATILE: [&str; 4] = [
    "provenance.date_utc",
    "provenance.threads",
    "timings",
    "magnetics.elapsed_s",
];

/// One difference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Change {
    /// Path of the value in the report's JSON: keys joined by `.`, array elements in `[]` (by
    /// `name` where they have one, else by index).
    pub path: String,
    /// The value in A and in B as text ("" when absent).
    pub a: String,
    /// The value in B as text ("" when absent).
    pub b: String,
    /// B - A for numbers.
    pub delta: Option<f64>,
    /// (B - A) / |A| for numbers with A != 0.
    pub relative: Option<f64>,
}

/// The comparison: headline changes first (top-level summary numbers and requirement
/// verdicts), then everything else.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// Changes of the top-level summary numbers and of the requirement verdicts.
    pub headline: Vec<Change>,
    /// Every other change, by path.
    pub other: Vec<Change>,
    /// Number of leaf values compared.
    pub compared: usize,
}

fn flatten(prefix: &str, v: &Value, out: &mut BTreeMap<String, Value>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&p, x, out);
            }
        }
        Value::Array(a) if a.len() > MAX_ARRAY => {
            out.insert(format!("{prefix}.len"), Value::from(a.len()));
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                // requirements are named: index them by name so a reordering is no change
                let key = x
                    .get("name")
                    .and_then(Value::as_str)
                    .map_or_else(|| i.to_string(), str::to_string);
                flatten(&format!("{prefix}[{key}]"), x, out);
            }
        }
        other => {
            out.insert(prefix.to_string(), other.clone());
        }
    }
}

fn text(v: Option<&Value>) -> String {
    match v {
        None => String::new(),
        Some(Value::String(s)) => s.clone(),
        Some(x) => x.to_string(),
    }
}

/// Compares two report documents.
pub fn compare(a: &Value, b: &Value) -> Comparison {
    let (mut fa, mut fb) = (BTreeMap::new(), BTreeMap::new());
    flatten("", a, &mut fa);
    flatten("", b, &mut fb);
    let volatile = |p: &str| {
        VOLATILE
            .iter()
            .any(|v| p == *v || p.starts_with(&format!("{v}.")) || p.starts_with(&format!("{v}[")))
    };
    let mut keys: Vec<&String> = fa.keys().chain(fb.keys()).collect();
    keys.sort();
    keys.dedup();
    let (mut headline, mut other) = (Vec::new(), Vec::new());
    let mut compared = 0;
    for k in keys {
        if volatile(k) {
            continue;
        }
        compared += 1;
        let (x, y) = (fa.get(k), fb.get(k));
        if x == y {
            continue;
        }
        let (delta, relative) = match (x.and_then(Value::as_f64), y.and_then(Value::as_f64)) {
            (Some(p), Some(q)) => (Some(q - p), (p != 0.0).then(|| (q - p) / p.abs())),
            _ => (None, None),
        };
        let c = Change {
            path: k.clone(),
            a: text(x),
            b: text(y),
            delta,
            relative,
        };
        let top = !k.contains('.') && !k.contains('[');
        let verdict = k.starts_with("requirements[")
            && (k.ends_with(".pass") || k.ends_with(".limit") || k.ends_with(".value"));
        if top || verdict {
            headline.push(c);
        } else {
            other.push(c);
        }
    }
    Comparison {
        headline,
        other,
        compared,
    }
}

/// The comparison as a text table.
pub fn comparison_text(c: &Comparison, a_name: &str, b_name: &str) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "A = {a_name}\nB = {b_name}");
    let _ = writeln!(
        s,
        "{} values compared, {} differ ({} headline)",
        c.compared,
        c.headline.len() + c.other.len(),
        c.headline.len()
    );
    for (title, list) in [
        ("headline numbers and verdicts", &c.headline),
        ("everything else", &c.other),
    ] {
        if list.is_empty() {
            continue;
        }
        let _ = writeln!(s, "\n{title}:");
        let w = list.iter().map(|x| x.path.len()).max().unwrap_or(0).min(60);
        let _ = writeln!(
            s,
            "  {:<w$}  {:>14}  {:>14}  {:>12}  {:>9}",
            "path", "A", "B", "B - A", "change"
        );
        for x in list {
            // Cut by characters: a byte index may fall inside a character (a path with "Ä").
            let short = |t: &str| {
                if t.chars().count() > 14 {
                    format!("{}...", t.chars().take(11).collect::<String>())
                } else {
                    t.to_string()
                }
            };
            let num = |t: &str| {
                t.parse::<f64>()
                    .map(|v| format!("{v:.6}"))
                    .map(|t| short(&t))
                    .unwrap_or_else(|_| short(t))
            };
            let _ = writeln!(
                s,
                "  {:<w$}  {:>14}  {:>14}  {:>12}  {:>9}",
                x.path,
                if x.a.is_empty() {
                    "(absent)".into()
                } else {
                    num(&x.a)
                },
                if x.b.is_empty() {
                    "(absent)".into()
                } else {
                    num(&x.b)
                },
                x.delta.map_or(String::new(), |d| format!("{d:.4e}")),
                x.relative
                    .map_or(String::new(), |r| format!("{:+.2} %", 100.0 * r)),
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn changes_are_listed_with_their_size_and_unchanged_values_are_not() {
        let a = json!({"f1_hz": 1000.0, "zeta1": 0.02, "requirements": [{"name": "contact force", "value": 1.0, "pass": true}],
                       "mechanics": {"k": 5000.0, "trace": vec![0.0; 40]}, "provenance": {"date_utc": "x"}});
        let b = json!({"f1_hz": 1100.0, "zeta1": 0.02, "requirements": [{"name": "contact force", "value": 0.5, "pass": false}],
                       "mechanics": {"k": 5000.0, "trace": vec![1.0; 40], "new": 1}, "provenance": {"date_utc": "y"}});
        let c = compare(&a, &b);
        let f1 = c.headline.iter().find(|x| x.path == "f1_hz").unwrap();
        assert_eq!(f1.delta, Some(100.0));
        assert!((f1.relative.unwrap() - 0.1).abs() < 1e-15);
        assert!(c
            .headline
            .iter()
            .any(|x| x.path == "requirements[contact force].pass" && x.b == "false"));
        assert!(!c
            .headline
            .iter()
            .chain(&c.other)
            .any(|x| x.path == "zeta1" || x.path.starts_with("provenance")));
        // long arrays compare by length only: same length, no change listed
        assert!(!c
            .other
            .iter()
            .any(|x| x.path.starts_with("mechanics.trace")));
        let added = c.other.iter().find(|x| x.path == "mechanics.new").unwrap();
        assert!(added.a.is_empty() && added.b == "1");
        assert!(compare(&a, &a).headline.is_empty());
        let t = comparison_text(&c, "a.json", "b.json");
        assert!(t.contains("+10.00 %"), "{t}");
    }
}
