//! The one integration-test binary: one module per concern.

#[path = "integration/browser.rs"]
mod browser;
#[path = "integration/bundled.rs"]
mod bundled;
#[path = "integration/calibrate.rs"]
mod calibrate;
#[path = "integration/cli.rs"]
mod cli;
#[path = "integration/design.rs"]
mod design;
#[path = "integration/fem.rs"]
mod fem;
#[path = "integration/geometry_mesh.rs"]
mod geometry_mesh;
#[path = "integration/hostile.rs"]
mod hostile;
#[path = "integration/mechanics.rs"]
mod mechanics;
#[path = "integration/modules.rs"]
mod modules;
#[path = "integration/report.rs"]
mod report;
#[path = "integration/schema.rs"]
mod schema;
#[path = "integration/servo.rs"]
mod servo;
#[path = "integration/study.rs"]
mod study;
#[path = "integration/transient.rs"]
mod transient;
