//! Derived size quantities of a design and their exact derivatives with respect to the
//! parameters of [`super::shape`], and the linear validity constraints an optimiser keeps.
//!
//! # Size (at the nominal gap, over every region of the file)
//! - `actuator_height_mm`: highest minus lowest z of any region vertex;
//! - `actuator_outer_diameter_mm`: twice the largest r;
//! - `magnet_volume_mm3`: the volume of revolution of the regions of magnetic material (a B-H
//!   curve or mu_r != 1: the electromagnet's iron, yoke, bobbin and plate), by Pappus,
//!   V = 2 pi sum_i (r_i + r_{i+1}) (r_i z_{i+1} - r_{i+1} z_i) / 6 over each polygon;
//! - `coil_fill_factor` (dimensionless): the copper fill of the winding, N pi d^2 / 4 over the
//!   coil region's polygon area in the r-z plane (shoelace formula), with d the file's
//!   `wire_diameter_mm` read as the bare copper diameter (the enamel is not copper: it is part
//!   of what the window holds, so an enamelled coil reaches less than the bare-wire packing
//!   limit [`crate::limits::geometry::ROUND_WIRE_FILL_MAX`]); the largest over the coils that
//!   give a wire diameter, NaN when none does. It moves with the window's vertices
//!   (dF/dp = -F dA/dp / A), the turns (F / N) and the wire diameter (2 F / d).
//!
//! Their derivatives are exact (geometric): the vertex velocities of each parameter through the
//! formulas above. Height and diameter are extremes: where several vertices attain them with
//! different velocities the derivative given is the one-sided one for an increase of the
//! parameter (the largest velocity of the top, the smallest of the bottom).
//!
//! # Validity constraints
//! For every vertex v and every edge e of another region (or a non-adjacent edge of its own
//! region) that v faces (its projection on e's line falls on e, v outside e's region), at the
//! smallest and the largest gap of the file's range: the distance d(v, e) must stay at least
//! [`MIN_CLEARANCE_MM`]; for every edge, its length too (fillets fit their corners). Each is
//! written as a linear constraint in the parameters by linearising d at the file's values:
//! exact for axis-aligned edges, first order for slanted ones (the trial point check then
//! decides, [`super::shape::ParameterSet::check`]). Only the nearest facing edge of each other
//! region is kept per vertex (farther ones are implied).

use super::shape::{ParamKind, ParameterSet};
use crate::geometry::Geometry;
use crate::materials::MagneticLaw;

/// Smallest clearance kept between regions (and smallest edge length), mm.
pub const MIN_CLEARANCE_MM: f64 = 1e-3;

/// The size of a design.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Size {
    /// Highest minus lowest z of the regions, mm.
    pub actuator_height_mm: f64,
    /// Twice the largest r of the regions, mm.
    pub actuator_outer_diameter_mm: f64,
    /// Volume of revolution of the magnetic-material regions, mm^3.
    pub magnet_volume_mm3: f64,
    /// Copper fill of the fullest coil winding (bare wire over window area; NaN: no coil gives
    /// a wire diameter).
    pub coil_fill_factor: f64,
}

impl Size {
    /// Every rate zero (a parameter that moves no size).
    pub const ZERO: Size = Size {
        actuator_height_mm: 0.0,
        actuator_outer_diameter_mm: 0.0,
        magnet_volume_mm3: 0.0,
        coil_fill_factor: 0.0,
    };
}

/// The coil of `geom` whose winding is fullest, with a wire diameter: (region index, fill
/// factor, bare copper cross-section in m^2); None when no coil gives a wire diameter. Ties go
/// to the first.
pub fn fullest_coil(geom: &Geometry) -> Option<(usize, f64, f64)> {
    let g = geom.gap.nominal_m;
    let mut best: Option<(usize, f64, f64)> = None;
    for (k, r) in geom.regions.iter().enumerate() {
        let Some(d) = r
            .coil
            .as_ref()
            .and_then(|c| c.wire_diameter_m.map(|d| (c.turns, d)))
        else {
            continue;
        };
        let copper = crate::geometry::bare_copper_m2(d.0, d.1);
        let area = r.shape.area_at(g).abs();
        let fill = copper / area;
        if best.is_none_or(|b| fill > b.1) {
            best = Some((k, fill, copper));
        }
    }
    best
}

