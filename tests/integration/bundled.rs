//! The bundled geometries with their hand-tuned mesh. The files in `geometries/` adapt their
//! mesh (`mesh.refine = 6` gives the coarse start mesh, `mesh.target_error` the accuracy the
//! solver refines to); tests of the meshers, of the solver on a fixed mesh and of coarse
//! (`mesh_scale`, linear-element) design runs use the `[mesh]` sizes as written, i.e. the
//! file without those two keys and with `adapt = false` (a file without `target_error` adapts
//! to the default tolerance).

use std::path::{Path, PathBuf};
use stiffact::geometry::Geometry;

use super::util::root;

/// The text of `geometries/<name>` without its `refine` and `target_error` keys (whose
/// presence is asserted, so a change to the bundled files cannot silently skip this) and with
/// `adapt = false`: the `[mesh]` sizes as written are the mesh.
pub fn hand_tuned_text(name: &str) -> String {
    let text = std::fs::read_to_string(root().join("geometries").join(name)).unwrap();
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with("refine = ") && !l.starts_with("target_error = "))
        .collect();
    assert_eq!(
        text.lines().count() - kept.len(),
        2,
        "geometries/{name}: expected one refine and one target_error line"
    );
    let text = kept.join("\n") + "\n";
    assert_eq!(
        text.matches("\n[mesh]\n").count(),
        1,
        "geometries/{name}: one [mesh]"
    );
    text.replacen("\n[mesh]\n", "\n[mesh]\nadapt = false\n", 1)
}

/// [`hand_tuned_text`] parsed.
pub fn hand_tuned(name: &str) -> Geometry {
    Geometry::from_str(&hand_tuned_text(name), name).unwrap()
}

/// [`hand_tuned_text`] written to `dir/<name>` (for tests that run the binary); its path.
pub fn hand_tuned_file(name: &str, dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, hand_tuned_text(name)).unwrap();
    p
}

/// The prototype on its hand-tuned mesh, coarsened for fast design runs (`[design]`:
/// `mesh_scale = 2.5`, linear elements; the physics is the same) with `extra` appended,
/// written to `dir/prototype-coarse.toml`; its path.
pub fn coarse_prototype(dir: &Path, extra: &str) -> PathBuf {
    let text = hand_tuned_text("prototype.toml");
    let p = dir.join("prototype-coarse.toml");
    std::fs::write(
        &p,
        format!("{text}\n[design]\nmesh_scale = 2.5\nelement_order = \"linear\"\n{extra}"),
    )
    .unwrap();
    p
}
