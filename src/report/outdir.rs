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

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::RwLock;

use super::ReportError;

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

/// The staging directories of this process and the outputs it committed: read-locked while a
/// file is written into a staging directory, write-locked by the interrupt handler (which
/// removes the staging directories and ends the process holding it), by the creation of a
/// staging directory and by a commit.
struct State {
    staging: Vec<PathBuf>,
    committed: Vec<PathBuf>,
}

static STATE: RwLock<State> = RwLock::new(State {
    staging: Vec::new(),
    committed: Vec::new(),
});
static HANDLER: std::sync::Once = std::sync::Once::new();

/// Exit code after SIGINT, SIGTERM or SIGHUP (128 + SIGINT, the shell's convention for an
/// interrupt), with or without `--out`.
pub const EXIT_INTERRUPTED: i32 = 130;

fn state_read() -> std::sync::RwLockReadGuard<'static, State> {
    STATE.read().unwrap_or_else(|e| e.into_inner())
}

fn state_write() -> std::sync::RwLockWriteGuard<'static, State> {
    STATE.write().unwrap_or_else(|e| e.into_inner())
}

/// Installs the handler of SIGINT, SIGTERM and SIGHUP (once per process; `cli::run` calls it
/// first, so every command ends with [`EXIT_INTERRUPTED`]): it waits for the files being
/// written, removes every staging directory and exits.
pub fn install_handler() {
    HANDLER.call_once(|| {
        let r = ctrlc::set_handler(|| {
            // Held until the process ends: no writer can start again.
            let mut state = state_write();
            for dir in state.staging.drain(..) {
                let _ = std::fs::remove_dir_all(&dir);
            }
            if state.committed.is_empty() {
                eprintln!("stiffact: interrupted; no output written");
            } else {
                let done: Vec<String> = state
                    .committed
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect();
                eprintln!(
                    "stiffact: interrupted after {} was written whole",
                    done.join(", ")
                );
            }
            std::process::exit(EXIT_INTERRUPTED);
        });
        if let Err(e) = r {
            eprintln!("stiffact: warning: cannot install the interrupt handler ({e}); an interrupted run may leave a .partial directory");
        }
    });
}

/// Runs `write` (a file written into a staging directory) with the interrupt handler held off:
/// a signal waits for it, and no write starts after the handler removed the staging directories.
pub fn while_writing<T>(write: impl FnOnce() -> T) -> T {
    let _guard = state_read();
    write()
}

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

