//! One design evaluation: geometry -> mesh -> magnetic sweep -> mechanics -> servo, with the
//! requirement verdicts, stage timings and provenance, as one serde-serializable
//! [`Evaluation`]. The stages and what flows between them:
//!
//! 1. mesh and magnetic model: the design's one magnetic model ([`super::model`]: the
//!    [`fem::Problem`](crate::fem::Problem) adapted over the model's domain, then the gap x
//!    current response sampled on it to its tolerance), its mesh quality reported at the rest
//!    gap, morphed, i.e. of the mesh the forces are computed on; the node solves give the
//!    force and flux-linkage maps, K(z) and inductances; one more solve on the same mesh at the
//!    rest gap and contact current for the field picture;
//! 3. mechanics: spring, moving part, transient, contact and the new first resonance f1
//!    (`mechanics::evaluate` on the model);
//! 4. servo: the paper's dual-stage loop (Table 1 carriage, f1 = 90 Hz) against the SAS with the
//!    carriage mode computed in 3 (`servo::evaluate`), and the carriage-vibration model with
//!    the engaged mode at the computed f1.

use super::config::DesignConfig;
use super::input::DesignInput;
use super::model::ModelCache;
use super::provenance::Provenance;
use super::requirements::{Requirement, RequirementLimits};
use super::StageTiming;
use crate::fem::response::MagneticResponse;
use crate::fem::{FemSettings, FieldData, SolveReport, SweepResult};
use crate::mechanics::MechanicsReport;
use crate::mesh::MeshQuality;
use crate::servo::{ServoConfig, ServoEvaluation};
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

/// What a study needs from each point, and the headline numbers of a report. Every headline
/// `X_unit` that the magnetic model's error reaches carries its bound as the sibling
/// `X_bound_unit`: absolute, in the same unit, >= 0 (null: no bound available, e.g. the file
/// opted out of error control or the quantity itself is null). Method: `mechanics::bounds`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// New first resonance of the carriage with the actuator engaged, Hz.
    pub f1_hz: f64,
    /// Bound on `f1_hz`, Hz.
    pub f1_bound_hz: Option<f64>,
    /// Damping ratio of that new first mode (pivot damping plus the contact's loss factor).
    pub zeta1: f64,
    /// Normal contact force at the contact current, N.
    pub contact_force_n: f64,
    /// Bound on `contact_force_n`, N.
    pub contact_force_bound_n: Option<f64>,
    /// Magnetic force on the plate at the rest gap and the contact current, N.
    pub magnetic_force_rest_n: f64,
    /// Bound on `magnetic_force_rest_n`, N.
    pub magnetic_force_rest_bound_n: Option<f64>,
    /// Magnetic force on the plate at the contact gap and the contact current, N.
    pub magnetic_force_contact_n: f64,
    /// Bound on `magnetic_force_contact_n`, N.
    pub magnetic_force_contact_bound_n: Option<f64>,
    /// Voltage step to contact, s (null: no contact reached).
    pub operating_time_s: Option<f64>,
    /// Bound on `operating_time_s`, s.
    pub operating_time_bound_s: Option<f64>,
    /// Switch-off to loss of contact, s (null: the plate did not release within the simulated
    /// time).
    pub release_time_s: Option<f64>,
    /// Bound on `release_time_s`, s.
    pub release_time_bound_s: Option<f64>,
    /// Smallest current at which the plate snaps through to the carriage, A (null: not within the
    /// magnetic map).
    pub pull_in_current_a: Option<f64>,
    /// Bound on `pull_in_current_a`, A.
    pub pull_in_current_bound_a: Option<f64>,
    /// Stick margin: the largest carriage amplitude the friction contact holds over the expected
    /// vibration amplitude (> 1: the contact holds).
    pub stick_margin: f64,
    /// Bound on `stick_margin`.
    pub stick_margin_bound: Option<f64>,
    /// Secondary-actuator stroke (3 sigma) reduction of the SAS against the dual-stage loop, %.
    pub stroke_reduction_pct: f64,
    /// Bound on the servo numbers (stroke and NRPE reductions in %, the 120 Hz ratio, the SAS
    /// margins): 0 when f1's bound is 0 (the servo reads only f1 and its damping, which the
    /// magnetic model then does not move), null otherwise (not propagated).
    pub servo_bound: Option<f64>,
    /// NRPE (3 sigma) reduction of the SAS against the dual-stage loop, %.
    pub nrpe_reduction_pct: f64,
    /// 120 Hz RRO current of the SAS relative to a typical VCM servo.
    pub current_120hz_ratio: f64,
    /// Gain margin of the dual-stage loop at the paper's f1 = 90 Hz, dB (null: no phase crossover).
    pub dsa_gain_margin_db: Option<f64>,
    /// Phase margin of the dual-stage loop at the paper's f1 = 90 Hz, deg (null: no gain
    /// crossover).
    pub dsa_phase_margin_deg: Option<f64>,
    /// Gain margin of the SAS loop with the computed f1, dB (null: no phase crossover).
    pub sas_gain_margin_db: Option<f64>,
    /// Phase margin of the SAS loop with the computed f1, deg (null: no gain crossover).
    pub sas_phase_margin_deg: Option<f64>,
    /// True when every closed-loop pole of the SAS loop has a negative real part.
    pub sas_closed_loop_stable: bool,
    /// Copper fill factor of the fullest coil winding: bare wire over window area
    /// ([`super::size`]; null: no coil gives a wire diameter).
    pub coil_fill_factor: Option<f64>,
}

