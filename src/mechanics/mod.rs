//! Mechanics: the flat spring, the moving part's dynamics and the friction contact with the
//! carriage, giving the imparted rotational stiffness and the new first resonance f1.
//!
//! CONTRACT: mechanics reads the magnetic response through [`crate::fem::response::Response`]
//! (force and flux linkage with their derivatives and bounds at any gap and current of its
//! domain): the design's one magnetic model (`design::model::build`), a `--map` table, or a
//! closed-form model in tests.
//!
//! Use: `let input = MechanicsInput::from_geometry(&geo)?;` (or `from_table` without a
//! geometry), then `evaluate(&input, &model, current_a)? -> MechanicsReport`
//! (`report.summary()` holds the CLI keys). Modules:
//! - [`frame`]: 3-D Timoshenko frame FE, rigid hub, condensation to the hub's 6x6 stiffness;
//! - [`spring`]: cross-shaped and polyline springs, stiffness, stroke stress and safety factors;
//! - [`moving`]: mass properties of the moving regions (solids of revolution);
//! - [`ode`]: Dormand-Prince 5(4) with dense output and event location;
//! - [`dynamics`]: voltage-driven coil + plate + end stop, pull-in statics, sinusoidal response;
//! - [`contact`]: Hertz / flat punch, Mindlin, lateral chain, carriage mode f1;
//! - [`input`]: the file's mechanics sections (mm at the boundary, defaults and assumptions);
//! - [`evaluate`](mod@evaluate): the whole evaluation and its report;
//! - [`bounds`]: the error bounds the headlines inherit from the magnetic model;
//! - [`analytic`]: a closed-form reluctance model for tests only (never the design answer);
//! - [`validation`]: the validation cases.

pub mod analytic;
pub mod bounds;
pub mod contact;
pub mod dynamics;
pub mod evaluate;
pub mod frame;
pub mod input;
pub mod moving;
pub mod ode;
pub mod parts;
pub mod spring;
pub mod validation;

pub use validation::validation_cases;

use thiserror::Error;

pub use evaluate::{evaluate, MechanicsReport, MechanicsSummary};
pub use input::{DriveInput, MechanicsInput};

