//! The model value of every target for one set of file values: direct FEM solves at the
//! targets' points, or the whole magnetic model when a target needs it, then the mechanics and
//! the transient.

use super::arg_err;
use super::request::{Target, TargetKind};
use crate::design::DesignError;
use crate::geometry::Geometry;
use crate::mechanics::input::Eq10Reading;
use toml::Table;

/// Model values of every target for the design in `raw` (in target order), its start mesh
/// scaled by `mesh_scale` on top of the file's `[design] mesh_scale`. Force, inductance and f1
/// targets are direct solves at their exact points on the mesh of the design's magnetic model
/// ([`crate::design::model::problem`]: at a node of the model, the model's value); the static-map
/// operating time needs the whole model ([`crate::design::model::build`]), which then answers every
/// target.
pub fn model_values(
    raw: &Table,
    file: &str,
    targets: &[Target],
    mesh_scale: f64,
) -> Result<Vec<f64>, crate::Error> {
    let mut design = crate::design::input::DesignInput::from_table(raw.clone(), file)?;
    design.design.mesh_scale = design
        .design
        .mesh_scale
        .then(mesh_scale)
        .map_err(|e| arg_err("--mesh-scale", e))?;
    let input = &design.mechanics;
    let spring = input.spring.stiffness()?;
    let k = input
        .axial_stiffness_override_n_per_m
        .unwrap_or(spring.axial_n_per_m);
    let (g0, cl) = (input.contact.gap_m, input.contact.clearance_m);
    let (g_read, defl) = match input.contact.eq10_reading {
        Eq10Reading::RemainingGap => (g0 - cl, cl),
        Eq10Reading::LiteralRemainingGap => (g0 - cl, g0 - cl),
        Eq10Reading::LiteralRestGap => (g0, g0),
    };
    let i_c = input.drive.contact_current_a;
    // The FEM points each target needs: (gap m, current A).
    let point = |t: &Target| -> Option<(f64, f64)> {
        match t.kind {
            TargetKind::ContactForce => Some((g_read, t.current_a.unwrap_or(i_c))),
            TargetKind::F1 => Some((g_read, i_c)),
            TargetKind::MagneticForce | TargetKind::Inductance => Some((
                t.gap_um.map_or(g0, |g| g * 1e-6),
                t.current_a.unwrap_or(i_c),
            )),
            _ => None,
        }
    };
    let pts: Vec<Option<(f64, f64)>> = targets.iter().map(point).collect();
    let whole = targets.iter().any(|t| t.kind == TargetKind::OperatingTime);
    let magnetic = if whole {
        Some(Magnetic::Model(
            crate::design::model::build(&design, None, &|| {})?.0,
        ))
    } else if pts.iter().any(Option::is_some) {
        Some(Magnetic::Solves(solve_points(
            &crate::design::model::problem(&design)?,
            &pts,
        )?))
    } else {
        None
    };
    let model = Model {
        geom: &design.geometry,
        input,
        spring: &spring,
        k,
        defl,
        mesh_scale,
        magnetic: magnetic.as_ref(),
    };
    let mut out = Vec::with_capacity(targets.len());
    for (t, p) in targets.iter().zip(&pts) {
        out.push(model.value(t, *p)?);
    }
    Ok(out)
}

/// Where the magnetic targets come from: the whole model, or direct solves at their points on
/// its mesh.
enum Magnetic {
    Model(std::sync::Arc<crate::fem::response::MagneticResponse>),
    Solves(crate::fem::SweepResult),
}

/// One sweep on `problem` over every gap and every current of `pts`.
fn solve_points(
    problem: &crate::fem::Problem,
    pts: &[Option<(f64, f64)>],
) -> Result<crate::fem::SweepResult, crate::Error> {
    let gaps: Vec<f64> = pts.iter().flatten().map(|p| p.0).collect();
    let currents: Vec<f64> = pts.iter().flatten().map(|p| p.1).collect();
    Ok(problem.sweep(&gaps, &currents, &|| {})?)
}

/// The design of one parameter set, as the targets read it.
struct Model<'m> {
    geom: &'m Geometry,
    input: &'m crate::mechanics::MechanicsInput,
    spring: &'m crate::mechanics::spring::SpringStiffness,
    /// Out-of-plane stiffness used, N/m.
    k: f64,
    /// Spring deflection of the chosen Eq. 10 reading, m.
    defl: f64,
    mesh_scale: f64,
    magnetic: Option<&'m Magnetic>,
}

