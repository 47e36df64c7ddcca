//! Structured tensor-product triangle meshes of rectangles, for verification (manufactured
//! solutions, closed-form magnetostatics) independent of the geometry mesher.

use std::collections::HashMap;

use crate::mesh::{BoundaryEdge, BoundaryKind, Mesh, Order};

/// Grid lines: the concatenation of segments (from, to, intervals), each uniformly divided.
pub fn lines(segments: &[(f64, f64, usize)]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for &(a, b, n) in segments {
        let n = n.max(1);
        for k in 0..=n {
            let x = a + (b - a) * k as f64 / n as f64;
            if out.last().is_none_or(|&l| x > l + 1e-15 * (1.0 + x.abs())) {
                out.push(x);
            }
        }
    }
    out
}

/// Grid lines from `a` to `b` with first interval `h0` at `a`, growing geometrically by `ratio`
/// until the interval reaches `hmax`, then uniform; the last point is exactly `b`.
pub fn graded(a: f64, b: f64, h0: f64, ratio: f64, hmax: f64) -> Vec<f64> {
    let sign = if b >= a { 1.0 } else { -1.0 };
    let len = (b - a).abs();
    let mut t = vec![0.0];
    let mut h = h0;
    while *t.last().unwrap_or(&0.0) + h < len * (1.0 - 1e-9) {
        let x = t.last().copied().unwrap_or(0.0) + h;
        t.push(x);
        h = (h * ratio).min(hmax);
    }
    let nt = t.len();
    if nt > 1 && len - t[nt - 1] < 0.3 * h {
        t[nt - 1] = len;
    } else {
        t.push(len);
    }
    t.iter().map(|x| a + sign * x).collect()
}

/// A structured mesh of `[rs[0], rs.last] x [zs[0], zs.last]`. Each grid cell is split into two
/// counter-clockwise triangles; `region_of(r, z)` (at the triangle centroid) returns an index
/// into `names`; `gap_velocity(r, z)` is evaluated at every node. Edges at r = 0 are `Axis`,
/// the others `Outer`.
pub fn structured(
    rs: &[f64],
    zs: &[f64],
    order: Order,
    names: &[&str],
    region_of: impl Fn(f64, f64) -> usize,
    gap_velocity: impl Fn(f64, f64) -> f64,
) -> Mesh {
    let (nr, nz) = (rs.len(), zs.len());
    let mut points = Vec::with_capacity(nr * nz);
    for &z in zs {
        for &r in rs {
            points.push([r, z]);
        }
    }
    let triangles = grid_triangles(nr, nz);
    let cell_region = triangles
        .iter()
        .map(|t| {
            let r = (points[t[0]][0] + points[t[1]][0] + points[t[2]][0]) / 3.0;
            let z = (points[t[0]][1] + points[t[1]][1] + points[t[2]][1]) / 3.0;
            region_of(r, z)
        })
        .collect();
    let boundary = grid_boundary(rs, nr, nz);
    let mut edge_mid: HashMap<(usize, usize), usize> = HashMap::new();
    let midpoints =
        (order == Order::Quadratic).then(|| edge_midpoints(&mut points, &triangles, &mut edge_mid));
    let boundary = boundary
        .into_iter()
        .map(|(a, b, kind)| BoundaryEdge {
            nodes: [a, b],
            mid: edge_mid.get(&(a.min(b), a.max(b))).copied(),
            kind,
        })
        .collect();
    let gv = points.iter().map(|p| gap_velocity(p[0], p[1])).collect();
    Mesh {
        order,
        points,
        triangles,
        midpoints,
        cell_region,
        region_names: names.iter().map(|s| s.to_string()).collect(),
        boundary,
        gap_velocity: gv,
        gap_m: 0.0,
    }
}