/// Everything one design evaluation computes.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    /// The headline numbers (flattened into the top level of report.json).
    #[serde(flatten)]
    pub summary: Summary,
    /// The requirement verdicts, each with its limit and where the limit comes from.
    pub requirements: Vec<Requirement>,
    /// Version, input file hash, date and thread count of the run.
    pub provenance: Provenance,
    /// Wall time of each stage, in the order run.
    pub timings: Vec<StageTiming>,
    /// The validated `[design]` section.
    pub config: DesignConfig,
    /// The FEM settings the magnetic stage ran with (element order, mesh scale, solver).
    pub fem_settings: FemSettings,
    /// Quality of the mesh the forces are computed on, at the rest gap.
    pub mesh_quality: MeshQuality,
    /// The mesher that built the mesh ("structured" or "delaunay").
    pub mesh_method: crate::geometry::MeshMethod,
    /// The magnetic model's node solves as a gap x current sweep: force and flux-linkage maps,
    /// K(z), inductances.
    pub magnetics: SweepResult,
    /// The magnetic model every stage read: domain, node table with slopes and bounds, cell
    /// interpolation estimates, sampling statistics.
    #[serde(serialize_with = "serialize_model")]
    pub magnetic_model: Arc<MagneticResponse>,
    /// The solve at the rest gap and the contact current (field picture).
    pub operating_point: Option<SolveReport>,
    /// Field samples of `operating_point` for the picture (not in report.json: large).
    #[serde(skip)]
    pub field: Option<FieldData>,
    /// The solve at the contact gap (rest gap - clearance, where the headline force is) and
    /// the contact current.
    pub operating_point_contact: Option<SolveReport>,
    /// Field samples of `operating_point_contact` (not in report.json: large; its line
    /// probes are in `field_lines`).
    #[serde(skip)]
    pub field_contact: Option<FieldData>,
    /// B along the mid-gap line at the rest and the contact gap.
    pub field_lines: Vec<crate::fem::probe::LineProbe>,
    /// The mesh at the rest gap for the picture (not in report.json: large).
    #[serde(skip)]
    pub mesh: Option<crate::mesh::Mesh>,
    /// The mechanics stage's report (spring, moving part, statics, transient, contact, f1).
    pub mechanics: MechanicsReport,
    /// The eddy-current transient of the `[drive]` voltage step, with and without eddy
    /// currents (None in studies; [`super::transient`]).
    pub transient: Option<super::transient::DesignTransient>,
    /// Why the transient could not be computed (the design goes on with the static-map
    /// operating time; the report says so).
    pub transient_error: Option<String>,
    /// The servo stage's evaluation (dual-stage loop, SAS, vibration and noise).
    pub servo: ServoEvaluation,
    /// The largest sensitivities of each headline (filled for a report by
    /// [`super::sensitivities::evaluate_for_report`], empty otherwise; its `error` says why
    /// when they could not be computed: the design goes on without them).
    pub what_moves: super::what_moves::WhatMoves,
    /// The geometry file's values as read (every section, the file's own keys and units), so
    /// `stiffact compare` can say which inputs differ between two reports.
    pub inputs: toml::Table,
    /// `[calibration] fitted_targets` of the file ([`super::input::DesignInput::fitted_targets`];
    /// in report.json under `inputs.calibration`).
    #[serde(skip)]
    pub fitted_targets: Vec<String>,
}

