//! Editing numeric values of a geometry file by dotted path, for design studies and tolerance
//! studies: `spring.arm_width_mm`, `gap.nominal_um`, `regions.plate.z` (array element by
//! index: `regions.plate.z.1`), `drive.supply_voltage_v`.
//!
//! A path names an existing numeric value of the file (a study never invents a key the file
//! does not have: a typo would otherwise silently study nothing). Arrays of tables (`[[region]]`)
//! are addressed by the `name` field of the element: `region.plate.z.0`.
//!
//! Gap-dependent coordinates (`"3.2 + g"`, `"2 - 0.5*g"`, `"g"`) are numeric values too: the
//! path names their constant part (mm), which `get` returns and `set` replaces, keeping the
//! g-term as written (`region.plate.rect.2` of `"3.2 + g"` is 3.2; set to 3.25 it becomes
//! `"3.25 + g"`).

use super::DesignError;
use toml::{Table, Value};

/// One `--vary PARAM=FROM:TO:N` request: N values from FROM to TO inclusive, linearly spaced.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Vary {
    /// Dotted path of the value in the geometry file (see the module docs).
    pub path: String,
    /// First value, in the unit of the file's value.
    pub from: f64,
    /// Last value, in the unit of the file's value.
    pub to: f64,
    /// Number of values, FROM and TO included.
    pub n: usize,
}

/// Largest number of points one study may ask for (the product over all `--vary`).
pub const MAX_STUDY_POINTS: usize = crate::limits::flags::STUDY_POINTS.max_count();

impl Vary {
    /// Parses `PARAM=FROM:TO:N`.
    pub fn parse(spec: &str) -> Result<Vary, DesignError> {
        let bad = |problem: &str| DesignError::Argument {
            arg: format!("--vary {spec}"),
            problem: format!(
                "{problem}; expected PARAM=FROM:TO:N, e.g. spring.arm_width_mm=0.3:1.2:4"
            ),
        };
        let (path, range) = spec.split_once('=').ok_or_else(|| bad("no '='"))?;
        let path = path.trim();
        if path.is_empty() {
            return Err(bad("empty parameter path"));
        }
        let parts: Vec<&str> = range.split(':').collect();
        if parts.len() != 3 {
            return Err(bad("the range needs three fields FROM:TO:N"));
        }
        let num = |s: &str, what: &str| -> Result<f64, DesignError> {
            let v: f64 = s
                .trim()
                .parse()
                .map_err(|_| bad(&format!("{what} {s:?} is not a number")))?;
            if !v.is_finite() {
                return Err(bad(&format!("{what} must be finite")));
            }
            Ok(v)
        };
        let from = num(parts[0], "FROM")?;
        let to = num(parts[1], "TO")?;
        let n: usize = parts[2]
            .trim()
            .parse()
            .map_err(|_| bad("N must be a whole number"))?;
        if n == 0 {
            return Err(bad("N must be at least 1"));
        }
        if n > MAX_STUDY_POINTS {
            return Err(bad(&format!("N must be at most {MAX_STUDY_POINTS}")));
        }
        if n == 1 && from != to {
            return Err(bad("N = 1 needs FROM = TO"));
        }
        if n > 1 && from == to {
            return Err(bad(&format!(
                "N = {n} needs FROM != TO (N equal values would evaluate one design N times)"
            )));
        }
        let vary = Vary {
            path: path.to_string(),
            from,
            to,
            n,
        };
        vary.check_values(spec)?;
        Ok(vary)
    }

    /// Every value of the grid against the plausibility table's entry of the path
    /// ([`crate::limits::for_path`]): a value outside it, or a fractional one of a whole number
    /// (`spring.arms=2:5:3` asks for 3.5 arms), would fail its point as a value of the file.
    fn check_values(&self, spec: &str) -> Result<(), DesignError> {
        let Some(entry) = crate::limits::for_path(&self.path) else {
            return Ok(());
        };
        match self.values().into_iter().find_map(|x| entry.problem(x)) {
            Some(problem) => Err(DesignError::Argument {
                arg: format!("--vary {spec}"),
                problem: format!("{}: {problem}", self.path),
            }),
            None => Ok(()),
        }
    }

