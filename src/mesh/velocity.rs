//! Node velocity fields of shape parameters: V_p = dX/dp at every node of a mesh, its topology
//! fixed, so that X + dp V_p is, to first order, a mesh of the geometry whose region polygons
//! moved by dp times the given vertex velocities.
//!
//! # Method
//! 1. *Attachment* (once per mesh): every vertex lying on an edge of a region polygon (within
//!    1e-9 of the mesh's size) is attached to that edge at its fraction t along it; a vertex at
//!    a polygon corner to the corner. The axis and the outer boundary are attached too.
//! 2. *Boundary values* (per parameter): an attached vertex moves with its edge,
//!    V = (1 - t) V_a + t V_b (V_a, V_b the velocities of the edge's ends). Only the normal
//!    component is imposed on a horizontal or vertical edge (the tangential one is left to the
//!    extension, so nodes slide along a straight face and a moving corner drags its faces'
//!    nodes smoothly); both on a slanted edge, a fillet's chord or at a corner; V_r = 0 on the
//!    axis; V = 0 on the outer boundary. Two attachments imposing different values on one
//!    component (a region's edge moving off another's it shares) mean the parameter alone
//!    would change the topology: refused ([`MeshError::ParameterTears`]), to be varied with the
//!    values it is tied to.
//! 3. *Extension* (per parameter, two back-substitutions): each free component solves the
//!    Laplace equation with the Jacobian-stiffened coefficient 1/|T| (small cells, as the gap
//!    layers, move nearly rigidly): K_ij = sum_T grad L_i . grad L_j, factorized once per
//!    component for the mesh.
//! 4. P2 midpoints move with the mean of their edge's ends (cells stay straight).
//!
//! The field is the derivative of a morph whose boundary nodes stay on the moved polygon edges
//! for finite steps too (fixed t on slanted edges, sliding on straight faces), so a fixed
//! topology follows the geometry while no cell inverts.

use faer::linalg::solvers::{ShapeCore, Solve};
use faer::sparse::{SparseColMat, Triplet};
use faer::Side;

use super::{BoundaryKind, Mesh, MeshError};

/// How a component of a vertex is set.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fix {
    /// By the Laplace extension.
    Free,
    /// Zero (axis, outer boundary).
    Zero,
    /// By the attached edges.
    Edge,
}

/// A vertex on a region polygon's edge: region, edge (from vertex `edge` to `edge + 1`) and
/// fraction t along it.
#[derive(Debug, Clone, Copy)]
struct Attach {
    region: usize,
    edge: usize,
    t: f64,
    /// Imposes (r, z).
    fixes: [bool; 2],
}

/// One scalar Laplace extension: the free vertices, their numbering and the factorization.
struct Extension {
    /// vertex -> free index (`usize::MAX` when set).
    index: Vec<usize>,
    /// The stiffness between free and set vertices: (free index, vertex, value).
    coupling: Vec<(usize, usize, f64)>,
    llt: Option<faer::sparse::linalg::solvers::Llt<usize, f64>>,
}

/// The velocity-field builder of one mesh (see the module docs).
pub struct ParameterMorph {
    n_nodes: usize,
    attach: Vec<Vec<Attach>>,
    fix: Vec<[Fix; 2]>,
    ext: [Extension; 2],
    /// P2: (midpoint, end, end).
    midpoints: Vec<(usize, usize, usize)>,
    points: Vec<[f64; 2]>,
    /// Number of vertices of each region polygon.
    polygon_sizes: Vec<usize>,
    /// Region names (for errors).
    names: Vec<String>,
}

fn on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2], tol: f64) -> Option<f64> {
    let (dr, dz) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dr * dr + dz * dz;
    if len2 == 0.0 {
        return None;
    }
    let t = ((p[0] - a[0]) * dr + (p[1] - a[1]) * dz) / len2;
    if !(-1e-12..=1.0 + 1e-12).contains(&t) {
        return None;
    }
    let q = [a[0] + t * dr, a[1] + t * dz];
    let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
    (d <= tol).then_some(t.clamp(0.0, 1.0))
}

