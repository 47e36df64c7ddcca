//! Forward-mode derivatives for the cell integrands of [`super`]: a number type generic code
//! runs on, either `f64` (values) or [`Dual`] (a value and its partial derivatives with
//! respect to the six coordinates of a triangle's vertices, or the six nodal values of a P2
//! cell). The material law enters through [`Scalar::lift`]: a function of the flux density
//! whose value and gradient with respect to B the caller gives (the energy density, H or the
//! tangent reluctivity), so no derivative of |B| (singular at B = 0) is ever formed.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Number of partial derivatives carried by [`Dual`].
pub const N: usize = 6;

/// The arithmetic the cell integrands need.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + Add<f64, Output = Self>
{
    /// A constant.
    fn cst(x: f64) -> Self;
    /// The value.
    fn val(self) -> f64;
    /// g(B) for a function g of the flux density `b` with value `g` and gradient `dg` (with
    /// respect to B_r, B_z) at the value of `b`: the chain rule through B.
    fn lift(b: [Self; 2], g: f64, dg: [f64; 2]) -> Self;
}

impl Scalar for f64 {
    #[inline]
    fn cst(x: f64) -> Self {
        x
    }
    #[inline]
    fn val(self) -> f64 {
        self
    }
    #[inline]
    fn lift(_b: [Self; 2], g: f64, _dg: [f64; 2]) -> Self {
        g
    }
}

/// A value with its partial derivatives with respect to [`N`] inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual {
    /// The value.
    pub v: f64,
    /// The partial derivatives.
    pub d: [f64; N],
}

impl Dual {
    /// The input number `k` (partial 1 with respect to itself) with value `v`.
    pub fn var(v: f64, k: usize) -> Dual {
        let mut d = [0.0; N];
        d[k] = 1.0;
        Dual { v, d }
    }
}

impl Scalar for Dual {
    #[inline]
    fn cst(x: f64) -> Self {
        Dual { v: x, d: [0.0; N] }
    }
    #[inline]
    fn val(self) -> f64 {
        self.v
    }
    #[inline]
    fn lift(b: [Self; 2], g: f64, dg: [f64; 2]) -> Self {
        let mut d = [0.0; N];
        for k in 0..N {
            d[k] = dg[0] * b[0].d[k] + dg[1] * b[1].d[k];
        }
        Dual { v: g, d }
    }
}

impl Add for Dual {
    type Output = Dual;
    #[inline]
    fn add(self, o: Dual) -> Dual {
        let mut d = self.d;
        for k in 0..N {
            d[k] += o.d[k];
        }
        Dual { v: self.v + o.v, d }
    }
}

impl Sub for Dual {
    type Output = Dual;
    #[inline]
    fn sub(self, o: Dual) -> Dual {
        let mut d = self.d;
        for k in 0..N {
            d[k] -= o.d[k];
        }
        Dual { v: self.v - o.v, d }
    }
}

impl Mul for Dual {
    type Output = Dual;
    #[inline]
    fn mul(self, o: Dual) -> Dual {
        let mut d = [0.0; N];
        for k in 0..N {
            d[k] = self.d[k] * o.v + self.v * o.d[k];
        }
        Dual { v: self.v * o.v, d }
    }
}

impl Div for Dual {
    type Output = Dual;
    #[inline]
    fn div(self, o: Dual) -> Dual {
        let inv = 1.0 / o.v;
        let q = self.v * inv;
        let mut d = [0.0; N];
        for k in 0..N {
            d[k] = (self.d[k] - q * o.d[k]) * inv;
        }
        Dual { v: q, d }
    }
}

impl Neg for Dual {
    type Output = Dual;
    #[inline]
    fn neg(self) -> Dual {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x = -*x;
        }
        Dual { v: -self.v, d }
    }
}

impl Mul<f64> for Dual {
    type Output = Dual;
    #[inline]
    fn mul(self, s: f64) -> Dual {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x *= s;
        }
        Dual { v: self.v * s, d }
    }
}

impl Add<f64> for Dual {
    type Output = Dual;
    #[inline]
    fn add(self, s: f64) -> Dual {
        Dual {
            v: self.v + s,
            d: self.d,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_arithmetic_gives_the_partials_of_a_rational_function() {
        // f(x, y) = (x y + 2) / (x - y) at (3, 1): df/dx = (y (x - y) - (x y + 2)) / (x - y)^2
        let (x, y) = (Dual::var(3.0, 0), Dual::var(1.0, 1));
        let f = (x * y + 2.0) / (x - y);
        assert!((f.v - 2.5).abs() < 1e-15);
        assert!((f.d[0] - (1.0 * 2.0 - 5.0) / 4.0).abs() < 1e-15);
        assert!((f.d[1] - (3.0 * 2.0 + 5.0) / 4.0).abs() < 1e-15);
        let g = -(f * 2.0) + Dual::cst(1.0);
        assert!((g.d[0] + 2.0 * f.d[0]).abs() < 1e-15);
    }
}
