//! The step-size control between steps: the plan of the next step (breakpoints, landings,
//! order), the local-error test, the plate's contact and release events and the history.

use super::energy::EnergyBook;
use super::integrator::{
    coefficients, divided_difference, divided_difference_weights, error_factor, Scheme,
};
use super::plate::Plate;
use super::problem::Setup;
use super::record::TransientResult;
use super::state::{Candidate, Level, Mode};
use crate::fem::FemError;

/// The step-size control between steps.
#[derive(Clone)]
pub(super) struct Clock {
    /// The levels since the last restart, newest first (at most 3).
    pub(super) hist: Vec<Level>,
    pub(super) mode: Mode,
    /// Next step, s.
    pub(super) h: f64,
    /// Last step, s.
    pub(super) h_prev: f64,
    /// Step cuts spent landing on the coming contact.
    pub(super) event_refinements: usize,
    /// Contact force F - k clearance of the last stuck step, N.
    pub(super) prev_contact_force: Option<f64>,
    /// Accepted plus rejected steps so far.
    pub(super) steps: usize,
    /// Running maximum of |A| (the field's local-error scale), Wb/m.
    pub(super) max_a: f64,
    /// Running maximum of |lambda|, Wb.
    pub(super) max_l: f64,
    /// The local-error estimate of the travel of the last step the control accepted, m.
    pub(super) travel_error: f64,
    /// Accepted steps since the mesh was refined under the history (usize::MAX: never). For
    /// the first `order` steps after a refinement the local error is judged on the flux
    /// linkage, the current and the travel only ([`Clock::local_error`]): the new nodes' history
    /// is the prolongated coarse field, and the nodal divided differences there measure the
    /// spatial correction, not the step's time error. Measured on the prototype's 5 ms voltage
    /// step (tolerance 1e-3, validation/transient.md section 12): 38 of 41 rejected steps came
    /// right after a refinement, each cutting the step by up to 100x (then regrown at most 2x
    /// per step); with the rule 169 accepted and 22 rejected steps instead of 209 and 41, the
    /// same errors against GetDP.
    since_refinement: usize,
}

/// The step about to be tried.
pub(super) struct StepPlan {
    /// Start time, s.
    pub(super) t0: f64,
    /// End time, s.
    pub(super) t1: f64,
    /// BDF order (1: backward Euler).
    pub(super) order: usize,
    /// BDF coefficients (a0, a1, a2) of dy/dt = a0 y_{n+1} + a1 y_n + a2 y_{n-1}.
    pub(super) coef: [f64; 3],
    /// The step ends on a drive breakpoint (before the end).
    pub(super) hit_bp: bool,
}

/// What the plate did in an accepted step.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Event {
    None,
    Contact,
    Release,
}

impl Clock {
    pub(super) fn new(setup: &Setup, n_nodes: usize) -> Self {
        let start = Level {
            t: 0.0,
            a: vec![0.0; n_nodes],
            lambda: 0.0,
            i: 0.0,
            x: 0.0,
            v: 0.0,
            f: 0.0,
        };
        Clock {
            hist: vec![start],
            mode: if setup.plate.is_some() {
                Mode::Free
            } else {
                Mode::Fixed
            },
            h: setup.dt0,
            h_prev: setup.dt0,
            event_refinements: 0,
            prev_contact_force: None,
            steps: 0,
            max_a: 0.0,
            max_l: 0.0,
            travel_error: 0.0,
            since_refinement: usize::MAX,
        }
    }

    /// Counts one step attempt; refuses those beyond `max_steps`.
    pub(super) fn count_attempt(&mut self, setup: &Setup) -> Result<(), FemError> {
        self.steps += 1;
        if self.steps > setup.s.max_steps {
            return Err(FemError::TooManySteps {
                max_steps: setup.s.max_steps,
                t_end_s: setup.t_end,
                reached_s: self.hist[0].t,
            });
        }
        Ok(())
    }

    /// The next step: cut to land on the next breakpoint or snapshot time (`lands`), halved
    /// to avoid a sliver step before one; BE after a restart or for the BE scheme.
    pub(super) fn plan(&mut self, setup: &Setup, lands: &[f64]) -> StepPlan {
        let (t_end, t_tol) = (setup.t_end, setup.t_tol);
        let t0 = self.hist[0].t;
        let next_bp = setup
            .breakpoints
            .iter()
            .copied()
            .find(|&b| b > t0 + t_tol)
            .unwrap_or(t_end);
        // snapshot times: landed on, without a restart
        let next_stop = lands
            .iter()
            .copied()
            .find(|&b| b > t0 + t_tol)
            .map_or(next_bp, |b| b.min(next_bp));
        let mut hit_bp = false;
        if t0 + self.h >= next_stop - t_tol {
            self.h = next_stop - t0;
            hit_bp = next_stop == next_bp && next_bp < t_end;
        } else if setup.adaptive && t0 + 1.5 * self.h > next_stop {
            // avoid a sliver step before a breakpoint
            self.h = 0.5 * (next_stop - t0);
        }
        let order = if setup.s.scheme == Scheme::BackwardEuler || self.hist.len() < 2 {
            1
        } else {
            2
        };
        StepPlan {
            t0,
            t1: t0 + self.h,
            order,
            coef: coefficients(order, self.h, self.h_prev),
            hit_bp,
        }
    }

