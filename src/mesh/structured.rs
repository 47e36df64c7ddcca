//! The graded tensor-product mesher for geometries built from rectangles and axis-aligned
//! polygons.
//!
//! # Method
//! 1. Breakpoints: every region edge in r and in z, the axis and the outer boundary. The
//!    z-breakpoints are [`Coord`]s (base + factor g), so a line of the plate moves with g.
//! 2. A 1-D size function in each direction: `fine_size` at every region edge, `g/N` at the two
//!    lines bounding a gap (N = `gap_layers`), growing linearly with distance at rate
//!    `growth - 1` (i.e. neighbouring cells differ by about the factor `growth`), capped by
//!    `size` inside the device box and rising to `far_size` outside it.
//! 3. Each interval between consecutive breakpoints gets n = ceil(int dx/h) cells, placed by
//!    equidistributing int dx/h (a gap interval gets exactly N uniform layers).
//! 4. Every grid cell lies inside exactly one region (or the air) because region edges are grid
//!    lines; it is split into two right triangles.
//!
//! # Morphing
//! A z-line at fraction s of the interval between breakpoints z_k(g) and z_{k+1}(g) sits at
//! z(g) = (1 - s) z_k(g) + s z_{k+1}(g), which is linear in g: z(g) = z(g0) + v (g - g0) with
//! v = (1 - s) f_k + s f_{k+1} (`Mesh::gap_velocity`). Lines in the gap stretch, lines of the
//! plate translate, the air above the plate compresses towards the fixed outer boundary. The
//! breakpoints are checked to stay strictly ordered at both ends of the gap range, hence for
//! every gap in it, so no element inverts and the topology never changes.
//!
//! # Limits
//! Polygons with an edge that is neither horizontal nor vertical are refused
//! ([`MeshError::Unsupported`]; `mesh.method = "auto"` sends them to the Delaunay mesher).
//! Fine lines run through the whole domain, so far from the device the cells become long and
//! thin (large aspect ratio, small minimum angle, while the largest angle stays 90 deg); the
//! quality report states this per region. `cargo bench --bench mesher` measures what that
//! costs in force accuracy against the Delaunay mesh (`validation/geometry_mesh.md`).

use super::{BoundaryEdge, BoundaryKind, Mesh, MeshError, Order};
use crate::geometry::{Coord, Geometry, Shape};

/// A z-grid line: position at the build gap and dz/dg.
#[derive(Debug, Clone, Copy)]
pub(super) struct ZLine {
    pub z0: f64,
    pub v: f64,
}

/// The 1-D grids of a structured mesh.
#[derive(Debug, Clone)]
pub(super) struct Grid {
    pub r: Vec<f64>,
    pub z: Vec<ZLine>,
    pub gap_layers: usize,
}

fn tol_of(geom: &Geometry) -> f64 {
    super::breakpoint_tolerance_m(geom)
}

/// Sorts and merges values closer than `tol`.
pub(super) fn dedup_sorted(v: &mut Vec<f64>, tol: f64) {
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() <= tol);
}

/// True when every region edge is horizontal or vertical at gap `gap`.
pub(super) fn is_axis_aligned(geom: &Geometry, gap: f64) -> bool {
    check_axis_aligned(geom, gap).is_ok()
}

/// Refuses shapes with slanted edges.
fn check_axis_aligned(geom: &Geometry, gap: f64) -> Result<(), MeshError> {
    for reg in &geom.regions {
        if let Shape::Polygon(_) = reg.shape {
            let p = reg.shape.polygon_at(gap);
            for i in 0..p.len() {
                let (a, b) = (p[i], p[(i + 1) % p.len()]);
                if (a[0] - b[0]).abs() > tol_of(geom) && (a[1] - b[1]).abs() > tol_of(geom) {
                    return Err(MeshError::Unsupported {
                        region: reg.name.clone(),
                        problem: format!(
                            "polygon edge {i}-{} from ({:.4}, {:.4}) mm to ({:.4}, {:.4}) mm is \
                             neither horizontal nor vertical; the structured mesher supports \
                             rectangles and axis-aligned polygons only (mesh.method = \
                             \"delaunay\" meshes any straight-edged polygon)",
                            (i + 1) % p.len(),
                            a[0] * 1e3,
                            a[1] * 1e3,
                            b[0] * 1e3,
                            b[1] * 1e3
                        ),
                    });
                }
            }
        }
    }
    Ok(())
}