    /// The values, FROM to TO inclusive.
    pub fn values(&self) -> Vec<f64> {
        if self.n == 1 {
            return vec![self.from];
        }
        (0..self.n)
            .map(|i| self.from + (self.to - self.from) * i as f64 / (self.n - 1) as f64)
            .collect()
    }
}

/// The number of points of the grid of `varies` (the product of their N), refused above
/// [`MAX_STUDY_POINTS`] (no overflow however large the N) and when a path is varied twice (each
/// point would set it twice, the last value winning over the one its row records).
pub fn grid_size(varies: &[Vary]) -> Result<usize, DesignError> {
    let twice = (0..varies.len()).find(|&k| varies[..k].iter().any(|u| u.path == varies[k].path));
    if let Some(k) = twice {
        return Err(DesignError::Argument {
            arg: format!("--vary {}", varies[k].path),
            problem: "given in two --vary flags: each file value is one axis of the grid, \
                      varied once"
                .into(),
        });
    }
    let total = varies
        .iter()
        .try_fold(1usize, |acc, v| acc.checked_mul(v.n));
    match total {
        Some(t) if t <= MAX_STUDY_POINTS => Ok(t),
        _ => Err(DesignError::Argument {
            arg: "--vary".into(),
            problem: format!("the study grid has more than {MAX_STUDY_POINTS} points"),
        }),
    }
}

/// The full grid of a study: every combination of the varied values (first path varies slowest).
pub fn grid(varies: &[Vary]) -> Result<Vec<Vec<f64>>, DesignError> {
    grid_size(varies)?;
    let mut points = vec![Vec::new()];
    for v in varies {
        let vals = v.values();
        points = points
            .into_iter()
            .flat_map(|p| {
                vals.iter().map(move |&x| {
                    let mut q = p.clone();
                    q.push(x);
                    q
                })
            })
            .collect();
    }
    Ok(points)
}

fn walk<'a>(table: &'a mut Table, path: &str, file: &str) -> Result<&'a mut Value, DesignError> {
    let missing = |at: &str| DesignError::Parameter {
        file: file.to_string(),
        path: path.to_string(),
        problem: format!("no value at {at:?} in the file"),
    };
    let mut keys = path.split('.');
    let first = keys.next().unwrap_or_default();
    let mut cur: &mut Value = table.get_mut(first).ok_or_else(|| missing(first))?;
    let mut so_far = first.to_string();
    for key in keys {
        so_far = format!("{so_far}.{key}");
        cur = match cur {
            Value::Table(t) => t.get_mut(key).ok_or_else(|| missing(&so_far))?,
            Value::Array(items) => {
                if let Ok(i) = key.parse::<usize>() {
                    items.get_mut(i).ok_or_else(|| missing(&so_far))?
                } else {
                    // An array of tables addressed by the element's `name`.
                    items
                        .iter_mut()
                        .find(|it| it.get("name").and_then(Value::as_str) == Some(key))
                        .ok_or_else(|| missing(&so_far))?
                }
            }
            _ => return Err(missing(&so_far)),
        };
    }
    Ok(cur)
}

/// Reads the numeric value at `path`.
pub fn get(table: &Table, path: &str, file: &str) -> Result<f64, DesignError> {
    let mut copy = table.clone();
    let v = walk(&mut copy, path, file)?;
    match v {
        Value::Float(x) => Ok(*x),
        Value::Integer(i) => Ok(*i as f64),
        Value::String(s) => {
            split_coordinate(s)
                .map(|(c, _)| c)
                .ok_or_else(|| DesignError::Parameter {
                    file: file.to_string(),
                    path: path.to_string(),
                    problem: format!(
                        "{s:?} is neither a number nor a gap coordinate like \"3.2 + g\""
                    ),
                })
        }
        _ => Err(DesignError::Parameter {
            file: file.to_string(),
            path: path.to_string(),
            problem: "is not a number".into(),
        }),
    }
}

