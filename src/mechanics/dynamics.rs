//! Electro-magneto-mechanical dynamics of the moving part and the static pull-in analysis.
//!
//! State (free flight): flux linkage lambda (Wb), plate travel x (m, towards the stator, x = 0 at
//! rest with the spring unloaded), velocity v (m/s). The gap is g = g0 - x. Equations:
//! - coil: d lambda / dt = V(t) - R i, with i = i(g, lambda) from inverting the monotone
//!   lambda(g, .) of the map (so the motional EMF (d lambda/dg) dg/dt is included);
//! - plate: m dv/dt = F(g, i) - k x - c v.
//!
//! End stop: the shaft reaches the carriage at x = clearance. The carriage is taken as rigid
//! and massive (assumption): the impact is perfectly plastic (the kinetic energy is lost and
//! booked as `impact_loss_j`), and the plate stays there while the contact force
//! F(g0 - clearance, i) - k clearance is positive. The stator is never reached because the
//! clearance is checked smaller than the gap.
//!
//! Voltage step at t = 0; the voltage is switched off (V = 0, the coil discharging through the
//! same resistance, an assumption about the drive) a hold time after contact. Reported: the
//! operating time (step to contact), the release time (switch-off to loss of contact) and the
//! return time (switch-off until x falls below 10 % of the clearance).
//!
//! Energy balance up to the first contact (checked by a test): the electrical input
//! int V i dt equals the resistive loss int R i^2 dt plus the stored magnetic energy
//! W(g, i) = lambda i - W'(g, i) plus the mechanical work int F dx; and the mechanical work
//! equals kinetic plus spring energy plus the damping loss.

use serde::{Deserialize, Serialize};

use super::ode::{integrate, DenseStep, OdeSettings};
use super::MechanicsError;
use crate::fem::response::Response;
use std::cell::Cell;

/// The moving part on its spring, and the stop (the eddy-current transient's plate, defined
/// below the mechanics stage so that `fem` can carry it).
pub use crate::fem::transient::Plate;

/// The plate of the mechanics sections at rest gap `gap0_m`: the moving mass, the axial spring
/// (`spring.axial_stiffness_n_per_m` when given, else the frame model), the damping of
/// `moving.damping_ratio` and the clearance. What the eddy-current transient moves.
pub fn plate_at(input: &super::MechanicsInput, gap0_m: f64) -> Result<Plate, MechanicsError> {
    let k = match input.axial_stiffness_override_n_per_m {
        Some(k) => k,
        None => input.spring.stiffness()?.axial_n_per_m,
    };
    let mv = &input.moving;
    Ok(Plate {
        mass_kg: mv.mass_kg,
        stiffness_n_per_m: k,
        damping_n_s_per_m: 2.0 * mv.damping_ratio * (k * mv.mass_kg).sqrt(),
        gap0_m,
        clearance_m: input.contact.clearance_m,
    })
}

/// The voltage drive.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Drive {
    /// Supply voltage of the step, V.
    pub supply_voltage_v: f64,
    /// Total circuit resistance (coil + series), ohm.
    pub resistance_ohm: f64,
}

/// Settings of the step-response run.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct TransientSettings {
    /// Tolerances and limits of the ODE integrator.
    pub ode: OdeSettings,
    /// Time from contact to switch-off, s; `None`: 8 electrical time constants L(g)/R at contact.
    pub hold_s: Option<f64>,
    /// Give up waiting for contact after this time, s.
    pub max_on_s: f64,
    /// Give up waiting for the return after switch-off, s.
    pub max_off_s: f64,
    /// Trace sampling interval, s.
    pub sample_dt_s: f64,
}

impl Default for TransientSettings {
    fn default() -> Self {
        TransientSettings {
            ode: OdeSettings {
                rtol: 1e-8,
                atol: 1e-14,
                h_max: 2e-5,
                max_steps: 200_000,
            },
            hold_s: None,
            max_on_s: 20e-3,
            max_off_s: 20e-3,
            sample_dt_s: 5e-6,
        }
    }
}

/// One trace sample.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct TraceSample {
    /// Time, s.
    pub t_s: f64,
    /// Applied voltage, V.
    pub voltage_v: f64,
    /// Coil current, A.
    pub current_a: f64,
    /// Flux linkage of the coil, Wb.
    pub flux_linkage_wb: f64,
    /// Plate travel towards the stator, m.
    pub position_m: f64,
    /// Plate velocity (positive towards the stator), m/s.
    pub velocity_m_per_s: f64,
    /// Magnetic force on the plate, N.
    pub force_n: f64,
}

