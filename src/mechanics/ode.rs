//! An explicit adaptive Runge-Kutta integrator: Dormand-Prince 5(4) (FSAL) with the free
//! 4th-order dense output of Hairer, Norsett & Wanner, *Solving ODEs I* (2nd ed., 1993,
//! Sect. II.5 and II.6, code DOPRI5), PI-free standard step control
//! h_new = h * clamp(0.9 * err^-1/5, 0.2, 5), and event detection: each event function is
//! checked for a sign change over every accepted step and its root is located on the dense
//! output by the Illinois (modified regula falsi) method.

use super::MechanicsError;

/// Integrator settings.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct OdeSettings {
    /// Relative tolerance per component.
    pub rtol: f64,
    /// Absolute tolerance per component (same unit as the component).
    pub atol: f64,
    /// Largest step, s (also the first trial step when larger than the automatic one).
    pub h_max: f64,
    /// Step budget.
    pub max_steps: usize,
}

impl Default for OdeSettings {
    fn default() -> Self {
        OdeSettings {
            rtol: 1e-8,
            atol: 1e-12,
            h_max: f64::INFINITY,
            max_steps: 200_000,
        }
    }
}

/// How an integration ended.
#[derive(Debug, Clone)]
pub struct OdeOutcome {
    /// Final time, s.
    pub t: f64,
    /// Final state.
    pub y: Vec<f64>,
    /// Index of the event that stopped the integration, if any.
    pub event: Option<usize>,
    /// Accepted steps.
    pub accepted_steps: usize,
    /// Rejected steps (error too large; the step was retried smaller).
    pub rejected_steps: usize,
}

const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// 5th-order minus 4th-order weights (error estimate).
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];
/// Dense-output weights (DOPRI5 `contd5`).
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// The dense-output polynomial of one step.
#[derive(Debug, Clone)]
pub struct DenseStep {
    /// Start time of the step, s.
    pub t0: f64,
    /// Step size, s.
    pub h: f64,
    r: [Vec<f64>; 5],
}

impl DenseStep {
    /// The interpolated state at time `t` in [t0, t0 + h].
    pub fn eval(&self, t: f64) -> Vec<f64> {
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        (0..self.r[0].len())
            .map(|i| {
                self.r[0][i]
                    + th * (self.r[1][i]
                        + th1 * (self.r[2][i] + th * (self.r[3][i] + th1 * self.r[4][i])))
            })
            .collect()
    }
}

/// Integrates y' = f(t, y) from `t0` to `t_end`, stopping at the first root of any event
/// function (`events(t, y, out)` writes one value per event; `directions[k]` is +1 for
/// rising, -1 for falling, 0 for either crossing). `on_step` sees every accepted step's dense
/// polynomial and the end of its valid part (the event time on the last step).
#[allow(clippy::too_many_arguments)]
pub fn integrate<F, G, S>(
    mut f: F,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    settings: &OdeSettings,
    mut events: G,
    directions: &[i8],
    mut on_step: S,
) -> Result<OdeOutcome, MechanicsError>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), MechanicsError>,
    G: FnMut(f64, &[f64], &mut [f64]),
    S: FnMut(&DenseStep, f64),
{
    let n = y0.len();
    let ne = directions.len();
    let mut t = t0;
    let mut y = y0.to_vec();
    let mut k: Vec<Vec<f64>> = vec![vec![0.0; n]; 7];
    f(t, &y, &mut k[0])?;
    let mut g_old = vec![0.0; ne];
    events(t, &y, &mut g_old);
    let span = t_end - t0;
    let mut h = initial_step(&y, &k[0], span, settings);
    let (mut acc, mut rej) = (0usize, 0usize);
    let (mut ytmp, mut ynew, mut g_new) = (vec![0.0; n], vec![0.0; n], vec![0.0; ne]);
    while t < t_end {
        if acc + rej >= settings.max_steps {
            return Err(MechanicsError::Integrator(format!(
                "step budget {} exhausted at t = {t:.4e} s",
                settings.max_steps
            )));
        }
        let last = t + h >= t_end;
        if last {
            h = t_end - t;
        }
        stages(&mut f, t, h, &y, &mut k, &mut ytmp, &mut ynew)?;
        let err = error_norm(h, &y, &ynew, &k, settings);
        let fac = match judge_step(err, h, t, span)? {
            Trial::Rejected(next) => {
                h = next;
                rej += 1;
                continue;
            }
            Trial::Accepted(fac) => fac,
        };
        acc += 1;
        let dense = dense_step(t, h, &y, &ynew, &k);
        events(t + h, &ynew, &mut g_new);
        if let Some((e, te)) = first_crossing(&dense, &mut events, directions, &g_old, &g_new) {
            let ye = dense.eval(te);
            on_step(&dense, te);
            return Ok(OdeOutcome {
                t: te,
                y: ye,
                event: Some(e),
                accepted_steps: acc,
                rejected_steps: rej,
            });
        }
        on_step(&dense, t + h);
        t = if last { t_end } else { t + h };
        y.copy_from_slice(&ynew);
        let k6 = k[6].clone();
        k[0].copy_from_slice(&k6);
        g_old.copy_from_slice(&g_new);
        h = (h * fac).min(settings.h_max);
    }
    Ok(OdeOutcome {
        t,
        y,
        event: None,
        accepted_steps: acc,
        rejected_steps: rej,
    })
}

