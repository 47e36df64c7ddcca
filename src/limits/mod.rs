//! Plausibility limits: the one table of every number stiffact reads, wherever it comes from
//! (a geometry file, a flag, a fit, a `--map` or a file stiffact wrote and reads back), with
//! its accepted range, its default and the physical reason for both.
//!
//! Every reader checks a value through [`Source::check`] (or [`Source::or_default`], which also
//! records ASSUMED defaults) against the entry that governs it, so a value is refused the same
//! way whether the user typed it, a fit proposed it or a study set it. A refused value is a
//! [`Refusal`] naming the file (or flag), the field and the range; the stages turn it into
//! their input error (exit 2). `calibrate --fit PATH` takes the range of the entry governing
//! PATH ([`for_path`]) as its default bounds.
//!
//! The README's Limits table is [`markdown_table`] of [`TABLE`] (a test compares them), and the
//! mechanics module's table of defaults is tested against the defaults here.
//!
//! This module is the bottom layer: it names no other module of the crate. The entries are in
//! [`geometry`], [`mechanics`], [`flags`] and [`files`], by where the value comes from.

use std::fmt::Write as _;

pub mod files;
pub mod flags;
pub mod geometry;
pub mod mechanics;

/// Where a default comes from: ASSUMED defaults are listed in every report that uses them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Origin {
    /// From the paper.
    Paper,
    /// From a standard or a handbook.
    Handbook,
    /// Not from any source: an assumption, with why it was chosen.
    Assumed(&'static str),
    /// A numerical setting (converged, or a cost/accuracy choice).
    Numerical,
}

impl Origin {
    fn word(self) -> &'static str {
        match self {
            Origin::Paper => "paper",
            Origin::Handbook => "handbook",
            Origin::Assumed(_) => "ASSUMED",
            Origin::Numerical => "numerical",
        }
    }
}

/// The default of an entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Default {
    /// No default: the value must be given (or its absence means something else).
    None,
    /// This number.
    Value(f64, Origin),
    /// Computed from other inputs, as described.
    Derived(&'static str),
}

/// One entry of the table: the accepted range of the values at `keys`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// The file keys (dotted paths, `*` for any name or index) and flags it governs.
    pub keys: &'static [&'static str],
    /// The unit of the value as written (file or flag unit).
    pub unit: &'static str,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// `min` itself is refused (the range is open at the bottom).
    pub min_open: bool,
    /// `max` itself is refused.
    pub max_open: bool,
    /// Only whole numbers.
    pub whole: bool,
    /// The default when the key is absent.
    pub default: Default,
    /// Why the range is what it is (goes into every refusal).
    pub why: &'static str,
}

