//! The constrained Delaunay mesher (spade) with a graded size field, gap layers in aligned
//! columns, and the same one-dimensional gap morph as the structured mesher.
//!
//! # Two paths
//! - **Closed gaps** (`closed.rs`, taken whenever it applies): the regions are triangulated with
//!   every gap closed (g = 0), then each gap is opened into N structured layers whose columns
//!   are the closed line's vertices: one layer height wide at the gap corners, `fine_size` along
//!   the faces. Anisotropic gap cells, as in the structured mesher's gap strip: the chamfered
//!   reference pole's start mesh at 10 um has 4,879 P2 nodes instead of 24,039.
//! - **Columns** (below, the fallback, e.g. for a gap face that ends in a tangent fillet): the
//!   gap's lines are constraints at the build gap, subdivided at the layer height: isotropic
//!   gap cells, ~L / ((growth - 1) h) vertices for a gap of length L and layer height h.
//!
//! # Method (columns)
//! 1. A planar straight-line graph: every region edge and the outer boundary (axis, bottom,
//!    right, top). A gap is a horizontal top edge of one region facing a bottom edge of another
//!    whose z-coordinates share their base and differ only by a multiple of g (as in the
//!    structured mesher), over the two edges' overlap in r. Its N - 1 interior lines
//!    (N = `gap_layers`) and its two faces are continued out of both mouths through the air,
//!    along region edges and through regions that stretch with g, until a rigid region, the
//!    axis, the outer boundary or `size` beyond the device's bounding box. A collar line one
//!    layer beyond each face, inside the body, keeps the body's triangles from encroaching on
//!    a face. Segments are split at every vertex lying on them, so shared and collinear edges
//!    become identical constraints.
//! 2. A 2-D size function h(p) = min(cap(p), min over segments of (h_s + (growth - 1) d(p, s))):
//!    `h_s` is `fine_size` on region edges and min(gap height / N, `fine_size`) on the lines of
//!    a gap; `cap` is `size` inside the device's bounding box and grows with the distance from
//!    it up to `far_size`. Each segment is subdivided by equidistributing int ds/h, except the
//!    lines of a gap, which all share one set of columns: the layers are rectangles split into
//!    right triangles, and stay right triangles when the gap is morphed.
//! 3. spade's Ruppert-Chew refinement with a 25 deg minimum-angle limit, then, until no
//!    triangle has an edge longer than 1.5 h(centroid), the centroids of the triangles that are
//!    too large are inserted and the refinement is repeated. Every refinement has an explicit
//!    vertex budget (`mesh.max_nodes`) and its completion is checked; a rough estimate refuses
//!    absurd requests before any triangulation.
//! 4. Triangles take the region of their centroid; boundary edges on r = 0 are the axis, all
//!    others must lie on the outer boundary.
//!
//! # Morphing
//! Nodes move in z only, by v(z) (g - g0), where v is linear between the breakpoints given by
//! every region's z-coordinates (v = each coordinate's gap factor; 0 at the outer boundary):
//! the field of the structured mesher. Horizontal region edges lie on breakpoints and vertical
//! ones stay vertical, so every region keeps its exact shape at every gap; a slanted edge must
//! see v linear along it or the mesh is refused. A triangle's area is linear in g, so checking
//! that every area stays positive at both ends of the gap range proves that no element inverts
//! anywhere in it. Triangles in the layer that stretches but outside the gap lines (past the
//! line ends, in the far air) are distorted by the morph: `MeshQuality` at each gap reports it.
//!
//! # Measured (`cargo bench --bench mesher`, `validation/geometry_mesh.md`)
//! On `reference.toml` the Delaunay mesh has 25 deg minimum angle and aspect ratio below 4 at
//! its build gap, against 0.02-0.2 deg and up to ~2000 for the structured mesh; for the same
//! force error it needs a similar number of nodes, but it takes 10-50x longer to build and its
//! morph raises the largest angle to ~170 deg past the line ends, where the structured mesh
//! keeps 90 deg.

use super::{BoundaryEdge, BoundaryKind, Mesh, MeshError, Order};
use crate::geometry::{segment_distance, Geometry, MeshControls, Shape};
use spade::handles::FixedVertexHandle;
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};
use std::collections::HashMap;

/// Minimum angle asked of the refinement, degrees.
pub(super) const ANGLE_LIMIT_DEG: f64 = 25.0;
/// A triangle is too large when its longest edge exceeds this multiple of h(centroid).
const SIZE_SLACK: f64 = 1.5;
/// Rounds of size-driven insertion before giving up.
const MAX_SIZE_ROUNDS: usize = 60;
/// spade works in mm (coordinates of order 1-100).
const TO_MM: f64 = 1e3;

