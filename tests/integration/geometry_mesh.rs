//! Integration tests: geometry files, materials and the gap-aware mesher.

use stiffact::geometry::{Geometry, MeshMethod, Shape};
use stiffact::mesh::{self, Mesh, MeshQuality, Order};
use stiffact::report::mesh_picture;

/// A bundled geometry on its hand-tuned mesh (the bundled files adapt; see `bundled`).
fn load(name: &str) -> Geometry {
    super::bundled::hand_tuned(name)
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

/// Morphs `mm` to each gap and checks the mesh there: region areas exact, no inverted or
/// degenerate element. Returns the quality at each gap.
fn assert_morphs_exactly(g: &Geometry, mm: &mesh::MorphableMesh, gaps: &[f64]) -> Vec<MeshQuality> {
    gaps.iter()
        .map(|&gap| {
            let m = mm.at_gap(gap).unwrap();
            assert_region_areas(g, &m);
            let q = MeshQuality::of(&m, mm.gap_layers);
            assert!(q.min_area_m2 > 0.0, "inverted element at gap {gap}");
            q
        })
        .collect()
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
fn reference_geometry_is_exactly_the_specified_layout() {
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
    let coarse = mesh::build_with(
        &g,
        &g.mesh
            .scaled(stiffact::geometry::MeshScale::new(2.0).unwrap()),
        Order::Linear,
        1e-4,
    )
    .unwrap();
    let fine = mesh::build_with(
        &g,
        &g.mesh
            .scaled(stiffact::geometry::MeshScale::new(0.5).unwrap()),
        Order::Linear,
        1e-4,
    )
    .unwrap();
    let base = mesh::build(&g, Order::Linear, 1e-4).unwrap();
    let (a, b, c) = (
        coarse.base.triangles.len(),
        base.base.triangles.len(),
        fine.base.triangles.len(),
    );
    assert!(a < b && b < c, "{a} {b} {c}");
    // Halving the whole size field roughly quadruples the element count (2-D h-refinement).
    for ratio in [b as f64 / a as f64, c as f64 / b as f64] {
        assert!((3.3..4.7).contains(&ratio), "refinement ratio {ratio}");
    }
    assert_eq!(fine.gap_layers, 2 * g.mesh.gap_layers);
}

// ---------------------------------------------------------------- bad input: clear errors

fn reference_text() -> String {
    super::bundled::hand_tuned_text("reference.toml")
}

/// The reference file with `from` replaced by `to` (the edit must apply).
fn edited(from: &str, to: &str) -> String {
    let t = reference_text();
    assert!(t.contains(from), "test edit {from:?} does not apply");
    t.replacen(from, to, 1)
}

/// Loading `text` fails with a message containing every one of `words`.
fn assert_rejected(text: &str, words: &[&str]) {
    match Geometry::from_str(text, "edited.toml") {
        Ok(_) => panic!("accepted, expected an error with {words:?}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains("edited.toml"), "no file name in {msg:?}");
            for w in words {
                assert!(msg.contains(w), "{msg:?} lacks {w:?}");
            }
        }
    }
}

const COIL_RECT: &str = "rect = [3.2, 5.8, 1.0, 2.9]";

#[test]
fn overlapping_regions_are_rejected() {
    assert_rejected(
        &edited(COIL_RECT, "rect = [2.8, 5.8, 1.0, 2.9]"),
        &["\"coil\"", "\"stator\"", "overlap"],
    );
}

#[test]
fn regions_crossing_the_axis_are_rejected() {
    assert_rejected(
        &edited("rect = [0.0, 1.0, -1.0,", "rect = [-0.5, 1.0, -1.0,"),
        &["shaft", "negative", "r >= 0"],
    );
}

#[test]
fn degenerate_and_self_intersecting_polygons_are_rejected() {
    let stator = "polygon = [                           # outer wall [6.0, 7.5] x [0.8, 3.0]
  [1.2, 0.0], [7.5, 0.0], [7.5, 3.0], [6.0, 3.0],
  [6.0, 0.8], [3.0, 0.8], [3.0, 3.0], [1.2, 3.0],
]";
    assert!(reference_text().contains(stator));
    let with = |poly: &str| edited(stator, &format!("polygon = {poly}"));
    assert_rejected(
        &with("[[1.2, 0.0], [7.5, 0.0]]"),
        &["stator", "outside 3-1000"],
    );
    assert_rejected(
        &with("[[1.2, 0.0], [7.5, 0.0], [7.5, 0.0], [7.5, 0.8], [1.2, 0.8]]"),
        &["stator", "coincide"],
    );
    // A bow tie.
    assert_rejected(
        &with("[[1.2, 0.0], [7.5, 0.8], [7.5, 0.0], [1.2, 0.8]]"),
        &["stator", "self-intersecting"],
    );
    // Collinear vertices: zero area.
    assert_rejected(&with("[[1.2, 0.0], [4.0, 0.0], [7.5, 0.0]]"), &["stator"]);
    // A degenerate rectangle.
    assert_rejected(
        &edited(COIL_RECT, "rect = [5.8, 3.2, 1.0, 2.9]"),
        &["coil", "degenerate"],
    );
}

#[test]
fn moving_region_colliding_over_the_gap_range_is_rejected() {
    // The plate would dip into the stator at small gaps.
    assert_rejected(
        &edited("\"3.0 + g\", \"3.8 + g\"", "\"2.95 + g\", \"3.8 + g\""),
        &["moving region \"plate\"", "collides", "\"stator\""],
    );
    // A collision only in the middle of the range: a moving tab passes a fixed tab.
    let extra = "\n[[region]]\nname = \"tab\"\nmaterial = \"aluminium\"\n\
                 rect = [8.0, 8.5, \"0.5 + g\", \"0.52 + g\"]\n\
                 [[region]]\nname = \"stop\"\nmaterial = \"aluminium\"\nrect = [8.0, 8.5, 0.6, 0.61]\n";
    let text = reference_text() + extra;
    assert_rejected(&text, &["\"tab\"", "\"stop\"", "collides"]);
    // Moved out of the way, it is accepted.
    let ok = text.replace("[8.0, 8.5, 0.6, 0.61]", "[8.0, 8.5, 0.8, 0.81]");
    Geometry::from_str(&ok, "edited.toml").unwrap();
}

#[test]
fn unknown_materials_are_rejected_listing_the_known_ones() {
    assert_rejected(
        &edited("material = \"copper\"", "material = \"unobtainium\""),
        &["coil", "unknown material", "unobtainium", "copper"],
    );
    assert_rejected(
        &edited("like = \"steel_reference\"", "like = \"nothing\""),
        &["materials.steel.like", "nothing"],
    );
}

#[test]
fn missing_or_zero_turn_coils_are_rejected() {
    assert_rejected(&edited("coil = { turns = 252 }\n", ""), &["no coil"]);
    assert_rejected(
        &edited("coil = { turns = 252 }", "coil = { turns = 0 }"),
        &["coil.turns", "at least one"],
    );
    assert_rejected(
        &edited(
            "coil = { turns = 252 }",
            "coil = { wire_diameter_mm = 0.1 }",
        ),
        &["coil.turns", "missing"],
    );
    assert_rejected(
        &edited(
            "coil = { turns = 252 }",
            "coil = { turns = 252, wire_diameter_mm = -0.1 }",
        ),
        &["wire_diameter_mm", "[0.01, 10] mm"],
    );
}

#[test]
fn coils_needing_more_copper_than_round_wire_packs_into_their_window_are_rejected() {
    // the reference coil's window is 2.6 mm x 1.9 mm = 4.94 mm^2; 252 turns of bare wire of
    // diameter d fill 252 pi d^2 / 4 of it
    let with_wire = |d: f64| {
        edited(
            "coil = { turns = 252 }",
            &format!("coil = {{ turns = 252, wire_diameter_mm = {d} }}"),
        )
    };
    let fill = |d: f64| 252.0 * std::f64::consts::PI * d * d / 4.0 / (2.6 * 1.9);
    // more copper than window (fill 1.05), and between the densest packing and 1 (0.95)
    for d in [0.162, 0.154] {
        assert!(fill(d) > 0.9069, "{d}: {}", fill(d));
        assert_rejected(
            &with_wire(d),
            &[
                "coil.wire_diameter_mm",
                &format!("fill factor of {:.3}", fill(d)),
                "densest packing of round wire",
                "4.9400 mm^2",
            ],
        );
    }
    // just below the densest packing: accepted, the fill factor is the geometry's
    let ok = Geometry::from_str(&with_wire(0.1498), "edited.toml").unwrap();
    let f = stiffact::design::size::size_of(&ok).coil_fill_factor;
    assert!(
        fill(0.1498) < 0.9069 && (f - fill(0.1498)).abs() < 1e-12,
        "{f}"
    );
}

#[test]
fn bad_gaps_are_rejected() {
    assert_rejected(
        &edited("nominal_um = 100.0", "nominal_um = 0.0"),
        &["gap.nominal_um", "outside [0.1, 10000] um"],
    );
    assert_rejected(
        &edited("nominal_um = 100.0", "nominal_um = -5.0"),
        &["gap.nominal_um"],
    );
    assert_rejected(
        &edited("nominal_um = 100.0", "nominal_um = 300.0"),
        &["gap.nominal_um", "outside the range"],
    );
    assert_rejected(
        &edited("max_um = 200.0", "max_um = 5.0"),
        &["gap.max_um", "below"],
    );
    let g = load("reference.toml");
    assert!(g.check_gap(250e-6).is_err());
    assert!(mesh::build(&g, Order::Linear, 5e-6).is_err());
    assert!(mesh::build(&g, Order::Linear, f64::NAN).is_err());
}

#[test]
fn non_finite_and_negative_sizes_are_rejected() {
    assert_rejected(
        &edited("size_mm = 0.25", "size_mm = nan"),
        &["mesh.size_mm", "finite"],
    );
    assert_rejected(
        &edited("size_mm = 0.25", "size_mm = -0.25"),
        &["mesh.size_mm", "outside [1e-4, 1000] mm"],
    );
    assert_rejected(
        &edited("extent_mm = 60.0", "extent_mm = inf"),
        &["outer.extent_mm"],
    );
    assert_rejected(&edited("growth = 1.25", "growth = 1.0"), &["mesh.growth"]);
    assert_rejected(
        &edited("gap_layers = 4", "gap_layers = 0"),
        &["mesh.gap_layers"],
    );
    assert_rejected(
        &edited(COIL_RECT, "rect = [3.2, 5.8, 1.0, nan]"),
        &["coil", "finite"],
    );
    assert_rejected(
        &edited(COIL_RECT, "rect = [3.2, 5.8, 1.0, \"2.9 + x\"]"),
        &["coil", "rect[3]"],
    );
    assert_rejected(
        &edited("extent_mm = 60.0", "extent_mm = 6.0"),
        &["outer boundary"],
    );
}

#[test]
fn absurd_mesh_requests_are_refused_before_allocating() {
    // A file asking for 1 nm elements is refused by the validator, naming the field ...
    assert_rejected(
        &edited("fine_size_mm = 0.025", "fine_size_mm = 0.000001"),
        &["mesh.fine_size_mm", "outside [1e-4, 1000] mm"],
    );
    // ... and mesh controls built in code with such sizes are refused by the node budget.
    let g = Geometry::from_str(&edited("", ""), "x").unwrap();
    let g = Geometry {
        mesh: stiffact::geometry::MeshControls {
            size_m: 1e-9,
            fine_size_m: 1e-9,
            ..g.mesh.clone()
        },
        ..g
    };
    let err = mesh::build(&g, Order::Linear, 1e-4).unwrap_err();
    assert!(matches!(err, mesh::MeshError::TooLarge { .. }), "{err}");
    assert!(err.to_string().contains("max_nodes"));
    assert_rejected(
        &edited("gap_layers = 4", "gap_layers = 100000000"),
        &["mesh.gap_layers"],
    );
}

#[test]
fn unknown_keys_and_sections_are_refused_naming_line_and_key() {
    assert_rejected(
        &edited("growth = 1.25", "growth = 1.25\nsizee_mm = 1"),
        &["line ", "mesh.sizee_mm"],
    );
    assert_rejected(
        &edited("name = \"coil\"", "name = \"coil\"\ncolour = \"red\""),
        &["line ", "region[2].colour"],
    );
    // Sections of the other stages are part of the one schema: a misspelt one is refused.
    let ok = reference_text() + "\n[spring]\narm_width_mm = 1.2\n";
    Geometry::from_str(&ok, "with-stages.toml").unwrap();
    assert_rejected(
        &(reference_text() + "\n[sprign]\narm_width_mm = 1.2\n"),
        &["line ", "sprign"],
    );
    assert_rejected(
        &(reference_text() + "\n[servo]\nf1_hz = 90\n"),
        &["line ", "servo"],
    );
}

#[test]
fn syntax_errors_name_the_line() {
    let text = edited("growth = 1.25", "growth = = 1.25");
    let msg = Geometry::from_str(&text, "broken.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("broken.toml") && msg.contains("line"), "{msg}");
}

#[test]
fn reserved_and_duplicate_names_are_rejected() {
    assert_rejected(
        &edited("name = \"coil\"", "name = \"plate\""),
        &["already the name"],
    );
    assert_rejected(&edited("name = \"coil\"", "name = \"air\""), &["reserved"]);
}

fn wedge_geometry() -> Geometry {
    let text = reference_text()
        + "\n[[region]]\nname = \"wedge\"\nmaterial = \"S15C\"\n\
           polygon = [[9.0, 0.0], [10.0, 0.0], [9.0, 1.0]]\n";
    Geometry::from_str(&text, "wedge.toml").unwrap()
}

#[test]
fn slanted_polygons_are_refused_by_the_structured_mesher_naming_the_edge() {
    let mut g = wedge_geometry();
    g.mesh.method = MeshMethod::Structured;
    let err = mesh::build(&g, Order::Linear, 1e-4)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("wedge") && err.contains("axis-aligned") && err.contains("delaunay"),
        "{err}"
    );
}

#[test]
fn auto_method_meshes_rectangles_structured_and_slanted_polygons_delaunay() {
    let g = load("reference.toml");
    assert_eq!(g.mesh.method, MeshMethod::Auto);
    let mm = mesh::build(&g, Order::Linear, 1e-4).unwrap();
    assert_eq!(mm.method, MeshMethod::Structured);
    let g = wedge_geometry();
    let mm = mesh::build(&g, Order::Linear, 1e-4).unwrap();
    assert_eq!(mm.method, MeshMethod::Delaunay);
    assert_conforming(&mm.base);
    assert_region_areas(&g, &mm.base);
    assert_morphs_exactly(&g, &mm, &[g.gap.min_m, g.gap.max_m]);
}

fn delaunay(name: &str) -> Geometry {
    let mut g = load(name);
    g.mesh.method = MeshMethod::Delaunay;
    g
}

#[test]
fn delaunay_meshes_are_conforming_with_exact_region_areas_25_degree_angles_and_right_gap_layers() {
    for name in ["reference.toml", "prototype.toml"] {
        let g = delaunay(name);
        for order in [Order::Linear, Order::Quadratic] {
            let mm = mesh::build(&g, order, g.gap.nominal_m).unwrap();
            assert_eq!(mm.method, MeshMethod::Delaunay);
            assert_conforming(&mm.base);
            assert_region_areas(&g, &mm.base);
            // Both files close their gaps for the triangulation.
            assert_eq!(mm.triangulated_gap_m, 0.0, "{name}");
            let s = mm.triangulation_shape();
            assert!(
                s.min_angle_deg >= 25.0 - 1e-6,
                "{name}: {}",
                s.min_angle_deg
            );
            assert!(s.max_aspect_ratio < 5.0, "{name}: {}", s.max_aspect_ratio);
            assert!(s.layer_cells > 0, "{name}");
            assert_eq!(s.layer_cells_not_aligned_right, 0, "{name}");
            assert_eq!(mm.gap_layers, g.mesh.gap_layers, "{name}");
        }
    }
}

#[test]
fn delaunay_morph_keeps_topology_exact_regions_and_positive_areas_over_the_gap_range() {
    let g = delaunay("reference.toml");
    let mm = mesh::build(&g, Order::Quadratic, g.gap.nominal_m).unwrap();
    let plate = mm.base.region_index("plate").unwrap();
    let n = 12;
    for k in 0..=n {
        let gap = g.gap.min_m + (g.gap.max_m - g.gap.min_m) * k as f64 / n as f64;
        let m = mm.at_gap(gap).unwrap();
        assert_eq!(m.triangles, mm.base.triangles);
        assert!(
            MeshQuality::of(&m, mm.gap_layers).min_area_m2 > 0.0,
            "gap {gap}"
        );
        assert_region_areas(&g, &m);
        let zmin = (0..m.triangles.len())
            .filter(|&c| m.cell_region[c] == plate)
            .flat_map(|c| m.triangles[c])
            .map(|v| m.points[v][1])
            .fold(f64::INFINITY, f64::min);
        assert!(
            (zmin - (3.0e-3 + gap)).abs() < 1e-12,
            "plate bottom {zmin} at {gap}"
        );
    }
}

/// Largest angle of triangle `c`, degrees.
fn max_angle_deg(m: &Mesh, c: usize) -> f64 {
    let p = m.triangles[c].map(|k| m.points[k]);
    (0..3)
        .map(|i| {
            let (a, b, d) = (p[i], p[(i + 1) % 3], p[(i + 2) % 3]);
            let (u, v) = ([b[0] - a[0], b[1] - a[1]], [d[0] - a[0], d[1] - a[1]]);
            let cos = (u[0] * v[0] + u[1] * v[1]) / (u[0].hypot(u[1]) * v[0].hypot(v[1]));
            cos.clamp(-1.0, 1.0).acos().to_degrees()
        })
        .fold(0.0, f64::max)
}

#[test]
fn delaunay_gap_has_the_requested_layers_in_columns_of_right_triangles_at_every_gap() {
    let g = delaunay("reference.toml");
    let layers = g.mesh.gap_layers;
    let mm = mesh::build(&g, Order::Linear, g.gap.nominal_m).unwrap();
    for gap in [g.gap.min_m, g.gap.nominal_m, g.gap.max_m] {
        let m = mm.at_gap(gap).unwrap();
        // Under the centre pole (r in [1.2, 3.0] mm) the gap's vertices lie on exactly
        // layers + 1 heights, evenly spaced.
        let mut zs: Vec<f64> = m
            .points
            .iter()
            .filter(|p| p[0] > 1.2e-3 && p[0] < 3.0e-3)
            .filter(|p| p[1] > 3.0e-3 - 1e-12 && p[1] < 3.0e-3 + gap + 1e-12)
            .map(|p| p[1])
            .collect();
        zs.sort_by(f64::total_cmp);
        zs.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        assert_eq!(zs.len(), layers + 1, "gap {gap}: heights {zs:?}");
        for (k, z) in zs.iter().enumerate() {
            let want = 3.0e-3 + gap * k as f64 / layers as f64;
            assert!((z - want).abs() < 1e-12, "gap {gap}: layer {k} at {z}");
        }
        // Those layers are columns of rectangles split in two, whose largest angle stays
        // 90 deg at every gap (the gap is opened into them after the triangulation).
        let (mut cells, mut not_right) = (0usize, 0usize);
        for c in 0..m.triangles.len() {
            let p = m.triangles[c].map(|k| m.points[k]);
            let (rc, zc) = (
                (p[0][0] + p[1][0] + p[2][0]) / 3.0,
                (p[0][1] + p[1][1] + p[2][1]) / 3.0,
            );
            if rc > 1.2e-3 && rc < 3.0e-3 && zc > 3.0e-3 && zc < 3.0e-3 + gap {
                cells += 1;
                if max_angle_deg(&m, c) > 90.0 + 1e-6 {
                    not_right += 1;
                }
            }
        }
        assert!(cells > 100 * layers, "gap {gap}: {cells} cells");
        assert_eq!(
            not_right, 0,
            "gap {gap}: {not_right} of {cells} gap triangles are not right triangles"
        );
    }
}

/// reference.toml (hand-tuned sizes) with a 0.2 mm x 45 deg chamfer on the pole's outer top
/// corner: a slanted edge, so `auto` meshes it with Delaunay.
fn chamfered_pole() -> Geometry {
    let text = edited(
        "[3.0, 3.0], [1.2, 3.0]",
        "[3.0, 2.8], [2.8, 3.0], [1.2, 3.0]",
    );
    Geometry::from_str(&text, "chamfered.toml").unwrap()
}

#[test]
fn delaunay_gap_layers_are_as_long_as_the_face_elements_and_one_layer_fine_at_the_gap_corners() {
    let g = chamfered_pole();
    let gap = g.gap.min_m;
    let layer = gap / g.mesh.gap_layers as f64;
    let mm = mesh::build(&g, Order::Linear, gap).unwrap();
    assert_eq!(mm.method, MeshMethod::Delaunay);
    assert_eq!(mm.triangulated_gap_m, 0.0);
    // The columns: the vertices on the pole face z = 3 mm, r in [1.2, 2.8] mm (the gap's
    // overlap; its ends are the gap corners).
    let mut rs: Vec<f64> = mm
        .base
        .points
        .iter()
        .filter(|p| (p[1] - 3.0e-3).abs() < 1e-12 && p[0] > 1.2e-3 - 1e-12 && p[0] < 2.8e-3 + 1e-12)
        .map(|p| p[0])
        .collect();
    rs.sort_by(f64::total_cmp);
    let dr: Vec<f64> = rs.windows(2).map(|w| w[1] - w[0]).collect();
    let face = 1.6e-3;
    // The size field: `fine_size` on the faces, one layer height at the corners.
    let widest = dr.iter().copied().fold(0.0, f64::max);
    assert!(widest <= 1.5 * g.mesh.fine_size_m, "widest column {widest}");
    assert!(
        dr[0] <= 2.0 * layer && dr[dr.len() - 1] <= 2.0 * layer,
        "corner columns {} {}",
        dr[0],
        dr[dr.len() - 1]
    );
    // Anisotropic: on average at least 4 layer heights long (an isotropic gap would need
    // face / layer = 640 columns here).
    assert!(
        (dr.len() as f64) < face / (4.0 * layer),
        "{} columns over {face} m at layer height {layer}",
        dr.len()
    );
    let s = mm.triangulation_shape();
    assert!(s.min_angle_deg >= 25.0 - 1e-6, "{}", s.min_angle_deg);
    assert_eq!(s.layer_cells_not_aligned_right, 0);
    assert_morphs_exactly(&g, &mm, &[g.gap.min_m, g.gap.nominal_m, g.gap.max_m]);
}

#[test]
fn delaunay_refuses_absurd_requests_before_allocating() {
    let mut g = delaunay("reference.toml");
    g.mesh.fine_size_m = 1e-9;
    g.mesh.size_m = 1e-9;
    let err = mesh::build(&g, Order::Linear, 1e-4).unwrap_err();
    assert!(matches!(err, mesh::MeshError::TooLarge { .. }), "{err}");
    // A budget the size field needs more than: refused by the vertex budget, not a panic.
    let mut g = delaunay("reference.toml");
    g.mesh.max_nodes = 5_000;
    let err = mesh::build(&g, Order::Linear, 1e-4).unwrap_err();
    assert!(matches!(err, mesh::MeshError::TooLarge { .. }), "{err}");
}

/// reference.toml with `fillets = [...]` added to the region whose definition starts with
/// `anchor`.
fn with_fillet(anchor: &str, fillet: &str) -> String {
    let text = reference_text();
    let at = text.find(anchor).expect("anchor") + anchor.len();
    let line_end = at + text[at..].find('\n').unwrap();
    format!(
        "{}\nfillets = [{fillet}]{}",
        &text[..line_end],
        &text[line_end..]
    )
}

#[test]
fn fillet_rounds_a_corner_with_the_exact_polygon_area_and_meshes_with_delaunay() {
    // The pole's top outer corner (3.0, 3.0) mm is vertex 6 of the stator polygon.
    let r = 0.2e-3;
    let m = 16.0;
    let text = with_fillet("material = \"steel\"", "{ corner = 6, radius_mm = 0.2 }");
    let g = Geometry::from_str(&text, "fillet.toml").unwrap();
    let plain = load("reference.toml");
    let area = |g: &Geometry| g.region("stator").unwrap().shape.area_at(1e-4);
    // Removed: the corner square r x r minus the fan of m triangles from the arc's centre.
    let removed = r * r - 0.5 * r * r * m * (std::f64::consts::PI / (2.0 * m)).sin();
    let got = area(&plain) - area(&g);
    assert!(
        (got / removed - 1.0).abs() < 1e-9,
        "removed {got} vs {removed}"
    );
    assert!((removed / (r * r * (1.0 - std::f64::consts::FRAC_PI_4)) - 1.0).abs() < 0.02);
    let mm = mesh::build(&g, Order::Quadratic, 1e-4).unwrap();
    assert_eq!(mm.method, MeshMethod::Delaunay);
    assert_conforming(&mm.base);
    // The arc meets the gap face tangentially: no sliver there.
    let q = MeshQuality::of(&mm.base, mm.gap_layers);
    assert!(
        q.min_angle_deg >= 25.0 - 1e-6,
        "min angle {}",
        q.min_angle_deg
    );
    assert_morphs_exactly(&g, &mm, &[g.gap.min_m, 1e-4, g.gap.max_m]);
    // A fillet on the moving plate moves with it: its lower corners are 0 and 1.
    let text = with_fillet(
        "rect = [1.0, 7.5, \"3.0 + g\", \"3.8 + g\"]",
        "{ corner = 1, radius_mm = 0.3 }",
    );
    let g = Geometry::from_str(&text, "fillet-plate.toml").unwrap();
    let mm = mesh::build(&g, Order::Linear, 1e-4).unwrap();
    assert_morphs_exactly(&g, &mm, &[g.gap.min_m, g.gap.max_m]);
}

#[test]
fn bad_fillets_are_rejected_naming_the_field() {
    let steel = "material = \"steel\"";
    assert_rejected(
        &with_fillet(steel, "{ corner = 8, radius_mm = 0.2 }"),
        &["fillets[0]", "corner 8", "0..7"],
    );
    assert_rejected(
        &with_fillet(steel, "{ corner = 6, radius_mm = 2.0 }"),
        &["fillets", "edge", "long"],
    );
    assert_rejected(
        &with_fillet(steel, "{ corner = 6, radius_mm = -0.1 }"),
        &["fillets[0].radius_mm", "(0, 1000]"],
    );
    assert_rejected(
        &with_fillet(
            steel,
            "{ corner = 6, radius_mm = 0.1 }, { corner = 6, radius_mm = 0.1 }",
        ),
        &["fillets[1]", "twice"],
    );
    assert_rejected(
        &with_fillet(steel, "{ corner = 6, radius_mm = 0.1, segments = 1 }"),
        &["segments"],
    );
    // The shaft's top corners move with g, its bottom corners do not.
    assert_rejected(
        &with_fillet(
            "rect = [0.0, 1.0, -1.0, \"5.0 + g\"]",
            "{ corner = 2, radius_mm = 0.1 }",
        ),
        &["fillets[0]", "move differently"],
    );
}

#[test]
fn unknown_mesh_method_is_rejected_naming_the_field() {
    assert_rejected(
        &edited("growth = 1.25", "growth = 1.25\nmethod = \"voronoi\""),
        &["mesh.method", "voronoi", "delaunay"],
    );
}

#[test]
fn from_table_revalidates_an_edited_document() {
    let g = load("reference.toml");
    let mut raw = g.raw.clone();
    raw["gap"]["nominal_um"] = toml::Value::Float(62.4);
    let g2 = Geometry::from_table(raw.clone(), "edited").unwrap();
    assert!((g2.gap.nominal_m - 62.4e-6).abs() < 1e-15);
    raw["gap"]["nominal_um"] = toml::Value::Float(1000.0);
    assert!(Geometry::from_table(raw, "edited").is_err());
}

#[test]
fn inline_materials_linear_and_nonlinear() {
    let g = load("reference-linear.toml");
    let steel = g.materials.get("steel").unwrap();
    assert!(
        matches!(steel.magnetic, stiffact::materials::MagneticLaw::Linear { mu_r } if mu_r == 1000.0)
    );
    assert_eq!(
        steel.density, 7870.0,
        "mechanical constants copied from `like`"
    );
    let g = load("reference.toml");
    let steel = g.materials.get("steel").unwrap();
    assert!(!steel.magnetic.is_linear());
    // Bad inline tables: both laws, a non-monotone curve.
    assert_rejected(
        &edited(
            "like = \"steel_reference\"",
            "mu_r = 5.0\nlike = \"steel_reference\"",
        ),
        &["exactly one of mu_r"],
    );
    assert_rejected(
        &edited("[700, 1.26]", "[700, 1.00]"),
        &["materials.steel.bh", "point 5"],
    );
}

// ---------------------------------------------------------------- export

#[test]
fn gmsh_export_round_trips_nodes_and_elements() {
    let g = load("reference.toml");
    for order in [Order::Linear, Order::Quadratic] {
        let m = mesh::build(&g, order, 1e-4).unwrap().base;
        let text = mesh::export::to_gmsh(&m);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[1], "4.1 0 8");
        let at = |tag: &str| lines.iter().position(|l| *l == tag).unwrap();
        let nodes: Vec<usize> = lines[at("$Nodes") + 1]
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(nodes[1], m.points.len());
        let first = at("$Nodes") + 3 + m.points.len();
        for (k, p) in m.points.iter().enumerate().step_by(997) {
            let xyz: Vec<f64> = lines[first + k]
                .split_whitespace()
                .map(|x| x.parse().unwrap())
                .collect();
            assert_eq!([xyz[0], xyz[1]], *p);
        }
        // Count the triangles of each block and compare with the regions.
        let e0 = at("$Elements");
        let head: Vec<usize> = lines[e0 + 1]
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(head[1], m.triangles.len() + m.boundary.len());
        let mut i = e0 + 2;
        let mut triangles = 0;
        while lines[i] != "$EndElements" {
            let b: Vec<usize> = lines[i]
                .split_whitespace()
                .map(|x| x.parse().unwrap())
                .collect();
            let want_nodes = match (b[0], order) {
                (2, Order::Linear) => 3,
                (2, Order::Quadratic) => 6,
                (1, Order::Linear) => 2,
                _ => 3,
            };
            for l in &lines[i + 1..i + 1 + b[3]] {
                assert_eq!(l.split_whitespace().count(), want_nodes + 1);
            }
            if b[0] == 2 {
                triangles += b[3];
                assert_eq!(
                    b[3],
                    m.cell_region.iter().filter(|&&r| r + 1 == b[1]).count()
                );
            }
            i += 1 + b[3];
        }
        assert_eq!(triangles, m.triangles.len());
    }
}

