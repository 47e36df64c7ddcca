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
