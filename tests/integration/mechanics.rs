//! Integration tests: mechanics, on the bundled prototype geometry with a closed-form
//! reluctance map (a test stand-in for the FEM map, not the design answer).

use stiffact::geometry::Geometry;
use stiffact::mechanics::analytic::ReluctanceModel;
use stiffact::mechanics::{evaluate, map_grid, MechanicsInput};

fn prototype() -> MechanicsInput {
    let geo = Geometry::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/geometries/prototype.toml"
    ))
    .unwrap();
    MechanicsInput::from_geometry(&geo).unwrap()
}

#[test]
fn prototype_evaluation_with_reluctance_map_gives_finite_consistent_outputs() {
    let input = prototype();
    let (g, i) = map_grid(&input, None, 40, 41);
    let map = ReluctanceModel::test_actuator().map(&g, &i);
    let r = evaluate(&input, &map, None).unwrap();
    let s = r.summary();
    eprintln!("{}", serde_json::to_string_pretty(&s).unwrap());
    eprintln!("{:?}", r.chain);
    eprintln!("{:?}", r.eq10);
    eprintln!("{:?}", r.transient.energy_to_contact);
    assert!(s.f1_hz > r.carriage.f0_hz);
    assert!(s.operating_time_s.is_some());
    assert!(s.contact_force_n > 0.0);
}
