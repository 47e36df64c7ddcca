//! The optimiser's operating time: the eddy-current transient at a point
//! ([`op_time`]) and its linear model over the variables ([`op_model`]: forward differences,
//! in parallel), which a round's SLSQP reads in place of the transient.

use super::chain;
use super::design_model::{moved_input, OperatingTimeModel, Variable};
use super::input::DesignInput;
use super::DesignError;

/// The operating time at `input` by its transient (s), or an error naming the point.
pub(super) fn op_time(input: &DesignInput, limit: f64) -> Result<f64, crate::Error> {
    chain::operating_time(input, None, limit)?.ok_or_else(|| {
        DesignError::Stage {
            stage: "optimisation".into(),
            problem: "the transient reaches no contact at this point".into(),
        }
        .into()
    })
}

/// The operating time's linear model at `v`: the transient there (`at_v`, when already
/// known: the previous round's end) and at v + h_i e_i for every variable (forward
/// differences, in parallel).
pub(super) fn op_model(
    input: &DesignInput,
    vars: &[Variable],
    v: &[f64],
    limit: f64,
    at_v: Option<f64>,
) -> Result<OperatingTimeModel, crate::Error> {
    use rayon::prelude::*;
    let t0 = match at_v {
        Some(t) => t,
        None => op_time(input, limit)?,
    };
    let gradient = (0..vars.len())
        .into_par_iter()
        .map(|i| -> Result<f64, crate::Error> {
            let span = vars[i].hi - vars[i].lo;
            let unit = super::sensitivities::path_unit(&vars[i].paths[0]);
            let mut h = chain::transient_step(v[i], &unit);
            if v[i] + h > vars[i].hi {
                h = -h.min(span);
            }
            // a step that makes the file invalid (regions overlapping) is taken the other way
            let at = |h: f64| -> Result<f64, crate::Error> {
                let mut w = v.to_vec();
                w[i] += h;
                let moved = moved_input(input, vars, &w)?;
                Ok((op_time(&moved, limit)? - t0) / h)
            };
            at(h).or_else(|_| at(-h))
        })
        .collect::<Result<Vec<f64>, _>>()?;
    Ok(OperatingTimeModel {
        at: v.to_vec(),
        value_s: t0,
        gradient,
    })
}
