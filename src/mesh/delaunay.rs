//! The constrained Delaunay mesher (spade) with a graded size field, gap layers in aligned
//! columns, and the same one-dimensional gap morph as the structured mesher.
//!
//! # Two paths
//! - **Closed gaps** (`closed.rs`, taken whenever it applies): the regions are triangulated with
//!   every gap closed (g = 0), then each gap is opened into N structured layers whose columns
//!   are the closed line's vertices: one layer height wide at the gap corners, `fine_size` along
//!   the faces. Anisotropic gap cells, as in the structured mesher's gap strip: the chamfered
//!   reference pole's start mesh at 10 um has 4,879 P2 nodes instead of 24,039.
//! - **Columns** (`mesh_columns` here, the fallback, e.g. for a gap face that ends in a tangent fillet): the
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
//! # Files
//! This file runs the steps (`mesh`, `mesh_columns`); `device.rs` holds the region polygons at
//! the build gap, the gaps (strips) and where a gap line runs; `pslg.rs` the graph of step 1;
//! `size.rs` the size function of step 2; `triangulate.rs` spade's triangulation and
//! refinement (step 3) and the extraction (step 4); `morph.rs` the P1 mesh with its regions,
//! boundary and gap morph; `closed.rs` the closed-gap path. Arrows point one way: `closed.rs`
//! uses the others, `triangulate.rs` uses `pslg.rs` and `size.rs`, and these and `morph.rs`
//! use `device.rs`.
//!
//! # Measured (`cargo bench --bench mesher`, `validation/geometry_mesh.md`)
//! On `reference.toml` the Delaunay mesh has 25 deg minimum angle and aspect ratio below 4 at
//! its build gap, against 0.02-0.2 deg and up to ~2000 for the structured mesh; for the same
//! force error it needs a similar number of nodes, but it takes 10-50x longer to build and its
//! morph raises the largest angle to ~170 deg past the line ends, where the structured mesh
//! keeps 90 deg.

mod closed;
mod device;
mod morph;
mod pslg;
mod size;
mod triangulate;

use super::{Mesh, MeshError};
use crate::geometry::{Geometry, MeshControls};
use device::{find_strips, Device, Strip};
use morph::morphable_p1;
use pslg::{split_at_vertices, GapLine, Pslg};
use size::{SizeField, SizeSeg};
use triangulate::{constrained_triangulation, extract_triangles, gap_columns, refine_to_size};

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

fn too_large(estimated_nodes: f64, max_nodes: usize) -> MeshError {
    MeshError::TooLarge {
        estimated_nodes,
        max_nodes,
    }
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
