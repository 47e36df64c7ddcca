//! Mesh quality: minimum angle, aspect ratio, element count and area per region.
//!
//! Aspect ratio of a triangle: longest edge / shortest altitude, scaled so that an equilateral
//! triangle has 1 (a right isosceles triangle has 1.73).

use super::Mesh;
use serde::Serialize;
use std::collections::BTreeMap;

/// Quality figures of one region.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RegionQuality {
    /// Number of triangles.
    pub elements: usize,
    /// Area, m^2 (of the r-z section).
    pub area_m2: f64,
    /// Smallest angle, deg.
    pub min_angle_deg: f64,
    /// Largest angle, deg.
    pub max_angle_deg: f64,
    /// Largest aspect ratio (1 for equilateral).
    pub max_aspect_ratio: f64,
}

/// Quality report of a mesh (at one gap).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MeshQuality {
    /// All nodes (vertices plus P2 midpoints).
    pub nodes: usize,
    /// Vertex nodes.
    pub vertices: usize,
    /// Triangles.
    pub elements: usize,
    /// Element order.
    pub order: super::Order,
    /// The gap the figures are at, um.
    pub gap_um: f64,
    /// Smallest angle, deg.
    pub min_angle_deg: f64,
    /// Largest angle (deg): what matters for FEM convergence (maximum angle condition).
    pub max_angle_deg: f64,
    /// Largest aspect ratio (1 for equilateral).
    pub max_aspect_ratio: f64,
    /// Smallest triangle area, m^2 (> 0 means no inverted or degenerate element).
    pub min_area_m2: f64,
    /// Element layers across the gap.
    pub gap_layers: usize,
    /// Elements per region (the surrounding air is "air").
    pub regions: BTreeMap<String, usize>,
    /// Quality figures per region.
    pub region_quality: BTreeMap<String, RegionQuality>,
}