type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

mod closed;

/// A gap: between the top edge of one region (z = base + f_lo g) and the bottom edge of
/// another (z = base + f_hi g), over r in [r0, r1].
#[derive(Debug, Clone, Copy)]
struct Strip {
    r0: f64,
    r1: f64,
    base: f64,
    f_lo: f64,
    f_hi: f64,
}

impl Strip {
    /// z and dz/dg of line k (0 = lower face, n = upper face) at gap g.
    fn line(&self, k: usize, n: usize, g: f64) -> (f64, f64) {
        let v = self.f_lo + (self.f_hi - self.f_lo) * k as f64 / n as f64;
        (self.base + v * g, v)
    }
}

/// A segment of the size field.
#[derive(Debug, Clone, Copy)]
struct SizeSeg {
    a: [f64; 2],
    b: [f64; 2],
    h: f64,
}

/// The 2-D size function (m).
struct SizeField {
    segs: Vec<SizeSeg>,
    slope: f64,
    size: f64,
    far: f64,
    bbox: [f64; 4],
}

impl SizeField {
    fn h(&self, p: [f64; 2]) -> f64 {
        let dr = (self.bbox[0] - p[0]).max(p[0] - self.bbox[1]).max(0.0);
        let dz = (self.bbox[2] - p[1]).max(p[1] - self.bbox[3]).max(0.0);
        let mut h = (self.size + self.slope * (dr * dr + dz * dz).sqrt()).min(self.far);
        for s in &self.segs {
            // Cheap reject: the cone cannot beat h from farther than (h - h_s) / slope.
            let reach = (h - s.h) / self.slope;
            if reach <= 0.0 {
                continue;
            }
            let lo_r = s.a[0].min(s.b[0]) - reach;
            let hi_r = s.a[0].max(s.b[0]) + reach;
            let lo_z = s.a[1].min(s.b[1]) - reach;
            let hi_z = s.a[1].max(s.b[1]) + reach;
            if p[0] < lo_r || p[0] > hi_r || p[1] < lo_z || p[1] > hi_z {
                continue;
            }
            h = h.min(s.h + self.slope * segment_distance(p, s.a, s.b));
        }
        h
    }

    /// Parameters t in (0, 1) of the interior points that subdivide segment a-b so that
    /// int ds/h is equal between consecutive points; None past `cap` points.
    fn subdivide(&self, a: [f64; 2], b: [f64; 2], cap: f64) -> Option<Vec<f64>> {
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let at = |t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        let (mut ts, mut phi) = (vec![0.0], vec![0.0]);
        let (mut t, mut inv) = (0.0, 1.0 / self.h(a));
        while t < 1.0 {
            let step = (0.25 * self.h(at(t)) / len).min(1.0 - t);
            let tn = if 1.0 - (t + step) < 1e-3 * step {
                1.0
            } else {
                t + step
            };
            let invn = 1.0 / self.h(at(tn));
            let p = phi[phi.len() - 1] + 0.5 * (inv + invn) * (tn - t) * len;
            if p > cap || !p.is_finite() {
                return None;
            }
            ts.push(tn);
            phi.push(p);
            (t, inv) = (tn, invn);
        }
        Some(super::structured::equidistribute(&ts, &phi))
    }

    /// A rough upper estimate of the vertex count (a graded band of density ~1.15/h^2 around
    /// every segment, plus the capped interior), to refuse absurd requests before meshing.
    fn estimated_vertices(&self, domain_area: f64) -> f64 {
        let band: f64 = self
            .segs
            .iter()
            .map(|s| {
                let l = ((s.b[0] - s.a[0]).powi(2) + (s.b[1] - s.a[1]).powi(2)).sqrt();
                // A point source (l = 0): a graded disc out to where its cone meets `size`.
                let disc = 1.15 * std::f64::consts::TAU / (self.slope * self.slope)
                    * (self.size / s.h).max(1.0).ln();
                2.3 * l / (self.slope * s.h) + 1.0 + if l == 0.0 { disc } else { 0.0 }
            })
            .sum();
        let dev = (self.bbox[1] - self.bbox[0]) * (self.bbox[3] - self.bbox[2]);
        band + 1.15 * dev / (self.size * self.size) + 1.15 * domain_area / (self.far * self.far)
    }
}

