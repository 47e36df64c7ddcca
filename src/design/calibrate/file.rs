//! The calibrated geometry file: the original text with every fitted value replaced and marked
//! `# CALIBRATED`, under a header with the command and the targets' fit ([`mark_value`] also
//! writes `optimized.toml`).

use super::{round_sig, Calibration, ParamResult};
use crate::design::{params, DesignError};
use toml_edit::{DocumentMut, Item, Value};

/// The original file `text` with each fitted value replaced (gap coordinates keep their g-term)
/// and its line marked `# CALIBRATED ...`; a header lists the targets and the command.
pub fn calibrated_file(
    text: &str,
    file: &str,
    cal: &Calibration,
    command: &str,
) -> Result<String, crate::Error> {
    let perr = |path: &str, problem: String| -> crate::Error {
        DesignError::Parameter {
            file: file.to_string(),
            path: path.to_string(),
            problem,
        }
        .into()
    };
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| perr("(file)", e.to_string()))?;
    for p in &cal.params {
        let missing = || {
            perr(
                &p.path,
                "not found while writing the calibrated file".into(),
            )
        };
        mark_calibrated(&mut doc, p, &missing)?;
    }
    Ok(format!("{}{doc}", calibrated_header(cal, command)))
}

/// Replaces the parameter's value in `doc` and appends the `# CALIBRATED` note to its line
/// (keeping the line's old comment after it).
fn mark_calibrated(
    doc: &mut DocumentMut,
    p: &ParamResult,
    missing: &dyn Fn() -> crate::Error,
) -> Result<(), crate::Error> {
    let v = round_sig(p.value, 6);
    let note = format!(
        " # CALIBRATED: {} = {v} (was {}; std error {}; range {}..{}) |",
        p.path,
        p.initial,
        p.std_error.map_or("n/a".into(), |s| format!("{:.2e}", s)),
        p.lo,
        p.hi
    );
    mark_value(doc, &p.path, v, &note, missing)
}

/// Replaces the number at `path` in `doc` by `v` (a gap coordinate keeps its g-term) and puts
/// `note` (a comment, `" # ..."`) after it, before the line's old comment: the writer of
/// `calibrated.toml` and `optimized.toml`.
pub fn mark_value(
    doc: &mut DocumentMut,
    path: &str,
    v: f64,
    note: &str,
    missing: &dyn Fn() -> crate::Error,
) -> Result<(), crate::Error> {
    let keys: Vec<&str> = path.split('.').collect();
    let (item, k) = value_item(doc, &keys, missing)?;
    let Item::Value(val) = item else {
        return Err(missing());
    };
    let old_suffix = val
        .decor()
        .suffix()
        .and_then(|s| s.as_str())
        .unwrap_or("")
        .trim()
        .trim_start_matches('#')
        .to_string();
    set_number(val, &keys[k..], v, missing)?;
    val.decor_mut().set_suffix(format!(
        "{note}{}",
        if old_suffix.is_empty() {
            String::new()
        } else {
            format!(" {old_suffix}")
        }
    ));
    Ok(())
}

/// Walks `keys` to the item holding the value (a table entry; arrays of tables are indexed by
/// their `name` or position); returns it and the index of the first key left (into arrays or
/// inline tables inside the value).
fn value_item<'d>(
    doc: &'d mut DocumentMut,
    keys: &[&str],
    missing: &dyn Fn() -> crate::Error,
) -> Result<(&'d mut Item, usize), crate::Error> {
    let mut item: &mut Item = doc.as_item_mut();
    let mut k = 0;
    while k < keys.len() {
        let key = keys[k];
        let next: &mut Item = match item {
            Item::Table(t) => t.get_mut(key).ok_or_else(missing)?,
            Item::ArrayOfTables(a) => {
                let idx = a
                    .iter()
                    .position(|t| t.get("name").and_then(|n| n.as_str()) == Some(key))
                    .or_else(|| key.parse::<usize>().ok())
                    .ok_or_else(missing)?;
                let t = a.get_mut(idx).ok_or_else(missing)?;
                k += 1;
                let key2 = *keys.get(k).ok_or_else(missing)?;
                t.get_mut(key2).ok_or_else(missing)?
            }
            Item::Value(Value::InlineTable(t)) => {
                t.get_mut(key).map(|_| ()).ok_or_else(missing)?;
                break;
            }
            _ => break,
        };
        item = next;
        k += 1;
        if matches!(item, Item::Value(_)) {
            break;
        }
    }
    Ok((item, k))
}

/// Sets the number at `rest` (array indices, inline-table keys) inside `val` to `v`, keeping
/// its decor; a gap coordinate `"x + g"` keeps its g-term.
fn set_number(
    val: &mut Value,
    rest: &[&str],
    v: f64,
    missing: &dyn Fn() -> crate::Error,
) -> Result<(), crate::Error> {
    let mut target: &mut Value = val;
    for key in rest {
        target = match target {
            Value::Array(a) => {
                let i: usize = key.parse().map_err(|_| missing())?;
                a.get_mut(i).ok_or_else(missing)?
            }
            Value::InlineTable(t) => t.get_mut(key).ok_or_else(missing)?,
            _ => return Err(missing()),
        };
    }
    let decor = target.decor().clone();
    let mut new: Value = match target {
        Value::Float(_) | Value::Integer(_) => Value::from(v),
        Value::String(s) => {
            let (_, g) = params::split_coordinate(s.value()).ok_or_else(missing)?;
            Value::from(params::join_coordinate(v, &g))
        }
        _ => return Err(missing()),
    };
    *new.decor_mut() = decor;
    *target = new;
    Ok(())
}

/// The header of the calibrated file: the command and every target with its fit.
fn calibrated_header(cal: &Calibration, command: &str) -> String {
    let mut head =
        String::from("# CALIBRATED by `stiffact calibrate` (src/design/calibrate.rs):\n");
    head.push_str(&format!("#   {command}\n"));
    for t in &cal.targets {
        head.push_str(&format!(
            "#   target {}: {} (+-{}), model {:.6} (fit mesh x{}), rel. error {:+.2e}\n",
            t.label, t.target, t.sigma, t.fitted, cal.mesh_scale, t.relative_error
        ));
    }
    head.push_str("# Fitted values are marked \"# CALIBRATED\" on their lines.\n#\n");
    head
}
