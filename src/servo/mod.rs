//! Dual-stage servo evaluator (paper Sections 2 and 4.2): from the carriage's first mode
//! (f1, damping) to stability margins, the secondary actuator's stroke, the NRPE and the VCM
//! current penalty, as one serialisable [`ServoEvaluation`].
//!
//! Entry points: [`evaluate()`] (pure: [`ServoConfig`] -> [`ServoEvaluation`]), [`mod@summary`]
//! (what `stiffact servo --json` prints) and [`validation_cases`]. This module computes only;
//! `crate::report::servo_files::write_outputs` writes an evaluation as JSON, CSV, PNG and SVG.
//!
//! Layers:
//! - [`tf`]: SISO transfer functions as cascades of <= 2nd-order sections or modal sums,
//!   evaluated exactly at `s = j omega` (rad/s), no high-order polynomials;
//! - [`ss`]: state space in scaled time `tau = omega0 t` (`omega0` = 2 pi 10 kHz, so matrix
//!   entries stay O(1) from 10 Hz to 20 kHz), block interconnection, closed-loop poles
//!   (eigenvalues of the closed-loop `A`, Schur), exact white-noise RMS through the Gramian
//!   (`A P + P A^T + B B^T = 0`, Bartels-Stewart on the complex Schur form);
//! - [`quad`]: adaptive Simpson of `|G(j omega)|^2` on log-frequency, the independent check of
//!   the Gramian (agreement 5e-12 relative on the paper's `y_m/d`);
//! - [`margins`]: every gain and phase crossover, refined by bisection on log-frequency, with
//!   the closed-loop stability verdict attached ([`margins::LoopMargins`]);
//! - [`models`]: P_v (Eqs. 2-3), P_m (Eqs. 4-5), C_v and C_N (Eqs. 6-8), C_m (Eq. 9),
//!   C_SAS (Eq. 11, corrected numerator by default);
//! - [`loops`]: the dual-stage loop of Eq. 1 (`L = (1 + K C_m) C_v P_v + C_m P_m`, `K = 1`
//!   by default) and the SAS of Fig. 16 (`L = C_SAS P_m`);
//! - [`spectrum`]: carriage-vibration spectra (model or CSV) for Tables 5, 6;
//! - [`evaluate()`], [`mod@summary`], [`validation`].
//!
//! Noise conventions: `||G||_2^2 = (1/2 pi) int |G(j w)|^2 dw`; a signal driven by white noise
//! of one-sided PSD `S0` (unit^2/Hz) through `G` has variance `S0/2 ||G||_2^2`; 3 sigma is three
//! times its square root. Findings about misprints and unstated constants:
//! `validation/servo.md`.

pub mod evaluate;
pub mod loops;
pub mod margins;
pub mod models;
pub mod quad;
pub mod spectrum;
pub mod ss;
pub mod summary;
pub mod tf;
pub mod validation;

pub use validation::{known_differences, validation_cases};

use thiserror::Error;

pub use evaluate::{evaluate, ServoConfig, ServoEvaluation};
pub use summary::{summary, ServoSummary};

/// Typed errors of the `servo` stage.
#[derive(Debug, Error)]
pub enum ServoError {
    /// The dual-stage sweep has no f1 value.
    #[error("f1 sweep is empty")]
    EmptySweep,
    /// A frequency grid `[lo, hi]` (Hz) with `points_per_decade` outside what the evaluator
    /// accepts: finite lo < hi and 10..=100000 points per decade.
    #[error(
        "{name}: need finite lo < hi and 10..100000 points per decade, got [{lo_hz}, {hi_hz}], \
         {points_per_decade}"
    )]
    Grid {
        /// The grid's name (`bode_grid_hz` or `margin_grid_hz`).
        name: String,
        /// Lower end, Hz.
        lo_hz: f64,
        /// Upper end, Hz.
        hi_hz: f64,
        /// Points per decade asked for.
        points_per_decade: usize,
    },
    /// A configuration value out of its range.
    #[error("invalid parameter {name} = {value}: {problem}")]
    InvalidParameter {
        /// The parameter's name as in the configuration.
        name: String,
        /// The value given.
        value: f64,
        /// What is wrong and what is accepted.
        problem: String,
    },
    /// A system that cannot be built or connected (time scales differ, a singular algebraic loop).
    #[error("invalid model: {0}")]
    Model(String),
    /// A carriage-vibration spectrum file that cannot be read or is malformed.
    #[error("carriage-vibration spectrum {path} (line {line}): {problem}")]
    Csv {
        /// The file.
        path: String,
        /// Line number (1-based; 0 for a problem of the whole table).
        line: usize,
        /// What is wrong.
        problem: String,
    },
    /// A numerical step failed (a singular jwI - A, a Schur iteration, a non-finite response).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// A closed loop that must be stable is not.
    #[error("{what}: system is unstable (pole at {pole_re:.4e} {pole_im:+.4e}j rad/s)")]
    Unstable {
        /// Which loop.
        what: String,
        /// Real part of the rightmost pole, rad/s.
        pole_re: f64,
        /// Imaginary part of that pole, rad/s.
        pole_im: f64,
    },
}