/// The common gap factor of a region whose z-coordinates all move alike (None if it
/// stretches with g).
fn rigid_factor(shape: &Shape) -> Option<f64> {
    let z = shape.z_coords();
    let f = z[0].gap_factor;
    z.iter()
        .all(|c| (c.gap_factor - f).abs() < 1e-12)
        .then_some(f)
}

/// Gaps between horizontal top edges and bottom edges that differ only by a multiple of g.
fn find_strips(geom: &Geometry, tol: f64) -> Vec<Strip> {
    let mut tops = Vec::new();
    let mut bottoms = Vec::new();
    for reg in &geom.regions {
        let p = reg.shape.vertices();
        for i in 0..p.len() {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            let horizontal = (a[1].base_m - b[1].base_m).abs() <= tol
                && (a[1].gap_factor - b[1].gap_factor).abs() < 1e-12;
            if !horizontal {
                continue;
            }
            let (ra, rb) = (a[0].base_m, b[0].base_m);
            // Counter-clockwise: a top edge runs towards -r, a bottom edge towards +r.
            if ra > rb + tol {
                tops.push((rb, ra, a[1]));
            } else if rb > ra + tol {
                bottoms.push((ra, rb, a[1]));
            }
        }
    }
    let mut out = Vec::new();
    for &(t0, t1, zt) in &tops {
        for &(b0, b1, zb) in &bottoms {
            if (zt.base_m - zb.base_m).abs() > tol || zb.gap_factor <= zt.gap_factor + 1e-12 {
                continue;
            }
            let (r0, r1) = (t0.max(b0), t1.min(b1));
            if r1 - r0 > tol {
                out.push(Strip {
                    r0,
                    r1,
                    base: zt.base_m,
                    f_lo: zt.gap_factor,
                    f_hi: zb.gap_factor,
                });
            }
        }
    }
    out
}

/// Where the horizontal line at height `z` meets the region edges: (r, r) where it crosses an
/// edge, (r_lo, r_hi) over an edge it runs along.
fn edge_hits(polys: &[Vec<[f64; 2]>], z: f64, tol: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for p in polys {
        for i in 0..p.len() {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            let (za, zb) = (a[1] - z, b[1] - z);
            if za.abs() <= tol && zb.abs() <= tol {
                out.push((a[0].min(b[0]), a[0].max(b[0])));
            } else if !((za > tol && zb > tol) || (za < -tol && zb < -tol)) {
                let t = if (zb - za).abs() > 0.0 {
                    (-za / (zb - za)).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let r = a[0] + t * (b[0] - a[0]);
                out.push((r, r));
            }
        }
    }
    out
}

/// Region polygons at the build gap, which of them move rigidly, the outer extent and the
/// geometric tolerance (m).
#[derive(Clone, Copy)]
struct Obstacles<'a> {
    polys: &'a [Vec<[f64; 2]>],
    rigid: &'a [bool],
    ext: f64,
    tol: f64,
}

/// Where a horizontal line at height `z` runs from `r_start` in direction `dir` (+1 or -1):
/// the r of every region edge it crosses or runs along and of its end. It runs through the air,
/// along region edges and through regions that stretch with the gap, and stops at the first
/// rigid region, at the axis or the outer boundary, or at `r_stop`. Empty if it cannot start.
fn band_run(obs: &Obstacles, z: f64, r_start: f64, dir: f64, r_stop: f64) -> Vec<f64> {
    let Obstacles {
        polys,
        rigid,
        ext,
        tol,
    } = *obs;
    let end = if dir > 0.0 {
        r_stop.min(ext) - r_start
    } else {
        r_start - r_stop.max(0.0)
    };
    // Split the run at every edge it crosses and at the ends of every edge it runs along.
    let mut cross: Vec<f64> = edge_hits(polys, z, tol)
        .into_iter()
        .flat_map(|(lo, hi)| [(lo - r_start) * dir, (hi - r_start) * dir])
        .collect();
    cross.push(end);
    cross.sort_by(f64::total_cmp);
    cross.dedup_by(|x, y| (*x - *y).abs() <= tol);
    let mut out = Vec::new();
    let mut from = 0.0;
    for d in cross {
        if d > end + tol || d <= tol {
            continue;
        }
        // A line meeting a region edge at a small angle (a face ending in a tangent fillet)
        // would make a sliver no refinement can fix: the run stops before it.
        let (a, b) = (r_start + dir * from, r_start + dir * d);
        if opens_a_sliver(polys, [a, z], dir, tol) || opens_a_sliver(polys, [b, z], -dir, tol) {
            break;
        }
        // Inside a rigid region when both sides of the interval are (running along its
        // boundary is allowed).
        let mid = r_start + dir * 0.5 * (from + d);
        let delta = 1e3 * tol;
        if polys.iter().zip(rigid).any(|(p, &rg)| {
            rg && crate::geometry::point_in_polygon(p, mid, z + delta)
                && crate::geometry::point_in_polygon(p, mid, z - delta)
        }) {
            break;
        }
        out.push(r_start + dir * d);
        from = d;
    }
    out
}

