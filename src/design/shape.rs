//! The numeric values of a design file that shape the magnetic problem, as parameters for
//! sensitivities and optimisation: their enumeration by file path ([`super::params`]'s dotted
//! paths), the node velocity field of each on a given mesh, the linear validity constraints
//! derived from the file, a check that refuses an invalid trial point, and the size quantities
//! (height, outer diameter, magnetic volume) with their exact derivatives.
//!
//! # Parameters
//! - every coordinate of a region (`region.NAME.rect.K`, `region.NAME.polygon.I.J`; of a gap
//!   coordinate `"3.2 + g"` its constant), in mm;
//! - every fillet radius (`region.NAME.fillets.I.radius_mm`), in mm;
//! - the gap (`gap.nominal_um`, um): the sensitivities are taken at the nominal gap, and its
//!   velocity field is the mesh's own gap morph (`Mesh::gap_velocity`);
//! - the turns of each coil (`region.NAME.coil.turns`);
//! - `materials.NAME.mu_r` where the file gives it, and for a B-H material the factor k on its
//!   permeability (`materials.NAME.permeability_factor`, not a file key: H(B)/k, nominal 1).
//!
//! Values that coincide and share a boundary (the shaft's radius and the plate's bore, a corner
//! two regions share) cannot move alone on a fixed topology: such a value is grouped with the
//! values it is tied to (the smallest set of same-valued coordinates on the same axis that
//! moves without tearing the mesh) and the group is one parameter, all its values moved by the
//! same amount. A value that no such group frees (an edge on the axis) is listed as fixed,
//! with the reason.
//!
//! # Vertex velocities
//! A coordinate's effect on every region polygon (fillet arcs included) is the central
//! difference of the geometry's own validated polygons with the value moved by +-h (h = 1e-5
//! of the value, at least 1e-7 mm): exact for straight edges to rounding (~1e-10 relative) and
//! to ~1e-10 for the arcs. [`crate::mesh::velocity`] turns it into the node field.

use toml::Table;

use super::params;
use super::DesignError;
use crate::fem::sensitivity::{Derivatives, MagneticSensitivity};
use crate::geometry::Geometry;
use crate::materials::MagneticLaw;
use crate::mesh::velocity::ParameterMorph;
use crate::mesh::Mesh;

/// Why a trial point of the parameters is refused.
#[derive(Debug, Clone, thiserror::Error)]
pub enum InvalidPoint {
    /// Wrong number of values, a non-finite one, or a value that cannot be set.
    #[error("parameters: {0}")]
    Values(String),
    /// The moved file does not validate (regions overlap, a gap closes, a coil leaves its
    /// window, a fillet does not fit): the geometry's own message.
    #[error("invalid geometry: {0}")]
    Geometry(String),
    /// A linear validity constraint is violated (by `slack` mm).
    #[error("{what}: violated by {slack:.3e} mm")]
    Constraint {
        /// The constraint, in words.
        what: String,
        /// Its slack (negative), mm.
        slack: f64,
    },
}

/// What kind of value a parameter is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum ParamKind {
    /// A region coordinate, mm.
    Coordinate,
    /// A fillet radius, mm.
    FilletRadius,
    /// The nominal gap, um.
    Gap,
    /// Turns of a coil.
    Turns,
    /// A linear material's relative permeability.
    MuR,
    /// The factor on a B-H material's permeability (not a file key; nominal 1).
    PermeabilityFactor,
}

/// One parameter: the file values it moves (together, by the same amount).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ShapeParameter {
    /// The file paths moved together (one unless the values are tied).
    pub paths: Vec<String>,
    /// Its value, in `unit`.
    pub value: f64,
    /// Unit of the value ("mm", "um", "turns", "").
    pub unit: &'static str,
    /// The kind of value.
    pub kind: ParamKind,
}

impl ShapeParameter {
    /// The name shown: the paths joined by " = ".
    pub fn name(&self) -> String {
        self.paths.join(" = ")
    }
}

/// How a parameter enters the magnetic problem on the mesh.
#[derive(Debug, Clone)]
pub enum Effect {
    /// Moves the nodes: velocity per node, m per unit.
    Nodes(Vec<[f64; 2]>),
    /// Scales the permeability of these mesh regions; `per_unit` converts d/dk to d/d(value).
    Permeability {
        /// Mesh region indices.
        regions: Vec<usize>,
        /// dk / d(value): 1 for the factor, 1/mu_r for mu_r.
        per_unit: f64,
    },
    /// The turns of coil number `coil` of the magnetic model.
    Turns {
        /// Index into the model's coils.
        coil: usize,
    },
}