impl ParameterMorph {
    /// Attaches the vertices of `mesh` to the region polygons `polygons` (metres, at the mesh's
    /// gap, in the order of the geometry's regions) and factorizes the two extensions.
    pub fn new(mesh: &Mesh, polygons: &[Vec<[f64; 2]>]) -> Result<ParameterMorph, MeshError> {
        let nv = mesh.vertex_count();
        let scale = mesh
            .points
            .iter()
            .fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()));
        let tol = 1e-9 * scale;
        let mut fix = vec![[Fix::Free; 2]; nv];
        for e in &mesh.boundary {
            for &n in &e.nodes {
                match e.kind {
                    BoundaryKind::Axis => fix[n][0] = Fix::Zero,
                    BoundaryKind::Outer => fix[n] = [Fix::Zero; 2],
                }
            }
        }
        let mut attach = vec![Vec::new(); nv];
        for (k, poly) in polygons.iter().enumerate() {
            let m = poly.len();
            for e in 0..m {
                let (a, b) = (poly[e], poly[(e + 1) % m]);
                let horizontal = (a[1] - b[1]).abs() <= tol;
                let vertical = (a[0] - b[0]).abs() <= tol;
                for (v, p) in mesh.points[..nv].iter().enumerate() {
                    let Some(t) = on_segment(*p, a, b, tol) else {
                        continue;
                    };
                    let corner = t * ((a[0] - b[0]).hypot(a[1] - b[1])) <= tol
                        || (1.0 - t) * ((a[0] - b[0]).hypot(a[1] - b[1])) <= tol;
                    let fixes = if corner || !(horizontal || vertical) {
                        [true, true]
                    } else {
                        [vertical, horizontal]
                    };
                    for c in 0..2 {
                        if fixes[c] && fix[v][c] == Fix::Free {
                            fix[v][c] = Fix::Edge;
                        }
                    }
                    attach[v].push(Attach {
                        region: k,
                        edge: e,
                        t,
                        fixes,
                    });
                }
            }
        }
        let ext = [
            Extension::new(mesh, nv, &fix, 0)?,
            Extension::new(mesh, nv, &fix, 1)?,
        ];
        let mut midpoints = Vec::new();
        if let Some(mids) = &mesh.midpoints {
            for (t, m) in mesh.triangles.iter().zip(mids) {
                for k in 0..3 {
                    midpoints.push((m[k], t[k], t[(k + 1) % 3]));
                }
            }
            midpoints.sort_unstable();
            midpoints.dedup_by_key(|x| x.0);
        }
        Ok(ParameterMorph {
            n_nodes: mesh.points.len(),
            attach,
            fix,
            ext,
            midpoints,
            points: mesh.points[..nv].to_vec(),
            polygon_sizes: polygons.iter().map(Vec::len).collect(),
            names: mesh.region_names.clone(),
        })
    }

    /// The node velocities (all nodes, m per unit of the parameter) for the polygon vertex
    /// velocities `vertex_velocity` (per region, per polygon vertex, [dr, dz] per unit).
    pub fn velocity(&self, vertex_velocity: &[Vec<[f64; 2]>]) -> Result<Vec<[f64; 2]>, MeshError> {
        let sizes: Vec<usize> = vertex_velocity.iter().map(Vec::len).collect();
        if sizes != self.polygon_sizes {
            return Err(MeshError::Unsupported {
                region: "(shape parameter)".into(),
                problem: format!(
                    "vertex velocities for polygons of {sizes:?} vertices, the mesh follows {:?}",
                    self.polygon_sizes
                ),
            });
        }
        let nv = self.fix.len();
        let mut set = vec![[0.0f64; 2]; nv];
        let vmax = vertex_velocity
            .iter()
            .flatten()
            .fold(0.0f64, |m, v| m.max(v[0].abs()).max(v[1].abs()));
        let tol = 1e-9 * vmax.max(f64::MIN_POSITIVE);
        for (v, set_v) in set.iter_mut().enumerate() {
            let mut seen: [Option<(f64, usize)>; 2] = [None, None];
            for at in &self.attach[v] {
                let poly = &vertex_velocity[at.region];
                let (a, b) = (poly[at.edge], poly[(at.edge + 1) % poly.len()]);
                for c in 0..2 {
                    if !at.fixes[c] {
                        continue;
                    }
                    let val = (1.0 - at.t) * a[c] + at.t * b[c];
                    let want = if self.fix[v][c] == Fix::Zero {
                        Some((0.0, usize::MAX))
                    } else {
                        seen[c]
                    };
                    match want {
                        Some((w, other)) if (w - val).abs() > tol => {
                            return Err(self.tears(v, c, at.region, other));
                        }
                        _ => seen[c] = Some((val, at.region)),
                    }
                }
            }
            for c in 0..2 {
                if self.fix[v][c] == Fix::Edge {
                    set_v[c] = seen[c].map_or(0.0, |s| s.0);
                }
            }
        }
        let mut out = vec![[0.0; 2]; self.n_nodes];
        for c in 0..2 {
            let free = self.ext[c].solve(&set, c);
            for v in 0..nv {
                out[v][c] = match self.ext[c].index[v] {
                    usize::MAX => set[v][c],
                    i => free[i],
                };
            }
        }
        for &(m, a, b) in &self.midpoints {
            out[m] = [0.5 * (out[a][0] + out[b][0]), 0.5 * (out[a][1] + out[b][1])];
        }
        Ok(out)
    }

    fn tears(&self, v: usize, c: usize, region: usize, other: usize) -> MeshError {
        MeshError::ParameterTears {
            r_mm: self.points[v][0] * 1e3,
            z_mm: self.points[v][1] * 1e3,
            component: if c == 0 { "r" } else { "z" },
            region: self.names.get(region).cloned().unwrap_or_default(),
            other: self
                .names
                .get(other)
                .cloned()
                .unwrap_or_else(|| "the axis or outer boundary".into()),
        }
    }
}

