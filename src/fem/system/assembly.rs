//! Assembly on a [`Topology`] and a [`Discretization`]: the residual (internal forces), the
//! exact Newton tangent into the factorization's value array, the energy, per-cell terms for
//! the estimators, and the conductivity mass matrix of the transient.

use super::{Discretization, Topology, NONE};
use crate::fem::element::tangent_tensor;
use crate::materials::MagneticLaw;

/// Magnetic data per cell: the magnetic laws and the index of each cell's law.
pub struct CellData<'a> {
    /// The magnetic laws.
    pub laws: &'a [MagneticLaw],
    /// Per cell: index into `laws`.
    pub cell_law: &'a [usize],
}

/// Results of one assembly pass.
pub struct Assembled {
    /// Internal force vector minus nothing: sum of int nu B . b_i dV plus the Robin term (per radian).
    pub internal: Vec<f64>,
    /// Stored energy per radian plus the Robin quadratic form, J/rad.
    pub energy: f64,
}

/// One cell's internal forces `fe`, tangent `ke` (lower triangle, `ke[i * nn + j]`, j <= i,
/// filled when `tangent`) at nodal values `a`; its energy is added to `energy` point by point.
#[inline]
#[allow(clippy::too_many_arguments)]
fn cell_terms(
    disc: &Discretization,
    law: &MagneticLaw,
    c: usize,
    nodes: &[usize; 6],
    a: &[f64],
    tangent: bool,
    fe: &mut [f64; 6],
    ke: &mut [f64; 36],
    energy: &mut f64,
) {
    let (nn, nq) = (disc.nn, disc.nq);
    *fe = [0.0; 6];
    ke[..nn * nn].iter_mut().for_each(|x| *x = 0.0);
    for q in 0..nq {
        let iq = c * nq + q;
        let bq = &disc.b[iq * nn..iq * nn + nn];
        let bf = disc.field_at(iq, &nodes[..], a);
        let bm = (bf[0] * bf[0] + bf[1] * bf[1]).sqrt();
        let (nu, nu_d, w) = law.reluctivity_and_energy(bm);
        let dv = disc.dv[iq];
        *energy += dv * w;
        for i in 0..nn {
            fe[i] += dv * nu * (bf[0] * bq[i][0] + bf[1] * bq[i][1]);
        }
        if tangent {
            let t = tangent_tensor(bf, nu, nu_d);
            for i in 0..nn {
                let dr = t[0] * bq[i][0] + t[1] * bq[i][1];
                let dz = t[1] * bq[i][0] + t[2] * bq[i][1];
                for j in 0..=i {
                    ke[i * nn + j] += dv * (dr * bq[j][0] + dz * bq[j][1]);
                }
            }
        }
    }
}

/// Adds `scale` times the cell tangent `ke` (lower triangle) into the CSC `values`.
#[inline]
fn scatter_tangent(
    topo: &Topology,
    c: usize,
    nn: usize,
    ke: &[f64; 36],
    scale: f64,
    v: &mut [f64],
) {
    let slots = &topo.cell_slots[c * nn * nn..(c + 1) * nn * nn];
    for i in 0..nn {
        for j in 0..=i {
            let k = scale * ke[i * nn + j];
            let s1 = slots[i * nn + j];
            if s1 != NONE {
                v[s1] += k;
            }
            if i != j {
                let s2 = slots[j * nn + i];
                if s2 != NONE {
                    v[s2] += k;
                }
            }
        }
    }
}

/// Evaluates the field energy and internal forces at nodal values `a` (all nodes), and, when
/// `values` is given, the lower triangle of the exact tangent into it.
pub fn assemble(
    topo: &Topology,
    disc: &Discretization,
    data: &CellData,
    a: &[f64],
    mut values: Option<&mut [f64]>,
) -> Assembled {
    let mut internal = vec![0.0; topo.n_dof];
    let mut energy = 0.0;
    if let Some(v) = values.as_deref_mut() {
        v.iter_mut().for_each(|x| *x = 0.0);
    }
    let mut scratch = CellScratch::default();
    for c in 0..topo.cells.len() {
        // scale 1: every addition is the unscaled term (x * 1.0 == x)
        add_cell(
            topo,
            disc,
            data,
            a,
            c,
            1.0,
            &mut internal,
            &mut energy,
            values.as_deref_mut(),
            &mut scratch,
        );
    }
    for (e, ((nodes, k), m)) in topo.robin_edges.iter().zip(&disc.robin).enumerate() {
        for i in 0..*k {
            let di = topo.dof[nodes[i]];
            for j in 0..*k {
                let aj = a[nodes[j]];
                let mij = m[i * 3 + j];
                energy += 0.5 * a[nodes[i]] * mij * aj;
                if di != NONE {
                    internal[di] += mij * aj;
                }
                if let Some(v) = values.as_deref_mut() {
                    let s = topo.robin_slots[e][i * 3 + j];
                    if s != NONE {
                        v[s] += mij;
                    }
                }
            }
        }
    }
    Assembled { internal, energy }
}

