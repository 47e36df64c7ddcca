//! The points of a study: what each point of a grid or Monte Carlo study keeps ([`StudyPoint`],
//! its [`StudyRow`] or [`PointFailure`]), shared by the study that evaluates them
//! ([`super::study`]) and the merge that reads the shards' points back ([`super::shard`]).

use serde::Serialize;

/// One point of a study.
#[derive(Debug, Clone, Serialize)]
#[serde(bound(serialize = "S: Serialize"))]
pub struct StudyPoint<S> {
    /// The point's index in the whole study (grid order, or the Monte Carlo sample number),
    /// from 0; a shard (`--shard`) holds every N-th.
    pub index: usize,
    /// Values of the varied parameters, in the order of the `--vary` flags (file units).
    pub values: Vec<f64>,
    /// The evaluation's summary, or why it failed. In JSON: `"status": "evaluated"` with
    /// `"row"`, or `"status": "failed"` with `"stage"` and `"error"` (no Rust `Ok`/`Err` names).
    #[serde(flatten, serialize_with = "outcome_json")]
    pub outcome: Result<S, PointFailure>,
}

/// Why a study point could not be evaluated: the stage that refused or failed, and its message.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointFailure {
    /// "geometry", "mesh", "magnetic solver", "mechanics", "servo", "design", ...
    pub stage: String,
    /// The stage's error message.
    pub message: String,
}

impl PointFailure {
    /// The failure of `e`, named by the stage its variant belongs to.
    pub fn of(e: &crate::Error) -> PointFailure {
        use crate::Error as E;
        let (stage, message) = match e {
            E::Geometry(x) => ("geometry", x.to_string()),
            E::Material(x) => ("materials", x.to_string()),
            E::Mesh(x) => ("mesh", x.to_string()),
            E::Fem(x) => ("magnetic solver", x.to_string()),
            E::Mechanics(x) => ("mechanics", x.to_string()),
            E::Servo(x) => ("servo", x.to_string()),
            E::Design(x) => ("design", x.to_string()),
            E::Report(x) => ("report", x.to_string()),
            other => ("other", other.to_string()),
        };
        PointFailure {
            stage: stage.to_string(),
            message,
        }
    }
}

impl std::fmt::Display for PointFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.stage, self.message)
    }
}

/// Serialises an outcome as `{"status": "evaluated", "row": ...}` or
/// `{"status": "failed", "error": "..."}` (flattened into the point).
pub fn outcome_json<S: Serialize, Ser: serde::Serializer>(
    outcome: &Result<S, PointFailure>,
    ser: Ser,
) -> Result<Ser::Ok, Ser::Error> {
    use serde::ser::SerializeMap;
    let mut m = ser.serialize_map(None)?;
    match outcome {
        Ok(row) => {
            m.serialize_entry("status", "evaluated")?;
            m.serialize_entry("row", row)?;
        }
        Err(e) => {
            m.serialize_entry("status", "failed")?;
            m.serialize_entry("stage", &e.stage)?;
            m.serialize_entry("error", &e.message)?;
        }
    }
    m.end()
}

/// The numbers a study keeps of each evaluated design.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct StudyRow {
    /// New first resonance of the carriage, Hz.
    pub f1_hz: f64,
    /// Normal contact force at the contact current, N.
    pub contact_force_n: f64,
    /// Operating time (voltage step to contact), s (null: no contact reached).
    pub operating_time_s: Option<f64>,
    /// Secondary-actuator stroke (3 sigma) reduction of the SAS against the dual-stage loop, %.
    pub stroke_reduction_pct: f64,
    /// NRPE (3 sigma) reduction of the SAS against the dual-stage loop, %.
    pub nrpe_reduction_pct: f64,
    /// 120 Hz RRO current of the SAS relative to a typical VCM servo.
    pub current_120hz_ratio: f64,
    /// Stick margin of the contact (> 1: it holds).
    pub stick_margin: f64,
    /// True when the design meets every requirement.
    pub all_requirements_pass: bool,
    /// Names of the requirements this design breaks.
    pub failed_requirements: Vec<String>,
}

impl StudyRow {
    /// The row of evaluation `e`: its headline numbers and the names of the requirements it breaks.
    pub fn of(e: &super::evaluate::Evaluation) -> StudyRow {
        let s = &e.summary;
        let failed: Vec<String> = e
            .requirements
            .iter()
            .filter(|r| !r.pass)
            .map(|r| r.name.clone())
            .collect();
        StudyRow {
            f1_hz: s.f1_hz,
            contact_force_n: s.contact_force_n,
            operating_time_s: s.operating_time_s,
            stroke_reduction_pct: s.stroke_reduction_pct,
            nrpe_reduction_pct: s.nrpe_reduction_pct,
            current_120hz_ratio: s.current_120hz_ratio,
            stick_margin: s.stick_margin,
            all_requirements_pass: failed.is_empty(),
            failed_requirements: failed,
        }
    }
}