/// How much of the loop to run.
#[derive(Debug, Clone, Copy)]
pub struct EvalOptions {
    /// Full servo study (Figs. 7, 8 sweep over f1 and the damping table); off in studies.
    pub full_servo: bool,
    /// The extra solve for the field picture; off in studies.
    pub field: bool,
    /// The eddy-current transient (operating time with eddy currents); off in studies.
    pub transient: bool,
}

fn serialize_model<S: serde::Serializer>(
    m: &Arc<MagneticResponse>,
    s: S,
) -> Result<S::Ok, S::Error> {
    m.as_ref().serialize(s)
}

impl EvalOptions {
    /// Everything, for `stiffact design`: full servo study, field pictures, eddy-current transient.
    pub const REPORT: EvalOptions = EvalOptions {
        full_servo: true,
        field: true,
        transient: true,
    };
    /// What a study point needs: the headline numbers only.
    pub const STUDY: EvalOptions = EvalOptions {
        full_servo: false,
        field: false,
        transient: false,
    };
}

fn stage_err(stage: &str, e: impl std::fmt::Display) -> crate::Error {
    crate::Error::Design(super::DesignError::Stage {
        stage: stage.to_string(),
        problem: e.to_string(),
    })
}

/// Stage wall times, lap by lap.
struct Clock {
    timings: Vec<StageTiming>,
    since: Instant,
}

impl Clock {
    fn new() -> Clock {
        Clock {
            timings: Vec::new(),
            since: Instant::now(),
        }
    }

    /// Records stages that ran side by side, each with its own duration (s), and starts the
    /// next lap now.
    fn side_by_side(&mut self, stages: &[(&str, f64)]) {
        for &(stage, seconds) in stages {
            self.timings.push(StageTiming {
                stage: stage.to_string(),
                seconds,
            });
        }
        self.since = Instant::now();
    }

    /// Records the time since the last lap as `stage`.
    fn lap(&mut self, stage: &str) {
        self.timings.push(StageTiming {
            stage: stage.to_string(),
            seconds: self.since.elapsed().as_secs_f64(),
        });
        self.since = Instant::now();
    }
}

/// The design's magnetic model ([`super::model::build`], from `cache` when it holds one for
/// the same magnetic inputs) and the quality of its mesh at the rest gap; the mesh adaptation
/// and the sampling are timed as the stages "mesh" and "magnetic model".
fn magnetic_stage(
    input: &DesignInput,
    cache: Option<&ModelCache>,
    clock: &mut Clock,
    progress: &dyn Fn(&str),
) -> Result<MagneticStage, crate::Error> {
    progress("mesh and magnetic model");
    let t0 = Instant::now();
    let (model, reused) = super::model::build(input, cache, &|| {})?;
    let total = t0.elapsed().as_secs_f64();
    let problem = model
        .problem()
        .ok_or_else(|| stage_err("mesh", "the magnetic model has no mesh"))?;
    let mesh_quality = problem.quality_at(input.mechanics.contact.gap_m)?;
    let mesh_method = problem.morph.method;
    if reused {
        clock.side_by_side(&[("mesh (reused)", 0.0), ("magnetic model (reused)", 0.0)]);
    } else {
        let sampling = model.stats.elapsed_s.min(total);
        clock.side_by_side(&[("mesh", total - sampling), ("magnetic model", sampling)]);
    }
    Ok((model, mesh_quality, mesh_method))
}

