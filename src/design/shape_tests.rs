//! The file-level parameters: enumeration, ties, and the gradient check of every magnetic
//! derivative against central differences of re-solves on the moved mesh (same topology),
//! on the bundled reference geometry (structured mesh) and on it with a chamfered pole and two
//! fillets (Delaunay mesh, a slanted edge and fillet radii).

use super::*;
use crate::fem::sensitivity::sensitivity;
use crate::fem::{engine_for, Engine, FemSettings, NewtonSettings};
use crate::materials::BhCurve;
use crate::mesh::Order;

fn geometry(edit: &[(&str, &str)]) -> Geometry {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/geometries/reference.toml");
    let mut text = std::fs::read_to_string(path).unwrap();
    for (from, to) in edit {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    Geometry::from_str(&text, "reference.toml").unwrap()
}

/// The reference with the pole's outer top corner chamfered 0.2 mm x 45 deg, the stator's
/// outer bottom corner and the coil's outer top corner rounded.
fn chamfered_filleted() -> Geometry {
    geometry(&[
        (
            "[3.0, 3.0], [1.2, 3.0],\n]",
            "[3.0, 2.8], [2.8, 3.0], [1.2, 3.0],\n]\nfillets = [{ corner = 1, radius_mm = 0.5 }]",
        ),
        (
            "rect = [3.2, 5.8, 1.0, 2.9]",
            "rect = [3.2, 5.8, 1.0, 2.9]\nfillets = [{ corner = 2, radius_mm = 0.3 }]",
        ),
    ])
}

struct Case {
    geom: Geometry,
    mesh: Mesh,
    engine: Engine,
}

const CURRENT: f64 = 0.3;

fn case(geom: Geometry, order: Order) -> Case {
    let settings = FemSettings {
        order,
        ..FemSettings::default()
    };
    let morph = crate::fem::build_mesh(&geom, &settings, geom.gap.nominal_m).unwrap();
    let mut engine = engine_for(&geom, &morph, &settings).unwrap();
    engine.newton = NewtonSettings {
        residual_tol: 1e-10,
        update_tol: 1e-10,
        error_tol: None,
        ..NewtonSettings::default()
    };
    Case {
        mesh: morph.base,
        geom,
        engine,
    }
}

fn solve(engine: &Engine, mesh: &Mesh) -> MagneticSensitivity {
    let prep = engine.prepare(mesh).unwrap();
    let mut ls = engine.linear_solver();
    let s = engine.solve(&prep, CURRENT, None, &mut ls).unwrap();
    sensitivity(engine, &prep, mesh, CURRENT, &s.a_phi, &mut ls).unwrap()
}

fn q(s: &MagneticSensitivity) -> [f64; 3] {
    [s.force_n, s.flux_linkage_wb, s.incremental_inductance_h]
}

/// The central difference of parameter `k` of `set` (step `h` in its unit).
fn central(c: &Case, set: &ParameterSet, k: usize, h: f64) -> [f64; 3] {
    let at = |s: f64| -> [f64; 3] {
        match &set.effects[k] {
            Effect::Nodes(v) => {
                let mut m = c.mesh.clone();
                for (p, vn) in m.points.iter_mut().zip(v) {
                    p[0] += s * vn[0];
                    p[1] += s * vn[1];
                }
                q(&solve(&c.engine, &m))
            }
            Effect::Permeability { regions, per_unit } => {
                let mut e = engine_copy(c);
                for &r in regions {
                    e.model.laws[r] = scaled(&e.model.laws[r], 1.0 + s * per_unit);
                }
                q(&solve(&e, &c.mesh))
            }
            Effect::Turns { coil } => {
                let mut e = engine_copy(c);
                e.model.coils[*coil].turns += s;
                q(&solve(&e, &c.mesh))
            }
        }
    };
    let (p, m) = (at(h), at(-h));
    [0, 1, 2].map(|i| (p[i] - m[i]) / (2.0 * h))
}

fn engine_copy(c: &Case) -> Engine {
    let mut e = Engine::new(
        &c.mesh,
        c.engine.model.clone(),
        c.engine.topo.outer,
        c.engine.newton,
    )
    .unwrap();
    e.newton = c.engine.newton;
    e
}

/// The law with its permeability multiplied by `k` (a B-H table's H column divided by k:
/// exact below its second-last point).
fn scaled(law: &MagneticLaw, k: f64) -> MagneticLaw {
    match law {
        MagneticLaw::Linear { mu_r } => MagneticLaw::Linear { mu_r: mu_r * k },
        MagneticLaw::Nonlinear(c) => MagneticLaw::Nonlinear(
            BhCurve::new(c.h.iter().map(|h| h / k).collect(), c.b.clone()).unwrap(),
        ),
    }
}

/// Checks every parameter of `names` (all when empty) and prints the table rows.
fn gradient_check(c: &Case, only: &[&str]) -> usize {
    let set = ParameterSet::enumerate(&c.geom, &c.mesh).unwrap();
    let base = solve(&c.engine, &c.mesh);
    let d = set.derivatives(&base).unwrap();
    let mut checked = 0;
    for (k, p) in set.params.iter().enumerate() {
        if !only.is_empty() && !only.iter().any(|o| p.name().contains(o)) {
            continue;
        }
        let h = match &set.effects[k] {
            Effect::Nodes(v) => {
                let vmax = v
                    .iter()
                    .fold(0.0f64, |m, x| m.max(x[0].abs()).max(x[1].abs()));
                2e-8 / vmax
            }
            Effect::Permeability { per_unit, .. } => 1e-4 / per_unit,
            Effect::Turns { .. } => 1e-2,
        };
        let fd = central(c, &set, k, h);
        let ad = [
            d[k].force_n,
            d[k].flux_linkage_wb,
            d[k].incremental_inductance_h,
        ];
        for (i, what) in ["F", "lambda", "L_inc"].iter().enumerate() {
            let rel = (ad[i] - fd[i]).abs() / ad[i].abs().max(fd[i].abs()).max(1e-300);
            eprintln!(
                "| {} | {what} | {:+.9e} | {:+.9e} | {rel:.1e} |",
                p.name(),
                ad[i],
                fd[i]
            );
            // the re-solves are exact to ~1e-12 relative: their difference over 2 h carries
            // 1e-12 |Q| / h of noise (the floor of small derivatives)
            let qi = [
                base.force_n,
                base.flux_linkage_wb,
                base.incremental_inductance_h,
            ][i];
            let noise = 1e-12 * qi.abs() / h;
            assert!(
                rel < 1e-4 || (ad[i] - fd[i]).abs() < noise,
                "{} {what}: adjoint {} fd {}",
                p.name(),
                ad[i],
                fd[i]
            );
        }
        checked += 1;
    }
    checked
}

#[test]
fn reference_parameters_are_enumerated_with_their_ties() {
    let c = case(geometry(&[]), Order::Linear);
    let set = ParameterSet::enumerate(&c.geom, &c.mesh).unwrap();
    let names: Vec<String> = set.params.iter().map(ShapeParameter::name).collect();
    for n in &names {
        eprintln!("parameter {n}");
    }
    for f in &set.fixed {
        eprintln!("fixed {}: {}", f.path, f.reason);
    }
    // the shaft's radius is the plate's bore: one parameter
    assert!(
        names
            .iter()
            .any(|n| n.contains("region.shaft.rect.1") && n.contains("region.plate.rect.0")),
        "{names:?}"
    );
    // the shaft on the axis cannot leave it
    assert!(set.fixed.iter().any(|f| f.path == "region.shaft.rect.0"));
    for must in [
        "gap.nominal_um",
        "region.coil.coil.turns",
        "materials.steel.permeability_factor",
        "region.coil.rect.0",
    ] {
        assert!(names.iter().any(|n| n == must), "{must} in {names:?}");
    }
}

#[test]
fn every_reference_parameter_gradient_equals_central_differences() {
    let c = case(geometry(&[]), Order::Linear);
    let n = gradient_check(&c, &[]);
    assert!(n >= 10, "{n} parameters checked");
}

#[test]
fn slanted_edge_and_fillet_radius_gradients_equal_central_differences() {
    let c = case(chamfered_filleted(), Order::Linear);
    assert_eq!(
        crate::mesh::build(&c.geom, Order::Linear, c.geom.gap.nominal_m)
            .unwrap()
            .method,
        crate::geometry::MeshMethod::Delaunay
    );
    let n = gradient_check(
        &c,
        &[
            "polygon.6.1",
            "polygon.7.0",
            "fillets.0.radius_mm",
            "gap.nominal_um",
            "coil.rect.1",
        ],
    );
    assert!(n >= 5, "{n}");
}

#[test]
fn quadratic_elements_keep_the_gradients_exact() {
    let c = case(geometry(&[]), Order::Quadratic);
    let n = gradient_check(
        &c,
        &[
            "region.coil.rect.3",
            "gap.nominal_um",
            "permeability_factor",
        ],
    );
    assert_eq!(n, 3);
}

fn prototype() -> Geometry {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/geometries/prototype.toml");
    Geometry::from_file(path).unwrap()
}

#[test]
fn prototype_size_is_its_regions_extent_and_iron_volume() {
    let g = prototype();
    let s = super::super::size::size_of(&g);
    // yoke base z 0 up to the plate top 3.9 mm + the 62.4 um gap; r up to 7.5 mm
    assert!((s.actuator_height_mm - 3.9624).abs() < 1e-9, "{s:?}");
    assert!((s.actuator_outer_diameter_mm - 15.0).abs() < 1e-9, "{s:?}");
    // yoke (base ring and wall), bobbin and plate: S15C; shaft aluminium and coil copper not
    let pi = std::f64::consts::PI;
    let ring = |r0: f64, r1: f64, h: f64| pi * (r1 * r1 - r0 * r0) * h;
    let iron =
        ring(1.2, 7.5, 0.7) + ring(6.3, 7.5, 2.5) + ring(1.2, 2.6, 2.5) + ring(1.0, 7.5, 0.7);
    assert!(
        (s.magnet_volume_mm3 - iron).abs() < 1e-9 * iron,
        "{} {iron}",
        s.magnet_volume_mm3
    );
}

#[test]
fn size_derivatives_are_exact_against_central_differences() {
    let g = prototype();
    let mesh = crate::mesh::build(&g, Order::Linear, g.gap.nominal_m)
        .unwrap()
        .base;
    let set = ParameterSet::enumerate(&g, &mesh).unwrap();
    let d = super::super::size::size_derivatives(&set);
    let mut checked = 0;
    for (k, p) in set.params.iter().enumerate() {
        if set.vertex_velocity[k].is_empty() {
            continue;
        }
        let h = 1e-4 * p.value.abs().max(1.0);
        let (Ok(a), Ok(b)) = (moved(&g, &p.paths, h), moved(&g, &p.paths, -h)) else {
            continue;
        };
        let s0 = super::super::size::size_of(&g);
        let (sa, sb) = (
            super::super::size::size_of(&a),
            super::super::size::size_of(&b),
        );
        // height and diameter are extremes, piecewise linear: the one-sided difference for an
        // increase (the derivative given); the volume is smooth: central
        let fd = [
            (sa.actuator_height_mm - s0.actuator_height_mm) / h,
            (sa.actuator_outer_diameter_mm - s0.actuator_outer_diameter_mm) / h,
            (sa.magnet_volume_mm3 - sb.magnet_volume_mm3) / (2.0 * h),
        ];
        let ad = [
            d[k].actuator_height_mm,
            d[k].actuator_outer_diameter_mm,
            d[k].magnet_volume_mm3,
        ];
        for i in 0..3 {
            assert!(
                (ad[i] - fd[i]).abs() <= 1e-6 * (1.0 + fd[i].abs()),
                "{} size {i}: {} vs {}",
                p.name(),
                ad[i],
                fd[i]
            );
        }
        checked += 1;
    }
    assert!(checked >= 15, "{checked}");
    // the plate's top sets the height, the yoke's base its bottom
    let top = set
        .params
        .iter()
        .position(|p| p.name().contains("region.plate.rect.3"))
        .unwrap();
    assert!(
        (d[top].actuator_height_mm - 1.0).abs() < 1e-8,
        "{:?}",
        d[top]
    );
}

#[test]
fn the_file_point_is_valid_and_overlaps_or_a_closed_gap_are_refused_with_a_reason() {
    let g = geometry(&[]);
    let mesh = crate::mesh::build(&g, Order::Linear, g.gap.nominal_m)
        .unwrap()
        .base;
    let set = ParameterSet::enumerate(&g, &mesh).unwrap();
    let cons = super::super::size::constraints(&set);
    assert!(cons.len() > 10, "{}", cons.len());
    let x0: Vec<f64> = set.params.iter().map(|p| p.value).collect();
    for c in &cons {
        assert!(c.slack(&x0) >= -1e-9, "{}: {}", c.what, c.slack(&x0));
    }
    set.check(&x0).unwrap();
    let with = |path: &str, v: f64| {
        let k = set
            .params
            .iter()
            .position(|p| p.paths.iter().any(|q| q == path))
            .unwrap();
        let mut x = x0.clone();
        x[k] = v;
        x
    };
    // the coil into the centre pole (r 3.0 mm): a linear constraint says so
    let e = set.check(&with("region.coil.rect.0", 2.9)).unwrap_err();
    assert!(
        matches!(
            e,
            InvalidPoint::Constraint { .. } | InvalidPoint::Geometry(_)
        ),
        "{e}"
    );
    // the plate down onto the stator at the smallest gap (10 um): 3.0 mm - 20 um + g
    let e = set.check(&with("region.plate.rect.2", 2.98)).unwrap_err();
    eprintln!("closed gap: {e}");
    // a small valid move passes
    set.check(&with("region.coil.rect.1", 5.7)).unwrap();
    // the linear constraints alone catch the coil leaving its window, before any meshing
    let x = with("region.coil.rect.1", 6.2);
    assert!(cons.iter().any(|c| c.slack(&x) < 0.0));
    // garbage is refused, not a panic
    assert!(set.check(&[f64::NAN]).is_err());
}

#[test]
fn coil_fill_factor_is_the_bare_copper_over_the_rectangle_window_with_exact_rates() {
    use super::super::size::{coil_fill_rate, size_derivatives, size_of};
    let g = prototype();
    let s = size_of(&g);
    // coil rect [2.75, 6.15, 0.85, 3.05] mm, 252 turns of 0.07 mm bare wire
    let (r0, r1, z0, z1) = (2.75, 6.15, 0.85, 3.05);
    let (w, h) = (r1 - r0, z1 - z0);
    let f = 252.0 * std::f64::consts::PI * 0.07 * 0.07 / 4.0 / (w * h);
    assert!((s.coil_fill_factor - f).abs() < 1e-12 * f, "{s:?} {f}");
    // F = c / (w h): the closed-form rates of the window's four coordinates, per mm
    let closed = |path: &str| match path {
        "region.coil.rect.0" => f / w,
        "region.coil.rect.1" => -f / w,
        "region.coil.rect.2" => f / h,
        "region.coil.rect.3" => -f / h,
        _ => 0.0,
    };
    let mesh = crate::mesh::build(&g, Order::Linear, g.gap.nominal_m)
        .unwrap()
        .base;
    let set = ParameterSet::enumerate(&g, &mesh).unwrap();
    let d = size_derivatives(&set);
    let (mut window, mut others) = (0, 0);
    for (k, p) in set.params.iter().enumerate() {
        let fill = |x: &Geometry| size_of(x).coil_fill_factor;
        // turns move by whole turns (F is linear in N: the central difference is exact)
        let step = if p.kind == ParamKind::Turns {
            1.0
        } else {
            1e-4 * p.value.abs().max(1.0)
        };
        let (Ok(a), Ok(b)) = (moved(&g, &p.paths, step), moved(&g, &p.paths, -step)) else {
            continue;
        };
        let fd = (fill(&a) - fill(&b)) / (2.0 * step);
        assert!(
            (d[k].coil_fill_factor - fd).abs() <= 1e-6 * (1e-3 + fd.abs()),
            "{}: {} vs {fd}",
            p.name(),
            d[k].coil_fill_factor
        );
        if p.kind == ParamKind::Turns {
            assert!((d[k].coil_fill_factor - f / 252.0).abs() < 1e-12 * f);
        } else if p.kind == ParamKind::Coordinate {
            let want: f64 = p.paths.iter().map(|q| closed(q)).sum();
            assert!(
                (d[k].coil_fill_factor - want).abs() <= 1e-9 * f,
                "{}: {} vs closed form {want}",
                p.name(),
                d[k].coil_fill_factor
            );
            if want != 0.0 {
                window += 1;
            } else {
                others += 1;
            }
        }
    }
    // every window coordinate is a parameter; the rest of the geometry leaves F alone
    assert!(window >= 4 && others >= 5, "{window} {others}");
    // the wire diameter (a mechanics value of the sensitivities): 2 F / d, F quadratic in d
    let path = "region.coil.coil.wire_diameter_mm".to_string();
    let hd = 1e-4;
    let fd = (size_of(&moved(&g, std::slice::from_ref(&path), hd).unwrap()).coil_fill_factor
        - size_of(&moved(&g, std::slice::from_ref(&path), -hd).unwrap()).coil_fill_factor)
        / (2.0 * hd);
    let rate = coil_fill_rate(&g, std::slice::from_ref(&path));
    assert!((rate - 2.0 * f / 0.07).abs() < 1e-9 * rate, "{rate}");
    assert!((rate - fd).abs() < 1e-6 * rate, "{rate} vs {fd}");
    // a geometry without a wire diameter has no fill factor
    assert!(size_of(&geometry(&[])).coil_fill_factor.is_nan());
}

#[test]
fn a_base_top_below_the_shafts_bottom_at_the_largest_gap_is_a_linear_constraint() {
    // prototype.toml: the shaft's bottom is at 0.3 mm + g inside the bore (r < 1), the yoke
    // base's top at 0.7 mm beside it (r >= 1.2): the two never face each other, but both
    // meshers cut the domain at every z-edge and morph the gap between the cuts, so the base
    // top may not come down to the shaft's bottom at the largest gap (200 um: 0.5 mm)
    let g = prototype();
    let mesh = crate::mesh::build(&g, Order::Linear, g.gap.nominal_m)
        .unwrap()
        .base;
    let set = ParameterSet::enumerate(&g, &mesh).unwrap();
    let cons = super::super::size::constraints(&set);
    let x0: Vec<f64> = set.params.iter().map(|p| p.value).collect();
    for c in &cons {
        assert!(c.slack(&x0) >= -1e-9, "{}: {}", c.what, c.slack(&x0));
    }
    let at = |z: f64| {
        let mut x = x0.clone();
        for p in ["region.yoke.polygon.4.1", "region.yoke.polygon.5.1"] {
            let k = set
                .params
                .iter()
                .position(|q| q.paths.iter().any(|s| s == p))
                .unwrap();
            x[k] = z;
        }
        x
    };
    let violated = |x: &[f64]| -> Vec<String> {
        cons.iter()
            .filter(|c| c.slack(x) < 0.0)
            .map(|c| c.what.clone())
            .collect()
    };
    // 0.502 mm: 2 um above the shaft's bottom at 200 um, every constraint holds
    assert!(
        violated(&at(0.502)).is_empty(),
        "{:?}",
        violated(&at(0.502))
    );
    // 0.5005 mm: inside the 1 um clearance; 0.45 mm: crossed; both named as z-order limits
    for z in [0.5005, 0.45] {
        let v = violated(&at(z));
        assert!(
            v.iter()
                .any(|w| w.contains("in z") && w.contains("shaft") && w.contains("yoke")),
            "{z}: {v:?}"
        );
    }
}