/// Minimum angle (deg) and aspect ratio of a triangle.
pub fn triangle_shape(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> (f64, f64) {
    let (min, _, asp) = triangle_angles(a, b, c);
    (min, asp)
}

/// Minimum and maximum angle (deg) and aspect ratio of a triangle.
pub fn triangle_angles(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> (f64, f64, f64) {
    let len = |p: [f64; 2], q: [f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
    let (la, lb, lc) = (len(b, c), len(c, a), len(a, b));
    let area2 = ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs();
    let angle = |opp: f64, s1: f64, s2: f64| {
        ((s1 * s1 + s2 * s2 - opp * opp) / (2.0 * s1 * s2))
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    };
    let angles = [angle(la, lb, lc), angle(lb, lc, la), angle(lc, la, lb)];
    let min_angle = angles[0].min(angles[1]).min(angles[2]);
    let max_angle = angles[0].max(angles[1]).max(angles[2]);
    let lmax = la.max(lb).max(lc);
    let aspect = if area2 > 0.0 {
        lmax * lmax / area2 * (3f64.sqrt() / 2.0)
    } else {
        f64::INFINITY
    };
    (min_angle, max_angle, aspect)
}

impl MeshQuality {
    /// Computes the report; `gap_layers` comes from the mesher.
    pub fn of(mesh: &Mesh, gap_layers: usize) -> MeshQuality {
        let mut rq: Vec<RegionQuality> = mesh
            .region_names
            .iter()
            .map(|_| RegionQuality {
                elements: 0,
                area_m2: 0.0,
                min_angle_deg: 180.0,
                max_angle_deg: 0.0,
                max_aspect_ratio: 0.0,
            })
            .collect();
        let mut min_area = f64::INFINITY;
        for (c, t) in mesh.triangles.iter().enumerate() {
            let [a, b, d] = t.map(|k| mesh.points[k]);
            let (ang, amax, asp) = triangle_angles(a, b, d);
            let area = mesh.triangle_area(c);
            min_area = min_area.min(area);
            let q = &mut rq[mesh.cell_region[c]];
            q.elements += 1;
            q.area_m2 += area;
            q.min_angle_deg = q.min_angle_deg.min(ang);
            q.max_angle_deg = q.max_angle_deg.max(amax);
            q.max_aspect_ratio = q.max_aspect_ratio.max(asp);
        }
        let min_angle = rq.iter().map(|q| q.min_angle_deg).fold(180.0, f64::min);
        let max_angle = rq.iter().map(|q| q.max_angle_deg).fold(0.0, f64::max);
        let max_aspect = rq.iter().map(|q| q.max_aspect_ratio).fold(0.0, f64::max);
        MeshQuality {
            nodes: mesh.points.len(),
            vertices: mesh.vertex_count(),
            elements: mesh.triangles.len(),
            order: mesh.order,
            gap_um: mesh.gap_m * 1e6,
            min_angle_deg: min_angle,
            max_angle_deg: max_angle,
            max_aspect_ratio: max_aspect,
            min_area_m2: min_area,
            gap_layers,
            regions: mesh
                .region_names
                .iter()
                .zip(&rq)
                .map(|(n, q)| (n.clone(), q.elements))
                .collect(),
            region_quality: mesh.region_names.iter().cloned().zip(rq).collect(),
        }
    }
}

/// What a mesher guarantees, measured where it guarantees it
/// ([`MorphableMesh::triangulation_shape`](super::MorphableMesh::triangulation_shape)).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TriangulationShape {
    /// The gap the mesh was triangulated at, um (0: gaps closed, then opened into layers).
    pub gap_um: f64,
    /// Smallest angle (deg) of the cells outside the gap layers, at that gap.
    pub min_angle_deg: f64,
    /// Largest aspect ratio of the cells outside the gap layers, at that gap.
    pub max_aspect_ratio: f64,
    /// Cells opened from a closed gap (zero area at that gap).
    pub layer_cells: usize,
    /// Those of them that are not right triangles with a horizontal and a vertical leg at the
    /// build gap (0 for the opened layers).
    pub layer_cells_not_aligned_right: usize,
}

impl TriangulationShape {
    /// The shape of `mesh` (at its build gap `mesh.gap_m`) triangulated at `gap_m`: its nodes
    /// moved back there by the gap morph.
    pub fn of(mesh: &Mesh, gap_m: f64) -> TriangulationShape {
        let dg = gap_m - mesh.gap_m;
        let at = |k: usize| {
            let p = mesh.points[k];
            [p[0], p[1] + mesh.gap_velocity[k] * dg]
        };
        let area2 = |p: [[f64; 2]; 3]| {
            (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0])
        };
        let mut out = TriangulationShape {
            gap_um: gap_m * 1e6,
            min_angle_deg: 180.0,
            max_aspect_ratio: 0.0,
            layer_cells: 0,
            layer_cells_not_aligned_right: 0,
        };
        for t in &mesh.triangles {
            let there = t.map(at);
            let here = t.map(|k| mesh.points[k]);
            if area2(there).abs() <= 1e-6 * area2(here).abs() {
                out.layer_cells += 1;
                let aligned = |a: [f64; 2], b: [f64; 2]| a[0] == b[0] || a[1] == b[1];
                let legs = (0..3)
                    .filter(|&i| aligned(here[i], here[(i + 1) % 3]))
                    .count();
                let (_, max_angle, _) = triangle_angles(here[0], here[1], here[2]);
                if legs != 2 || (max_angle - 90.0).abs() > 1e-6 {
                    out.layer_cells_not_aligned_right += 1;
                }
            } else {
                let (min_angle, _, aspect) = triangle_angles(there[0], there[1], there[2]);
                out.min_angle_deg = out.min_angle_deg.min(min_angle);
                out.max_aspect_ratio = out.max_aspect_ratio.max(aspect);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilateral_triangle_has_unit_aspect_and_60_degrees() {
        let (a, asp) = triangle_shape([0.0, 0.0], [1.0, 0.0], [0.5, 3f64.sqrt() / 2.0]);
        assert!((a - 60.0).abs() < 1e-9);
        assert!((asp - 1.0).abs() < 1e-12);
        let (a, asp) = triangle_shape([0.0, 0.0], [1.0, 0.0], [0.0, 1.0]);
        assert!((a - 45.0).abs() < 1e-9);
        assert!((asp - 3f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_cell_of_zero_area_at_the_triangulation_gap_is_a_layer_cell_and_must_be_right() {
        // Two cells: a unit right triangle moving rigidly (v = 0) and a layer cell whose top
        // node has v = 1 (zero area at g = 0, base gap 1e-3).
        let mesh = Mesh {
            order: super::super::Order::Linear,
            points: vec![[0.0, 0.0], [1.0, 0.0], [0.0, -1.0], [1.0, 1e-3]],
            triangles: vec![[0, 2, 1], [0, 1, 3]],
            midpoints: None,
            cell_region: vec![0, 0],
            region_names: vec!["air".into()],
            boundary: Vec::new(),
            gap_velocity: vec![0.0, 0.0, 0.0, 1.0],
            gap_m: 1e-3,
        };
        let s = TriangulationShape::of(&mesh, 0.0);
        assert_eq!(s.layer_cells, 1);
        assert_eq!(s.layer_cells_not_aligned_right, 0);
        assert!((s.min_angle_deg - 45.0).abs() < 1e-9);
        // A sheared layer cell is not right.
        let mut sheared = mesh.clone();
        sheared.points[3] = [1.5, 1e-3];
        sheared.points[1] = [1.5, 0.0];
        sheared.triangles[1] = [0, 1, 3];
        sheared.points.push([0.5, 1e-3]);
        sheared.gap_velocity.push(1.0);
        sheared.triangles.push([0, 3, 4]);
        sheared.cell_region.push(0);
        let s = TriangulationShape::of(&sheared, 0.0);
        assert_eq!(s.layer_cells, 2);
        assert_eq!(s.layer_cells_not_aligned_right, 1);
    }
}