/// The model, the quality of its mesh at the rest gap and the mesher that built it.
type MagneticStage = (
    Arc<MagneticResponse>,
    MeshQuality,
    crate::geometry::MeshMethod,
);

/// The solves for the field pictures: at the rest gap and (when it is in the mesh's range) at
/// the contact gap, both at the contact current, with the mid-gap line and the file's
/// `[[report.lines]]` probed on each.
#[derive(Default)]
struct FieldPictures {
    operating_point: Option<SolveReport>,
    field: Option<FieldData>,
    mesh: Option<crate::mesh::Mesh>,
    operating_point_contact: Option<SolveReport>,
    field_contact: Option<FieldData>,
}

fn field_pictures(
    input: &DesignInput,
    model: &MagneticResponse,
) -> Result<FieldPictures, crate::Error> {
    let (geom, mech_input) = (&input.geometry, &input.mechanics);
    let problem = model
        .problem()
        .ok_or_else(|| stage_err("field pictures", "the magnetic model has no mesh"))?;
    let rest_gap = mech_input.contact.gap_m;
    let contact_gap = rest_gap - mech_input.contact.clearance_m;
    let solve_at = |gap: f64| -> Result<(SolveReport, FieldData, crate::mesh::Mesh), crate::Error> {
        let i_c = mech_input.drive.contact_current_a;
        // the model's own node solve (the same numbers as every stage read), else a solve
        let solved = match model.node_solve(gap, i_c) {
            Some(s) => s?,
            None => problem.solve(gap, i_c)?,
        };
        let mut field = crate::fem::field_data(&solved);
        let probe = |name: &str, from, to, n| {
            crate::fem::probe::probe_line(&solved.mesh, &solved.solution.a_phi, name, from, to, n)
        };
        if let Some((from, to)) = crate::fem::probe::mid_gap_line(geom, gap) {
            field.lines.push(probe("mid-gap", from, to, 241));
        }
        for l in &input.report_lines {
            field.lines.push(probe(&l.name, l.from_m, l.to_m, l.points));
        }
        Ok((solved.solution.report, field, solved.mesh))
    };
    let (op, field, mesh) = solve_at(rest_gap)?;
    let contact = if contact_gap > 0.0 && geom.check_gap(contact_gap).is_ok() {
        Some(solve_at(contact_gap)?)
    } else {
        None
    };
    let (opc, fc) = contact.map_or((None, None), |(a, b, _)| (Some(a), Some(b)));
    Ok(FieldPictures {
        operating_point: Some(op),
        field: Some(field),
        mesh: Some(mesh),
        operating_point_contact: opc,
        field_contact: fc,
    })
}

/// Refuses a summary whose headline numbers are not finite (never a NaN in a report).
fn check_headlines(summary: &Summary) -> Result<(), crate::Error> {
    if let Some((name, bad)) = [
        ("new first resonance f1 (Hz)", summary.f1_hz),
        ("contact force (N)", summary.contact_force_n),
        ("stroke reduction (%)", summary.stroke_reduction_pct),
        ("NRPE reduction (%)", summary.nrpe_reduction_pct),
    ]
    .iter()
    .find(|(_, v)| !v.is_finite())
    {
        return Err(stage_err(
            "summary",
            format!("the headline number {name} is not finite ({bad})"),
        ));
    }
    Ok(())
}

/// The design transient (or why it failed) and the servo evaluation.
type TransientAndServo = (
    Option<super::transient::DesignTransient>,
    Option<String>,
    ServoEvaluation,
);

