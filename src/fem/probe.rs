//! Sampling a solved field as FEMM users do: the field at points (B, H, A, mu: the point
//! probe), B along a line (the "B along the gap" plot), block integrals per region (area,
//! volume, energy, co-energy, mean flux, mean and peak |B|, force by the weighted stress
//! tensor), and the refined flux function for smooth flux lines. Point location is a plain
//! scan of the triangles' bounding boxes (a few hundred samples on ~10^5 triangles:
//! milliseconds). The integrals use the solver's quadrature rule, so the regions' energies sum
//! to the solve's energy and the moving body's stress-tensor force is the solve's.

use super::element::{affine, nodes_per_cell, shape};
use super::post::{a_at, b_at};
use crate::mesh::Mesh;
use serde::Serialize;

/// One sample of a line probe.
#[derive(Debug, Clone, Serialize)]
pub struct LineSample {
    /// Distance from the line's start, m.
    pub s_m: f64,
    /// r of the sample, m.
    pub r_m: f64,
    /// z of the sample, m.
    pub z_m: f64,
    /// (B_r, B_z), T; NaN outside the mesh.
    pub b_r_t: f64,
    /// B_z, T (NaN outside the mesh).
    pub b_z_t: f64,
    /// Region name at the sample ("" outside the mesh).
    pub region: String,
}

/// B sampled along a straight segment.
#[derive(Debug, Clone, Serialize)]
pub struct LineProbe {
    /// Name of the line (the design report's `mid-gap` line or a `[[report.lines]]` name).
    pub name: String,
    /// The gap of the solved mesh, m.
    pub gap_m: f64,
    /// Start and end (r, z), m.
    pub from_m: [f64; 2],
    /// End (r, z), m.
    pub to_m: [f64; 2],
    /// The samples, at the midpoints of equal intervals from the start to the end.
    pub samples: Vec<LineSample>,
}

/// The nodes of cell `c`: its corners, then (P2) its edge midpoints (0 for P1).
pub(super) fn nodes_of(mesh: &Mesh, c: usize) -> [usize; 6] {
    let t = mesh.triangles[c];
    let mut nodes = [t[0], t[1], t[2], 0, 0, 0];
    if let Some(m) = mesh.midpoints.as_ref().and_then(|x| x.get(c)) {
        nodes[3..].copy_from_slice(m);
    }
    nodes
}

/// The cell holding `p` and its barycentric coordinates (the first found; points on an edge
/// belong to either neighbour, both giving the same A but possibly different B).
pub fn locate(mesh: &Mesh, p: [f64; 2]) -> Option<(usize, [f64; 3])> {
    let tol = 1e-12;
    for (c, t) in mesh.triangles.iter().enumerate() {
        let v = t.map(|i| mesh.points[i]);
        let (rmin, rmax) = (
            v[0][0].min(v[1][0]).min(v[2][0]),
            v[0][0].max(v[1][0]).max(v[2][0]),
        );
        let (zmin, zmax) = (
            v[0][1].min(v[1][1]).min(v[2][1]),
            v[0][1].max(v[1][1]).max(v[2][1]),
        );
        if p[0] < rmin || p[0] > rmax || p[1] < zmin || p[1] > zmax {
            continue;
        }
        if let Some(l) = inside(mesh, c, p, tol) {
            return Some((c, l));
        }
    }
    None
}

/// Barycentric coordinates of `p` in cell `c` of `mesh` (its straight triangle), None for a
/// degenerate cell.
fn barycentric(mesh: &Mesh, c: usize, p: [f64; 2]) -> Option<[f64; 3]> {
    let v = mesh.triangles[c].map(|i| mesh.points[i]);
    let det = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1]) - (v[2][0] - v[0][0]) * (v[1][1] - v[0][1]);
    if det == 0.0 {
        return None;
    }
    let l1 =
        ((p[0] - v[0][0]) * (v[2][1] - v[0][1]) - (v[2][0] - v[0][0]) * (p[1] - v[0][1])) / det;
    let l2 =
        ((v[1][0] - v[0][0]) * (p[1] - v[0][1]) - (p[0] - v[0][0]) * (v[1][1] - v[0][1])) / det;
    Some([1.0 - l1 - l2, l1, l2])
}