/// The rate of the coil fill factor of `geom` for the file values at `paths` moved together
/// (per unit of their value) that move no vertex: a coil's `turns` (F / N each) or
/// `wire_diameter_mm` (2 F / d, per mm); 0 for any other path or a coil other than the fullest.
pub fn coil_fill_rate(geom: &Geometry, paths: &[String]) -> f64 {
    let Some((k, fill, _)) = fullest_coil(geom) else {
        return 0.0;
    };
    let name = &geom.regions[k].name;
    let Some(coil) = &geom.regions[k].coil else {
        return 0.0;
    };
    let prefix = format!("region.{name}.coil.");
    paths
        .iter()
        .map(|path| match path.strip_prefix(&prefix) {
            Some("turns") => fill / coil.turns,
            Some("wire_diameter_mm") => {
                coil.wire_diameter_m.map_or(0.0, |d| 2.0 * fill / (d * 1e3))
            }
            _ => 0.0,
        })
        .sum()
}

/// The rate of the signed area of polygon `p` (m^2, [`crate::geometry::signed_area`]) for the
/// vertex velocities `w`.
fn area_rate(p: &[[f64; 2]], w: &[[f64; 2]]) -> f64 {
    let n = p.len();
    let mut da = 0.0;
    for i in 0..n {
        let j = (i + 1) % n;
        da += 0.5 * (w[i][0] * p[j][1] + p[i][0] * w[j][1] - w[j][0] * p[i][1] - p[j][0] * w[i][1]);
    }
    da
}

fn magnetic(geom: &Geometry, material: &str) -> bool {
    match geom.materials.get(material).map(|m| &m.magnetic) {
        Ok(MagneticLaw::Nonlinear(_)) => true,
        Ok(MagneticLaw::Linear { mu_r }) => (mu_r - 1.0).abs() > 1e-12,
        Err(_) => false,
    }
}

/// Sum over the polygon of (r_i + r_j)(r_i z_j - r_j z_i) / 6 (= int r dA, signed), and its
/// gradient with respect to each vertex's (r, z) contracted with `vel` (None: 0).
fn first_moment(p: &[[f64; 2]], vel: Option<&[[f64; 2]]>) -> (f64, f64) {
    let (mut m, mut dm) = (0.0, 0.0);
    for i in 0..p.len() {
        let j = (i + 1) % p.len();
        let (ri, zi, rj, zj) = (p[i][0], p[i][1], p[j][0], p[j][1]);
        let (s, c) = (ri + rj, ri * zj - rj * zi);
        m += s * c / 6.0;
        if let Some(v) = vel {
            let d_ri = (c + s * zj) / 6.0;
            let d_rj = (c - s * zi) / 6.0;
            let d_zj = s * ri / 6.0;
            let d_zi = -s * rj / 6.0;
            dm += d_ri * v[i][0] + d_zi * v[i][1] + d_rj * v[j][0] + d_zj * v[j][1];
        }
    }
    (m, dm)
}

/// The size of `geom` (see the module docs).
pub fn size_of(geom: &Geometry) -> Size {
    size_and_rate(geom, None)
}

/// The size and, with `vel` (vertex velocities at the nominal gap, m per unit), its rate.
fn size_and_rate(geom: &Geometry, vel: Option<&[Vec<[f64; 2]>]>) -> Size {
    let g = geom.gap.nominal_m;
    let polys: Vec<Vec<[f64; 2]>> = geom.regions.iter().map(|r| r.shape.polygon_at(g)).collect();
    let tol = 1e-12;
    let (mut zmax, mut zmin, mut rmax) = (f64::NEG_INFINITY, f64::INFINITY, 0.0f64);
    for p in polys.iter().flatten() {
        zmax = zmax.max(p[1]);
        zmin = zmin.min(p[1]);
        rmax = rmax.max(p[0]);
    }
    let mut volume = 0.0;
    let mut rate = [f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, 0.0];
    for (k, p) in polys.iter().enumerate() {
        let v = vel.map(|v| v[k].as_slice());
        if magnetic(geom, &geom.regions[k].material) {
            let (m, dm) = first_moment(p, v);
            volume += 2.0 * std::f64::consts::PI * m.abs();
            rate[3] += 2.0 * std::f64::consts::PI * dm * m.signum();
        }
        if let Some(v) = v {
            for (q, w) in p.iter().zip(v) {
                if (q[1] - zmax).abs() <= tol {
                    rate[0] = rate[0].max(w[1]);
                }
                if (q[1] - zmin).abs() <= tol {
                    rate[1] = rate[1].min(w[1]);
                }
                if (q[0] - rmax).abs() <= tol {
                    rate[2] = rate[2].max(w[0]);
                }
            }
        }
    }
    let (fill, fill_rate) = fill_and_rate(geom, &polys, vel);
    match vel {
        None => Size {
            actuator_height_mm: (zmax - zmin) * 1e3,
            actuator_outer_diameter_mm: 2.0 * rmax * 1e3,
            magnet_volume_mm3: volume * 1e9,
            coil_fill_factor: fill,
        },
        Some(_) => Size {
            actuator_height_mm: (rate[0] - rate[1]) * 1e3,
            actuator_outer_diameter_mm: 2.0 * rate[2] * 1e3,
            magnet_volume_mm3: rate[3] * 1e9,
            coil_fill_factor: fill_rate,
        },
    }
}