/// Sets the numeric value at `path` (which must exist and be numeric). Integers stay integers
/// only when the new value is whole; otherwise the value becomes a float (and the geometry
/// validation decides whether that is acceptable, e.g. for a number of turns).
pub fn set(table: &mut Table, path: &str, value: f64, file: &str) -> Result<(), DesignError> {
    if !value.is_finite() {
        return Err(DesignError::Parameter {
            file: file.to_string(),
            path: path.to_string(),
            problem: format!("new value {value} is not finite"),
        });
    }
    let v = walk(table, path, file)?;
    match v {
        Value::Float(_) => *v = Value::Float(value),
        Value::Integer(_) if value.fract() == 0.0 && value.abs() < 9.0e15 => {
            *v = Value::Integer(value as i64)
        }
        Value::Integer(_) => *v = Value::Float(value),
        Value::String(s) => match split_coordinate(s) {
            Some((_, g)) => *v = Value::String(join_coordinate(value, &g)),
            None => {
                return Err(DesignError::Parameter {
                    file: file.to_string(),
                    path: path.to_string(),
                    problem: format!(
                        "{s:?} is neither a number nor a gap coordinate like \"3.2 + g\""
                    ),
                })
            }
        },
        _ => {
            return Err(DesignError::Parameter {
                file: file.to_string(),
                path: path.to_string(),
                problem: "is not a number".into(),
            })
        }
    }
    Ok(())
}

/// Splits a gap coordinate `"C + F*g"` (any order of terms, `+`/`-`, `F*g`, `F g` or `g`; the
/// forms the geometry reader accepts) into
/// its constant C and the g-term as written after the sign (e.g. `"+ g"`, `"- 0.5*g"`, `""`).
/// `None` when the text is not such an expression.
pub fn split_coordinate(text: &str) -> Option<(f64, String)> {
    let t: String = text.chars().filter(|c| !c.is_whitespace()).collect();
    if t.is_empty() {
        return None;
    }
    // Split into signed terms at + or - that do not follow an exponent marker.
    let mut terms: Vec<(f64, String)> = Vec::new();
    let mut cur = String::new();
    let mut sign = 1.0;
    let chars: Vec<char> = t.chars().collect();
    for (k, &ch) in chars.iter().enumerate() {
        let after_exp =
            k > 0 && matches!(chars[k - 1], 'e' | 'E') && k > 1 && chars[k - 2].is_ascii_digit();
        if (ch == '+' || ch == '-') && !after_exp {
            if !cur.is_empty() {
                terms.push((sign, std::mem::take(&mut cur)));
            } else if k != 0 {
                return None;
            }
            sign = if ch == '-' { -1.0 } else { 1.0 };
        } else {
            cur.push(ch);
        }
    }
    if cur.is_empty() {
        return None;
    }
    terms.push((sign, cur));
    let mut constant = 0.0;
    let mut gterm = String::new();
    for (sg, term) in terms {
        if term.contains('g') {
            let k = term.strip_suffix('g')?;
            let k = k.strip_suffix('*').unwrap_or(k);
            let factor: f64 = if k.is_empty() { 1.0 } else { k.parse().ok()? };
            if !factor.is_finite() || !gterm.is_empty() {
                return None;
            }
            let op = if sg < 0.0 { "-" } else { "+" };
            gterm = if term == "g" {
                format!("{op} g")
            } else {
                format!("{op} {term}")
            };
        } else {
            let v: f64 = term.parse().ok()?;
            if !v.is_finite() {
                return None;
            }
            constant += sg * v;
        }
    }
    if gterm.is_empty() {
        return None;
    }
    Some((constant, gterm))
}

