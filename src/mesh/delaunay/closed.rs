//! The Delaunay mesh with anisotropic gap layers: the gap closed for the triangulation, then
//! opened into structured layers.
//!
//! A thin gap meshed by a 2-D isotropic mesher costs elements of the layer height h = g/N along
//! the whole gap and a graded band of them around it: ~L / ((growth - 1) h) vertices for a gap
//! of length L (24,039 P2 nodes for the chamfered reference pole at 10 um with one layer,
//! against 2,709 for the structured mesher's layered strip). This path gives the Delaunay mesh
//! the structured mesher's strip instead:
//! 1. Every gap band (the strips of one base and one pair of gap factors) is closed: the
//!    regions are triangulated at g = 0, where each band is one horizontal line from the axis
//!    to the outer boundary. The size field is `fine_size` on region edges and min(g0 / N,
//!    `fine_size`) at the ends of every strip (the gap corners, where the field is singular),
//!    graded at `growth` from both.
//! 2. Each band line is opened: its vertices get N copies, the triangles above it take the top
//!    copy, and N layers of rectangles (split into two right triangles) fill the opening. The
//!    columns are the line's vertices: fine at the gap corners, `fine_size` along the faces and
//!    growing in the far air, so the layer cells are as long as the faces' elements and g/N
//!    high (aspect up to ~10 at 10 um in the device, larger in the far air), right triangles at
//!    every gap.
//! 3. Nodes move by the same 1-D morph of z as everywhere: the copy k of a band vertex has
//!    dz/dg = f_lo + (f_hi - f_lo) k / N; every other node v(z) between the breakpoints at
//!    g = 0. The mesh is returned at the build gap g0.
//!
//! The path applies when every band runs from the axis to the outer boundary at every layer
//! (through air and any region, stopping only where it would open a sliver), no
//! region vanishes at g = 0 and the region edges' z-coordinates keep their order at g = 0
//! (coinciding only in pairs that bound a band). Otherwise `mesh` falls back to the column path
//! (`super::mesh_columns`), e.g. for a gap face ending in a tangent fillet, which would make a
//! zero-angle cusp at g = 0.

use super::device::{band_run, edge_hits, Device, Obstacles, Strip};
use super::morph::{morphable_p1, v_of_z};
use super::pslg::{split_at_vertices, VertexTable};
use super::size::{SizeField, SizeSeg};
use super::too_large;
use super::triangulate::{constrained_triangulation, extract_triangles, refine_to_size};
use crate::geometry::Geometry;
use crate::mesh::{Mesh, MeshError};

/// A gap band: the strips that share a base z and a pair of gap factors (one line at g = 0).
#[derive(Debug, Clone)]
struct Band {
    base: f64,
    f_lo: f64,
    f_hi: f64,
    /// r of every strip end (the gap corners), m.
    corners: Vec<f64>,
}

/// The bands of `strips`, or None when the closed path does not apply (see the module docs).
fn bands(
    geom: &Geometry,
    dev: &Device,
    dev0: &Device,
    strips: &[Strip],
    n: usize,
    g0: f64,
) -> Option<Vec<Band>> {
    let tol = dev.tol;
    if strips.is_empty() {
        return None;
    }
    let mut bands = group_bands(strips, tol)?;
    if !lines_reach_the_boundaries(dev, strips, n, g0) {
        return None;
    }
    // No region vanishes when the gaps close.
    if dev0
        .polys
        .iter()
        .any(|p| polygon_area(p).abs() <= tol * tol)
    {
        return None;
    }
    // The breakpoints keep their order at g = 0, coinciding only in the pairs bounding a band.
    let bp = super::super::structured::z_breakpoints(geom, g0).ok()?;
    for w in bp.windows(2) {
        let d = w[1].base_m - w[0].base_m;
        let bounds_a_band = bands.iter().any(|b| {
            (w[0].base_m - b.base).abs() <= tol
                && (w[0].gap_factor - b.f_lo).abs() < 1e-12
                && (w[1].gap_factor - b.f_hi).abs() < 1e-12
        });
        if !(d > tol || (d.abs() <= tol && bounds_a_band)) {
            return None;
        }
    }
    for b in &mut bands {
        b.corners.sort_by(f64::total_cmp);
        super::super::structured::dedup_sorted(&mut b.corners, tol);
    }
    Some(bands)
}

/// The strips grouped into bands (same base z and gap factors, within `tol`); None when two
/// bands would close onto one line.
fn group_bands(strips: &[Strip], tol: f64) -> Option<Vec<Band>> {
    let mut bands: Vec<Band> = Vec::new();
    for s in strips {
        let same = |b: &Band| {
            (b.base - s.base).abs() <= tol
                && (b.f_lo - s.f_lo).abs() < 1e-12
                && (b.f_hi - s.f_hi).abs() < 1e-12
        };
        match bands.iter_mut().find(|b| same(b)) {
            Some(b) => b.corners.extend([s.r0, s.r1]),
            None => {
                if bands.iter().any(|b| (b.base - s.base).abs() <= tol) {
                    return None; // two bands would close onto one line
                }
                bands.push(Band {
                    base: s.base,
                    f_lo: s.f_lo,
                    f_hi: s.f_hi,
                    corners: vec![s.r0, s.r1],
                });
            }
        }
    }
    Some(bands)
}