impl Limit {
    /// `[min, max]` of real numbers at `keys`.
    pub const fn new(
        keys: &'static [&'static str],
        unit: &'static str,
        min: f64,
        max: f64,
        why: &'static str,
    ) -> Limit {
        Limit {
            keys,
            unit,
            min,
            max,
            min_open: false,
            max_open: false,
            whole: false,
            default: Default::None,
            why,
        }
    }

    /// The range open at the bottom: `(min, max]`.
    pub const fn above(mut self) -> Limit {
        self.min_open = true;
        self
    }

    /// The range open at the top.
    pub const fn below(mut self) -> Limit {
        self.max_open = true;
        self
    }

    /// Whole numbers only.
    pub const fn whole(mut self) -> Limit {
        self.whole = true;
        self
    }

    /// With a numeric default.
    pub const fn default(mut self, v: f64, origin: Origin) -> Limit {
        self.default = Default::Value(v, origin);
        self
    }

    /// With a computed default.
    pub const fn derived(mut self, how: &'static str) -> Limit {
        self.default = Default::Derived(how);
        self
    }

    /// Whether `v` is accepted (finite, in range, whole when required).
    pub fn accepts(&self, v: f64) -> bool {
        v.is_finite()
            && (if self.min_open {
                v > self.min
            } else {
                v >= self.min
            })
            && (if self.max_open {
                v < self.max
            } else {
                v <= self.max
            })
            && (!self.whole || v.fract() == 0.0)
    }

    /// Largest accepted value as a count (whole-number entries).
    pub const fn max_count(&self) -> usize {
        self.max as usize
    }

    /// The numeric default (a flag's default value; panics for an entry without one, at
    /// compile time in a `const`).
    pub const fn default_value(&self) -> f64 {
        match self.default {
            Default::Value(v, _) => v,
            _ => panic!("the entry has no numeric default"),
        }
    }

    /// [`Limit::default_value`] as a count (whole-number entries).
    pub const fn default_count(&self) -> usize {
        self.default_value() as usize
    }

    /// The range as written in messages and the README: `[0.1, 1e4]`, `(0, 1000]`, `1-64`.
    pub fn range_text(&self) -> String {
        if self.whole && !self.min_open && !self.max_open {
            return format!("{}-{}", num(self.min), num(self.max));
        }
        format!(
            "{}{}, {}{}",
            if self.min_open { '(' } else { '[' },
            num(self.min),
            num(self.max),
            if self.max_open { ')' } else { ']' }
        )
    }

    /// The first key (the entry's name in messages about it).
    pub fn name(&self) -> &'static str {
        self.keys.first().copied().unwrap_or("")
    }

    /// Why `v` is refused, or `None` when it is accepted.
    pub fn problem(&self, v: f64) -> Option<String> {
        if !v.is_finite() {
            return Some(format!("{v} is not a finite number"));
        }
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        if self.whole && v.fract() != 0.0 {
            return Some(format!(
                "{} is not a whole number (accepted: {}{unit}): {}",
                num(v),
                self.range_text(),
                self.why
            ));
        }
        if self.accepts(v) {
            return None;
        }
        Some(format!(
            "{}{unit} is outside {}{unit}: {}",
            num(v),
            self.range_text(),
            self.why
        ))
    }
}

/// A number as the table prints it: `1e4`, `0.01`, `2.6`, `1e-8`.
pub fn num(v: f64) -> String {
    let a = v.abs();
    if v != 0.0 && !(1e-3..1e5).contains(&a) {
        let s = format!("{v:e}");
        let short = s.split('e').next().is_some_and(|m| m.len() <= 3);
        if short || v.fract() != 0.0 {
            return s;
        }
    }
    format!("{v}")
}

/// A refused value: the file (or none for a flag), the dotted section, the key and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    /// The file the value was read from (`None`: a command-line flag).
    pub file: Option<String>,
    /// The section (dotted prefix of the key; empty when the key is a full path or a flag).
    pub section: String,
    /// The key within the section, or the flag.
    pub key: String,
    /// What is wrong, with the value and the accepted range.
    pub problem: String,
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(file) = &self.file {
            write!(f, "{file}: ")?;
        }
        write!(f, "{}: {}", self.field(), self.problem)
    }
}

impl std::error::Error for Refusal {}

impl Refusal {
    /// The section and key as one dotted path.
    pub fn field(&self) -> String {
        if self.section.is_empty() {
            self.key.clone()
        } else {
            format!("{}.{}", self.section, self.key)
        }
    }
}

/// Where checked values come from (a file and a section of it, or the command line): the one
/// validation helper of every reader. It builds [`Refusal`]s that name the culprit.
#[derive(Debug, Clone, Copy)]
pub struct Source<'a> {
    file: Option<&'a str>,
    section: &'a str,
}

impl<'a> Source<'a> {
    /// Values of the file `file` (keys given as full dotted paths).
    pub fn file(file: &'a str) -> Source<'a> {
        Source {
            file: Some(file),
            section: "",
        }
    }

    /// Values of the command line (keys are the flags).
    pub const FLAGS: Source<'static> = Source {
        file: None,
        section: "",
    };

