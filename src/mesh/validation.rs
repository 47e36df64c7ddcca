//! Validation cases of the geometry, materials and mesh stage (documented in
//! `validation/geometry_mesh.md`). Each runs in milliseconds.

use crate::case::CaseResult;
use crate::geometry::Geometry;
use crate::materials::{reference_steel_table, BhCurve};

const REFERENCE: &str = include_str!("../../geometries/reference.toml");

fn reference() -> Option<Geometry> {
    Geometry::from_str(REFERENCE, "geometries/reference.toml").ok()
}

/// Simpson's rule on `n` (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let s: f64 = (1..n)
        .map(|k| f(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    (f(a) + f(b) + s) * h / 3.0
}

/// All cases of this stage.
pub fn validation_cases() -> Vec<CaseResult> {
    let mut out = bh_cases();
    let Some(g) = reference() else {
        out.push(CaseResult::absolute(
            "mesh-reference",
            "geometries/reference.toml",
            "loads",
            1.0,
            0.0,
            0.0,
        ));
        return out;
    };
    out.extend(structured_mesh_cases(&g));
    out.extend(delaunay_mesh_cases(&g));
    out
}

const GEO: &str = "reference geometry (geometries/reference.toml)";

/// The B-H interpolant: reproduces its table, its co-energy integral is exact, its tail
/// has slope mu0.
fn bh_cases() -> Vec<CaseResult> {
    let mut out = Vec::new();
    let (h, b) = reference_steel_table();
    let src = "reference B-H table (geometries/reference.toml)";
    match BhCurve::new(h, b) {
        Ok(c) => {
            out.push(CaseResult::absolute(
                "bh-reproduces-table",
                src,
                "B at H = 300 A/m (T)",
                0.85,
                c.b_of_h(300.0),
                1e-9,
            ));
            let w = simpson(|x| c.h_of_b(x), 0.0, 2.0, 20_000);
            out.push(CaseResult::relative(
                "bh-energy-exact",
                "Simpson quadrature of the interpolant",
                "w(2.0 T) (J/m^3)",
                w,
                c.energy_density(2.0),
                1e-6,
            ));
            out.push(CaseResult::absolute(
                "bh-tail-slope-mu0",
                "B-H tail: continue beyond the table with slope mu0",
                "mu0 (H(3 T) - H(2.5 T)) / 0.5 T",
                1.0,
                crate::materials::MU0 * (c.h_of_b(3.0) - c.h_of_b(2.5)) / 0.5,
                1e-12,
            ));
        }
        Err(_) => out.push(CaseResult::absolute(
            "bh-reproduces-table",
            src,
            "table valid",
            1.0,
            0.0,
            0.0,
        )),
    }
    out
}

/// The reference geometry's mesh at 10 um (its edges are horizontal or vertical: the auto
/// method picks the structured mesher): stator area, gap layers, and
/// the plate's position after morphing to 200 um.
fn structured_mesh_cases(g: &Geometry) -> Vec<CaseResult> {
    let mut out = Vec::new();
    let geo = GEO;
    match super::build(g, super::Order::Linear, 10e-6) {
        Ok(mm) => {
            let stator = mm.base.region_index("stator").unwrap_or(usize::MAX);
            let area: f64 = (0..mm.base.triangles.len())
                .filter(|&c| mm.base.cell_region[c] == stator)
                .map(|c| mm.base.triangle_area(c))
                .sum();
            out.push(CaseResult::relative(
                "mesh-stator-area",
                geo,
                "stator area (mm^2): base 6.3x0.8 + pole 1.8x2.2 + wall 1.5x2.2",
                12.3,
                area * 1e6,
                1e-9,
            ));
            out.push(CaseResult::absolute(
                "mesh-gap-layers",
                "mesh controls: at least the requested layers across the gap",
                "element layers across a 10 um gap",
                g.mesh.gap_layers as f64,
                mm.gap_layers as f64,
                0.0,
            ));
            let plate_bottom = mm.at_gap(200e-6).ok().and_then(|m| {
                let p = m.region_index("plate")?;
                (0..m.triangles.len())
                    .filter(|&c| m.cell_region[c] == p)
                    .flat_map(|c| m.triangles[c])
                    .map(|v| m.points[v][1])
                    .reduce(f64::min)
            });
            out.push(CaseResult::absolute(
                "mesh-morph-plate",
                "plate [3.0 + g, 3.8 + g] mm morphed from 10 um to 200 um",
                "plate bottom (mm)",
                3.2,
                plate_bottom.unwrap_or(f64::NAN) * 1e3,
                1e-9,
            ));
        }
        Err(_) => out.push(CaseResult::absolute(
            "mesh-reference",
            geo,
            "meshes",
            1.0,
            0.0,
            0.0,
        )),
    }
    out
}

/// The reference geometry's Delaunay mesh built at 100 um: stator area after morphing to
/// 10 um, the minimum angle outside the gap layers where it was triangulated (with the gap
/// closed) and the gap layers' right angles.
fn delaunay_mesh_cases(g: &Geometry) -> Vec<CaseResult> {
    let mut out = Vec::new();
    let geo = GEO;
    let mut gd = g.clone();
    gd.mesh.method = crate::geometry::MeshMethod::Delaunay;
    match super::build(&gd, super::Order::Linear, 100e-6) {
        Ok(mm) => {
            let stator = mm.base.region_index("stator").unwrap_or(usize::MAX);
            out.push(CaseResult::relative(
                "delaunay-stator-area",
                geo,
                "stator area (mm^2), Delaunay mesh morphed from 100 um to 10 um",
                12.3,
                mm.at_gap(10e-6)
                    .map(|m| m.region_area_m2(stator) * 1e6)
                    .unwrap_or(f64::NAN),
                1e-9,
            ));
            let shape = mm.triangulation_shape();
            out.push(CaseResult::at_least(
                "delaunay-min-angle",
                "spade refinement asked for 25 deg",
                "minimum angle outside the gap layers where triangulated (deg)",
                25.0 - 1e-6,
                shape.min_angle_deg,
            ));
            out.push(CaseResult::absolute(
                "delaunay-gap-layers-right",
                geo,
                "gap-layer cells that are not axis-aligned right triangles",
                0.0,
                shape.layer_cells_not_aligned_right as f64,
                0.0,
            ));
        }
        Err(_) => out.push(CaseResult::absolute(
            "delaunay-reference",
            geo,
            "meshes with the Delaunay mesher",
            1.0,
            0.0,
            0.0,
        )),
    }
    out
}

// The cases run once in `cargo test`, with every stage's: the integration test
// `design::every_validation_case_of_every_stage_passes`.
