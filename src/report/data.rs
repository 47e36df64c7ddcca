//! Stable, typed data files: CSV tables with fixed column names carrying their unit
//! (`gap_um`, `current_a`, `force_n`, `f1_hz`), one number format, JSON with a
//! [`FORMAT_VERSION`], and a generated `README.txt` per output directory naming every file, its
//! columns and their units.
//!
//! Rules (what a script may rely on):
//! - a column name never contains a computed value: the design's values go in their own columns
//!   (e.g. a `f1_hz` column in a Bode table) or in the JSON files;
//! - lengths at the interface are in um where the geometry file speaks um (gaps, clearances),
//!   otherwise SI; the unit is the name's suffix (`_um`, `_m`, `_n`, `_a`, `_hz`, `_db`, `_deg`,
//!   `_s`, `_t`, `_wb`, `_h`, `_j`, `_pct`, compound units spelled out: `_n_per_m`,
//!   `_h2_per_m2` for (H/m)^2); a dimensionless number ends in `_ratio`; a count is a plural
//!   noun (`newton_iterations`, `nodes`); text and true/false columns have no suffix
//!   (`region`, `pass`); the one exception is `requirements.csv`, whose `value` and `limit`
//!   carry their unit in the `unit` column;
//! - numbers are written by [`num`]: the shortest text that reads back to the same f64,
//!   plain decimal for 1e-3 <= |x| < 1e15, scientific (`1.5e-25`) outside, `0` for zero; a
//!   missing or non-finite value is an empty cell (read as NaN by pandas and numpy);
//! - files are written with the `csv` crate (RFC 4180 quoting), UTF-8 without byte-order mark,
//!   `\n` line ends.

use super::ReportError;
use std::fmt::Write as _;

/// Version of the layout of every JSON and CSV file written by stiffact; bumped when a key or a
/// column is renamed or changes meaning (adding one does not bump it). Version 2: enumerated
/// values in the file's spellings (`quadratic`, `literal-rest-gap`, `guided`), tuples as keyed
/// objects, K(z) in (H/m)^2 and null at zero current, dimensionless CSV columns ending in
/// `_ratio` (`docs/report-json.md` lists every change).
pub const FORMAT_VERSION: u32 = 2;

pub use crate::format::num;

/// One cell of a table.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number, written in its shortest round-trip form ([`num`]; empty when not finite).
    Num(f64),
    /// A whole number.
    Int(i64),
    /// `true` or `false`.
    Bool(bool),
    /// Text (quoted by the CSV writer where needed).
    Text(String),
    /// No value (e.g. a design whose evaluation failed).
    Empty,
}

impl Cell {
    fn text(&self) -> String {
        match self {
            Cell::Num(v) => num(*v),
            Cell::Int(i) => i.to_string(),
            Cell::Bool(b) => b.to_string(),
            Cell::Text(t) => t.clone(),
            Cell::Empty => String::new(),
        }
    }
}

impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::Num(v)
    }
}
impl From<Option<f64>> for Cell {
    fn from(v: Option<f64>) -> Self {
        v.map_or(Cell::Empty, Cell::Num)
    }
}
impl From<usize> for Cell {
    fn from(v: usize) -> Self {
        Cell::Int(v as i64)
    }
}
impl From<bool> for Cell {
    fn from(v: bool) -> Self {
        Cell::Bool(v)
    }
}
impl From<&str> for Cell {
    fn from(v: &str) -> Self {
        Cell::Text(v.to_string())
    }
}
impl From<String> for Cell {
    fn from(v: String) -> Self {
        Cell::Text(v)
    }
}

/// A column: its fixed name (unit as suffix), the unit spelled out, and what it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Column name as written in the header, the unit as suffix (e.g. `gap_um`).
    pub name: String,
    /// The unit spelled out (`"um"`, `"N"`, `"-"` for none).
    pub unit: String,
    /// What the column holds, for the README.
    pub about: String,
}

