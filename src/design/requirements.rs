//! Requirement verdicts (paper Table 4 and the servo margins).

use serde::Serialize;

/// Whether the value must be at least or at most the limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bound {
    AtLeast,
    AtMost,
}

/// One requirement and its verdict.
#[derive(Debug, Clone, Serialize)]
pub struct Requirement {
    pub name: String,
    pub value: f64,
    pub limit: f64,
    pub unit: String,
    pub bound: Bound,
    pub pass: bool,
    /// Where the limit comes from.
    pub source: String,
}

impl Requirement {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts_follow_the_bound_and_reject_nan() {
        assert!(Requirement::new("f", 0.04, Bound::AtLeast, 0.03, "N", "").pass);
        assert!(!Requirement::new("f", 0.02, Bound::AtLeast, 0.03, "N", "").pass);
        assert!(Requirement::new("t", 0.9e-3, Bound::AtMost, 1e-3, "s", "").pass);
        assert!(!Requirement::new("t", f64::NAN, Bound::AtMost, 1e-3, "s", "").pass);
    }
}
