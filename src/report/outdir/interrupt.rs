//! The interrupt handler of the output directories: SIGINT, SIGTERM and SIGHUP wait for the
//! files being written, remove every staging directory of this process and end it with
//! [`EXIT_INTERRUPTED`]. Its state is process-wide: a signal handler has no caller to pass it
//! values.

use std::path::PathBuf;
use std::sync::RwLock;

/// The staging directories of this process and the outputs it committed: read-locked while a
/// file is written into a staging directory, write-locked by the interrupt handler (which
/// removes the staging directories and ends the process holding it), by the creation of a
/// staging directory and by a commit.
pub(super) struct State {
    /// The staging directories not yet committed nor removed.
    pub(super) staging: Vec<PathBuf>,
    /// The targets committed.
    pub(super) committed: Vec<PathBuf>,
}

static STATE: RwLock<State> = RwLock::new(State {
    staging: Vec::new(),
    committed: Vec::new(),
});
static HANDLER: std::sync::Once = std::sync::Once::new();

/// Exit code after SIGINT, SIGTERM or SIGHUP (128 + SIGINT, the shell's convention for an
/// interrupt), with or without `--out`.
pub const EXIT_INTERRUPTED: i32 = 130;

pub(super) fn state_read() -> std::sync::RwLockReadGuard<'static, State> {
    STATE.read().unwrap_or_else(|e| e.into_inner())
}

pub(super) fn state_write() -> std::sync::RwLockWriteGuard<'static, State> {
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
