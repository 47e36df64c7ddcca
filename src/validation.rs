//! Validation cases (see `validation/README.md`): each case compares a computed quantity with a
//! published or closed-form value and a stated tolerance. `stiffact validate` runs them all.

pub use crate::case::{CaseResult, ToleranceKind};

/// A named provider of validation cases (one per stage).
pub struct Provider {
    /// The stage's name as printed in the table (`mesh`, `fem`, ...).
    pub stage: &'static str,
    /// Runs the stage's cases.
    pub cases: fn() -> Vec<CaseResult>,
}

/// Every stage's validation cases, in pipeline order.
pub fn providers() -> Vec<Provider> {
    vec![
        Provider {
            stage: "mesh",
            cases: crate::mesh::validation_cases,
        },
        Provider {
            stage: "fem",
            cases: crate::fem::validation_cases,
        },
        Provider {
            stage: "mechanics",
            cases: crate::mechanics::validation_cases,
        },
        Provider {
            stage: "servo",
            cases: crate::servo::validation_cases,
        },
        Provider {
            stage: "design",
            cases: crate::design::validation::validation_cases,
        },
    ]
}

/// Paper numbers compared for the record but not gated (they depend on dimensions the paper
/// does not give, or are known not to reproduce; each is explained in `validation/`).
pub fn known_differences() -> Vec<CaseResult> {
    let mut rows = crate::servo::known_differences();
    rows.extend(crate::design::validation::known_differences());
    rows
}

/// Runs every provider (stages in parallel) and concatenates the rows in pipeline order.
pub fn run_all() -> Vec<CaseResult> {
    use rayon::prelude::*;
    let ps = providers();
    let per_stage: Vec<Vec<CaseResult>> = ps.par_iter().map(|p| (p.cases)()).collect();
    per_stage.into_iter().flatten().collect()
}

/// Plain-text table: case, source, quantity, expected, computed, tolerance, verdict, and a
/// closing line `N passed, N failed`.
pub fn format_table(rows: &[CaseResult]) -> String {
    let head = [
        "case",
        "source",
        "quantity",
        "expected",
        "computed",
        "tolerance",
        "result",
    ];
    let body: Vec<[String; 7]> = rows
        .iter()
        .map(|r| {
            [
                r.case.clone(),
                r.source.clone(),
                r.quantity.clone(),
                format!("{:.6e}", r.expected),
                format!("{:.6e}", r.computed),
                format!("{} {:.3e}", r.tolerance_kind.name(), r.tolerance),
                if r.pass {
                    "pass".to_string()
                } else {
                    "FAIL".to_string()
                },
            ]
        })
        .collect();
    let mut widths: Vec<usize> = head.iter().map(|h| h.len()).collect();
    for row in &body {
        for (w, c) in widths.iter_mut().zip(row.iter()) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: &[String]| -> String {
        cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:<w$}"))
            .collect::<Vec<_>>()
            .join("  ")
            .trim_end()
            .to_string()
    };
    let mut out = line(&head.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    out.push('\n');
    for row in &body {
        out.push_str(&line(row));
        out.push('\n');
    }
    let passed = rows.iter().filter(|r| r.pass).count();
    out.push_str(&format!(
        "validation: {} passed, {} failed\n",
        passed,
        rows.len() - passed
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_and_absolute_cases_judge_correctly() {
        assert!(CaseResult::relative("c", "s", "q", 100.0, 100.4, 0.005).pass);
        assert!(!CaseResult::relative("c", "s", "q", 100.0, 100.6, 0.005).pass);
        assert!(!CaseResult::relative("c", "s", "q", 100.0, f64::NAN, 0.5).pass);
        assert!(CaseResult::absolute("c", "s", "q", 20.0, 20.4, 0.5).pass);
        assert!(!CaseResult::absolute("c", "s", "q", 20.0, 20.6, 0.5).pass);
    }

    #[test]
    fn table_counts_passes_and_failures() {
        let rows = vec![
            CaseResult::absolute("a", "s", "q", 1.0, 1.0, 0.1),
            CaseResult::absolute("b", "s", "q", 1.0, 2.0, 0.1),
        ];
        let t = format_table(&rows);
        assert!(t.ends_with("validation: 1 passed, 1 failed\n"), "{t}");
        assert!(t.contains("FAIL"));
    }
}