/// Whether the process `pid` still runs (conservatively true where it cannot be told).
fn pid_alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(p) = libc::pid_t::try_from(pid) else {
            return true;
        };
        // SAFETY: signal 0 only checks for the process's existence.
        let r = unsafe { libc::kill(p, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Removes a directory that holds nothing or only the marker (a staging directory killed
/// while it was created); fails, removing nothing, when it holds anything else.
fn remove_if_only_marker(path: &Path) -> std::io::Result<()> {
    let others = std::fs::read_dir(path)?
        .flatten()
        .any(|e| e.file_name() != MARK);
    if others {
        return Err(std::io::Error::other("it holds files"));
    }
    let _ = std::fs::remove_file(path.join(MARK));
    std::fs::remove_dir(path)
}

/// Removes (marker present) or names (marker absent) staging directories `dir/PREFIX<pid>` of
/// processes that ended, and their temporaries `dir/PREFIX<pid>.init` that hold at most the
/// marker.
fn clean_leftovers(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(prefix) else {
            continue;
        };
        let (digits, init) = match rest.strip_suffix(INIT_SUFFIX) {
            Some(d) => (d, true),
            None => (rest, false),
        };
        let Ok(pid) = digits.parse::<u32>() else {
            continue;
        };
        if pid == std::process::id() || pid_alive(pid) {
            continue;
        }
        let path = e.path();
        let is_dir = std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_dir());
        let removed = if !is_dir {
            None
        } else if init {
            Some(remove_if_only_marker(&path))
        } else if path.join(MARK).is_file() {
            Some(std::fs::remove_dir_all(&path))
        } else {
            None
        };
        match removed {
            Some(Ok(())) => eprintln!(
                "stiffact: removed {}, left by an interrupted run (process {pid})",
                path.display()
            ),
            Some(Err(err)) if !init => eprintln!(
                "stiffact: warning: cannot remove {}, left by an interrupted run: {err}",
                path.display()
            ),
            _ => eprintln!(
                "stiffact: warning: {} looks like the leftover of an interrupted run (process \
                 {pid} ended) but lacks stiffact's marker; not removed",
                path.display()
            ),
        }
    }
}

/// SHA-256 of a file's bytes, hex (`None` when it cannot be read).
fn file_sha256(path: &Path) -> Option<String> {
    use sha2::{Digest, Sha256};
    use std::io::Read;
    let mut f = std::fs::File::open(path).ok()?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).ok()?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Some(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// The manifest of `dir`: listed path -> SHA-256 (empty when there is none). Lines are
/// `HASH  PATH` (`sha256sum`); lines of any other form (an older manifest's bare paths, a
/// line a user added) list nothing.
fn read_manifest(dir: &Path) -> BTreeMap<String, String> {
    let Ok(text) = std::fs::read_to_string(dir.join(MANIFEST)) else {
        return BTreeMap::new();
    };
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| l.split_once("  "))
        .filter(|(h, p)| h.len() == 64 && h.bytes().all(|b| b.is_ascii_hexdigit()) && !p.is_empty())
        .map(|(h, p)| (p.to_string(), h.to_ascii_lowercase()))
        .collect()
}

/// Whether `dir/rel` is a regular file reached without any symbolic link (no link out of the
/// directory is followed).
fn plain_file(dir: &Path, rel: &str) -> bool {
    if rel
        .split('/')
        .any(|c| c.is_empty() || c == "." || c == "..")
    {
        return false;
    }
    let mut p = dir.to_path_buf();
    let parts: Vec<&str> = rel.split('/').collect();
    for (k, c) in parts.iter().enumerate() {
        p.push(c);
        let Ok(m) = std::fs::symlink_metadata(&p) else {
            return false;
        };
        let last = k + 1 == parts.len();
        if m.file_type().is_symlink() || (last && !m.is_file()) || (!last && !m.is_dir()) {
            return false;
        }
    }
    true
}

/// The files of `dir` stiffact wrote: listed in its manifest, still regular files reached
/// without links, with the listed hash.
fn own_files(dir: &Path) -> BTreeSet<String> {
    read_manifest(dir)
        .into_iter()
        .filter(|(rel, hash)| {
            plain_file(dir, rel) && file_sha256(&dir.join(rel)).as_deref() == Some(hash)
        })
        .map(|(rel, _)| rel)
        .collect()
}

/// Every file and directory below `dir`, relative, with '/' separators (directories end in
/// '/'; symbolic links are entries, never followed).
fn walk(dir: &Path, rel: &str, out: &mut Vec<String>) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        let name = e.file_name().to_string_lossy().into_owned();
        let r = format!("{rel}{name}");
        if e.file_type()?.is_dir() {
            out.push(format!("{r}/"));
            walk(&e.path(), &format!("{r}/"), out)?;
        } else {
            out.push(r);
        }
    }
    Ok(())
}