/// A file value that is not a parameter on this mesh, and why.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FixedValue {
    /// The file path.
    pub path: String,
    /// Why it cannot move on a fixed topology.
    pub reason: String,
}

/// The parameters of a design on one mesh (see the module docs).
pub struct ParameterSet {
    /// The parameters.
    pub params: Vec<ShapeParameter>,
    /// How each enters the problem (same order).
    pub effects: Vec<Effect>,
    /// Per parameter: its polygon vertex velocities at the nominal gap (m per unit; empty for
    /// non-geometric parameters), for the size quantities and the constraints.
    pub vertex_velocity: Vec<Polygons>,
    /// File values that cannot move alone or in a group, with the reason.
    pub fixed: Vec<FixedValue>,
    base: Geometry,
}

/// Per region, per polygon vertex: a point or a velocity (r, z).
pub type Polygons = Vec<Vec<[f64; 2]>>;

/// The region polygons of `geom` at gap `gap_m`, m.
pub fn polygons(geom: &Geometry, gap_m: f64) -> Polygons {
    geom.regions
        .iter()
        .map(|r| r.shape.polygon_at(gap_m))
        .collect()
}

fn err(geom: &Geometry, path: &str, problem: impl Into<String>) -> DesignError {
    DesignError::Parameter {
        file: geom.source.clone(),
        path: path.to_string(),
        problem: problem.into(),
    }
}

/// `geom` with the values at `paths` moved by `delta` (file units), re-validated.
pub fn moved(geom: &Geometry, paths: &[String], delta: f64) -> Result<Geometry, DesignError> {
    let mut raw: Table = geom.raw.clone();
    for p in paths {
        let v = params::get(&raw, p, &geom.source)?;
        params::set(&mut raw, p, v + delta, &geom.source)?;
    }
    Geometry::from_table(raw, &geom.source)
        .map_err(|e| err(geom, &paths.join(" = "), e.to_string()))
}

/// Central-difference vertex velocities of the values `paths` moved together: at gap `gap_m`
/// and at the (possibly moved) nominal gap. Err: why they cannot move (invalid either way, or
/// a change of the number of fillet segments).
fn vertex_velocity(
    geom: &Geometry,
    paths: &[String],
    gap_m: f64,
) -> Result<(Polygons, Polygons), String> {
    let v0 = params::get(&geom.raw, &paths[0], &geom.source).map_err(|e| e.to_string())?;
    let h = (1e-5 * v0.abs()).max(1e-7);
    let plus = moved(geom, paths, h).map_err(|e| format!("moved up: {e}"))?;
    let minus = moved(geom, paths, -h).map_err(|e| format!("moved down: {e}"))?;
    let diff = |a: Polygons, b: Polygons| -> Result<_, String> {
        a.iter()
            .zip(&b)
            .map(|(p, q)| {
                if p.len() != q.len() {
                    return Err("it changes the number of vertices of a region (fillet \
                                segments)"
                        .to_string());
                }
                Ok(p.iter()
                    .zip(q)
                    .map(|(x, y)| [(x[0] - y[0]) / (2.0 * h), (x[1] - y[1]) / (2.0 * h)])
                    .collect())
            })
            .collect()
    };
    let at_gap = diff(polygons(&plus, gap_m), polygons(&minus, gap_m))?;
    let nominal = diff(
        polygons(&plus, plus.gap.nominal_m),
        polygons(&minus, minus.gap.nominal_m),
    )?;
    Ok((at_gap, nominal))
}

/// (path, kind, unit) of every candidate value of the file, in file order.
fn candidates(geom: &Geometry) -> Vec<(String, ParamKind, &'static str)> {
    let mut out = Vec::new();
    let regions = geom.raw.get("region").and_then(|v| v.as_array());
    for reg in regions.into_iter().flatten() {
        let Some(name) = reg.get("name").and_then(|v| v.as_str()) else {
            continue;
        };
        if let Some(rect) = reg.get("rect").and_then(|v| v.as_array()) {
            for k in 0..rect.len() {
                out.push((
                    format!("region.{name}.rect.{k}"),
                    ParamKind::Coordinate,
                    "mm",
                ));
            }
        }
        if let Some(poly) = reg.get("polygon").and_then(|v| v.as_array()) {
            for (i, p) in poly.iter().enumerate() {
                for j in 0..p.as_array().map_or(0, Vec::len) {
                    let path = format!("region.{name}.polygon.{i}.{j}");
                    out.push((path, ParamKind::Coordinate, "mm"));
                }
            }
        }
        if let Some(f) = reg.get("fillets").and_then(|v| v.as_array()) {
            for i in 0..f.len() {
                let path = format!("region.{name}.fillets.{i}.radius_mm");
                out.push((path, ParamKind::FilletRadius, "mm"));
            }
        }
    }
    out
}

