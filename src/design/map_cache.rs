//! The magnetic map of a design, kept for the other points of a study that share its
//! magnetic inputs. A study that varies only mechanical, drive or servo values (spring arm
//! width, friction, controller) then runs the FEM sweep once, not once per point.
//!
//! The key is the whole magnetic input written out exactly: every region, material and B-H
//! point, the gap coordinate, the far-field and mesh controls, the solver settings, the build
//! gap and every gap and current of the sweep (Rust's `Debug` form prints each f64 in its
//! shortest round-trip form, so two keys are equal only when every number is bitwise equal).
//! Nothing outside the key reaches the FEM stage (`fem` reads no other part of the file), so a
//! stale map cannot be used; a map computed again from the same key is bitwise the same (the
//! sweep does not depend on the thread count), so reuse changes no number.

use crate::fem::{FemSettings, SweepResult};
use crate::geometry::{Geometry, MeshMethod};
use crate::mesh::MeshQuality;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// What a design's magnetic stage produces, for reuse.
#[derive(Debug, Clone)]
pub struct MagneticStage {
    /// Quality of the mesh of the sweep.
    pub mesh_quality: MeshQuality,
    /// The mesher that built it.
    pub mesh_method: MeshMethod,
    /// The gap x current sweep.
    pub magnetics: SweepResult,
}

/// Most maps kept at once (a study that varies a magnetic value misses every time; each map is
/// a few hundred kB).
pub const MAX_ENTRIES: usize = 64;

static CACHE: Mutex<Option<HashMap<String, Arc<MagneticStage>>>> = Mutex::new(None);

/// The key of the magnetic stage of `geom` solved with `settings`, meshed at `build_gap_m`,
/// quality reported at `rest_gap_m`, swept over `gaps_m` x `currents_a`.
pub fn key(
    geom: &Geometry,
    settings: &FemSettings,
    build_gap_m: f64,
    rest_gap_m: f64,
    gaps_m: &[f64],
    currents_a: &[f64],
) -> String {
    format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
        geom.regions,
        geom.materials,
        geom.gap,
        geom.outer,
        geom.mesh,
        settings,
        build_gap_m,
        rest_gap_m,
        gaps_m,
        currents_a
    )
}

/// The stage stored under `key`, if any.
pub fn get(key: &str) -> Option<Arc<MagneticStage>> {
    let guard = CACHE.lock().ok()?;
    guard.as_ref()?.get(key).cloned()
}

/// Stores `stage` under `key` (unless the cache is full).
pub fn put(key: String, stage: MagneticStage) {
    if let Ok(mut guard) = CACHE.lock() {
        let map = guard.get_or_insert_with(HashMap::new);
        if map.len() < MAX_ENTRIES {
            map.entry(key).or_insert_with(|| Arc::new(stage));
        }
    }
}