/// Writes a gap coordinate back: `constant` followed by the g-term from [`split_coordinate`].
pub fn join_coordinate(constant: f64, gterm: &str) -> String {
    format!("{constant} {gterm}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc() -> Table {
        r#"
            [spring]
            arm_width_mm = 0.8
            arms = 4
            [[region]]
            name = "plate"
            z = [3.0, 3.8]
        "#
        .parse()
        .unwrap()
    }

    #[test]
    fn vary_parses_and_spans_endpoints() {
        let v = Vary::parse("spring.arm_width_mm=0.3:1.2:4").unwrap();
        let vals = v.values();
        assert_eq!(vals.len(), 4);
        assert!((vals[0] - 0.3).abs() < 1e-15 && (vals[3] - 1.2).abs() < 1e-15);
    }

    #[test]
    fn vary_rejects_malformed_specs() {
        for bad in [
            "x",
            "=1:2:3",
            "a=1:2",
            "a=1:b:3",
            "a=1:2:0",
            "a=nan:2:3",
            "a=1:2:1",
            "a=1:2:99999999",
        ] {
            assert!(Vary::parse(bad).is_err(), "{bad} accepted");
        }
    }

    #[test]
    fn set_then_get_round_trips_by_table_and_array_paths() {
        let mut t = doc();
        set(&mut t, "spring.arm_width_mm", 0.5, "f").unwrap();
        assert_eq!(get(&t, "spring.arm_width_mm", "f").unwrap(), 0.5);
        set(&mut t, "region.plate.z.1", 4.0, "f").unwrap();
        assert_eq!(get(&t, "region.plate.z.1", "f").unwrap(), 4.0);
        set(&mut t, "spring.arms", 6.0, "f").unwrap();
        assert_eq!(t["spring"]["arms"].as_integer(), Some(6));
    }

    #[test]
    fn gap_coordinates_are_parameters_by_their_constant_part() {
        let mut t: Table = r#"
            [[region]]
            name = "plate"
            rect = [1.0, 7.5, "3.2 + g", "3.9+0.5*g"]
            [[region]]
            name = "bobbin"
            rect = [1.2, 2.6, 0.7, "1e-1 - g"]
        "#
        .parse()
        .unwrap();
        assert_eq!(get(&t, "region.plate.rect.2", "f").unwrap(), 3.2);
        assert_eq!(get(&t, "region.plate.rect.3", "f").unwrap(), 3.9);
        assert_eq!(get(&t, "region.bobbin.rect.3", "f").unwrap(), 0.1);
        set(&mut t, "region.plate.rect.2", 3.25, "f").unwrap();
        set(&mut t, "region.plate.rect.3", 4.0, "f").unwrap();
        set(&mut t, "region.bobbin.rect.3", 0.2, "f").unwrap();
        assert_eq!(t["region"][0]["rect"][2].as_str(), Some("3.25 + g"));
        assert_eq!(t["region"][0]["rect"][3].as_str(), Some("4 + 0.5*g"));
        assert_eq!(t["region"][1]["rect"][3].as_str(), Some("0.2 - g"));
        // The rewritten text reads back through the geometry's own coordinate parser.
        assert_eq!(get(&t, "region.plate.rect.2", "f").unwrap(), 3.25);
        for bad in ["g + g", "abc", "3.2 + h", "", "3.2 +"] {
            assert!(split_coordinate(bad).is_none(), "{bad} accepted");
        }
    }

    #[test]
    fn missing_paths_are_errors_naming_the_path() {
        let mut t = doc();
        let e = set(&mut t, "spring.arm_widht_mm", 0.5, "g.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("g.toml") && e.contains("spring.arm_widht_mm"),
            "{e}"
        );
        assert!(set(&mut t, "region.nothere.z.0", 1.0, "f").is_err());
        assert!(set(&mut t, "region.plate.z.7", 1.0, "f").is_err());
    }

    #[test]
    fn grid_is_the_cartesian_product() {
        let a = Vary::parse("a=0:1:2").unwrap();
        let b = Vary::parse("b=0:2:3").unwrap();
        let g = grid(&[a, b]).unwrap();
        assert_eq!(g.len(), 6);
        assert_eq!(g[0], vec![0.0, 0.0]);
        assert_eq!(g[5], vec![1.0, 2.0]);
    }
}