/// The coil fill factor of the fullest coil ([`fullest_coil`]; NaN: none) and its rate for the
/// vertex velocities `vel` of the region polygons `polys` (0 without): dF = -F dA / A.
fn fill_and_rate(
    geom: &Geometry,
    polys: &[Vec<[f64; 2]>],
    vel: Option<&[Vec<[f64; 2]>]>,
) -> (f64, f64) {
    let Some((k, fill, _)) = fullest_coil(geom) else {
        return (f64::NAN, 0.0);
    };
    let da = vel
        .map(|v| v[k].as_slice())
        .filter(|w| w.len() == polys[k].len())
        .map_or(0.0, |w| area_rate(&polys[k], w));
    (fill, -fill * da / crate::geometry::signed_area(&polys[k]))
}

/// d(size)/d(parameter) for every parameter of `set` (per unit of its value; zero for
/// non-geometric parameters).
pub fn size_derivatives(set: &ParameterSet) -> Vec<Size> {
    let geom = set.geometry();
    set.vertex_velocity
        .iter()
        .zip(&set.params)
        .map(|(v, p)| {
            if v.is_empty() {
                turns_rate(geom, p)
            } else {
                size_and_rate(geom, Some(v))
            }
        })
        .collect()
}

/// The size rate of a parameter that moves no vertex: the fill factor's for a coil's turns,
/// zero otherwise.
fn turns_rate(geom: &Geometry, p: &super::shape::ShapeParameter) -> Size {
    let mut s = Size::ZERO;
    if p.kind == ParamKind::Turns {
        s.coil_fill_factor = coil_fill_rate(geom, &p.paths);
    }
    s
}

/// d(size)/d(parameter) of `geom` (a point of the set's parameters other than its own,
/// with the same vertices) with the set's vertex velocities: exact where the vertices move
/// linearly with the parameters (straight edges), as a fixed-topology optimisation moves them.
/// None when a region's vertex count differs from the set's (a fillet changed its segments).
pub fn size_derivatives_at(geom: &Geometry, set: &ParameterSet) -> Option<Vec<Size>> {
    let g = geom.gap.nominal_m;
    let counts: Vec<usize> = geom
        .regions
        .iter()
        .map(|r| r.shape.polygon_at(g).len())
        .collect();
    set.vertex_velocity
        .iter()
        .zip(&set.params)
        .map(|(v, p)| {
            if v.is_empty() {
                return Some(turns_rate(geom, p));
            }
            let same = v.len() == counts.len() && v.iter().zip(&counts).all(|(a, &n)| a.len() == n);
            same.then(|| size_and_rate(geom, Some(v)))
        })
        .collect()
}

/// Area of region `region` of `geom` (mm^2, at the nominal gap) and its derivative with
/// respect to every parameter of `set` (mm^2 per unit, from the vertex velocities).
pub fn region_area(geom: &Geometry, set: &ParameterSet, region: usize) -> (f64, Vec<f64>) {
    let p = geom.regions[region].shape.polygon_at(geom.gap.nominal_m);
    let n = p.len();
    let a = crate::geometry::signed_area(&p);
    let rates = set
        .vertex_velocity
        .iter()
        .map(|v| {
            let Some(w) = v.get(region).filter(|w| w.len() == n) else {
                return 0.0;
            };
            area_rate(&p, w) * a.signum() * 1e6
        })
        .collect();
    (a.abs() * 1e6, rates)
}

