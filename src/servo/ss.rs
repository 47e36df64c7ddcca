//! Continuous-time state space in scaled time, interconnection of blocks, poles, and exact
//! white-noise RMS through the controllability Gramian (Lyapunov equation).
//!
//! Scaling: a system is stored as `(A, B, C, D)` in scaled time `tau = omega0 t`, i.e. its
//! transfer function is `G(s) = C (p I - A)^-1 B + D` with `p = s / omega0`. Poles in rad/s
//! are `omega0 * eig(A)`.
//!
//! H2 norm: for stable `A` and `D = 0`, `||G||_2^2 = (1/2 pi) int_{-inf}^{inf} |G(j w)|^2 dw
//! = omega0 * C P C^T` with `A P + P A^T + B B^T = 0`. A signal driven by white noise of
//! one-sided PSD `S0` (unit^2/Hz) through `G` has variance `S0 / 2 * ||G||_2^2`.
//!
//! The Lyapunov equation is solved by Bartels-Stewart on the complex Schur form
//! `A = Q T Q^H` (nalgebra), column by column of the triangular Sylvester equation.

use super::ServoError;
use nalgebra::{Complex, DMatrix, DVector};
use num_complex::Complex64;

/// A (MIMO) state-space system in scaled time; see the module docs.
#[derive(Debug, Clone)]
pub struct StateSpace {
    /// State matrix (scaled time).
    pub a: DMatrix<f64>,
    /// Input matrix.
    pub b: DMatrix<f64>,
    /// Output matrix.
    pub c: DMatrix<f64>,
    /// Feedthrough matrix.
    pub d: DMatrix<f64>,
    /// Time scale, rad/s.
    pub omega0: f64,
}

impl StateSpace {
    /// A static SISO gain (no states).
    pub fn static_gain(k: f64, omega0: f64) -> Self {
        StateSpace {
            a: DMatrix::zeros(0, 0),
            b: DMatrix::zeros(0, 1),
            c: DMatrix::zeros(1, 0),
            d: DMatrix::from_element(1, 1, k),
            omega0,
        }
    }

    /// A SISO system from row-major `a` (n x n), `b` (n), `c` (n) and `d`.
    pub fn siso(a: Vec<f64>, b: Vec<f64>, c: Vec<f64>, d: f64, omega0: f64) -> Self {
        let n = b.len();
        StateSpace {
            a: DMatrix::from_row_slice(n, n, &a),
            b: DMatrix::from_column_slice(n, 1, &b),
            c: DMatrix::from_row_slice(1, n, &c),
            d: DMatrix::from_element(1, 1, d),
            omega0,
        }
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }

    fn same_scale(&self, other: &StateSpace) -> Result<(), ServoError> {
        if (self.omega0 - other.omega0).abs() > 1e-12 * self.omega0.abs() {
            return Err(ServoError::Model(format!(
                "time scales differ: {} vs {} rad/s",
                self.omega0, other.omega0
            )));
        }
        Ok(())
    }