/// Area and barycentric gradients of a straight triangle.
fn gradients(v: &[[f64; 2]; 3]) -> (f64, [[f64; 2]; 3]) {
    let (r0, z0) = (v[0][0], v[0][1]);
    let (r1, z1) = (v[1][0], v[1][1]);
    let (r2, z2) = (v[2][0], v[2][1]);
    let det = (r1 - r0) * (z2 - z0) - (r2 - r0) * (z1 - z0);
    let inv = 1.0 / det;
    (
        0.5 * det,
        [
            [(z1 - z2) * inv, (r2 - r1) * inv],
            [(z2 - z0) * inv, (r0 - r2) * inv],
            [(z0 - z1) * inv, (r1 - r0) * inv],
        ],
    )
}

impl Extension {
    /// The Laplace extension of component `c`: free vertices are those `fix` leaves free.
    fn new(mesh: &Mesh, nv: usize, fix: &[[Fix; 2]], c: usize) -> Result<Extension, MeshError> {
        let mut index = vec![usize::MAX; nv];
        let mut nf = 0;
        for v in 0..nv {
            if fix[v][c] == Fix::Free {
                index[v] = nf;
                nf += 1;
            }
        }
        let mut trip = Vec::new();
        let mut coupling = Vec::new();
        for t in &mesh.triangles {
            let p = t.map(|k| mesh.points[k]);
            let (_, gl) = gradients(&p);
            for i in 0..3 {
                let fi = index[t[i]];
                if fi == usize::MAX {
                    continue;
                }
                for j in 0..3 {
                    let k = gl[i][0] * gl[j][0] + gl[i][1] * gl[j][1];
                    match index[t[j]] {
                        usize::MAX => coupling.push((fi, t[j], k)),
                        fj => trip.push(Triplet::new(fi, fj, k)),
                    }
                }
            }
        }
        let llt = if nf == 0 {
            None
        } else {
            let k = SparseColMat::<usize, f64>::try_new_from_triplets(nf, nf, &trip)
                .map_err(|e| MeshError::Degenerate(format!("velocity extension: {e:?}")))?;
            Some(k.sp_cholesky(Side::Lower).map_err(|e| {
                MeshError::Degenerate(format!(
                    "velocity extension: a free region not connected to a fixed boundary \
                     ({e:?})"
                ))
            })?)
        };
        Ok(Extension {
            index,
            coupling,
            llt,
        })
    }

