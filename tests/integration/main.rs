//! The one integration-test binary (`cargo test --test integration`): one module per concern,
//! and `util`, the toolkit they share (the binary runner, scratch directories).

mod browser;
mod bundled;
mod calibrate;
mod cli;
mod contradictions;
mod design;
mod fem;
mod fuzz;
mod geometry_mesh;
mod golden;
mod hostile;
mod hostile_cases;
mod mechanics;
mod model;
mod modules;
mod report;
mod schema;
mod sensitivity;
mod servo;
mod study;
mod tolerance;
mod transient;
mod util;
mod words;