/// Energy accounts from t = 0 to the first contact, J.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct EnergyBalance {
    /// Electrical energy supplied, int V i dt, J.
    pub electrical_input_j: f64,
    /// Resistive (copper and series resistor) loss, int R i^2 dt, J.
    pub resistive_loss_j: f64,
    /// Magnetic energy stored at the contact, from the map, J.
    pub magnetic_energy_j: f64,
    /// int F dx.
    pub mechanical_work_j: f64,
    /// Kinetic energy of the plate just before impact, J.
    pub kinetic_j: f64,
    /// Energy stored in the spring at the contact, J.
    pub spring_j: f64,
    /// Viscous damping loss, int c v^2 dt, J.
    pub damping_loss_j: f64,
    /// (input - loss - magnetic - mechanical) / input.
    pub electrical_residual_rel: f64,
    /// (mechanical work - kinetic - spring - damping) / mechanical work.
    pub mechanical_residual_rel: f64,
}

/// Result of the voltage-step run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Transient {
    /// Voltage step to first contact, s (`None`: no contact within `max_on_s`).
    pub operating_time_s: Option<f64>,
    /// Plate speed at impact, m/s.
    pub impact_velocity_m_per_s: f64,
    /// Kinetic energy lost in the (perfectly plastic) impacts, J.
    pub impact_loss_j: f64,
    /// Time of switch-off (contact plus the hold time), s (`None`: no contact, so no switch-off).
    pub switch_off_s: Option<f64>,
    /// Switch-off to loss of contact, s.
    pub release_time_s: Option<f64>,
    /// Switch-off until the travel falls below 10 % of the clearance, s.
    pub return_time_s: Option<f64>,
    /// Current at switch-off, A.
    pub current_at_switch_off_a: f64,
    /// Energy accounts from the step to the first contact.
    pub energy_to_contact: EnergyBalance,
    /// Accepted integrator steps.
    pub accepted_steps: usize,
    /// Rejected integrator steps.
    pub rejected_steps: usize,
    /// Magnetic evaluations of the integrator's trial states past the stop (travel beyond the
    /// clearance, which the carriage does not allow), taken at the stop's gap.
    pub clamped_gap_evaluations: usize,
    /// The time series: every `sample_dt_s` and at the end of every integrator step.
    pub trace: Vec<TraceSample>,
}

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Free,
    Stuck,
}

/// The magnetic response as the plate sees it: a trial state of the integrator past the stop
/// (travel beyond the clearance) is evaluated at the stop's gap and counted; every other gap
/// goes to the response as it is (outside its domain: an error, never a clamp).
pub struct Magnet<'a> {
    response: &'a dyn Response,
    stop_gap_m: f64,
    clamped: Cell<usize>,
}

impl<'a> Magnet<'a> {
    /// The response `response` for a plate whose stop is at gap `stop_gap_m`.
    pub fn new(response: &'a dyn Response, stop_gap_m: f64) -> Magnet<'a> {
        Magnet {
            response,
            stop_gap_m,
            clamped: Cell::new(0),
        }
    }

    fn gap(&self, g: f64) -> f64 {
        if g < self.stop_gap_m {
            self.clamped.set(self.clamped.get() + 1);
            self.stop_gap_m
        } else {
            g
        }
    }

    /// Force on the plate at gap `g` (m) and current `i` (A), N.
    pub fn force(&self, g: f64, i: f64) -> Result<f64, MechanicsError> {
        Ok(self.response.force(self.gap(g), i)?.value)
    }

    /// Flux linkage at gap `g` and current `i`, Wb.
    pub fn flux_linkage(&self, g: f64, i: f64) -> Result<f64, MechanicsError> {
        Ok(self.response.flux_linkage(self.gap(g), i)?.value)
    }

    /// The current of flux linkage `lambda` at gap `g`, A.
    pub fn current_from_flux(&self, g: f64, lambda: f64) -> Result<f64, MechanicsError> {
        Ok(self.response.current_from_flux(self.gap(g), lambda)?)
    }

    /// Stored magnetic energy at gap `g` and current `i`, J.
    pub fn energy(&self, g: f64, i: f64) -> Result<f64, MechanicsError> {
        Ok(self.response.energy(self.gap(g), i)?)
    }

    /// Largest current of the response, A.
    pub fn max_current_a(&self) -> f64 {
        self.response.max_current_a()
    }

    /// Evaluations taken at the stop so far.
    pub fn clamped(&self) -> usize {
        self.clamped.get()
    }
}

struct Sys<'a> {
    map: &'a Magnet<'a>,
    p: Plate,
    r: f64,
}

