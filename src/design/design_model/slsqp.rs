//! The design model as SLSQP sees it ([`crate::design::optimize::Model`]): the variables
//! scaled to [0, 1], the objective by its start value, each constraint by its limit with a
//! margin, the linear validity constraints in the variables; every evaluation recorded.

use super::{DesignModel, Record, CONSTRAINT_MARGIN};
use crate::design::chain::N_QUANTITIES;
use crate::design::optimize::{Evaluation, Linear, Model, Refused};
use crate::design::size;

impl DesignModel<'_> {
    fn record(&mut self, r: Record) {
        self.log.push(r);
        if let (Some(f), Some(r)) = (self.on_record, self.log.last()) {
            f(r, &self.constraint_names());
        }
    }

    fn refused(&mut self, v: Vec<f64>, why: &str) {
        self.record(Record {
            round: self.round,
            values: v,
            quantities: vec![None; N_QUANTITIES],
            objective: None,
            constraints: Vec::new(),
            refused: Some(why.to_string()),
            worst: None,
        });
    }
}

impl Model for DesignModel<'_> {
    fn dim(&self) -> usize {
        self.vars.len()
    }

    fn bounds(&self) -> Vec<(f64, f64)> {
        self.move_box.clone()
    }

    fn linear(&self) -> Vec<Linear> {
        let n = self.vars.len();
        let x0: Vec<f64> = self.set.params.iter().map(|p| p.value).collect();
        size::constraints(&self.set)
            .into_iter()
            .filter_map(|c| {
                // in the variables: sum_i a_i v_i >= lower - c.x0 + sum_i a_i v0_i
                let a: Vec<f64> = self
                    .vars
                    .iter()
                    .map(|var| var.shape.iter().map(|&k| c.coefficients[k]).sum())
                    .collect();
                if a.iter().all(|x: &f64| x.abs() < 1e-12) {
                    return None;
                }
                let c0: f64 = c.coefficients.iter().zip(&x0).map(|(a, x)| a * x).sum();
                let av0: f64 = a.iter().zip(&self.v0).map(|(a, x)| a * x).sum();
                let lower_v = c.lower - c0 + av0;
                // v_i = lo_i + u_i w_i
                let coef: Vec<f64> = (0..n)
                    .map(|i| a[i] * (self.vars[i].hi - self.vars[i].lo))
                    .collect();
                let shift: f64 = (0..n).map(|i| a[i] * self.vars[i].lo).sum();
                Some(Linear {
                    coefficients: coef,
                    lower: lower_v - shift,
                    what: c.what,
                })
            })
            .collect()
    }

    fn constraint_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.constraints.iter().map(|c| c.name()).collect();
        names.extend(self.fill.iter().map(|f| {
            format!(
                "coil {} holds its turns of {} mm wire (N d^2 <= window area)",
                f.name, f.wire_mm
            )
        }));
        names
    }

    fn evaluate(&mut self, u: &[f64]) -> Result<Evaluation, Refused> {
        let v = self.physical(u);
        let width: Vec<f64> = self.vars.iter().map(|x| x.hi - x.lo).collect();
        let q = match self.quantities(&v) {
            Ok(q) => q,
            Err(r) => {
                self.refused(v, &r.0);
                return Err(r);
            }
        };
        let (f, df) = self.objective_of(&q);
        let mut jac = Vec::new();
        let mut g_phys = Vec::new();
        for (c, s) in self.constraints.iter().zip(&self.g_scale) {
            let i = c.quantity.index();
            let (val, sign) = c.slack(q.values[i]);
            g_phys.push(val);
            jac.push(
                q.grads
                    .iter()
                    .zip(&width)
                    .map(|(d, w)| sign * d[i] * w / s)
                    .collect(),
            );
        }
        for (val, grad) in &q.fill {
            g_phys.push(*val);
            jac.push(grad.iter().zip(&width).map(|(d, w)| d * w).collect());
        }
        // the requirements with the margin, the coil fill without
        let n_req = self.constraints.len();
        let g: Vec<f64> = self
            .shares(&g_phys)
            .enumerate()
            .map(|(j, x)| if j < n_req { x - CONSTRAINT_MARGIN } else { x })
            .collect();
        if !f.is_finite() || g.iter().any(|x| !x.is_finite()) {
            let r = Refused("a quantity is not finite at this point".into());
            self.refused(v, &r.0);
            return Err(r);
        }
        let names = self.constraint_names();
        let worst = g
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(j, &x)| (names[j].clone(), x));
        self.record(Record {
            round: self.round,
            values: v,
            quantities: q
                .values
                .iter()
                .map(|x| x.is_finite().then_some(*x))
                .collect(),
            objective: Some(q.values[self.objective.0.index()]),
            constraints: g_phys,
            refused: None,
            worst,
        });
        Ok(Evaluation {
            objective: f / self.f_scale,
            gradient: df
                .iter()
                .zip(&width)
                .map(|(d, w)| d * w / self.f_scale)
                .collect(),
            constraints: g,
            jacobian: jac,
        })
    }
}
