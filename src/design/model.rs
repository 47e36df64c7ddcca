//! The one magnetic model of a design input ([`crate::fem::response::MagneticResponse`]): its
//! domain from the file, its mesh, and a cache a study owns so that points with equal magnetic
//! inputs share one model.
//!
//! The domain is a function of the file alone: gaps from the contact gap (rest gap minus
//! `contact.clearance_um`) to a round value 10-25 % above the rest gap, with the `[design]`
//! sweep gaps; currents from 0 to a round value 25-50 % above the largest current the drive
//! needs (the steady current V / R, `drive.contact_current_a`, `drive.sine_amplitude_a`), with
//! the `[design]` sweep currents. The rest gap, the contact gap, the contact and steady
//! currents and I = 0 are nodes. Every command builds the model with [`build`] (or, when it
//! needs only solves at exact points, its mesh with [`problem`]), so no command depends on which
//! others ran or what they asked.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::input::DesignInput;
use crate::fem::response::{round_between, Domain, MagneticResponse, ResponseSettings};
use crate::fem::{FemSettings, Problem};

/// Interpolation tolerance of a file with `mesh.adapt = false` (relative; every other file's
/// model is sampled to its mesh tolerance, `mesh.target_error`, the default or `--tolerance`).
pub const DEFAULT_INTERPOLATION_TOLERANCE: f64 = 5e-4;

/// The FEM settings of a design's model: element order and start-mesh factor from `[design]`.
pub fn fem_settings(input: &DesignInput) -> FemSettings {
    FemSettings {
        order: input.design.order,
        mesh_scale: input.design.mesh_scale,
        ..FemSettings::default()
    }
}

/// The domain of the model of `input` (see the module docs).
pub fn domain(input: &DesignInput) -> Result<Domain, crate::Error> {
    let m = &input.mechanics;
    let g0 = m.contact.gap_m;
    let gc = g0 - m.contact.clearance_m;
    let d = &m.drive;
    let steady = d.supply_voltage_v / d.total_resistance_ohm();
    let need = steady
        .max(d.contact_current_a)
        .max(d.sine_amplitude_a.unwrap_or(0.0));
    let mut gaps = vec![gc, g0, round_between(1.1 * g0, 1.25 * g0, 1.1 * g0, -6)];
    gaps.extend(input.design.sweep_gaps_m.iter().flatten());
    let mut currents = vec![
        steady,
        d.contact_current_a,
        round_between(1.25 * need, 1.5 * need, 1.25 * need, 0),
    ];
    currents.extend(d.sine_amplitude_a);
    currents.extend(input.design.sweep_currents_a.iter().flatten());
    for &g in &gaps {
        input.geometry.check_gap(g)?;
    }
    Domain::new(&gaps, &currents).map_err(|e| {
        crate::Error::Design(super::DesignError::Stage {
            stage: "magnetic model".into(),
            problem: format!("{}: {e}", input.geometry.source),
        })
    })
}

/// The sampling settings of the model of `input`: the interpolation tolerance is the mesh
/// tolerance (`mesh.target_error`, [`crate::geometry::DEFAULT_TARGET_ERROR`] when the file has
/// none, `--tolerance` when given: the share of the accuracy the discretisation gets), else
/// ([`crate::geometry::MeshControls::target_error`] `None`, `mesh.adapt = false`)
/// [`DEFAULT_INTERPOLATION_TOLERANCE`].
pub fn response_settings(input: &DesignInput) -> ResponseSettings {
    ResponseSettings::with_tolerance(
        input
            .geometry
            .mesh
            .target_error
            .unwrap_or(DEFAULT_INTERPOLATION_TOLERANCE),
    )
}

/// The mesh and engine the model of `input` is solved on (adapted over the domain's starting
/// nodes when the file asks for adaptation): a direct solve on it at a node of the model gives
/// the model's value there (to Newton's tolerance, a share of the target below 1e-6).
pub fn problem(input: &DesignInput) -> Result<Problem, crate::Error> {
    problem_covering(input, &fem_settings(input), &[], &[])
}