impl Sys<'_> {
    fn current(&self, y: &[f64]) -> Result<f64, MechanicsError> {
        self.map.current_from_flux(self.p.gap0_m - y[1], y[0])
    }

    fn rhs(&self, mode: Mode, volt: f64, y: &[f64], d: &mut [f64]) -> Result<(), MechanicsError> {
        let i = self.current(y)?;
        d[0] = volt - self.r * i;
        if mode == Mode::Stuck {
            d[1] = 0.0;
            d[2] = 0.0;
        } else {
            let f = self.map.force(self.p.gap0_m - y[1], i)?;
            d[1] = y[2];
            d[2] = (f - self.p.stiffness_n_per_m * y[1] - self.p.damping_n_s_per_m * y[2])
                / self.p.mass_kg;
        }
        Ok(())
    }

    /// Contact force at the stop, N (negative: the spring wins).
    fn contact_force(&self, y: &[f64]) -> f64 {
        let g = self.p.gap0_m - self.p.clearance_m;
        match self.map.current_from_flux(g, y[0]) {
            Ok(i) => {
                self.map.force(g, i).unwrap_or(f64::NAN)
                    - self.p.stiffness_n_per_m * self.p.clearance_m
            }
            Err(_) => f64::NAN,
        }
    }

    fn sample(&self, t: f64, volt: f64, y: &[f64]) -> Result<TraceSample, MechanicsError> {
        let i = self.current(y)?;
        Ok(TraceSample {
            t_s: t,
            voltage_v: volt,
            current_a: i,
            flux_linkage_wb: y[0],
            position_m: y[1],
            velocity_m_per_s: y[2],
            force_n: self.map.force(self.p.gap0_m - y[1], i)?,
        })
    }
}

const GL_X: [f64; 5] = [
    -0.906_179_845_938_664,
    -0.538_469_310_105_683,
    0.0,
    0.538_469_310_105_683,
    0.906_179_845_938_664,
];
const GL_W: [f64; 5] = [
    0.236_926_885_056_189,
    0.478_628_670_499_366,
    0.568_888_888_888_889,
    0.478_628_670_499_366,
    0.236_926_885_056_189,
];

/// Checks the plate and drive values.
pub fn check(plate: &Plate, drive: &Drive) -> Result<(), MechanicsError> {
    let pos = |name: &'static str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(MechanicsError::NotPositive { name, value: v })
        }
    };
    pos("mass_kg", plate.mass_kg)?;
    pos("stiffness_n_per_m", plate.stiffness_n_per_m)?;
    pos("gap0_m", plate.gap0_m)?;
    pos("clearance_m", plate.clearance_m)?;
    pos("resistance_ohm", drive.resistance_ohm)?;
    if !(plate.damping_n_s_per_m.is_finite() && plate.damping_n_s_per_m >= 0.0) {
        return Err(MechanicsError::NegativeDamping {
            damping_n_s_per_m: plate.damping_n_s_per_m,
        });
    }
    if plate.clearance_m >= plate.gap0_m {
        return Err(MechanicsError::ClearanceNotBelowGap {
            clearance_m: plate.clearance_m,
            gap_m: plate.gap0_m,
        });
    }
    Ok(())
}

/// Where the step response stands between two integration segments.
struct RunState {
    /// Time, s.
    t: f64,
    /// State [lambda (Wb), x (m), v (m/s)].
    y: Vec<f64>,
    mode: Mode,
    /// Switch-off time, s (`max_on_s` until the first contact sets it).
    t_off: f64,
    /// Energy integrals until first contact: [V i, R i^2, F v, c v^2], J.
    acc: [f64; 4],
}

/// Whether the run goes on after a segment.
#[derive(PartialEq)]
enum Flow {
    Continue,
    Done,
}

