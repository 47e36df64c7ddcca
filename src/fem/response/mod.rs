//! The magnetic response of a design: force on the plate F(g, I) and coil flux linkage
//! lambda(g, I) over gap x current, as one model every stage reads.
//!
//! # What the model is
//! [`MagneticResponse`] is built once per design input (a geometry file and a tolerance) by
//! [`MagneticResponse::build`]: the adapted [`Problem`](super::Problem) (mesh and engine), then
//! the response sampled on it over a [`Domain`] that comes from the file alone. Every command
//! that needs a magnetic number reads it (through the [`Response`] trait), so two commands asked
//! for the same quantity at the same point print the same number.
//!
//! # Interpolation
//! Each sample is a solve on the one mesh; its Newton tangent gives the exact current slopes
//! dF/dI = F'(A)\[dA/dI\] and d lambda/dI (the incremental inductance), so the model is:
//! * in the current, a cubic Hermite interpolant with those slopes of k = F / I^2 and
//!   l = lambda / I (at I = 0 their limits: k(0) = F(e dA/dI) / e^2 at a current e small enough
//!   for every B-H curve to be in its linear start, and l(0) = d lambda/dI). Their slopes at
//!   I = 0+ are not 0: a permeability rising linearly from H = 0 (Rayleigh's law, which the
//!   B-H tables show) gives k = k(0) + c |I| + O(I^2); the slope at 0+ is that of the parabola
//!   through k(0) and the first node's value and slope. F = I^2 k and lambda = I l are even
//!   and odd in I, with F = 0 and lambda = 0 at I = 0 exactly;
//! * in the gap, a not-a-knot cubic spline in x = ln g of u = k^(-1/2) and v = 1/l (and of
//!   their current slopes, the same linear weights): a reluctance circuit R(g) = a + b g gives
//!   F ~ 1/R^2 and lambda ~ 1/R, so u and v are nearly linear in g; when a column holds a
//!   value <= 0 the transform is not used (u = k, v = l).
//!
//! The result is C1 in both variables (C2 in g), exact at the nodes, and its g- and
//! I-derivatives are those of the interpolant ([`Value::d_gap_per_m`], [`Value::d_current_per_a`]).
//!
//! # Error control
//! Nodes start from the points that must be exact ([`Domain::gaps_m`], [`Domain::currents_a`]:
//! rest gap, contact gap, contact and steady currents, I = 0) filled with round values, then
//! intervals are checked: at a round point in the middle third of each current interval (on
//! every gap row) and of each gap interval (on every current column) a direct solve on the
//! same mesh is compared with the interpolant, the measured difference scaled to the interval's
//! worst point (the cubic error shape s^2 (1 - s)^2, peak 1/16 at the midpoint), the interval's
//! estimate the worst over its rows (columns). An interval whose estimate exceeds the
//! interpolation tolerance is split at the checked point (its solves become nodes); a passing
//! interval keeps its estimate. A cell's interpolation bound is [`INTERPOLATION_SAFETY`] (1.5)
//! times the sum of its two intervals' estimates; the bound of a value is the discretisation
//! bound of the solves ([`super::SolveReport::error_bound`]) plus that interpolation bound (0
//! at nodes).
//!
//! Checking every row and column matters: with the checks on four rows and five columns only,
//! 4 of 50 random points on the coarse prototype lay outside their estimate (worst error /
//! estimate 1.74). With every row and column checked and the factor 1.5, the worst error /
//! bound at 50 random points is 0.60 (coarse prototype, the unit test
//! `the_model_is_within_its_interpolation_bound_of_direct_solves_at_random_points`), 0.47 on
//! geometries/prototype.toml and 0.73 on geometries/prototype-calibrated.toml as shipped (the
//! ignored test `the_bundled_models_are_within_their_interpolation_bound_at_random_points`).
//! The checks are solved on the coarse level; a check that becomes a node of a required row is
//! solved again with the fine level (from its converged field), so it carries its own
//! discretisation bound.
//!
//! # Which nodes carry their own discretisation bound
//! On an adapted problem (one with the fine level of [`super::twolevel`]) the two-level bound
//! of a solve costs a fine solve with about four times the unknowns. The rows of the required
//! gaps are solved with it, so every headline at an exact point carries its own bound; the
//! rows inserted between them are solved on the coarse level alone and take the larger of the
//! worst relative bounds (over the currents) of the two required rows that bracket them.
//! Measured on geometries/prototype.toml (13 rows, 3 of them required): the borrowed bound is
//! 1.0-9.0 times the node's own two-level bound, never below it, and the magnetic model takes
//! 6.6 s instead of 22.6 s with every row bounded (the headline numbers and bounds are the
//! same: the worst relative bound lies on a required row). The unit test
//! `a_row_between_bounded_rows_borrows_a_relative_bound_at_or_above_its_own` checks the
//! property on reference.toml. Without a fine level every solve carries its recovered
//! estimate.