    /// The same file, keys relative to `section` (e.g. `spring`).
    pub fn section(self, section: &'a str) -> Source<'a> {
        Source {
            file: self.file,
            section,
        }
    }

    /// The file name (empty for flags).
    pub fn file_name(&self) -> &'a str {
        self.file.unwrap_or("")
    }

    /// The section.
    pub fn section_name(&self) -> &'a str {
        self.section
    }

    /// A refusal of `key` for `problem`.
    pub fn err(&self, key: impl Into<String>, problem: impl Into<String>) -> Refusal {
        Refusal {
            file: self.file.map(str::to_string),
            section: self.section.to_string(),
            key: key.into(),
            problem: problem.into(),
        }
    }

    /// `v` at `key` checked against `limit` (finite, in range, whole when required).
    pub fn check(&self, limit: &Limit, key: &str, v: f64) -> Result<f64, Refusal> {
        match limit.problem(v) {
            None => Ok(v),
            Some(p) => Err(self.err(key, p)),
        }
    }

    /// A whole-number count at `key` (e.g. the points of a table) checked against `limit`.
    pub fn count(&self, limit: &Limit, key: &str, n: usize) -> Result<usize, Refusal> {
        self.check(limit, key, n as f64).map(|_| n)
    }

    /// An optional value, checked when given.
    pub fn check_opt(
        &self,
        limit: &Limit,
        key: &str,
        v: Option<f64>,
    ) -> Result<Option<f64>, Refusal> {
        v.map(|v| self.check(limit, key, v)).transpose()
    }

    /// The given value (checked) or the entry's numeric default; an ASSUMED default that is
    /// used is recorded in `notes` as "section.key = value (assumed: why)". An entry without a
    /// numeric default and no value is refused as missing.
    pub fn or_default(
        &self,
        limit: &Limit,
        key: &str,
        v: Option<f64>,
        notes: &mut Vec<String>,
    ) -> Result<f64, Refusal> {
        match (v, limit.default) {
            (Some(v), _) => self.check(limit, key, v),
            (None, Default::Value(d, origin)) => {
                if let Origin::Assumed(why) = origin {
                    let path = if self.section.is_empty() {
                        key.to_string()
                    } else {
                        format!("{}.{key}", self.section)
                    };
                    notes.push(format!("{path} = {d} (assumed: {why})"));
                }
                Ok(d)
            }
            (None, _) => Err(self.err(key, "missing: give a value")),
        }
    }

    /// A finite number (no range: the entry's checks come later).
    pub fn finite(&self, key: &str, v: f64) -> Result<f64, Refusal> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(key, format!("{v} is not a finite number")))
        }
    }

    /// The section `name` of a document, which must be present.
    pub fn required<'s, T>(&self, v: &'s Option<T>, name: &str) -> Result<&'s T, Refusal> {
        v.as_ref()
            .ok_or_else(|| self.err(name, format!("missing section [{name}]")))
    }
}

/// The entry governing the dotted `path` (`spring.arm_width_mm`, `region.bobbin.rect.2`,
/// `materials.steel.resistivity_ohm_m`): the first whose key matches it, `*` matching any
/// one component.
pub fn for_path(path: &str) -> Option<&'static Limit> {
    let parts: Vec<&str> = path.split('.').collect();
    TABLE.iter().copied().find(|l| {
        l.keys.iter().any(|k| {
            let kp: Vec<&str> = k.split('.').collect();
            kp.len() == parts.len() && kp.iter().zip(&parts).all(|(a, b)| *a == "*" || a == b)
        })
    })
}