/// A column (builder shorthand): `col("gap_um", "um", "gap between plate and stator")`.
pub fn col(name: &str, unit: &str, about: &str) -> Column {
    Column {
        name: name.into(),
        unit: unit.into(),
        about: about.into(),
    }
}

/// A CSV table with documented columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// What one row is, for the README.
    pub about: String,
    /// The columns, in order.
    pub columns: Vec<Column>,
    /// The rows, one cell per column.
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// An empty table with `columns`, whose row is described by `about`.
    pub fn new(about: &str, columns: Vec<Column>) -> Table {
        Table {
            about: about.into(),
            columns,
            rows: Vec::new(),
        }
    }

    /// Adds a row; its length must match the columns (checked when written).
    pub fn row(&mut self, cells: Vec<Cell>) {
        self.rows.push(cells);
    }

    /// The CSV bytes (header of the column names, then the rows).
    pub fn to_csv(&self) -> Result<Vec<u8>, ReportError> {
        let err = |e: String| ReportError::Serialize {
            what: format!("CSV table '{}'", self.about),
            problem: e,
        };
        let mut w = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(Vec::new());
        w.write_record(self.columns.iter().map(|c| c.name.as_str()))
            .map_err(|e| err(e.to_string()))?;
        for (i, r) in self.rows.iter().enumerate() {
            if r.len() != self.columns.len() {
                return Err(err(format!(
                    "row {i} has {} cells, the header {}",
                    r.len(),
                    self.columns.len()
                )));
            }
            w.write_record(r.iter().map(Cell::text))
                .map_err(|e| err(e.to_string()))?;
        }
        w.into_inner().map_err(|e| err(e.to_string()))
    }

    /// The CSV as text.
    pub fn to_csv_string(&self) -> Result<String, ReportError> {
        String::from_utf8(self.to_csv()?).map_err(|e| ReportError::Serialize {
            what: "CSV table".into(),
            problem: e.to_string(),
        })
    }
}

/// What the README says about one file.
#[derive(Debug, Clone, PartialEq)]
pub struct FileDoc {
    /// Path relative to the directory of the README.
    pub name: String,
    /// What the file holds, one line.
    pub about: String,
    /// The columns of a CSV file (empty for other files).
    pub columns: Vec<Column>,
}

/// The index of an output directory, rendered as `README.txt`.
#[derive(Debug, Clone, Default)]
pub struct Index {
    /// Title of the README (first line).
    pub title: String,
    /// The documented files, in the order added.
    pub files: Vec<FileDoc>,
}

impl Index {
    /// An empty index titled `title`.
    pub fn new(title: &str) -> Index {
        Index {
            title: title.into(),
            files: Vec::new(),
        }
    }

    /// Documents a file (a later entry of the same name replaces the earlier one).
    pub fn add(&mut self, name: &str, about: &str, columns: Vec<Column>) {
        self.files.retain(|f| f.name != name);
        self.files.push(FileDoc {
            name: name.into(),
            about: about.into(),
            columns,
        });
    }

    /// The README text.
    pub fn render(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "{}", self.title);
        let _ = writeln!(s, "{}\n", "=".repeat(self.title.chars().count().max(3)));
        let _ = writeln!(
            s,
            "Written by stiffact {} (data format version {FORMAT_VERSION}).\n\
             CSV files: UTF-8, comma-separated, one header line of fixed column names whose\n\
             suffix is the unit (_um micrometre, _m metre, _n newton, _a ampere, _hz hertz,\n\
             _db decibel, _deg degree, _s second, _t tesla, _wb weber, _h henry, _j joule,\n\
             _pct percent, _ratio dimensionless); numbers in shortest round-trip form; an\n\
             empty cell is a missing or undefined value. JSON files carry \"format_version\".\n\
             Load with e.g.\n\
             pandas.read_csv(\"magnetics_sweep.csv\")[\"force_n\"].\n",
            env!("CARGO_PKG_VERSION")
        );
        let mut files = self.files.clone();
        files.sort_by(|a, b| a.name.cmp(&b.name));
        for f in &files {
            let _ = writeln!(s, "{}", f.name);
            let _ = writeln!(s, "    {}", f.about);
            if !f.columns.is_empty() {
                let w = f.columns.iter().map(|c| c.name.len()).max().unwrap_or(0);
                for c in &f.columns {
                    let unit = if c.unit.is_empty() { "-" } else { &c.unit };
                    let _ = writeln!(s, "    {:<w$}  [{unit}]  {}", c.name, c.about);
                }
            }
            s.push('\n');
        }
        s
    }
}