/// Barycentric coordinates of `p` in cell `c` of `mesh`, if it lies inside (each coordinate at
/// least `-tol`).
pub(super) fn inside(mesh: &Mesh, c: usize, p: [f64; 2], tol: f64) -> Option<[f64; 3]> {
    barycentric(mesh, c, p).filter(|l| l.iter().all(|x| *x >= -tol))
}

/// The field `a` of `from` at the nodes of `to`, a refinement of it by
/// [`crate::mesh::refine::refine`] at the same gap: the vertices of `from` keep their indices
/// and positions in `to`, every cell of `to` lies inside one cell of `from` and holds at least
/// one of its vertices (longest-edge bisection), so each child finds its parent among the cells
/// around that vertex. Exact for fields of the element order (a P2 function on the parent is
/// P2 on each child). `None` when `to` is not such a refinement of `from`.
pub fn prolongate(from: &Mesh, a: &[f64], to: &Mesh) -> Option<Vec<f64>> {
    if a.len() != from.points.len() {
        return None;
    }
    let out = Prolongation::between(from, to)?.apply(a);
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// How far outside its parent (in barycentric coordinates) a refinement's node may lie.
const INSIDE_TOL: f64 = 1e-9;

/// The interpolation of a field of a mesh at the nodes of a refinement of it: per fine node,
/// the (up to 6) coarse nodes and shape-function weights of the coarse cell holding it. Exact
/// for fields of the element order; the same at every gap (the gap morph is affine on each
/// coarse cell, so barycentric coordinates in the parent do not change).
#[derive(Debug, Clone)]
pub struct Prolongation {
    /// Per fine node: coarse nodes (the first `nn` used).
    nodes: Vec<[usize; 6]>,
    /// Per fine node: weights of those coarse nodes.
    weights: Vec<[f64; 6]>,
    /// Nodes per cell.
    nn: usize,
    /// Per fine cell: the coarse cell holding it.
    pub parent: Vec<usize>,
}

impl Prolongation {
    /// The prolongation from `from` onto `to`, a refinement of it at the same gap (the vertices
    /// of `from` keep their indices and positions; each cell of `to` lies in one cell of
    /// `from` and holds one of its vertices, as longest-edge bisection makes them). `None` when
    /// `to` is not such a refinement.
    pub fn between(from: &Mesh, to: &Mesh) -> Option<Prolongation> {
        let nv = from.vertex_count();
        if to.vertex_count() < nv || to.order != from.order {
            return None;
        }
        if (0..nv).any(|v| to.points[v] != from.points[v]) {
            return None;
        }
        let mut around: Vec<Vec<usize>> = vec![Vec::new(); nv];
        for (c, t) in from.triangles.iter().enumerate() {
            for &v in t {
                around[v].push(c);
            }
        }
        let nn = nodes_per_cell(to.order);
        let mut nodes = vec![[usize::MAX; 6]; to.points.len()];
        let mut weights = vec![[0.0; 6]; to.points.len()];
        let mut parent = Vec::with_capacity(to.triangles.len());
        let mut n = [0.0; 6];
        let mut dn = [[0.0; 2]; 6];
        for (c, t) in to.triangles.iter().enumerate() {
            let g = t.map(|i| to.points[i]);
            let centroid = [
                (g[0][0] + g[1][0] + g[2][0]) / 3.0,
                (g[0][1] + g[1][1] + g[2][1]) / 3.0,
            ];
            let v = *t.iter().find(|&&v| v < nv)?;
            let pc = *around[v]
                .iter()
                .find(|&&pc| inside(from, pc, centroid, INSIDE_TOL).is_some())?;
            parent.push(pc);
            let pn = nodes_of(from, pc);
            let pv = [from.points[pn[0]], from.points[pn[1]], from.points[pn[2]]];
            let (_, gl) = affine(&pv);
            for &k in &nodes_of(to, c)[..nn] {
                if nodes[k][0] != usize::MAX {
                    continue;
                }
                let l = inside(from, pc, to.points[k], INSIDE_TOL)?;
                shape(from.order, &l, &gl, &mut n[..nn], &mut dn[..nn]);
                nodes[k] = pn;
                weights[k][..nn].copy_from_slice(&n[..nn]);
            }
        }
        if nodes.iter().any(|x| x[0] == usize::MAX) {
            return None;
        }
        Some(Prolongation {
            nodes,
            weights,
            nn,
            parent,
        })
    }

    /// The coarse nodal field `a` at the fine nodes.
    pub fn apply(&self, a: &[f64]) -> Vec<f64> {
        self.nodes
            .iter()
            .zip(&self.weights)
            .map(|(n, w)| (0..self.nn).map(|i| w[i] * a[n[i]]).sum())
            .collect()
    }
}

/// B at the midpoints of `n` (>= 2) equal intervals from `from` to `to` (m) of the field `a`
/// on `mesh` (midpoints: a line starting on the axis r = 0, where B_z = A/r + dA/dr is a 0/0
/// limit, gives no NaN).
pub fn probe_line(
    mesh: &Mesh,
    a: &[f64],
    name: &str,
    from: [f64; 2],
    to: [f64; 2],
    n: usize,
) -> LineProbe {
    let n = n.max(2);
    let len = ((to[0] - from[0]).powi(2) + (to[1] - from[1]).powi(2)).sqrt();
    let samples = (0..n)
        .map(|k| {
            let s = (k as f64 + 0.5) / n as f64;
            let p = [
                from[0] + s * (to[0] - from[0]),
                from[1] + s * (to[1] - from[1]),
            ];
            let (b, region) = match locate(mesh, p) {
                Some((c, l)) => (
                    b_at(mesh, &nodes_of(mesh, c), a, &l),
                    mesh.region_names[mesh.cell_region[c]].clone(),
                ),
                None => ([f64::NAN; 2], String::new()),
            };
            LineSample {
                s_m: s * len,
                r_m: p[0],
                z_m: p[1],
                b_r_t: b[0],
                b_z_t: b[1],
                region,
            }
        })
        .collect();
    LineProbe {
        name: name.into(),
        gap_m: mesh.gap_m,
        from_m: from,
        to_m: to,
        samples,
    }
}

/// The flux function 2 pi r A_phi on a refinement of every cell into `k^2` sub-triangles, with
/// A_phi from the element's own interpolation (P2: the quadratic, so flux lines are smooth
/// within a cell instead of straight across it). Returns (points, triangles, values in Wb).
pub fn refined_flux(
    mesh: &Mesh,
    a: &[f64],
    k: usize,
) -> (Vec<[f64; 2]>, Vec<[usize; 3]>, Vec<f64>) {
    let all: Vec<usize> = (0..mesh.triangles.len()).collect();
    refined_flux_cells(mesh, a, k, &all)
}

/// [`refined_flux`] on the cells `cells` only.
pub fn refined_flux_cells(
    mesh: &Mesh,
    a: &[f64],
    k: usize,
    cells: &[usize],
) -> (Vec<[f64; 2]>, Vec<[usize; 3]>, Vec<f64>) {
    let k = k.max(1);
    let per = (k + 1) * (k + 2) / 2;
    let mut pts = Vec::with_capacity(mesh.triangles.len() * per);
    let mut vals = Vec::with_capacity(mesh.triangles.len() * per);
    let mut tris = Vec::with_capacity(mesh.triangles.len() * k * k);
    for &c in cells {
        let nodes = nodes_of(mesh, c);
        let v = mesh.triangles[c].map(|i| mesh.points[i]);
        let mut local = vec![vec![0usize; k + 1]; k + 1];
        for i in 0..=k {
            for j in 0..=(k - i) {
                let l1 = i as f64 / k as f64;
                let l2 = j as f64 / k as f64;
                let l = [1.0 - l1 - l2, l1, l2];
                let r = l[0] * v[0][0] + l[1] * v[1][0] + l[2] * v[2][0];
                let z = l[0] * v[0][1] + l[1] * v[1][1] + l[2] * v[2][1];
                local[i][j] = pts.len();
                pts.push([r, z]);
                vals.push(2.0 * std::f64::consts::PI * r * a_at(mesh, &nodes, a, &l));
            }
        }
        for i in 0..k {
            for j in 0..(k - i) {
                tris.push([local[i][j], local[i + 1][j], local[i][j + 1]]);
                if j + 1 < k - i {
                    tris.push([local[i + 1][j], local[i + 1][j + 1], local[i][j + 1]]);
                }
            }
        }
    }
    (pts, tris, vals)
}

/// The field at one point, as FEMM's point probe gives it.
#[derive(Debug, Clone, Serialize)]
pub struct PointValue {
    /// r of the point, m.
    pub r_m: f64,
    /// z of the point, m.
    pub z_m: f64,
    /// Region holding the point.
    pub region: String,
    /// A_phi, Wb/m.
    pub a_phi_wb_per_m: f64,
    /// Flux through the circle of the point, 2 pi r A_phi, Wb.
    pub flux_wb: f64,
    /// B_r, T.
    pub b_r_t: f64,
    /// B_z, T.
    pub b_z_t: f64,
    /// |B|, T.
    pub b_abs_t: f64,
    /// H_r = nu(|B|) B_r, A/m.
    pub h_r_a_per_m: f64,
    /// H_z, A/m.
    pub h_z_a_per_m: f64,
    /// |H|, A/m.
    pub h_abs_a_per_m: f64,
    /// Permeability B/H = 1/nu at the point, H/m.
    pub mu_h_per_m: f64,
    /// Relative permeability mu / mu0.
    pub mu_r_ratio: f64,
}

/// The field of `a` on `mesh` at `p` (m) with the region laws `laws` (per region index, as
/// [`super::problem::model_of`] gives them); None outside the mesh. On a cell edge the first
/// cell found gives B (A is continuous, B is not).
pub fn point_value(
    mesh: &Mesh,
    a: &[f64],
    laws: &[crate::materials::MagneticLaw],
    p: [f64; 2],
) -> Option<PointValue> {
    let (c, l) = locate(mesh, p)?;
    let nodes = nodes_of(mesh, c);
    // on the axis B_z = A/r + dA/dr is a 0/0 limit: evaluate a hair off it
    let l = if p[0] == 0.0 {
        let e = 1e-7;
        l.map(|x| (1.0 - e) * x + e / 3.0)
    } else {
        l
    };
    let b = b_at(mesh, &nodes, a, &l);
    let am = a_at(mesh, &nodes, a, &l);
    let region = mesh.cell_region[c];
    let bm = b[0].hypot(b[1]);
    let (nu, _) = laws.get(region)?.reluctivity(bm);
    let mu = 1.0 / nu;
    Some(PointValue {
        r_m: p[0],
        z_m: p[1],
        region: mesh.region_names[region].clone(),
        a_phi_wb_per_m: am,
        flux_wb: 2.0 * std::f64::consts::PI * p[0] * am,
        b_r_t: b[0],
        b_z_t: b[1],
        b_abs_t: bm,
        h_r_a_per_m: nu * b[0],
        h_z_a_per_m: nu * b[1],
        h_abs_a_per_m: nu * bm,
        mu_h_per_m: mu,
        mu_r_ratio: mu / crate::materials::MU0,
    })
}

/// FEMM's block integrals over one region, full revolution.
#[derive(Debug, Clone, Serialize)]
pub struct RegionIntegral {
    /// The region.
    pub region: String,
    /// Cross-section area in the r-z plane, m^2.
    pub area_m2: f64,
    /// Volume of revolution, m^3.
    pub volume_m3: f64,
    /// Magnetic energy int w(|B|) dV, J.
    pub energy_j: f64,
    /// Magnetic co-energy int (B H - w) dV, J.
    pub coenergy_j: f64,
    /// Mean flux (1/S) int 2 pi r A_phi dS, Wb: the flux a one-turn coil spread over the
    /// region links (for the coil region, times its turns, the flux linkage).
    pub mean_flux_wb: f64,
    /// Volume average of |B|, T.
    pub b_mean_t: f64,
    /// Peak |B| over the region's quadrature points, T.
    pub b_max_t: f64,
    /// Axial force on the region by the weighted Maxwell stress tensor (weight 1 on the
    /// region's vertices, 0 elsewhere, FEMM's "weighted stress tensor"), +z positive, N.
    pub force_z_n: f64,
}

/// Calls `f(cell, dV (m^3, full revolution), B, r, A_phi)` at every quadrature point of
/// `mesh` (the solver's stiffness rule).
fn each_point(mesh: &Mesh, a: &[f64], mut f: impl FnMut(usize, f64, [f64; 2], f64, f64)) {
    let rule = super::element::stiffness_rule(mesh.order);
    let two_pi = 2.0 * std::f64::consts::PI;
    for c in 0..mesh.triangles.len() {
        let v = mesh.triangles[c].map(|i| mesh.points[i]);
        let (area, _) = super::element::affine(&v);
        let nodes = nodes_of(mesh, c);
        for (l, w) in rule.points.iter().zip(rule.weights) {
            let r = l[0] * v[0][0] + l[1] * v[1][0] + l[2] * v[2][0];
            let b = b_at(mesh, &nodes, a, l);
            f(
                c,
                two_pi * r * area.abs() * w,
                b,
                r,
                a_at(mesh, &nodes, a, l),
            );
        }
    }
}

/// Axial force (+z, N, full revolution) on the regions `in_group` selects, by the weighted
/// Maxwell stress tensor: the virtual work at fixed A_phi of a displacement field that is 1
/// on the group's vertices and 0 elsewhere, dW/ds = int [dw/dz (w_B - H_r B_r) + dw/dr H_z
/// B_r] dV, F_z = -dW/ds (the solver's `force_stress_tensor_n` for the moving body).
pub fn stress_tensor_force_z(
    mesh: &Mesh,
    a: &[f64],
    laws: &[crate::materials::MagneticLaw],
    in_group: &dyn Fn(usize) -> bool,
) -> f64 {
    let mut weight = vec![0.0; mesh.points.len()];
    for (c, t) in mesh.triangles.iter().enumerate() {
        if in_group(mesh.cell_region[c]) {
            for &v in t {
                weight[v] = 1.0;
            }
        }
    }
    let grad: Vec<[f64; 2]> = (0..mesh.triangles.len())
        .map(|c| {
            let t = mesh.triangles[c];
            let (_, gl) = super::element::affine(&t.map(|i| mesh.points[i]));
            let mut g = [0.0; 2];
            for k in 0..3 {
                g[0] += weight[t[k]] * gl[k][0];
                g[1] += weight[t[k]] * gl[k][1];
            }
            g
        })
        .collect();
    let mut dw = 0.0;
    each_point(mesh, a, |c, dv, b, _, _| {
        let g = grad[c];
        if g == [0.0, 0.0] {
            return;
        }
        let law = &laws[mesh.cell_region[c]];
        let bm = b[0].hypot(b[1]);
        let (nu, _) = law.reluctivity(bm);
        let w = law.energy_density(bm);
        dw += dv * (g[1] * (w - nu * b[0] * b[0]) + g[0] * nu * b[1] * b[0]);
    });
    -dw
}

/// The block integrals of every region of `mesh` ([`RegionIntegral`]), in the order of
/// `mesh.region_names`.
pub fn region_integrals(
    mesh: &Mesh,
    a: &[f64],
    laws: &[crate::materials::MagneticLaw],
) -> Vec<RegionIntegral> {
    let n = mesh.region_names.len();
    let mut acc = vec![[0.0f64; 7]; n];
    each_point(mesh, a, |c, dv, b, r, am| {
        let k = mesh.cell_region[c];
        let bm = b[0].hypot(b[1]);
        let (nu, _) = laws[k].reluctivity(bm);
        let w = laws[k].energy_density(bm);
        let ds = dv / (2.0 * std::f64::consts::PI * r.max(f64::MIN_POSITIVE));
        let x = &mut acc[k];
        x[0] += ds;
        x[1] += dv;
        x[2] += dv * w;
        x[3] += dv * (nu * bm * bm - w);
        x[4] += ds * 2.0 * std::f64::consts::PI * r * am;
        x[5] += dv * bm;
        x[6] = x[6].max(bm);
    });
    (0..n)
        .map(|k| {
            let x = acc[k];
            RegionIntegral {
                region: mesh.region_names[k].clone(),
                area_m2: x[0],
                volume_m3: x[1],
                energy_j: x[2],
                coenergy_j: x[3],
                mean_flux_wb: if x[0] > 0.0 { x[4] / x[0] } else { 0.0 },
                b_mean_t: if x[1] > 0.0 { x[5] / x[1] } else { 0.0 },
                b_max_t: x[6],
                force_z_n: stress_tensor_force_z(mesh, a, laws, &|r| r == k),
            }
        })
        .collect()
}

/// The default line across the gap: horizontal at mid-gap height (half the gap below the
/// lowest face of the moving magnetic regions), from the axis to the device's outer radius.
/// `None` when the geometry has no moving magnetic region.
pub fn mid_gap_line(geom: &crate::geometry::Geometry, gap_m: f64) -> Option<([f64; 2], [f64; 2])> {
    use crate::materials::MagneticLaw;
    let magnetic = |name: &str| {
        geom.materials.get(name).is_ok_and(|m| match &m.magnetic {
            MagneticLaw::Linear { mu_r } => (mu_r - 1.0).abs() > 1e-12,
            MagneticLaw::Nonlinear(_) => true,
        })
    };
    let bottom = geom
        .regions
        .iter()
        .filter(|r| r.moving && magnetic(&r.material))
        .flat_map(|r| r.shape.polygon_at(gap_m))
        .map(|p| p[1])
        .fold(f64::INFINITY, f64::min);
    let r_max = geom
        .regions
        .iter()
        .flat_map(|r| r.shape.polygon_at(gap_m))
        .map(|p| p[0])
        .fold(0.0f64, f64::max);
    (bottom.is_finite() && r_max > 0.0).then(|| {
        let z = bottom - 0.5 * gap_m;
        ([0.0, z], [r_max, z])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_triangle(order: crate::mesh::Order) -> Mesh {
        let mut points = vec![[1.0, 0.0], [2.0, 0.0], [1.0, 1.0]];
        let midpoints = match order {
            crate::mesh::Order::Linear => None,
            crate::mesh::Order::Quadratic => {
                points.extend([[1.5, 0.0], [1.5, 0.5], [1.0, 0.5]]);
                Some(vec![[3, 4, 5]])
            }
        };
        Mesh {
            order,
            gap_velocity: vec![0.0; points.len()],
            points,
            triangles: vec![[0, 1, 2]],
            midpoints,
            cell_region: vec![0],
            region_names: vec!["air".into()],
            boundary: vec![],
            gap_m: 0.0,
        }
    }

    #[test]
    fn prolongation_onto_a_refinement_is_exact_for_the_element_order() {
        use crate::mesh::Order;
        let f = |p: [f64; 2]| p[0] * p[0] + 3.0 * p[0] * p[1] - p[1] * p[1] + 2.0 * p[0] + 1.0;
        let coarse = one_triangle(Order::Quadratic);
        let mut mesh = crate::mesh::refine::refine(&coarse, &[true]);
        mesh = crate::mesh::refine::refine(&mesh, &vec![true; mesh.triangles.len()]);
        let fine = crate::mesh::refine::refine(&mesh, &[true, false, false, true]);
        let a: Vec<f64> = mesh.points.iter().map(|&p| f(p)).collect();
        let up = prolongate(&mesh, &a, &fine).expect("a refinement of it");
        assert_eq!(up.len(), fine.points.len());
        for (p, u) in fine.points.iter().zip(&up) {
            assert!((u - f(*p)).abs() < 1e-12, "at {p:?}: {u} vs {}", f(*p));
        }
        // not a refinement: refused, not guessed
        assert!(prolongate(&fine, &up, &mesh).is_none());
    }

    #[test]
    fn uniform_axial_field_is_sampled_exactly_and_outside_is_nan() {
        // A_phi = B0 r / 2 is a uniform B_z = B0 (exact in P1 and P2).
        let b0 = 0.7;
        for order in [crate::mesh::Order::Linear, crate::mesh::Order::Quadratic] {
            let m = one_triangle(order);
            let a: Vec<f64> = m.points.iter().map(|p| b0 * p[0] / 2.0).collect();
            let pr = probe_line(&m, &a, "l", [1.05, 0.1], [3.05, 0.1], 20);
            assert!((pr.samples[0].r_m - 1.1).abs() < 1e-12);
            assert!((pr.samples[0].b_z_t - b0).abs() < 1e-12);
            assert!(pr.samples[0].b_r_t.abs() < 1e-12);
            assert!(pr.samples[19].b_z_t.is_nan() && pr.samples[19].region.is_empty());
            assert!((pr.samples[19].s_m - 1.95).abs() < 1e-12);
            // the flux of a uniform field through the circle of radius r is pi r^2 B0
            let (p, t, f) = refined_flux(&m, &a, 3);
            assert_eq!(t.len(), 9);
            for (q, v) in p.iter().zip(&f) {
                let exact = std::f64::consts::PI * q[0] * q[0] * b0;
                assert!((v - exact).abs() < 1e-12, "{v} vs {exact}");
            }
        }
    }

    #[test]
    fn block_integrals_of_a_uniform_field_are_its_closed_forms() {
        use crate::materials::{MagneticLaw, MU0};
        // A_phi = B0 r / 2 in a linear region of mu_r: w = B0^2 / (2 mu), H = B0 / mu
        let (b0, mu_r) = (0.7, 500.0);
        let m = one_triangle(crate::mesh::Order::Quadratic);
        let a: Vec<f64> = m.points.iter().map(|p| b0 * p[0] / 2.0).collect();
        let laws = [MagneticLaw::Linear { mu_r }];
        let g = &region_integrals(&m, &a, &laws)[0];
        // the triangle (1,0), (2,0), (1,1): area 1/2, volume 2 pi int r dS = 2 pi (4/3) / 2
        let vol = 2.0 * std::f64::consts::PI * (4.0 / 3.0) / 2.0;
        assert!((g.area_m2 - 0.5).abs() < 1e-12);
        assert!((g.volume_m3 - vol).abs() < 1e-12 * vol);
        let w = b0 * b0 / (2.0 * MU0 * mu_r);
        assert!((g.energy_j - w * vol).abs() < 1e-9 * w * vol);
        assert!(
            (g.coenergy_j - g.energy_j).abs() < 1e-9 * g.energy_j,
            "linear law"
        );
        // mean flux pi B0 <r^2>, <r^2> = int r^2 dS / S = 11/6 for this triangle
        let flux = std::f64::consts::PI * b0 * 11.0 / 6.0;
        assert!(
            (g.mean_flux_wb - flux).abs() < 1e-12 * flux,
            "{}",
            g.mean_flux_wb
        );
        assert!((g.b_mean_t - b0).abs() < 1e-12 && (g.b_max_t - b0).abs() < 1e-12);
        // a region whose every vertex has weight 1 moves rigidly: no force from inside
        assert!(g.force_z_n.abs() < 1e-12, "{}", g.force_z_n);
        let p = point_value(&m, &a, &laws, [1.2, 0.3]).unwrap();
        assert!((p.b_z_t - b0).abs() < 1e-12 && p.b_r_t.abs() < 1e-12);
        assert!((p.h_z_a_per_m - b0 / (MU0 * mu_r)).abs() < 1e-9 * p.h_z_a_per_m);
        assert!((p.mu_r_ratio - mu_r).abs() < 1e-9 * mu_r);
        assert!((p.flux_wb - std::f64::consts::PI * 1.2 * 1.2 * b0).abs() < 1e-12);
        assert!(point_value(&m, &a, &laws, [5.0, 5.0]).is_none());
    }
}
