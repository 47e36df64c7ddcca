//! Requirement verdicts, with the limits read from the geometry file's optional
//! `[requirements]` section:
//!
//! ```toml
//! [requirements]
//! contact_force_min_n = 0.030        # paper Table 4 (> 30 mN)
//! operating_time_max_s = 1.0e-3      # paper Table 4 (< 1 ms)
//! total_height_max_mm = 4.0          # paper Table 4 (total height 4 mm)
//! diameter_max_mm = 15.0             # paper Table 4 (diameter 15 mm)
//! stick_margin_min = 1.0             # physical: the friction contact must hold the vibration
//! fatigue_safety_factor_min = 1.0    # physical: spring stress at full stroke vs fatigue strength
//! dsa_gain_margin_min_db = 6.0       # convention of servo practice (also applied to the SAS loop)
//! dsa_phase_margin_min_deg = 30.0    # convention of servo practice (also applied to the SAS loop)
//! current_120hz_ratio_max = 60.0     # no default: judged only when the file sets it
//! coil_fill_factor_max = 0.5         # no default: judged only when the file sets it
//! ```
//!
//! Where each default comes from is part of the verdict ([`Basis`]):
//! - **paper**: the design specifications of the paper's Table 4 (contact force > 30 mN,
//!   operating time < 1 ms, the 4 mm x 15 mm envelope);
//! - **physical**: what the device needs to work at all (the contact sticks under the expected
//!   vibration; the spring survives its stroke);
//! - **convention**: common servo practice (gain margin >= 6 dB, phase margin >= 30 deg), not a
//!   number of the paper, which reports 20 dB / 78 deg and 19.8 dB / 70 deg and sets no limit;
//! - **file**: a limit the file's `[requirements]` section sets.
//!
//! The 120 Hz current ratio is a result the paper reports as the SAS's drawback ("60 times
//! greater"), not a specification: it is reported beside the paper's 60x always
//! ([`PAPER_CURRENT_120HZ_RATIO`]) and judged only when the file sets
//! `current_120hz_ratio_max`.
//!
//! The coil fill factor (the copper of the turns, bare wire, over the window's area:
//! [`super::size`]) depends on how the coil is wound (orthocyclic or random, the enamel's
//! grade), which the paper does not give: it has no default and is judged only when the file
//! sets `coil_fill_factor_max`. Without it no requirement bounds the winding window (the
//! optimiser's own check, N d^2 <= window area, is the square packing of bare wire).
//!
//! Every key is optional; an unknown key is an error naming it. Each verdict names the file
//! values that move it most ([`depends_on`], from the model's structure).

use serde::{Deserialize, Serialize};

/// The 120 Hz RRO current ratio of the paper's own SAS design (Sect. 4.2, "60 times greater"),
/// reported beside the computed ratio.
pub const PAPER_CURRENT_120HZ_RATIO: f64 = 60.0;

/// Whether the value must be at least or at most the limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bound {
    /// The value passes when it is >= the limit.
    AtLeast,
    /// The value passes when it is <= the limit.
    AtMost,
}

impl Bound {
    /// `>=` or `<=`.
    pub fn symbol(self) -> &'static str {
        match self {
            Bound::AtLeast => ">=",
            Bound::AtMost => "<=",
        }
    }
}

/// Where a limit comes from (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Basis {
    /// The paper's Table 4.
    Paper,
    /// A physical necessity of the device.
    Physical,
    /// A convention of servo practice, not from the paper.
    Convention,
    /// The file's `[requirements]` section.
    File,
}

/// One requirement and its verdict.
#[derive(Debug, Clone, Serialize)]
pub struct Requirement {
    /// Name of the requirement, e.g. "contact force".
    pub name: String,
    /// The design's value (NaN, JSON null, when it could not be computed, e.g. no contact
    /// reached), in `unit`.
    pub value: f64,
    /// The limit, in `unit`.
    pub limit: f64,
    /// Unit of value and limit ("-" for a ratio).
    pub unit: String,
    /// Whether the value must be at least or at most the limit.
    pub bound: Bound,
    /// True when the value is finite and on the right side of the limit.
    pub pass: bool,
    /// Where the limit comes from, in words.
    pub source: String,
    /// Where the limit comes from: `paper`, `physical`, `convention` or `file`.
    pub basis: Basis,
    /// The file values that move this value most, most influential first ([`depends_on`]).
    pub depends_on: Vec<String>,
}