    /// `other` after `self` (output of `self` drives `other`); SISO.
    pub fn series(&self, other: &StateSpace) -> Result<StateSpace, ServoError> {
        self.same_scale(other)?;
        let (n1, n2) = (self.n_states(), other.n_states());
        let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, n1), (n2, n2)).copy_from(&other.a);
        a.view_mut((n1, 0), (n2, n1))
            .copy_from(&(&other.b * &self.c));
        let mut b = DMatrix::zeros(n1 + n2, self.b.ncols());
        b.view_mut((0, 0), (n1, self.b.ncols())).copy_from(&self.b);
        b.view_mut((n1, 0), (n2, self.b.ncols()))
            .copy_from(&(&other.b * &self.d));
        let mut c = DMatrix::zeros(other.c.nrows(), n1 + n2);
        c.view_mut((0, 0), (other.c.nrows(), n1))
            .copy_from(&(&other.d * &self.c));
        c.view_mut((0, n1), (other.c.nrows(), n2))
            .copy_from(&other.c);
        Ok(StateSpace {
            a,
            b,
            c,
            d: &other.d * &self.d,
            omega0: self.omega0,
        })
    }

    /// Sum of two SISO systems driven by the same input.
    pub fn parallel(&self, other: &StateSpace) -> Result<StateSpace, ServoError> {
        self.same_scale(other)?;
        let (n1, n2) = (self.n_states(), other.n_states());
        let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, n1), (n2, n2)).copy_from(&other.a);
        let mut b = DMatrix::zeros(n1 + n2, 1);
        b.view_mut((0, 0), (n1, 1)).copy_from(&self.b);
        b.view_mut((n1, 0), (n2, 1)).copy_from(&other.b);
        let mut c = DMatrix::zeros(1, n1 + n2);
        c.view_mut((0, 0), (1, n1)).copy_from(&self.c);
        c.view_mut((0, n1), (1, n2)).copy_from(&other.c);
        Ok(StateSpace {
            a,
            b,
            c,
            d: &self.d + &other.d,
            omega0: self.omega0,
        })
    }

    /// Negative feedback of two SISO systems: `y = G (u - H y)`, i.e. `G / (1 + G H)`.
    pub fn feedback(&self, h: &StateSpace) -> Result<StateSpace, ServoError> {
        let mut ic = Interconnection::new(vec![self.clone(), h.clone()], 1);
        ic.feed(0, &[(Signal::Exogenous(0), 1.0), (Signal::Block(1), -1.0)]);
        ic.feed(1, &[(Signal::Block(0), 1.0)]);
        ic.output(&[(Signal::Block(0), 1.0)]);
        ic.build()
    }

    /// Frequency response from input `input` to output `output` at `omega` (rad/s).
    pub fn response(
        &self,
        omega: f64,
        output: usize,
        input: usize,
    ) -> Result<Complex64, ServoError> {
        let n = self.n_states();
        let d = self.d[(output, input)];
        if n == 0 {
            return Ok(Complex64::new(d, 0.0));
        }
        let p = Complex::new(0.0, omega / self.omega0);
        let m = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
            let diag = if i == j { p } else { Complex::new(0.0, 0.0) };
            diag - Complex::new(self.a[(i, j)], 0.0)
        });
        let rhs = DVector::<Complex<f64>>::from_fn(n, |i, _| Complex::new(self.b[(i, input)], 0.0));
        let x = m.lu().solve(&rhs).ok_or_else(|| {
            ServoError::Numerical(format!("singular (jwI - A) at omega = {omega} rad/s"))
        })?;
        let y: Complex<f64> = (0..n).map(|i| x[i] * self.c[(output, i)]).sum();
        Ok(y + d)
    }

    /// Poles in rad/s (eigenvalues of `A` times `omega0`).
    pub fn poles(&self) -> Result<Vec<Complex64>, ServoError> {
        let n = self.n_states();
        if n == 0 {
            return Ok(vec![]);
        }
        let schur = nalgebra::linalg::Schur::try_new(self.a.clone(), 1e-14, 100 * n)
            .ok_or_else(|| ServoError::Numerical("real Schur iteration did not converge".into()))?;
        Ok(schur
            .complex_eigenvalues()
            .iter()
            .map(|z| Complex64::new(z.re * self.omega0, z.im * self.omega0))
            .collect())
    }

    /// Controllability Gramian `P` of input `input`: `A P + P A^T + b b^T = 0` (scaled time).
    /// Fails if `A` is not Hurwitz.
    pub fn gramian(&self, input: usize) -> Result<DMatrix<f64>, ServoError> {
        let n = self.n_states();
        let ac = self.a.map(|v| Complex::new(v, 0.0));
        let schur =
            nalgebra::linalg::Schur::try_new(ac, 1e-14, 100 * n.max(1)).ok_or_else(|| {
                ServoError::Numerical("complex Schur iteration did not converge".into())
            })?;
        let (q, t) = schur.unpack();
        for i in 0..n {
            if t[(i, i)].re >= 0.0 {
                return Err(ServoError::Unstable {
                    what: "Gramian".into(),
                    pole_re: t[(i, i)].re * self.omega0,
                    pole_im: t[(i, i)].im * self.omega0,
                });
            }
        }
        let bc = self.b.column(input).map(|v| Complex::new(v, 0.0));
        let qb = q.adjoint() * bc;
        // F = -Q^H b b^T Q = -(Q^H b)(Q^H b)^H.
        let f = -(&qb * qb.adjoint());
        let x = triangular_lyapunov(&t, &f)?;
        let p = &q * x * q.adjoint();
        Ok(p.map(|z| z.re))
    }

    /// `||G_{output,input}||_2^2 = (1/2 pi) int |G(jw)|^2 dw` in (output/input)^2 rad/s; needs
    /// `D = 0` for that pair and a Hurwitz `A`.
    pub fn h2_norm_squared(&self, output: usize, input: usize) -> Result<f64, ServoError> {
        if self.d[(output, input)] != 0.0 {
            return Err(ServoError::Numerical(format!(
                "H2 norm is infinite: direct feed-through {} from input {input} to output {output}",
                self.d[(output, input)]
            )));
        }
        if self.n_states() == 0 {
            return Ok(0.0);
        }
        let p = self.gramian(input)?;
        let c = self.c.row(output);
        let v = (c * &p * c.transpose())[(0, 0)];
        Ok(v.max(0.0) * self.omega0)
    }
}

