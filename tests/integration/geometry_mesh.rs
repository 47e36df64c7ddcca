//! Integration tests: geometry files, materials and the gap-aware mesher.

use stiffact::geometry::{Geometry, Shape};
use stiffact::mesh::{self, Mesh, MeshQuality, Order};

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn load(name: &str) -> Geometry {
    Geometry::from_file(root().join("geometries").join(name)).unwrap()
}

/// Every vertex that lies on an edge of a triangle must be an end of that edge: no hanging
/// nodes. Checked with a grid of the structured mesh: each interior edge is shared by exactly
/// two triangles, each boundary edge by one.
fn assert_conforming(m: &Mesh) {
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for t in &m.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b)));
        }
    }
    edges.sort_unstable();
    let mut boundary = 0;
    let mut i = 0;
    while i < edges.len() {
        let mut j = i;
        while j < edges.len() && edges[j] == edges[i] {
            j += 1;
        }
        assert!(
            j - i <= 2,
            "edge {:?} shared by {} triangles",
            edges[i],
            j - i
        );
        if j - i == 1 {
            boundary += 1;
        }
        i = j;
    }
    assert_eq!(
        boundary,
        m.boundary.len(),
        "boundary edges do not close the domain"
    );
    // Euler: V - E + F = 1 for a simply connected domain.
    let nv = m.vertex_count() as i64;
    let ne = {
        let mut e = edges.clone();
        e.dedup();
        e.len() as i64
    };
    assert_eq!(
        nv - ne + m.triangles.len() as i64,
        1,
        "Euler characteristic"
    );
}

fn assert_region_areas(geom: &Geometry, m: &Mesh) {
    for (k, reg) in geom.regions.iter().enumerate() {
        let want = reg.shape.area_at(m.gap_m);
        let got: f64 = (0..m.triangles.len())
            .filter(|&c| m.cell_region[c] == k)
            .map(|c| m.triangle_area(c))
            .sum();
        assert!(
            (got - want).abs() <= 1e-9 * want,
            "region {}: mesh area {got} vs geometry {want}",
            reg.name
        );
    }
    let ext = geom.outer.extent_m;
    let total: f64 = (0..m.triangles.len()).map(|c| m.triangle_area(c)).sum();
    assert!((total - 2.0 * ext * ext).abs() <= 1e-9 * total);
}

#[test]
fn bundled_geometries_load_and_mesh() {
    for name in ["reference.toml", "reference-linear.toml", "prototype.toml"] {
        let g = load(name);
        let mm = mesh::build(&g, Order::Linear, g.gap.nominal_m).unwrap();
        assert_conforming(&mm.base);
        assert_region_areas(&g, &mm.base);
        assert!(mm.gap_layers >= g.mesh.gap_layers, "{name}");
    }
}

#[test]
fn reference_geometry_is_exactly_the_issue_layout() {
    let g = load("reference.toml");
    assert!((g.gap.min_m - 10e-6).abs() < 1e-18);
    assert!((g.gap.max_m - 200e-6).abs() < 1e-18);
    let plate = g.region("plate").unwrap();
    assert!(plate.moving);
    let p = plate.shape.polygon_at(62.4e-6);
    assert!((p[0][1] - (3.0e-3 + 62.4e-6)).abs() < 1e-15);
    let coil = g.region("coil").unwrap();
    assert_eq!(coil.coil.as_ref().unwrap().turns, 252.0);
    // Stator: one body, area of base + pole + wall.
    let want = (6.3 * 0.8 + 1.8 * 2.2 + 1.5 * 2.2) * 1e-6;
    let got = g.region("stator").unwrap().shape.area_at(1e-4);
    assert!((got - want).abs() < 1e-15);
    assert!(matches!(
        g.region("shaft").unwrap().shape,
        Shape::Rect { .. }
    ));
    assert!(g.outer.extent_m >= 60e-3);
}

#[test]
fn morphing_keeps_topology_and_positive_areas_over_the_gap_range() {
    let g = load("reference.toml");
    let mm = mesh::build(&g, Order::Quadratic, 50e-6).unwrap();
    let n = 25;
    for k in 0..=n {
        let gap = g.gap.min_m + (g.gap.max_m - g.gap.min_m) * k as f64 / n as f64;
        let m = mm.at_gap(gap).unwrap();
        assert_eq!(m.triangles, mm.base.triangles);
        assert_eq!(m.points.len(), mm.base.points.len());
        let q = MeshQuality::of(&m, mm.gap_layers);
        assert!(q.min_area_m2 > 0.0, "inverted element at gap {gap}");
        assert_region_areas(&g, &m);
        // The plate moved rigidly: its bottom sits at 3.0 mm + gap.
        let plate = m.region_index("plate").unwrap();
        let zmin = (0..m.triangles.len())
            .filter(|&c| m.cell_region[c] == plate)
            .flat_map(|c| m.triangles[c])
            .map(|v| m.points[v][1])
            .fold(f64::INFINITY, f64::min);
        assert!(
            (zmin - (3.0e-3 + gap)).abs() < 1e-12,
            "plate bottom {zmin} at gap {gap}"
        );
    }
    assert!(mm.at_gap(g.gap.max_m * 1.5).is_err());
    assert!(mm.at_gap(f64::NAN).is_err());
}

#[test]
fn gap_is_resolved_with_the_requested_layers() {
    let g = load("reference.toml");
    for &gap in &[10e-6, 100e-6, 200e-6] {
        let mm = mesh::build(&g, Order::Linear, gap).unwrap();
        // z-lines strictly inside (3.0 mm, 3.0 mm + gap).
        let inside = mm
            .z_lines_m
            .iter()
            .filter(|&&z| z > 3.0e-3 + 1e-12 && z < 3.0e-3 + gap - 1e-12)
            .count();
        assert_eq!(inside + 1, g.mesh.gap_layers, "gap {gap}");
        assert_eq!(mm.gap_layers, g.mesh.gap_layers);
    }
}

#[test]
fn quadratic_mesh_has_one_midpoint_per_edge() {
    let g = load("reference-linear.toml");
    let p1 = mesh::build(&g, Order::Linear, 1e-4).unwrap().base;
    let p2 = p1.to_quadratic();
    let nv = p1.points.len();
    let ne = p2.points.len() - nv;
    // Euler: E = V + F - 1.
    assert_eq!(ne, nv + p1.triangles.len() - 1);
    let mids = p2.midpoints.as_ref().unwrap();
    for (c, t) in p2.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (p2.points[t[k]], p2.points[t[(k + 1) % 3]]);
            let m = p2.points[mids[c][k]];
            assert!((m[0] - 0.5 * (a[0] + b[0])).abs() < 1e-15);
            assert!((m[1] - 0.5 * (a[1] + b[1])).abs() < 1e-15);
        }
    }
    assert!(p2.boundary.iter().all(|e| e.mid.is_some()));
}

#[test]
fn refinement_factor_scales_the_mesh() {
    let g = load("reference.toml");
    let coarse = mesh::build_with(&g, &g.mesh.scaled(2.0), Order::Linear, 1e-4).unwrap();
    let fine = mesh::build_with(&g, &g.mesh.scaled(0.5), Order::Linear, 1e-4).unwrap();
    let base = mesh::build(&g, Order::Linear, 1e-4).unwrap();
    let (a, b, c) = (
        coarse.base.triangles.len(),
        base.base.triangles.len(),
        fine.base.triangles.len(),
    );
    assert!(a < b && b < c, "{a} {b} {c}");
    assert_eq!(fine.gap_layers, 2 * g.mesh.gap_layers);
}