/// A breakpoint with its target size.
#[derive(Debug, Clone, Copy)]
struct Break {
    x: f64,
    h: f64,
}

/// The 1-D size function: min of cones around breakpoints and of the cap.
struct SizeFn<'a> {
    breaks: &'a [Break],
    slope: f64,
    size: f64,
    far: f64,
    lo: f64,
    hi: f64,
}

impl SizeFn<'_> {
    fn h(&self, x: f64) -> f64 {
        let d = if x < self.lo {
            self.lo - x
        } else if x > self.hi {
            x - self.hi
        } else {
            0.0
        };
        let mut h = (self.size + self.slope * d).min(self.far);
        for b in self.breaks {
            h = h.min(b.h + self.slope * (x - b.x).abs());
        }
        h
    }

    /// Samples of (x, int_a^x dt/h) on [a, b], marching with steps h/4 (h changes by at
    /// most 50 % per step since its slope is below 2), or None past `cap` cells.
    fn phi(&self, a: f64, b: f64, cap: f64) -> Option<(Vec<f64>, Vec<f64>)> {
        // First pass without storage: refuse before allocating.
        let steps = self.march(a, b, cap, |_, _| {})?;
        let mut xs = Vec::with_capacity(steps + 1);
        let mut phi = Vec::with_capacity(steps + 1);
        xs.push(a);
        phi.push(0.0);
        self.march(a, b, cap, |x, p| {
            xs.push(x);
            phi.push(p);
        })?;
        Some((xs, phi))
    }

    /// Marches from a to b, calling `visit(x, phi(x))` at every step; the number of steps, or
    /// None once phi exceeds `cap`.
    fn march(&self, a: f64, b: f64, cap: f64, mut visit: impl FnMut(f64, f64)) -> Option<usize> {
        let (mut x, mut inv, mut phi, mut steps) = (a, 1.0 / self.h(a), 0.0, 0usize);
        while x < b {
            let step = (0.25 * self.h(x)).min(b - x);
            let xn = if b - (x + step) < 1e-3 * step {
                b
            } else {
                x + step
            };
            let invn = 1.0 / self.h(xn);
            phi += 0.5 * (inv + invn) * (xn - x);
            visit(xn, phi);
            (x, inv) = (xn, invn);
            steps += 1;
            if phi > cap || !phi.is_finite() {
                return None;
            }
        }
        Some(steps)
    }

    /// Nodes strictly inside (a, b), equidistributing int dx/h; None past `cap` cells.
    fn interior_nodes(&self, a: f64, b: f64, cap: f64) -> Option<Vec<f64>> {
        let (xs, phi) = self.phi(a, b, cap)?;
        Some(equidistribute(&xs, &phi))
    }
}

/// Given samples (x, phi(x)) of a nondecreasing phi = int dx/h from phi = 0, the n - 1 interior
/// points (n = ceil(phi_end), at least 1) that split phi into n equal parts, by linear
/// interpolation between the samples.
pub(super) fn equidistribute(xs: &[f64], phi: &[f64]) -> Vec<f64> {
    let total = phi[phi.len() - 1];
    let n = total.ceil().max(1.0) as usize;
    let mut out = Vec::with_capacity(n.saturating_sub(1));
    let mut k = 0;
    for j in 1..n {
        let target = total * j as f64 / n as f64;
        while phi[k + 1] < target {
            k += 1;
        }
        let t = (target - phi[k]) / (phi[k + 1] - phi[k]);
        out.push(xs[k] + t * (xs[k + 1] - xs[k]));
    }
    out
}