/// Solves `T X + X T^H = F` for upper-triangular complex `T` (Bartels-Stewart back substitution).
fn triangular_lyapunov(
    t: &DMatrix<Complex<f64>>,
    f: &DMatrix<Complex<f64>>,
) -> Result<DMatrix<Complex<f64>>, ServoError> {
    let n = t.nrows();
    let mut x = DMatrix::<Complex<f64>>::zeros(n, n);
    for j in (0..n).rev() {
        let mut rhs: DVector<Complex<f64>> = f.column(j).into_owned();
        for k in (j + 1)..n {
            let c = t[(j, k)].conj();
            rhs -= x.column(k) * c;
        }
        let shift = t[(j, j)].conj();
        // Back substitution with (T + shift I), upper triangular.
        for i in (0..n).rev() {
            let mut acc = rhs[i];
            for k in (i + 1)..n {
                acc -= t[(i, k)] * x[(k, j)];
            }
            let diag = t[(i, i)] + shift;
            if diag.norm() < 1e-300 {
                return Err(ServoError::Numerical(
                    "Lyapunov equation singular (eigenvalues symmetric about the imaginary axis)"
                        .into(),
                ));
            }
            x[(i, j)] = acc / diag;
        }
    }
    Ok(x)
}

/// Signals of an [`Interconnection`]: a block's output or an exogenous input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Signal {
    /// The output of block k.
    Block(usize),
    /// Exogenous input k.
    Exogenous(usize),
}

/// Interconnection of SISO blocks: each block input is a linear combination of block outputs
/// and exogenous inputs; each system output likewise (MATLAB's `connect`).
#[derive(Debug, Clone)]
pub struct Interconnection {
    blocks: Vec<StateSpace>,
    n_exogenous: usize,
    inputs: Vec<Vec<(Signal, f64)>>,
    outputs: Vec<Vec<(Signal, f64)>>,
}

impl Interconnection {
    /// The blocks with `n_exogenous` exogenous inputs, nothing connected yet.
    pub fn new(blocks: Vec<StateSpace>, n_exogenous: usize) -> Self {
        let n = blocks.len();
        Interconnection {
            blocks,
            n_exogenous,
            inputs: vec![vec![]; n],
            outputs: vec![],
        }
    }

