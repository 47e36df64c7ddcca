//! A small 3-D frame finite-element model: two-node Timoshenko beams (12 dof per element:
//! u_x, u_y, u_z, theta_x, theta_y, theta_z at each node), nodes either free, clamped, or
//! rigidly linked to one master node (the spring's hub), condensed to the master's 6x6
//! stiffness matrix.
//!
//! Element: the classical Timoshenko beam stiffness (Przemieniecki, *Theory of Matrix Structural
//! Analysis*, 1968, eq. 5.116): bending in the local x-y plane uses
//! Phi_y = 12 E I_z / (kappa G A L^2), bending in x-z uses Phi_z = 12 E I_y / (kappa G A L^2).
//! With cubic/ quadratic shape functions that satisfy the homogeneous Timoshenko equations this
//! element is exact for end loads, so one element per straight segment reproduces closed forms
//! to round-off (the tests use several anyway).
//!
//! Rigid link: a node at position r relative to the master moves as u = u_m + theta_m x r,
//! theta = theta_m, i.e. u_s = S u_m with S = `[[I, -[r]x], [0, I]]`.
//!
//! Units: SI (m, N, Pa, rad). Master dof order: (u_x, u_y, u_z, theta_x, theta_y, theta_z).

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};

use super::MechanicsError;

/// 12x12 element matrix.
pub type Mat12 = SMatrix<f64, 12, 12>;
/// 6x6 matrix (a node's dofs or the condensed hub stiffness).
pub type Mat6 = SMatrix<f64, 6, 6>;

/// Cross-section and material of a beam element (SI).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Section {
    /// Young's modulus, Pa.
    pub youngs_modulus_pa: f64,
    /// Shear modulus, Pa.
    pub shear_modulus_pa: f64,
    /// Area, m^2.
    pub area_m2: f64,
    /// Second moment about the local y axis (bending in the local x-z plane), m^4.
    pub iy_m4: f64,
    /// Second moment about the local z axis (bending in the local x-y plane), m^4.
    pub iz_m4: f64,
    /// Saint-Venant torsion constant, m^4.
    pub torsion_j_m4: f64,
    /// Shear correction factor kappa (5/6 for a rectangle); `f64::INFINITY` gives Euler-Bernoulli.
    pub shear_factor: f64,
    /// Half-depth in local z (distance to the outer fibre for M_y), m.
    pub half_depth_z_m: f64,
    /// Half-depth in local y (distance to the outer fibre for M_z), m.
    pub half_depth_y_m: f64,
}

impl Section {
    /// A rectangle of width `w_m` along the local y axis and thickness `t_m` along local z.
    /// Torsion constant J = b c^3 (1/3 - 0.21 (c/b) (1 - c^4 / (12 b^4))) with b >= c
    /// (Roark, Table 10.7 case 4), shear factor 5/6, or infinity when `shear` is false.
    pub fn rectangle(e_pa: f64, nu: f64, w_m: f64, t_m: f64, shear: bool) -> Self {
        let (b, c) = if w_m >= t_m { (w_m, t_m) } else { (t_m, w_m) };
        let j =
            b * c.powi(3) * (1.0 / 3.0 - 0.21 * (c / b) * (1.0 - c.powi(4) / (12.0 * b.powi(4))));
        Section {
            youngs_modulus_pa: e_pa,
            shear_modulus_pa: e_pa / (2.0 * (1.0 + nu)),
            area_m2: w_m * t_m,
            iy_m4: w_m * t_m.powi(3) / 12.0,
            iz_m4: t_m * w_m.powi(3) / 12.0,
            torsion_j_m4: j,
            shear_factor: if shear { 5.0 / 6.0 } else { f64::INFINITY },
            half_depth_z_m: 0.5 * t_m,
            half_depth_y_m: 0.5 * w_m,
        }
    }