fn region_z_coords(geom: &Geometry) -> Vec<Coord> {
    let mut out = Vec::new();
    for reg in &geom.regions {
        match &reg.shape {
            Shape::Rect { z0, z1, .. } => out.extend([*z0, *z1]),
            Shape::Polygon(p) => out.extend(p.iter().map(|v| v[1])),
        }
    }
    out
}

fn region_r_coords(geom: &Geometry) -> Vec<f64> {
    let mut out = Vec::new();
    for reg in &geom.regions {
        match &reg.shape {
            Shape::Rect { r0, r1, .. } => out.extend([r0.base_m, r1.base_m]),
            Shape::Polygon(p) => out.extend(p.iter().map(|v| v[0].base_m)),
        }
    }
    out
}

/// The z-coordinates of every region edge and of the outer boundary, deduplicated on (base,
/// factor) and sorted at `g0`: the breakpoints of the 1-D gap morph that both meshers use.
/// Refuses edges that cross or coincide anywhere in the gap range, so the morph
/// z -> z + v(z) (g - g0) is strictly increasing for every gap of the range.
pub(super) fn z_breakpoints(geom: &Geometry, g0: f64) -> Result<Vec<Coord>, MeshError> {
    let tol = tol_of(geom);
    let ext = geom.outer.extent_m;
    let mut zc = region_z_coords(geom);
    zc.push(Coord {
        base_m: -ext,
        gap_factor: 0.0,
    });
    zc.push(Coord {
        base_m: ext,
        gap_factor: 0.0,
    });
    zc.sort_by(|a, b| {
        a.at(g0)
            .total_cmp(&b.at(g0))
            .then(a.gap_factor.total_cmp(&b.gap_factor))
    });
    zc.dedup_by(|a, b| {
        (a.base_m - b.base_m).abs() <= tol && (a.gap_factor - b.gap_factor).abs() < 1e-12
    });
    for w in zc.windows(2) {
        for g in [geom.gap.min_m, geom.gap.max_m, g0] {
            if w[1].at(g) - w[0].at(g) <= tol {
                return Err(MeshError::EdgesCross {
                    lower_mm: w[0].base_m * 1e3,
                    lower_factor: w[0].gap_factor,
                    upper_mm: w[1].base_m * 1e3,
                    upper_factor: w[1].gap_factor,
                    gap_um: g * 1e6,
                });
            }
        }
    }
    Ok(zc)
}

/// Builds the r and z grids at build gap `g0`.
pub(super) fn grids(geom: &Geometry, g0: f64) -> Result<Grid, MeshError> {
    check_axis_aligned(geom, g0)?;
    // z breakpoints: Coords, deduplicated on (base, factor), sorted at g0.
    let zc = z_breakpoints(geom, g0)?;
    // Refuse absurd requests before allocating: each 1-D grid is capped while it is built,
    // then the product.
    let cap = geom.mesh.max_nodes as f64;
    let r = r_lines(geom, cap)?;
    let (z, gap_layers) = z_lines(geom, &zc, g0, cap)?;
    let nodes = r.len() as f64 * z.len() as f64;
    if nodes > cap {
        return Err(too_large(geom, nodes));
    }
    Ok(Grid { r, z, gap_layers })
}

/// The refusal of a grid of `estimated_nodes` nodes (over `mesh.max_nodes`).
fn too_large(geom: &Geometry, estimated_nodes: f64) -> MeshError {
    MeshError::TooLarge {
        estimated_nodes,
        max_nodes: geom.mesh.max_nodes,
    }
}