/// The axis ("r" or "z") and the gap term of a coordinate path, for finding its ties.
fn axis_key(geom: &Geometry, path: &str) -> Option<(char, String)> {
    let parts: Vec<&str> = path.split('.').collect();
    let axis = match parts.as_slice() {
        [_, _, "rect", k] => match *k {
            "0" | "1" => 'r',
            _ => 'z',
        },
        [_, _, "polygon", _, j] => {
            if *j == "0" {
                'r'
            } else {
                'z'
            }
        }
        _ => return None,
    };
    let text = walk_text(&geom.raw, path)?;
    let gterm = params::split_coordinate(&text)
        .map(|(_, g)| g)
        .unwrap_or_default();
    Some((axis, gterm))
}

/// The TOML text of the value at `path` (a string as written, a number printed).
fn walk_text(raw: &Table, path: &str) -> Option<String> {
    let mut keys = path.split('.');
    let mut cur = raw.get(keys.next()?)?;
    for key in keys {
        cur = match cur {
            toml::Value::Table(t) => t.get(key)?,
            toml::Value::Array(items) => match key.parse::<usize>() {
                Ok(i) => items.get(i)?,
                Err(_) => items
                    .iter()
                    .find(|it| it.get("name").and_then(|n| n.as_str()) == Some(key))?,
            },
            _ => return None,
        };
    }
    Some(match cur {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    })
}

impl ParameterSet {
    /// The parameters of `geom` on `mesh` (a mesh of `geom` at its nominal gap), with ties
    /// grouped and the values that cannot move listed in [`ParameterSet::fixed`].
    pub fn enumerate(geom: &Geometry, mesh: &Mesh) -> Result<ParameterSet, DesignError> {
        let gap_m = mesh.gap_m;
        let morph = ParameterMorph::new(mesh, &polygons(geom, gap_m))
            .map_err(|e| err(geom, "(mesh)", e.to_string()))?;
        let mut set = ParameterSet {
            params: Vec::new(),
            effects: Vec::new(),
            vertex_velocity: Vec::new(),
            fixed: Vec::new(),
            base: geom.clone(),
        };
        let cands = candidates(geom);
        let mut used = vec![false; cands.len()];
        for i in 0..cands.len() {
            if used[i] {
                continue;
            }
            let (path, kind, unit) = cands[i].clone();
            let try_group = |paths: &[String]| -> Result<_, String> {
                let (at_gap, nominal) = vertex_velocity(geom, paths, gap_m)?;
                let v = morph.velocity(&at_gap).map_err(|e| e.to_string())?;
                Ok((v, nominal))
            };
            let single = vec![path.clone()];
            let found = match try_group(&single) {
                Ok(x) => Ok((single, x)),
                Err(why) => tied_group(geom, &cands, &used, i, &try_group).ok_or(why),
            };
            match found {
                Ok((paths, (v, nominal))) => {
                    for p in &paths {
                        if let Some(k) = cands.iter().position(|c| &c.0 == p) {
                            used[k] = true;
                        }
                    }
                    let value = params::get(&geom.raw, &paths[0], &geom.source)?;
                    set.params.push(ShapeParameter {
                        paths,
                        value,
                        unit,
                        kind,
                    });
                    set.effects.push(Effect::Nodes(v));
                    set.vertex_velocity.push(nominal);
                }
                Err(reason) => set.fixed.push(FixedValue { path, reason }),
            }
        }
        set.push_gap(geom, mesh)?;
        set.push_turns_and_materials(geom, mesh)?;
        Ok(set)
    }

    fn push_gap(&mut self, geom: &Geometry, mesh: &Mesh) -> Result<(), DesignError> {
        let path = "gap.nominal_um".to_string();
        let (_, nominal) = vertex_velocity(geom, std::slice::from_ref(&path), mesh.gap_m)
            .map_err(|e| err(geom, &path, e))?;
        self.params.push(ShapeParameter {
            paths: vec![path],
            value: geom.gap.nominal_m * 1e6,
            unit: "um",
            kind: ParamKind::Gap,
        });
        let v = mesh.gap_velocity.iter().map(|&g| [0.0, g * 1e-6]).collect();
        self.effects.push(Effect::Nodes(v));
        self.vertex_velocity.push(nominal);
        Ok(())
    }