/// The triangles of an `nr` x `nz` node grid (row-major from the bottom left), two per
/// grid cell, counter-clockwise, the diagonal alternating.
fn grid_triangles(nr: usize, nz: usize) -> Vec<[usize; 3]> {
    let id = |i: usize, j: usize| j * nr + i;
    let mut triangles = Vec::new();
    for j in 0..nz - 1 {
        for i in 0..nr - 1 {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            // alternate the diagonal for a less biased mesh
            if (i + j) % 2 == 0 {
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            } else {
                triangles.push([a, b, d]);
                triangles.push([b, c, d]);
            }
        }
    }
    triangles
}

/// The boundary edges of an `nr` x `nz` node grid over the r lines `rs`: (from, to, kind),
/// the r = `rs[0]` side the axis when it is at r = 0.
fn grid_boundary(rs: &[f64], nr: usize, nz: usize) -> Vec<(usize, usize, BoundaryKind)> {
    let id = |i: usize, j: usize| j * nr + i;
    let mut boundary = Vec::new();
    let axis_r = rs[0] == 0.0;
    for j in 0..nz - 1 {
        boundary.push((
            id(0, j),
            id(0, j + 1),
            if axis_r {
                BoundaryKind::Axis
            } else {
                BoundaryKind::Outer
            },
        ));
        boundary.push((id(nr - 1, j), id(nr - 1, j + 1), BoundaryKind::Outer));
    }
    for i in 0..nr - 1 {
        boundary.push((id(i, 0), id(i + 1, 0), BoundaryKind::Outer));
        boundary.push((id(i, nz - 1), id(i + 1, nz - 1), BoundaryKind::Outer));
    }
    boundary
}

/// The P2 midpoints of `triangles`, one new point per edge (appended to `points`, recorded
/// in `edge_mid` by the edge's sorted ends), per triangle in edge order 01, 12, 20.
fn edge_midpoints(
    points: &mut Vec<[f64; 2]>,
    triangles: &[[usize; 3]],
    edge_mid: &mut HashMap<(usize, usize), usize>,
) -> Vec<[usize; 3]> {
    let mut mids = Vec::with_capacity(triangles.len());
    for t in triangles {
        let mut m = [0; 3];
        for (k, (a, b)) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
            .into_iter()
            .enumerate()
        {
            let key = (a.min(b), a.max(b));
            m[k] = *edge_mid.entry(key).or_insert_with(|| {
                points.push([
                    0.5 * (points[a][0] + points[b][0]),
                    0.5 * (points[a][1] + points[b][1]),
                ]);
                points.len() - 1
            });
        }
        mids.push(m);
    }
    mids
}

/// Region indices of [`pot_core`].
pub const POT_AIR: usize = 0;
/// Region index of the pot core's steel.
pub const POT_STEEL: usize = 1;
/// Region index of the coil.
pub const POT_COIL: usize = 2;
/// Region index of the plate.
pub const POT_PLATE: usize = 3;
/// Region index of the shaft.
pub const POT_SHAFT: usize = 4;

/// Mesh controls of [`pot_core`].
#[derive(Debug, Clone, Copy)]
pub struct PotCoreMesh {
    /// Largest element size inside the device, m.
    pub h_device_m: f64,
    /// Element layers across the gap.
    pub gap_layers: usize,
    /// Air box: r in [0, extent], z in [zc - extent, zc + extent], m.
    pub extent_m: f64,
}

impl Default for PotCoreMesh {
    fn default() -> Self {
        PotCoreMesh {
            h_device_m: 0.4e-3,
            gap_layers: 2,
            extent_m: 30e-3,
        }
    }
}

