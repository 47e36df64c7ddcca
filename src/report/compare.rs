//! `stiffact compare A.json B.json`: what changed between two design reports (`report.json`),
//! and by how much, in the order a designer asks: which **inputs** differ (the geometry file's
//! values, recorded in report.json under `inputs`), then the **headline** numbers and verdicts,
//! then everything else.
//!
//! Both documents are flattened to named paths: keys joined by `.`, array elements named by
//! what identifies them (`requirements[contact force].pass`,
//! `magnetics.points[gap 62.4 um, 0.15 A].force_n`, `mechanics.spring.matrix[u_z][theta_x]`),
//! by index only where nothing names them. Numbers that differ are listed with the absolute
//! and relative change, texts and booleans with both values, keys present in one document only
//! as added or removed. Values are shown in full (shortest round-trip text, never cut).
//!
//! Round-off is not a change: two numbers are equal when |B - A| <= atol + rtol * scale,
//! where the scale is max(|A|, |B|) for a scalar and the largest |value| of its array (both
//! documents) for an element of a numeric array or matrix, so a 1e-17 entry of a matrix whose
//! entries are 1e3 does not show up as a +952 % change. Defaults: [`DEFAULT_RTOL`] (1e-9,
//! far above double round-off, far below any physical change worth reporting), `atol` 0.
//! Arrays longer than [`MAX_ARRAY`] (traces, samples, curves) are compared by length only.

use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;

/// Arrays longer than this are compared by length only.
pub const MAX_ARRAY: usize = 100;

/// Default relative threshold of a change (round-off below it is hidden).
pub const DEFAULT_RTOL: f64 = 1e-9;

/// Default absolute threshold of a change.
pub const DEFAULT_ATOL: f64 = 0.0;

/// Keys that change on every run and say nothing about the design.
const VOLATILE: [&str; 7] = [
    "provenance.date_utc",
    "provenance.threads",
    "timings",
    "magnetics.elapsed_s",
    "transient.cpu_s",
    "format_version",
    "provenance.stiffact_version",
];

/// Names of the rows and columns of the matrices of report.json, by path.
const AXES: [(&str, [&str; 6]); 1] = [(
    "mechanics.spring.matrix",
    ["u_x", "u_y", "u_z", "theta_x", "theta_y", "theta_z"],
)];

/// Keys whose text names an array element, in order of preference.
const NAME_KEYS: [&str; 8] = [
    "name", "region", "stage", "variant", "loop", "curve", "quantity", "path",
];

/// One difference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Change {
    /// Named path of the value (module docs).
    pub path: String,
    /// The value in A as text ("" when absent).
    pub a: String,
    /// The value in B as text ("" when absent).
    pub b: String,
    /// B - A for numbers.
    pub delta: Option<f64>,
    /// (B - A) / |A| for numbers with A != 0.
    pub relative: Option<f64>,
}

/// The comparison: inputs, headlines, everything else.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// The geometry file's values that differ (`inputs.*` of report.json).
    pub inputs: Vec<Change>,
    /// Changes of the top-level summary numbers and of the requirement verdicts.
    pub headline: Vec<Change>,
    /// Every other change, by path.
    pub other: Vec<Change>,
    /// Number of leaf values compared.
    pub compared: usize,
    /// Numeric differences within the thresholds (round-off), not listed.
    pub within_tolerance: usize,
    /// The relative threshold used.
    pub rtol: f64,
    /// The absolute threshold used.
    pub atol: f64,
    /// Why the inputs could not be compared (a report without `inputs`), if so.
    pub inputs_note: Option<String>,
}

/// Thresholds of [`compare`].
#[derive(Debug, Clone, Copy)]
pub struct Tolerance {
    /// Relative threshold (of the value's scale, module docs).
    pub rtol: f64,
    /// Absolute threshold, in the value's own unit.
    pub atol: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            rtol: DEFAULT_RTOL,
            atol: DEFAULT_ATOL,
        }
    }
}

/// A leaf value and, for an element of a numeric array, the path of its array (its scale
/// group).
type Flat = BTreeMap<String, (Value, Option<String>)>;