impl Model<'_> {
    /// (force N, inductance lambda / I H) at the point `p` (gap m, current A).
    fn solved(&self, p: Option<(f64, f64)>) -> Result<(f64, f64), crate::Error> {
        let lost = || DesignError::Stage {
            stage: "calibrate".into(),
            problem: "a solve point went missing".into(),
        };
        let (g, i) = p.ok_or_else(lost)?;
        match self.magnetic.ok_or_else(lost)? {
            Magnetic::Solves(s) => {
                let ig = s.gaps_m.iter().position(|&x| x == g).ok_or_else(lost)?;
                let ic = s.currents_a.iter().position(|&x| x == i).ok_or_else(lost)?;
                let r = s.at(ig, ic);
                Ok((r.force_n, r.inductance_h))
            }
            Magnetic::Model(m) => {
                use crate::fem::response::Response;
                let f = m
                    .force_at_point(g, i)
                    .map_err(crate::mechanics::MechanicsError::from)?;
                let l = m
                    .flux_linkage(g, i)
                    .map_err(crate::mechanics::MechanicsError::from)?;
                Ok((f.value, l.value / i))
            }
        }
    }

    /// The model value of target `t` at its FEM point `p`.
    fn value(&self, t: &Target, p: Option<(f64, f64)>) -> Result<f64, crate::Error> {
        Ok(match t.kind {
            TargetKind::SpringStiffness => self.k,
            TargetKind::ContactForce => self.solved(p)?.0 - self.k * self.defl,
            TargetKind::MagneticForce => self.solved(p)?.0,
            TargetKind::Inductance => self.solved(p)?.1,
            TargetKind::F1 => {
                let f_n = self.solved(p)?.0 - self.k * self.defl;
                crate::mechanics::evaluate::resonance(self.input, self.spring, f_n)?
                    .carriage
                    .f1_hz
            }
            TargetKind::OperatingTimeTransient => {
                operating_time_transient(self.geom, self.input, self.mesh_scale)?
            }
            TargetKind::OperatingTime => self.static_operating_time()?,
        })
    }

    /// The operating time of the voltage step with the static magnetic model, s.
    fn static_operating_time(&self) -> Result<f64, crate::Error> {
        let Some(Magnetic::Model(m)) = self.magnetic else {
            return Err(DesignError::Stage {
                stage: "calibrate".into(),
                problem: "the operating time needs the magnetic model".into(),
            }
            .into());
        };
        let r = crate::mechanics::evaluate(self.input, m.as_ref(), None)?;
        Ok(r.transient
            .operating_time_s
            .ok_or_else(|| DesignError::Stage {
                stage: "calibrate".into(),
                problem: "the voltage step does not reach contact".into(),
            })?)
    }
}

/// The operating time of the design's eddy-current transient (the `[drive]` voltage step,
/// plate moving, eddy currents on), on the design transient's mesh at `mesh_scale` or coarser.
fn operating_time_transient(
    geom: &Geometry,
    input: &crate::mechanics::MechanicsInput,
    mesh_scale: f64,
) -> Result<f64, crate::Error> {
    use crate::fem::transient::{
        run_geometry, Excitation, GeometryTransientSettings, TransientSettings,
    };
    let scale = crate::design::transient::transient_mesh_scale(geom, mesh_scale);
    let s = GeometryTransientSettings {
        fem: crate::fem::FemSettings {
            mesh_scale: crate::geometry::MeshScale::new(scale)
                .map_err(|e| arg_err("--mesh-scale", e))?,
            ..crate::fem::FemSettings::default()
        },
        transient: TransientSettings::adaptive(4e-3),
        excitation: Excitation::voltage_step(
            input.drive.supply_voltage_v,
            input.drive.total_resistance_ohm(),
        ),
        gap_m: None,
        plate: Some(crate::mechanics::dynamics::plate_at(
            input,
            geom.gap.nominal_m,
        )?),
        eddy: true,
        tolerance: None,
    };
    let g = run_geometry(geom, &s)?;
    g.result.operating_time_s.ok_or_else(|| {
        DesignError::Stage {
            stage: "calibrate".into(),
            problem: "the eddy-current transient does not reach contact within 4 ms".into(),
        }
        .into()
    })
}