/// True when a horizontal line leaving `p` in direction `dir` (+1 or -1) would make an angle
/// below 45 deg with a region edge that ends at `p`.
fn opens_a_sliver(polys: &[Vec<[f64; 2]>], p: [f64; 2], dir: f64, tol: f64) -> bool {
    let min_cos = std::f64::consts::FRAC_1_SQRT_2;
    polys.iter().any(|poly| {
        (0..poly.len()).any(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            [(a, b), (b, a)].iter().any(|&(from, to)| {
                if (from[0] - p[0]).abs() > tol || (from[1] - p[1]).abs() > tol {
                    return false;
                }
                let (dr, dz) = (to[0] - from[0], to[1] - from[1]);
                let l = dr.hypot(dz);
                let cos = dir * dr / l;
                // Running along the edge itself is fine (collinear: cos = 1, dz = 0).
                dz.abs() > tol && cos > min_cos
            })
        })
    })
}

/// True when the horizontal segment r in [r0, r1] at height z lies inside a region and
/// crosses no region edge between its ends.
fn collar_fits(polys: &[Vec<[f64; 2]>], z: f64, r0: f64, r1: f64, tol: f64) -> bool {
    // Crossing at an end is fine (the collar ends on the body's side).
    if edge_hits(polys, z, tol)
        .into_iter()
        .any(|(lo, hi)| hi > r0 + tol && lo < r1 - tol)
    {
        return false;
    }
    let mid = 0.5 * (r0 + r1);
    polys
        .iter()
        .any(|p| crate::geometry::point_in_polygon(p, mid, z))
}

/// Vertices merged within `tol`.
struct VertexTable {
    points: Vec<[f64; 2]>,
    tol: f64,
}

impl VertexTable {
    fn id(&mut self, p: [f64; 2]) -> usize {
        if let Some(k) = self
            .points
            .iter()
            .position(|q| (q[0] - p[0]).abs() <= self.tol && (q[1] - p[1]).abs() <= self.tol)
        {
            return k;
        }
        self.points.push(p);
        self.points.len() - 1
    }
}

/// The region polygons at the build gap and what the steps need to know of them.
struct Device {
    /// Region polygons at the build gap (m), in the geometry's region order.
    polys: Vec<Vec<[f64; 2]>>,
    /// Which regions move rigidly with the gap (gap lines stop at them).
    rigid: Vec<bool>,
    /// The regions' bounding box [r_min, r_max, z_min, z_max] at the build gap (m).
    bbox: [f64; 4],
    /// Outer extent (m): the domain is [0, ext] x [-ext, ext].
    ext: f64,
    /// Geometric tolerance (m).
    tol: f64,
}

impl Device {
    fn at(geom: &Geometry, g0: f64) -> Self {
        let ext = geom.outer.extent_m;
        let polys: Vec<Vec<[f64; 2]>> = geom
            .regions
            .iter()
            .map(|r| r.shape.polygon_at(g0))
            .collect();
        let rigid = geom
            .regions
            .iter()
            .map(|r| rigid_factor(&r.shape).is_some())
            .collect();
        let bbox = polys
            .iter()
            .flatten()
            .fold([f64::MAX, f64::MIN, f64::MAX, f64::MIN], |b, v| {
                [
                    b[0].min(v[0]),
                    b[1].max(v[0]),
                    b[2].min(v[1]),
                    b[3].max(v[1]),
                ]
            });
        Device {
            polys,
            rigid,
            bbox,
            ext,
            tol: 1e-9 * ext,
        }
    }

    fn obstacles(&self) -> Obstacles<'_> {
        Obstacles {
            polys: &self.polys,
            rigid: &self.rigid,
            ext: self.ext,
            tol: self.tol,
        }
    }
}

/// A piece of a gap line (or collar) at the build gap, with its layer height h (m).
#[derive(Debug, Clone, Copy)]
struct GapLine {
    a: [f64; 2],
    b: [f64; 2],
    h: f64,
}