    /// The history's fields carried onto a refined mesh by `prolongate`; the following steps
    /// count from it ([`Clock::since_refinement`]).
    pub(super) fn refine_history(
        &mut self,
        prolongate: impl Fn(&[f64]) -> Result<Vec<f64>, FemError>,
    ) -> Result<(), FemError> {
        for l in &mut self.hist {
            l.a = prolongate(&l.a)?;
        }
        self.since_refinement = 0;
        Ok(())
    }

    /// The candidate's local-error estimate relative to the scales of the run: the field and
    /// the flux linkage relative to the larger of their running maximum and their present
    /// value scaled to the drive's full current ([`full_current_factor`]), the current relative
    /// to the full current, and (while the plate is free) the travel to the clearance; and the
    /// travel's own (m, 0 unless the plate is free). The field is left out for the first
    /// steps after a refinement ([`Clock::since_refinement`]).
    pub(super) fn local_error(&self, setup: &Setup, cand: &Candidate, order: usize) -> (f64, f64) {
        let hist = &self.hist;
        let mut ts = vec![cand.level.t];
        ts.extend(hist.iter().take(order + 1).map(|l| l.t));
        let fac = error_factor(order, &ts);
        let lv: Vec<&Level> = std::iter::once(&cand.level)
            .chain(hist.iter().take(order + 1))
            .collect();
        let scal = |f: &dyn Fn(&Level) -> f64| -> f64 {
            let ys: Vec<f64> = lv.iter().map(|l| f(l)).collect();
            (fac * divided_difference(&ts, &ys)).abs()
        };
        let la = cand.level.a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let ll = cand.level.lambda.abs();
        let k = full_current_factor(setup.i_scale, cand.level.i);
        let sa = self.max_a.max(k * la).max(1e-300);
        let sl = self.max_l.max(k * ll).max(1e-300);
        // the nodal divided differences, as one weighted sum per node (no per-node buffers)
        let w = divided_difference_weights(&ts);
        let mut ea = 0.0f64;
        for n in 0..cand.level.a.len() {
            let d: f64 = lv.iter().zip(&w).map(|(l, w)| w * l.a[n]).sum();
            ea = ea.max((fac * d).abs());
        }
        // the first steps after a refinement: the new nodes' history is the prolongated field,
        // so the nodal differences carry the spatial correction, not a time error
        let field = if self.since_refinement > order {
            ea / sa
        } else {
            0.0
        };
        let mut err = field
            .max(scal(&|l| l.lambda) / sl)
            .max(scal(&|l| l.i) / setup.i_scale);
        let mut travel = 0.0;
        if let Some(pl) = &setup.plate {
            if self.mode == Mode::Free {
                travel = scal(&|l| l.x);
                err = err.max(travel / pl.clearance_m);
            }
        }
        (err, travel)
    }

    /// Accepts the step by its local error (when there is an estimate) and sets the next step
    /// size; `Ok(false)`: rejected (counted in `rejected`), to be retried with a shorter step.
    pub(super) fn control(
        &mut self,
        setup: &Setup,
        cand: &Candidate,
        order: usize,
        rejected: &mut usize,
    ) -> Result<bool, FemError> {
        if !(setup.adaptive && self.hist.len() > order) {
            self.h_prev = self.h;
            if !setup.adaptive {
                self.h = setup.dt0;
            }
            // adaptive without an estimate yet: keep the start step
            self.travel_error = 0.0;
            return Ok(true);
        }
        let (err, travel) = self.local_error(setup, cand, order);
        self.travel_error = travel;
        let p1 = (order + 1) as f64;
        let fac_h = 0.9 * (setup.rtol / err.max(1e-300)).powf(1.0 / p1);
        if err > setup.rtol {
            *rejected += 1;
            self.h *= fac_h.clamp(0.1, 0.9);
            if self.h < 1e-14 * setup.t_end {
                return Err(FemError::StepUnderflow {
                    t_s: self.hist[0].t,
                    step_s: self.h,
                });
            }
            return Ok(false);
        }
        self.h_prev = self.h;
        self.h *= fac_h.clamp(0.2, 2.0);
        Ok(true)
    }

    /// The plate's event in the step: a step overshooting the clearance is cut to land on it
    /// (up to 12 times: `None`, to be retried, counted as rejected); a stuck plate whose contact
    /// force turns negative is released (time interpolated into `out.release_time_s`).
    pub(super) fn event(
        &mut self,
        setup: &Setup,
        cand: &Candidate,
        t0: f64,
        out: &mut TransientResult,
    ) -> Option<Event> {
        let event = match (&setup.plate, self.mode) {
            (Some(pl), Mode::Free) if cand.level.x > pl.clearance_m * (1.0 + 1e-4) => {
                if self.event_refinements < 12 {
                    self.cut_to_contact(pl, cand);
                    out.rejected_steps += 1;
                    return None;
                }
                Event::Contact
            }
            (Some(pl), Mode::Free) if cand.level.x >= pl.clearance_m * (1.0 - 1e-4) => {
                Event::Contact
            }
            (Some(pl), Mode::Stuck) => self.release_check(pl, cand, t0, out),
            _ => Event::None,
        };
        self.event_refinements = 0;
        Some(event)
    }