/// Serialises `value` as pretty JSON with `"format_version"` as the first key, the value's own
/// keys following in their order (a value that is not a JSON object, e.g. a list, is put under
/// `"data"`).
pub fn versioned_json<T: serde::Serialize>(value: &T) -> Result<String, ReportError> {
    #[derive(serde::Serialize)]
    struct Flat<'a, T> {
        format_version: u32,
        #[serde(flatten)]
        inner: &'a T,
    }
    #[derive(serde::Serialize)]
    struct Wrapped<'a, T> {
        format_version: u32,
        data: &'a T,
    }
    let flat = serde_json::to_string_pretty(&Flat {
        format_version: FORMAT_VERSION,
        inner: value,
    });
    match flat {
        Ok(s) => Ok(s),
        Err(_) => serde_json::to_string_pretty(&Wrapped {
            format_version: FORMAT_VERSION,
            data: value,
        })
        .map_err(|e| ReportError::Serialize {
            what: "JSON document".into(),
            problem: e.to_string(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_exactly_and_stay_short() {
        for v in [
            0.1 + 0.2,
            12.4e-6,
            1.24,
            1507.190769483206,
            1e-25,
            -3.5e-7,
            6.02e23,
            1e15,
            9.999e14,
            1e-3,
            0.000012310352945205335,
        ] {
            let t = num(v);
            assert_eq!(t.parse::<f64>().unwrap(), v, "{t}");
            assert!(t.len() <= 24, "{t}");
        }
        assert_eq!(num(0.0), "0");
        assert_eq!(num(-0.0), "0");
        assert_eq!(num(200.0), "200");
        assert_eq!(num(1e-25), "1e-25");
        assert_eq!(num(f64::NAN), "");
        assert_eq!(num(f64::INFINITY), "");
    }

    #[test]
    fn csv_quotes_text_and_checks_row_lengths() {
        let mut t = Table::new("test", vec![col("name", "", "n"), col("x_m", "m", "x")]);
        t.row(vec!["a, \"b\"".into(), 1.5.into()]);
        t.row(vec![Cell::Empty, None.into()]);
        let s = t.to_csv_string().unwrap();
        assert_eq!(s, "name,x_m\n\"a, \"\"b\"\"\",1.5\n,\n");
        t.row(vec![1.0.into()]);
        assert!(t.to_csv().is_err());
    }

    #[test]
    fn readme_lists_files_with_columns_and_units() {
        let mut ix = Index::new("out");
        ix.add("b.csv", "rows", vec![col("gap_um", "um", "the gap")]);
        ix.add("a.json", "doc", vec![]);
        let s = ix.render();
        assert!(s.find("a.json").unwrap() < s.find("b.csv").unwrap());
        assert!(s.contains("gap_um  [um]  the gap"));
    }

    #[test]
    fn json_gets_a_format_version_first() {
        #[derive(serde::Serialize)]
        struct D {
            a: f64,
        }
        let s = versioned_json(&D { a: 1.0 }).unwrap();
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(v["format_version"], FORMAT_VERSION);
        assert_eq!(v["a"], 1.0);
        assert!(s.find("format_version").unwrap() < s.find("\"a\"").unwrap());
        let s = versioned_json(&vec![1, 2]).unwrap();
        assert!(s.contains("\"data\""));
    }
}
