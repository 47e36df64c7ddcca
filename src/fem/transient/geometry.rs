//! The transient of a geometry file: mesh, conductivities from the materials and the `eddy`
//! flags; the plate and the circuit are given by the caller (the mechanics stage builds them
//! from the file's mechanics sections, the same values its static-map dynamics use, so the two
//! operating times compare).

use serde::Serialize;

use super::adapt::SpaceControl;
use super::drive::Excitation;
use super::plate::Plate;
use super::problem::{MeshMotion, SnapshotRequest, TransientProblem};
use super::record::TransientResult;
use super::settings::TransientSettings;
use super::solver::{run_controlled, Controlled};
use crate::fem::problem::{build_mesh, engine_for, FemSettings};
use crate::fem::FemError;
use crate::geometry::Geometry;
use crate::mesh::Mesh;

/// Settings of a geometry-level transient.
#[derive(Debug, Clone)]
pub struct GeometryTransientSettings {
    /// Element order, mesh scale and Newton settings of the field solves.
    pub fem: FemSettings,
    /// Time span, scheme and step control.
    pub transient: TransientSettings,
    /// How the coil is driven (current or voltage).
    pub excitation: Excitation,
    /// Gap of the held plate, m; `None`: the file's nominal gap. (A moving plate starts at its
    /// own `gap0_m`.)
    pub gap_m: Option<f64>,
    /// The moving plate, from rest at its `gap0_m`; `None`: the plate is held at `gap_m`.
    pub plate: Option<Plate>,
    /// false: every conductivity 0 (the magnetostatic model driven through the circuit, for
    /// comparison).
    pub eddy: bool,
    /// Some(tolerance): the mesh of `fem` is the start mesh, refined during the run until the
    /// bound on the relative error of current, flux linkage and force is within the
    /// tolerance's spatial share at every check ([`super::adapt`]), and the steps' rtol is at
    /// most the time share's ([`super::adapt::time_rtol`]); None: the run stays on that mesh.
    pub tolerance: Option<f64>,
}

/// The run and what it was run with.
#[derive(Debug, Clone, Serialize)]
pub struct GeometryTransient {
    /// Time series, events and energy account of the run.
    pub result: TransientResult,
    /// The plate (mass, spring, damping, start gap, clearance) when it moved.
    pub plate: Option<Plate>,
    /// Conductivity per region, S/m, as used.
    pub conductivity_s_per_m: Vec<(String, f64)>,
    /// Nodes of the mesh (the final mesh of an error-controlled run).
    pub nodes: usize,
    /// Unknowns of the field problem (on that mesh).
    pub unknowns: usize,
    /// Gap the mesh was built at (then morphed), m.
    pub build_gap_m: f64,
    /// Wall time of the run, s.
    pub elapsed_s: f64,
}

/// Conductivity (S/m) of each mesh region: 1 / resistivity for materials with a resistivity,
/// 0 for air, coils (stranded) and regions with `eddy = false`.
pub fn conductivities(geom: &Geometry, mesh: &Mesh) -> Result<Vec<f64>, FemError> {
    mesh.region_names
        .iter()
        .map(|name| match geom.region(name) {
            Some(reg) => {
                let mat = geom.materials.get(&reg.material)?;
                let rho = mat.resistivity;
                if reg.coil.is_some() || !reg.eddy || rho <= 0.0 {
                    Ok(0.0)
                } else if rho.is_finite() {
                    Ok(1.0 / rho)
                } else {
                    Err(FemError::Region {
                        region: name.clone(),
                        problem: format!("resistivity {rho} ohm m is not finite"),
                    })
                }
            }
            None => Ok(0.0),
        })
        .collect()
}

/// Runs the transient of `geom`. The moving run's mesh is built at the geometric mean of the
/// start and contact gaps and morphed (its gap layers are then at most sqrt(g0 / g_contact)
/// too thick or too thin).
pub fn run_geometry(
    geom: &Geometry,
    s: &GeometryTransientSettings,
) -> Result<GeometryTransient, FemError> {
    run_geometry_with(geom, s, &SnapshotRequest::default())
}

/// [`run_geometry`], keeping the eddy-current density fields of `snapshots`
/// (`result.snapshots`).
pub fn run_geometry_with(
    geom: &Geometry,
    s: &GeometryTransientSettings,
    snapshots: &SnapshotRequest,
) -> Result<GeometryTransient, FemError> {
    run_on(geom, &transient_mesh(geom, s)?, s, snapshots)
}

