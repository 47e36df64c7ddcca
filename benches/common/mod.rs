//! Shared by the benchmarks: the bundled geometries on their hand-tuned mesh.

use stiffact::geometry::Geometry;

/// `geometries/<name>` with its `[mesh]` sizes as written: without the `refine` and
/// `target_error` lines with which the bundled files adapt from a 6x coarser start mesh
/// (tables of fixed mesh scales are about those sizes).
#[allow(dead_code)]
pub fn hand_tuned_text(name: &str) -> String {
    let path = format!("{}/geometries/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("bundled geometry");
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with("refine = ") && !l.starts_with("target_error = "))
        .collect();
    assert_eq!(
        text.lines().count(),
        kept.len() + 2,
        "{path}: refine and target_error lines"
    );
    kept.join("\n") + "\n"
}

/// [`hand_tuned_text`] parsed.
#[allow(dead_code)]
pub fn hand_tuned(name: &str) -> Geometry {
    Geometry::from_str(&hand_tuned_text(name), name).expect("geometry")
}
