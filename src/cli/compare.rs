//! `stiffact compare A.json B.json [--rtol R] [--atol A] [--json]`: what changed between two design reports
//! (`report.json` of `stiffact design`), and by how much.

use clap::Args;
use std::path::PathBuf;

/// Arguments of `stiffact compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The baseline report.json.
    pub a: PathBuf,
    /// The report.json to compare with it.
    pub b: PathBuf,
    /// Print the comparison as JSON.
    #[arg(long)]
    pub json: bool,
    /// Relative threshold: numbers with |B - A| <= atol + rtol x scale are equal (the scale is
    /// max(|A|, |B|), for an array element its array's largest |value|); the default hides
    /// round-off.
    #[arg(long, default_value_t = crate::report::compare::DEFAULT_RTOL)]
    pub rtol: f64,
    /// Absolute threshold, in each value's own unit (default 0).
    #[arg(long, default_value_t = crate::report::compare::DEFAULT_ATOL)]
    pub atol: f64,
}

fn read(path: &std::path::Path) -> crate::error::Result<serde_json::Value> {
    let arg = |problem: String| crate::Error::Argument {
        arg: path.display().to_string(),
        problem,
    };
    let len = std::fs::metadata(path)
        .map_err(|e| arg(format!("cannot read: {e}")))?
        .len();
    crate::limits::Source::FLAGS
        .check(&crate::limits::files::REPORT_BYTES, "size", len as f64)
        .map_err(|e| arg(e.problem))?;
    let bytes = std::fs::read(path).map_err(|e| arg(format!("cannot read: {e}")))?;
    parse_report(&bytes).map_err(arg)
}

/// A design report (`report.json` of `stiffact design`) from its bytes: JSON (serde_json bounds
/// the nesting to 128 levels) whose top level has a number `f1_hz`, and whose objects hold each
/// key once (serde_json's own `Value` keeps the last of two values of one key without a word,
/// so a report edited by hand could compare a value nobody sees); the problem otherwise. The
/// caller bounds the size ([`crate::limits::files::REPORT_BYTES`]).
pub fn parse_report(bytes: &[u8]) -> Result<serde_json::Value, String> {
    use serde::de::DeserializeSeed;
    let text = std::str::from_utf8(bytes).map_err(|e| format!("is not UTF-8 text: {e}"))?;
    let mut de = serde_json::Deserializer::from_str(text);
    let v = At::Top
        .deserialize(&mut de)
        .and_then(|v| de.end().map(|()| v))
        .map_err(|e| match e.classify() {
            // the only data error of any JSON text is a key given twice (`At::visit_map`)
            serde_json::error::Category::Data => e.to_string(),
            _ => format!("is not JSON: {e}"),
        })?;
    if !v.get("f1_hz").is_some_and(|x| x.is_number()) {
        return Err(
            "is not a design report (report.json of `stiffact design`): no number f1_hz".into(),
        );
    }
    Ok(v)
}

/// Where a value lies in the document being read (`servo.loops[2]`), built into a path only
/// when a key given twice is refused; the seed of [`parse_report`]'s JSON values.
#[derive(Clone, Copy)]
enum At<'a> {
    /// The document itself.
    Top,
    /// The value of `key` in the object at the first.
    Key(&'a At<'a>, &'a str),
    /// Element `k` of the array at the first.
    Item(&'a At<'a>, usize),
}

impl At<'_> {
    /// The dotted path, e.g. `servo.loops[2].name` (empty for the document).
    fn path(&self) -> String {
        match self {
            At::Top => String::new(),
            At::Key(up, key) => match up.path() {
                p if p.is_empty() => key.to_string(),
                p => format!("{p}.{key}"),
            },
            At::Item(up, k) => format!("{}[{k}]", up.path()),
        }
    }
}

impl<'de> serde::de::DeserializeSeed<'de> for At<'_> {
    type Value = serde_json::Value;
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> serde::de::Visitor<'de> for At<'_> {
    type Value = serde_json::Value;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Self::Value, E> {
        Ok(v.into())
    }
    fn visit_i64<E>(self, v: i64) -> Result<Self::Value, E> {
        Ok(v.into())
    }
    fn visit_u64<E>(self, v: u64) -> Result<Self::Value, E> {
        Ok(v.into())
    }
    fn visit_f64<E>(self, v: f64) -> Result<Self::Value, E> {
        Ok(serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, Into::into))
    }
    fn visit_str<E>(self, v: &str) -> Result<Self::Value, E> {
        Ok(v.into())
    }
    fn visit_string<E>(self, v: String) -> Result<Self::Value, E> {
        Ok(v.into())
    }
    fn visit_unit<E>(self) -> Result<Self::Value, E> {
        Ok(serde_json::Value::Null)
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut v = Vec::new();
        while let Some(x) = seq.next_element_seed(At::Item(&self, v.len()))? {
            v.push(x);
        }
        Ok(v.into())
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let mut m = serde_json::Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if m.contains_key(&key) {
                let path = At::Key(&self, &key).path();
                return Err(serde::de::Error::custom(format!(
                    "holds the key {path:?} twice (a report has each key once; which value \
                     counts would be a guess)"
                )));
            }
            let v = map.next_value_seed(At::Key(&self, &key))?;
            m.insert(key, v);
        }
        Ok(m.into())
    }
}

/// Runs `stiffact compare`: reads both report.json files and prints what changed
/// ([`crate::report::compare`]) as text or JSON. Errors: a file that cannot be read, is not JSON or
/// is not a design report (no number `f1_hz`): [`crate::Error::Argument`] (exit code 2).
pub fn run(args: CompareArgs) -> crate::error::Result<()> {
    for (flag, v) in [("--rtol", args.rtol), ("--atol", args.atol)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(crate::Error::Argument {
                arg: flag.into(),
                problem: format!("{v} must be a finite number >= 0"),
            });
        }
    }
    let (a, b) = (read(&args.a)?, read(&args.b)?);
    let tol = crate::report::compare::Tolerance {
        rtol: args.rtol,
        atol: args.atol,
    };
    let c = crate::report::compare::compare_with(&a, &b, tol);
    if args.json {
        let text = crate::report::data::versioned_json(&c)?;
        println!("{text}");
    } else {
        print!(
            "{}",
            crate::report::compare::comparison_text(
                &c,
                &args.a.display().to_string(),
                &args.b.display().to_string()
            )
        );
    }
    Ok(())
}
