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
//! | a directory holding other files (the user's) | refused, exit 2, naming the directory and a few of the files | staged inside as `.stiffact-partial-PID`; each staged file renamed into place; only files listed in the manifest are ever replaced or deleted; a staged file whose name is taken by a user's file or directory refuses the commit (exit 2, nothing moved) |
//!
//! The current directory (`--out .`) and its ancestors are never renamed: they are written as in
//! the last row. The manifest (`.stiffact-manifest`, one relative path per line) lists the files
//! the last run wrote. Staging directories carry a marker file; on `open`, staging directories of
//! processes that no longer run are removed if they carry the marker and named in a warning if
//! they do not.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::ReportError;

/// Name of the manifest left in every output directory.
pub const MANIFEST: &str = ".stiffact-manifest";
/// Marker file inside a staging directory (proves stiffact created it).
const MARK: &str = ".stiffact-staging";
/// Prefix of a staging directory made inside an existing output directory.
const INNER_PREFIX: &str = ".stiffact-partial-";
/// Files named in the refusal message.
const NAMED_FILES: usize = 3;

/// Staging directories of this process, removed by the signal handler.
static ACTIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static HANDLER: std::sync::Once = std::sync::Once::new();

/// Exit code after SIGINT/SIGTERM/SIGHUP (128 + SIGINT, the shell's convention).
pub const EXIT_INTERRUPTED: i32 = 130;

fn install_handler() {
    HANDLER.call_once(|| {
        let r = ctrlc::set_handler(|| {
            let mut active = ACTIVE.lock().unwrap_or_else(|e| e.into_inner());
            for dir in active.drain(..) {
                let _ = std::fs::remove_dir_all(&dir);
                // A writer thread may have recreated a directory meanwhile: once more.
                let _ = std::fs::remove_dir_all(&dir);
            }
            eprintln!("stiffact: interrupted; no output written");
            std::process::exit(EXIT_INTERRUPTED);
        });
        if let Err(e) = r {
            eprintln!("stiffact: warning: cannot install the interrupt handler ({e}); an interrupted run may leave a .partial directory");
        }
    });
}

fn active() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    ACTIVE.lock().unwrap_or_else(|e| e.into_inner())
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> crate::Error + '_ {
    move |source| {
        ReportError::Io {
            path: path.to_path_buf(),
            source,
        }
        .into()
    }
}

fn refuse(problem: String) -> crate::Error {
    crate::Error::Argument {
        arg: "--out".into(),
        problem,
    }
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

/// Removes (marker present) or names (marker absent) staging directories `dir/PREFIX<pid>` of
/// processes that ended.
fn clean_leftovers(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name
            .strip_prefix(prefix)
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid == std::process::id() || pid_alive(pid) {
            continue;
        }
        let path = e.path();
        if path.join(MARK).is_file() {
            match std::fs::remove_dir_all(&path) {
                Ok(()) => eprintln!(
                    "stiffact: removed {}, left by an interrupted run (process {pid})",
                    path.display()
                ),
                Err(err) => eprintln!(
                    "stiffact: warning: cannot remove {}, left by an interrupted run: {err}",
                    path.display()
                ),
            }
        } else {
            eprintln!(
                "stiffact: warning: {} looks like the leftover of an interrupted run (process \
                 {pid} ended) but lacks stiffact's marker; not removed",
                path.display()
            );
        }
    }
}