#[test]
fn vtk_export_has_consistent_sections() {
    let g = load("reference.toml");
    let m = mesh::build(&g, Order::Quadratic, 1e-4).unwrap().base;
    let text = mesh::export::to_vtk(&m);
    assert!(text.contains(&format!("POINTS {} double", m.points.len())));
    assert!(text.contains(&format!(
        "CELLS {} {}",
        m.triangles.len(),
        7 * m.triangles.len()
    )));
    assert!(text.contains(&format!("CELL_TYPES {}", m.triangles.len())));
    assert!(text.lines().filter(|l| *l == "22").count() >= m.triangles.len());
}

#[test]
fn picture_renders_svg_with_both_panels() {
    let g = load("reference.toml");
    let m = mesh::build(&g, Order::Linear, 20e-6).unwrap().base;
    let spec = mesh_picture::PictureSpec::for_geometry(&g, &m);
    // The zoom window contains the centre pole's corner (3.0 mm) and the gap.
    assert!(spec.zoom_mm[0] < 3.0 && spec.zoom_mm[1] > 3.0);
    assert!(spec.zoom_mm[2] < 3.0 && spec.zoom_mm[3] > 3.02);
    let svg = mesh_picture::render_svg(&m, &spec).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("zoom on the gap"));
}

// ---------------------------------------------------------------- property tests