    fn push_turns_and_materials(
        &mut self,
        geom: &Geometry,
        mesh: &Mesh,
    ) -> Result<(), DesignError> {
        let mut coil = 0;
        for name in &mesh.region_names {
            if let Some(reg) = geom.region(name) {
                if let Some(c) = &reg.coil {
                    self.params.push(ShapeParameter {
                        paths: vec![format!("region.{name}.coil.turns")],
                        value: c.turns,
                        unit: "turns",
                        kind: ParamKind::Turns,
                    });
                    self.effects.push(Effect::Turns { coil });
                    self.vertex_velocity.push(Vec::new());
                    coil += 1;
                }
            }
        }
        let mut seen: Vec<String> = Vec::new();
        for reg in &geom.regions {
            if seen.contains(&reg.material) {
                continue;
            }
            seen.push(reg.material.clone());
            let regions: Vec<usize> = mesh
                .region_names
                .iter()
                .enumerate()
                .filter(|(_, n)| geom.region(n).is_some_and(|r| r.material == reg.material))
                .map(|(k, _)| k)
                .collect();
            let mat = geom
                .materials
                .get(&reg.material)
                .map_err(|e| err(geom, "materials", e.to_string()))?;
            let mu_path = format!("materials.{}.mu_r", reg.material);
            let (path, value, kind, per_unit) = match &mat.magnetic {
                MagneticLaw::Nonlinear(_) => (
                    format!("materials.{}.permeability_factor", reg.material),
                    1.0,
                    ParamKind::PermeabilityFactor,
                    1.0,
                ),
                MagneticLaw::Linear { mu_r } if params::get(&geom.raw, &mu_path, "").is_ok() => {
                    (mu_path, *mu_r, ParamKind::MuR, 1.0 / mu_r)
                }
                MagneticLaw::Linear { .. } => continue,
            };
            self.params.push(ShapeParameter {
                paths: vec![path],
                value,
                unit: "",
                kind,
            });
            self.effects
                .push(Effect::Permeability { regions, per_unit });
            self.vertex_velocity.push(Vec::new());
        }
        Ok(())
    }

    /// The derivatives of force, flux linkage and inductance with respect to every parameter
    /// (per unit of its value), from the sensitivities of a solve on the mesh the set was
    /// enumerated on.
    pub fn derivatives(&self, s: &MagneticSensitivity) -> Result<Vec<Derivatives>, DesignError> {
        self.effects
            .iter()
            .zip(&self.params)
            .map(|(e, p)| match e {
                Effect::Nodes(v) => s.along(v, None).map_err(|e| DesignError::Stage {
                    stage: "sensitivities".into(),
                    problem: format!("{}: {e}", p.name()),
                }),
                Effect::Permeability { regions, per_unit } => {
                    let d = s.permeability(regions);
                    Ok(Derivatives {
                        force_n: d.force_n * per_unit,
                        flux_linkage_wb: d.flux_linkage_wb * per_unit,
                        incremental_inductance_h: d.incremental_inductance_h * per_unit,
                    })
                }
                Effect::Turns { coil } => Ok(s.turns(*coil)),
            })
            .collect()
    }

    /// The geometry the set was enumerated from.
    pub fn geometry(&self) -> &Geometry {
        &self.base
    }
}

/// The smallest group of same-axis, same-valued coordinates with candidate `i` that moves
/// without tearing: all of them first, then members dropped one at a time while it still
/// moves. None when even all of them together cannot move.
#[allow(clippy::type_complexity)]
fn tied_group<T>(
    geom: &Geometry,
    cands: &[(String, ParamKind, &'static str)],
    used: &[bool],
    i: usize,
    try_group: &dyn Fn(&[String]) -> Result<T, String>,
) -> Option<(Vec<String>, T)> {
    let key = axis_key(geom, &cands[i].0)?;
    let value = params::get(&geom.raw, &cands[i].0, "").ok()?;
    let tol = 1e-9 * (1.0 + value.abs());
    let mut group: Vec<String> = vec![cands[i].0.clone()];
    for (k, c) in cands.iter().enumerate() {
        if k == i || used[k] || c.1 != ParamKind::Coordinate {
            continue;
        }
        let same = axis_key(geom, &c.0).as_ref() == Some(&key)
            && params::get(&geom.raw, &c.0, "").is_ok_and(|v| (v - value).abs() <= tol);
        if same {
            group.push(c.0.clone());
        }
    }
    if group.len() == 1 {
        return None;
    }
    let mut best = try_group(&group).ok()?;
    let mut k = 1;
    while k < group.len() {
        let mut fewer = group.clone();
        fewer.remove(k);
        match try_group(&fewer) {
            Ok(x) => {
                group = fewer;
                best = x;
            }
            Err(_) => k += 1,
        }
    }
    Some((group, best))
}

#[cfg(test)]
#[path = "shape_tests.rs"]
mod tests;