/// One gap's block of columns: its z-range (faces, or collars where they fit) and the r of
/// every line end (m), sorted.
struct ColumnBox {
    z_lo: f64,
    z_hi: f64,
    ends: Vec<f64>,
}

/// The planar straight-line graph at the build gap (step 1).
struct Pslg {
    vertices: VertexTable,
    /// Constraints as vertex ids, not yet split at the vertices lying on them.
    edges: Vec<(usize, usize)>,
    gap_lines: Vec<GapLine>,
    column_boxes: Vec<ColumnBox>,
}

impl Pslg {
    /// Every region edge, the outer boundary and the lines of every gap, in that order (the
    /// vertex ids, hence spade's insertion order, follow it).
    fn build(dev: &Device, strips: &[Strip], n_layers: usize, g0: f64, size: f64) -> Self {
        let mut g = Pslg {
            vertices: VertexTable {
                points: Vec::new(),
                tol: dev.tol,
            },
            edges: Vec::new(),
            gap_lines: Vec::new(),
            column_boxes: Vec::new(),
        };
        for p in &dev.polys {
            for i in 0..p.len() {
                g.edge(p[i], p[(i + 1) % p.len()]);
            }
        }
        let ext = dev.ext;
        let corners = [[0.0, -ext], [ext, -ext], [ext, ext], [0.0, ext]];
        for i in 0..4 {
            g.edge(corners[i], corners[(i + 1) % 4]);
        }
        for s in strips {
            g.add_gap(dev, s, n_layers, g0, size);
        }
        g
    }

    fn edge(&mut self, a: [f64; 2], b: [f64; 2]) {
        let (a, b) = (self.vertices.id(a), self.vertices.id(b));
        self.edges.push((a, b));
    }

    fn gap_line(&mut self, a: [f64; 2], b: [f64; 2], h: f64) {
        self.edge(a, b);
        self.gap_lines.push(GapLine { a, b, h });
    }

    /// The N + 1 lines of gap `s`, continued out of each mouth through the air and the
    /// stretching regions (up to `size` outside the device), so that every triangle in the
    /// layer of z that stretches is aligned with it; then its collars and its column box.
    fn add_gap(&mut self, dev: &Device, s: &Strip, n_layers: usize, g0: f64, size: f64) {
        let tol = dev.tol;
        let h = (s.f_hi - s.f_lo) * g0 / n_layers as f64;
        let obs = dev.obstacles();
        let mut ends = vec![s.r0, s.r1];
        for k in 0..=n_layers {
            let (z, _) = s.line(k, n_layers, g0);
            let left = band_run(&obs, z, s.r0, -1.0, dev.bbox[0] - size);
            let right = band_run(&obs, z, s.r1, 1.0, dev.bbox[1] + size);
            let mut rs: Vec<f64> = left.iter().rev().copied().collect();
            rs.push(s.r0);
            rs.push(s.r1);
            rs.extend(right.iter().copied());
            for w in rs.windows(2) {
                if w[1] - w[0] > tol {
                    self.gap_line([w[0], z], [w[1], z], h);
                }
            }
            ends.extend(rs);
        }
        super::structured::dedup_sorted(&mut ends, tol);
        let (mut z_lo, _) = s.line(0, n_layers, g0);
        let (mut z_hi, _) = s.line(n_layers, n_layers, g0);
        // A collar: one more layer of columns on the far side of each face, inside the body,
        // so that no triangle of the body encroaches on a face (the refinement would split
        // it and break the columns).
        for (z, sign) in [(z_lo - h, -1.0), (z_hi + h, 1.0)] {
            if collar_fits(&dev.polys, z, s.r0, s.r1, tol) {
                self.gap_line([s.r0, z], [s.r1, z], h);
                if sign < 0.0 {
                    z_lo = z;
                } else {
                    z_hi = z;
                }
            }
        }
        self.column_boxes.push(ColumnBox { z_lo, z_hi, ends });
    }
}

