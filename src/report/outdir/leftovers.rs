//! The staging directories left by processes that ended (killed before their interrupt
//! handler could run): removed when they carry stiffact's marker, named when they do not.

use super::{INIT_SUFFIX, MARK};
use std::path::Path;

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
pub(super) fn remove_if_only_marker(path: &Path) -> std::io::Result<()> {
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
pub(super) fn clean_leftovers(dir: &Path, prefix: &str) {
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
