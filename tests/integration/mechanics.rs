//! Integration tests: mechanics on the bundled geometries. The magnetic response is either the
//! stored FEM map of the prototype (`validation/mechanics/prototype_fem_map.json`, a plain table
//! interpolated by PCHIP) or a closed-form reluctance model (a test stand-in for the FEM model,
//! never presented as the design answer).

use stiffact::fem::response::{MagneticMap, MapInterp};
use stiffact::geometry::Geometry;
use stiffact::mechanics::analytic::ReluctanceModel;
use stiffact::mechanics::{evaluate, MechanicsInput};

fn input(name: &str) -> MechanicsInput {
    let path = format!("{}/geometries/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let geo = Geometry::from_file(&path).unwrap();
    MechanicsInput::from_geometry(&geo).unwrap()
}

fn stored_fem_map() -> MapInterp {
    let p = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/validation/mechanics/prototype_fem_map.json"
    );
    let map: MagneticMap = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    MapInterp::new(&map).unwrap()
}

#[test]
fn every_bundled_geometry_evaluates_with_a_reluctance_map() {
    for name in ["prototype", "reference", "reference-linear"] {
        let inp = input(name);
        let g0 = inp.contact.gap_m;
        let map = ReluctanceModel::test_actuator()
            .response((g0 - inp.contact.clearance_m, 1.2 * g0), 1.0);
        let r = evaluate(&inp, &map, None).unwrap_or_else(|e| panic!("{name}: {e}"));
        let s = r.summary();
        assert!(s.f1_hz > r.carriage.f0_hz, "{name}");
        assert!(s.operating_time_s.is_some(), "{name}");
        assert!(!r.assumptions.is_empty());
    }
}

#[test]
fn prototype_with_fem_map_conserves_energy_and_snaps_through() {
    let r = evaluate(&input("prototype"), &stored_fem_map(), None).unwrap();
    let e = r.transient.energy_to_contact;
    // The FEM force and flux-linkage tables are computed independently (stress tensor vs flux
    // integral) and interpolated separately: their co-energy consistency sets the tolerance.
    // Measured 0.24 % on the stored 10 x 9 map.
    assert!(e.electrical_residual_rel.abs() < 0.01, "{e:?}");
    assert!(e.mechanical_residual_rel.abs() < 1e-5, "{e:?}");
    // Magnetic negative stiffness exceeds the spring's: pull-in below the operating current.
    let pull_in = r.statics.pull_in_current_a.unwrap();
    assert!(pull_in < r.drive.steady_current_a);
    assert!(r.sine.amplitude_at_2f_m > 10.0 * r.sine.amplitude_at_f_m);
}

#[test]
fn contact_current_override_changes_contact_force_monotonically() {
    let inp = input("prototype");
    let map = stored_fem_map();
    let lo = evaluate(&inp, &map, Some(0.1)).unwrap().contact_force_n;
    let hi = evaluate(&inp, &map, Some(0.15)).unwrap().contact_force_n;
    assert!(hi > lo && lo > 0.0);
}

#[test]
fn cli_mechanics_prints_the_documented_keys_as_json() {
    let v = super::util::json_stdout(&[
        "mechanics",
        "geometries/prototype.toml",
        "--map",
        "validation/mechanics/prototype_fem_map.json",
        "--current-a",
        "0.15",
        "--json",
    ]);
    for key in [
        "spring_axial_n_per_m",
        "spring_lateral_n_per_m",
        "spring_rocking_nm_per_rad",
        "tip_lateral_n_per_m",
        "contact_force_n",
        "contact_tangential_n_per_m",
        "rotational_stiffness_nm_per_rad",
        "f1_hz",
        "stick_margin",
        "operating_time_s",
        "release_time_s",
        "pull_in_current_a",
        "moving_mass_kg",
    ] {
        assert!(
            v[key].as_f64().is_some_and(f64::is_finite),
            "{key}: {}",
            v[key]
        );
    }
}

#[test]
fn cli_mechanics_rejects_a_clearance_larger_than_the_gap() {
    let text = std::fs::read_to_string(super::util::root().join("geometries/prototype.toml"))
        .unwrap()
        .replace("clearance_um = 50.0", "clearance_um = 80.0");
    let dir = super::util::scratch("mechanics-clearance");
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let out = super::util::stiffact(&[
        "mechanics",
        path.to_str().unwrap(),
        "--map",
        "validation/mechanics/prototype_fem_map.json",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("clearance_um"),
        "{err}"
    );
}