/// Whether every layer line of every strip (`n` layers at build gap `g0`) runs from its
/// mouths to the axis and the outer boundary.
fn lines_reach_the_boundaries(dev: &Device, strips: &[Strip], n: usize, g0: f64) -> bool {
    let tol = dev.tol;
    // Every layer line of every strip runs from its mouths to the axis and the outer boundary.
    // It may cross regions that move rigidly (unlike the column path's lines): the morph is a
    // function of z alone, so such a region's interior stretches in the band's z-range anyway,
    // and its edges keep their shape (checked by `gap_velocity_field`).
    let through = vec![false; dev.polys.len()];
    let obs = Obstacles {
        rigid: &through,
        ..dev.obstacles()
    };
    for s in strips {
        for k in 0..=n {
            let (z, _) = s.line(k, n, g0);
            let left = s.r0 <= tol || {
                let run = band_run(&obs, z, s.r0, -1.0, 0.0);
                run.last().is_some_and(|&r| r <= tol)
            };
            let right = {
                let run = band_run(&obs, z, s.r1, 1.0, dev.ext);
                run.last().is_some_and(|&r| r >= dev.ext - tol)
            };
            if !(left && right) {
                return false;
            }
        }
    }
    true
}

fn polygon_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// The constraints at g = 0: every region edge, the outer boundary and every band line from
/// the axis to the outer boundary, split where it meets a region edge.
fn closed_pslg(dev0: &Device, bands: &[Band]) -> (VertexTable, Vec<(usize, usize)>) {
    let mut vt = VertexTable {
        points: Vec::new(),
        tol: dev0.tol,
    };
    let mut edges = Vec::new();
    let mut edge = |vt: &mut VertexTable, a: [f64; 2], b: [f64; 2]| {
        let (a, b) = (vt.id(a), vt.id(b));
        edges.push((a, b));
    };
    for p in &dev0.polys {
        for i in 0..p.len() {
            edge(&mut vt, p[i], p[(i + 1) % p.len()]);
        }
    }
    let ext = dev0.ext;
    let corners = [[0.0, -ext], [ext, -ext], [ext, ext], [0.0, ext]];
    for i in 0..4 {
        edge(&mut vt, corners[i], corners[(i + 1) % 4]);
    }
    for b in bands {
        let mut rs = vec![0.0, ext];
        for (lo, hi) in edge_hits(&dev0.polys, b.base, dev0.tol) {
            rs.extend([lo, hi]);
        }
        rs.retain(|&r| (0.0..=ext).contains(&r));
        rs.sort_by(f64::total_cmp);
        super::super::structured::dedup_sorted(&mut rs, dev0.tol);
        for w in rs.windows(2) {
            edge(&mut vt, [w[0], b.base], [w[1], b.base]);
        }
    }
    (vt, edges)
}

/// The size field at g = 0: `fine_size` on region edges, min(layer height at g0, `fine_size`)
/// at every gap corner (a point source).
fn closed_size_field(
    c: &crate::geometry::MeshControls,
    dev0: &Device,
    bands: &[Band],
    n: usize,
    g0: f64,
) -> SizeField {
    let corners = bands.iter().flat_map(|b| {
        let h = ((b.f_hi - b.f_lo) * g0 / n as f64).min(c.fine_size_m);
        b.corners.iter().map(move |&r| SizeSeg {
            a: [r, b.base],
            b: [r, b.base],
            h,
        })
    });
    SizeField::from_edges(c, dev0, corners)
}

