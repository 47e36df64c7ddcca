//! The toolkit of the integration tests: the binary runner and scratch directories (the bundled
//! geometries are in `bundled`).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;

/// The repository root: the binary runs here, so paths such as `geometries/prototype.toml`
/// resolve.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The stiffact binary with `args`, to run in the repository root, with the default memory
/// limit (`STIFFACT_MEMORY_LIMIT_GB` of the caller's environment removed).
pub fn command(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_stiffact"));
    c.args(args)
        .current_dir(root())
        .env_remove("STIFFACT_MEMORY_LIMIT_GB");
    c
}

/// Runs `command(args)` to the end.
pub fn stiffact(args: &[&str]) -> Output {
    command(args).output().expect("the stiffact binary runs")
}

/// Runs `command(args)` in the directory `cwd`.
pub fn stiffact_in(cwd: &Path, args: &[&str]) -> Output {
    command(args)
        .current_dir(cwd)
        .output()
        .expect("the stiffact binary runs")
}

/// Runs a command that must succeed (exit 0; its stderr in the message if not).
pub fn success(args: &[&str]) -> Output {
    let o = stiffact(args);
    assert!(
        o.status.success(),
        "{args:?}: exit {:?}, stderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Runs a command that must succeed and print JSON; its stdout parsed.
pub fn json_stdout(args: &[&str]) -> serde_json::Value {
    serde_json::from_slice(&success(args).stdout).expect("stdout is JSON")
}

/// A scratch directory, empty when made, removed when dropped unless the test panicked (a
/// failed test leaves its files to look at). Use it as a `&Path`.
pub struct Scratch {
    path: PathBuf,
    name: String,
}

/// The names of the scratch directories in use.
static IN_USE: Mutex<BTreeSet<String>> = Mutex::new(BTreeSet::new());

fn in_use() -> std::sync::MutexGuard<'static, BTreeSet<String>> {
    IN_USE.lock().unwrap_or_else(|e| e.into_inner())
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.path);
        }
        in_use().remove(&self.name);
    }
}

/// The scratch directory `stiffact-test-PID-NAME` in the system's temporary directory. Asking
/// for a name that is in use (not yet dropped) panics, so two tests running at once never
/// share a directory.
pub fn scratch(name: &str) -> Scratch {
    let fresh = in_use().insert(name.to_string());
    assert!(
        fresh,
        "scratch directory {name:?} is in use by another test"
    );
    let path = std::env::temp_dir().join(format!("stiffact-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&path);
    std::fs::create_dir_all(&path).unwrap();
    Scratch {
        path,
        name: name.to_string(),
    }
}

/// Every entry below `dir`, relative and `/`-separated, sorted; directories end in `/`.
pub fn listing(dir: &Path) -> Vec<String> {
    fn walk(d: &Path, rel: &str, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let name = format!("{rel}{}", e.file_name().to_string_lossy());
            if e.file_type().unwrap().is_dir() {
                walk(&e.path(), &format!("{name}/"), out);
                out.push(format!("{name}/"));
            } else {
                out.push(name);
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, "", &mut v);
    v.sort();
    v
}

/// The files below `dir` (no directories), relative and `/`-separated, sorted.
pub fn files_below(dir: &Path) -> Vec<String> {
    listing(dir)
        .into_iter()
        .filter(|e| !e.ends_with('/'))
        .collect()
}

#[test]
fn scratch_directories_are_fresh_not_shared_and_removed_after_a_passing_test() {
    let path = {
        let d = scratch("toolkit-self-test");
        std::fs::create_dir_all(d.join("a/b")).unwrap();
        std::fs::write(d.join("a/b/c.txt"), "x").unwrap();
        std::fs::write(d.join("top.txt"), "y").unwrap();
        assert_eq!(listing(&d), ["a/", "a/b/", "a/b/c.txt", "top.txt"]);
        assert_eq!(files_below(&d), ["a/b/c.txt", "top.txt"]);
        let twice = std::panic::catch_unwind(|| scratch("toolkit-self-test"));
        assert!(twice.is_err(), "a name in use is not handed out again");
        d.to_path_buf()
    };
    assert!(!path.exists(), "removed on drop");
    let again = scratch("toolkit-self-test");
    assert!(
        again.is_dir() && listing(&again).is_empty(),
        "fresh once dropped"
    );
}