/// A pot-core actuator like the paper's (15 mm diameter): a steel cup (centre pole r 1.2-2.5
/// mm around an air bore, outer wall r 6.0-7.5 mm, base z 0-0.8 mm, pole faces at z = 3 mm), a
/// coil r 2.7-5.8 mm, z 1.0-2.9 mm, a steel plate r 0-7.5 mm at z 3+g .. 3.8+g and an aluminium
/// shaft r 0-1 mm on top of it, z 3.8+g .. 5+g. The gap layer z in [3, 3+g] stretches
/// (gap velocity linear across it, 1 above). Structured, so the topology is the same for
/// every gap. Region order: [`POT_AIR`], [`POT_STEEL`], [`POT_COIL`], [`POT_PLATE`], [`POT_SHAFT`].
pub fn pot_core(order: Order, gap_m: f64, c: &PotCoreMesh) -> Mesh {
    let mm = 1e-3;
    let h = c.h_device_m;
    let seg = |a: f64, b: f64| (a, b, ((b - a) / h).ceil().max(1.0) as usize);
    let mut rs = lines(&[
        seg(0.0, 1.0 * mm),
        seg(1.0 * mm, 1.2 * mm),
        seg(1.2 * mm, 2.5 * mm),
        seg(2.5 * mm, 2.7 * mm),
        seg(2.7 * mm, 5.8 * mm),
        seg(5.8 * mm, 6.0 * mm),
        seg(6.0 * mm, 7.5 * mm),
    ]);
    let r_out = graded(7.5 * mm, c.extent_m, h, 1.3, c.extent_m / 6.0);
    rs.extend_from_slice(&r_out[1..]);
    // fixed lines below the gap, moving lines above
    let zc = 2.5 * mm;
    let below = lines(&[
        seg(0.0, 0.8 * mm),
        seg(0.8 * mm, 1.0 * mm),
        seg(1.0 * mm, 2.9 * mm),
        seg(2.9 * mm, 3.0 * mm),
    ]);
    let above_rel = lines(&[seg(0.0, 0.8 * mm), seg(0.8 * mm, 2.0 * mm)]); // offsets from 3+g
    let z_bot = graded(0.0, zc - c.extent_m, h, 1.3, c.extent_m / 6.0);
    let top_rel = graded(
        2.0 * mm,
        zc + c.extent_m - 3.0 * mm,
        h,
        1.3,
        c.extent_m / 6.0,
    );
    let mut zs: Vec<f64> = z_bot.iter().rev().copied().collect();
    zs.pop();
    zs.extend_from_slice(&below);
    let z_gap0 = zs.len() - 1;
    for k in 1..c.gap_layers {
        zs.push(3.0 * mm + gap_m * k as f64 / c.gap_layers as f64);
    }
    let moving_from = zs.len();
    for &o in above_rel.iter().chain(top_rel[1..].iter()) {
        zs.push(3.0 * mm + gap_m + o);
    }
    let _ = z_gap0;
    let z_split = zs[moving_from];
    let region = move |r: f64, z: f64| pot_core_region(r, z, gap_m);
    let gv = move |_r: f64, z: f64| {
        if z >= z_split - 1e-12 {
            1.0
        } else if z > 3.0e-3 {
            ((z - 3.0e-3) / gap_m).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    let mut m = structured(
        &rs,
        &zs,
        order,
        &["air", "steel", "coil", "plate", "shaft"],
        region,
        gv,
    );
    m.gap_m = gap_m;
    m
}

/// The region of [`pot_core`] at (r, z), m, for the gap `gap_m`.
fn pot_core_region(r: f64, z: f64, gap_m: f64) -> usize {
    let mm = 1e-3;
    let g = gap_m;
    let (r, z) = (r / mm, z / mm);
    let gz = g / mm;
    if z > 3.0 + gz && z < 3.8 + gz && r < 7.5 {
        POT_PLATE
    } else if z > 3.8 + gz && z < 5.0 + gz && r < 1.0 {
        POT_SHAFT
    } else if (2.7..5.8).contains(&r) && (1.0..2.9).contains(&z) {
        POT_COIL
    } else if z > 0.0 && z < 3.0 && r < 7.5 {
        let window = r > 2.5 && r < 6.0 && z > 0.8;
        let bore = r < 1.2 && z > 0.8;
        if window || bore {
            POT_AIR
        } else {
            POT_STEEL
        }
    } else {
        POT_AIR
    }
}
