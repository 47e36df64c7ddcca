//! The one output-directory type of every command that writes files: a user's files are never
//! deleted, and a command's output appears whole or not at all.
//!
//! [`OutDir::open`] is called before any computation. It checks the target and creates a
//! staging directory that the command writes into ([`OutDir::path`]); [`OutDir::commit`] moves
//! the staged files into place; dropping an uncommitted `OutDir` (an error) or a SIGINT, SIGTERM
//! or SIGHUP removes the staging directory.
//!
//! | `--out` is | without `--force` | with `--force` |
//! |---|---|---|
//! | absent | staged in the sibling `.NAME.partial-PID`, renamed into place | same |
//! | a file (not a directory) | refused, exit 2 | refused, exit 2 |
//! | an empty directory, or one holding only files listed in its [`MANIFEST`] | staged in the sibling, the directories swapped by two renames, the old manifest's files deleted | same |
//! | a directory holding other files (the user's) | refused, exit 2, naming the directory and a few of the files | staged inside as `.stiffact-partial-PID`; each staged file renamed into place; only files listed in the manifest are ever replaced or deleted; a staged file whose name is taken by a user's file, directory or symbolic link refuses the commit (exit 2, nothing moved) |
//!
//! The current directory (`--out .`) and its ancestors are never renamed: they are written as in
//! the last row. The manifest (`.stiffact-manifest`) lists the files the last run wrote with
//! their SHA-256, in the format of `sha256sum` (`sha256sum -c .stiffact-manifest` checks them):
//! a listed file is stiffact's only while it is a regular file (not a symbolic link, under no
//! linked folder) with the listed hash, so a file the user edited, or a line the user added, is a
//! user's file. An input of the run (the geometry file, `--map`, `--measured`, a shard folder of
//! `merge`) that lies inside `--out` and is listed there is refused (exit 2, naming it): writing
//! the output would replace or delete it.
//!
//! Staging directories carry a marker file. A staging directory is created under a temporary
//! name (`...partial-PID.init`), the marker written into it, and then renamed, all while the
//! interrupt handler is held off: a staging directory without the marker is never one of
//! stiffact's. On `open`, staging directories of processes that no longer run are removed if they
//! carry the marker (or are empty temporaries) and named in a warning if they do not; a folder
//! with this run's own staging name but without the marker is refused (exit 2), never removed.
//! Every file written into a staging directory goes through [`while_writing`]: the interrupt
//! handler waits for the files being written, removes the staging directories and ends the
//! process before any later write can recreate them.
//!
//! This file checks the target and creates the staging directory; `files.rs` reads the
//! manifest and tells stiffact's files from a user's, `leftovers.rs` cleans up after processes
//! that ended, `commit.rs` moves the staged files into place, `interrupt.rs` is the signal
//! handler.

mod commit;
mod files;
mod interrupt;
mod leftovers;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use super::ReportError;
use files::{foreign_entries, own_files};
use interrupt::state_write;
pub use interrupt::{install_handler, while_writing, EXIT_INTERRUPTED};
use leftovers::{clean_leftovers, remove_if_only_marker};

/// Name of the manifest left in every output directory.
pub const MANIFEST: &str = ".stiffact-manifest";
/// Marker file inside a staging directory (proves stiffact created it).
const MARK: &str = ".stiffact-staging";
/// Prefix of a staging directory made inside an existing output directory.
const INNER_PREFIX: &str = ".stiffact-partial-";
/// Suffix of a staging directory while it is created (before its marker is in place).
const INIT_SUFFIX: &str = ".init";
/// Files named in the refusal message.
const NAMED_FILES: usize = 3;

/// Why an output directory was refused or could not be written. The crate error maps it once
/// (`From<OutDirError> for crate::Error`): a refusal is the argument `--out` refused (exit 2), a
/// write failure is a report error (exit 3).
#[derive(Debug, thiserror::Error)]
pub enum OutDirError {
    /// `--out` names something stiffact must not write into (or over), or changed meanwhile.
    #[error("invalid argument --out: {problem}")]
    Refused {
        /// What is wrong and what to do (`--force`, another directory).
        problem: String,
    },
    /// A file or directory could not be created, written, renamed or removed.
    #[error(transparent)]
    Write(#[from] ReportError),
}

/// The result type of this module.
pub type Result<T> = std::result::Result<T, OutDirError>;

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> OutDirError + '_ {
    move |source| {
        ReportError::Io {
            path: path.to_path_buf(),
            source,
        }
        .into()
    }
}