    /// Phi = 12 E I / (kappa G A L^2) for second moment `i_m4` and length `l_m`.
    pub fn phi(&self, i_m4: f64, l_m: f64) -> f64 {
        if self.shear_factor.is_infinite() {
            0.0
        } else {
            12.0 * self.youngs_modulus_pa * i_m4
                / (self.shear_factor * self.shear_modulus_pa * self.area_m2 * l_m * l_m)
        }
    }
}

/// What holds a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Support {
    /// All six degrees of freedom free.
    Free,
    /// All six degrees of freedom fixed.
    Clamped,
    /// Rigidly linked to the master node.
    Hub,
}

/// A frame: nodes, supports, elements, and the master (hub) position.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Frame {
    /// Node positions, m.
    pub nodes: Vec<[f64; 3]>,
    /// Support of each node.
    pub supports: Vec<Support>,
    /// Elements: (node a, node b, section, local-z reference direction).
    pub elements: Vec<Element>,
    /// Master node position, m.
    pub master_m: [f64; 3],
}

/// One beam element.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct Element {
    /// Index of the first node.
    pub a: usize,
    /// Index of the second node.
    pub b: usize,
    /// Cross-section of the beam.
    pub section: Section,
    /// A vector not parallel to the beam giving the local z axis (after orthogonalisation).
    pub z_ref: [f64; 3],
}

/// Forces and stresses in one element for a given hub displacement.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct ElementStress {
    /// Index of the element in the frame.
    pub element: usize,
    /// Largest von Mises stress at either end (normal from N, M_y, M_z at the corner; shear from
    /// torsion, tau = T c / J), Pa.
    pub von_mises_pa: f64,
}

/// Local 12x12 Timoshenko stiffness (Przemieniecki), local axes x along the beam.
pub fn local_stiffness(s: &Section, l: f64) -> Mat12 {
    let mut k = Mat12::zeros();
    let e = s.youngs_modulus_pa;
    let ea = e * s.area_m2 / l;
    let gj = s.shear_modulus_pa * s.torsion_j_m4 / l;
    for (i, j, v) in [
        (0, 0, ea),
        (6, 6, ea),
        (0, 6, -ea),
        (3, 3, gj),
        (9, 9, gj),
        (3, 9, -gj),
    ] {
        k[(i, j)] = v;
        k[(j, i)] = v;
    }
    // Bending in x-y (u_y, theta_z): dofs 1, 5, 7, 11.
    let py = s.phi(s.iz_m4, l);
    let cy = e * s.iz_m4 / (l.powi(3) * (1.0 + py));
    let by = [
        [12.0, 6.0 * l, -12.0, 6.0 * l],
        [6.0 * l, (4.0 + py) * l * l, -6.0 * l, (2.0 - py) * l * l],
        [-12.0, -6.0 * l, 12.0, -6.0 * l],
        [6.0 * l, (2.0 - py) * l * l, -6.0 * l, (4.0 + py) * l * l],
    ];
    // Bending in x-z (u_z, theta_y): dofs 2, 4, 8, 10 (theta_y = -du_z/dx flips the couplings).
    let pz = s.phi(s.iy_m4, l);
    let cz = e * s.iy_m4 / (l.powi(3) * (1.0 + pz));
    let bz = [
        [12.0, -6.0 * l, -12.0, -6.0 * l],
        [-6.0 * l, (4.0 + pz) * l * l, 6.0 * l, (2.0 - pz) * l * l],
        [-12.0, 6.0 * l, 12.0, 6.0 * l],
        [-6.0 * l, (2.0 - pz) * l * l, 6.0 * l, (4.0 + pz) * l * l],
    ];
    let dy = [1, 5, 7, 11];
    let dz = [2, 4, 8, 10];
    for a in 0..4 {
        for b in 0..4 {
            k[(dy[a], dy[b])] = cy * by[a][b];
            k[(dz[a], dz[b])] = cz * bz[a][b];
        }
    }
    k
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn skew(r: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0)
}