/// Integrates one segment (voltage on or off, plate free or stuck) from `st` to its end or
/// its first event, appending trace samples and, before the first contact, accumulating the
/// energy integrals by 5-point Gauss-Legendre over each step.
fn integrate_segment(
    sys: &Sys,
    drive: &Drive,
    settings: &TransientSettings,
    on: bool,
    st: &mut RunState,
    out: &mut Transient,
) -> Result<super::ode::OdeOutcome, MechanicsError> {
    let (map, plate) = (sys.map, &sys.p);
    let c = plate.clearance_m;
    let mode = st.mode;
    let volt = if on { drive.supply_voltage_v } else { 0.0 };
    let t_end = if on {
        st.t_off
    } else {
        st.t_off + settings.max_off_s
    };
    let dirs: &[i8] = match mode {
        Mode::Free => &[1, -1],
        Mode::Stuck => &[-1],
    };
    let off_now = !on;
    let mut first_err: Option<MechanicsError> = None;
    let mut next_sample = out.trace.last().map_or(0.0, |s| s.t_s) + settings.sample_dt_s;
    let contacted = out.operating_time_s.is_some();
    let (trace, acc) = (&mut out.trace, &mut st.acc);
    let res = integrate(
        |_, yy, d| sys.rhs(mode, volt, yy, d),
        st.t,
        &st.y,
        t_end,
        &settings.ode,
        |_, yy, ev| match mode {
            Mode::Free => {
                ev[0] = yy[1] - c;
                ev[1] = if off_now { yy[1] - 0.1 * c } else { 1.0 };
            }
            Mode::Stuck => ev[0] = sys.contact_force(yy),
        },
        dirs,
        |dense: &DenseStep, t1: f64| {
            if first_err.is_some() {
                return;
            }
            let r = (|| -> Result<(), MechanicsError> {
                while next_sample < t1 {
                    trace.push(sys.sample(next_sample, volt, &dense.eval(next_sample))?);
                    next_sample += settings.sample_dt_s;
                }
                trace.push(sys.sample(t1, volt, &dense.eval(t1))?);
                if !contacted {
                    let (m, h) = (0.5 * (dense.t0 + t1), 0.5 * (t1 - dense.t0));
                    for q in 0..5 {
                        let yq = dense.eval(m + h * GL_X[q]);
                        let i = sys.current(&yq)?;
                        let f = map.force(plate.gap0_m - yq[1], i)?;
                        let w = GL_W[q] * h;
                        acc[0] += w * volt * i;
                        acc[1] += w * drive.resistance_ohm * i * i;
                        acc[2] += w * f * yq[2];
                        acc[3] += w * plate.damping_n_s_per_m * yq[2] * yq[2];
                    }
                }
                Ok(())
            })();
            if let Err(e) = r {
                first_err = Some(e);
            }
        },
    )?;
    match first_err {
        Some(e) => Err(e),
        None => Ok(res),
    }
}

/// Acts on how a segment ended (`st` at its end): first contact (operating time, energy
/// balance, switch-off time), impact, sticking, release, return, switch-off.
fn segment_ended(
    sys: &Sys,
    drive: &Drive,
    settings: &TransientSettings,
    on: bool,
    event: Option<usize>,
    st: &mut RunState,
    out: &mut Transient,
) -> Result<Flow, MechanicsError> {
    let (map, plate) = (sys.map, &sys.p);
    let c = plate.clearance_m;
    let (t, y) = (st.t, &mut st.y);
    match (st.mode, event) {
        (Mode::Free, Some(0)) => {
            if out.operating_time_s.is_none() {
                out.operating_time_s = Some(t);
                out.impact_velocity_m_per_s = y[2];
                out.energy_to_contact = balance(map, plate, y, &st.acc)?;
                let i_c = sys.current(y)?;
                let l_c = map.flux_linkage(plate.gap0_m - c, i_c.max(1e-6))? / i_c.max(1e-6);
                let hold = settings.hold_s.unwrap_or(8.0 * l_c / drive.resistance_ohm);
                st.t_off = t + hold;
            }
            out.impact_loss_j += 0.5 * plate.mass_kg * y[2] * y[2];
            y[1] = c;
            y[2] = 0.0;
            if sys.contact_force(y) > 0.0 {
                st.mode = Mode::Stuck;
            }
        }
        (Mode::Free, Some(_)) => {
            out.return_time_s = Some(t - st.t_off);
            return Ok(Flow::Done);
        }
        (Mode::Stuck, Some(_)) => {
            if t >= st.t_off && out.release_time_s.is_none() {
                out.release_time_s = Some(t - st.t_off);
            }
            st.mode = Mode::Free;
        }
        (_, None) => {
            if on {
                out.switch_off_s = Some(st.t_off);
                out.current_at_switch_off_a = sys.current(y)?;
            } else {
                return Ok(Flow::Done);
            }
        }
    }
    Ok(Flow::Continue)
}