/// The verdict on a trial step.
enum Trial {
    /// Rejected: the next trial step size.
    Rejected(f64),
    /// Accepted: the factor on the next step's size.
    Accepted(f64),
}

/// The verdict on a trial step of size `h` at `t` (of an integration over `span`) with the
/// error norm `err`: a non-finite error shrinks the step 5x, an error above 1 by the
/// controller's factor (at most 1); an error when the step underflows.
fn judge_step(err: f64, h: f64, t: f64, span: f64) -> Result<Trial, MechanicsError> {
    if !err.is_finite() {
        let h = h * 0.2;
        if h < 1e-15 * span.abs() {
            return Err(MechanicsError::Integrator(format!(
                "non-finite error estimate at t = {t:.4e} s"
            )));
        }
        return Ok(Trial::Rejected(h));
    }
    let fac = (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
    if err > 1.0 {
        let h = h * fac.min(1.0);
        if h < 1e-15 * span.abs().max(t.abs()) {
            return Err(MechanicsError::Integrator(format!(
                "step size underflow at t = {t:.4e} s"
            )));
        }
        return Ok(Trial::Rejected(h));
    }
    Ok(Trial::Accepted(fac))
}

/// The first trial step from the scaled derivative `dy` at `y` (Hairer II.4), within
/// `h_max` and the span.
fn initial_step(y: &[f64], dy: &[f64], span: f64, settings: &OdeSettings) -> f64 {
    let sc = |v: f64| settings.atol + settings.rtol * v.abs();
    let d0 = rms(y.iter().map(|v| v / sc(*v)));
    let d1 = rms(dy.iter().zip(y).map(|(d, v)| d / sc(*v)));
    let h = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6 * span
    } else {
        0.01 * d0 / d1
    };
    h.min(settings.h_max)
        .min(span)
        .max(1e-14 * span.abs().max(1e-300))
}

/// Stages 2-7 of the step of size `h` from (t, y), `k[0]` = f(t, y) given: fills `k[1..7]`
/// and writes the 5th-order solution into `ynew` (`ytmp` is scratch).
fn stages<F>(
    f: &mut F,
    t: f64,
    h: f64,
    y: &[f64],
    k: &mut [Vec<f64>],
    ytmp: &mut [f64],
    ynew: &mut [f64],
) -> Result<(), MechanicsError>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), MechanicsError>,
{
    for s in 1..7 {
        for i in 0..y.len() {
            let mut acc_i = y[i];
            for (j, kj) in k.iter().enumerate().take(s) {
                acc_i += h * A[s][j] * kj[i];
            }
            ytmp[i] = acc_i;
        }
        let (_, tail) = k.split_at_mut(s);
        f(t + C[s] * h, ytmp, &mut tail[0])?;
        if s == 6 {
            ynew.copy_from_slice(ytmp);
        }
    }
    Ok(())
}

/// The RMS of the embedded error estimate scaled by atol + rtol max(|y|, |ynew|) (accept
/// the step when <= 1).
fn error_norm(h: f64, y: &[f64], ynew: &[f64], k: &[Vec<f64>], settings: &OdeSettings) -> f64 {
    rms((0..y.len()).map(|i| {
        let e: f64 = (0..7).map(|s| E[s] * k[s][i]).sum::<f64>() * h;
        e / (settings.atol + settings.rtol * y[i].abs().max(ynew[i].abs()))
    }))
}

/// The earliest event whose function changes sign in the wanted direction over the step
/// `dense` (values `g_old` at its start, `g_new` at its end), with its located time.
fn first_crossing<G: FnMut(f64, &[f64], &mut [f64])>(
    dense: &DenseStep,
    events: &mut G,
    directions: &[i8],
    g_old: &[f64],
    g_new: &[f64],
) -> Option<(usize, f64)> {
    let ne = directions.len();
    let (t, t1) = (dense.t0, dense.t0 + dense.h);
    let mut hit: Option<(usize, f64)> = None;
    for e in 0..ne {
        let crosses = match directions[e] {
            1 => g_old[e] < 0.0 && g_new[e] >= 0.0,
            -1 => g_old[e] > 0.0 && g_new[e] <= 0.0,
            _ => (g_old[e] < 0.0 && g_new[e] >= 0.0) || (g_old[e] > 0.0 && g_new[e] <= 0.0),
        };
        if crosses {
            let te = locate(dense, e, ne, events, t, t1, g_old[e], g_new[e]);
            if hit.is_none_or(|(_, th)| te < th) {
                hit = Some((e, te));
            }
        }
    }
    hit
}