    /// The free values of component `c` given the set ones.
    fn solve(&self, set: &[[f64; 2]], c: usize) -> Vec<f64> {
        let Some(llt) = &self.llt else {
            return Vec::new();
        };
        let n = llt.nrows();
        let mut rhs = faer::Mat::<f64>::zeros(n, 1);
        for &(i, v, k) in &self.coupling {
            rhs[(i, 0)] -= k * set[v][c];
        }
        let x = llt.solve(&rhs);
        (0..n).map(|i| x[(i, 0)]).collect()
    }
}

/// A separable piecewise-linear morph for devices whose region polygons have only horizontal
/// and vertical edges (the structured mesher's designs): the distinct r values of the
/// vertices are breakpoints of a map r -> R(r), the z values of a map z -> Z(z), each linear
/// between breakpoints; moving a breakpoint moves every node by the hat function of its
/// interval. Inside the device's bounding box the moved mesh follows the moved polygons
/// exactly for any step (not only to first order) and no cell inverts while the breakpoints
/// keep their order; around the box the motion decays linearly to zero over `margin` (the
/// r-motion with the distance in z from the box, the z-motion with the distance in r), so the
/// axis and everything beyond the margin stay fixed.
///
/// It can move a breakpoint only as a whole: a parameter that moves some but not all of the
/// vertices on one line needs [`ParameterMorph`] (see [`GridMorph::breakpoint_velocities`]).
#[derive(Debug, Clone)]
pub struct GridMorph {
    /// Breakpoints in r, m, increasing: 0 (the axis), the vertices' r values, the box's edge
    /// plus the margin.
    pub r: Vec<f64>,
    /// Breakpoints in z, m, increasing: the box's bottom minus the margin, the vertices' z
    /// values, its top plus the margin.
    pub z: Vec<f64>,
    /// Per node: its interval and fraction in r (None beyond the last breakpoint).
    node_r: Vec<Option<(usize, f64)>>,
    /// Per node: its interval and fraction in z (None outside).
    node_z: Vec<Option<(usize, f64)>>,
    /// Per node: the weight of the r-motion (1 within the device's z range, down to 0 at the
    /// margin) and of the z-motion (1 within its r range).
    weight: Vec<[f64; 2]>,
    /// P2: (midpoint, end, end): midpoints move with the mean of their ends (cells stay
    /// straight).
    midpoints: Vec<(usize, usize, usize)>,
}

/// Two coordinates closer than this (m) are one breakpoint.
const BREAKPOINT_TOL: f64 = 1e-10;

fn interval(bp: &[f64], x: f64) -> Option<(usize, f64)> {
    let n = bp.len();
    if x < bp[0] - BREAKPOINT_TOL || x > bp[n - 1] + BREAKPOINT_TOL {
        return None;
    }
    let i = bp.partition_point(|&b| b <= x).clamp(1, n - 1) - 1;
    let t = ((x - bp[i]) / (bp[i + 1] - bp[i])).clamp(0.0, 1.0);
    Some((i, t))
}

fn distinct(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() <= BREAKPOINT_TOL);
    v
}

impl GridMorph {
    /// The morph of `mesh` for the region polygons `polygons` (m, at the mesh's gap); None
    /// when an edge is neither horizontal nor vertical (or there are no polygons).
    pub fn new(mesh: &Mesh, polygons: &[Vec<[f64; 2]>], margin: f64) -> Option<GridMorph> {
        let pts: Vec<[f64; 2]> = polygons.iter().flatten().copied().collect();
        if pts.is_empty() || margin.is_nan() || margin <= 0.0 {
            return None;
        }
        for p in polygons {
            for i in 0..p.len() {
                let (a, b) = (p[i], p[(i + 1) % p.len()]);
                let axis =
                    (a[0] - b[0]).abs() <= BREAKPOINT_TOL || (a[1] - b[1]).abs() <= BREAKPOINT_TOL;
                if !axis {
                    return None;
                }
            }
        }
        let rmax = pts.iter().map(|p| p[0]).fold(0.0, f64::max);
        let zmin = pts.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        let zmax = pts.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
        let mut r: Vec<f64> = pts
            .iter()
            .map(|p| p[0])
            .filter(|&x| x > BREAKPOINT_TOL)
            .collect();
        r.push(0.0);
        r.push(rmax + margin);
        let mut z: Vec<f64> = pts.iter().map(|p| p[1]).collect();
        z.push(zmin - margin);
        z.push(zmax + margin);
        let (r, z) = (distinct(r), distinct(z));
        let ramp = |d: f64| (1.0 - d / margin).clamp(0.0, 1.0);
        let weight = mesh
            .points
            .iter()
            .map(|p| {
                let dz = (zmin - p[1]).max(p[1] - zmax).max(0.0);
                let dr = (p[0] - rmax).max(0.0);
                [ramp(dz), ramp(dr)]
            })
            .collect();
        let mut midpoints = Vec::new();
        if let Some(mids) = &mesh.midpoints {
            for (t, m) in mesh.triangles.iter().zip(mids) {
                for e in 0..3 {
                    midpoints.push((m[e], t[e], t[(e + 1) % 3]));
                }
            }
        }
        Some(GridMorph {
            midpoints,
            node_r: mesh.points.iter().map(|p| interval(&r, p[0])).collect(),
            node_z: mesh.points.iter().map(|p| interval(&z, p[1])).collect(),
            r,
            z,
            weight,
        })
    }