/// Runs the voltage step, hold and switch-off.
pub fn step_response(
    response: &dyn Response,
    plate: &Plate,
    drive: &Drive,
    settings: &TransientSettings,
) -> Result<Transient, MechanicsError> {
    check(plate, drive)?;
    let magnet = Magnet::new(response, plate.gap0_m - plate.clearance_m);
    let map = &magnet;
    let i_ss = drive.supply_voltage_v / drive.resistance_ohm;
    if i_ss > map.max_current_a() {
        return Err(MechanicsError::Map(format!(
            "steady current {i_ss} A exceeds the map's {} A",
            map.max_current_a()
        )));
    }
    let sys = Sys {
        map,
        p: *plate,
        r: drive.resistance_ohm,
    };
    let mut out = Transient {
        operating_time_s: None,
        impact_velocity_m_per_s: 0.0,
        impact_loss_j: 0.0,
        switch_off_s: None,
        release_time_s: None,
        return_time_s: None,
        current_at_switch_off_a: 0.0,
        energy_to_contact: EnergyBalance::default(),
        accepted_steps: 0,
        rejected_steps: 0,
        clamped_gap_evaluations: 0,
        trace: vec![sys.sample(0.0, 0.0, &[0.0, 0.0, 0.0])?],
    };
    let mut st = RunState {
        t: 0.0,
        y: vec![0.0, 0.0, 0.0],
        mode: Mode::Free,
        t_off: settings.max_on_s,
        acc: [0.0f64; 4],
    };
    for _segment in 0..50 {
        let on = st.t < st.t_off;
        let res = integrate_segment(&sys, drive, settings, on, &mut st, &mut out)?;
        out.accepted_steps += res.accepted_steps;
        out.rejected_steps += res.rejected_steps;
        st.t = res.t;
        st.y = res.y;
        if segment_ended(&sys, drive, settings, on, res.event, &mut st, &mut out)? == Flow::Done {
            break;
        }
    }
    out.clamped_gap_evaluations = map.clamped();
    Ok(out)
}

fn balance(
    map: &Magnet,
    plate: &Plate,
    y: &[f64],
    acc: &[f64; 4],
) -> Result<EnergyBalance, MechanicsError> {
    let g = plate.gap0_m - y[1];
    let i = map.current_from_flux(g, y[0])?;
    let w_mag = map.energy(g, i)?;
    let kin = 0.5 * plate.mass_kg * y[2] * y[2];
    let spr = 0.5 * plate.stiffness_n_per_m * y[1] * y[1];
    let e = EnergyBalance {
        electrical_input_j: acc[0],
        resistive_loss_j: acc[1],
        magnetic_energy_j: w_mag,
        mechanical_work_j: acc[2],
        kinetic_j: kin,
        spring_j: spr,
        damping_loss_j: acc[3],
        electrical_residual_rel: (acc[0] - acc[1] - w_mag - acc[2]) / acc[0],
        mechanical_residual_rel: (acc[2] - kin - spr - acc[3]) / acc[2].abs().max(1e-300),
    };
    Ok(e)
}

/// Static equilibrium analysis against the spring.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Statics {
    /// Smallest current for which no static equilibrium exists before the stop: the plate
    /// snaps through to the carriage, A (`None`: not within the map).
    pub pull_in_current_a: Option<f64>,
    /// Travel at which the last equilibrium disappears (saddle-node), m.
    pub pull_in_travel_m: Option<f64>,
    /// Smallest current that keeps the shaft on the carriage (contact force >= 0), A.
    pub drop_out_current_a: Option<f64>,
}

/// Net force at travel x and current i, N (positive towards the stator).
fn net(map: &Magnet, p: &Plate, x: f64, i: f64) -> Result<f64, MechanicsError> {
    Ok(map.force(p.gap0_m - x, i)? - p.stiffness_n_per_m * x)
}

