//! Shared by the benchmarks: the bundled geometries on their hand-tuned mesh, process CPU time.

use stiffact::geometry::Geometry;

/// `geometries/<name>` with its `[mesh]` sizes as written: without the `refine` and
/// `target_error` lines with which the bundled files adapt from a 6x coarser start mesh
/// (tables of fixed mesh scales are about those sizes), with `adapt = false` (a file without
/// `target_error` adapts to the default tolerance).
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
    (kept.join("\n") + "\n").replacen("\n[mesh]\n", "\n[mesh]\nadapt = false\n", 1)
}

/// [`hand_tuned_text`] parsed.
#[allow(dead_code)]
pub fn hand_tuned(name: &str) -> Geometry {
    Geometry::from_str(&hand_tuned_text(name), name).expect("geometry")
}

/// CPU time of the process (user + system), s; NaN where not measurable.
#[allow(dead_code)]
#[cfg(unix)]
pub fn cpu_s() -> f64 {
    // SAFETY: getrusage writes into the zeroed struct we pass.
    unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut u);
        u.ru_utime.tv_sec as f64
            + u.ru_utime.tv_usec as f64 * 1e-6
            + u.ru_stime.tv_sec as f64
            + u.ru_stime.tv_usec as f64 * 1e-6
    }
}

/// CPU time of the process, s; NaN where not measurable.
#[allow(dead_code)]
#[cfg(not(unix))]
pub fn cpu_s() -> f64 {
    f64::NAN
}