/// The whole table, in README order.
pub const TABLE: &[&Limit] = &[
    &geometry::GEOMETRY_FILE_BYTES,
    &geometry::GAP_UM,
    &geometry::COORDINATE_MM,
    &geometry::GAP_FACTOR,
    &geometry::POLYGON_VERTICES,
    &geometry::OUTER_EXTENT_MM,
    &geometry::MESH_SIZE_MM,
    &geometry::MESH_GROWTH,
    &geometry::MESH_GAP_LAYERS,
    &geometry::MESH_SCALE,
    &geometry::FIT_MESH_SCALE,
    &geometry::MESH_MAX_NODES,
    &geometry::MESH_TARGET_ERROR,
    &geometry::MU_R,
    &geometry::BH_POINTS,
    &geometry::BH_POLARIZATION_T,
    &geometry::DENSITY_KG_M3,
    &geometry::MATERIAL_E_GPA,
    &geometry::MATERIAL_POISSON,
    &geometry::MATERIAL_STRENGTH_MPA,
    &geometry::RESISTIVITY_OHM_M,
    &geometry::TURNS,
    &geometry::WIRE_DIAMETER_MM,
    &geometry::COIL_RESISTANCE_OHM,
    &geometry::FILLET_RADIUS_MM,
    &geometry::FILLET_SEGMENTS,
    &geometry::FILLET_CORNER,
    &geometry::REPORT_LINE_POINTS,
    &geometry::REPORT_LINES,
    &mechanics::SPRING_ARMS,
    &mechanics::SPRING_ARM_TABLES,
    &mechanics::SPRING_ARM_POINTS,
    &mechanics::SPRING_ARM_POINT_MM,
    &mechanics::SPRING_HUB_RADIUS_MM,
    &mechanics::SPRING_RING_RADIUS_MM,
    &mechanics::SPRING_ARM_WIDTH_MM,
    &mechanics::SPRING_THICKNESS_MM,
    &mechanics::SPRING_E_GPA,
    &mechanics::SPRING_POISSON,
    &mechanics::SPRING_STRENGTH_MPA,
    &mechanics::SPRING_TENSILE_MPA,
    &mechanics::SPRING_ELEMENTS,
    &mechanics::SPRING_AXIAL_K,
    &mechanics::FRAME_NODES,
    &mechanics::MOVING_MASS_G,
    &mechanics::MOVING_EXTRA_MASS_G,
    &mechanics::MOVING_INERTIA_KG_MM2,
    &mechanics::SHAFT_DIAMETER_MM,
    &mechanics::TIP_HEIGHT_MM,
    &mechanics::SHAFT_E_GPA,
    &mechanics::SHAFT_POISSON,
    &mechanics::MOVING_DAMPING,
    &mechanics::CLEARANCE_UM,
    &mechanics::TIP_RADIUS_MM,
    &mechanics::FACE_RADIUS_MM,
    &mechanics::FRICTION,
    &mechanics::TIP_E_GPA,
    &mechanics::TIP_POISSON,
    &mechanics::CARRIAGE_E_GPA,
    &mechanics::CARRIAGE_POISSON,
    &mechanics::RADIUS_FROM_PIVOT_MM,
    &mechanics::AIRFLOW_NM,
    &mechanics::LOSS_FACTOR,
    &mechanics::CARRIAGE_INERTIA,
    &mechanics::CARRIAGE_MASS_KG,
    &mechanics::HEAD_RADIUS_MM,
    &mechanics::CARRIAGE_MODE_HZ,
    &mechanics::CARRIAGE_DAMPING,
    &mechanics::SUPPLY_VOLTAGE_V,
    &mechanics::OPERATING_CURRENT_A,
    &mechanics::SERIES_RESISTANCE_OHM,
    &mechanics::CONTACT_CURRENT_A,
    &mechanics::SINE_FREQUENCY_HZ,
    &mechanics::SINE_AMPLITUDE_A,
    &mechanics::HOLD_MS,
    &flags::CURRENT_A,
    &flags::LIST_VALUES,
    &flags::SWEEP_POINTS,
    &flags::T_END_MS,
    &flags::RTOL,
    &flags::SNAPSHOTS,
    &flags::SNAPSHOT_SPACING_MS,
    &flags::F1_HZ,
    &flags::F1_VALUES,
    &flags::SERVO_ZETA,
    &flags::K_ESTIMATOR,
    &flags::MONTE_CARLO,
    &flags::STUDY_POINTS,
    &flags::SHARDS,
    &flags::FIT_PARAMS,
    &flags::TARGETS,
    &flags::TARGET_SIGMA,
    &flags::TARGET_MISS_SIGMA,
    &flags::MAX_ITERATIONS,
    &flags::MAX_EVALUATIONS,
    &flags::MAX_ROUNDS,
    &flags::MOVE_LIMIT,
    &flags::OPTIMIZE_VARIABLES,
    &flags::PARETO_POINTS,
    &flags::SENSITIVITY_TOP,
    &flags::REQUIRED_FORCE_N,
    &flags::REQUIRED_TIME_S,
    &flags::REQUIRED_RATIO,
    &flags::REQUIRED_REDUCTION_PCT,
    &flags::REQUIRED_GAIN_MARGIN_DB,
    &flags::REQUIRED_PHASE_MARGIN_DEG,
    &flags::REQUIRED_SIZE_MM,
    &flags::REQUIRED_VOLUME_MM3,
    &flags::REQUIRED_FILL_FACTOR,
    &files::MEASURED_BYTES,
    &files::MEASURED_ROWS,
    &files::PSD_BYTES,
    &files::PSD_ROWS,
    &files::PSD_M2_PER_HZ,
    &files::PSD_FREQUENCY_HZ,
    &files::MAP_BYTES,
    &files::MAP_GRID,
    &files::MAP_GAP_M,
    &files::MAP_CURRENT_A,
    &files::MAP_FORCE_N,
    &files::MAP_FLUX_LINKAGE_WB,
    &files::STUDY_RECORD_BYTES,
    &files::PARETO_RECORD_BYTES,
    &files::STUDY_POINT_VALUES,
    &files::REPORT_BYTES,
];