/// The eddy-current transient (when `opts.transient`) and the servo stage: both read only the
/// mechanics, so they run side by side, each stage timed on its own (their times overlap in
/// the wall time). A transient failure is kept as its message (the design goes on with the
/// static-map operating time); a servo failure is the design's.
fn transient_and_servo(
    input: &DesignInput,
    mechanics: &MechanicsReport,
    limits: &RequirementLimits,
    opts: EvalOptions,
    clock: &mut Clock,
    progress: &dyn Fn(&str),
) -> Result<TransientAndServo, crate::Error> {
    let (geom, mech_input, config) = (&input.geometry, &input.mechanics, &input.design);
    progress(if opts.transient {
        "transient and servo"
    } else {
        "servo"
    });
    let servo_cfg = servo_config(mechanics, opts.full_servo);
    let ((t, transient_s), (servo, servo_s)) = rayon::join(
        || {
            let t0 = Instant::now();
            let t = opts.transient.then(|| {
                super::transient::evaluate(
                    geom,
                    mech_input,
                    config,
                    mechanics.transient.operating_time_s,
                    limits.operating_time_max_s,
                )
            });
            (t, t0.elapsed().as_secs_f64())
        },
        || {
            let t0 = Instant::now();
            let s = crate::servo::evaluate(&servo_cfg);
            (s, t0.elapsed().as_secs_f64())
        },
    );
    let (transient, transient_error) = match t {
        Some(Ok(t)) => (Some(t), None),
        Some(Err(e)) => (None, Some(e.to_string())),
        None => (None, None),
    };
    let servo = servo?;
    if opts.transient {
        clock.side_by_side(&[("transient", transient_s), ("servo", servo_s)]);
    } else {
        clock.side_by_side(&[("servo", servo_s)]);
    }
    Ok((transient, transient_error, servo))
}

/// Runs the loop on a validated design input. `input_bytes` are the file's bytes (for the
/// hash); `cache` holds the magnetic models of earlier designs (a study's points with equal
/// magnetic inputs share one); `progress` is told the name of each stage as it starts.
pub fn evaluate(
    input: &DesignInput,
    input_bytes: &[u8],
    opts: EvalOptions,
    cache: Option<&ModelCache>,
    progress: &dyn Fn(&str),
) -> Result<Evaluation, crate::Error> {
    let mut clock = Clock::new();
    progress("inputs");
    let geom = &input.geometry;
    let config = input.design.clone();
    let mech_input = &input.mechanics;
    let (limits, limits_set) = (
        input.requirements.limits.clone(),
        input.requirements.set.clone(),
    );
    let fem_settings = super::model::fem_settings(input);
    clock.lap("inputs");

    let (model, mesh_quality, mesh_method) = magnetic_stage(input, cache, &mut clock, progress)?;
    let magnetics = model.sweep.clone();

    let pictures = if opts.field {
        progress("field pictures");
        let p = field_pictures(input, &model)?;
        clock.lap("field pictures");
        p
    } else {
        FieldPictures::default()
    };
    let field_lines = pictures
        .field
        .iter()
        .chain(&pictures.field_contact)
        .flat_map(|f| f.lines.iter().cloned())
        .collect();

    progress("mechanics");
    let mechanics = crate::mechanics::evaluate(mech_input, model.as_ref(), None)?;
    clock.lap("mechanics");

    let (transient, transient_error, servo) =
        transient_and_servo(input, &mechanics, &limits, opts, &mut clock, progress)?;

    let summary = summarize(&mechanics, &servo, geom);
    let requirements = super::requirements::verdicts(
        &requirement_values(&summary, &mechanics, transient.as_ref(), geom),
        &limits,
        &limits_set,
    );
    check_headlines(&summary)?;
    Ok(Evaluation {
        summary,
        requirements,
        provenance: Provenance::new(&geom.source, input_bytes),
        timings: clock.timings,
        config,
        fem_settings,
        mesh_quality,
        mesh_method,
        magnetics,
        magnetic_model: model,
        operating_point: pictures.operating_point,
        field: pictures.field,
        operating_point_contact: pictures.operating_point_contact,
        field_contact: pictures.field_contact,
        field_lines,
        mesh: pictures.mesh,
        mechanics,
        transient,
        transient_error,
        servo,
        what_moves: Default::default(),
        inputs: geom.raw.clone(),
        fitted_targets: input.fitted_targets.clone(),
    })
}

/// The servo study for this design: the paper's conventional loop, and the SAS with the
/// carriage mode the mechanics computed (also used as the engaged mode of the vibration model).
pub fn servo_config(mech: &MechanicsReport, full: bool) -> ServoConfig {
    servo_config_for(
        crate::servo::evaluate::FirstMode {
            f1_hz: mech.carriage.f1_hz,
            zeta: mech.carriage.zeta1,
        },
        full,
    )
}