impl Requirement {
    /// Value, limit and unit for people (report tables, the CLI summary): times under a
    /// second in ms (0.6476 ms, not 6.476e-4 s); everything else as stored. Data files keep
    /// the stored SI values.
    pub fn for_display(&self) -> (f64, f64, &str) {
        if self.unit == "s" && self.limit.abs() < 1.0 {
            (self.value * 1e3, self.limit * 1e3, "ms")
        } else {
            (self.value, self.limit, self.unit.as_str())
        }
    }

    /// [`Requirement::new`] with the source as [`verdicts`] builds it (basis, words).
    fn with_source(
        name: &str,
        value: f64,
        bound: Bound,
        limit: f64,
        unit: &str,
        source: (Basis, String),
    ) -> Requirement {
        Requirement::new(name, value, bound, limit, unit, (source.0, &source.1))
    }

    /// A non-finite value never passes; `depends_on` is filled from [`depends_on`] by name.
    pub fn new(
        name: &str,
        value: f64,
        bound: Bound,
        limit: f64,
        unit: &str,
        source: (Basis, &str),
    ) -> Requirement {
        let pass = value.is_finite()
            && match bound {
                Bound::AtLeast => value >= limit,
                Bound::AtMost => value <= limit,
            };
        Requirement {
            name: name.into(),
            value,
            limit,
            unit: unit.into(),
            bound,
            pass,
            source: source.1.into(),
            basis: source.0,
            depends_on: depends_on(name).iter().map(|s| s.to_string()).collect(),
        }
    }
}

/// The file values that move a requirement's value most, most influential first, from the
/// model's structure (the chain geometry -> magnetics -> contact force -> contact stiffness ->
/// f1 -> servo; the report's "depends on" table). Paths are `--vary`/`--fit` paths where the
/// key is the same in every file; `[[region]] KEY` names a key of the regions.
pub fn depends_on(requirement: &str) -> &'static [&'static str] {
    const FORCE: &[&str] = &[
        "gap.nominal_um",
        "drive.contact_current_a",
        "[[region]] coil.turns",
        "contact.clearance_um",
        "contact.eq10_reading",
        "[[region]] material (steel B-H curve)",
        "spring.thickness_mm",
        "spring.arm_width_mm",
    ];
    const TIME: &[&str] = &[
        "drive.supply_voltage_v",
        "[[region]] coil.resistance_ohm",
        "drive.operating_current_a (series resistance)",
        "gap.nominal_um",
        "contact.clearance_um",
        "[[region]] coil.turns",
        "[materials] conductivity (eddy currents)",
        "spring.thickness_mm",
        "moving.extra_mass_g",
    ];
    const STICK: &[&str] = &[
        "contact.friction_coefficient",
        "contact.airflow_amplitude_nm",
        "gap.nominal_um",
        "drive.contact_current_a",
        "spring.arm_width_mm",
        "contact.face_radius_mm",
    ];
    const FATIGUE: &[&str] = &[
        "spring.thickness_mm",
        "gap.nominal_um (stroke)",
        "spring.ring_radius_mm",
        "spring.hub_radius_mm",
        "spring.material",
    ];
    const F1: &[&str] = &[
        "spring.arm_width_mm",
        "spring.thickness_mm",
        "contact.face_radius_mm",
        "moving.tip_height_mm",
        "carriage.inertia_kg_m2",
        "contact.radius_from_pivot_mm",
        "carriage.own_damping_ratio",
    ];
    const HEIGHT: &[&str] = &["[[region]] z coordinates", "gap.nominal_um"];
    const DIAMETER: &[&str] = &["[[region]] r coordinates"];
    const FILL: &[&str] = &[
        "[[region]] coil.turns",
        "[[region]] coil.wire_diameter_mm",
        "[[region]] the coil's r and z coordinates (its window)",
    ];
    const DSA: &[&str] = &[];
    match requirement {
        "contact force" => FORCE,
        n if n.starts_with("operating time") => TIME,
        "stick margin" => STICK,
        "spring fatigue safety factor" => FATIGUE,
        "total height" => HEIGHT,
        "outer diameter" => DIAMETER,
        "coil fill factor" => FILL,
        "SAS gain margin" | "SAS phase margin" | "120 Hz current ratio" => F1,
        // the paper's benchmark loop at f1 = 90 Hz: no value of this design moves it
        _ => DSA,
    }
}

