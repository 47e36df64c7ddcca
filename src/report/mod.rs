//! Plots and documents, drawn from analysis results only (never recomputing physics), and the
//! one place that writes output files: every command writes into an [`outdir::OutDir`] (checked
//! before computing, staged, renamed into place whole; a user's files are never deleted), and
//! [`write_atomic`] writes each file to a temporary name and renames it.

pub mod bh_plot;
pub mod calibration_section;
pub mod compare;
pub mod data;
pub mod design_report;
pub mod export;
pub mod field;
pub mod field_picture;
pub mod html;
pub mod mesh_picture;
pub mod outdir;
pub mod pareto_report;
pub mod plot;
pub mod png;
pub mod section;
pub mod servo_files;
pub mod study_report;
pub mod transient_section;
pub mod what_moves_section;

use std::path::{Path, PathBuf};
use thiserror::Error;

/// Typed errors of the report stage.
#[derive(Debug, Error)]
pub enum ReportError {
    /// A file or directory could not be created, written or renamed: exit code 3.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A plot could not be drawn (plotters, PNG encoding).
    #[error("cannot draw {what}: {problem}")]
    Plot {
        /// Which plot.
        what: String,
        /// The drawing library's error.
        problem: String,
    },
    /// A value could not be serialised (JSON, CSV, TOML).
    #[error("cannot serialise {what}: {problem}")]
    Serialize {
        /// What was being serialised.
        what: String,
        /// The serialiser's error.
        problem: String,
    },
}

/// Writes `bytes` to `path` whole or not at all: a sibling temporary file is written, flushed
/// and renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    // Held off by an interrupt: the handler removes the staging directories only between
    // writes, and none starts after it.
    outdir::while_writing(|| write_atomic_unguarded(path, bytes))
}

/// [`write_atomic`] without holding off the interrupt handler (for the commit of an output
/// directory, which holds it off itself).
pub(crate) fn write_atomic_unguarded(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    use std::io::Write;
    let io_err = |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(io_err)?;
        }
    }
    let file_name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{}.{}.tmp", file_name, std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io_err)
}

/// Serialises `value` as pretty JSON with a `format_version` key
/// ([`data::versioned_json`]) and writes it atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), ReportError> {
    let text = data::versioned_json(value).map_err(|e| ReportError::Serialize {
        what: path.display().to_string(),
        problem: e.to_string(),
    })?;
    write_atomic(path, text.as_bytes())
}

/// Renders a CSV table (header + rows; numbers in shortest round-trip form, [`data::num`]) as
/// text.
pub fn csv_text(headers: &[&str], rows: &[Vec<f64>]) -> String {
    let mut s = headers.join(",");
    s.push('\n');
    for r in rows {
        s.push_str(
            &r.iter()
                .map(|v| data::num(*v))
                .collect::<Vec<_>>()
                .join(","),
        );
        s.push('\n');
    }
    s
}
