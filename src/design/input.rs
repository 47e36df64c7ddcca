//! The one validated design input: the whole file deserialised once into a
//! [`crate::schema::DesignFile`] and every section validated into SI types by its stage. Design
//! studies, tolerance studies and fits edit the document (a TOML table, by dotted path:
//! `design::params`) and run this same validator again ([`DesignInput::from_table`]).

use super::config::DesignConfig;
use super::tolerance::{self, Tolerance};
use crate::geometry::{Geometry, GeometryError};
use crate::mechanics::{DriveInput, MechanicsInput};
use crate::schema::DesignFile;

/// Everything a design evaluation reads from its file, validated, in SI units.
#[derive(Debug, Clone)]
pub struct DesignInput {
    /// `[gap]`, `[outer]`, `[mesh]`, `[materials]`, `[[region]]` (and the document, `raw`).
    pub geometry: Geometry,
    /// `[spring]`, `[moving]`, `[contact]`, `[carriage]`, `[drive]` (the drive is
    /// [`DesignInput::drive`]).
    pub mechanics: MechanicsInput,
    /// `[design]`.
    pub design: DesignConfig,
    /// `[tolerances]` (empty when absent).
    pub tolerances: Vec<Tolerance>,
    /// `[requirements]`: the limits (defaults where the file says nothing) and the keys the
    /// file set.
    pub requirements: Requirements,
    /// `[[report.lines]]`: lines along which the design report plots B (empty when absent).
    pub report_lines: Vec<ReportLine>,
    /// `[calibration] fitted_targets`: the targets the file was calibrated on (empty when the
    /// file is not calibrated), so the report can say "fitted" or "prediction".
    pub fitted_targets: Vec<String>,
}

/// The `[requirements]` of a file, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Requirements {
    /// The limits (the defaults where the file says nothing).
    pub limits: super::requirements::RequirementLimits,
    /// The keys the file set (the others are defaults).
    pub set: Vec<String>,
}

/// A `[[report.lines]]` of the file: B along the straight line from `from_m` to `to_m` (r, z in
/// m) at `points` samples, plotted and tabulated by the design report beside the mid-gap line.
///
/// ```toml
/// [[report.lines]]
/// name = "pole-face"        # letters, digits, - and _ (file b_line_pole-face_*_gap.csv)
/// from_mm = [1.2, 3.0]      # [r, z], mm, inside the domain (0 <= r < outer.extent_mm, |z| < outer.extent_mm)
/// to_mm = [2.6, 3.0]
/// points = 201              # samples, 2 to 2000 (default 201)
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ReportLine {
    /// Name of the line (letters, digits, `-` and `_`), used in the CSV file names.
    pub name: String,
    /// Start of the line, [r, z], m.
    pub from_m: [f64; 2],
    /// End of the line, [r, z], m.
    pub to_m: [f64; 2],
    /// Number of samples along the line, 2 to [`MAX_LINE_POINTS`].
    pub points: usize,
}

/// Most samples of one `[[report.lines]]`.
pub const MAX_LINE_POINTS: i64 = crate::limits::geometry::REPORT_LINE_POINTS.max as i64;
/// Most `[[report.lines]]`.
pub const MAX_REPORT_LINES: usize = crate::limits::geometry::REPORT_LINES.max_count();

/// Why `name` cannot name a report line (it names the CSV file; `taken` the lines so far), if
/// it cannot.
fn line_name_problem(name: &str, taken: &[ReportLine]) -> Option<String> {
    let name_ok = !name.is_empty()
        && name.len() <= 40
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !name_ok {
        return Some(format!(
            "{name:?}: 1 to 40 letters, digits, '-' or '_' (it names the CSV file)"
        ));
    }
    if name == "mid-gap" || taken.iter().any(|o| o.name == name) {
        return Some(format!(
            "{name:?} is taken (the mid-gap line or another line)"
        ));
    }
    None
}

/// Why the end point `p` (mm) of a report line lies outside the domain of half-size `ext_mm`,
/// if it does.
fn endpoint_problem(p: [f64; 2], ext_mm: f64) -> Option<String> {
    let inside =
        p.iter().all(|v| v.is_finite()) && p[0] >= 0.0 && p[0] < ext_mm && p[1].abs() < ext_mm;
    (!inside).then(|| {
        format!(
            "[{}, {}] mm is outside the domain (0 <= r < {ext_mm} mm, |z| < {ext_mm} mm: \
             outer.extent_mm)",
            p[0], p[1]
        )
    })
}