/// The requirement limits (the `[requirements]` section; units as the key says).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RequirementLimits {
    /// Minimum contact force at the contact current, N (paper Table 4: > 30 mN).
    pub contact_force_min_n: f64,
    /// Maximum operating time (voltage step to contact), s (paper Table 4: < 1 ms).
    pub operating_time_max_s: f64,
    /// Maximum total height of the device (all regions, at the rest gap), mm (paper Table 4:
    /// 4 mm).
    pub total_height_max_mm: f64,
    /// Maximum outer diameter of the device (twice the largest radius of a region), mm
    /// (paper Table 4: 15 mm).
    pub diameter_max_mm: f64,
    /// Minimum gain margin of both loops, dB (convention of servo practice; the paper reports
    /// 20 dB and 19.8 dB but states no requirement).
    pub dsa_gain_margin_min_db: f64,
    /// Minimum phase margin of both loops, deg (convention of servo practice).
    pub dsa_phase_margin_min_deg: f64,
    /// Maximum 120 Hz RRO current of the SAS relative to a typical VCM servo; no default (the
    /// paper reports 60x as a drawback, not as a requirement): judged only when set.
    pub current_120hz_ratio_max: Option<f64>,
    /// Minimum stick margin (friction limit over expected vibration; physical).
    pub stick_margin_min: f64,
    /// Minimum spring fatigue safety factor at full stroke (physical).
    pub fatigue_safety_factor_min: f64,
    /// Maximum copper fill factor of the coil (bare wire over window area); no default (the
    /// winding method is not given): judged only when set.
    pub coil_fill_factor_max: Option<f64>,
}

impl Default for RequirementLimits {
    fn default() -> Self {
        RequirementLimits {
            contact_force_min_n: 0.030,
            operating_time_max_s: 1.0e-3,
            total_height_max_mm: 4.0,
            diameter_max_mm: 15.0,
            dsa_gain_margin_min_db: 6.0,
            dsa_phase_margin_min_deg: 30.0,
            current_120hz_ratio_max: None,
            stick_margin_min: 1.0,
            fatigue_safety_factor_min: 1.0,
            coil_fill_factor_max: None,
        }
    }
}

impl RequirementLimits {
    /// Validates a `[requirements]` section (defaults when `None`): each value within the range
    /// of its quantity's `--require` bound (the plausibility table's entry of
    /// `requirements.KEY`, [`crate::limits::flags`] `REQUIRED_*`, every one finite and >= 0); `file` names the
    /// file in errors. Returns the limits and the keys the file set.
    pub fn from_section(
        section: Option<&toml::Table>,
        file: &str,
    ) -> Result<(RequirementLimits, Vec<String>), super::DesignError> {
        let Some(table) = section else {
            return Ok((RequirementLimits::default(), Vec::new()));
        };
        let bad = |path: String, problem: String| super::DesignError::Parameter {
            file: file.to_string(),
            path,
            problem,
        };
        // integers are accepted where a number is meant (`contact_force_min_n = 1`)
        let mut t = table.clone();
        for (_, v) in t.iter_mut() {
            if let Some(i) = v.as_integer() {
                *v = toml::Value::Float(i as f64);
            }
        }
        let limits: RequirementLimits = toml::Value::Table(t)
            .try_into()
            .map_err(|e: toml::de::Error| bad("requirements".into(), e.message().to_string()))?;
        let json = serde_json::to_value(&limits).unwrap_or_default();
        let src = crate::limits::Source::file(file);
        for key in table.keys() {
            let v = json[key.as_str()].as_f64().unwrap_or(f64::NAN);
            // the range of the quantity's `--require` bound (limits::flags REQUIRED_*; every
            // key has one, each range finite and >= 0: every_key_has_the_range_of_its_require_bound)
            let path = format!("requirements.{key}");
            let limit = crate::limits::for_path(&path).ok_or_else(|| {
                bad(
                    path.clone(),
                    "has no entry in the plausibility table".into(),
                )
            })?;
            src.check(limit, &path, v)
                .map_err(|r| bad(path.clone(), r.problem))?;
        }
        Ok((limits, table.keys().cloned().collect()))
    }
}

