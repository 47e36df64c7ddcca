//! The files of an output directory: its manifest (`sha256sum` form), which files are
//! stiffact's (listed, unchanged, reached without links) and which are a user's, and the
//! removal of the listed ones.

use super::{INNER_PREFIX, MANIFEST};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// SHA-256 of a file's bytes, hex (`None` when it cannot be read).
pub(super) fn file_sha256(path: &Path) -> Option<String> {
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
pub(super) fn plain_file(dir: &Path, rel: &str) -> bool {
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
pub(super) fn own_files(dir: &Path) -> BTreeSet<String> {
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
pub(super) fn walk(dir: &Path, rel: &str, out: &mut Vec<String>) -> std::io::Result<()> {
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
pub(super) fn foreign_entries(dir: &Path, own: &BTreeSet<String>) -> std::io::Result<Vec<String>> {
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

/// Deletes the files `dir/<listed>` that are regular files reached without links.
pub(super) fn remove_listed(dir: &Path, listed: &BTreeSet<String>) {
    for f in listed {
        if plain_file(dir, f) {
            let _ = std::fs::remove_file(dir.join(f));
        }
    }
}

/// Removes `dir` and the empty directories below it, bottom-up; fails on a non-empty one.
pub(super) fn remove_empty_dirs(dir: &Path) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)?.flatten() {
        if e.file_type()?.is_dir() {
            remove_empty_dirs(&e.path())?;
        }
    }
    std::fs::remove_dir(dir)
}
