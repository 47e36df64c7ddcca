//! A round's end of `stiffact optimize` ([`super::optimum`]) that the next round can start
//! from: an invalid or unsolvable end is cut back towards the round's start.

use super::chain;
use super::design_model::{moved_input, Variable};
use super::input::DesignInput;
use super::optimum_transient::op_time;
use super::DesignError;

/// A round's end that the next round can start from: the values, the moved input, its
/// mesh and engine (the next round's problem) and, when a constraint needs it, its operating
/// time.
pub(super) struct RoundEnd {
    pub(super) v: Vec<f64>,
    pub(super) input: DesignInput,
    pub(super) problem: crate::fem::Problem,
    pub(super) op_s: Option<f64>,
}

/// The round's end `end`, or, where the file there is invalid (regions overlapping) or cannot
/// be solved (a mesh that does not build, a transient that fails), the point halfway back
/// towards the round's `start`, at most [`MAX_CUT_BACKS`] times: an invalid trial point never
/// ends the run. `op_limit`: the operating time is computed there too (Some: its requirement's
/// limit, which sets the run's length).
pub(super) fn valid_end(
    cur: &DesignInput,
    vars: &[Variable],
    start: &[f64],
    end: Vec<f64>,
    op_limit: Option<f64>,
) -> Result<RoundEnd, crate::Error> {
    let mut x = end;
    let mut last_err = None;
    for _ in 0..=MAX_CUT_BACKS {
        let tried = moved_input(cur, vars, &x).and_then(|next| {
            let problem = chain::design_problem(&next)?;
            let op_s = op_limit.map(|l| op_time(&next, l)).transpose()?;
            Ok((next, problem, op_s))
        });
        match tried {
            Ok((input, problem, op_s)) => {
                return Ok(RoundEnd {
                    v: x,
                    input,
                    problem,
                    op_s,
                })
            }
            Err(e) => last_err = Some(e),
        }
        x = x.iter().zip(start).map(|(a, b)| 0.5 * (a + b)).collect();
    }
    Err(last_err.unwrap_or_else(|| {
        DesignError::Stage {
            stage: "optimisation".into(),
            problem: "no valid point between the round's start and end".into(),
        }
        .into()
    }))
}

/// Halvings of an invalid round end towards its start (`valid_end`).
pub const MAX_CUT_BACKS: usize = 12;