/// The values the verdicts judge, gathered from one evaluation
/// (`design::evaluate::requirement_values`).
#[derive(Debug, Clone)]
pub struct Values {
    /// Contact force at the contact current, N.
    pub contact_force_n: f64,
    /// Name of the operating-time requirement (which model gave the time).
    pub operating_time_name: &'static str,
    /// The operating time judged, s (None: no contact).
    pub operating_time_s: Option<f64>,
    /// The static-map operating time, named beside a transient's, s.
    pub static_operating_time_s: Option<f64>,
    /// Total height of the device at the rest gap, m.
    pub total_height_m: f64,
    /// Outer diameter of the device, m.
    pub diameter_m: f64,
    /// Stick margin.
    pub stick_margin: f64,
    /// Spring fatigue safety factor at full stroke.
    pub fatigue_safety_factor: f64,
    /// DSA gain and phase margin, dB and deg (None: no crossover).
    pub dsa_margins: (Option<f64>, Option<f64>),
    /// SAS gain and phase margin (None: no crossover or an unstable loop).
    pub sas_margins: (Option<f64>, Option<f64>),
    /// 120 Hz current ratio, SAS over a typical VCM servo.
    pub current_120hz_ratio: f64,
    /// Copper fill factor of the fullest coil (None: no coil gives a wire diameter).
    pub coil_fill_factor: Option<f64>,
}