    /// Sets the input of block `block` to `sum(gain * signal)`.
    pub fn feed(&mut self, block: usize, terms: &[(Signal, f64)]) {
        self.inputs[block] = terms.to_vec();
    }

    /// Adds a system output `sum(gain * signal)`; returns its index.
    pub fn output(&mut self, terms: &[(Signal, f64)]) -> usize {
        self.outputs.push(terms.to_vec());
        self.outputs.len() - 1
    }

    fn matrix(&self, rows: &[Vec<(Signal, f64)>]) -> (DMatrix<f64>, DMatrix<f64>) {
        let nb = self.blocks.len();
        let mut m = DMatrix::zeros(rows.len(), nb);
        let mut n = DMatrix::zeros(rows.len(), self.n_exogenous);
        for (r, terms) in rows.iter().enumerate() {
            for &(sig, g) in terms {
                match sig {
                    Signal::Block(j) => m[(r, j)] += g,
                    Signal::Exogenous(k) => n[(r, k)] += g,
                }
            }
        }
        (m, n)
    }

    /// The closed-loop system from the exogenous inputs to the declared outputs.
    pub fn build(&self) -> Result<StateSpace, ServoError> {
        let omega0 = self.blocks.first().map_or(1.0, |b| b.omega0);
        let sizes: Vec<usize> = self.blocks.iter().map(StateSpace::n_states).collect();
        let nx: usize = sizes.iter().sum();
        let nb = self.blocks.len();
        let (mut a, mut b, mut c, mut d) = (
            DMatrix::zeros(nx, nx),
            DMatrix::zeros(nx, nb),
            DMatrix::zeros(nb, nx),
            DMatrix::zeros(nb, nb),
        );
        let mut off = 0;
        for (i, blk) in self.blocks.iter().enumerate() {
            blk.same_scale(&self.blocks[0])?;
            let k = sizes[i];
            a.view_mut((off, off), (k, k)).copy_from(&blk.a);
            b.view_mut((off, i), (k, 1)).copy_from(&blk.b);
            c.view_mut((i, off), (1, k)).copy_from(&blk.c);
            d[(i, i)] = blk.d[(0, 0)];
            off += k;
        }
        for (idx, terms) in self.inputs.iter().enumerate() {
            if terms
                .iter()
                .any(|(s, _)| matches!(s, Signal::Block(j) if *j >= nb))
                || terms
                    .iter()
                    .any(|(s, _)| matches!(s, Signal::Exogenous(k) if *k >= self.n_exogenous))
            {
                return Err(ServoError::Model(format!(
                    "block {idx} fed by an unknown signal"
                )));
            }
        }
        let (m, n) = self.matrix(&self.inputs);
        let (p, q) = self.matrix(&self.outputs);
        // y = C x + D u, u = M y + N w  =>  y = E (C x + D N w), E = (I - D M)^-1.
        let e = (DMatrix::identity(nb, nb) - &d * &m)
            .try_inverse()
            .ok_or_else(|| ServoError::Model("algebraic loop is singular".into()))?;
        let ec = &e * &c;
        let edn = &e * &d * &n;
        Ok(StateSpace {
            a: &a + &b * &m * &ec,
            b: &b * (&m * &edn + &n),
            c: &p * &ec,
            d: &p * &edn + &q,
            omega0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::servo::tf::{ModeTerm, Section, Tf};
    use std::f64::consts::PI;

    #[test]
    fn first_order_lowpass_h2_is_half() {
        // G = 1/(s+1): ||G||_2^2 = 1/2.
        let g = Tf::Cascade {
            gain: 1.0,
            sections: vec![Section::first_order(0.0, 1.0, 1.0, 1.0)],
        };
        for w0 in [1.0, 10.0, 1.0e4] {
            let ss = g.to_state_space(w0).expect("ss");
            let h2 = ss.h2_norm_squared(0, 0).expect("h2");
            assert!((h2 - 0.5).abs() < 1e-12, "w0 = {w0}: {h2}");
        }
    }

    #[test]
    fn second_order_mode_h2_matches_closed_form() {
        // G = 1/(s^2 + 2 zeta w s + w^2): ||G||_2^2 = 1 / (4 zeta w^3).
        for (f, zeta) in [(90.0, 0.5), (930.0, 0.02), (2.0e4, 0.01)] {
            let w = 2.0 * PI * f;
            let g = Tf::Modal {
                modes: vec![ModeTerm {
                    omega: w,
                    zeta,
                    residue: 1.0,
                }],
            };
            let ss = g.to_state_space(2.0 * PI * 1.0e4).expect("ss");
            let h2 = ss.h2_norm_squared(0, 0).expect("h2");
            let exact = 1.0 / (4.0 * zeta * w.powi(3));
            assert!((h2 / exact - 1.0).abs() < 1e-10, "{f} Hz: {h2} vs {exact}");
        }
    }

    #[test]
    fn unstable_system_has_no_h2_norm() {
        let g = Tf::Cascade {
            gain: 1.0,
            sections: vec![Section::first_order(0.0, 1.0, 1.0, -1.0)],
        };
        let ss = g.to_state_space(1.0).expect("ss");
        assert!(matches!(
            ss.h2_norm_squared(0, 0),
            Err(ServoError::Unstable { .. })
        ));
    }

    #[test]
    fn feedback_of_two_lags_matches_closed_form() {
        // G = 1/(s+1), H = 2/(s+3): G/(1+GH) = (s+3)/((s+1)(s+3)+2) = (s+3)/(s^2+4s+5).
        let g = Tf::Cascade {
            gain: 1.0,
            sections: vec![Section::first_order(0.0, 1.0, 1.0, 1.0)],
        };
        let h = Tf::Cascade {
            gain: 2.0,
            sections: vec![Section::first_order(0.0, 1.0, 1.0, 3.0)],
        };
        let w0 = 7.0;
        let cl = g
            .to_state_space(w0)
            .and_then(|g| g.feedback(&h.to_state_space(w0)?))
            .expect("feedback");
        for w in [0.1, 1.0, 10.0] {
            let s = Complex64::new(0.0, w);
            let exact = (s + 3.0) / (s * s + 4.0 * s + 5.0);
            assert!((cl.response(w, 0, 0).expect("resp") - exact).norm() < 1e-12);
        }
        let mut poles = cl.poles().expect("poles");
        poles.sort_by(|a, b| a.im.total_cmp(&b.im));
        assert!((poles[0] - Complex64::new(-2.0, -1.0)).norm() < 1e-10);
        assert!((poles[1] - Complex64::new(-2.0, 1.0)).norm() < 1e-10);
    }

    #[test]
    fn unity_feedback_of_integrator_gives_first_order_closed_loop() {
        // L = 10/s, T = 10/(s+10): pole at -10 rad/s.
        let l = Tf::Cascade {
            gain: 10.0,
            sections: vec![Section::first_order(0.0, 1.0, 1.0, 0.0)],
        };
        let mut ic = Interconnection::new(vec![l.to_state_space(3.0).expect("ss")], 1);
        ic.feed(0, &[(Signal::Exogenous(0), 1.0), (Signal::Block(0), -1.0)]);
        ic.output(&[(Signal::Block(0), 1.0)]);
        let cl = ic.build().expect("build");
        let poles = cl.poles().expect("poles");
        assert_eq!(poles.len(), 1);
        assert!((poles[0].re + 10.0).abs() < 1e-12 && poles[0].im.abs() < 1e-12);
        let t = cl.response(10.0, 0, 0).expect("resp");
        assert!((t - Complex64::new(10.0, 0.0) / Complex64::new(10.0, 10.0)).norm() < 1e-12);
    }
}