/// Entries of `dir` that stiffact did not write (`own`: its files, [`own_files`]).
fn foreign_entries(dir: &Path, own: &BTreeSet<String>) -> std::io::Result<Vec<String>> {
    let mut all = Vec::new();
    walk(dir, "", &mut all)?;
    let foreign: Vec<String> = all
        .into_iter()
        .filter(|e| {
            if e == MANIFEST || e.starts_with(INNER_PREFIX) {
                return false;
            }
            if let Some(d) = e.strip_suffix('/') {
                // A directory is ours when a file of ours lies below it.
                let p = format!("{d}/");
                !own.iter().any(|l| l.starts_with(&p))
            } else {
                !own.contains(e)
            }
        })
        .collect();
    // Name a foreign folder, not everything inside it.
    let dirs: Vec<String> = foreign
        .iter()
        .filter(|e| e.ends_with('/'))
        .cloned()
        .collect();
    Ok(foreign
        .into_iter()
        .filter(|e| !dirs.iter().any(|d| e.starts_with(d.as_str()) && e != d))
        .collect())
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
                    let mut named: Vec<&str> = foreign
                        .iter()
                        .take(NAMED_FILES)
                        .map(String::as_str)
                        .collect();
                    if foreign.len() > NAMED_FILES {
                        named.push("...");
                    }
                    return Err(refuse(format!(
                        "{shown} already holds {} file(s) or folder(s) stiffact did not write \
                         ({}); it never deletes them: choose a new or empty directory, or add \
                         --force to write beside them (only files listed in its {MANIFEST} with \
                         their hash are ever replaced)",
                        foreign.len(),
                        named.join(", ")
                    )));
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

    /// The staged files, relative, sorted.
    fn staged_files(&self) -> Result<Vec<String>> {
        let mut all = Vec::new();
        walk(&self.staging, "", &mut all).map_err(io_err(&self.staging))?;
        Ok(all
            .into_iter()
            .filter(|e| !e.ends_with('/') && e != MARK && e != MANIFEST)
            .collect())
    }

    /// The manifest of the staged `files`: their hashes, in `sha256sum` form.
    fn manifest_text(&self, files: &[String]) -> Result<String> {
        let mut t = String::from(
            "# Files written by stiffact, with their SHA-256 (sha256sum -c checks them). With \
             --force it replaces or deletes only these, and only while unchanged; every other \
             file here is left alone.\n",
        );
        for f in files {
            let path = self.staging.join(f);
            let hash = file_sha256(&path).ok_or_else(|| {
                io_err(&path)(std::io::Error::other("cannot read the staged file"))
            })?;
            t.push_str(&format!("{hash}  {f}\n"));
        }
        Ok(t)
    }

    /// Writes the generated `README.txt` naming each staged file, unless the command wrote
    /// its own (with the columns of its CSVs).
    fn ensure_readme(&self) -> Result<()> {
        let readme = self.staging.join("README.txt");
        if readme.exists() {
            return Ok(());
        }
        let command = std::env::args().nth(1).unwrap_or_default();
        let mut index = super::data::Index::new(format!("stiffact {command}").trim_end());
        for f in self.staged_files()? {
            index.add(&f, describe(&f), vec![]);
        }
        index.add(
            "README.txt",
            "this index (generated: every file of the directory)",
            vec![],
        );
        index.add(
            MANIFEST,
            "the files stiffact wrote here with their SHA-256, one per line: a later run with --force replaces only these, and only while unchanged",
            vec![],
        );
        super::write_atomic(&readme, index.render().as_bytes())?;
        Ok(())
    }

    /// Moves the staged files into place and writes the manifest; returns the target.
    pub fn commit(mut self) -> Result<PathBuf> {
        self.ensure_readme()?;
        let files = self.staged_files()?;
        let manifest = self.manifest_text(&files)?;
        // Holding the lock keeps the signal handler out of a half-done commit.
        let mut guard = state_write();
        let result = match &self.mode {
            Mode::Create => self.commit_create(&manifest),
            Mode::Swap { previous } => self.commit_swap(&manifest, previous),
            Mode::Merge { previous } => self.commit_merge(&manifest, &files, previous),
        };
        guard.staging.retain(|p| p != &self.staging);
        if result.is_ok() {
            guard.committed.push(self.target.clone());
        }
        drop(guard);
        if result.is_ok() {
            self.committed = true;
        }
        result.map(|()| self.target.clone())
    }

    fn finish_staging(&self, manifest: &str) -> Result<()> {
        super::write_atomic_unguarded(&self.staging.join(MANIFEST), manifest.as_bytes())?;
        std::fs::remove_file(self.staging.join(MARK)).map_err(io_err(&self.staging))
    }

    fn commit_create(&self, manifest: &str) -> Result<()> {
        self.finish_staging(manifest)?;
        if std::fs::symlink_metadata(&self.target).is_ok() {
            return Err(refuse(format!(
                "{} appeared while stiffact was computing; nothing written",
                self.target.display()
            )));
        }
        std::fs::rename(&self.staging, &self.target).map_err(io_err(&self.target))
    }

    fn commit_swap(&self, manifest: &str, previous: &BTreeSet<String>) -> Result<()> {
        let target = self.target.canonicalize().map_err(io_err(&self.target))?;
        // The user may have added or changed a file while we computed: then refuse.
        let now = own_files(&target);
        let foreign = foreign_entries(&target, &now).map_err(io_err(&self.target))?;
        if !foreign.is_empty() || &now != previous {
            return Err(refuse(format!(
                "{} changed while stiffact was computing ({}); nothing written, run again",
                self.target.display(),
                foreign.first().map(String::as_str).unwrap_or(MANIFEST)
            )));
        }
        self.finish_staging(manifest)?;
        let parent = target.parent().unwrap_or(Path::new("."));
        let name = target
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let old = parent.join(format!(".{name}.old-{}", std::process::id()));
        std::fs::rename(&target, &old).map_err(io_err(&self.target))?;
        if let Err(e) = std::fs::rename(&self.staging, &target) {
            let _ = std::fs::rename(&old, &target);
            return Err(io_err(&self.target)(e));
        }
        remove_listed(&old, previous);
        let _ = std::fs::remove_file(old.join(MANIFEST));
        if remove_empty_dirs(&old).is_err() || old.exists() {
            eprintln!(
                "stiffact: warning: {} holds files the previous run did not list; left in place",
                old.display()
            );
        }
        Ok(())
    }

    fn commit_merge(
        &self,
        manifest: &str,
        files: &[String],
        previous: &BTreeSet<String>,
    ) -> Result<()> {
        let target = &self.target;
        // Our files as they are now (the user may have edited one while we computed).
        let now = own_files(target);
        let previous: BTreeSet<String> = previous.intersection(&now).cloned().collect();
        // Check everything before moving anything.
        for f in files {
            let dest = target.join(f);
            let mut p = Path::new(f.as_str());
            while let Some(up) = p.parent().filter(|u| !u.as_os_str().is_empty()) {
                if let Ok(m) = std::fs::symlink_metadata(target.join(up)) {
                    if m.file_type().is_symlink() {
                        return Err(refuse(format!(
                            "{} is a symbolic link where stiffact would write the folder {}; \
                             stiffact does not write through links (out of {}); nothing written",
                            target.join(up).display(),
                            up.display(),
                            target.display()
                        )));
                    }
                    if !m.is_dir() {
                        return Err(refuse(format!(
                            "{} is a user's file where stiffact would write the folder {}; \
                             nothing written",
                            target.join(up).display(),
                            up.display()
                        )));
                    }
                }
                p = up;
            }
            if std::fs::symlink_metadata(&dest).is_ok() && !previous.contains(f) {
                return Err(refuse(format!(
                    "{} exists and stiffact did not write it (not in {MANIFEST} with its hash); \
                     it is not replaced and nothing was written",
                    dest.display()
                )));
            }
        }
        for f in files {
            let dest = target.join(f);
            if let Some(up) = dest.parent() {
                std::fs::create_dir_all(up).map_err(io_err(up))?;
            }
            std::fs::rename(self.staging.join(f), &dest).map_err(io_err(&dest))?;
        }
        let written: BTreeSet<&String> = files.iter().collect();
        let stale: BTreeSet<String> = previous
            .iter()
            .filter(|p| !written.contains(p))
            .cloned()
            .collect();
        remove_listed(target, &stale);
        super::write_atomic_unguarded(&target.join(MANIFEST), manifest.as_bytes())?;
        let _ = std::fs::remove_dir_all(&self.staging);
        Ok(())
    }
}