/// Pull-in and drop-out currents by bisection (the force grows with |i|).
pub fn statics(response: &dyn Response, p: &Plate) -> Result<Statics, MechanicsError> {
    let magnet = Magnet::new(response, p.gap0_m - p.clearance_m);
    let map = &magnet;
    let imax = map.max_current_a();
    let nx = 400;
    let min_net = |i: f64| -> Result<(f64, f64), MechanicsError> {
        let mut best = (f64::INFINITY, 0.0);
        for k in 0..=nx {
            let x = p.clearance_m * k as f64 / nx as f64;
            let f = net(map, p, x, i)?;
            if f < best.0 {
                best = (f, x);
            }
        }
        Ok(best)
    };
    let bisect = |pred: &dyn Fn(f64) -> Result<bool, MechanicsError>| {
        if !pred(imax)? {
            return Ok::<Option<f64>, MechanicsError>(None);
        }
        let (mut a, mut b) = (0.0, imax);
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            if pred(m)? {
                b = m;
            } else {
                a = m;
            }
        }
        Ok(Some(b))
    };
    let pull_in = bisect(&|i| Ok(min_net(i)?.0 > 0.0))?;
    let travel = match pull_in {
        Some(i) => Some(min_net(i * (1.0 - 1e-9))?.1),
        None => None,
    };
    let drop_out = bisect(&|i| Ok(net(map, p, p.clearance_m, i)? >= 0.0))?;
    Ok(Statics {
        pull_in_current_a: pull_in,
        pull_in_travel_m: travel,
        drop_out_current_a: drop_out,
    })
}

/// Response to a sinusoidal coil current i(t) = amplitude sin(2 pi f t) (current-driven, as in
/// the paper's Fig. 12).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SineResponse {
    /// Current frequency f, Hz.
    pub frequency_hz: f64,
    /// Current amplitude, A.
    pub amplitude_a: f64,
    /// Peak-to-peak travel over the analysed periods, m.
    pub peak_to_peak_m: f64,
    /// Fourier amplitude of the travel at the current frequency, m.
    pub amplitude_at_f_m: f64,
    /// Fourier amplitude of the travel at twice the current frequency, m.
    pub amplitude_at_2f_m: f64,
    /// True when the shaft reached the carriage (the run stops there).
    pub reached_contact: bool,
    /// The time series of the run.
    pub trace: Vec<TraceSample>,
}

/// The trace sample of a current-driven run at `t_s` (current `i`, state `y` = travel,
/// velocity; `gap0_m` the rest gap): the voltage undefined (NaN), the flux linkage 0 where
/// the model cannot give it.
fn current_driven_sample(
    map: &Magnet,
    gap0_m: f64,
    t_s: f64,
    i: f64,
    y: &[f64],
) -> Result<TraceSample, MechanicsError> {
    let f = map.force(gap0_m - y[0], i)?;
    Ok(TraceSample {
        t_s,
        voltage_v: f64::NAN,
        current_a: i,
        flux_linkage_wb: map.flux_linkage(gap0_m - y[0], i).unwrap_or(0.0),
        position_m: y[0],
        velocity_m_per_s: y[1],
        force_n: f,
    })
}

/// The travel after the first `period` of `trace`: its peak-to-peak and its Fourier
/// amplitudes at the current's angular frequency `w` and at 2 `w`, m.
fn travel_harmonics(trace: &[TraceSample], period: f64, w: f64) -> (f64, f64, f64) {
    let tail: Vec<&TraceSample> = trace.iter().filter(|s| s.t_s >= period - 1e-12).collect();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut c1, mut s1, mut c2, mut s2) = (0.0, 0.0, 0.0, 0.0);
    let n = tail.len().saturating_sub(1).max(1) as f64;
    for s in tail.iter().skip(1) {
        lo = lo.min(s.position_m);
        hi = hi.max(s.position_m);
        c1 += s.position_m * (w * s.t_s).cos();
        s1 += s.position_m * (w * s.t_s).sin();
        c2 += s.position_m * (2.0 * w * s.t_s).cos();
        s2 += s.position_m * (2.0 * w * s.t_s).sin();
    }
    (
        hi - lo,
        2.0 * (c1 * c1 + s1 * s1).sqrt() / n,
        2.0 * (c2 * c2 + s2 * s2).sqrt() / n,
    )
}