/// The mesh and engine of a geometry-level transient (several runs with the same `fem`, gap
/// and plate settings, e.g. with and without eddy currents, can share one).
pub struct TransientMesh {
    /// The mesh, morphed to the plate's gap at each step.
    pub morph: crate::mesh::MorphableMesh,
    /// Numbering, model and symbolic factorization on the mesh's topology.
    pub engine: crate::fem::Engine,
    /// Gap the mesh was built at, m.
    pub build_gap_m: f64,
}

/// The start gap and the plate of `s`: the moving plate's rest gap, else the held gap (default
/// the file's nominal gap).
fn start_gap_and_plate(geom: &Geometry, s: &GeometryTransientSettings) -> (f64, Option<Plate>) {
    match s.plate {
        Some(p) => (p.gap0_m, Some(p)),
        None => (s.gap_m.unwrap_or(geom.gap.nominal_m), None),
    }
}

/// Meshes `geom` for the transient `s`: at the start gap when held, else at the geometric mean
/// of the start and contact gaps.
pub fn transient_mesh(
    geom: &Geometry,
    s: &GeometryTransientSettings,
) -> Result<TransientMesh, FemError> {
    let (g0, plate) = start_gap_and_plate(geom, s);
    let build_gap = match &plate {
        Some(p) => (g0 * (g0 - p.clearance_m)).sqrt(),
        None => g0,
    };
    let morph = build_mesh(geom, &s.fem, build_gap)?;
    let engine = engine_for(geom, &morph, &s.fem)?;
    Ok(TransientMesh {
        morph,
        engine,
        build_gap_m: build_gap,
    })
}

/// [`run_geometry_with`] on a mesh from [`transient_mesh`] built with the same `fem`, gap and
/// plate settings.
pub fn run_on(
    geom: &Geometry,
    tm: &TransientMesh,
    s: &GeometryTransientSettings,
    snapshots: &SnapshotRequest,
) -> Result<GeometryTransient, FemError> {
    let t0 = std::time::Instant::now();
    let (g0, plate) = start_gap_and_plate(geom, s);
    let (morph, eng, build_gap) = (&tm.morph, &tm.engine, tm.build_gap_m);
    let mut sigma = conductivities(geom, &morph.base)?;
    // A conductor moving with the plate must keep its shape (every vertex moves with g): its
    // material then moves rigidly at dg/dt, whatever its interior nodes do.
    for (k, name) in morph.base.region_names.iter().enumerate() {
        if let Some(reg) = geom.region(name) {
            let rigid = reg.shape.vertices().iter().all(|v| v[1].gap_factor == 1.0);
            if reg.moving && sigma[k] > 0.0 && s.eddy && plate.is_some() && !rigid {
                return Err(FemError::Region {
                    region: name.clone(),
                    problem: "a conducting region that changes shape with the gap has no rigid \
                              motion for its eddy currents; set eddy = false for it or make all \
                              its z coordinates move with g"
                        .into(),
                });
            }
        }
    }
    if !s.eddy {
        sigma.iter_mut().for_each(|x| *x = 0.0);
    }
    let fixed_mesh;
    let mesh = match plate {
        Some(p) => MeshMotion::Moving { morph, plate: p },
        None => {
            fixed_mesh = morph.at_gap(g0)?;
            MeshMotion::Fixed(&fixed_mesh)
        }
    };
    let problem = TransientProblem {
        engine: eng,
        mesh,
        sigma_s_per_m: sigma.clone(),
        excitation: s.excitation.clone(),
        region_motion: morph
            .base
            .region_names
            .iter()
            .map(|n| match geom.region(n) {
                Some(r) if r.moving => 1.0,
                _ => 0.0,
            })
            .collect(),
        probe_nodes: Vec::new(),
        snapshots: snapshots.clone(),
    };
    let engine_for = |m: &Mesh| crate::fem::problem::engine_for_mesh(geom, m, &s.fem);
    let controlled = s.tolerance.map(|tolerance| Controlled {
        control: SpaceControl {
            tolerance,
            max_nodes: geom.mesh.max_nodes / 2,
        },
        engine_for: &engine_for,
    });
    let result = run_controlled(&problem, &s.transient, controlled.as_ref())?;
    let (nodes, unknowns) = match &result.space {
        Some(r) => (r.final_nodes, r.final_unknowns),
        None => (eng.topo.n_nodes, eng.topo.n_dof),
    };
    Ok(GeometryTransient {
        result,
        plate,
        conductivity_s_per_m: morph.base.region_names.iter().cloned().zip(sigma).collect(),
        nodes,
        unknowns,
        build_gap_m: build_gap,
        elapsed_s: t0.elapsed().as_secs_f64(),
    })
}