/// The r grid lines: the region edges, the axis and the outer extent, graded between them
/// by the size function (fine at the edges); refused beyond `cap` lines.
fn r_lines(geom: &Geometry, cap: f64) -> Result<Vec<f64>, MeshError> {
    let c = &geom.mesh;
    let tol = tol_of(geom);
    let ext = geom.outer.extent_m;
    let mut rb = region_r_coords(geom);
    let r_dev_hi = rb.iter().cloned().fold(0.0, f64::max);
    rb.push(0.0);
    rb.push(ext);
    dedup_sorted(&mut rb, tol);
    let r_breaks: Vec<Break> = rb
        .iter()
        .filter(|&&x| x > tol && x < ext - tol)
        .map(|&x| Break {
            x,
            h: c.fine_size_m,
        })
        .collect();
    let r_size = SizeFn {
        breaks: &r_breaks,
        slope: c.growth - 1.0,
        size: c.size_m,
        far: c.far_size_m,
        lo: 0.0,
        hi: r_dev_hi,
    };
    let mut r = vec![0.0];
    for w in rb.windows(2) {
        let nodes = r_size
            .interior_nodes(w[0], w[1], cap)
            .ok_or_else(|| too_large(geom, f64::INFINITY))?;
        r.extend(nodes);
        r.push(w[1]);
        if r.len() as f64 > cap {
            return Err(too_large(geom, r.len() as f64));
        }
    }
    Ok(r)
}

/// The z grid lines at `g0` between the breakpoints `zc`, each with its gap factor: `layers`
/// uniform layers across each gap, graded by the size function elsewhere; refused beyond
/// `cap` lines. Returns them with the fewest layers across a gap (0 without a gap).
fn z_lines(
    geom: &Geometry,
    zc: &[Coord],
    g0: f64,
    cap: f64,
) -> Result<(Vec<ZLine>, usize), MeshError> {
    let c = &geom.mesh;
    let tol = tol_of(geom);
    let ext = geom.outer.extent_m;
    let is_gap =
        |a: &Coord, b: &Coord| (a.base_m - b.base_m).abs() <= tol && b.gap_factor > a.gap_factor;
    let layers = c.gap_layers;
    let mut z_breaks: Vec<Break> = Vec::new();
    for (k, zk) in zc.iter().enumerate() {
        let x = zk.at(g0);
        if x <= -ext + tol || x >= ext - tol {
            continue;
        }
        let mut h = c.fine_size_m;
        if k > 0 && is_gap(&zc[k - 1], zk) {
            h = h.min((zk.at(g0) - zc[k - 1].at(g0)) / layers as f64);
        }
        if k + 1 < zc.len() && is_gap(zk, &zc[k + 1]) {
            h = h.min((zc[k + 1].at(g0) - x) / layers as f64);
        }
        z_breaks.push(Break { x, h });
    }
    let zs_dev: Vec<f64> = region_z_coords(geom).iter().map(|z| z.at(g0)).collect();
    let z_size = SizeFn {
        breaks: &z_breaks,
        slope: c.growth - 1.0,
        size: c.size_m,
        far: c.far_size_m,
        lo: zs_dev.iter().cloned().fold(f64::INFINITY, f64::min),
        hi: zs_dev.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    };
    let mut z = vec![ZLine {
        z0: zc[0].at(g0),
        v: zc[0].gap_factor,
    }];
    let mut gap_layers = usize::MAX;
    for w in zc.windows(2) {
        let (a, b) = (w[0].at(g0), w[1].at(g0));
        let interior: Vec<f64> = if is_gap(&w[0], &w[1]) {
            gap_layers = gap_layers.min(layers);
            (1..layers)
                .map(|j| a + (b - a) * j as f64 / layers as f64)
                .collect()
        } else {
            z_size
                .interior_nodes(a, b, cap)
                .ok_or_else(|| too_large(geom, f64::INFINITY))?
        };
        for x in interior.into_iter().chain(std::iter::once(b)) {
            let s = (x - a) / (b - a);
            z.push(ZLine {
                z0: x,
                v: (1.0 - s) * w[0].gap_factor + s * w[1].gap_factor,
            });
        }
        if let Some(last) = z.last_mut() {
            last.z0 = b;
            last.v = w[1].gap_factor;
        }
        if z.len() as f64 > cap {
            return Err(too_large(geom, z.len() as f64));
        }
    }
    if gap_layers == usize::MAX {
        gap_layers = 0;
    }
    Ok((z, gap_layers))
}