/// [`servo_config`] for the engaged carriage mode `engaged` (the servo numbers depend on the
/// design through it alone).
pub fn servo_config_for(engaged: crate::servo::evaluate::FirstMode, full: bool) -> ServoConfig {
    let mut cfg = ServoConfig {
        sas_mode: engaged,
        ..ServoConfig::default()
    };
    if let crate::servo::spectrum::VibrationSpectra::Model { engaged: e, .. } = &mut cfg.vibration {
        e.f_hz = engaged.f1_hz;
        e.zeta = engaged.zeta;
    }
    let f1 = engaged.f1_hz;
    if !full {
        cfg.f1_sweep_hz = vec![cfg.f1_reference_hz];
        cfg.damping_study = Vec::new();
    } else if !cfg.f1_sweep_hz.iter().any(|f| (f - f1).abs() < 1e-9) {
        cfg.f1_sweep_hz.push(f1);
        cfg.f1_sweep_hz.sort_by(|a, b| a.total_cmp(b));
    }
    cfg.bode_f1_hz = vec![cfg.f1_reference_hz, f1];
    cfg
}

fn summarize(
    m: &MechanicsReport,
    s: &ServoEvaluation,
    geom: &crate::geometry::Geometry,
) -> Summary {
    let b = &m.bounds;
    Summary {
        f1_hz: m.carriage.f1_hz,
        f1_bound_hz: b.f1_bound_hz,
        zeta1: m.carriage.zeta1,
        contact_force_n: m.contact_force_n,
        contact_force_bound_n: b.contact_force_bound_n,
        magnetic_force_rest_n: m.eq10.magnetic_at_rest_n,
        magnetic_force_rest_bound_n: b
            .contact_force_bound_n
            .map(|_| m.eq10.magnetic_at_rest_bound_n),
        magnetic_force_contact_n: m.eq10.magnetic_at_contact_n,
        magnetic_force_contact_bound_n: b
            .contact_force_bound_n
            .map(|_| m.eq10.magnetic_at_contact_bound_n),
        operating_time_s: m.transient.operating_time_s,
        operating_time_bound_s: b.operating_time_bound_s,
        release_time_s: m.transient.release_time_s,
        release_time_bound_s: b.release_time_bound_s,
        pull_in_current_a: m.statics.pull_in_current_a,
        pull_in_current_bound_a: b.pull_in_current_bound_a,
        stick_margin: m.stick.margin,
        stick_margin_bound: b.stick_margin_bound,
        servo_bound: b.f1_bound_hz.and_then(|f| (f == 0.0).then_some(0.0)),
        stroke_reduction_pct: s.noise.stroke_reduction_percent,
        nrpe_reduction_pct: s.noise.nrpe_reduction_percent,
        current_120hz_ratio: s.sas.rro_current_ratio,
        dsa_gain_margin_db: s.dsa_nominal.gain_margin_db,
        dsa_phase_margin_deg: s.dsa_nominal.phase_margin_deg,
        sas_gain_margin_db: s.sas.gain_margin_db,
        sas_phase_margin_deg: s.sas.phase_margin_deg,
        sas_closed_loop_stable: s.sas.closed_loop_stable,
        coil_fill_factor: super::size::fullest_coil(geom).map(|c| c.1),
    }
}