/// Deletes the files `dir/<listed>` that are regular files reached without links.
fn remove_listed(dir: &Path, listed: &BTreeSet<String>) {
    for f in listed {
        if plain_file(dir, f) {
            let _ = std::fs::remove_file(dir.join(f));
        }
    }
}

/// Removes `dir` and the empty directories below it, bottom-up; fails on a non-empty one.
fn remove_empty_dirs(dir: &Path) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)?.flatten() {
        if e.file_type()?.is_dir() {
            remove_empty_dirs(&e.path())?;
        }
    }
    std::fs::remove_dir(dir)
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

/// What a file of a command without its own README is (for the generated README.txt).
fn describe(name: &str) -> &'static str {
    match name {
        "solve.json" => "the solve: forces (virtual work, stress tensor), flux linkage, inductances, K(z), peak |B| per region, Newton report (SI units)",
        "field.svg" => "the field picture: |B| colour map (T) with colour bar, region outlines, flux lines (SVG)",
        "field.png" => "the field picture (PNG)",
        "field.vtk" => "the field on the vertices (legacy VTK: A_phi, flux 2 pi r A_phi, cell B, |B|, region; coordinates in m; the P2 field is field.vtu)",
        "field.vtu" => "the field for ParaView and meshio (VTK XML, quadratic triangles: point data A_phi, flux, B_r, B_z, |B|, B; cell data region; coordinates in m)",
        "field.msh" => "the solved mesh and field for Gmsh and meshio (MSH 4.1, triangles: $NodeData A_phi, flux, nodal B; $ElementData B at the centroid, peak |B|)",
        "mesh.msh" => "the mesh (Gmsh MSH 4.1; coordinates in m, physical groups per region)",
        "mesh.vtk" => "the mesh (legacy VTK; coordinates in m, region per cell)",
        "mesh.svg" => "picture of the mesh with region colours (SVG)",
        "mesh.png" => "picture of the mesh (PNG)",
        "mesh.json" => "mesh statistics and quality per region (angles in deg, sizes in m)",
        "mechanics.json" => "the whole mechanics report: spring, moving part, contact, carriage mode, transient and sine traces (SI units)",
        "magnetic_map.json" => "the force and flux-linkage tables of the sweep (gaps in m, currents in A, force in N, flux linkage in Wb); readable by mechanics --map",
        "magnetic_model.json" => "the magnetic model the mechanics read: domain, node table (force N, dF/dI N/A, flux linkage Wb, d lambda/dI H, their bounds), cell interpolation estimates (relative), sampling statistics; readable by mechanics --map, which then reproduces every number",
        "transient.png" => "voltage step: coil current, plate travel and magnetic force versus time (PNG)",
        "transient.svg" => "voltage step: coil current, plate travel and magnetic force versus time (SVG)",
        "sine.png" => "sinusoidal current: coil current and plate travel versus time (PNG)",
        "sine.svg" => "sinusoidal current: coil current and plate travel versus time (SVG)",
        "calibration.json" => "the calibration: parameters (initial, fitted, std error, range, bound hit), targets, iterations, warnings",
        "calibrated.toml" => "the input file with every fitted value replaced and marked # CALIBRATED",
        "transient.json" => "the eddy-current transient: settings, time series and summary (SI units)",
        "transient.csv" => "the eddy-current transient's time series, one row per step (units in the column names)",
        _ => "written by this stiffact run",
    }
}

#[cfg(test)]
mod tests {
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