fn refuse(problem: String) -> OutDirError {
    OutDirError::Refused { problem }
}

#[derive(Debug)]
enum Mode {
    /// The target does not exist: rename the staging directory into place.
    Create,
    /// The target holds only the listed files of an earlier run (or nothing): swap.
    Swap { previous: BTreeSet<String> },
    /// The target holds a user's files (`--force`) or cannot be renamed: file by file.
    Merge { previous: BTreeSet<String> },
}

/// An output directory being written (see the module docs).
#[derive(Debug)]
pub struct OutDir {
    target: PathBuf,
    staging: PathBuf,
    mode: Mode,
    committed: bool,
}

/// Whether `path` is the current directory or one of its ancestors (never renamed).
fn holds_cwd(canonical: &Path) -> bool {
    std::env::current_dir()
        .ok()
        .and_then(|c| c.canonicalize().ok())
        .is_some_and(|cwd| cwd.starts_with(canonical))
}

/// Refuses an input of the run that lies inside `target` (canonical) and that writing it
/// would replace or delete: a file of ours (`own`), or a folder holding one.
fn check_inputs(target: &Path, own: &BTreeSet<String>, inputs: &[&Path]) -> Result<()> {
    for input in inputs {
        let Ok(c) = input.canonicalize() else {
            continue;
        };
        let Ok(rel) = c.strip_prefix(target) else {
            continue;
        };
        let rel = rel.to_string_lossy().replace('\\', "/");
        let at_risk = rel.is_empty()
            || own
                .iter()
                .any(|f| *f == rel || f.starts_with(&format!("{rel}/")));
        if at_risk {
            return Err(refuse(format!(
                "{} is an input of this run and lies in {} among the files of an earlier \
                 stiffact run, which writing the output would replace or delete: choose another \
                 --out, or copy the input elsewhere first",
                input.display(),
                target.display()
            )));
        }
    }
    Ok(())
}

impl OutDir {
    /// Checks `target` and creates the staging directory (call before computing).
    /// `force` allows writing beside a user's files (never replacing them); `inputs` are the
    /// files and folders the run reads (refused when writing `target` would replace them).
    pub fn open(target: &Path, force: bool, inputs: &[&Path]) -> Result<OutDir> {
        let shown = target.display().to_string();
        let (mode, parent, name) = match std::fs::metadata(target) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let (parent, name) = new_target_parent(target)?;
                (Mode::Create, parent, name)
            }
            Err(e) => return Err(io_err(target)(e)),
            Ok(m) if !m.is_dir() => {
                return Err(refuse(format!(
                    "{shown} is a file, not a directory; stiffact never replaces a file by a \
                     directory: choose another --out"
                )))
            }
            Ok(_) => {
                let canonical = target.canonicalize().map_err(io_err(target))?;
                clean_leftovers(&canonical, INNER_PREFIX);
                let previous = own_files(&canonical);
                check_inputs(&canonical, &previous, inputs)?;
                let foreign = foreign_entries(&canonical, &previous).map_err(io_err(target))?;
                if !foreign.is_empty() && !force {
                    return Err(refuse_foreign(&shown, &foreign));
                }
                let parent = canonical.parent().map(Path::to_path_buf);
                match (parent, canonical.file_name()) {
                    (Some(p), Some(n)) if foreign.is_empty() && !holds_cwd(&canonical) => {
                        let n = n.to_string_lossy().into_owned();
                        (Mode::Swap { previous }, p, n)
                    }
                    _ => {
                        let staging =
                            canonical.join(format!("{INNER_PREFIX}{}", std::process::id()));
                        return Self::start(target, staging, Mode::Merge { previous });
                    }
                }
            }
        };
        let prefix = format!(".{name}.partial-");
        clean_leftovers(&parent, &prefix);
        let staging = parent.join(format!("{prefix}{}", std::process::id()));
        Self::start(target, staging, mode)
    }

    /// Creates `staging`, marked, in one step as seen by the interrupt handler and by later
    /// runs: created as `staging.init`, the marker written, renamed; registered for removal
    /// before the handler can run again.
    fn start(target: &Path, staging: PathBuf, mode: Mode) -> Result<OutDir> {
        install_handler();
        let mut state = state_write();
        if let Ok(m) = std::fs::symlink_metadata(&staging) {
            // This run's own name, left by an earlier process of the same PID: removed only
            // when it is stiffact's.
            if m.is_dir() && !m.file_type().is_symlink() && staging.join(MARK).is_file() {
                std::fs::remove_dir_all(&staging).map_err(io_err(&staging))?;
            } else {
                return Err(refuse(format!(
                    "{} exists and is not a staging directory of stiffact (no marker): it is \
                     left alone; rename or remove it",
                    staging.display()
                )));
            }
        }
        let mut init = staging.clone().into_os_string();
        init.push(INIT_SUFFIX);
        let init = PathBuf::from(init);
        if std::fs::symlink_metadata(&init).is_ok() && remove_if_only_marker(&init).is_err() {
            return Err(refuse(format!(
                "{} exists and holds files: it is left alone; rename or remove it",
                init.display()
            )));
        }
        std::fs::create_dir(&init).map_err(io_err(&init))?;
        state.staging.push(staging.clone());
        let made = std::fs::write(
            init.join(MARK),
            "staging directory of a running stiffact; removed when it ends\n",
        )
        .and_then(|()| std::fs::rename(&init, &staging));
        if let Err(e) = made {
            let _ = std::fs::remove_file(init.join(MARK));
            let _ = std::fs::remove_dir(&init);
            state.staging.retain(|p| p != &staging);
            return Err(io_err(&staging)(e));
        }
        drop(state);
        Ok(OutDir {
            target: target.to_path_buf(),
            staging,
            mode,
            committed: false,
        })
    }

    /// The directory to write the command's files into.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The final directory (as given on the command line).
    pub fn target(&self) -> &Path {
        &self.target
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !self.committed {
            let mut guard = state_write();
            let _ = std::fs::remove_dir_all(&self.staging);
            guard.staging.retain(|p| p != &self.staging);
        }
    }
}