/// Typed errors of the mechanics stage.
#[derive(Debug, Error)]
pub enum MechanicsError {
    /// The contact current of the evaluation (the override or `drive.contact_current_a`) is
    /// not positive and finite, A.
    #[error("contact current must be positive and finite, got {current_a} A")]
    ContactCurrent {
        /// The current given, A.
        current_a: f64,
    },
    /// A plate or drive value of the dynamics that must be positive and finite.
    #[error("dynamics: {name} must be positive and finite, got {value}")]
    NotPositive {
        /// Name of the value (with its unit).
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A negative or non-finite damping coefficient, N s/m.
    #[error("dynamics: damping must be >= 0, got {damping_n_s_per_m} N s/m")]
    NegativeDamping {
        /// The damping coefficient given, N s/m.
        damping_n_s_per_m: f64,
    },
    /// The travel to the stop is not smaller than the rest gap, m.
    #[error("dynamics: clearance {clearance_m} m must be smaller than the gap {gap_m} m")]
    ClearanceNotBelowGap {
        /// Travel of the plate to the carriage (the stop), m.
        clearance_m: f64,
        /// Rest gap between plate and stator, m.
        gap_m: f64,
    },
    /// Sine-response settings out of range.
    #[error(
        "sine response: frequency > 0, finite amplitude and >= 2 periods needed, got \
         {frequency_hz} Hz, {amplitude_a} A, {periods} periods"
    )]
    SineSettings {
        /// Drive frequency, Hz.
        frequency_hz: f64,
        /// Current amplitude, A.
        amplitude_a: f64,
        /// Number of periods to simulate.
        periods: usize,
    },
    /// No arm width in the searched bracket [lo, hi] (m) gives the target stiffness.
    #[error("no arm width in [{lo_m:e}, {hi_m:e}] m gives k_z = {target_n_per_m} N/m")]
    NoArmWidth {
        /// Smallest width searched, m.
        lo_m: f64,
        /// Largest width searched, m.
        hi_m: f64,
        /// The stiffness asked for, N/m.
        target_n_per_m: f64,
    },
    /// A stiffness matrix that cannot be inverted, and what that means physically.
    #[error("{matrix} is singular ({meaning})")]
    Singular {
        /// Which matrix.
        matrix: &'static str,
        /// What its singularity means for the structure (e.g. a mechanism).
        meaning: &'static str,
    },
    /// A frame element between nodes `a` and `b` of zero (or NaN) length.
    #[error("frame element {a}-{b} has zero or undefined length")]
    ZeroLengthElement {
        /// Index of the first node.
        a: usize,
        /// Index of the second node.
        b: usize,
    },
    /// A frame element whose local z reference is parallel to its axis.
    #[error("frame element {a}-{b}: local z reference is parallel to the beam")]
    ZReferenceParallel {
        /// Index of the first node.
        a: usize,
        /// Index of the second node.
        b: usize,
    },
    /// The frame's node and support lists differ in length.
    #[error("frame: nodes and supports differ in length ({nodes} nodes, {supports} supports)")]
    SupportsMismatch {
        /// Number of nodes.
        nodes: usize,
        /// Number of supports.
        supports: usize,
    },
    /// A bad input value: the file, the section, the field and what is wrong.
    #[error("{file}: [{section}] {field}: {problem}")]
    Input {
        /// The input file (`<input>` until the parser fills it in).
        file: String,
        /// The section, e.g. `spring`.
        section: String,
        /// The key within the section.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// The file does not fit the schema (TOML syntax, unknown section or key, wrong type):
    /// names the file, the line and the key. The crate-level error reports it as the geometry
    /// file's ([`crate::Error::Geometry`]), as every reader of the file does.
    #[error("{0}")]
    Document(#[from] crate::schema::SchemaError),
    /// The magnetic model (or a `--map` table) is malformed or does not cover a requested
    /// point.
    #[error("magnetic model: {0}")]
    Map(String),
    /// The time integrator failed (step size underflow, too many steps).
    #[error("integrator: {0}")]
    Integrator(String),
    /// A failure inside one computation of the stage, named with the quantity it computes
    /// and the inputs it depends on (see [`MechanicsError::during`]).
    #[error("{what}: {source}")]
    During {
        /// The quantity being computed and the inputs it depends on.
        what: String,
        /// The error inside that computation.
        #[source]
        source: Box<MechanicsError>,
    },
}

impl MechanicsError {
    /// An input error whose file is filled in later by the parser ([`MechanicsError::in_file`]).
    pub fn field(section: &str, field: &str, problem: String) -> Self {
        MechanicsError::Input {
            file: "<input>".into(),
            section: section.into(),
            field: field.into(),
            problem,
        }
    }

    /// Names the computation (`what`: the quantity and the inputs it depends on) a failure
    /// happened in; an input error is returned unchanged (it already names its field).
    pub fn during(self, what: impl Into<String>) -> Self {
        match self {
            e @ MechanicsError::Input { .. } => e,
            e => MechanicsError::During {
                what: what.into(),
                source: Box::new(e),
            },
        }
    }

    /// True when the failure is the magnetic model's (it does not cover a point asked for).
    pub fn is_map(&self) -> bool {
        match self {
            MechanicsError::Map(_) => true,
            MechanicsError::During { source, .. } => source.is_map(),
            _ => false,
        }
    }

    /// Names the file in an input error.
    pub fn in_file(self, name: &str) -> Self {
        match self {
            MechanicsError::Input {
                section,
                field,
                problem,
                ..
            } => MechanicsError::Input {
                file: name.into(),
                section,
                field,
                problem,
            },
            other => other,
        }
    }
}

impl From<crate::fem::response::ResponseError> for MechanicsError {
    fn from(e: crate::fem::response::ResponseError) -> Self {
        MechanicsError::Map(e.to_string())
    }
}

#[cfg(test)]
mod error_tests {
    use super::MechanicsError;

    #[test]
    fn a_failure_is_named_with_its_computation_and_an_input_error_stays_an_input_error() {
        let e = MechanicsError::Integrator("step budget 200000 exhausted at t = 4.0000e0 s".into())
            .during("voltage-step transient (drive.hold_ms = 1e9 ms)");
        let msg = e.to_string();
        assert!(
            msg.starts_with("voltage-step transient (drive.hold_ms = 1e9 ms): integrator: step"),
            "{msg}"
        );
        assert!(!e.is_map());
        let m = MechanicsError::Map("current 1 A beyond the table's 0.5 A".into()).during("x");
        assert!(m.is_map());
        let i = MechanicsError::field("drive", "hold_ms", "bad".into()).during("x");
        assert!(matches!(i, MechanicsError::Input { .. }), "{i}");
    }
}
