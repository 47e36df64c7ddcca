//! Measured force-versus-current points (paper Fig. 13 form): a CSV file with a header line
//! naming `current_a` and `force_n` columns (any order; `#` starts a comment line).

use super::DesignError;

/// One measured point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Measured {
    /// Coil current, A.
    pub current_a: f64,
    /// Measured contact force, N.
    pub force_n: f64,
}

/// Most data rows of a measured CSV.
pub const MAX_MEASURED_ROWS: usize = crate::limits::files::MEASURED_ROWS.max_count();
/// Largest current of a measured row, A (the magnetic solver's limit).
pub const MAX_CURRENT_A: f64 = crate::limits::flags::CURRENT_A.max;

/// Parses the CSV text (at most [`MAX_MEASURED_ROWS`] rows); `file` names it in errors. Read with the `csv` crate: fields may be
/// quoted (`"current_a","force_n"`), surrounding spaces are trimmed, and a UTF-8 byte-order mark
/// (what Excel writes as "CSV UTF-8") is skipped.
pub fn parse_measured(text: &str, file: &str) -> Result<Vec<Measured>, DesignError> {
    let bad = |line: usize, problem: String| DesignError::Parameter {
        file: file.to_string(),
        path: format!("line {line}"),
        problem,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut records = reader.records().filter(|r| {
        // blank lines are skipped by the reader; a line of only separators is blank too
        !matches!(r, Ok(rec) if rec.iter().all(str::is_empty))
    });
    let line_of = |r: &csv::StringRecord| r.position().map_or(0, |p| p.line() as usize);
    let header = match records.next() {
        None => {
            return Err(bad(
                1,
                "empty file: expected a header `current_a,force_n`".into(),
            ))
        }
        Some(Err(e)) => return Err(bad(1, e.to_string())),
        Some(Ok(h)) => h,
    };
    let hl = line_of(&header);
    let cols: Vec<String> = header.iter().map(str::to_string).collect();
    let find = |name: &str| {
        cols.iter().position(|c| c == name).ok_or_else(|| {
            bad(
                hl,
                format!("header has no column {name:?} (found {cols:?})"),
            )
        })
    };
    let (ic, ifo) = (find("current_a")?, find("force_n")?);
    let mut out = Vec::new();
    for rec in records {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line() as usize);
            bad(line, e.to_string())
        })?;
        let ln = line_of(&rec);
        let row = measured_row(&rec, (cols.len(), ic, ifo), &|problem| bad(ln, problem))?;
        if out.len() == MAX_MEASURED_ROWS {
            return Err(bad(
                ln,
                format!("more than {MAX_MEASURED_ROWS} data rows (each is a magnetic solve)"),
            ));
        }
        out.push(row);
    }
    if out.is_empty() {
        return Err(bad(hl, "no data rows".into()));
    }
    Ok(out)
}

/// One data row: `n_cols` fields, the current (column `ic`: >= 0, within the solver's limit)
/// and the force (column `ifo`), both finite numbers; `bad` words a refusal of the row.
fn measured_row(
    rec: &csv::StringRecord,
    (n_cols, ic, ifo): (usize, usize, usize),
    bad: &dyn Fn(String) -> DesignError,
) -> Result<Measured, DesignError> {
    if rec.len() != n_cols {
        return Err(bad(format!(
            "{} fields, the header has {n_cols}",
            rec.len()
        )));
    }
    let num = |i: usize, what: &str| -> Result<f64, DesignError> {
        let v: f64 = rec[i]
            .parse()
            .map_err(|_| bad(format!("{what} {:?} is not a number", &rec[i])))?;
        if !v.is_finite() {
            return Err(bad(format!("{what} is not finite")));
        }
        Ok(v)
    };
    let current_a = num(ic, "current_a")?;
    let force_n = num(ifo, "force_n")?;
    if current_a < 0.0 {
        return Err(bad(format!("current_a {current_a} is negative; give the magnitude (the force does not depend on the sign)")));
    }
    if current_a > MAX_CURRENT_A {
        return Err(bad(format!("current_a {current_a} A is above {MAX_CURRENT_A} A, the solver's limit (the actuator's coil is driven with about 0.1 A)"),
        ));
    }
    Ok(Measured { current_a, force_n })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_columns_in_any_order_with_comments() {
        let m = parse_measured(
            "# paper\nforce_n, current_a\n1.24, 0.15\n\n0.03,0.02\n",
            "m.csv",
        )
        .unwrap();
        assert_eq!(
            m,
            vec![
                Measured {
                    current_a: 0.15,
                    force_n: 1.24
                },
                Measured {
                    current_a: 0.02,
                    force_n: 0.03
                }
            ]
        );
    }

    #[test]
    fn reads_excel_csv_utf8_with_byte_order_mark_quotes_and_crlf() {
        let text = "\u{feff}\"current_a\",\"force_n\"\r\n0.15,\"1.24\"\r\n";
        let m = parse_measured(text, "excel.csv").unwrap();
        assert_eq!(
            m,
            vec![Measured {
                current_a: 0.15,
                force_n: 1.24
            }]
        );
    }

    #[test]
    fn malformed_files_name_the_line() {
        for (text, needle) in [
            ("", "empty"),
            ("a,b\n1,2\n", "current_a"),
            ("current_a,force_n\n0.1\n", "line 2"),
            ("current_a,force_n\n0.1,x\n", "line 2"),
            ("current_a,force_n\n-0.1,1\n", "negative"),
            ("current_a,force_n\n", "no data"),
        ] {
            let e = parse_measured(text, "m.csv").unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("m.csv"), "{text:?}: {e}");
        }
    }
}