/// Opens the line z = `z_b` of a triangulation into `n` layers: every vertex on it (within
/// `tol`; snapped onto it) gets copies 1..=n at the same position (copy 0 is the vertex
/// itself), the triangles above the line take copy n, and each pair of neighbouring line
/// vertices gets a column of n rectangles, each split into two counter-clockwise triangles
/// (counter-clockwise once copy k sits above copy k - 1). Returns (node, k) for every node of
/// the opened line. The caller moves the copies apart.
fn open_line(
    points: &mut Vec<[f64; 2]>,
    triangles: &mut Vec<[usize; 3]>,
    z_b: f64,
    n: usize,
    tol: f64,
) -> Vec<(usize, usize)> {
    let mut on: Vec<usize> = (0..points.len())
        .filter(|&i| (points[i][1] - z_b).abs() <= tol)
        .collect();
    on.sort_by(|&a, &b| points[a][0].total_cmp(&points[b][0]));
    let mut slot = vec![usize::MAX; points.len()];
    let mut copies: Vec<Vec<usize>> = Vec::with_capacity(on.len());
    for (j, &v) in on.iter().enumerate() {
        points[v][1] = z_b;
        slot[v] = j;
        let mut c = vec![v];
        for _ in 1..=n {
            points.push(points[v]);
            c.push(points.len() - 1);
        }
        copies.push(c);
    }
    for t in triangles.iter_mut() {
        let zc = (points[t[0]][1] + points[t[1]][1] + points[t[2]][1]) / 3.0;
        if zc > z_b {
            for v in t.iter_mut() {
                if *v < slot.len() && slot[*v] != usize::MAX {
                    *v = copies[slot[*v]][n];
                }
            }
        }
    }
    for j in 0..on.len().saturating_sub(1) {
        let (left, right) = (&copies[j], &copies[j + 1]);
        for k in 0..n {
            let (a, b, c, d) = (left[k], right[k], right[k + 1], left[k + 1]);
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    copies
        .iter()
        .flat_map(|c| c.iter().enumerate().map(|(k, &v)| (v, k)))
        .collect()
}

/// The P1 mesh with anisotropic gap layers (module docs), or None when this path does not
/// apply; `dev` and `strips` at build gap `g0`.
pub(super) fn mesh(
    geom: &Geometry,
    dev: &Device,
    strips: &[Strip],
    g0: f64,
) -> Result<Option<(Mesh, usize)>, MeshError> {
    let c = &geom.mesh;
    let n = c.gap_layers.max(1);
    let dev0 = Device::at(geom, 0.0);
    let Some(bands) = bands(geom, dev, &dev0, strips, n, g0) else {
        return Ok(None);
    };

    // 1. The triangulation with every gap closed.
    let (vt, raw) = closed_pslg(&dev0, &bands);
    let segs = split_at_vertices(&vt, &raw);
    let field = closed_size_field(c, &dev0, &bands, n, g0);
    let estimate = field.estimated_vertices(2.0 * dev.ext * dev.ext);
    if estimate > c.max_nodes as f64 {
        return Err(too_large(estimate, c.max_nodes));
    }
    let mut cdt = constrained_triangulation(&vt, &segs, &[], &field, c.max_nodes)?;
    refine_to_size(&mut cdt, &field, c.max_nodes)?;
    let (mut points, mut triangles) = extract_triangles(&cdt, dev.tol)?;

    // 2. Open every band; 3. the morph's dz/dg at g = 0, and the nodes moved to g0.
    let bp: Vec<(f64, f64)> = super::super::structured::z_breakpoints(geom, g0)?
        .iter()
        .map(|c| (c.base_m, c.gap_factor))
        .collect();
    let mut layer_v: Vec<Option<f64>> = Vec::new();
    for b in &bands {
        let opened = open_line(&mut points, &mut triangles, b.base, n, dev.tol);
        layer_v.resize(points.len(), None);
        for (node, k) in opened {
            layer_v[node] = Some(b.f_lo + (b.f_hi - b.f_lo) * k as f64 / n as f64);
        }
    }
    if points.len() > c.max_nodes {
        return Err(too_large(points.len() as f64, c.max_nodes));
    }
    layer_v.resize(points.len(), None);
    for (p, v) in points.iter_mut().zip(&layer_v) {
        let v = v.unwrap_or_else(|| v_of_z(&bp, p[1]));
        p[1] += v * g0;
    }
    let mesh = morphable_p1(geom, dev, points, triangles, g0)?;
    Ok(Some((mesh, n)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opening_a_line_adds_n_copies_per_vertex_and_two_triangles_per_layer_and_column() {
        // Two triangles above and two below the line z = 0 through (0,0), (1,0), (2,0).
        let mut points = vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0], [1.0, -1.0]];
        let mut tris = vec![[0, 1, 3], [1, 2, 3], [0, 4, 1], [1, 4, 2]];
        let n = 3;
        let opened = open_line(&mut points, &mut tris, 0.0, n, 1e-12);
        assert_eq!(points.len(), 5 + 3 * n);
        assert_eq!(opened.len(), 3 * (n + 1));
        assert_eq!(tris.len(), 4 + 2 * 2 * n);
        // Move copy k up by k: every triangle is counter-clockwise, and the total area is
        // the original 2 plus the opening's 2 x 3.
        let mut moved = points.clone();
        for &(v, k) in &opened {
            moved[v][1] += k as f64;
        }
        for &(v, _) in opened.iter().filter(|&&(_, k)| k == n) {
            assert_eq!(points[v][1], 0.0);
        }
        // Nodes above the line move with the top copy.
        moved[3][1] += n as f64;
        let area = |t: &[usize; 3]| {
            let [a, b, c] = t.map(|k| moved[k]);
            0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
        };
        assert!(tris.iter().all(|t| area(t) > 0.0));
        let total: f64 = tris.iter().map(area).sum();
        assert!((total - (2.0 + 2.0 * n as f64)).abs() < 1e-12, "{total}");
        // The triangles above use the top copies only.
        for t in &tris[..2] {
            assert!(t.iter().all(|&v| v == 3 || v >= 5));
        }
    }
}