/// The name of each element of `a` (module docs): by a naming key, by gap and current, by f1,
/// else by index; by index for all when two names collide.
fn element_names(prefix: &str, a: &[Value]) -> Vec<String> {
    let name = |x: &Value| -> Option<String> {
        for k in NAME_KEYS {
            if let Some(s) = x.get(k).and_then(Value::as_str) {
                return Some(s.to_string());
            }
        }
        let f = |k: &str| x.get(k).and_then(Value::as_f64);
        if let (Some(g), Some(i)) = (f("gap_m"), f("current_a")) {
            return Some(format!(
                "gap {} um, {} A",
                crate::format::um(g),
                super::data::num(i)
            ));
        }
        f("f1_hz").map(|f1| format!("f1 {} Hz", super::data::num(f1)))
    };
    let axes = AXES.iter().find(|(p, _)| *p == prefix).map(|(_, a)| a);
    let names: Vec<String> = a
        .iter()
        .enumerate()
        .map(|(i, x)| {
            axes.and_then(|ax| ax.get(i).map(|s| s.to_string()))
                .or_else(|| name(x))
                .unwrap_or_else(|| i.to_string())
        })
        .collect();
    let mut sorted = names.clone();
    sorted.sort();
    sorted.dedup();
    if sorted.len() == names.len() {
        names
    } else {
        (0..a.len()).map(|i| i.to_string()).collect()
    }
}

fn flatten(prefix: &str, axes_path: &str, v: &Value, group: Option<&str>, out: &mut Flat) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                let ap = if axes_path.is_empty() {
                    k.clone()
                } else {
                    format!("{axes_path}.{k}")
                };
                flatten(&p, &ap, x, None, out);
            }
        }
        Value::Array(a) if a.len() > MAX_ARRAY => {
            out.insert(format!("{prefix}.len"), (Value::from(a.len()), None));
        }
        Value::Array(a) => {
            let numeric = a.iter().all(|x| {
                x.is_number() || x.as_array().is_some_and(|r| r.iter().all(Value::is_number))
            });
            // the elements of a numeric array or matrix share one scale
            let g = if numeric {
                Some(group.unwrap_or(prefix).to_string())
            } else {
                None
            };
            let names = element_names(axes_path, a);
            for (x, key) in a.iter().zip(names) {
                flatten(
                    &format!("{prefix}[{key}]"),
                    // a matrix's rows take the same axis names as its columns
                    axes_path,
                    x,
                    g.as_deref(),
                    out,
                );
            }
        }
        other => {
            out.insert(
                prefix.to_string(),
                (other.clone(), group.map(str::to_string)),
            );
        }
    }
}

fn text(v: Option<&Value>) -> String {
    match v {
        None => String::new(),
        Some(Value::String(s)) => s.clone(),
        Some(Value::Number(n)) => n.as_f64().map_or_else(|| n.to_string(), super::data::num),
        Some(x) => x.to_string(),
    }
}

fn volatile(p: &str) -> bool {
    VOLATILE
        .iter()
        .any(|v| p == *v || p.starts_with(&format!("{v}.")) || p.starts_with(&format!("{v}[")))
}

/// The largest |value| of each scale group over both documents.
fn group_scales(fa: &Flat, fb: &Flat) -> BTreeMap<String, f64> {
    let mut s: BTreeMap<String, f64> = BTreeMap::new();
    for (v, g) in fa.values().chain(fb.values()) {
        if let (Some(g), Some(x)) = (g, v.as_f64()) {
            let e = s.entry(g.clone()).or_insert(0.0);
            *e = e.max(x.abs());
        }
    }
    s
}

/// Compares two report documents with the default thresholds.
pub fn compare(a: &Value, b: &Value) -> Comparison {
    compare_with(a, b, Tolerance::default())
}