/// The mesh for solves at `gaps_m` x `currents_a` with `settings`: the model's mesh
/// ([`problem`]) when the settings are the model's and every point lies in its domain; else the
/// mesh adapted over the domain's starting nodes and those points (a request outside the
/// model's domain, or other solver settings, is another problem).
pub fn problem_covering(
    input: &DesignInput,
    settings: &FemSettings,
    gaps_m: &[f64],
    currents_a: &[f64],
) -> Result<Problem, crate::Error> {
    let domain = domain(input)?;
    let (mut gaps, mut currents) = domain.start_nodes();
    let (lo, hi) = domain.gap_range_m();
    let inside = gaps_m.iter().all(|g| *g >= lo && *g <= hi)
        && currents_a.iter().all(|i| i.abs() <= domain.max_current_a());
    if !inside {
        gaps.extend(gaps_m);
        currents.extend(currents_a.iter().map(|i| i.abs()));
    }
    Ok(Problem::for_range(
        &input.geometry,
        settings,
        &gaps,
        &currents,
    )?)
}

/// The model of `input`: from `cache` when it holds one for the same magnetic inputs (then
/// the flag is true), else built (and stored there). `on_solve` is called after every solve.
pub fn build(
    input: &DesignInput,
    cache: Option<&ModelCache>,
    on_solve: &(dyn Fn() + Sync),
) -> Result<(Arc<MagneticResponse>, bool), crate::Error> {
    let key = cache.map(|_| key(input)).transpose()?;
    if let (Some(c), Some(k)) = (cache, key.as_deref()) {
        if let Some(m) = c.get(k) {
            return Ok((m, true));
        }
    }
    let domain = domain(input)?;
    let p = problem(input)?;
    let model = Arc::new(MagneticResponse::build(
        p,
        &domain,
        &response_settings(input),
        on_solve,
    )?);
    if let (Some(c), Some(k)) = (cache, key) {
        c.put(k, model.clone());
    }
    Ok((model, false))
}

/// The cache key of the model of `input`: every magnetic input written out exactly (regions,
/// materials and B-H points, gap coordinate, far field, mesh controls, FEM settings, domain and
/// sampling settings; Rust's `Debug` prints each f64 in its shortest round-trip form, so two
/// keys are equal only when every number is bitwise equal). Nothing outside the key reaches
/// the model, so a stale model cannot be used; a model built again from the same key is
/// bitwise the same (the sampling does not depend on the thread count).
pub fn key(input: &DesignInput) -> Result<String, crate::Error> {
    let g = &input.geometry;
    Ok(format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
        g.regions,
        g.materials,
        g.gap,
        g.outer,
        g.mesh,
        fem_settings(input),
        domain(input)?,
        response_settings(input)
    ))
}

/// Most models a [`ModelCache`] keeps (a study that varies a magnetic value misses every time).
pub const MAX_ENTRIES: usize = 64;

/// Models by key ([`key`]), owned by the study that shares them between its points.
#[derive(Default)]
pub struct ModelCache {
    entries: Mutex<HashMap<String, Arc<MagneticResponse>>>,
}

impl ModelCache {
    /// An empty cache.
    pub fn new() -> ModelCache {
        ModelCache::default()
    }

    /// The model stored under `key`, if any.
    pub fn get(&self, key: &str) -> Option<Arc<MagneticResponse>> {
        self.entries.lock().ok()?.get(key).cloned()
    }

    /// Stores `model` under `key` (unless the cache is full).
    pub fn put(&self, key: String, model: Arc<MagneticResponse>) {
        if let Ok(mut map) = self.entries.lock() {
            if map.len() < MAX_ENTRIES {
                map.entry(key).or_insert(model);
            }
        }
    }

    /// Models stored.
    pub fn len(&self) -> usize {
        self.entries.lock().map_or(0, |m| m.len())
    }

    /// True when nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