/// The parent of a `target` that does not exist (created when absent) and the name the
/// target will have in it; refused when `target` is a dangling link, has no name or its parent
/// is a file.
fn new_target_parent(target: &Path) -> Result<(PathBuf, String)> {
    let shown = target.display().to_string();
    if std::fs::symlink_metadata(target).is_ok() {
        return Err(refuse(format!(
            "{shown} is a dangling symbolic link; remove it or choose another \
             directory"
        )));
    }
    let name = target
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .ok_or_else(|| refuse(format!("{shown} has no directory name")))?;
    let parent = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    if let Ok(m) = std::fs::metadata(&parent) {
        if !m.is_dir() {
            return Err(refuse(format!(
                "{} is a file, not a directory: {shown} cannot be created in it",
                parent.display()
            )));
        }
    }
    std::fs::create_dir_all(&parent).map_err(io_err(&parent))?;
    Ok((parent, name))
}

/// The refusal of a directory holding `foreign` entries (a user's) without `--force`, naming
/// a few of them.
fn refuse_foreign(shown: &str, foreign: &[String]) -> OutDirError {
    let mut named: Vec<&str> = foreign
        .iter()
        .take(NAMED_FILES)
        .map(String::as_str)
        .collect();
    if foreign.len() > NAMED_FILES {
        named.push("...");
    }
    refuse(format!(
        "{shown} already holds {} file(s) or folder(s) stiffact did not write \
         ({}); it never deletes them: choose a new or empty directory, or add \
         --force to write beside them (only files listed in its {MANIFEST} with \
         their hash are ever replaced)",
        foreign.len(),
        named.join(", ")
    ))
}

/// Opens `--out` when given (`inputs`: see [`OutDir::open`]).
pub fn open_optional(
    target: Option<&Path>,
    force: bool,
    inputs: &[&Path],
) -> Result<Option<OutDir>> {
    target.map(|t| OutDir::open(t, force, inputs)).transpose()
}

/// Commits an optional output directory.
pub fn commit_optional(dir: Option<OutDir>) -> Result<Option<PathBuf>> {
    dir.map(OutDir::commit).transpose()
}