/// The constraints split at every vertex lying on them, as sorted unique (low id, high id).
fn split_at_vertices(vt: &VertexTable, raw: &[(usize, usize)]) -> Vec<(usize, usize)> {
    let tol = vt.tol;
    let mut segs: Vec<(usize, usize)> = Vec::new();
    for &(a, b) in raw {
        let (pa, pb) = (vt.points[a], vt.points[b]);
        let len = ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2)).sqrt();
        let mut on: Vec<(f64, usize)> = vt
            .points
            .iter()
            .enumerate()
            .filter(|&(k, _)| k != a && k != b)
            .filter_map(|(k, q)| {
                let t = ((q[0] - pa[0]) * (pb[0] - pa[0]) + (q[1] - pa[1]) * (pb[1] - pa[1]))
                    / (len * len);
                (t > 0.0 && t < 1.0 && segment_distance(*q, pa, pb) <= tol).then_some((t, k))
            })
            .collect();
        on.sort_by(|x, y| x.0.total_cmp(&y.0));
        let chain: Vec<usize> = std::iter::once(a)
            .chain(on.into_iter().map(|x| x.1))
            .chain(std::iter::once(b))
            .collect();
        for w in chain.windows(2) {
            segs.push((w[0].min(w[1]), w[0].max(w[1])));
        }
    }
    segs.sort_unstable();
    segs.dedup();
    segs
}

/// The size field (step 2): `fine_size` on region edges, min(layer height, `fine_size`) on
/// gap lines.
fn size_field(c: &MeshControls, dev: &Device, gap_lines: &[GapLine]) -> SizeField {
    let lines = gap_lines.iter().map(|l| SizeSeg {
        a: l.a,
        b: l.b,
        h: l.h.min(c.fine_size_m),
    });
    SizeField::from_edges(c, dev, lines)
}

impl SizeField {
    /// `fine_size` on every region edge of `dev`, plus the sources `more`; the grading,
    /// `size` and `far_size` of `c`.
    fn from_edges(c: &MeshControls, dev: &Device, more: impl Iterator<Item = SizeSeg>) -> Self {
        let mut segs: Vec<SizeSeg> = Vec::new();
        for p in &dev.polys {
            for i in 0..p.len() {
                segs.push(SizeSeg {
                    a: p[i],
                    b: p[(i + 1) % p.len()],
                    h: c.fine_size_m,
                });
            }
        }
        segs.extend(more);
        SizeField {
            segs,
            slope: c.growth - 1.0,
            size: c.size_m,
            far: c.far_size_m,
            bbox: dev.bbox,
        }
    }
}

fn too_large(estimated_nodes: f64, max_nodes: usize) -> MeshError {
    MeshError::TooLarge {
        estimated_nodes,
        max_nodes,
    }
}

/// The r at which every line of a gap is subdivided (m), over its z-range.
struct Columns {
    z_lo: f64,
    z_hi: f64,
    r_lo: f64,
    r_hi: f64,
    r: Vec<f64>,
}

impl Columns {
    /// True when segment pa-pb is a horizontal line of this gap.
    fn holds(&self, pa: [f64; 2], pb: [f64; 2], tol: f64) -> bool {
        (pa[1] - pb[1]).abs() <= tol
            && pa[1] >= self.z_lo - tol
            && pa[1] <= self.z_hi + tol
            && pa[0].min(pb[0]) >= self.r_lo - tol
            && pa[0].max(pb[0]) <= self.r_hi + tol
    }
}

/// Every line of a gap is subdivided at the same r (columns), so the layers are rectangles
/// split into right triangles, which keep a 90 deg largest angle when the gap is morphed.
fn gap_columns(
    boxes: &[ColumnBox],
    field: &SizeField,
    max_nodes: usize,
) -> Result<Vec<Columns>, MeshError> {
    let cap = max_nodes as f64;
    let mut columns = Vec::with_capacity(boxes.len());
    for b in boxes {
        let ends = &b.ends;
        let zmid = 0.5 * (b.z_lo + b.z_hi);
        let mut r = vec![ends[0]];
        for w in ends.windows(2) {
            let ts = field
                .subdivide([w[0], zmid], [w[1], zmid], cap)
                .ok_or_else(|| too_large(f64::INFINITY, max_nodes))?;
            r.extend(ts.into_iter().map(|t| w[0] + t * (w[1] - w[0])));
            r.push(w[1]);
        }
        columns.push(Columns {
            z_lo: b.z_lo,
            z_hi: b.z_hi,
            r_lo: ends[0],
            r_hi: ends[ends.len() - 1],
            r,
        });
    }
    Ok(columns)
}

/// Inserts `p` (m) into the triangulation (mm).
fn insert(cdt: &mut Cdt, p: [f64; 2]) -> Result<FixedVertexHandle, MeshError> {
    cdt.insert(Point2::new(p[0] * TO_MM, p[1] * TO_MM))
        .map_err(|e| MeshError::Insert {
            r_mm: p[0] * 1e3,
            z_mm: p[1] * 1e3,
            reason: format!("{e:?}"),
        })
}