impl Frame {
    /// Element length (m) and the 12x12 rotation local <- global.
    fn element_geometry(&self, e: &Element) -> Result<(f64, Mat12), MechanicsError> {
        let d = v3(self.nodes[e.b]) - v3(self.nodes[e.a]);
        let l = d.norm();
        if l.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(MechanicsError::ZeroLengthElement { a: e.a, b: e.b });
        }
        let ex = d / l;
        let zr = v3(e.z_ref);
        let mut ez = zr - ex * ex.dot(&zr);
        let nz = ez.norm();
        if nz.is_nan() || nz <= 1e-9 * zr.norm().max(1e-300) {
            return Err(MechanicsError::ZReferenceParallel { a: e.a, b: e.b });
        }
        ez /= nz;
        let ey = ez.cross(&ex);
        let r = Matrix3::from_rows(&[ex.transpose(), ey.transpose(), ez.transpose()]);
        let mut t = Mat12::zeros();
        for blk in 0..4 {
            t.fixed_view_mut::<3, 3>(3 * blk, 3 * blk).copy_from(&r);
        }
        Ok((l, t))
    }

    /// Rigid-link matrix S (6x6) from master dofs to a hub node's dofs.
    fn link(&self, node: usize) -> Mat6 {
        let r = v3(self.nodes[node]) - v3(self.master_m);
        let mut s = Mat6::identity();
        s.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&r)));
        s
    }

    /// Global dof index of each free node (None for clamped or hub nodes); free dofs follow the
    /// master's six.
    fn numbering(&self) -> (Vec<Option<usize>>, usize) {
        let mut next = 6;
        let idx = self
            .supports
            .iter()
            .map(|s| {
                if *s == Support::Free {
                    next += 6;
                    Some(next - 6)
                } else {
                    None
                }
            })
            .collect();
        (idx, next)
    }

    /// Element end -> (global dof offset, 6x6 map). Clamped ends return None.
    fn end_map(&self, node: usize, idx: &[Option<usize>]) -> Option<(usize, Mat6)> {
        match self.supports[node] {
            Support::Clamped => None,
            Support::Hub => Some((0, self.link(node))),
            Support::Free => idx[node].map(|o| (o, Mat6::identity())),
        }
    }

    /// Assembles the dense global stiffness over master + free dofs.
    fn assemble(&self) -> Result<(DMatrix<f64>, Vec<Option<usize>>), MechanicsError> {
        if self.nodes.len() != self.supports.len() {
            return Err(MechanicsError::SupportsMismatch {
                nodes: self.nodes.len(),
                supports: self.supports.len(),
            });
        }
        let (idx, n) = self.numbering();
        let mut k = DMatrix::<f64>::zeros(n, n);
        for e in &self.elements {
            let (l, t) = self.element_geometry(e)?;
            let kg = t.transpose() * local_stiffness(&e.section, l) * t;
            let ends = [self.end_map(e.a, &idx), self.end_map(e.b, &idx)];
            for (ia, ea) in ends.iter().enumerate() {
                let Some((oa, sa)) = ea else { continue };
                for (ib, eb) in ends.iter().enumerate() {
                    let Some((ob, sb)) = eb else { continue };
                    let blk = kg.fixed_view::<6, 6>(6 * ia, 6 * ib).into_owned();
                    let contrib = sa.transpose() * blk * sb;
                    let mut view = k.view_mut((*oa, *ob), (6, 6));
                    view += contrib;
                }
            }
        }
        Ok((k, idx))
    }

    /// The master node's condensed 6x6 stiffness K_mm - K_mf K_ff^-1 K_fm (N/m, N, N m/rad),
    /// dof order (u_x, u_y, u_z, theta_x, theta_y, theta_z).
    pub fn hub_stiffness(&self) -> Result<Mat6, MechanicsError> {
        let (k, _) = self.assemble()?;
        let n = k.nrows();
        let kmm = k.view((0, 0), (6, 6)).into_owned();
        if n == 6 {
            return Ok(Mat6::from_iterator(kmm.iter().cloned()));
        }
        let kff = k.view((6, 6), (n - 6, n - 6)).into_owned();
        let kfm = k.view((6, 0), (n - 6, 6)).into_owned();
        let chol = kff.cholesky().ok_or(MechanicsError::Singular {
            matrix: "frame: free part",
            meaning: "a mechanism",
        })?;
        let x = chol.solve(&kfm);
        let c = kmm - kfm.transpose() * x;
        Ok(Mat6::from_iterator(c.iter().cloned()))
    }

    /// Element stresses when the hub is given displacement `u_master` (6 dofs, SI), with the
    /// free nodes in equilibrium.
    pub fn stresses(&self, u_master: &[f64; 6]) -> Result<Vec<ElementStress>, MechanicsError> {
        let (k, idx) = self.assemble()?;
        let n = k.nrows();
        let um = DVector::from_row_slice(u_master);
        let mut u = DVector::<f64>::zeros(n);
        u.rows_mut(0, 6).copy_from(&um);
        if n > 6 {
            let kff = k.view((6, 6), (n - 6, n - 6)).into_owned();
            let kfm = k.view((6, 0), (n - 6, 6)).into_owned();
            let chol = kff.cholesky().ok_or(MechanicsError::Singular {
                matrix: "frame: free part",
                meaning: "a mechanism",
            })?;
            let uf = -chol.solve(&(kfm * &um));
            u.rows_mut(6, n - 6).copy_from(&uf);
        }
        let mut out = Vec::with_capacity(self.elements.len());
        for (ie, e) in self.elements.iter().enumerate() {
            let (l, t) = self.element_geometry(e)?;
            let mut ue = SMatrix::<f64, 12, 1>::zeros();
            for (end, node) in [e.a, e.b].into_iter().enumerate() {
                if let Some((o, s)) = self.end_map(node, &idx) {
                    let d = s * u.fixed_rows::<6>(o).into_owned();
                    ue.fixed_rows_mut::<6>(6 * end).copy_from(&d);
                }
            }
            let f = local_stiffness(&e.section, l) * (t * ue);
            let s = &e.section;
            let mut vm: f64 = 0.0;
            for end in 0..2 {
                let o = 6 * end;
                let sigma = f[o].abs() / s.area_m2
                    + f[o + 4].abs() * s.half_depth_z_m / s.iy_m4
                    + f[o + 5].abs() * s.half_depth_y_m / s.iz_m4;
                let tau =
                    f[o + 3].abs() * s.half_depth_z_m.min(s.half_depth_y_m) * 2.0 / s.torsion_j_m4;
                vm = vm.max((sigma * sigma + 3.0 * tau * tau).sqrt());
            }
            out.push(ElementStress {
                element: ie,
                von_mises_pa: vm,
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1e-300)
    }

    /// A straight beam along x from (-L, 0, 0) (clamped) to the master at the origin, in `n`
    /// elements.
    fn cantilever(s: Section, l: f64, n: usize) -> Frame {
        let mut nodes = Vec::new();
        let mut supports = Vec::new();
        for i in 0..=n {
            nodes.push([-l + l * i as f64 / n as f64, 0.0, 0.0]);
            supports.push(if i == 0 {
                Support::Clamped
            } else if i == n {
                Support::Hub
            } else {
                Support::Free
            });
        }
        let elements = (0..n)
            .map(|i| Element {
                a: i,
                b: i + 1,
                section: s,
                z_ref: [0.0, 0.0, 1.0],
            })
            .collect();
        Frame {
            nodes,
            supports,
            elements,
            master_m: [0.0, 0.0, 0.0],
        }
    }

    #[test]
    fn cantilever_tip_flexibility_matches_timoshenko_closed_form() {
        let (e, nu, w, t, l) = (110e9, 0.33, 1.0e-3, 0.1e-3, 5.0e-3);
        for shear in [false, true] {
            let s = Section::rectangle(e, nu, w, t, shear);
            let k = cantilever(s, l, 7).hub_stiffness().unwrap();
            let c = k.try_inverse().unwrap();
            let g = s.shear_modulus_pa;
            let ks = if shear { 5.0 / 6.0 } else { f64::INFINITY };
            // Out-of-plane tip force: deflection F L^3 / (3 E I_y) + F L / (kappa G A).
            let cz = l.powi(3) / (3.0 * e * s.iy_m4) + l / (ks * g * s.area_m2);
            let cy = l.powi(3) / (3.0 * e * s.iz_m4) + l / (ks * g * s.area_m2);
            assert!(rel(c[(2, 2)], cz) < 1e-6, "{} {}", c[(2, 2)], cz);
            assert!(rel(c[(1, 1)], cy) < 1e-6);
            assert!(rel(c[(0, 0)], l / (e * s.area_m2)) < 1e-6);
            assert!(rel(c[(3, 3)], l / (g * s.torsion_j_m4)) < 1e-6);
            // Tip moment: rotation M L / (E I); coupling F L^2 / (2 E I).
            assert!(rel(c[(5, 5)], l / (e * s.iz_m4)) < 1e-6);
            assert!(rel(c[(4, 4)], l / (e * s.iy_m4)) < 1e-6);
            assert!(rel(c[(1, 5)], l * l / (2.0 * e * s.iz_m4)) < 1e-6);
            assert!(rel(-c[(2, 4)], l * l / (2.0 * e * s.iy_m4)) < 1e-6);
        }
    }

    #[test]
    fn guided_beam_stiffness_is_12_ei_over_l3_with_shear_factor() {
        // Guided (end rotation held): k = 12 E I / (L^3 (1 + Phi)), the master-dof entry.
        let (e, nu, w, t, l) = (110e9, 0.33, 1.5e-3, 0.1e-3, 4.0e-3);
        for shear in [false, true] {
            let s = Section::rectangle(e, nu, w, t, shear);
            let k = cantilever(s, l, 5).hub_stiffness().unwrap();
            let kz = 12.0 * e * s.iy_m4 / (l.powi(3) * (1.0 + s.phi(s.iy_m4, l)));
            let ky = 12.0 * e * s.iz_m4 / (l.powi(3) * (1.0 + s.phi(s.iz_m4, l)));
            assert!(rel(k[(2, 2)], kz) < 1e-6);
            assert!(rel(k[(1, 1)], ky) < 1e-6);
        }
    }

    #[test]
    fn inclined_beam_stiffness_is_rotation_invariant() {
        // The same cantilever rotated 30 deg about z: K' = R K R^T.
        let s = Section::rectangle(110e9, 0.33, 1.0e-3, 0.1e-3, true);
        let l = 5e-3;
        let base = cantilever(s, l, 3);
        let k0 = base.hub_stiffness().unwrap();
        let a = 30f64.to_radians();
        let (c, sn) = (a.cos(), a.sin());
        let mut rot = base.clone();
        for p in rot.nodes.iter_mut() {
            *p = [c * p[0] - sn * p[1], sn * p[0] + c * p[1], p[2]];
        }
        let k1 = rot.hub_stiffness().unwrap();
        let r3 = Matrix3::new(c, -sn, 0.0, sn, c, 0.0, 0.0, 0.0, 1.0);
        let mut r = Mat6::zeros();
        r.fixed_view_mut::<3, 3>(0, 0).copy_from(&r3);
        r.fixed_view_mut::<3, 3>(3, 3).copy_from(&r3);
        let expect = r * k0 * r.transpose();
        let scale = k0.amax();
        assert!((k1 - expect).amax() / scale < 1e-9);
    }

    #[test]
    fn empty_frame_gives_zero_hub_stiffness_without_panic() {
        // A hub with nothing attached is a mechanism: the condensed matrix is zero (no panic).
        let f = Frame {
            nodes: vec![],
            supports: vec![],
            elements: vec![],
            master_m: [0.0; 3],
        };
        let k = f.hub_stiffness().unwrap();
        assert_eq!(k.amax(), 0.0);
    }
}
