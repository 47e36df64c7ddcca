//! Editing a geometry document by dotted path, for design studies: `gap.nominal_um`,
//! `mesh.size_mm`, `region[plate].rect[3]` (an array of tables is indexed by position or by
//! the table's `name`), `materials.steel.mu_r`. Edit, then [`super::Geometry::from_table`].

use super::GeometryError;
use toml::Value;

fn bad(path: &str, problem: String) -> GeometryError {
    GeometryError::Invalid {
        file: "(edit)".into(),
        field: path.into(),
        problem,
    }
}

/// Splits `key[a][b]` into `key` and its indices.
fn split(seg: &str) -> (&str, Vec<&str>) {
    let mut parts = seg.split('[');
    let key = parts.next().unwrap_or("");
    (key, parts.map(|p| p.trim_end_matches(']')).collect())
}

fn index<'a>(v: &'a mut Value, idx: &str, path: &str) -> Result<&'a mut Value, GeometryError> {
    let arr = v.as_array_mut().ok_or_else(|| {
        bad(
            path,
            format!("[{idx}] applied to a value that is not an array"),
        )
    })?;
    let k = match idx.parse::<usize>() {
        Ok(k) => k,
        Err(_) => arr
            .iter()
            .position(|t| t.get("name").and_then(Value::as_str) == Some(idx))
            .ok_or_else(|| bad(path, format!("no entry named {idx:?}")))?,
    };
    let n = arr.len();
    arr.get_mut(k)
        .ok_or_else(|| bad(path, format!("index {k} out of range (length {n})")))
}

/// The value at `path`, mutable.
pub fn get_path_mut<'a>(
    table: &'a mut toml::Table,
    path: &str,
) -> Result<&'a mut Value, GeometryError> {
    let mut segs = path.split('.');
    let first = segs.next().unwrap_or("");
    let (key, idx) = split(first);
    let mut cur = table
        .get_mut(key)
        .ok_or_else(|| bad(path, format!("no key {key:?}")))?;
    for i in idx {
        cur = index(cur, i, path)?;
    }
    for seg in segs {
        let (key, idx) = split(seg);
        cur = cur
            .as_table_mut()
            .and_then(|t| t.get_mut(key))
            .ok_or_else(|| bad(path, format!("no key {key:?}")))?;
        for i in idx {
            cur = index(cur, i, path)?;
        }
    }
    Ok(cur)
}

/// Replaces the value at `path` (which must exist).
pub fn set_path(table: &mut toml::Table, path: &str, value: Value) -> Result<(), GeometryError> {
    *get_path_mut(table, path)? = value;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_address_sections_arrays_and_named_regions() {
        let mut t: toml::Table = toml::from_str(
            "[gap]\nnominal_um = 100\n[[region]]\nname = \"a\"\nrect = [0, 1, 2, 3]\n\
             [[region]]\nname = \"plate\"\nrect = [0, 1, \"2 + g\", 3]\n",
        )
        .unwrap();
        set_path(&mut t, "gap.nominal_um", Value::Float(62.4)).unwrap();
        assert_eq!(t["gap"]["nominal_um"].as_float(), Some(62.4));
        set_path(
            &mut t,
            "region[plate].rect[3]",
            Value::String("4 + g".into()),
        )
        .unwrap();
        assert_eq!(t["region"][1]["rect"][3].as_str(), Some("4 + g"));
        set_path(&mut t, "region[0].rect[1]", Value::Float(1.5)).unwrap();
        assert_eq!(t["region"][0]["rect"][1].as_float(), Some(1.5));
        assert!(set_path(&mut t, "region[nope].rect[0]", Value::Float(0.0)).is_err());
        assert!(set_path(&mut t, "region[0].rect[9]", Value::Float(0.0)).is_err());
        assert!(set_path(&mut t, "gap.missing", Value::Float(0.0)).is_err());
    }
}