/// The constrained triangulation (step 3, in mm) of the vertices and the split constraints,
/// each constraint subdivided by the size field, or at its gap's columns.
fn constrained_triangulation(
    vt: &VertexTable,
    segs: &[(usize, usize)],
    columns: &[Columns],
    field: &SizeField,
    max_nodes: usize,
) -> Result<Cdt, MeshError> {
    let (tol, cap) = (vt.tol, max_nodes as f64);
    let mut cdt = Cdt::new();
    let mut handles = Vec::with_capacity(vt.points.len());
    for &p in &vt.points {
        handles.push(insert(&mut cdt, p)?);
    }
    for &(a, b) in segs {
        let (pa, pb) = (vt.points[a], vt.points[b]);
        let mut ts = match columns.iter().find(|c| c.holds(pa, pb, tol)) {
            Some(c) => {
                c.r.iter()
                    .map(|r| (r - pa[0]) / (pb[0] - pa[0]))
                    .filter(|&t| t > 1e-9 && t < 1.0 - 1e-9)
                    .collect::<Vec<f64>>()
            }
            None => field
                .subdivide(pa, pb, cap)
                .ok_or_else(|| too_large(f64::INFINITY, max_nodes))?,
        };
        ts.sort_by(f64::total_cmp);
        let mut prev = handles[a];
        for t in ts.into_iter().chain(std::iter::once(1.0)) {
            let h = if t == 1.0 {
                handles[b]
            } else {
                insert(
                    &mut cdt,
                    [pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1])],
                )?
            };
            if !cdt.can_add_constraint(prev, h) {
                return Err(MeshError::CrossingEdge {
                    from_r_mm: pa[0] * 1e3,
                    from_z_mm: pa[1] * 1e3,
                    to_r_mm: pb[0] * 1e3,
                    to_z_mm: pb[1] * 1e3,
                });
            }
            cdt.add_constraint(prev, h);
            prev = h;
        }
        if cdt.num_vertices() as f64 > cap {
            return Err(too_large(cdt.num_vertices() as f64, max_nodes));
        }
    }
    Ok(cdt)
}

/// spade's Ruppert-Chew refinement to `ANGLE_LIMIT_DEG` within the vertex budget.
fn refine_angles(cdt: &mut Cdt, max_nodes: usize) -> Result<(), MeshError> {
    let budget = max_nodes.saturating_sub(cdt.num_vertices());
    let res = cdt.refine(
        RefinementParameters::<f64>::new()
            .with_angle_limit(AngleLimit::from_deg(ANGLE_LIMIT_DEG))
            .with_max_additional_vertices(budget),
    );
    if res.refinement_complete {
        Ok(())
    } else {
        Err(too_large(cdt.num_vertices() as f64, max_nodes))
    }
}

/// The centroids (m) of the triangles whose longest edge exceeds `SIZE_SLACK` h(centroid).
fn too_large_centroids(cdt: &Cdt, field: &SizeField) -> Vec<[f64; 2]> {
    cdt.inner_faces()
        .filter_map(|f| {
            let p = f.vertices().map(|v| {
                let q = v.position();
                [q.x / TO_MM, q.y / TO_MM]
            });
            let longest = (0..3)
                .map(|k| {
                    let (a, b) = (p[k], p[(k + 1) % 3]);
                    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
                })
                .fold(0.0, f64::max);
            let cen = [
                (p[0][0] + p[1][0] + p[2][0]) / 3.0,
                (p[0][1] + p[1][1] + p[2][1]) / 3.0,
            ];
            (longest > SIZE_SLACK * field.h(cen)).then_some(cen)
        })
        .collect()
}

/// Angle refinement, then rounds of inserting the centroids of the triangles that are too
/// large and refining again, until the size field is met (at most `MAX_SIZE_ROUNDS`).
fn refine_to_size(cdt: &mut Cdt, field: &SizeField, max_nodes: usize) -> Result<(), MeshError> {
    refine_angles(cdt, max_nodes)?;
    for _ in 0..MAX_SIZE_ROUNDS {
        let big = too_large_centroids(cdt, field);
        if big.is_empty() {
            return Ok(());
        }
        let n = (cdt.num_vertices() + big.len()) as f64;
        if n > max_nodes as f64 {
            return Err(too_large(n, max_nodes));
        }
        for p in big {
            insert(cdt, p)?;
        }
        refine_angles(cdt, max_nodes)?;
    }
    Err(MeshError::SizeFieldNotMet {
        rounds: MAX_SIZE_ROUNDS,
    })
}