mod properties {
    use super::*;
    use proptest::prelude::*;

    /// Gap, outer boundary and mesh sections of the random layouts.
    const LAYOUT_HEADER: &str = "[gap]\nnominal_um = 50\nmin_um = 10\nmax_um = 200\n\
                                 [outer]\nextent_mm = 40\n\
                                 [mesh]\nsize_mm = 0.5\nfine_size_mm = 0.1\nfar_size_mm = 8\n\
                                 gap_layers = 2\ngrowth = 1.4\n";

    /// A moving plate 0.5 mm thick, a gap above the top of the grid, across its whole width.
    fn plate_above(rs: &[f64], zs: &[f64]) -> String {
        let top = zs[zs.len() - 1];
        format!(
            "[[region]]\nname = \"plate\"\nmaterial = \"S15C\"\n\
             rect = [0.0, {}, \"{top} + g\", \"{} + g\"]\n",
            rs[rs.len() - 1],
            top + 0.5
        )
    }

    /// A random layout of non-overlapping rectangles on a coarse random grid (mm), one of them
    /// a coil, optionally with a moving plate above everything.
    fn layout() -> impl Strategy<Value = String> {
        (
            proptest::collection::btree_set(1u32..40, 2..6),
            proptest::collection::btree_set(0i32..40, 2..6),
            proptest::collection::vec((0usize..5, 0usize..5, 0usize..3), 1..6),
            any::<bool>(),
        )
            .prop_map(|(rs, zs, cells, plate)| {
                let rs: Vec<f64> = rs.into_iter().map(|v| v as f64 * 0.25).collect();
                let zs: Vec<f64> = zs.into_iter().map(|v| v as f64 * 0.25 - 5.0).collect();
                let mut used = std::collections::BTreeSet::new();
                let mut text = String::from(LAYOUT_HEADER);
                let mats = ["S15C", "copper", "aluminium"];
                for (k, (i, j, m)) in cells.into_iter().enumerate() {
                    let (i, j) = (i % (rs.len() - 1), j % (zs.len() - 1));
                    if !used.insert((i, j)) {
                        continue;
                    }
                    text += &format!(
                        "[[region]]\nname = \"r{k}\"\nmaterial = \"{}\"\nrect = [{}, {}, {}, {}]\n",
                        mats[m],
                        rs[i],
                        rs[i + 1],
                        zs[j],
                        zs[j + 1]
                    );
                    if used.len() == 1 {
                        text += "coil = { turns = 10 }\n";
                    }
                }
                if plate {
                    text += &plate_above(&rs, &zs);
                }
                text
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

        #[test]
        fn random_valid_rectangle_layouts_mesh_without_error(text in layout()) {
            let g = Geometry::from_str(&text, "random.toml").unwrap();
            let mm = mesh::build(&g, Order::Linear, g.gap.nominal_m).unwrap();
            assert_conforming(&mm.base);
            for q in assert_morphs_exactly(&g, &mm, &[g.gap.min_m, g.gap.nominal_m, g.gap.max_m]) {
                prop_assert!(q.max_angle_deg <= 90.0 + 1e-9);
            }
        }

    }

    /// Random layouts with slanted edges: cells of a coarse random grid hold a rectangle, or
    /// two triangles split along either diagonal (different materials, so the slanted edge is
    /// shared by two regions), or stay air; optionally a moving plate above everything.
    fn wedge_layout() -> impl Strategy<Value = String> {
        (
            proptest::collection::btree_set(1u32..40, 2..5),
            proptest::collection::btree_set(0i32..40, 2..5),
            proptest::collection::vec((0usize..4, 0usize..4, 0usize..4), 1..6),
            any::<bool>(),
        )
            .prop_map(|(rs, zs, cells, plate)| {
                let rs: Vec<f64> = rs.into_iter().map(|v| v as f64 * 0.25).collect();
                let zs: Vec<f64> = zs.into_iter().map(|v| v as f64 * 0.25 - 5.0).collect();
                let mut used = std::collections::BTreeSet::new();
                let mut text = String::from(LAYOUT_HEADER);
                let mut coil = false;
                for (k, (i, j, kind)) in cells.into_iter().enumerate() {
                    let (i, j) = (i % (rs.len() - 1), j % (zs.len() - 1));
                    if !used.insert((i, j)) {
                        continue;
                    }
                    let (a, b, c, d) = (rs[i], rs[i + 1], zs[j], zs[j + 1]);
                    let coil_line = if coil { "" } else { "coil = { turns = 10 }\n" };
                    coil = true;
                    match kind {
                        0 => {
                            text += &format!(
                                "[[region]]\nname = \"r{k}\"\nmaterial = \"copper\"\n\
                                 rect = [{a}, {b}, {c}, {d}]\n{coil_line}"
                            )
                        }
                        1 | 2 => {
                            let (t1, t2) = if kind == 1 {
                                (
                                    format!("[[{a}, {c}], [{b}, {c}], [{b}, {d}]]"),
                                    format!("[[{a}, {c}], [{b}, {d}], [{a}, {d}]]"),
                                )
                            } else {
                                (
                                    format!("[[{a}, {c}], [{b}, {c}], [{a}, {d}]]"),
                                    format!("[[{b}, {c}], [{b}, {d}], [{a}, {d}]]"),
                                )
                            };
                            text += &format!(
                                "[[region]]\nname = \"w{k}a\"\nmaterial = \"copper\"\n\
                                 polygon = {t1}\n{coil_line}\
                                 [[region]]\nname = \"w{k}b\"\nmaterial = \"S15C\"\n\
                                 polygon = {t2}\n"
                            )
                        }
                        _ => {
                            text += &format!(
                                "[[region]]\nname = \"r{k}\"\nmaterial = \"S15C\"\n\
                                 rect = [{a}, {b}, {c}, {d}]\nfillets = [{{ corner = 2, \
                                 radius_mm = {} }}]\n{coil_line}",
                                0.3 * (b - a).min(d - c)
                            )
                        }
                    }
                }
                if plate {
                    text += &plate_above(&rs, &zs);
                }
                text
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

        #[test]
        fn random_layouts_with_slanted_edges_and_fillets_mesh_or_fail_cleanly(text in wedge_layout()) {
            let g = Geometry::from_str(&text, "wedges.toml").unwrap();
            match mesh::build(&g, Order::Linear, g.gap.nominal_m) {
                Ok(mm) => {
                    assert_conforming(&mm.base);
                    assert_morphs_exactly(&g, &mm, &[g.gap.min_m, g.gap.nominal_m, g.gap.max_m]);
                }
                // Refusals must be typed errors with a message, never a panic.
                Err(e) => prop_assert!(!e.to_string().is_empty()),
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

        #[test]
        fn random_valid_rectangle_layouts_mesh_with_delaunay_too(text in layout()) {
            let mut g = Geometry::from_str(&text, "random.toml").unwrap();
            g.mesh.method = MeshMethod::Delaunay;
            let mm = mesh::build(&g, Order::Linear, g.gap.nominal_m).unwrap();
            assert_conforming(&mm.base);
            let s = mm.triangulation_shape();
            prop_assert!(s.min_angle_deg >= 25.0 - 1e-6, "min angle {}", s.min_angle_deg);
            prop_assert_eq!(s.layer_cells_not_aligned_right, 0);
            assert_morphs_exactly(&g, &mm, &[g.gap.min_m, g.gap.nominal_m, g.gap.max_m]);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

        #[test]
        fn arbitrary_bytes_give_an_error_not_a_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
            let text = String::from_utf8_lossy(&bytes);
            let _ = Geometry::from_str(&text, "fuzz.toml");
        }

        #[test]
        fn mutated_reference_files_never_panic(
            edits in proptest::collection::vec((any::<prop::sample::Index>(), prop::sample::select(vec![
                "", "0", "-1", "nan", "inf", "1e300", "\"g\"", "\"1 + g\"", "[", "]", ",", "=",
                "\n", "\"", "-", "1e-300", "[[region]]", "9999999",
            ])), 1..4)
        ) {
            let mut text = super::reference_text();
            for (at, with) in edits {
                let mut k = at.index(text.len());
                while !text.is_char_boundary(k) {
                    k -= 1;
                }
                let end = (k + 1 + at.index(4)).min(text.len());
                let mut end = end;
                while !text.is_char_boundary(end) {
                    end -= 1;
                }
                text.replace_range(k..end.max(k), with);
            }
            if let Ok(mut g) = Geometry::from_str(&text, "mutated.toml") {
                g.mesh.max_nodes = 200_000;
                if let Ok(mm) = mesh::build(&g, Order::Linear, g.gap.nominal_m) {
                    let _ = mm.at_gap(g.gap.max_m).unwrap();
                }
            }
        }
    }
}

// ---------------------------------------------------------------- CLI

#[test]
fn mesh_cli_writes_exports_and_json_report() {
    let scratch = super::util::scratch("mesh-cli");
    let out = scratch.join("out");
    let file = super::bundled::hand_tuned_file("reference.toml", &scratch.join("in"));
    let v = super::util::json_stdout(&[
        "mesh",
        file.to_str().unwrap(),
        "--gap-um",
        "62.4",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    for key in [
        "nodes",
        "elements",
        "min_angle_deg",
        "gap_layers",
        "regions",
    ] {
        assert!(v.get(key).is_some(), "JSON lacks {key}");
    }
    assert_eq!(v["gap_layers"], 4);
    assert!(v["regions"]["stator"].as_u64().unwrap() > 0);
    assert!((v["gap_um"].as_f64().unwrap() - 62.4).abs() < 1e-9);
    for f in ["mesh.msh", "mesh.vtk", "mesh.svg", "mesh.png", "mesh.json"] {
        let meta = std::fs::metadata(out.join(f)).unwrap();
        assert!(meta.len() > 1000, "{f} is too small");
    }
    // Bad input: exit code 2 and a message naming the problem.
    let bad = super::util::stiffact(&["mesh", "geometries/reference.toml", "--gap-um", "500"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("outside the declared range"));
}

#[test]
fn picture_of_a_geometry_without_moving_parts_renders() {
    let t = reference_text();
    let cut = t.find("[[region]]\nname = \"plate\"").unwrap();
    let text = t[..cut].replace("\"5.0 + g\"", "5.0");
    let g = Geometry::from_str(&text, "static.toml").unwrap();
    assert!(g.regions.iter().all(|r| !r.moving));
    let mm = mesh::build(&g, Order::Linear, g.gap.nominal_m).unwrap();
    assert_eq!(mm.gap_layers, 0);
    assert!(mm.base.gap_velocity.iter().all(|&v| v == 0.0));
    let spec = mesh_picture::PictureSpec::for_geometry(&g, &mm.base);
    assert!(spec.zoom_mm.iter().all(|v| v.is_finite()));
    mesh_picture::render_svg(&mm.base, &spec).unwrap();
}

#[test]
fn prototype_picture_zooms_on_the_pole_corner_not_the_shaft_end() {
    let g = load("prototype.toml");
    let m = mesh::build(&g, Order::Linear, g.gap.nominal_m)
        .unwrap()
        .base;
    let z = mesh_picture::PictureSpec::for_geometry(&g, &m).zoom_mm;
    // Bobbin corner (2.6 mm, 3.2 mm), gap up to 3.2624 mm; the shaft's moving bottom (0.3 mm + g)
    // has no fixed face and must not be taken for the gap.
    assert!(z[0] < 2.6 && z[1] > 2.6, "{z:?}");
    assert!(z[2] < 3.2 && z[3] > 3.2624, "{z:?}");
}
