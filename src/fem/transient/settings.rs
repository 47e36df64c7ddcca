//! The run's settings: time span, scheme, step-size control, Newton and the motion coupling.

use serde::Serialize;

use crate::fem::newton::NewtonSettings;
use crate::fem::FemError;

use super::integrator::Scheme;

/// How the step size is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StepControl {
    /// Constant steps of `dt_s` (the last one shortened to land on t_end and breakpoints).
    Fixed {
        /// Step size, s.
        dt_s: f64,
    },
    /// Local-error control: the estimate (see [`super::integrator`]) of the flux linkage, the
    /// current, the nodal field and the plate travel, relative to their scales (the current to
    /// the drive's full current, the field and the flux linkage to the larger of their running
    /// maximum and their present value scaled to that current, the travel to the clearance),
    /// kept below `rtol`; restarts (t = 0, breakpoints, contact)
    /// use `dt0_s`; steps never exceed `dt_max_s`.
    Adaptive {
        /// Relative local-error tolerance.
        rtol: f64,
        /// First step (and the step after each restart), s.
        dt0_s: f64,
        /// Largest step, s.
        dt_max_s: f64,
    },
}

/// Settings of a transient run.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize)]
pub struct TransientSettings {
    /// Time integration scheme.
    pub scheme: Scheme,
    /// How the step size is chosen.
    pub control: StepControl,
    /// End time, s.
    pub t_end_s: f64,
    /// Accepted plus rejected steps allowed.
    pub max_steps: usize,
    /// Newton settings of every step's field solve.
    pub newton: NewtonSettings,
    /// Plate-position coupling iteration stops when the travel changes by less than this
    /// fraction of the clearance (default 1e-7).
    pub coupling_tol: f64,
    /// Keep the numeric factorization across Newton iterations, field solves and steps
    /// (modified Newton, renewed when the residual contracts by less than 4x per iteration;
    /// default true). false: a new factorization every Newton iteration.
    #[serde(default = "yes")]
    pub reuse_factorization: bool,
}

fn yes() -> bool {
    true
}

impl TransientSettings {
    /// BDF2, adaptive with rtol 1e-4, first step t_end * 1e-6, largest step t_end / 50.
    pub fn adaptive(t_end_s: f64) -> Self {
        TransientSettings {
            scheme: Scheme::Bdf2,
            control: StepControl::Adaptive {
                rtol: 1e-4,
                dt0_s: t_end_s * 1e-6,
                dt_max_s: t_end_s / 50.0,
            },
            t_end_s,
            max_steps: 100_000,
            newton: NewtonSettings::default(),
            coupling_tol: 1e-7,
            reuse_factorization: true,
        }
    }

    /// Constant steps of `dt_s`.
    pub fn fixed(scheme: Scheme, dt_s: f64, t_end_s: f64) -> Self {
        TransientSettings {
            scheme,
            control: StepControl::Fixed { dt_s },
            ..Self::adaptive(t_end_s)
        }
    }
}

/// Positive finite steps, rtol > 0 and dt_max >= dt0.
pub(super) fn check_step_control(control: StepControl) -> Result<(), FemError> {
    let ok = match control {
        StepControl::Fixed { dt_s } => dt_s.is_finite() && dt_s > 0.0,
        StepControl::Adaptive {
            rtol,
            dt0_s,
            dt_max_s,
        } => {
            rtol.is_finite()
                && rtol > 0.0
                && dt0_s > 0.0
                && dt_max_s >= dt0_s
                && dt_max_s.is_finite()
        }
    };
    if ok {
        Ok(())
    } else {
        Err(FemError::StepControl { control })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_control_with_dt_max_below_dt0_is_refused_carrying_that_control() {
        let c = StepControl::Adaptive {
            rtol: 1e-4,
            dt0_s: 1e-3,
            dt_max_s: 1e-4,
        };
        match check_step_control(c) {
            Err(FemError::StepControl { control }) => assert_eq!(control, c),
            other => panic!("{other:?}"),
        }
        assert!(check_step_control(StepControl::Fixed { dt_s: 1e-6 }).is_ok());
        assert!(check_step_control(StepControl::Fixed { dt_s: f64::NAN }).is_err());
    }
}