mod build;
mod grid;
mod pchip;
mod table;

pub use build::{
    BuildStats, MagneticResponse, ResponseSettings, DEFAULT_INTERPOLATION_SHARE,
    INTERPOLATION_SAFETY,
};
pub use grid::{round_between, Domain};
pub use pchip::{MagneticMap, MapInterp};
pub use table::{CellBound, ResponseTable, TableInterp};

use thiserror::Error;

/// One quantity of the response at one point: its value, derivatives and error bound.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Value {
    /// The value (N for the force, Wb for the flux linkage).
    pub value: f64,
    /// Its derivative in the gap, per m.
    pub d_gap_per_m: f64,
    /// Its derivative in the current, per A.
    pub d_current_per_a: f64,
    /// Bound on |true - value| (discretisation and interpolation), same unit as `value`.
    pub bound: f64,
}

/// Which quantity of the response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Quantity {
    /// Attractive force on the moving body, N (full revolution).
    Force,
    /// Flux linkage of the coils in series, Wb.
    FluxLinkage,
}

/// A request the response cannot answer.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum ResponseError {
    /// A point outside the model's domain (no silent clamping).
    #[error(
        "{what} at gap {gap_um:.4} um, current {current_a} A is outside the magnetic model's \
         domain (gaps {gap_lo_um:.4} to {gap_hi_um:.4} um, |I| <= {current_max_a} A)"
    )]
    OutOfDomain {
        /// The quantity asked for.
        what: &'static str,
        /// Gap asked for, um.
        gap_um: f64,
        /// Current asked for, A.
        current_a: f64,
        /// Smallest gap of the domain, um.
        gap_lo_um: f64,
        /// Largest gap of the domain, um.
        gap_hi_um: f64,
        /// Largest |current| of the domain, A.
        current_max_a: f64,
    },
    /// A non-finite gap, current or flux linkage.
    #[error("non-finite query: gap {gap_m} m, current or flux linkage {x}")]
    NonFinite {
        /// Gap asked for, m.
        gap_m: f64,
        /// Current (A) or flux linkage (Wb) asked for.
        x: f64,
    },
    /// A flux linkage beyond what the largest current of the domain gives at that gap.
    #[error(
        "flux linkage {lambda_wb:.6e} Wb beyond the {max_wb:.6e} Wb of the largest current \
         {current_max_a} A at gap {gap_um:.4} um"
    )]
    FluxBeyond {
        /// Flux linkage asked for, Wb.
        lambda_wb: f64,
        /// Flux linkage at the largest current, Wb.
        max_wb: f64,
        /// The largest current, A.
        current_max_a: f64,
        /// The gap, um.
        gap_um: f64,
    },
    /// A malformed table (read from a file or built by hand).
    #[error("magnetic table: {0}")]
    Table(String),
    /// A direct solve at an exact point failed.
    #[error("direct solve: {0}")]
    Solve(String),
}

