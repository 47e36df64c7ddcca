//! Integration tests: the design loop and the validation suite.

#[test]
fn every_validation_case_passes() {
    let rows = stiffact::validation::run_all();
    let failed: Vec<_> = rows.iter().filter(|r| !r.pass).collect();
    assert!(
        failed.is_empty(),
        "{}",
        stiffact::validation::format_table(&rows)
    );
}
