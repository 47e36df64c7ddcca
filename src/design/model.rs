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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::validation::coarse_prototype;
    use crate::fem::response::{Response, INTERPOLATION_SAFETY};

    /// At 50 random (g, I) points (log-uniform in g over the model's range, uniform in I over
    /// 2-100 % of its top current, a fixed seed) the model of `input` against a direct solve on
    /// the model's own mesh: the difference is within the point's interpolation bound (plus
    /// the Newton tolerance of the two solves compared) and the bound within its stated share
    /// of the tolerance. Returns the worst errors and the worst error / bound.
    fn random_points_within_the_interpolation_bound(input: &DesignInput) -> (f64, f64, f64) {
        let (model, _) = build(input, None, &|| {}).unwrap();
        assert!(model.stats.tolerance_met, "{:?}", model.stats);
        let p = model.problem().unwrap();
        let interp = model.interpolant();
        let tol = model.settings.tolerance;
        let (lo, hi) = model.gap_range_m();
        let imax = model.max_current_a();
        let mut seed = 12345u64;
        let mut u = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut worst_f, mut worst_l, mut worst_ratio) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..50 {
            let g = lo * (hi / lo).powf(u());
            let i = imax * (0.02 + 0.98 * u());
            let direct = p.solve(g, i).unwrap().solution.report;
            let ef = (model.force(g, i).unwrap().value / direct.force_n - 1.0).abs();
            let el = (model.flux_linkage(g, i).unwrap().value / direct.flux_linkage_wb - 1.0).abs();
            let (bf, bl) = interp.interpolation_estimate(g, i);
            let newton = 2e-6;
            assert!(
                ef <= bf + newton && el <= bl + newton,
                "({:.3} um, {i:.4} A): error {ef:.2e} / {el:.2e} against the bound {bf:.2e} / {bl:.2e}",
                g * 1e6
            );
            // within the tolerance on each of the two directions of the cell
            let share = INTERPOLATION_SAFETY * 2.0 * tol;
            assert!(bf <= share && bl <= share, "{bf} {bl} > {share}");
            worst_f = worst_f.max(ef);
            worst_l = worst_l.max(el);
            worst_ratio = worst_ratio
                .max(ef / bf.max(1e-300))
                .max(el / bl.max(1e-300));
        }
        eprintln!(
            "{}: worst interpolation error at 50 random points: force {worst_f:.2e}, flux \
             linkage {worst_l:.2e}; worst error / bound {worst_ratio:.2}; {} node + {} check solves",
            input.geometry.source, model.stats.node_solves, model.stats.check_solves
        );
        (worst_f, worst_l, worst_ratio)
    }

    #[test]
    fn the_model_is_within_its_interpolation_bound_of_direct_solves_at_random_points() {
        random_points_within_the_interpolation_bound(&coarse_prototype(3.0));
    }

    /// The same on the bundled files as shipped (adapted to their tolerance, quadratic
    /// elements): about 40 s in release, so not in the default run (`cargo test --release
    /// --lib bundled_models -- --ignored`).
    #[test]
    #[ignore]
    fn the_bundled_models_are_within_their_interpolation_bound_at_random_points() {
        for f in ["prototype.toml", "prototype-calibrated.toml"] {
            let path = format!("{}/geometries/{f}", env!("CARGO_MANIFEST_DIR"));
            let text = std::fs::read_to_string(&path).unwrap();
            let input = DesignInput::from_table(text.parse().unwrap(), &path).unwrap();
            random_points_within_the_interpolation_bound(&input);
        }
    }

    #[test]
    fn the_model_does_not_depend_on_the_thread_count() {
        let input = coarse_prototype(3.0);
        let on = |n: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
                .install(|| build(&input, None, &|| {}).unwrap().0)
        };
        let (a, b) = (on(1), on(2));
        assert_eq!(
            serde_json::to_string(&a.table).unwrap(),
            serde_json::to_string(&b.table).unwrap()
        );
        let (g, i) = (33.3e-6, 0.0777);
        assert_eq!(
            a.force(g, i).unwrap().value.to_bits(),
            b.force(g, i).unwrap().value.to_bits()
        );
    }
}
