//! Requirement verdicts (paper Table 4 and the servo margins), with the limits read from the
//! geometry file's optional `[requirements]` section:
//!
//! ```toml
//! [requirements]
//! contact_force_min_n = 0.030        # paper Table 4 (> 30 mN)
//! operating_time_max_s = 1.0e-3      # paper Table 4 (< 1 ms)
//! dsa_gain_margin_min_db = 6.0       # assumed servo practice (also applied to the SAS loop)
//! dsa_phase_margin_min_deg = 30.0    # assumed servo practice (also applied to the SAS loop)
//! current_120hz_ratio_max = 60.0     # the paper's design (Sect. 4.2, "the drawback"): accepted there, not a stated requirement
//! stick_margin_min = 1.0             # friction limit over expected vibration
//! fatigue_safety_factor_min = 1.0    # spring stress at full stroke vs fatigue strength
//! ```
//!
//! Every key is optional (the defaults above); an unknown key is an error naming it. Each
//! verdict in the report carries the limit used and whether it came from the file or the
//! default.

use serde::{Deserialize, Serialize};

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

/// One requirement and its verdict.
#[derive(Debug, Clone, Serialize)]
pub struct Requirement {
    /// Name of the requirement, e.g. "contact force".
    pub name: String,
    /// The design's value (NaN when it could not be computed, e.g. no contact reached), in `unit`.
    pub value: f64,
    /// The limit, in `unit`.
    pub limit: f64,
    /// Unit of value and limit ("-" for a ratio).
    pub unit: String,
    /// Whether the value must be at least or at most the limit.
    pub bound: Bound,
    /// True when the value is finite and on the right side of the limit.
    pub pass: bool,
    /// Where the limit comes from.
    pub source: String,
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

    /// A non-finite value never passes.
    pub fn new(
        name: &str,
        value: f64,
        bound: Bound,
        limit: f64,
        unit: &str,
        source: &str,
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
            source: source.into(),
        }
    }
}

/// The requirement limits (the `[requirements]` section; SI units as the key says).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RequirementLimits {
    /// Minimum contact force at the contact current, N (paper Table 4: > 30 mN).
    pub contact_force_min_n: f64,
    /// Maximum operating time (voltage step to contact), s (paper Table 4: < 1 ms).
    pub operating_time_max_s: f64,
    /// Minimum gain margin of both loops, dB (assumed servo practice; the paper reports 20 dB
    /// and 19.8 dB but states no requirement).
    pub dsa_gain_margin_min_db: f64,
    /// Minimum phase margin of both loops, deg (assumed servo practice).
    pub dsa_phase_margin_min_deg: f64,
    /// Maximum 120 Hz RRO current of the SAS relative to a typical VCM servo. Default 60: the
    /// ratio of the paper's own design, which the paper names as the SAS's drawback and
    /// accepts (Sect. 4.2); it states no requirement, so this is an assumption.
    pub current_120hz_ratio_max: f64,
    /// Minimum stick margin (friction limit over expected vibration).
    pub stick_margin_min: f64,
    /// Minimum spring fatigue safety factor at full stroke.
    pub fatigue_safety_factor_min: f64,
}

impl Default for RequirementLimits {
    fn default() -> Self {
        RequirementLimits {
            contact_force_min_n: 0.030,
            operating_time_max_s: 1.0e-3,
            dsa_gain_margin_min_db: 6.0,
            dsa_phase_margin_min_deg: 30.0,
            current_120hz_ratio_max: 60.0,
            stick_margin_min: 1.0,
            fatigue_safety_factor_min: 1.0,
        }
    }
}

impl RequirementLimits {
    /// Reads the `[requirements]` section of `raw` (defaults when absent); `file` names the
    /// file in errors. Returns the limits and the keys the file set.
    pub fn from_table(
        raw: &toml::Table,
        file: &str,
    ) -> Result<(RequirementLimits, Vec<String>), super::DesignError> {
        let Some(section) = raw.get("requirements") else {
            return Ok((RequirementLimits::default(), Vec::new()));
        };
        let bad = |path: String, problem: String| super::DesignError::Parameter {
            file: file.to_string(),
            path,
            problem,
        };
        let table = section
            .as_table()
            .ok_or_else(|| bad("requirements".into(), "must be a table".into()))?;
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
        for key in table.keys() {
            let v = json[key.as_str()].as_f64().unwrap_or(f64::NAN);
            if !v.is_finite() || v < 0.0 {
                return Err(bad(
                    format!("requirements.{key}"),
                    format!("{v} must be a finite number >= 0"),
                ));
            }
        }
        Ok((limits, table.keys().cloned().collect()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_under_a_second_display_in_ms_and_other_units_as_stored() {
        let t = Requirement::new("op", 6.476e-4, Bound::AtMost, 1e-3, "s", "x");
        let (v, l, u) = t.for_display();
        assert_eq!(u, "ms");
        assert!((v - 0.6476).abs() < 1e-12 && (l - 1.0).abs() < 1e-12);
        let f = Requirement::new("force", 2.2, Bound::AtLeast, 0.03, "N", "x");
        assert_eq!(f.for_display(), (2.2, 0.03, "N"));
        let slow = Requirement::new("release", 3.0, Bound::AtMost, 5.0, "s", "x");
        assert_eq!(slow.for_display(), (3.0, 5.0, "s"));
    }

    #[test]
    fn limits_default_per_key_and_unknown_keys_are_refused() {
        let raw: toml::Table =
            "[requirements]\ncontact_force_min_n = 0.5\ncurrent_120hz_ratio_max = 80\n"
                .parse()
                .unwrap();
        let (l, set) = RequirementLimits::from_table(&raw, "g.toml").unwrap();
        assert_eq!(l.contact_force_min_n, 0.5);
        assert_eq!(l.current_120hz_ratio_max, 80.0);
        assert_eq!(l.operating_time_max_s, 1.0e-3);
        assert_eq!(set.len(), 2);
        let (d, set) = RequirementLimits::from_table(&toml::Table::new(), "g.toml").unwrap();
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
            let e = RequirementLimits::from_table(&raw, "g.toml")
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle) && e.contains("g.toml"), "{text}: {e}");
        }
    }

    #[test]
    fn verdicts_follow_the_bound_and_reject_nan() {
        assert!(Requirement::new("f", 0.04, Bound::AtLeast, 0.03, "N", "").pass);
        assert!(!Requirement::new("f", 0.02, Bound::AtLeast, 0.03, "N", "").pass);
        assert!(Requirement::new("t", 0.9e-3, Bound::AtMost, 1e-3, "s", "").pass);
        assert!(!Requirement::new("t", f64::NAN, Bound::AtMost, 1e-3, "s", "").pass);
    }
}