    /// The breakpoint velocities (per r and z breakpoint, m per unit) that move the polygon
    /// vertices with `vertex_velocity` (per region, per vertex, m per unit; `polygons` as in
    /// [`GridMorph::new`]); None when some vertices on one line move differently from others
    /// (or a vertex of the axis or the box's margin lines would move).
    pub fn breakpoint_velocities(
        &self,
        polygons: &[Vec<[f64; 2]>],
        vertex_velocity: &[Vec<[f64; 2]>],
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let mut vr: Vec<Option<f64>> = vec![None; self.r.len()];
        let mut vz: Vec<Option<f64>> = vec![None; self.z.len()];
        let same = |slot: &mut Option<f64>, v: f64| -> bool {
            match slot {
                None => {
                    *slot = Some(v);
                    true
                }
                Some(w) => (*w - v).abs() <= 1e-9 * (w.abs() + v.abs()) + 1e-15,
            }
        };
        for (poly, vel) in polygons.iter().zip(vertex_velocity) {
            if vel.len() != poly.len() {
                return None;
            }
            for (p, v) in poly.iter().zip(vel) {
                let ir = self
                    .r
                    .iter()
                    .position(|&b| (b - p[0]).abs() <= BREAKPOINT_TOL)?;
                let iz = self
                    .z
                    .iter()
                    .position(|&b| (b - p[1]).abs() <= BREAKPOINT_TOL)?;
                if !same(&mut vr[ir], v[0]) || !same(&mut vz[iz], v[1]) {
                    return None;
                }
            }
        }
        let (nr, nz) = (self.r.len(), self.z.len());
        let fixed_moves = vr[0].is_some_and(|v| v != 0.0)
            || vr[nr - 1].is_some_and(|v| v != 0.0)
            || vz[0].is_some_and(|v| v != 0.0)
            || vz[nz - 1].is_some_and(|v| v != 0.0);
        if fixed_moves {
            return None;
        }
        Some((
            vr.into_iter().map(|v| v.unwrap_or(0.0)).collect(),
            vz.into_iter().map(|v| v.unwrap_or(0.0)).collect(),
        ))
    }

    /// The node velocities for breakpoint velocities `vr`, `vz` (m per unit).
    pub fn velocity(&self, vr: &[f64], vz: &[f64]) -> Vec<[f64; 2]> {
        let hat = |iv: Option<(usize, f64)>, v: &[f64]| {
            iv.map_or(0.0, |(i, t)| (1.0 - t) * v[i] + t * v[i + 1])
        };
        let mut v: Vec<[f64; 2]> = self
            .node_r
            .iter()
            .zip(&self.node_z)
            .zip(&self.weight)
            .map(|((&ir, &iz), w)| [w[0] * hat(ir, vr), w[1] * hat(iz, vz)])
            .collect();
        for &(m, a, b) in &self.midpoints {
            v[m] = [0.5 * (v[a][0] + v[b][0]), 0.5 * (v[a][1] + v[b][1])];
        }
        v
    }
}