/// Compares two report documents: a numeric difference is a change when it exceeds
/// `tol.atol + tol.rtol * scale` (module docs).
pub fn compare_with(a: &Value, b: &Value, tol: Tolerance) -> Comparison {
    let (mut fa, mut fb) = (Flat::new(), Flat::new());
    flatten("", "", a, None, &mut fa);
    flatten("", "", b, None, &mut fb);
    let scales = group_scales(&fa, &fb);
    let mut keys: Vec<&String> = fa.keys().chain(fb.keys()).collect();
    keys.sort();
    keys.dedup();
    let (mut inputs, mut headline, mut other) = (Vec::new(), Vec::new(), Vec::new());
    let (mut compared, mut within) = (0, 0);
    for k in keys {
        if volatile(k) {
            continue;
        }
        compared += 1;
        let (x, y) = (fa.get(k), fb.get(k));
        if x.map(|v| &v.0) == y.map(|v| &v.0) {
            continue;
        }
        let (xv, yv) = (x.map(|v| &v.0), y.map(|v| &v.0));
        let (delta, relative) = match (xv.and_then(Value::as_f64), yv.and_then(Value::as_f64)) {
            (Some(p), Some(q)) => {
                let group = x
                    .and_then(|v| v.1.as_ref())
                    .or(y.and_then(|v| v.1.as_ref()));
                let scale = group
                    .and_then(|g| scales.get(g).copied())
                    .unwrap_or(0.0)
                    .max(p.abs())
                    .max(q.abs());
                if (q - p).abs() <= tol.atol + tol.rtol * scale {
                    within += 1;
                    continue;
                }
                (Some(q - p), (p != 0.0).then(|| (q - p) / p.abs()))
            }
            _ => (None, None),
        };
        let c = Change {
            path: k.clone(),
            a: text(xv),
            b: text(yv),
            delta,
            relative,
        };
        let top = !k.contains('.') && !k.contains('[');
        let verdict = k.starts_with("requirements[")
            && (k.ends_with(".pass") || k.ends_with(".limit") || k.ends_with(".value"));
        if k.starts_with("inputs.") || k.starts_with("inputs[") {
            inputs.push(c);
        } else if top || verdict {
            headline.push(c);
        } else {
            other.push(c);
        }
    }
    let note = |v: &Value, which: &str| {
        (!v.get("inputs").is_some_and(Value::is_object)).then(|| {
            format!(
                "{which} records no inputs (written before format version 2): the file values \
                 cannot be compared; see provenance.input_sha256"
            )
        })
    };
    Comparison {
        inputs,
        headline,
        other,
        compared,
        within_tolerance: within,
        rtol: tol.rtol,
        atol: tol.atol,
        inputs_note: note(a, "A").or_else(|| note(b, "B")),
    }
}

