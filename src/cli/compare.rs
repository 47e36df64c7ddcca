//! `stiffact compare A.json B.json [--rtol R] [--atol A] [--json]`: what changed between two design reports
//! (`report.json` of `stiffact design`), and by how much.

use clap::Args;
use std::path::PathBuf;

/// Arguments of `stiffact compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The baseline report.json.
    pub a: PathBuf,
    /// The report.json to compare with it.
    pub b: PathBuf,
    /// Print the comparison as JSON.
    #[arg(long)]
    pub json: bool,
    /// Relative threshold: numbers with |B - A| <= atol + rtol x scale are equal (the scale is
    /// max(|A|, |B|), for an array element its array's largest |value|); the default hides
    /// round-off.
    #[arg(long, default_value_t = crate::report::compare::DEFAULT_RTOL)]
    pub rtol: f64,
    /// Absolute threshold, in each value's own unit (default 0).
    #[arg(long, default_value_t = crate::report::compare::DEFAULT_ATOL)]
    pub atol: f64,
}

fn read(path: &std::path::Path) -> crate::error::Result<serde_json::Value> {
    let arg = |problem: String| crate::Error::Argument {
        arg: path.display().to_string(),
        problem,
    };
    let len = std::fs::metadata(path)
        .map_err(|e| arg(format!("cannot read: {e}")))?
        .len();
    crate::limits::Source::FLAGS
        .check(&crate::limits::files::REPORT_BYTES, "size", len as f64)
        .map_err(|e| arg(e.problem))?;
    let bytes = std::fs::read(path).map_err(|e| arg(format!("cannot read: {e}")))?;
    parse_report(&bytes).map_err(arg)
}

/// A design report (`report.json` of `stiffact design`) from its bytes: JSON (serde_json bounds
/// the nesting to 128 levels) whose top level has a number `f1_hz`; the problem otherwise.
/// The caller bounds the size ([`crate::limits::files::REPORT_BYTES`]).
pub fn parse_report(bytes: &[u8]) -> Result<serde_json::Value, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("is not UTF-8 text: {e}"))?;
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| format!("is not JSON: {e}"))?;
    if !v.get("f1_hz").is_some_and(|x| x.is_number()) {
        return Err(
            "is not a design report (report.json of `stiffact design`): no number f1_hz".into(),
        );
    }
    Ok(v)
}

/// Runs `stiffact compare`: reads both report.json files and prints what changed
/// ([`crate::report::compare`]) as text or JSON. Errors: a file that cannot be read, is not JSON or
/// is not a design report (no number `f1_hz`): [`crate::Error::Argument`] (exit code 2).
pub fn run(args: CompareArgs) -> crate::error::Result<()> {
    for (flag, v) in [("--rtol", args.rtol), ("--atol", args.atol)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(crate::Error::Argument {
                arg: flag.into(),
                problem: format!("{v} must be a finite number >= 0"),
            });
        }
    }
    let (a, b) = (read(&args.a)?, read(&args.b)?);
    let tol = crate::report::compare::Tolerance {
        rtol: args.rtol,
        atol: args.atol,
    };
    let c = crate::report::compare::compare_with(&a, &b, tol);
    if args.json {
        let text = crate::report::data::versioned_json(&c)?;
        println!("{text}");
    } else {
        print!(
            "{}",
            crate::report::compare::comparison_text(
                &c,
                &args.a.display().to_string(),
                &args.b.display().to_string()
            )
        );
    }
    Ok(())
}