/// Reads the manifest of `dir` (empty when there is none).
fn read_manifest(dir: &Path) -> BTreeSet<String> {
    std::fs::read_to_string(dir.join(MANIFEST))
        .map(|t| {
            t.lines()
                .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default()
}

/// Every file and directory below `dir`, relative, with '/' separators (directories end in '/').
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

/// Entries of `dir` that stiffact did not write according to its manifest `listed`.
fn foreign_entries(dir: &Path, listed: &BTreeSet<String>) -> std::io::Result<Vec<String>> {
    let mut all = Vec::new();
    walk(dir, "", &mut all)?;
    let foreign: Vec<String> = all
        .into_iter()
        .filter(|e| {
            if e == MANIFEST || e.starts_with(INNER_PREFIX) {
                return false;
            }
            if let Some(d) = e.strip_suffix('/') {
                // A directory is ours when a listed file lies below it.
                let p = format!("{d}/");
                !listed.iter().any(|l| l.starts_with(&p))
            } else {
                !listed.contains(e)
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

impl OutDir {
    /// Checks `target` and creates the staging directory (call before computing).
    /// `force` allows writing beside a user's files (never replacing them).
    pub fn open(target: &Path, force: bool) -> crate::error::Result<OutDir> {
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
                let previous = read_manifest(&canonical);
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
                         --force to write beside them (only files listed in its {MANIFEST} are \
                         ever replaced)",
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

    fn start(target: &Path, staging: PathBuf, mode: Mode) -> crate::error::Result<OutDir> {
        install_handler();
        if staging.exists() {
            std::fs::remove_dir_all(&staging).map_err(io_err(&staging))?;
        }
        active().push(staging.clone());
        let dir = OutDir {
            target: target.to_path_buf(),
            staging,
            mode,
            committed: false,
        };
        std::fs::create_dir_all(&dir.staging).map_err(io_err(&dir.staging))?;
        std::fs::write(
            dir.staging.join(MARK),
            "staging directory of a running stiffact; removed when it ends\n",
        )
        .map_err(io_err(&dir.staging))?;
        Ok(dir)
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
    fn staged_files(&self) -> crate::error::Result<Vec<String>> {
        let mut all = Vec::new();
        walk(&self.staging, "", &mut all).map_err(io_err(&self.staging))?;
        Ok(all
            .into_iter()
            .filter(|e| !e.ends_with('/') && e != MARK && e != MANIFEST)
            .collect())
    }

    fn manifest_text(files: &[String]) -> String {
        let mut t = String::from(
            "# Files written by stiffact. With --force it replaces or deletes only these; \
             every other file here is left alone.\n",
        );
        for f in files {
            t.push_str(f);
            t.push('\n');
        }
        t
    }

    /// Writes the generated `README.txt` naming each staged file, unless the command wrote
    /// its own (with the columns of its CSVs).
    fn ensure_readme(&self) -> crate::error::Result<()> {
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
            "the files stiffact wrote here, one per line: a later run with --force replaces only these",
            vec![],
        );
        super::write_atomic(&readme, index.render().as_bytes())?;
        Ok(())
    }

    /// Moves the staged files into place and writes the manifest; returns the target.
    pub fn commit(mut self) -> crate::error::Result<PathBuf> {
        self.ensure_readme()?;
        let files = self.staged_files()?;
        let manifest = Self::manifest_text(&files);
        // Holding the lock keeps the signal handler out of a half-done commit.
        let mut guard = active();
        let result = match &self.mode {
            Mode::Create => self.commit_create(&manifest),
            Mode::Swap { previous } => self.commit_swap(&manifest, previous),
            Mode::Merge { previous } => self.commit_merge(&manifest, &files, previous),
        };
        guard.retain(|p| p != &self.staging);
        drop(guard);
        if result.is_ok() {
            self.committed = true;
        }
        result.map(|()| self.target.clone())
    }

    fn finish_staging(&self, manifest: &str) -> crate::error::Result<()> {
        super::write_atomic(&self.staging.join(MANIFEST), manifest.as_bytes())?;
        std::fs::remove_file(self.staging.join(MARK)).map_err(io_err(&self.staging))
    }

    fn commit_create(&self, manifest: &str) -> crate::error::Result<()> {
        self.finish_staging(manifest)?;
        if std::fs::symlink_metadata(&self.target).is_ok() {
            return Err(refuse(format!(
                "{} appeared while stiffact was computing; nothing written",
                self.target.display()
            )));
        }
        std::fs::rename(&self.staging, &self.target).map_err(io_err(&self.target))
    }

    fn commit_swap(&self, manifest: &str, previous: &BTreeSet<String>) -> crate::error::Result<()> {
        let target = self.target.canonicalize().map_err(io_err(&self.target))?;
        // The user may have added a file while we computed: then merge instead.
        let now = read_manifest(&target);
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
    ) -> crate::error::Result<()> {
        let target = &self.target;
        // Check everything before moving anything.
        for f in files {
            let dest = target.join(f);
            let mut p = Path::new(f.as_str());
            while let Some(up) = p.parent().filter(|u| !u.as_os_str().is_empty()) {
                if let Ok(m) = std::fs::metadata(target.join(up)) {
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
            if let Ok(m) = std::fs::symlink_metadata(&dest) {
                if m.is_dir() || !previous.contains(f) {
                    return Err(refuse(format!(
                        "{} exists and stiffact did not write it (not in {MANIFEST}); it is not \
                         replaced and nothing was written",
                        dest.display()
                    )));
                }
            }
        }
        for f in files {
            let dest = target.join(f);
            if let Some(up) = dest.parent() {
                std::fs::create_dir_all(up).map_err(io_err(up))?;
            }
            std::fs::rename(self.staging.join(f), &dest).map_err(io_err(&dest))?;
        }
        let now: BTreeSet<&String> = files.iter().collect();
        let stale: BTreeSet<String> = previous
            .iter()
            .filter(|p| !now.contains(p))
            .cloned()
            .collect();
        remove_listed(target, &stale);
        super::write_atomic(&target.join(MANIFEST), manifest.as_bytes())?;
        let _ = std::fs::remove_dir_all(&self.staging);
        Ok(())
    }
}

/// Deletes the regular files `dir/<listed>` (a listed name that is now a directory is kept).
fn remove_listed(dir: &Path, listed: &BTreeSet<String>) {
    for f in listed {
        if f.split('/').any(|c| c == ".." || c.is_empty()) {
            continue;
        }
        let p = dir.join(f);
        if std::fs::symlink_metadata(&p).is_ok_and(|m| !m.is_dir()) {
            let _ = std::fs::remove_file(&p);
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
            let mut guard = active();
            let _ = std::fs::remove_dir_all(&self.staging);
            guard.retain(|p| p != &self.staging);
        }
    }
}

/// Opens `--out` when given.
pub fn open_optional(target: Option<&Path>, force: bool) -> crate::error::Result<Option<OutDir>> {
    target.map(|t| OutDir::open(t, force)).transpose()
}

/// Commits an optional output directory.
pub fn commit_optional(dir: Option<OutDir>) -> crate::error::Result<Option<PathBuf>> {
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
        "magnetic_map.json" => "the force and flux-linkage map the mechanics used (gaps in m, currents in A, force in N, flux linkage in Wb); readable by --map",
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
        let err = OutDir::open(&out, false).unwrap_err().to_string();
        assert!(
            err.contains("thesis.txt") && err.contains("--force"),
            "{err}"
        );
        let o = OutDir::open(&out, true).unwrap();
        std::fs::write(o.path().join("a.csv"), "1").unwrap();
        o.commit().unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join("thesis.txt")).unwrap(),
            "mine"
        );
        // The manifest lists the command's file and the generated README.txt naming it.
        assert_eq!(
            read_manifest(&out),
            BTreeSet::from(["README.txt".to_string(), "a.csv".to_string()])
        );
        let readme = std::fs::read_to_string(out.join("README.txt")).unwrap();
        assert!(readme.lines().any(|l| l == "a.csv"), "{readme}");
        // The second forced run replaces a.csv and deletes nothing of the user's.
        let o = OutDir::open(&out, true).unwrap();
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
        let o = OutDir::open(&d, true).unwrap();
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
            let err = OutDir::open(&f, force).unwrap_err().to_string();
            assert!(err.contains("is a file"), "{err}");
        }
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "mine");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn an_own_directory_is_swapped_whole_and_an_abandoned_run_leaves_nothing() {
        let d = scratch("swap");
        let out = d.join("o");
        let o = OutDir::open(&out, false).unwrap();
        let staging = o.path().to_path_buf();
        assert!(staging.starts_with(&d) && staging != out);
        std::fs::create_dir_all(o.path().join("plots")).unwrap();
        std::fs::write(o.path().join("plots/a.svg"), "1").unwrap();
        o.commit().unwrap();
        assert!(out.join("plots/a.svg").is_file() && !staging.exists());
        // Re-run without --force: the directory holds only our files.
        let o = OutDir::open(&out, false).unwrap();
        std::fs::write(o.path().join("b.csv"), "2").unwrap();
        o.commit().unwrap();
        assert!(out.join("b.csv").is_file() && !out.join("plots").exists());
        // An error drops the OutDir: the old output stays, the staging directory goes.
        let o = OutDir::open(&out, false).unwrap();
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
        let o = OutDir::open(&d.join("o"), false).unwrap();
        assert!(!ours.exists(), "a marked leftover is removed");
        assert!(theirs.join("notes").is_file(), "an unmarked one is kept");
        drop(o);
        let _ = std::fs::remove_dir_all(&d);
    }
}