/// The values of one evaluation: the operating time of the eddy-current transient when the
/// design ran it (else the static map's), the envelope of `geom` at its rest gap.
pub(crate) fn requirement_values(
    s: &Summary,
    m: &crate::mechanics::MechanicsReport,
    transient: Option<&super::transient::DesignTransient>,
    geom: &crate::geometry::Geometry,
) -> super::requirements::Values {
    let (name, time) = match transient {
        Some(t) if t.with_eddy.is_some() => (
            "operating time (eddy-current transient)",
            t.operating_time_s,
        ),
        Some(t) => (
            "operating time (transient, nothing conducts)",
            t.operating_time_s,
        ),
        None => ("operating time", s.operating_time_s),
    };
    let (height, diameter) = super::requirements::envelope(geom, geom.gap.nominal_m);
    let stable = |v: Option<f64>| v.filter(|_| s.sas_closed_loop_stable);
    super::requirements::Values {
        contact_force_n: s.contact_force_n,
        operating_time_name: name,
        operating_time_s: time,
        static_operating_time_s: transient.and(s.operating_time_s),
        total_height_m: height,
        diameter_m: diameter,
        stick_margin: s.stick_margin,
        fatigue_safety_factor: m.spring_stress_full.safety_factor_fatigue,
        dsa_margins: (s.dsa_gain_margin_db, s.dsa_phase_margin_deg),
        sas_margins: (stable(s.sas_gain_margin_db), stable(s.sas_phase_margin_deg)),
        current_120hz_ratio: s.current_120hz_ratio,
        coil_fill_factor: s.coil_fill_factor,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::validation::coarse_prototype as prototype;
    use crate::geometry::MeshScale;

    #[test]
    fn one_design_solves_on_one_mesh_and_reports_the_quality_of_the_mesh_it_solved_on() {
        let input = prototype(4.0);
        let geom = &input.geometry;
        let e = evaluate(&input, b"", EvalOptions::REPORT, None, &|_| {}).unwrap();
        let mesh = e.mesh.as_ref().unwrap();
        let op = e.operating_point.as_ref().unwrap();
        // Sweep, operating point, field picture and quality are of one mesh: the file's sizes
        // built at the smallest gap solved (the sweep's and the rest gap) and morphed to the
        // rest gap, point for point the mesh built here independently.
        let rest_gap = input.mechanics.contact.gap_m;
        let build_gap = e.magnetics.gaps_m.iter().copied().fold(rest_gap, f64::min);
        let direct = crate::fem::build_mesh(geom, &e.fem_settings, build_gap)
            .unwrap()
            .at_gap(op.gap_m)
            .unwrap();
        assert_eq!(mesh.points, direct.points);
        assert_eq!(mesh.points.len(), e.magnetics.nodes);
        assert_eq!(op.nodes, e.magnetics.nodes);
        assert_eq!(e.mesh_quality.nodes, e.magnetics.nodes);
        // the quality and the picture are of the mesh at the rest gap, where the operating
        // point was solved
        assert!((e.mesh_quality.gap_um * 1e-6 - op.gap_m).abs() < 1e-12 * op.gap_m.max(1.0));
        assert!((mesh.gap_m - op.gap_m).abs() < 1e-15);
        // The eddy-current transient (both runs) has a coarser mesh of its own
        // (design::transient).
        let t = e
            .transient
            .as_ref()
            .unwrap_or_else(|| panic!("no transient: {:?}", e.transient_error));
        assert!(
            t.nodes < e.magnetics.nodes,
            "{} vs {}",
            t.nodes,
            e.magnetics.nodes
        );
    }

    #[test]
    fn design_mesh_scale_changes_the_mesh_of_a_design() {
        let mut nodes = Vec::new();
        for scale in [3.0, 6.0] {
            let input = prototype(scale);
            let geom = &input.geometry;
            let e = evaluate(&input, b"", EvalOptions::STUDY, None, &|_| {}).unwrap();
            assert_eq!(e.fem_settings.mesh_scale.get(), scale);
            // the mesh the design solved on is the file's [mesh] scaled by mesh_scale, built
            // independently here at the sweep's smallest gap
            let controls = geom.mesh.scaled(MeshScale::new(scale).unwrap());
            let direct = crate::mesh::build_with(
                geom,
                &controls,
                crate::mesh::Order::Linear,
                e.magnetics.gaps_m[0],
            )
            .unwrap();
            assert_eq!(e.magnetics.nodes, direct.base.points.len());
            nodes.push(e.magnetics.nodes);
        }
        // halving the sizes roughly quadruples the nodes of a 2-D mesh
        let ratio = nodes[0] as f64 / nodes[1] as f64;
        assert!((2.5..6.0).contains(&ratio), "nodes {nodes:?}");
    }
}