/// What the mechanics stage reads of a magnetic response: value, derivatives and bound of the
/// force and of the flux linkage at any (gap, current) of its domain. Implemented by the FEM
/// model ([`MagneticResponse`]), by a plain table ([`MapInterp`], e.g. a `--map` file) and by
/// closed-form models in tests. Negative currents: F(g, -I) = F(g, I), lambda(g, -I) =
/// -lambda(g, I) (no permanent magnets).
pub trait Response: Sync {
    /// Force on the plate at gap `gap_m` (m) and current `current_a` (A), N.
    fn force(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError>;

    /// Flux linkage at gap `gap_m` (m) and current `current_a` (A), Wb.
    fn flux_linkage(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError>;

    /// Gap range of the domain, m.
    fn gap_range_m(&self) -> (f64, f64);

    /// Largest |current| of the domain, A.
    fn max_current_a(&self) -> f64;

    /// The force at an exact point that may lie outside the domain (a headline number asked
    /// for at a current the file does not name): the FEM model answers with a direct solve on
    /// its mesh there; the default is [`Response::force`].
    fn force_at_point(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        self.force(gap_m, current_a)
    }

    /// The worst relative bound of the force and of the flux linkage over the domain
    /// (discretisation plus interpolation), for propagating the model's error through
    /// downstream computations; (0, 0) when the response is exact or carries no bound.
    fn worst_relative_bounds(&self) -> (f64, f64) {
        (0.0, 0.0)
    }

    /// The current giving flux linkage `lambda_wb` at gap `gap_m` (inverse of the monotone
    /// lambda(g, .)), by safeguarded Newton on [-I_max, I_max].
    fn current_from_flux(&self, gap_m: f64, lambda_wb: f64) -> Result<f64, ResponseError> {
        let imax = self.max_current_a();
        if !(lambda_wb.is_finite() && gap_m.is_finite()) {
            return Err(ResponseError::NonFinite {
                gap_m,
                x: lambda_wb,
            });
        }
        let lmax = self.flux_linkage(gap_m, imax)?.value;
        if lambda_wb.abs() > lmax * (1.0 + 1e-9) {
            return Err(ResponseError::FluxBeyond {
                lambda_wb,
                max_wb: lmax,
                current_max_a: imax,
                gap_um: gap_m * 1e6,
            });
        }
        let target = lambda_wb.abs();
        let (mut a, mut b) = (0.0, imax);
        let mut i = imax * target / lmax.max(1e-300);
        for _ in 0..100 {
            let l = self.flux_linkage(gap_m, i)?;
            let r = l.value - target;
            if r.abs() <= 1e-13 * lmax {
                break;
            }
            if r > 0.0 {
                b = i;
            } else {
                a = i;
            }
            let dl = l.d_current_per_a;
            let step = if dl > 0.0 { i - r / dl } else { f64::NAN };
            i = if step > a && step < b {
                step
            } else {
                0.5 * (a + b)
            };
            if b - a < 1e-15 * imax {
                break;
            }
        }
        Ok(i.copysign(lambda_wb))
    }

    /// Magnetic co-energy W'(g, I) = integral of lambda(g, I') dI' from 0 to |I|, J (5-point
    /// Gauss-Legendre on 8 equal pieces of [0, |I|]).
    fn coenergy(&self, gap_m: f64, current_a: f64) -> Result<f64, ResponseError> {
        let ia = current_a.abs();
        let pieces = 8;
        let h = ia / pieces as f64;
        let mut s = 0.0;
        for p in 0..pieces {
            let m = (p as f64 + 0.5) * h;
            for q in 0..5 {
                s += GL_W[q] * 0.5 * h * self.flux_linkage(gap_m, m + 0.5 * h * GL_X[q])?.value;
            }
        }
        Ok(s)
    }

    /// Stored magnetic energy W = lambda I - W', J.
    fn energy(&self, gap_m: f64, current_a: f64) -> Result<f64, ResponseError> {
        Ok(self.flux_linkage(gap_m, current_a)?.value * current_a
            - self.coenergy(gap_m, current_a)?)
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

/// A response with its force and flux linkage scaled by (1 + `force_rel`) and (1 +
/// `flux_rel`) everywhere: re-running a computation on the four sign combinations of the
/// model's worst relative bounds ([`Response::worst_relative_bounds`]) gives the spread its
/// result inherits from the magnetic model's error.
pub struct Scaled<'a> {
    /// The response scaled.
    pub inner: &'a dyn Response,
    /// Relative change of the force.
    pub force_rel: f64,
    /// Relative change of the flux linkage.
    pub flux_rel: f64,
}

fn scale(v: Value, s: f64) -> Value {
    Value {
        value: v.value * s,
        d_gap_per_m: v.d_gap_per_m * s,
        d_current_per_a: v.d_current_per_a * s,
        bound: v.bound * s.abs(),
    }
}

impl Response for Scaled<'_> {
    fn force(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        Ok(scale(
            self.inner.force(gap_m, current_a)?,
            1.0 + self.force_rel,
        ))
    }
    fn flux_linkage(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        Ok(scale(
            self.inner.flux_linkage(gap_m, current_a)?,
            1.0 + self.flux_rel,
        ))
    }
    fn gap_range_m(&self) -> (f64, f64) {
        self.inner.gap_range_m()
    }
    fn max_current_a(&self) -> f64 {
        self.inner.max_current_a()
    }
    fn force_at_point(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        Ok(scale(
            self.inner.force_at_point(gap_m, current_a)?,
            1.0 + self.force_rel,
        ))
    }
}