/// The nodes on outer edges carrying the Robin term (their residual has a boundary part that
/// [`assemble_cells`] leaves out).
pub fn robin_nodes(topo: &Topology) -> Vec<usize> {
    let mut out: Vec<usize> = topo
        .robin_edges
        .iter()
        .flat_map(|(nodes, k)| nodes[..*k].to_vec())
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Adds `scale` times the contributions of the cells `cells` at nodal values `a` to the
/// internal forces `internal` (per dof), the energy `energy` and, when given, the tangent
/// `values` (CSC lower triangle): with `scale` -1 at the old and +1 at the new values of a
/// local change of `a`, a global [`assemble`] is updated without re-assembling every cell.
/// Robin edges are not included (change no node on them).
#[allow(clippy::too_many_arguments)]
pub fn assemble_cells(
    topo: &Topology,
    disc: &Discretization,
    data: &CellData,
    a: &[f64],
    cells: &[usize],
    scale: f64,
    internal: &mut [f64],
    energy: &mut f64,
    mut values: Option<&mut [f64]>,
) {
    let mut scratch = CellScratch::default();
    for &c in cells {
        let mut e = 0.0;
        add_cell(
            topo,
            disc,
            data,
            a,
            c,
            scale,
            internal,
            &mut e,
            values.as_deref_mut(),
            &mut scratch,
        );
        *energy += scale * e;
    }
}

/// The element vectors of one cell (P2 at most), reused from cell to cell.
struct CellScratch {
    fe: [f64; 6],
    ke: [f64; 36],
}

impl Default for CellScratch {
    fn default() -> Self {
        CellScratch {
            fe: [0.0; 6],
            ke: [0.0; 36],
        }
    }
}

/// Cell `c`'s terms at `a`: `scale` times its internal forces into `internal` (per dof) and,
/// when given, its tangent into `values`; its energy (unscaled) added to `energy`, in
/// `cell_terms`' order of quadrature points.
#[allow(clippy::too_many_arguments)]
fn add_cell(
    topo: &Topology,
    disc: &Discretization,
    data: &CellData,
    a: &[f64],
    c: usize,
    scale: f64,
    internal: &mut [f64],
    energy: &mut f64,
    values: Option<&mut [f64]>,
    scratch: &mut CellScratch,
) {
    let nn = disc.nn;
    let nodes = &topo.cells[c];
    let law = &data.laws[data.cell_law[c]];
    let CellScratch { fe, ke } = scratch;
    cell_terms(disc, law, c, nodes, a, values.is_some(), fe, ke, energy);
    for i in 0..nn {
        let d = topo.dof[nodes[i]];
        if d != NONE {
            internal[d] += scale * fe[i];
        }
    }
    if let Some(v) = values {
        scatter_tangent(topo, c, nn, ke, scale, v);
    }
}

/// Per cell of `cells`: its internal forces and tangent (lower triangle) at `a`, handed to
/// `each(c, nodes, fe, ke)`, and the cells' energy (J per radian): the local problem of the
/// nonlinear elimination in [`crate::fem::newton`].
pub fn each_cell_terms(
    topo: &Topology,
    disc: &Discretization,
    data: &CellData,
    a: &[f64],
    cells: &[usize],
    mut each: impl FnMut(usize, &[usize; 6], &[f64; 6], &[f64; 36]),
) -> f64 {
    let mut fe = [0.0; 6];
    let mut ke = [0.0; 36];
    let mut energy = 0.0;
    for &c in cells {
        let nodes = &topo.cells[c];
        let law = &data.laws[data.cell_law[c]];
        cell_terms(disc, law, c, nodes, a, true, &mut fe, &mut ke, &mut energy);
        each(c, nodes, &fe, &ke);
    }
    energy
}

/// The lower triangle (CSC order of `topo`, like [`super::LinearSolver::values`]) of the conductivity
/// mass matrix M_ij = int sigma N_i N_j dV (per radian, S m), `cell_sigma` in S/m per cell.
/// Same pattern as the stiffness, so `K + a0 M` reuses the symbolic factorization. Integrated
/// with the stiffness rule of [`Discretization`] (degree 2 for P1, 4 for P2).
pub fn assemble_mass(topo: &Topology, disc: &Discretization, cell_sigma: &[f64]) -> Vec<f64> {
    let nn = disc.nn;
    let mut v = vec![0.0; topo.nnz()];
    for (c, &s) in cell_sigma.iter().enumerate().take(topo.cells.len()) {
        if s == 0.0 {
            continue;
        }
        let slots = &topo.cell_slots[c * nn * nn..(c + 1) * nn * nn];
        for q in 0..disc.nq {
            let iq = c * disc.nq + q;
            let w = s * disc.dv[iq];
            let nq = &disc.n[iq * nn..iq * nn + nn];
            for i in 0..nn {
                for j in 0..nn {
                    let k = slots[i * nn + j];
                    if k != NONE {
                        v[k] += w * nq[i] * nq[j];
                    }
                }
            }
        }
    }
    v
}