#[cfg(test)]
mod tests {
    use super::files::walk;
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("stiffact-outdir-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_users_file_refuses_the_directory_and_survives_force() {
        let d = scratch("user");
        let out = d.join("o");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("thesis.txt"), "mine").unwrap();
        let err = OutDir::open(&out, false, &[]).unwrap_err().to_string();
        assert!(
            err.contains("thesis.txt") && err.contains("--force"),
            "{err}"
        );
        let o = OutDir::open(&out, true, &[]).unwrap();
        std::fs::write(o.path().join("a.csv"), "1").unwrap();
        o.commit().unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join("thesis.txt")).unwrap(),
            "mine"
        );
        // The manifest lists the command's file and the generated README.txt naming it.
        assert_eq!(
            own_files(&out),
            BTreeSet::from(["README.txt".to_string(), "a.csv".to_string()])
        );
        let readme = std::fs::read_to_string(out.join("README.txt")).unwrap();
        assert!(readme.lines().any(|l| l == "a.csv"), "{readme}");
        // The second forced run replaces a.csv and deletes nothing of the user's.
        let o = OutDir::open(&out, true, &[]).unwrap();
        std::fs::write(o.path().join("b.csv"), "2").unwrap();
        o.commit().unwrap();
        assert!(
            !out.join("a.csv").exists(),
            "a file of the earlier run is gone"
        );
        assert!(out.join("b.csv").exists() && out.join("thesis.txt").exists());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_forced_commit_never_replaces_a_users_file_of_the_same_name() {
        let d = scratch("clash");
        std::fs::write(d.join("report.json"), "mine").unwrap();
        let o = OutDir::open(&d, true, &[]).unwrap();
        std::fs::write(o.path().join("report.json"), "ours").unwrap();
        std::fs::write(o.path().join("x.csv"), "ours").unwrap();
        let err = o.commit().unwrap_err().to_string();
        assert!(err.contains("report.json"), "{err}");
        assert_eq!(
            std::fs::read_to_string(d.join("report.json")).unwrap(),
            "mine"
        );
        assert!(
            !d.join("x.csv").exists(),
            "nothing moved when one file clashes"
        );
        let mut left = Vec::new();
        walk(&d, "", &mut left).unwrap();
        assert_eq!(left, vec!["report.json".to_string()], "staging removed");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_regular_file_is_never_replaced_by_a_directory() {
        let d = scratch("file");
        let f = d.join("f");
        std::fs::write(&f, "mine").unwrap();
        for force in [false, true] {
            let err = OutDir::open(&f, force, &[]).unwrap_err().to_string();
            assert!(err.contains("is a file"), "{err}");
        }
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "mine");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn an_own_directory_is_swapped_whole_and_an_abandoned_run_leaves_nothing() {
        let d = scratch("swap");
        let out = d.join("o");
        let o = OutDir::open(&out, false, &[]).unwrap();
        let staging = o.path().to_path_buf();
        assert!(staging.starts_with(&d) && staging != out);
        std::fs::create_dir_all(o.path().join("plots")).unwrap();
        std::fs::write(o.path().join("plots/a.svg"), "1").unwrap();
        o.commit().unwrap();
        assert!(out.join("plots/a.svg").is_file() && !staging.exists());
        // Re-run without --force: the directory holds only our files.
        let o = OutDir::open(&out, false, &[]).unwrap();
        std::fs::write(o.path().join("b.csv"), "2").unwrap();
        o.commit().unwrap();
        assert!(out.join("b.csv").is_file() && !out.join("plots").exists());
        // An error drops the OutDir: the old output stays, the staging directory goes.
        let o = OutDir::open(&out, false, &[]).unwrap();
        let staging = o.path().to_path_buf();
        std::fs::write(o.path().join("c.csv"), "3").unwrap();
        drop(o);
        assert!(!staging.exists() && out.join("b.csv").is_file() && !out.join("c.csv").exists());
        let mut left = Vec::new();
        walk(&d, "", &mut left).unwrap();
        assert_eq!(
            left,
            vec![
                "o/".to_string(),
                format!("o/{MANIFEST}"),
                "o/README.txt".into(),
                "o/b.csv".into()
            ]
        );
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn leftovers_of_dead_processes_are_removed_only_with_the_marker() {
        let d = scratch("left");
        // PID 0x7fff_fff0 is far above any pid_max: not running.
        let ours = d.join(".o.partial-2147483632");
        let theirs = d.join(".o.partial-2147483633");
        std::fs::create_dir_all(&ours).unwrap();
        std::fs::write(ours.join(MARK), "").unwrap();
        std::fs::create_dir_all(&theirs).unwrap();
        std::fs::write(theirs.join("notes"), "mine").unwrap();
        let o = OutDir::open(&d.join("o"), false, &[]).unwrap();
        assert!(!ours.exists(), "a marked leftover is removed");
        assert!(theirs.join("notes").is_file(), "an unmarked one is kept");
        drop(o);
        let _ = std::fs::remove_dir_all(&d);
    }
}