/// A linear constraint on the parameters: sum_i coefficients_i x_i >= lower (x in file units).
#[derive(Debug, Clone, serde::Serialize)]
pub struct LinearConstraint {
    /// One coefficient per parameter of the set.
    pub coefficients: Vec<f64>,
    /// The lower bound.
    pub lower: f64,
    /// What it keeps, in words.
    pub what: String,
}

impl LinearConstraint {
    /// sum c_i x_i - lower: >= 0 when satisfied.
    pub fn slack(&self, x: &[f64]) -> f64 {
        self.coefficients
            .iter()
            .zip(x)
            .map(|(c, x)| c * x)
            .sum::<f64>()
            - self.lower
    }
}

/// Signed distance of `v` outside the edge a -> b of a counter-clockwise polygon (> 0 outside)
/// and its rate for velocities (dv, da, db); None when v does not project onto the edge.
fn facing(v: [f64; 2], a: [f64; 2], b: [f64; 2]) -> Option<(f64, [f64; 2], f64)> {
    let e = [b[0] - a[0], b[1] - a[1]];
    let len = e[0].hypot(e[1]);
    let w = [v[0] - a[0], v[1] - a[1]];
    let t = (w[0] * e[0] + w[1] * e[1]) / (len * len);
    if !(0.0..=1.0).contains(&t) {
        return None;
    }
    let cross = e[0] * w[1] - e[1] * w[0];
    Some((-cross / len, e, t))
}

/// d/dp of the distance of `facing` for vertex velocities dv, da, db.
fn facing_rate(
    v: [f64; 2],
    a: [f64; 2],
    b: [f64; 2],
    dv: [f64; 2],
    da: [f64; 2],
    db: [f64; 2],
) -> f64 {
    let e = [b[0] - a[0], b[1] - a[1]];
    let w = [v[0] - a[0], v[1] - a[1]];
    let de = [db[0] - da[0], db[1] - da[1]];
    let dw = [dv[0] - da[0], dv[1] - da[1]];
    let len = e[0].hypot(e[1]);
    let cross = e[0] * w[1] - e[1] * w[0];
    let dcross = de[0] * w[1] - de[1] * w[0] + e[0] * dw[1] - e[1] * dw[0];
    let dlen = (e[0] * de[0] + e[1] * de[1]) / len;
    -(dcross / len) + cross * dlen / (len * len)
}

/// The validity constraints of `set` (see the module docs).
pub fn constraints(set: &ParameterSet) -> Vec<LinearConstraint> {
    let geom = set.geometry();
    let rates = Rates {
        set,
        x0: set.params.iter().map(|p| p.value).collect(),
        geometric: set
            .params
            .iter()
            .map(|p| matches!(p.kind, ParamKind::Coordinate | ParamKind::FilletRadius))
            .collect(),
    };
    let mut out: Vec<LinearConstraint> = Vec::new();
    for g in [geom.gap.min_m, geom.gap.max_m] {
        let polys: Vec<Vec<[f64; 2]>> =
            geom.regions.iter().map(|r| r.shape.polygon_at(g)).collect();
        clearance_constraints(&rates, &polys, g, &mut out);
        z_order_constraints(&rates, &polys, g, &mut out);
        // every edge keeps a length (a fillet fits its corner, a thickness stays positive)
        edge_length_constraints(&rates, &polys, &mut out);
    }
    dedup(out)
}

/// The parameters' vertex velocities (zero for a parameter that moves no vertex) and their
/// values `x0`, for the linearised constraints.
struct Rates<'a> {
    set: &'a ParameterSet,
    x0: Vec<f64>,
    /// Per parameter: it moves vertices (a coordinate or a fillet radius).
    geometric: Vec<bool>,
}

impl Rates<'_> {
    /// The velocity of vertex `i` of region `reg` with parameter `k`.
    fn vel(&self, k: usize, reg: usize, i: usize) -> [f64; 2] {
        if self.geometric[k] {
            self.set.vertex_velocity[k][reg][i]
        } else {
            [0.0; 2]
        }
    }

    /// The constraint `coef . x >= lower` that keeps a distance `d0 + coef . (x - x0)` (mm) at
    /// least `MIN_CLEARANCE_MM`; None when no parameter moves it.
    fn linearised(&self, coef: Vec<f64>, d0_mm: f64, what: String) -> Option<LinearConstraint> {
        if coef.iter().all(|c| c.abs() < 1e-12) {
            return None;
        }
        let c0: f64 = coef.iter().zip(&self.x0).map(|(c, x)| c * x).sum();
        Some(LinearConstraint {
            coefficients: coef,
            lower: MIN_CLEARANCE_MM - d0_mm + c0,
            what,
        })
    }
}