/// The table as the README's Markdown Limits table (one row per entry).
pub fn markdown_table() -> String {
    let mut s =
        String::from("| input | accepted | unit | default | why |\n|---|---|---|---|---|\n");
    for l in TABLE {
        let keys: Vec<String> = l.keys.iter().map(|k| format!("`{k}`")).collect();
        let default = match l.default {
            Default::None => "-".to_string(),
            Default::Value(v, o) => format!("{} ({})", num(v), o.word()),
            Default::Derived(how) => how.to_string(),
        };
        let range = if l.whole {
            format!("{} (whole)", l.range_text())
        } else {
            l.range_text()
        };
        let _ = writeln!(
            s,
            "| {} | {range} | {} | {default} | {} |",
            keys.join(", "),
            l.unit,
            l.why.replace('|', "\\|")
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::flags::*;
    use super::geometry::*;
    use super::mechanics::*;
    use super::*;

    #[test]
    fn every_limit_constant_is_in_the_table_once() {
        let table = include_str!("mod.rs")
            .split("pub const TABLE")
            .nth(1)
            .unwrap();
        let mut names = 0;
        for (module, src) in [
            ("geometry", include_str!("geometry.rs")),
            ("mechanics", include_str!("mechanics.rs")),
            ("flags", include_str!("flags.rs")),
            ("files", include_str!("files.rs")),
        ] {
            for n in src
                .lines()
                .filter_map(|l| l.strip_prefix("pub const "))
                .filter_map(|l| l.split_once(": Limit").map(|(n, _)| n))
            {
                let listed = table.matches(&format!("&{module}::{n},")).count();
                assert_eq!(listed, 1, "{module}::{n} is listed {listed} times in TABLE");
                names += 1;
            }
        }
        assert!(names > 50);
        assert_eq!(TABLE.len(), names);
    }

    #[test]
    fn every_default_lies_in_its_own_range() {
        for l in TABLE {
            if let Default::Value(v, _) = l.default {
                assert!(
                    l.accepts(v),
                    "{}: default {v} outside {}",
                    l.name(),
                    l.range_text()
                );
            }
            assert!(l.min < l.max, "{}", l.name());
        }
    }

    #[test]
    fn the_readme_limits_table_is_the_table() {
        let readme = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"));
        let begin = "<!-- limits table: generated from src/limits.rs -->\n";
        let end = "<!-- end of limits table -->";
        let start = readme.find(begin).expect("README has the limits markers") + begin.len();
        let stop = readme[start..]
            .find(end)
            .expect("README closes the limits table")
            + start;
        let want = markdown_table();
        assert!(
            readme[start..stop] == want,
            "README.md's Limits table differs from src/limits.rs; replace it with:\n{want}"
        );
    }

    #[test]
    fn refusals_name_the_file_field_value_range_and_reason() {
        let s = Source::file("x.toml").section("spring");
        let e = s
            .check(&SPRING_ARM_WIDTH_MM, "arm_width_mm", 1e-9)
            .unwrap_err();
        let msg = e.to_string();
        for needle in [
            "x.toml",
            "spring.arm_width_mm",
            "1e-9",
            "[0.01, 100]",
            "etched",
        ] {
            assert!(msg.contains(needle), "{needle}: {msg}");
        }
        let e = Source::FLAGS
            .check(&T_END_MS, "--t-end-ms", 1e300)
            .unwrap_err();
        assert_eq!(e.file, None);
        assert!(e
            .to_string()
            .starts_with("--t-end-ms: 1e300 ms is outside (0, 1000] ms"));
        let e = Source::file("x")
            .check(&TURNS, "coil.turns", 252.5)
            .unwrap_err();
        assert!(e.problem.contains("not a whole number"), "{e}");
        assert!(Source::file("x").check(&TURNS, "t", f64::NAN).is_err());
        assert_eq!(Source::file("x").check(&TURNS, "t", 252.0), Ok(252.0));
    }

    #[test]
    fn assumed_defaults_are_recorded_and_others_are_not() {
        let s = Source::file("x").section("spring");
        let mut notes = Vec::new();
        assert_eq!(
            s.or_default(&SPRING_ARM_WIDTH_MM, "arm_width_mm", None, &mut notes),
            Ok(1.5)
        );
        assert_eq!(
            s.or_default(&SPRING_ARMS, "arms", None, &mut notes),
            Ok(4.0)
        );
        assert_eq!(notes.len(), 1);
        assert!(
            notes[0].starts_with("spring.arm_width_mm = 1.5 (assumed:"),
            "{notes:?}"
        );
        assert!(s
            .or_default(&FACE_RADIUS_MM, "face_radius_mm", None, &mut notes)
            .is_err());
    }

    #[test]
    fn paths_find_their_entry_with_wildcards() {
        assert_eq!(for_path("spring.arm_width_mm"), Some(&SPRING_ARM_WIDTH_MM));
        assert_eq!(for_path("region.bobbin.rect.2"), Some(&COORDINATE_MM));
        assert_eq!(
            for_path("materials.steel_1018.resistivity_ohm_m"),
            Some(&RESISTIVITY_OHM_M)
        );
        assert_eq!(for_path("gap.nominal_um"), Some(&GAP_UM));
        assert_eq!(for_path("spring.nothing"), None);
    }

    #[test]
    fn ranges_print_open_closed_and_whole() {
        assert_eq!(OUTER_EXTENT_MM.range_text(), "(0, 1000]");
        assert_eq!(SPRING_ARMS.range_text(), "2-64");
        assert_eq!(RESISTIVITY_OHM_M.range_text(), "[1e-8, 1e18]");
        assert_eq!(MATERIAL_POISSON.range_text(), "[0, 0.5)");
    }
}