fn rms(it: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for v in it {
        s += v * v;
        n += 1;
    }
    (s / n.max(1) as f64).sqrt()
}

fn dense_step(t: f64, h: f64, y: &[f64], ynew: &[f64], k: &[Vec<f64>]) -> DenseStep {
    let n = y.len();
    let mut r: [Vec<f64>; 5] = std::array::from_fn(|_| vec![0.0; n]);
    for i in 0..n {
        let ydiff = ynew[i] - y[i];
        let bspl = h * k[0][i] - ydiff;
        r[0][i] = y[i];
        r[1][i] = ydiff;
        r[2][i] = bspl;
        r[3][i] = ydiff - h * k[6][i] - bspl;
        r[4][i] = h * (0..7).map(|s| D[s] * k[s][i]).sum::<f64>();
    }
    DenseStep { t0: t, h, r }
}

/// Illinois root finding of event `e` on the dense output in [a, b].
#[allow(clippy::too_many_arguments)]
fn locate<G: FnMut(f64, &[f64], &mut [f64])>(
    dense: &DenseStep,
    e: usize,
    ne: usize,
    events: &mut G,
    mut a: f64,
    mut b: f64,
    mut ga: f64,
    mut gb: f64,
) -> f64 {
    let mut g = vec![0.0; ne];
    let mut side = 0i8;
    for _ in 0..100 {
        if (b - a).abs() <= 1e-15 * b.abs().max(1e-300) + 1e-18 {
            break;
        }
        let c = if gb != ga {
            b - gb * (b - a) / (gb - ga)
        } else {
            0.5 * (a + b)
        };
        let c = c.clamp(a, b);
        events(c, &dense.eval(c), &mut g);
        let gc = g[e];
        if gc == 0.0 {
            return c;
        }
        if (gc > 0.0) == (gb > 0.0) {
            b = c;
            gb = gc;
            if side == 1 {
                ga *= 0.5;
            }
            side = 1;
        } else {
            a = c;
            ga = gc;
            if side == -1 {
                gb *= 0.5;
            }
            side = -1;
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_decay_is_integrated_to_tolerance() {
        let s = OdeSettings {
            rtol: 1e-10,
            atol: 1e-14,
            ..Default::default()
        };
        let out = integrate(
            |_, y, d| {
                d[0] = -y[0];
                Ok(())
            },
            0.0,
            &[1.0],
            3.0,
            &s,
            |_, _, _| {},
            &[],
            |_, _| {},
        )
        .unwrap();
        assert!((out.y[0] - (-3.0f64).exp()).abs() < 1e-9);
        assert_eq!(out.t, 3.0);
    }

    #[test]
    fn dense_output_is_fourth_order_accurate_inside_steps() {
        // Harmonic oscillator with few large steps; the interpolant at mid-steps stays close to
        // cos t. Steps scale as tol^(1/5); a 4th-order interpolant's error as h^5, i.e. ~tol.
        let mut worst = Vec::new();
        for rtol in [1e-5, 1e-8] {
            let s = OdeSettings {
                rtol,
                atol: rtol * 1e-3,
                ..Default::default()
            };
            let mut err: f64 = 0.0;
            integrate(
                |_, y, d| {
                    d[0] = y[1];
                    d[1] = -y[0];
                    Ok(())
                },
                0.0,
                &[1.0, 0.0],
                10.0,
                &s,
                |_, _, _| {},
                &[],
                |st, _| {
                    for frac in [0.25, 0.5, 0.75] {
                        let t = st.t0 + frac * st.h;
                        err = err.max((st.eval(t)[0] - t.cos()).abs());
                    }
                },
            )
            .unwrap();
            worst.push(err);
        }
        // Measured: [1.4e-5, 1.2e-8]; the cubic Hermite interpolant alone (no 5th dense term)
        // gives [6.4e-5, 1.8e-7] and fails both checks.
        assert!(worst[0] < 3e-5, "{worst:?}");
        assert!(worst[1] < 5e-8 && worst[1] < worst[0] * 1e-3, "{worst:?}");
    }

    #[test]
    fn event_time_is_located_on_the_dense_output() {
        // Free fall from 1 m: hits the ground at sqrt(2/g).
        let g = 9.81;
        let out = integrate(
            |_, _, d| {
                d[0] = 0.0;
                d[1] = 0.0;
                Ok(())
            },
            0.0,
            &[1.0, 0.0],
            10.0,
            &OdeSettings::default(),
            |_, _, _| {},
            &[],
            |_, _| {},
        )
        .unwrap();
        assert_eq!(out.event, None);
        let out = integrate(
            |_, y, d| {
                d[0] = y[1];
                d[1] = -g;
                Ok(())
            },
            0.0,
            &[1.0, 0.0],
            10.0,
            &OdeSettings::default(),
            |_, y, ev| ev[0] = y[0],
            &[-1],
            |_, _| {},
        )
        .unwrap();
        assert_eq!(out.event, Some(0));
        assert!((out.t - (2.0 / g).sqrt()).abs() < 1e-10, "{}", out.t);
    }
}