/// Total height (z extent of every region) and outer diameter (twice the largest r) of the
/// device at gap `gap_m`, m.
pub fn envelope(geom: &crate::geometry::Geometry, gap_m: f64) -> (f64, f64) {
    let (mut z0, mut z1, mut r1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for p in geom.regions.iter().flat_map(|r| r.shape.polygon_at(gap_m)) {
        z0 = z0.min(p[1]);
        z1 = z1.max(p[1]);
        r1 = r1.max(p[0]);
    }
    if z1 >= z0 {
        (z1 - z0, 2.0 * r1)
    } else {
        (f64::NAN, f64::NAN)
    }
}

/// The verdicts of `v` against `limits`; `set` names the keys the file's `[requirements]`
/// section set (their basis is `file`).
pub fn verdicts(v: &Values, limits: &RequirementLimits, set: &[String]) -> Vec<Requirement> {
    let mut out = table_4_verdicts(v, limits, set);
    out.extend(physical_verdicts(v, limits, set));
    let servo = [
        ("DSA gain margin", v.dsa_margins.0, "dsa_gain_margin_min_db"),
        (
            "DSA phase margin",
            v.dsa_margins.1,
            "dsa_phase_margin_min_deg",
        ),
        ("SAS gain margin", v.sas_margins.0, "dsa_gain_margin_min_db"),
        (
            "SAS phase margin",
            v.sas_margins.1,
            "dsa_phase_margin_min_deg",
        ),
    ];
    for (name, value, key) in servo {
        let (limit, unit) = if key.ends_with("_db") {
            (limits.dsa_gain_margin_min_db, "dB")
        } else {
            (limits.dsa_phase_margin_min_deg, "deg")
        };
        out.push(Requirement::with_source(
            name,
            value.unwrap_or(f64::NAN),
            Bound::AtLeast,
            limit,
            unit,
            source(
                set,
                key,
                Basis::Convention,
                "convention of servo practice (GM >= 6 dB, PM >= 30 deg), not from the paper",
            ),
        ));
    }
    if let Some(max) = limits.current_120hz_ratio_max {
        out.push(Requirement::with_source(
            "120 Hz current ratio",
            v.current_120hz_ratio,
            Bound::AtMost,
            max,
            "-",
            (
                Basis::File,
                format!(
                    "file [requirements] current_120hz_ratio_max (the paper reports {}x as a \
                     drawback, not as a requirement)",
                    PAPER_CURRENT_120HZ_RATIO
                ),
            ),
        ));
    }
    if let Some(max) = limits.coil_fill_factor_max {
        out.push(Requirement::with_source(
            "coil fill factor",
            v.coil_fill_factor.unwrap_or(f64::NAN),
            Bound::AtMost,
            max,
            "-",
            (
                Basis::File,
                "file [requirements] coil_fill_factor_max (copper of the turns, bare wire, over \
                 the window's area)"
                    .into(),
            ),
        ));
    }
    out
}

/// Where a limit comes from: the file when its `[requirements]` section set `key`, else
/// `basis` with the words `default`.
fn source(set: &[String], key: &str, basis: Basis, default: &str) -> (Basis, String) {
    if set.iter().any(|k| k == key) {
        (Basis::File, format!("file [requirements] {key}"))
    } else {
        (basis, default.to_string())
    }
}

/// The verdicts on the paper's Table 4: contact force, operating time, height, diameter.
fn table_4_verdicts(v: &Values, limits: &RequirementLimits, set: &[String]) -> Vec<Requirement> {
    let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
    let time_source = {
        let (b, t) = source(
            set,
            "operating_time_max_s",
            Basis::Paper,
            "paper Table 4 (operating time < 1 ms)",
        );
        let beside = v
            .static_operating_time_s
            .map_or(String::new(), |t| format!("; static map {:.4} ms", t * 1e3));
        (b, format!("{t}{beside}"))
    };
    vec![
        Requirement::with_source(
            "contact force",
            v.contact_force_n,
            Bound::AtLeast,
            limits.contact_force_min_n,
            "N",
            source(
                set,
                "contact_force_min_n",
                Basis::Paper,
                "paper Table 4 (required contact force > 30 mN)",
            ),
        ),
        Requirement::with_source(
            v.operating_time_name,
            nan(v.operating_time_s),
            Bound::AtMost,
            limits.operating_time_max_s,
            "s",
            time_source,
        ),
        Requirement::with_source(
            "total height",
            v.total_height_m * 1e3,
            Bound::AtMost,
            limits.total_height_max_mm,
            "mm",
            source(
                set,
                "total_height_max_mm",
                Basis::Paper,
                "paper Table 4 (total height 4 mm)",
            ),
        ),
        Requirement::with_source(
            "outer diameter",
            v.diameter_m * 1e3,
            Bound::AtMost,
            limits.diameter_max_mm,
            "mm",
            source(
                set,
                "diameter_max_mm",
                Basis::Paper,
                "paper Table 4 (diameter 15 mm)",
            ),
        ),
    ]
}

/// The physical verdicts: the contact holds against vibration, the spring against fatigue.
fn physical_verdicts(v: &Values, limits: &RequirementLimits, set: &[String]) -> Vec<Requirement> {
    vec![
        Requirement::with_source(
            "stick margin",
            v.stick_margin,
            Bound::AtLeast,
            limits.stick_margin_min,
            "-",
            source(
                set,
                "stick_margin_min",
                Basis::Physical,
                "physical: the friction contact holds the expected vibration",
            ),
        ),
        Requirement::with_source(
            "spring fatigue safety factor",
            v.fatigue_safety_factor,
            Bound::AtLeast,
            limits.fatigue_safety_factor_min,
            "-",
            source(
                set,
                "fatigue_safety_factor_min",
                Basis::Physical,
                "physical: spring stress at full stroke below the fatigue strength",
            ),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values() -> Values {
        Values {
            contact_force_n: 2.2,
            operating_time_name: "operating time",
            operating_time_s: Some(0.6e-3),
            static_operating_time_s: None,
            total_height_m: 3.96e-3,
            diameter_m: 15e-3,
            stick_margin: 2.0,
            fatigue_safety_factor: 2.9,
            dsa_margins: (Some(19.9), Some(78.5)),
            sas_margins: (Some(19.8), Some(70.3)),
            current_120hz_ratio: 184.5,
            coil_fill_factor: Some(0.13),
        }
    }

    #[test]
    fn times_under_a_second_display_in_ms_and_other_units_as_stored() {
        let t = Requirement::new(
            "op",
            6.476e-4,
            Bound::AtMost,
            1e-3,
            "s",
            (Basis::Paper, "x"),
        );
        let (v, l, u) = t.for_display();
        assert_eq!(u, "ms");
        assert!((v - 0.6476).abs() < 1e-12 && (l - 1.0).abs() < 1e-12);
        let f = Requirement::new("force", 2.2, Bound::AtLeast, 0.03, "N", (Basis::Paper, "x"));
        assert_eq!(f.for_display(), (2.2, 0.03, "N"));
        let slow = Requirement::new("release", 3.0, Bound::AtMost, 5.0, "s", (Basis::Paper, "x"));
        assert_eq!(slow.for_display(), (3.0, 5.0, "s"));
    }

    #[test]
    fn defaults_are_the_papers_table_4_physics_and_labelled_servo_convention() {
        let r = verdicts(&values(), &RequirementLimits::default(), &[]);
        let by = |n: &str| r.iter().find(|q| q.name == n).unwrap();
        for (name, limit, basis) in [
            ("contact force", 0.030, Basis::Paper),
            ("operating time", 1e-3, Basis::Paper),
            ("total height", 4.0, Basis::Paper),
            ("outer diameter", 15.0, Basis::Paper),
            ("stick margin", 1.0, Basis::Physical),
            ("spring fatigue safety factor", 1.0, Basis::Physical),
            ("DSA gain margin", 6.0, Basis::Convention),
            ("SAS phase margin", 30.0, Basis::Convention),
        ] {
            assert_eq!(by(name).limit, limit, "{name}");
            assert_eq!(by(name).basis, basis, "{name}");
        }
        assert!(by("SAS gain margin").source.contains("not from the paper"));
        // 184.5x is reported but, with no limit in the file, not judged
        assert!(r.iter().all(|q| q.name != "120 Hz current ratio"));
        assert!(r.iter().all(|q| q.pass), "{r:?}");
        // the envelope of the paper's prototype: 15 mm diameter is on the limit and passes
        assert!(by("outer diameter").pass);
        assert!(!by("contact force").depends_on.is_empty());
        assert_eq!(by("contact force").depends_on[0], "gap.nominal_um");
    }

    /// The `[requirements]` section of a parsed document, validated.
    fn from_text(
        raw: &toml::Table,
    ) -> Result<(RequirementLimits, Vec<String>), crate::design::DesignError> {
        let section = raw.get("requirements").and_then(|v| v.as_table());
        RequirementLimits::from_section(section, "g.toml")
    }

    /// The verdict `name` of `v` under the `[requirements]` of `text`.
    fn verdict_of(text: &str, v: &Values, name: &str) -> Requirement {
        let raw: toml::Table = text.parse().unwrap();
        let (l, set) = from_text(&raw).unwrap();
        verdicts(v, &l, &set)
            .into_iter()
            .find(|q| q.name == name)
            .unwrap_or_else(|| panic!("no verdict {name}"))
    }

    #[test]
    fn the_120_hz_ratio_is_judged_only_against_a_limit_the_file_sets() {
        let text = "[requirements]\ncurrent_120hz_ratio_max = 100\n";
        let q = verdict_of(text, &values(), "120 Hz current ratio");
        assert!(!q.pass && q.basis == Basis::File && q.limit == 100.0);
        assert!(q.source.contains("60x"), "{}", q.source);
    }

    #[test]
    fn the_coil_fill_factor_is_judged_only_against_a_limit_the_file_sets() {
        assert!(verdicts(&values(), &RequirementLimits::default(), &[])
            .iter()
            .all(|q| q.name != "coil fill factor"));
        let text = "[requirements]\ncoil_fill_factor_max = 0.1\n";
        let q = verdict_of(text, &values(), "coil fill factor");
        // 0.13 > 0.1: fails; the limit is the file's
        assert!(!q.pass && q.basis == Basis::File && q.limit == 0.1, "{q:?}");
        assert_eq!(q.depends_on[0], "[[region]] coil.turns");
        let mut v = values();
        v.coil_fill_factor = None;
        let q = verdict_of(text, &v, "coil fill factor");
        assert!(!q.pass && q.value.is_nan(), "{q:?}");
        // above the densest packing of round wire, or at 0: refused, naming the file and key
        for text in [
            "[requirements]\ncoil_fill_factor_max = 0.95\n",
            "[requirements]\ncoil_fill_factor_max = 0\n",
        ] {
            let raw: toml::Table = text.parse().unwrap();
            let e = from_text(&raw).unwrap_err().to_string();
            assert!(
                e.contains("requirements.coil_fill_factor_max") && e.contains("g.toml"),
                "{text}: {e}"
            );
        }
    }

    #[test]
    fn limits_default_per_key_and_unknown_keys_are_refused() {
        let raw: toml::Table =
            "[requirements]\ncontact_force_min_n = 0.5\ncurrent_120hz_ratio_max = 80\n"
                .parse()
                .unwrap();
        let (l, set) = from_text(&raw).unwrap();
        assert_eq!(l.contact_force_min_n, 0.5);
        assert_eq!(l.current_120hz_ratio_max, Some(80.0));
        assert_eq!(l.operating_time_max_s, 1.0e-3);
        assert_eq!(set.len(), 2);
        let r = verdicts(&values(), &l, &set);
        let f = r.iter().find(|q| q.name == "contact force").unwrap();
        assert_eq!(f.basis, Basis::File);
        let (d, set) = RequirementLimits::from_section(None, "g.toml").unwrap();
        assert_eq!(d, RequirementLimits::default());
        assert!(set.is_empty());
        for (text, needle) in [
            (
                "[requirements]\ncontact_force_mn = 1.0\n",
                "contact_force_mn",
            ),
            (
                "[requirements]\noperating_time_max_s = -1.0\n",
                "operating_time_max_s",
            ),
            (
                "[requirements]\noperating_time_max_s = \"1 ms\"\n",
                "requirements",
            ),
        ] {
            let raw: toml::Table = text.parse().unwrap();
            let e = from_text(&raw).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("g.toml"), "{text}: {e}");
        }
    }

    #[test]
    fn every_key_has_the_range_of_its_require_bound() {
        let keys = serde_json::to_value(RequirementLimits::default()).unwrap();
        for key in keys.as_object().unwrap().keys() {
            let path = format!("requirements.{key}");
            let limit = crate::limits::for_path(&path).unwrap_or_else(|| panic!("{path}"));
            assert!(
                limit.min >= 0.0,
                "{path}: a requirement below 0 is accepted"
            );
            assert!(
                limit
                    .keys
                    .iter()
                    .any(|k| k.starts_with("optimize --require")),
                "{path}"
            );
        }
        for (text, needles) in [
            (
                "[requirements]\ncontact_force_min_n = 1e300\n",
                &["requirements.contact_force_min_n", "1e300 N", "[0, 1000] N"][..],
            ),
            (
                "[requirements]\noperating_time_max_s = 5\n",
                &["requirements.operating_time_max_s", "(0, 1] s"][..],
            ),
            (
                "[requirements]\ndsa_gain_margin_min_db = -3\n",
                &[
                    "requirements.dsa_gain_margin_min_db",
                    "-3 dB",
                    "[0, 100] dB",
                ][..],
            ),
            (
                "[requirements]\ndiameter_max_mm = 1e9\n",
                &["requirements.diameter_max_mm", "(0, 2000] mm"][..],
            ),
        ] {
            let raw: toml::Table = text.parse().unwrap();
            let e = from_text(&raw).unwrap_err().to_string();
            for n in needles.iter().chain(&["g.toml"]) {
                assert!(e.contains(n), "{text}: {n}: {e}");
            }
        }
    }

    #[test]
    fn verdicts_follow_the_bound_and_reject_nan() {
        let p = (Basis::Paper, "");
        assert!(Requirement::new("f", 0.04, Bound::AtLeast, 0.03, "N", p).pass);
        assert!(!Requirement::new("f", 0.02, Bound::AtLeast, 0.03, "N", p).pass);
        assert!(Requirement::new("t", 0.9e-3, Bound::AtMost, 1e-3, "s", p).pass);
        assert!(!Requirement::new("t", f64::NAN, Bound::AtMost, 1e-3, "s", p).pass);
        let mut v = values();
        v.sas_margins = (None, None);
        let r = verdicts(&v, &RequirementLimits::default(), &[]);
        assert!(!r.iter().find(|q| q.name == "SAS gain margin").unwrap().pass);
    }
}
