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

/// A structured mesh of [rs[0], rs.last] x [zs[0], zs.last]. Each grid cell is split into two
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
    let cell_region = triangles
        .iter()
        .map(|t| {
            let r = (points[t[0]][0] + points[t[1]][0] + points[t[2]][0]) / 3.0;
            let z = (points[t[0]][1] + points[t[1]][1] + points[t[2]][1]) / 3.0;
            region_of(r, z)
        })
        .collect();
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
    let mut midpoints = None;
    let mut edge_mid: HashMap<(usize, usize), usize> = HashMap::new();
    if order == Order::Quadratic {
        let mut mids = Vec::with_capacity(triangles.len());
        for t in &triangles {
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
        midpoints = Some(mids);
    }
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
