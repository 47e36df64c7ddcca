//! The constrained Delaunay triangulation (spade, in mm) and its refinement (step 3), and the
//! extraction of points and counter-clockwise triangles (step 4).

use super::pslg::{ColumnBox, VertexTable};
use super::size::SizeField;
use super::too_large;
use crate::mesh::MeshError;
use spade::handles::FixedVertexHandle;
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};

/// Minimum angle asked of the refinement, degrees.
pub(super) const ANGLE_LIMIT_DEG: f64 = 25.0;
/// A triangle is too large when its longest edge exceeds this multiple of h(centroid).
pub(super) const SIZE_SLACK: f64 = 1.5;
/// Rounds of size-driven insertion before giving up.
pub(super) const MAX_SIZE_ROUNDS: usize = 60;
/// spade works in mm (coordinates of order 1-100).
pub(super) const TO_MM: f64 = 1e3;

pub(super) type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

/// The r at which every line of a gap is subdivided (m), over its z-range.
pub(super) struct Columns {
    pub(super) z_lo: f64,
    pub(super) z_hi: f64,
    pub(super) r_lo: f64,
    pub(super) r_hi: f64,
    pub(super) r: Vec<f64>,
}

impl Columns {
    /// True when segment pa-pb is a horizontal line of this gap.
    pub(super) fn holds(&self, pa: [f64; 2], pb: [f64; 2], tol: f64) -> bool {
        (pa[1] - pb[1]).abs() <= tol
            && pa[1] >= self.z_lo - tol
            && pa[1] <= self.z_hi + tol
            && pa[0].min(pb[0]) >= self.r_lo - tol
            && pa[0].max(pb[0]) <= self.r_hi + tol
    }
}

/// Every line of a gap is subdivided at the same r (columns), so the layers are rectangles
/// split into right triangles, which keep a 90 deg largest angle when the gap is morphed.
pub(super) fn gap_columns(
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
pub(super) fn insert(cdt: &mut Cdt, p: [f64; 2]) -> Result<FixedVertexHandle, MeshError> {
    cdt.insert(Point2::new(p[0] * TO_MM, p[1] * TO_MM))
        .map_err(|e| MeshError::Insert {
            r_mm: p[0] * 1e3,
            z_mm: p[1] * 1e3,
            reason: format!("{e:?}"),
        })
}

/// The constrained triangulation (step 3, in mm) of the vertices and the split constraints,
/// each constraint subdivided by the size field, or at its gap's columns.
pub(super) fn constrained_triangulation(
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
pub(super) fn refine_angles(cdt: &mut Cdt, max_nodes: usize) -> Result<(), MeshError> {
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
pub(super) fn too_large_centroids(cdt: &Cdt, field: &SizeField) -> Vec<[f64; 2]> {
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
pub(super) fn refine_to_size(
    cdt: &mut Cdt,
    field: &SizeField,
    max_nodes: usize,
) -> Result<(), MeshError> {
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
pub(super) fn extract_triangles(
    cdt: &Cdt,
    tol: f64,
) -> Result<(Vec<[f64; 2]>, Vec<[usize; 3]>), MeshError> {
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