    /// Shortens the step that overshot the clearance in proportion to the travel left.
    pub(super) fn cut_to_contact(&mut self, pl: &Plate, cand: &Candidate) {
        let hist = &self.hist;
        let x0 = hist[0].x;
        self.event_refinements += 1;
        let frac = ((pl.clearance_m - x0) / (cand.level.x - x0)).clamp(0.05, 0.999);
        self.h = self.h_prev * frac;
        self.h_prev = hist.get(1).map_or(self.h, |l| hist[0].t - l.t).max(1e-300);
    }

    /// Release when the contact force F - k clearance turns negative (time by linear
    /// interpolation from the last stuck step).
    pub(super) fn release_check(
        &mut self,
        pl: &Plate,
        cand: &Candidate,
        t0: f64,
        out: &mut TransientResult,
    ) -> Event {
        let fc = cand.force - pl.stiffness_n_per_m * pl.clearance_m;
        let mut event = Event::None;
        if fc < 0.0 {
            event = Event::Release;
            let tr = match self.prev_contact_force {
                Some(f0) if f0 > 0.0 => t0 + self.h_prev * f0 / (f0 - fc),
                _ => cand.level.t,
            };
            out.release_time_s.get_or_insert(tr);
        }
        self.prev_contact_force = Some(fc);
        event
    }

    /// Applies the event to the accepted level: at contact (perfectly plastic) the plate stops
    /// on the clearance and sticks while the force exceeds k clearance; a release frees it.
    /// Returns whether the history restarts.
    pub(super) fn apply_event(
        &mut self,
        event: Event,
        setup: &Setup,
        force: f64,
        lvl: &mut Level,
        out: &mut TransientResult,
        book: &mut EnergyBook,
    ) -> bool {
        match event {
            Event::Contact => {
                let pl = setup.plate.as_ref().expect("contact only with a plate");
                out.operating_time_s.get_or_insert(lvl.t);
                out.impact_velocity_m_per_s.get_or_insert(lvl.v);
                lvl.x = pl.clearance_m;
                lvl.v = 0.0;
                book.prev_power[3] = 0.0;
                self.mode = if force - pl.stiffness_n_per_m * pl.clearance_m > 0.0 {
                    self.prev_contact_force = Some(force - pl.stiffness_n_per_m * pl.clearance_m);
                    Mode::Stuck
                } else {
                    Mode::Free
                };
                true
            }
            Event::Release => {
                self.mode = Mode::Free;
                true
            }
            Event::None => false,
        }
    }

    /// Updates the local-error scales with an accepted level.
    pub(super) fn track_scales(&mut self, lvl: &Level) {
        self.max_a = self
            .max_a
            .max(lvl.a.iter().fold(0.0f64, |m, x| m.max(x.abs())));
        self.max_l = self.max_l.max(lvl.lambda.abs());
    }

    /// Puts the accepted level into the history (emptied on a restart, which also sets the
    /// next step back to dt0) and bounds the next step (dt_max; BDF2 zero-stability).
    pub(super) fn advance(&mut self, setup: &Setup, lvl: Level, restart: bool) {
        if restart {
            self.hist.clear();
            if setup.adaptive {
                self.h = setup.dt0.min(setup.t_end - lvl.t).max(setup.t_tol);
            }
            self.h_prev = self.h;
        }
        self.hist.insert(0, lvl);
        self.hist.truncate(3);
        self.since_refinement = self.since_refinement.saturating_add(1);
        if setup.adaptive {
            self.h = self.h.min(setup.dt_max);
            if self.hist.len() >= 2 {
                // BDF2 zero-stability: step ratio at most 2
                self.h = self.h.min(2.0 * self.h_prev);
            }
        }
    }
}

/// The factor that scales the present field and flux linkage to the drive's full current
/// `i_scale` (A) from the present current `i` (A): i_scale / |i|, at least 1 (1 at i = 0).
/// Their local error is then relative to the size they take at full current, as the current's
/// own error already is (relative to `i_scale`), not to their own running maximum: after a
/// voltage step the current, field and flux start from 0 (i ~ V t / L), and a scale that is
/// their own tiny running maximum held the first steps to a relative error of the step
/// tolerance where the field is 1e-5 of its final size (64 of the design transient's 218
/// steps lay before 1 us, 90 before 10 us). Measured on the prototype's 5 V step
/// (validation/transient.md section 9): 133 steps instead of 215 on the file's sizes, the
/// errors against GetDP from 50 us on unchanged in flux linkage and force and 2.4e-4 instead
/// of 1.5e-4 in the current; for a current step (|i| = i_scale from t = 0) nothing changes.
pub(super) fn full_current_factor(i_scale: f64, i: f64) -> f64 {
    let i = i.abs();
    if i > 0.0 && i_scale.is_finite() && i_scale > i {
        i_scale / i
    } else {
        1.0
    }
}