/// `t` with its control characters escaped (`\u{1b}`, `\n`): a report's text reaches the
/// terminal as text, never as a terminal command.
fn printable(t: &str) -> String {
    if !t.chars().any(char::is_control) {
        return t.to_string();
    }
    t.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().collect()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// The comparison as text: inputs, headlines, everything else, each a table whose columns are
/// as wide as their widest value (nothing is cut).
pub fn comparison_text(c: &Comparison, a_name: &str, b_name: &str) -> String {
    use crate::format::{text_table, Align};
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "A = {}\nB = {}", printable(a_name), printable(b_name));
    let _ = writeln!(
        s,
        "{} values compared, {} differ ({} inputs, {} headline); {} numbers within the \
         round-off threshold |B - A| <= {} + {} x scale are not listed (--rtol, --atol)",
        c.compared,
        c.inputs.len() + c.headline.len() + c.other.len(),
        c.inputs.len(),
        c.headline.len(),
        c.within_tolerance,
        super::data::num(c.atol),
        super::data::num(c.rtol),
    );
    if let Some(n) = &c.inputs_note {
        let _ = writeln!(s, "{n}");
    }
    for (title, list) in [
        ("inputs (geometry-file values that differ)", &c.inputs),
        ("headline numbers and verdicts", &c.headline),
        ("everything else", &c.other),
    ] {
        if list.is_empty() {
            continue;
        }
        let _ = writeln!(s, "\n{title}:");
        let rows: Vec<Vec<String>> = list
            .iter()
            .map(|x| {
                let shown = |t: &str| {
                    if t.is_empty() {
                        "(absent)".to_string()
                    } else {
                        printable(t)
                    }
                };
                vec![
                    printable(&x.path),
                    shown(&x.a),
                    shown(&x.b),
                    // the difference of two shortest-form values, without binary round-off
                    x.delta
                        .map_or(String::new(), |d| super::data::num(crate::format::clean(d))),
                    x.relative.map_or(String::new(), |r| {
                        format!(
                            "{}{} %",
                            if r > 0.0 { "+" } else { "" },
                            crate::format::sig(100.0 * r, 3)
                        )
                    }),
                ]
            })
            .collect();
        s.push_str(&text_table(
            2,
            &[
                Align::Left,
                Align::Right,
                Align::Right,
                Align::Right,
                Align::Right,
            ],
            &["path", "A", "B", "B - A", "change"],
            &rows,
        ));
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
                       "mechanics": {"k": 5000.0, "trace": vec![0.0; 400]}, "provenance": {"date_utc": "x"}});
        let b = json!({"f1_hz": 1100.0, "zeta1": 0.02, "requirements": [{"name": "contact force", "value": 0.5, "pass": false}],
                       "mechanics": {"k": 5000.0, "trace": vec![1.0; 400], "new": 1}, "provenance": {"date_utc": "y"}});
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
        assert!(t.contains("+10 %"), "{t}");
    }

    #[test]
    fn inputs_come_first_then_headlines_with_full_values_and_named_paths() {
        let a = json!({"inputs": {"gap": {"nominal_um": 62.4}, "title": "p"}, "f1_hz": 1507.190769483206,
                       "magnetics": {"points": [{"gap_m": 6.24e-5, "current_a": 0.15, "force_n": 2.615834}],
                                     "adaptation": [{"nodes": 2365, "force_rel": 0.044}]}});
        let b = json!({"inputs": {"gap": {"nominal_um": 50.0}, "title": "p"}, "f1_hz": 929.999674123,
                       "magnetics": {"points": [{"gap_m": 6.24e-5, "current_a": 0.15, "force_n": 3.1}],
                                     "adaptation": [{"nodes": 2451, "force_rel": 0.045}]}});
        let c = compare(&a, &b);
        assert_eq!(c.inputs.len(), 1);
        assert_eq!(c.inputs[0].path, "inputs.gap.nominal_um");
        assert!(c.inputs_note.is_none());
        let t = comparison_text(&c, "a", "b");
        let (i, h, o) = (
            t.find("inputs (").unwrap(),
            t.find("headline numbers and verdicts:").unwrap(),
            t.find("everything else:").unwrap(),
        );
        assert!(i < h && h < o, "{t}");
        // full values, never cut
        assert!(
            t.contains("1507.190769483206") && t.contains("929.999674123"),
            "{t}"
        );
        assert!(
            t.contains("magnetics.points[gap 62.4 um, 0.15 A].force_n"),
            "{t}"
        );
        assert!(t.contains("magnetics.adaptation[0].nodes"), "{t}");
        assert!(!t.contains("[0][1]"));
        // a report of format version 1 says it cannot compare inputs
        let old = json!({"f1_hz": 1.0});
        assert!(compare(&old, &b)
            .inputs_note
            .unwrap()
            .contains("format version 2"));
    }

    #[test]
    fn round_off_is_hidden_by_the_default_thresholds_and_shown_when_asked() {
        // a matrix entry that is round-off against its matrix's scale
        let a =
            json!({"mechanics": {"spring": {"matrix": [[5273.2, 1.2e-17], [0.0, 1.0]]}}, "x": 1.0});
        let b = json!({"mechanics": {"spring": {"matrix": [[5273.2, -1.0e-16], [0.0, 1.0]]}}, "x": 1.0 + 1e-13});
        let c = compare(&a, &b);
        assert!(c.other.is_empty() && c.headline.is_empty(), "{c:?}");
        assert_eq!(c.within_tolerance, 2);
        let strict = compare_with(
            &a,
            &b,
            Tolerance {
                rtol: 0.0,
                atol: 0.0,
            },
        );
        let m = strict
            .other
            .iter()
            .find(|x| x.path.starts_with("mechanics.spring.matrix"))
            .expect("listed with zero thresholds");
        assert_eq!(m.path, "mechanics.spring.matrix[u_x][u_y]");
        // an absolute threshold hides what is below it
        let big = json!({"x": 1.5});
        assert!(compare_with(
            &a,
            &big,
            Tolerance {
                rtol: 0.0,
                atol: 1.0
            }
        )
        .headline
        .is_empty());
        assert_eq!(
            compare_with(
                &a,
                &big,
                Tolerance {
                    rtol: 0.0,
                    atol: 0.1
                }
            )
            .headline
            .len(),
            1
        );
    }
}
