//! The P1 mesh of a triangulation (step 4's regions and boundary) and the gap morph: dz/dg of
//! every node, checked to keep every region's shape and to invert no element in the gap range.

use super::device::Device;
use crate::geometry::{segment_distance, Geometry};
use crate::mesh::{BoundaryEdge, BoundaryKind, Mesh, MeshError, Order};
use std::collections::HashMap;

/// The region of every triangle: that of its centroid, `polys.len()` (air) outside all.
pub(super) fn cell_regions(
    polys: &[Vec<[f64; 2]>],
    points: &[[f64; 2]],
    triangles: &[[usize; 3]],
) -> Vec<usize> {
    let air = polys.len();
    triangles
        .iter()
        .map(|t| {
            let [a, b, d] = t.map(|k| points[k]);
            let (rc, zc) = ((a[0] + b[0] + d[0]) / 3.0, (a[1] + b[1] + d[1]) / 3.0);
            (0..air)
                .find(|&k| crate::geometry::point_in_polygon(&polys[k], rc, zc))
                .unwrap_or(air)
        })
        .collect()
}

/// The edges with one triangle: on r = 0 the axis, otherwise they must lie on the outer
/// boundary (else the mesher left a hole). Sorted by nodes.
pub(super) fn boundary_edges(
    points: &[[f64; 2]],
    triangles: &[[usize; 3]],
    ext: f64,
    tol: f64,
) -> Result<Vec<BoundaryEdge>, MeshError> {
    let mut edge_faces: HashMap<(usize, usize), (usize, usize, usize)> = HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let e = edge_faces.entry((a.min(b), a.max(b))).or_insert((a, b, 0));
            e.2 += 1;
        }
    }
    let mut boundary = Vec::new();
    for &(a, b, count) in edge_faces.values() {
        if count != 1 {
            continue;
        }
        let (pa, pb) = (points[a], points[b]);
        let kind = if pa[0] == 0.0 && pb[0] == 0.0 {
            BoundaryKind::Axis
        } else {
            let on_outer = |p: [f64; 2]| p[0] >= ext - tol || p[1].abs() >= ext - tol;
            if !(on_outer(pa) && on_outer(pb)) {
                return Err(MeshError::Hole {
                    r_mm: pa[0] * 1e3,
                    z_mm: pa[1] * 1e3,
                });
            }
            BoundaryKind::Outer
        };
        boundary.push(BoundaryEdge {
            nodes: [a, b],
            mid: None,
            kind,
        });
    }
    boundary.sort_by_key(|e| e.nodes);
    Ok(boundary)
}

/// The P1 mesh of `points` (at build gap `g0`) and counter-clockwise `triangles`: cell regions,
/// boundary edges, the gap morph's dz/dg, checked not to invert anywhere in the gap range.
pub(super) fn morphable_p1(
    geom: &Geometry,
    dev: &Device,
    points: Vec<[f64; 2]>,
    triangles: Vec<[usize; 3]>,
    g0: f64,
) -> Result<Mesh, MeshError> {
    let cell_region = cell_regions(&dev.polys, &points, &triangles);
    let mut region_names: Vec<String> = geom.regions.iter().map(|r| r.name.clone()).collect();
    region_names.push("air".into());
    let boundary = boundary_edges(&points, &triangles, dev.ext, dev.tol)?;
    let gap_velocity = gap_velocity_field(geom, &points, g0)?;
    let mesh = Mesh {
        order: Order::Linear,
        points,
        triangles,
        midpoints: None,
        cell_region,
        region_names,
        boundary,
        gap_velocity,
        gap_m: g0,
    };
    check_morph(&mesh, geom.gap.min_m, geom.gap.max_m)?;
    Ok(mesh)
}

/// v(z): linear between breakpoints.
pub(super) fn v_of_z(bp: &[(f64, f64)], z: f64) -> f64 {
    let k = bp.partition_point(|b| b.0 <= z);
    if k == 0 {
        return bp[0].1;
    }
    if k == bp.len() {
        return bp[bp.len() - 1].1;
    }
    let (a, b) = (bp[k - 1], bp[k]);
    a.1 + (b.1 - a.1) * (z - a.0) / (b.0 - a.0)
}

/// dz/dg of every node from the 1-D morph. Horizontal region edges lie on breakpoints and
/// vertical ones stay vertical, so every region keeps its exact shape; the nodes on a slanted
/// edge must move linearly along it (the edge stays straight), or the morph is refused.
pub(super) fn gap_velocity_field(
    geom: &Geometry,
    points: &[[f64; 2]],
    g0: f64,
) -> Result<Vec<f64>, MeshError> {
    let tol = 1e-9 * geom.outer.extent_m;
    let bp: Vec<(f64, f64)> = crate::mesh::structured::z_breakpoints(geom, g0)?
        .iter()
        .map(|c| (c.at(g0), c.gap_factor))
        .collect();
    let v: Vec<f64> = points.iter().map(|p| v_of_z(&bp, p[1])).collect();
    let deforms = |reg: &str, p: [f64; 2], got: f64, want: f64| MeshError::Unsupported {
        region: reg.to_string(),
        problem: format!(
            "the gap morph (nodes move in z by v(z) (g - g0), v linear between the region \
                 edges' z) gives dz/dg = {got:.6} at ({:.4}, {:.4}) mm where the region needs \
                 {want:.6}: its shape would change with the gap",
            p[0] * 1e3,
            p[1] * 1e3
        ),
    };
    for reg in &geom.regions {
        let p = reg.shape.vertices();
        for i in 0..p.len() {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            let (pa, pb) = ([a[0].at(g0), a[1].at(g0)], [b[0].at(g0), b[1].at(g0)]);
            if (pa[0] - pb[0]).abs() <= tol {
                continue; // vertical: any dz/dg keeps it straight
            }
            let len2 = (pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2);
            for (k, q) in points.iter().enumerate() {
                if segment_distance(*q, pa, pb) > tol {
                    continue;
                }
                let t = (((q[0] - pa[0]) * (pb[0] - pa[0]) + (q[1] - pa[1]) * (pb[1] - pa[1]))
                    / len2)
                    .clamp(0.0, 1.0);
                let want = (1.0 - t) * a[1].gap_factor + t * b[1].gap_factor;
                if (v[k] - want).abs() > 1e-9 {
                    return Err(deforms(&reg.name, *q, v[k], want));
                }
            }
        }
    }
    Ok(v)
}

/// Refuses a morph that would invert an element anywhere in [g_min, g_max]: areas are linear
/// in g (nodes move in z only), so both ends suffice.
pub(super) fn check_morph(mesh: &Mesh, g_min: f64, g_max: f64) -> Result<(), MeshError> {
    for g in [g_min, g_max] {
        let dg = g - mesh.gap_m;
        for t in &mesh.triangles {
            let p = t.map(|k| {
                let q = mesh.points[k];
                [q[0], q[1] + mesh.gap_velocity[k] * dg]
            });
            let area2 = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
            if area2 <= 0.0 {
                return Err(MeshError::MorphInverts {
                    build_gap_um: mesh.gap_m * 1e6,
                    r_mm: p[0][0] * 1e3,
                    z_mm: p[0][1] * 1e3,
                    gap_um: g * 1e6,
                });
            }
        }
    }
    Ok(())
}
