//! The commit of an output directory: the generated README and the manifest written into the
//! staging directory, then the staged files moved into place by the mode [`OutDir::open`]
//! chose (a rename, a swap of two directories, or file by file beside a user's files).

use super::files::{
    file_sha256, foreign_entries, own_files, remove_empty_dirs, remove_listed, walk,
};
use super::interrupt::state_write;
use super::{io_err, refuse, Mode, OutDir, Result, MANIFEST, MARK};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

impl OutDir {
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
        let mut index = crate::report::data::Index::new(format!("stiffact {command}").trim_end());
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
        crate::report::write_atomic(&readme, index.render().as_bytes())?;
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
        crate::report::write_atomic_unguarded(&self.staging.join(MANIFEST), manifest.as_bytes())?;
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
        crate::report::write_atomic_unguarded(&target.join(MANIFEST), manifest.as_bytes())?;
        let _ = std::fs::remove_dir_all(&self.staging);
        Ok(())
    }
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
