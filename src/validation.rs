//! Validation cases (see `validation/README.md`): each case compares a computed quantity with a
//! published or closed-form value and a stated tolerance. `stiffact validate` runs them all.

use serde::Serialize;

/// One row of the validation table.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    pub case: String,
    pub source: String,
    pub quantity: String,
    pub expected: f64,
    pub computed: f64,
    /// Tolerance, in the unit stated by `tolerance_kind`.
    pub tolerance: f64,
    /// "abs" or "rel".
    pub tolerance_kind: String,
    pub pass: bool,
}

impl CaseResult {
    /// A case passing when |computed - expected| <= tol * |expected| (tol relative).
    pub fn relative(
        case: &str,
        source: &str,
        quantity: &str,
        expected: f64,
        computed: f64,
        tol: f64,
    ) -> Self {
        let pass = computed.is_finite() && (computed - expected).abs() <= tol * expected.abs();
        Self::row(case, source, quantity, expected, computed, tol, "rel", pass)
    }

    /// A case passing when |computed - expected| <= tol.
    pub fn absolute(
        case: &str,
        source: &str,
        quantity: &str,
        expected: f64,
        computed: f64,
        tol: f64,
    ) -> Self {
        let pass = computed.is_finite() && (computed - expected).abs() <= tol;
        Self::row(case, source, quantity, expected, computed, tol, "abs", pass)
    }

    #[allow(clippy::too_many_arguments)]
    fn row(
        case: &str,
        source: &str,
        quantity: &str,
        expected: f64,
        computed: f64,
        tol: f64,
        kind: &str,
        pass: bool,
    ) -> Self {
        CaseResult {
            case: case.into(),
            source: source.into(),
            quantity: quantity.into(),
            expected,
            computed,
            tolerance: tol,
            tolerance_kind: kind.into(),
            pass,
        }
    }
}