/// The nearest edge of `pb` (region `rb`) that vertex `i` at `v` of region `ra` faces, not one
/// of its own edges: (distance, edge).
fn nearest_facing(
    v: [f64; 2],
    (ra, i): (usize, usize),
    rb: usize,
    pb: &[[f64; 2]],
) -> Option<(f64, usize)> {
    let n = pb.len();
    let mut best: Option<(f64, usize)> = None;
    for e in 0..n {
        if ra == rb && (e == i || (e + 1) % n == i) {
            continue;
        }
        let (a, b) = (pb[e], pb[(e + 1) % n]);
        if let Some((d, _, _)) = facing(v, a, b) {
            if d > 1e-12 && best.is_none_or(|x| d < x.0) {
                best = Some((d, e));
            }
        }
    }
    best
}

/// At gap `g` (region polygons `polys`): every vertex keeps its clearance to the nearest edge
/// of every region it faces.
fn clearance_constraints(
    rates: &Rates,
    polys: &[Vec<[f64; 2]>],
    g: f64,
    out: &mut Vec<LinearConstraint>,
) {
    let geom = rates.set.geometry();
    let np = rates.x0.len();
    for (ra, pa) in polys.iter().enumerate() {
        for (i, &v) in pa.iter().enumerate() {
            for (rb, pb) in polys.iter().enumerate() {
                let n = pb.len();
                let Some((d, e)) = nearest_facing(v, (ra, i), rb, pb) else {
                    continue;
                };
                let (a, b) = (pb[e], pb[(e + 1) % n]);
                let coef: Vec<f64> = (0..np)
                    .map(|k| {
                        facing_rate(
                            v,
                            a,
                            b,
                            rates.vel(k, ra, i),
                            rates.vel(k, rb, e),
                            rates.vel(k, rb, (e + 1) % n),
                        ) * 1e3
                    })
                    .collect();
                // d(x) ~ d0 + c . (x - x0) >= dmin, in mm
                let what = format!(
                    "vertex {i} of {} clear of edge {e} of {} ({:.4} mm at gap {:.1} um)",
                    geom.regions[ra].name,
                    geom.regions[rb].name,
                    d * 1e3,
                    g * 1e6
                );
                out.extend(rates.linearised(coef, d * 1e3, what));
            }
        }
    }
}

/// A vertex's z-rate per parameter (mm per unit), its region and its index.
type ZRate = (Vec<f64>, usize, usize);