/// Builds the P1 mesh of a grid at build gap `g0`.
pub(super) fn mesh_from_grid(geom: &Geometry, grid: &Grid, g0: f64) -> Mesh {
    let (nr, nz) = (grid.r.len() - 1, grid.z.len() - 1);
    let stride = nr + 1;
    let mut points = Vec::with_capacity((nr + 1) * (nz + 1));
    let mut gap_velocity = Vec::with_capacity(points.capacity());
    for zl in &grid.z {
        for &r in &grid.r {
            points.push([r, zl.z0]);
            gap_velocity.push(zl.v);
        }
    }
    let polys: Vec<Vec<[f64; 2]>> = geom
        .regions
        .iter()
        .map(|r| r.shape.polygon_at(g0))
        .collect();
    let bboxes: Vec<[f64; 4]> = polys
        .iter()
        .map(|p| {
            p.iter()
                .fold([f64::MAX, f64::MIN, f64::MAX, f64::MIN], |b, v| {
                    [
                        b[0].min(v[0]),
                        b[1].max(v[0]),
                        b[2].min(v[1]),
                        b[3].max(v[1]),
                    ]
                })
        })
        .collect();
    let air = geom.regions.len();
    let mut region_names: Vec<String> = geom.regions.iter().map(|r| r.name.clone()).collect();
    region_names.push("air".into());
    let mut triangles = Vec::with_capacity(2 * nr * nz);
    let mut cell_region = Vec::with_capacity(2 * nr * nz);
    for j in 0..nz {
        let zc = 0.5 * (grid.z[j].z0 + grid.z[j + 1].z0);
        for i in 0..nr {
            let rc = 0.5 * (grid.r[i] + grid.r[i + 1]);
            let reg = (0..air)
                .find(|&k| {
                    let b = bboxes[k];
                    rc > b[0]
                        && rc < b[1]
                        && zc > b[2]
                        && zc < b[3]
                        && (matches!(geom.regions[k].shape, Shape::Rect { .. })
                            || crate::geometry::point_in_polygon(&polys[k], rc, zc))
                })
                .unwrap_or(air);
            let (p00, p10) = (j * stride + i, j * stride + i + 1);
            let (p01, p11) = (p00 + stride, p10 + stride);
            triangles.push([p00, p10, p11]);
            triangles.push([p00, p11, p01]);
            cell_region.push(reg);
            cell_region.push(reg);
        }
    }
    let boundary = grid_boundary(nr, nz);
    Mesh {
        order: Order::Linear,
        points,
        triangles,
        midpoints: None,
        cell_region,
        region_names,
        boundary,
        gap_velocity,
        gap_m: g0,
    }
}

/// The boundary edges of an `nr` x `nz` cell grid: the axis (r = 0) and the outer boundary
/// on the other three sides.
fn grid_boundary(nr: usize, nz: usize) -> Vec<BoundaryEdge> {
    let stride = nr + 1;
    let mut boundary = Vec::with_capacity(2 * (nr + nz));
    for j in 0..nz {
        let a = j * stride;
        boundary.push(BoundaryEdge {
            nodes: [a + stride, a],
            mid: None,
            kind: BoundaryKind::Axis,
        });
        let b = j * stride + nr;
        boundary.push(BoundaryEdge {
            nodes: [b, b + stride],
            mid: None,
            kind: BoundaryKind::Outer,
        });
    }
    for i in 0..nr {
        boundary.push(BoundaryEdge {
            nodes: [i, i + 1],
            mid: None,
            kind: BoundaryKind::Outer,
        });
        let t = nz * stride + i;
        boundary.push(BoundaryEdge {
            nodes: [t + 1, t],
            mid: None,
            kind: BoundaryKind::Outer,
        });
    }
    boundary
}