/// Integrates the current-driven plate for `periods` periods from rest and analyses the last
/// `periods - 1`.
pub fn sine_response(
    response: &dyn Response,
    p: &Plate,
    frequency_hz: f64,
    amplitude_a: f64,
    periods: usize,
) -> Result<SineResponse, MechanicsError> {
    if !(frequency_hz > 0.0 && amplitude_a.is_finite() && periods >= 2) {
        return Err(MechanicsError::SineSettings {
            frequency_hz,
            amplitude_a,
            periods,
        });
    }
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    let period = 1.0 / frequency_hz;
    let t_end = periods as f64 * period;
    let n_per = 400usize;
    let dt = period / n_per as f64;
    let mut trace = Vec::new();
    let mut next = 0.0;
    let mut first_err = None;
    let cur = |t: f64| amplitude_a * (w * t).sin();
    let magnet = Magnet::new(response, p.gap0_m - p.clearance_m);
    let map = &magnet;
    let res = integrate(
        |t, y, d| {
            let f = map.force(p.gap0_m - y[0], cur(t))?;
            d[0] = y[1];
            d[1] = (f - p.stiffness_n_per_m * y[0] - p.damping_n_s_per_m * y[1]) / p.mass_kg;
            Ok(())
        },
        0.0,
        &[0.0, 0.0],
        t_end,
        &OdeSettings {
            h_max: dt,
            ..OdeSettings::default()
        },
        |_, y, ev| ev[0] = y[0] - p.clearance_m,
        &[1],
        |st, t1| {
            while next <= t1 + 1e-15 && first_err.is_none() {
                let y = st.eval(next.min(t1));
                match current_driven_sample(map, p.gap0_m, next, cur(next), &y) {
                    Ok(sample) => trace.push(sample),
                    Err(e) => first_err = Some(e),
                }
                next += dt;
            }
        },
    )?;
    if let Some(e) = first_err {
        return Err(e);
    }
    // Voltage is not defined in a current-driven run: store 0 so the struct serialises.
    for s in trace.iter_mut() {
        s.voltage_v = 0.0;
    }
    let (peak_to_peak_m, amplitude_at_f_m, amplitude_at_2f_m) = travel_harmonics(&trace, period, w);
    Ok(SineResponse {
        frequency_hz,
        amplitude_a,
        peak_to_peak_m,
        amplitude_at_f_m,
        amplitude_at_2f_m,
        reached_contact: res.event.is_some(),
        trace,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::response::{MagneticMap, MapInterp};
    use crate::mechanics::analytic::{linspace, ReluctanceModel};

    fn plate() -> Plate {
        Plate {
            mass_kg: 1.0e-3,
            stiffness_n_per_m: 5000.0,
            damping_n_s_per_m: 2.0 * 0.02 * (5000.0f64 * 1e-3).sqrt(),
            gap0_m: 62.4e-6,
            clearance_m: 50e-6,
        }
    }

    fn fine_map() -> MapInterp {
        let m = ReluctanceModel::test_actuator();
        MapInterp::new(&m.map(&linspace(5e-6, 120e-6, 116), &linspace(0.0, 0.3, 61))).unwrap()
    }

    /// A map with force independent of gap and flux linkage L i (constant inductance).
    fn constant_map(force_per_a2: f64, l_h: f64) -> MapInterp {
        let gaps = linspace(1e-6, 200e-6, 5);
        let cur = linspace(0.0, 1.0, 201);
        let mut f = vec![];
        let mut l = vec![];
        for _ in &gaps {
            for i in &cur {
                f.push(force_per_a2 * i * i);
                l.push(l_h * i);
            }
        }
        MapInterp::new(&MagneticMap {
            gaps_m: gaps,
            currents_a: cur,
            force_n: f,
            flux_linkage_wb: l,
        })
        .unwrap()
    }

    #[test]
    fn rl_step_current_follows_exponential() {
        // Zero force: the coil is a pure RL circuit, i = V/R (1 - exp(-t R / L)).
        let (l_h, r, v) = (10e-3, 34.5, 5.0);
        let map = constant_map(0.0, l_h);
        let mut p = plate();
        p.gap0_m = 100e-6;
        let s = TransientSettings {
            max_on_s: 2e-3,
            max_off_s: 1e-4,
            ..Default::default()
        };
        let tr = step_response(
            &map,
            &p,
            &Drive {
                supply_voltage_v: v,
                resistance_ohm: r,
            },
            &s,
        )
        .unwrap();
        assert!(tr.operating_time_s.is_none());
        let mut worst: f64 = 0.0;
        for smp in tr.trace.iter().filter(|s| s.t_s <= 2e-3) {
            let exact = v / r * (1.0 - (-smp.t_s * r / l_h).exp());
            worst = worst.max((smp.current_a - exact).abs());
        }
        assert!(worst < 1e-9 * v / r, "worst {worst}");
    }

    #[test]
    fn constant_force_spring_mass_matches_closed_form_contact_time() {
        // Constant force F0 after the current has risen (tiny inductance): x = F0/k (1 - cos wt)
        // for an undamped plate; contact at x = c when cos(w t) = 1 - c k / F0.
        let l_h = 1e-6;
        let map = constant_map(20.0, l_h);
        let mut p = plate();
        p.damping_n_s_per_m = 0.0;
        let (v, r) = (5.0, 10.0);
        let f0 = 20.0 * (v / r) * (v / r);
        let tr = step_response(
            &map,
            &p,
            &Drive {
                supply_voltage_v: v,
                resistance_ohm: r,
            },
            &TransientSettings::default(),
        )
        .unwrap();
        let w = (p.stiffness_n_per_m / p.mass_kg).sqrt();
        // The force rises as F0 (1 - exp(-t/tau))^2, tau = L/R = 1e-7 s: by Duhamel's integral
        // the response is that of a step delayed by int (1 - (1 - e^(-s/tau))^2) ds = 1.5 tau,
        // up to O((w tau)^2) relative.
        let delay = 1.5 * l_h / r;
        let t_exact = (1.0 - p.clearance_m * p.stiffness_n_per_m / f0).acos() / w + delay;
        let t = tr.operating_time_s.unwrap();
        assert!((t - t_exact).abs() < 1e-9, "{t} vs {t_exact}");
        let v_exact = f0 / (p.stiffness_n_per_m * p.mass_kg).sqrt() * (w * (t_exact - delay)).sin();
        assert!((tr.impact_velocity_m_per_s - v_exact).abs() < 1e-6 * v_exact);
    }

    #[test]
    fn transient_conserves_energy_to_contact() {
        let map = fine_map();
        let tr = step_response(
            &map,
            &plate(),
            &Drive {
                supply_voltage_v: 5.0,
                resistance_ohm: 34.5,
            },
            &TransientSettings::default(),
        )
        .unwrap();
        let e = tr.energy_to_contact;
        assert!(tr.operating_time_s.is_some());
        // Tolerance from the interpolation mismatch between the force and flux tables
        // (measured ~1e-4 on this grid); the mechanical account is exact up to the integrator.
        assert!(e.electrical_residual_rel.abs() < 2e-3, "{e:?}");
        assert!(e.mechanical_residual_rel.abs() < 1e-6, "{e:?}");
        assert!(
            tr.release_time_s.is_some() && tr.return_time_s.is_some(),
            "{:?}",
            tr.release_time_s
        );
    }

    #[test]
    fn pull_in_current_is_where_equilibrium_disappears() {
        let map = fine_map();
        let p = plate();
        let st = statics(&map, &p).unwrap();
        let i = st.pull_in_current_a.unwrap();
        // Just below: an equilibrium exists in [0, c); just above: none.
        let has_eq = |i: f64| {
            (0..=400).any(|k| {
                let x = p.clearance_m * k as f64 / 400.0;
                net(&Magnet::new(&map, 0.0), &p, x, i).unwrap() <= 0.0
            })
        };
        assert!(has_eq(i * 0.999) && !has_eq(i * 1.001));
        let d = st.drop_out_current_a.unwrap();
        assert!(d < i, "drop-out {d} should be below pull-in {i}");
    }

    #[test]
    fn sinusoidal_current_moves_plate_at_twice_the_frequency() {
        let map = fine_map();
        let p = plate();
        let st = statics(&map, &p).unwrap();
        let r = sine_response(&map, &p, 50.0, 0.5 * st.pull_in_current_a.unwrap(), 3).unwrap();
        assert!(!r.reached_contact);
        assert!(r.amplitude_at_2f_m > 20.0 * r.amplitude_at_f_m, "{r:?}");
        // Quasi-static: the travel follows the equilibrium F(g0 - x, i) = k x, from 0 to x_eq at
        // the current's peaks; the free 356 Hz oscillation excited at the start adds a few per
        // cent (and dips the travel slightly below zero: measured -0.15 um of 3.4 um).
        let mut x_eq = 0.0;
        for _ in 0..200 {
            x_eq = map.force(p.gap0_m - x_eq, r.amplitude_a).unwrap().value / p.stiffness_n_per_m;
        }
        assert!(
            (r.peak_to_peak_m / x_eq - 1.0).abs() < 0.1,
            "{} vs {x_eq}",
            r.peak_to_peak_m
        );
    }
}