fn report_lines(
    doc: &DesignFile,
    geometry: &Geometry,
    file: &str,
) -> Result<Vec<ReportLine>, crate::Error> {
    let Some(lines) = doc.report.as_ref().and_then(|r| r.lines.as_ref()) else {
        return Ok(Vec::new());
    };
    let bad = |path: String, problem: String| {
        crate::Error::Design(super::DesignError::Parameter {
            file: file.to_string(),
            path,
            problem,
        })
    };
    if lines.len() > MAX_REPORT_LINES {
        return Err(bad(
            "report.lines".into(),
            format!("{} lines; at most {MAX_REPORT_LINES}", lines.len()),
        ));
    }
    let ext_mm = geometry.outer.extent_m * 1e3;
    let mut out: Vec<ReportLine> = Vec::with_capacity(lines.len());
    for (i, l) in lines.iter().enumerate() {
        let key = |k: &str| format!("report.lines[{i}].{k}");
        if let Some(problem) = line_name_problem(&l.name, &out) {
            return Err(bad(key("name"), problem));
        }
        for (k, p) in [("from_mm", l.from_mm), ("to_mm", l.to_mm)] {
            if let Some(problem) = endpoint_problem(p, ext_mm) {
                return Err(bad(key(k), problem));
            }
        }
        if l.from_mm == l.to_mm {
            return Err(bad(
                key("to_mm"),
                "the line has zero length (to_mm equals from_mm)".into(),
            ));
        }
        let n = l.points.unwrap_or(201);
        if !(2..=MAX_LINE_POINTS).contains(&n) {
            return Err(bad(
                key("points"),
                format!("{n} samples; give 2 to {MAX_LINE_POINTS}"),
            ));
        }
        out.push(ReportLine {
            name: l.name.clone(),
            from_m: [l.from_mm[0] * 1e-3, l.from_mm[1] * 1e-3],
            to_m: [l.to_mm[0] * 1e-3, l.to_mm[1] * 1e-3],
            points: n as usize,
        });
    }
    Ok(out)
}

impl DesignInput {
    /// Reads and validates a design file.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<DesignInput, crate::Error> {
        let path = path.as_ref();
        let name = path.display().to_string();
        crate::geometry::check_file_size(path)?;
        let text = std::fs::read_to_string(path).map_err(|source| GeometryError::Io {
            file: name.clone(),
            source,
        })?;
        DesignInput::from_text(&text, &name)
    }

    /// Parses and validates a document; errors name `source_name`, the line and the key.
    pub fn from_text(text: &str, source_name: &str) -> Result<DesignInput, crate::Error> {
        let (doc, raw) = DesignFile::parse(text, source_name).map_err(GeometryError::from)?;
        DesignInput::from_document(doc, raw, source_name)
    }

    /// Validates an edited document (studies, fits): the same validator as a file's.
    pub fn from_table(raw: toml::Table, source_name: &str) -> Result<DesignInput, crate::Error> {
        let doc = DesignFile::from_table(&raw, source_name).map_err(GeometryError::from)?;
        DesignInput::from_document(doc, raw, source_name)
    }

    /// The input solved to `tolerance` (`--tolerance`): its document edited by
    /// [`crate::geometry::set_tolerance`] (mesh adaptation and the model's interpolation to
    /// that tolerance) and validated again, so studies and fits that edit the document keep it.
    pub fn with_tolerance(&self, tolerance: f64) -> Result<DesignInput, crate::Error> {
        let mut raw = self.geometry.raw.clone();
        crate::geometry::set_tolerance(&mut raw, tolerance);
        DesignInput::from_table(raw, &self.geometry.source)
    }

    /// The one validator: every section of `doc` (whose TOML table is `raw`), deserialised
    /// once: the geometry keeps it ([`Geometry::doc`]) and the other sections are read from it.
    pub fn from_document(
        doc: DesignFile,
        raw: toml::Table,
        source_name: &str,
    ) -> Result<DesignInput, crate::Error> {
        let tolerances = tolerance::from_section(doc.tolerances.as_ref(), &raw, source_name)?;
        let geometry = Geometry::from_document(doc, raw, source_name)?;
        let shared = std::sync::Arc::clone(&geometry.doc);
        let doc: &DesignFile = &shared;
        let mechanics = MechanicsInput::from_document(doc, source_name, Some(&geometry))?;
        let design = DesignConfig::from_section(doc.design.as_ref(), source_name)?;
        let report_lines = report_lines(doc, &geometry, source_name)?;
        let (limits, set) = super::requirements::RequirementLimits::from_section(
            doc.requirements.as_ref(),
            source_name,
        )?;
        Ok(DesignInput {
            geometry,
            mechanics,
            design,
            tolerances,
            requirements: Requirements { limits, set },
            report_lines,
            fitted_targets: doc
                .calibration
                .as_ref()
                .map(|c| c.fitted_targets.clone())
                .unwrap_or_default(),
        })
    }

    /// `[drive]`.
    pub fn drive(&self) -> &DriveInput {
        &self.mechanics.drive
    }
}