/// At gap `g` (region polygons `polys`): the vertices' z-coordinates keep their order, each
/// distinct level at least [`MIN_CLEARANCE_MM`] above the one below it, in whatever regions they
/// are. Both meshers cut the domain at every region's z-edges and morph the gap along z
/// between those cuts, so two levels may not meet at any gap of the range (`MeshError::
/// EdgesCross`), even where the regions do not face each other (a shaft's bottom inside a
/// bore and a base's top beside it). Levels closer than 1e-9 of the domain are one level (the
/// meshers' tolerance).
fn z_order_constraints(
    rates: &Rates,
    polys: &[Vec<[f64; 2]>],
    g: f64,
    out: &mut Vec<LinearConstraint>,
) {
    let geom = rates.set.geometry();
    let np = rates.x0.len();
    let tol = crate::mesh::breakpoint_tolerance_m(geom);
    // (z, region, vertex) of every vertex, sorted by z
    let mut v: Vec<(f64, usize, usize)> = Vec::new();
    for (r, p) in polys.iter().enumerate() {
        v.extend(p.iter().enumerate().map(|(i, x)| (x[1], r, i)));
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    // levels: runs of vertices within tol, each with its distinct z-rate vectors (mm per unit)
    let mut levels: Vec<(f64, Vec<ZRate>)> = Vec::new();
    for &(z, r, i) in &v {
        let rate: Vec<f64> = (0..np).map(|k| rates.vel(k, r, i)[1] * 1e3).collect();
        match levels.last_mut() {
            Some((z0, members)) if z - *z0 <= tol => {
                if !members.iter().any(|(m, _, _)| m == &rate) {
                    members.push((rate, r, i));
                }
            }
            _ => levels.push((z, vec![(rate, r, i)])),
        }
    }
    for w in levels.windows(2) {
        let ((z_lo, lower), (z_hi, upper)) = (&w[0], &w[1]);
        for (rl, ra, ia) in lower {
            for (ru, rb, ib) in upper {
                let coef: Vec<f64> = ru.iter().zip(rl).map(|(u, l)| u - l).collect();
                let what = format!(
                    "vertex {ib} of {} above vertex {ia} of {} in z ({:.4} mm at gap {:.1} um)",
                    geom.regions[*rb].name,
                    geom.regions[*ra].name,
                    (z_hi - z_lo) * 1e3,
                    g * 1e6
                );
                out.extend(rates.linearised(coef, (z_hi - z_lo) * 1e3, what));
            }
        }
    }
}

/// Every edge of the region polygons `polys` keeps a length.
fn edge_length_constraints(
    rates: &Rates,
    polys: &[Vec<[f64; 2]>],
    out: &mut Vec<LinearConstraint>,
) {
    let geom = rates.set.geometry();
    let np = rates.x0.len();
    for (ra, pa) in polys.iter().enumerate() {
        let n = pa.len();
        for e in 0..n {
            let (a, b) = (pa[e], pa[(e + 1) % n]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let coef: Vec<f64> = (0..np)
                .map(|k| {
                    let (da, db) = (rates.vel(k, ra, e), rates.vel(k, ra, (e + 1) % n));
                    ((b[0] - a[0]) * (db[0] - da[0]) + (b[1] - a[1]) * (db[1] - da[1])) / len * 1e3
                })
                .collect();
            let what = format!(
                "edge {e} of {} keeps a length ({:.4} mm)",
                geom.regions[ra].name,
                len * 1e3
            );
            out.extend(rates.linearised(coef, len * 1e3, what));
        }
    }
}

/// Drops constraints whose coefficients and bound repeat another's.
fn dedup(mut v: Vec<LinearConstraint>) -> Vec<LinearConstraint> {
    let mut keep: Vec<LinearConstraint> = Vec::new();
    for c in v.drain(..) {
        let dup = keep.iter().any(|k| {
            (k.lower - c.lower).abs() <= 1e-12 * (1.0 + c.lower.abs())
                && k.coefficients
                    .iter()
                    .zip(&c.coefficients)
                    .all(|(a, b)| (a - b).abs() <= 1e-12)
        });
        if !dup {
            keep.push(c);
        }
    }
    keep
}

impl ParameterSet {
    /// The geometry with the parameters at `x` (one value per parameter, in its unit): every
    /// file value of a parameter moved by x_k minus its value, re-validated, then the linear
    /// validity constraints ([`constraints`]) checked. A permeability factor is
    /// not a file value: it must stay at its value here. Refuses an invalid point with the
    /// reason, never panics.
    pub fn check(
        &self,
        x: &[f64],
    ) -> Result<crate::geometry::Geometry, super::shape::InvalidPoint> {
        if x.len() != self.params.len() {
            return Err(super::shape::InvalidPoint::Values(format!(
                "{} values for {} parameters",
                x.len(),
                self.params.len()
            )));
        }
        let bad = x.iter().filter(|v| !v.is_finite()).count();
        if bad > 0 {
            return Err(super::shape::InvalidPoint::Values(format!(
                "{bad} of the {} values are not finite numbers",
                x.len()
            )));
        }
        let mut raw = self.geometry().raw.clone();
        for (p, &v) in self.params.iter().zip(x) {
            let delta = v - p.value;
            if delta == 0.0 {
                continue;
            }
            if p.kind == ParamKind::PermeabilityFactor {
                return Err(super::shape::InvalidPoint::Values(format!(
                    "{} is not a file value and stays at {}",
                    p.name(),
                    p.value
                )));
            }
            for path in &p.paths {
                let old = super::params::get(&raw, path, &self.geometry().source)
                    .map_err(|e| super::shape::InvalidPoint::Values(e.to_string()))?;
                super::params::set(&mut raw, path, old + delta, &self.geometry().source)
                    .map_err(|e| super::shape::InvalidPoint::Values(e.to_string()))?;
            }
        }
        let geom = crate::geometry::Geometry::from_table(raw, &self.geometry().source)
            .map_err(|e| super::shape::InvalidPoint::Geometry(e.to_string()))?;
        for c in constraints(self) {
            let slack = c.slack(x);
            if slack < -1e-9 {
                return Err(super::shape::InvalidPoint::Constraint {
                    what: c.what,
                    slack,
                });
            }
        }
        Ok(geom)
    }
}