/// The points (m; the axis snapped to r = 0) and counter-clockwise triangles of the
/// triangulation (step 4).
#[allow(clippy::type_complexity)]
fn extract_triangles(cdt: &Cdt, tol: f64) -> Result<(Vec<[f64; 2]>, Vec<[usize; 3]>), MeshError> {
    let mut points = vec![[0.0; 2]; cdt.num_vertices()];
    for v in cdt.vertices() {
        let q = v.position();
        points[v.fix().index()] = [q.x / TO_MM, q.y / TO_MM];
    }
    // Snap the axis exactly (refinement may place points on it).
    for p in &mut points {
        if p[0].abs() <= tol {
            p[0] = 0.0;
        }
    }
    let mut triangles = Vec::with_capacity(cdt.num_inner_faces());
    for f in cdt.inner_faces() {
        let t = f.vertices().map(|v| v.fix().index());
        let [a, b, d] = t.map(|k| points[k]);
        let area2 = (b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]);
        if area2 > 0.0 {
            triangles.push(t);
        } else if area2 < 0.0 {
            triangles.push([t[0], t[2], t[1]]);
        } else {
            return Err(MeshError::DegenerateTriangle);
        }
    }
    Ok((points, triangles))
}

/// The region of every triangle: that of its centroid, `polys.len()` (air) outside all.
fn cell_regions(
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
fn boundary_edges(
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

/// The P1 Delaunay mesh of `geom` at build gap `g0`, with its `gap_velocity`, the number of
/// layers across the thinnest gap (0 without a gap) and the gap it was triangulated at: the
/// closed-gap path with anisotropic gap layers (`closed.rs`, triangulated at 0) where it
/// applies, else the column path of the module docs (at `g0`).
pub(super) fn mesh(geom: &Geometry, g0: f64) -> Result<(Mesh, usize, f64), MeshError> {
    let dev = Device::at(geom, g0);
    let strips = find_strips(geom, dev.tol);
    match closed::mesh(geom, &dev, &strips, g0)? {
        Some((m, n)) => Ok((m, n, 0.0)),
        None => mesh_columns(geom, &dev, &strips, g0).map(|(m, n)| (m, n, g0)),
    }
}

/// The column path (the steps of the module docs): gap layers of isotropic cells; `dev` and
/// `strips` at build gap `g0`.
fn mesh_columns(
    geom: &Geometry,
    dev: &Device,
    strips: &[Strip],
    g0: f64,
) -> Result<(Mesh, usize), MeshError> {
    let c = &geom.mesh;
    let n_layers = c.gap_layers.max(1);

    // 1. The planar straight-line graph at g0.
    let pslg = Pslg::build(dev, strips, n_layers, g0, c.size_m);
    let segs = split_at_vertices(&pslg.vertices, &pslg.edges);

    // 2. The size field; absurd requests refused before any triangulation.
    let field = size_field(c, dev, &pslg.gap_lines);
    let estimate = field.estimated_vertices(2.0 * dev.ext * dev.ext);
    if estimate > c.max_nodes as f64 {
        return Err(too_large(estimate, c.max_nodes));
    }
    let columns = gap_columns(&pslg.column_boxes, &field, c.max_nodes)?;

    // 3. Constrained Delaunay triangulation and refinement (in mm).
    let mut cdt = constrained_triangulation(&pslg.vertices, &segs, &columns, &field, c.max_nodes)?;
    refine_to_size(&mut cdt, &field, c.max_nodes)?;

    // 4. Extraction; 5. the gap-morphing field.
    let (points, triangles) = extract_triangles(&cdt, dev.tol)?;
    let mesh = morphable_p1(geom, dev, points, triangles, g0)?;
    let layers = if strips.is_empty() { 0 } else { n_layers };
    Ok((mesh, layers))
}

/// The P1 mesh of `points` (at build gap `g0`) and counter-clockwise `triangles`: cell regions,
/// boundary edges, the gap morph's dz/dg, checked not to invert anywhere in the gap range.
fn morphable_p1(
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
fn v_of_z(bp: &[(f64, f64)], z: f64) -> f64 {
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
fn gap_velocity_field(
    geom: &Geometry,
    points: &[[f64; 2]],
    g0: f64,
) -> Result<Vec<f64>, MeshError> {
    let tol = 1e-9 * geom.outer.extent_m;
    let bp: Vec<(f64, f64)> = super::structured::z_breakpoints(geom, g0)?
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
fn check_morph(mesh: &Mesh, g_min: f64, g_max: f64) -> Result<(), MeshError> {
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
