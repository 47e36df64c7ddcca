//! Global system: degree-of-freedom numbering, the sparsity pattern with its symbolic Cholesky
//! factorization (computed once per mesh topology), per-mesh quadrature data, assembly of the
//! residual, the exact Newton tangent and the energy, and the numeric factorization/solve.
//!
//! The only place that talks to faer; element-sized maths is in `element.rs`. This file holds
//! the numbering, the pattern, the quadrature data and the factorization; `assembly.rs` the
//! assembly passes, `robin.rs` the far-field boundary term.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

mod assembly;
mod robin;

use super::element::{affine, curl_basis, nodes_per_cell, shape, stiffness_rule};
use super::FemError;
use crate::mesh::{BoundaryKind, Mesh, Order};
pub use assembly::{
    assemble, assemble_cells, assemble_mass, each_cell_terms, robin_nodes, Assembled, CellData,
};
pub use robin::robin_energy;
use robin::robin_matrix;

const NONE: usize = usize::MAX;

/// The far-field condition on `BoundaryKind::Outer` edges.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum OuterCondition {
    /// A_phi = 0.
    Dirichlet,
    /// Dipole asymptotic (Robin) condition about the point (0, `center_z_m`): exact for the
    /// dipole term of the exterior field, A_phi = C sin(theta) / R^2, on a boundary of any shape.
    Asymptotic {
        /// z of the dipole's centre on the axis, m.
        center_z_m: f64,
    },
}

/// Numbering and sparsity of one mesh topology (independent of node coordinates except for
/// which nodes lie on the axis), with the symbolic factorization.
pub struct Topology {
    /// Element order.
    pub order: Order,
    /// Number of nodes (vertices and P2 midpoints).
    pub n_nodes: usize,
    /// node -> dof, or `usize::MAX` for constrained (A = 0) nodes.
    pub dof: Vec<usize>,
    /// Number of unknowns (free nodes).
    pub n_dof: usize,
    /// Node indices of each cell (3 or 6 used).
    pub cells: Vec<[usize; 6]>,
    /// Vertex triangles (for the topology check on morphed meshes).
    triangles: Vec<[usize; 3]>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// For each cell, nn*nn slots into the CSC values (lower triangle), or NONE.
    cell_slots: Vec<usize>,
    /// Outer edges carrying the Robin term: node lists (2 or 3) and their slots.
    robin_edges: Vec<RobinEdge>,
    robin_slots: Vec<[usize; 9]>,
    /// The far-field condition the numbering was built for.
    pub outer: OuterCondition,
    /// Symbolic Cholesky factorization (AMD ordering) of the stiffness pattern, shared by every
    /// numeric factorization on this topology.
    pub symbolic: Arc<SymbolicCholesky<usize>>,
}

/// An outer edge carrying the Robin term: its nodes (the third `NONE` on P1) and how many
/// are used (2 or 3).
type RobinEdge = ([usize; 3], usize);

/// Which nodes are constrained (A = 0: on the axis, and on the outer boundary under the
/// Dirichlet condition), and the outer edges that carry the Robin term instead.
fn constraints(
    mesh: &Mesh,
    outer: OuterCondition,
) -> Result<(Vec<bool>, Vec<RobinEdge>), FemError> {
    let n_nodes = mesh.points.len();
    let scale = mesh
        .points
        .iter()
        .fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()));
    let mut fixed = vec![false; n_nodes];
    for (i, p) in mesh.points.iter().enumerate() {
        if p[0] <= 1e-12 * scale {
            fixed[i] = true;
        }
    }
    let mut robin_edges = Vec::new();
    for e in &mesh.boundary {
        let nodes = [e.nodes[0], e.nodes[1], e.mid.unwrap_or(NONE)];
        let bad = nodes.iter().any(|&n| n != NONE && n >= n_nodes);
        if bad {
            return Err(FemError::Mesh("boundary edge node out of range".into()));
        }
        let dirichlet = match e.kind {
            BoundaryKind::Axis => true,
            BoundaryKind::Outer => outer == OuterCondition::Dirichlet,
        };
        if dirichlet {
            for &n in nodes.iter().filter(|&&n| n != NONE) {
                fixed[n] = true;
            }
        } else {
            let k = if e.mid.is_some() { 3 } else { 2 };
            robin_edges.push((nodes, k));
        }
    }
    Ok((fixed, robin_edges))
}

/// node -> dof (`NONE` for fixed nodes) in node order, and the number of dofs.
fn number_dofs(fixed: &[bool]) -> (Vec<usize>, usize) {
    let mut dof = vec![NONE; fixed.len()];
    let mut n_dof = 0;
    for i in 0..fixed.len() {
        if !fixed[i] {
            dof[i] = n_dof;
            n_dof += 1;
        }
    }
    (dof, n_dof)
}

/// The CSC pattern of the lower triangle.
struct Pattern {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl Pattern {
    /// Every (dof, dof) pair coupled by a cell or a Robin edge, lower triangle, sorted rows,
    /// with each cell's slots (`nn * nn` per cell, `cell_slots[c][i * nn + j]` the entry of
    /// (dof of node i, dof of node j) when that is in the lower triangle, else `NONE`). Column
    /// by column from the elements around its node (no sort of all pairs, no search per slot).
    fn of(
        cells: &[[usize; 6]],
        nn: usize,
        robin_edges: &[RobinEdge],
        dof: &[usize],
        n_dof: usize,
    ) -> (Self, Vec<usize>) {
        let n_nodes = dof.len();
        let n_cells = cells.len();
        let elem = |e: usize| -> &[usize] {
            if e < n_cells {
                &cells[e][..nn]
            } else {
                let (nodes, k) = &robin_edges[e - n_cells];
                &nodes[..*k]
            }
        };
        let n_elems = n_cells + robin_edges.len();
        let mut start = vec![0usize; n_nodes + 1];
        for e in 0..n_elems {
            for &m in elem(e) {
                start[m + 1] += 1;
            }
        }
        for k in 0..n_nodes {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut around = vec![0usize; start[n_nodes]];
        for e in 0..n_elems {
            for &m in elem(e) {
                around[fill[m]] = e;
                fill[m] += 1;
            }
        }
        let mut col_ptr = Vec::with_capacity(n_dof + 1);
        let mut row_idx = Vec::new();
        let mut cell_slots = vec![NONE; n_cells * nn * nn];
        let mut marker = vec![NONE; n_dof];
        let mut pos = vec![0usize; n_dof];
        let mut rows: Vec<usize> = Vec::new();
        col_ptr.push(0);
        for (n, &c) in dof.iter().enumerate() {
            if c == NONE {
                continue;
            }
            rows.clear();
            for &e in &around[start[n]..start[n + 1]] {
                for &m in elem(e) {
                    let d = dof[m];
                    if d != NONE && d >= c && marker[d] != c {
                        marker[d] = c;
                        rows.push(d);
                    }
                }
            }
            rows.sort_unstable();
            let base = row_idx.len();
            for (k, &r) in rows.iter().enumerate() {
                pos[r] = base + k;
            }
            row_idx.extend_from_slice(&rows);
            col_ptr.push(row_idx.len());
            for &e in &around[start[n]..start[n + 1]] {
                if e >= n_cells {
                    continue;
                }
                let nodes = &cells[e];
                let j = (0..nn).find(|&j| nodes[j] == n).unwrap_or(0);
                for i in 0..nn {
                    let d = dof[nodes[i]];
                    if d != NONE && d >= c {
                        cell_slots[e * nn * nn + i * nn + j] = pos[d];
                    }
                }
            }
        }
        (Pattern { col_ptr, row_idx }, cell_slots)
    }

    /// The index into the values of entry (a, b), a >= b; `NONE` for the upper triangle, a
    /// fixed node or an entry outside the pattern.
    fn slot(&self, a: usize, b: usize) -> usize {
        if a == NONE || b == NONE || a < b {
            return NONE;
        }
        let rows = &self.row_idx[self.col_ptr[b]..self.col_ptr[b + 1]];
        match rows.binary_search(&a) {
            Ok(k) => self.col_ptr[b] + k,
            Err(_) => NONE,
        }
    }
}

impl Topology {
    /// The nodal vector of the dof vector `x` (0 on constrained nodes).
    pub fn nodal(&self, x: &[f64]) -> Vec<f64> {
        self.dof
            .iter()
            .map(|&d| if d == usize::MAX { 0.0 } else { x[d] })
            .collect()
    }

    /// Numbers the unknowns of `mesh` and factorizes the pattern symbolically (AMD ordering).
    pub fn new(mesh: &Mesh, outer: OuterCondition) -> Result<Self, FemError> {
        let nn = nodes_per_cell(mesh.order);
        let n_nodes = mesh.points.len();
        let cells = cell_nodes(mesh)?;
        let (fixed, robin_edges) = constraints(mesh, outer)?;
        let (dof, n_dof) = number_dofs(&fixed);
        if n_dof == 0 {
            return Err(FemError::Mesh("no free unknowns".into()));
        }
        let (pattern, cell_slots) = Pattern::of(&cells, nn, &robin_edges, &dof, n_dof);
        let robin_slots = robin_edges
            .iter()
            .map(|(nodes, k)| {
                let mut s = [NONE; 9];
                for i in 0..*k {
                    for j in 0..*k {
                        s[i * 3 + j] = pattern.slot(dof[nodes[i]], dof[nodes[j]]);
                    }
                }
                s
            })
            .collect();
        let Pattern { col_ptr, row_idx } = pattern;
        let sym = SymbolicSparseColMatRef::new_checked(n_dof, n_dof, &col_ptr, None, &row_idx);
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Lower,
            SymmetricOrdering::Amd,
            Default::default(),
        )
        .map_err(|e| FemError::LinearSolver(format!("symbolic factorization: {e:?}")))?;
        Ok(Topology {
            order: mesh.order,
            n_nodes,
            dof,
            n_dof,
            cells,
            triangles: mesh.triangles.clone(),
            col_ptr,
            row_idx,
            cell_slots,
            robin_edges,
            robin_slots,
            outer,
            symbolic: Arc::new(symbolic),
        })
    }

    /// Number of stored (lower-triangle) matrix entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// y = K x for the symmetric matrix whose lower triangle is `values` (dof vectors).
    pub fn sym_matvec(&self, values: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n_dof];
        self.sym_matvec_into(values, x, &mut y);
        y
    }

    /// y = K x into `y` (see [`Topology::sym_matvec`]).
    pub fn sym_matvec_into(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for c in 0..self.n_dof {
            let xc = x[c];
            let mut yc = 0.0;
            for k in self.col_ptr[c]..self.col_ptr[c + 1] {
                let r = self.row_idx[k];
                y[r] += values[k] * xc;
                if r != c {
                    yc += values[k] * x[r];
                }
            }
            y[c] += yc;
        }
    }

    /// True when `mesh` has this topology (same order, node count and triangles).
    pub fn matches(&self, mesh: &Mesh) -> bool {
        mesh.order == self.order
            && mesh.points.len() == self.n_nodes
            && mesh.triangles == self.triangles
    }
}

fn cell_nodes(mesh: &Mesh) -> Result<Vec<[usize; 6]>, FemError> {
    let n = mesh.points.len();
    let mut out = Vec::with_capacity(mesh.triangles.len());
    for (c, t) in mesh.triangles.iter().enumerate() {
        let mut nodes = [t[0], t[1], t[2], NONE, NONE, NONE];
        if mesh.order == Order::Quadratic {
            let mids = mesh
                .midpoints
                .as_ref()
                .and_then(|m| m.get(c))
                .ok_or_else(|| {
                    FemError::Mesh(format!("quadratic mesh lacks midpoints of cell {c}"))
                })?;
            nodes[3..].copy_from_slice(mids);
        }
        let nn = nodes_per_cell(mesh.order);
        if nodes[..nn].iter().any(|&i| i >= n) {
            return Err(FemError::Mesh(format!("cell {c} refers to a missing node")));
        }
        out.push(nodes);
    }
    if mesh.cell_region.len() != out.len() {
        return Err(FemError::Mesh(
            "cell_region length differs from cell count".into(),
        ));
    }
    Ok(out)
}

/// Quadrature data of one mesh (node coordinates) on a [`Topology`].
pub struct Discretization {
    /// Nodes per cell (3 or 6).
    pub nn: usize,
    /// Quadrature points per cell.
    pub nq: usize,
    /// Per quadrature point: weight * area * r, m^3 per radian.
    pub dv: Vec<f64>,
    /// Per quadrature point: r and z, m.
    pub r: Vec<f64>,
    /// Per quadrature point: z, m (see `r`).
    pub z: Vec<f64>,
    /// Per quadrature point and node: shape value.
    pub n: Vec<f64>,
    /// Per quadrature point and node: curl of the basis, [B_r, B_z] per unit A (1/m).
    pub b: Vec<[f64; 2]>,
    /// Per cell: area (m^2) and gradients of the vertex (linear) functions (1/m).
    pub cell_area: Vec<f64>,
    /// Per cell: gradients of the three vertex (linear) functions, 1/m (see `cell_area`).
    pub cell_grad: Vec<[[f64; 2]; 3]>,
    /// Robin edge matrices (3x3, row-major; 2x2 used for linear edges), m/H * m (per radian).
    robin: Vec<[f64; 9]>,
}

impl Discretization {
    /// B = sum_i a_i curl(N_i) (T) at quadrature point `iq` of a cell with dofs `nodes`.
    #[inline]
    pub fn field_at(&self, iq: usize, nodes: &[usize], a: &[f64]) -> [f64; 2] {
        let bq = &self.b[iq * self.nn..iq * self.nn + self.nn];
        let mut b = [0.0; 2];
        for (i, g) in bq.iter().enumerate() {
            let ai = a[nodes[i]];
            b[0] += ai * g[0];
            b[1] += ai * g[1];
        }
        b
    }

    /// The quadrature data of `mesh` on `topo`. Fails with [`FemError::Mesh`] when the mesh's
    /// topology is not `topo`'s or a cell has non-positive area (inverted or degenerate).
    pub fn new(topo: &Topology, mesh: &Mesh) -> Result<Self, FemError> {
        if !topo.matches(mesh) {
            return Err(FemError::Mesh(
                "mesh topology differs from the factorized one".into(),
            ));
        }
        let nn = nodes_per_cell(mesh.order);
        let rule = stiffness_rule(mesh.order);
        let nq = rule.weights.len();
        let nc = topo.cells.len();
        let mut d = Discretization {
            nn,
            nq,
            dv: Vec::with_capacity(nc * nq),
            r: Vec::with_capacity(nc * nq),
            z: Vec::with_capacity(nc * nq),
            n: Vec::with_capacity(nc * nq * nn),
            b: Vec::with_capacity(nc * nq * nn),
            cell_area: Vec::with_capacity(nc),
            cell_grad: Vec::with_capacity(nc),
            robin: Vec::new(),
        };
        let mut nv = [0.0; 6];
        let mut dn = [[0.0; 2]; 6];
        for (c, t) in mesh.triangles.iter().enumerate() {
            let v = [mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]]];
            let (area, gl) = affine(&v);
            if area.is_nan() || area <= 0.0 || !area.is_finite() {
                return Err(FemError::Mesh(format!(
                    "cell {c} has non-positive area {area:e} m^2 (inverted or degenerate)"
                )));
            }
            d.cell_area.push(area);
            d.cell_grad.push(gl);
            for (l, w) in rule.points.iter().zip(rule.weights) {
                let r = l[0] * v[0][0] + l[1] * v[1][0] + l[2] * v[2][0];
                d.z.push(l[0] * v[0][1] + l[1] * v[1][1] + l[2] * v[2][1]);
                shape(mesh.order, l, &gl, &mut nv[..nn], &mut dn[..nn]);
                d.dv.push(w * area * r);
                d.r.push(r);
                for i in 0..nn {
                    d.n.push(nv[i]);
                    d.b.push(curl_basis(nv[i], dn[i], r));
                }
            }
        }
        if let OuterCondition::Asymptotic { center_z_m } = topo.outer {
            for (nodes, k) in &topo.robin_edges {
                d.robin.push(robin_matrix(mesh, nodes, *k, center_z_m));
            }
        }
        Ok(d)
    }
}

/// Reusable numeric factorization buffers for one thread.
pub struct LinearSolver {
    symbolic: Arc<SymbolicCholesky<usize>>,
    l_values: Vec<f64>,
    mem: MemBuffer,
    /// Matrix values (lower triangle, CSC order of the topology).
    pub values: Vec<f64>,
}

impl LinearSolver {
    /// Buffers for the numeric factorizations on `topo` (sized once from its symbolic
    /// factorization).
    pub fn new(topo: &Topology) -> Self {
        let sym = &topo.symbolic;
        let req = sym
            .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
            .or(sym.solve_in_place_scratch::<f64>(1, Par::Seq));
        LinearSolver {
            symbolic: Arc::clone(sym),
            l_values: vec![0.0; sym.len_val()],
            mem: MemBuffer::new(req),
            values: vec![0.0; topo.nnz()],
        }
    }

    /// Numeric Cholesky factorization of the current `values`.
    pub fn factorize(&mut self, topo: &Topology) -> Result<(), FemError> {
        let sym = SymbolicSparseColMatRef::new_checked(
            topo.n_dof,
            topo.n_dof,
            &topo.col_ptr,
            None,
            &topo.row_idx,
        );
        let mat = SparseColMatRef::new(sym, &self.values);
        let stack = MemStack::new(&mut self.mem);
        self.symbolic
            .factorize_numeric_llt(
                &mut self.l_values,
                mat,
                Side::Lower,
                Default::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map_err(|e| {
                FemError::LinearSolver(format!("tangent is not positive definite: {e:?}"))
            })?;
        Ok(())
    }

    /// Solves K x = rhs in place with the last factorization.
    pub fn solve(&mut self, rhs: &mut [f64]) {
        let llt = LltRef::<usize, f64>::new(&self.symbolic, &self.l_values);
        let n = rhs.len();
        let mat = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let stack = MemStack::new(&mut self.mem);
        llt.solve_in_place_with_conj(Conj::No, mat, Par::Seq, stack);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::testmesh::{pot_core, PotCoreMesh};
    use std::collections::BTreeSet;

    /// The pattern holds exactly the lower-triangle pairs coupled by a cell, each column's rows
    /// sorted, and every cell slot addresses the entry of its own (row, column) dof pair.
    #[test]
    fn pattern_is_the_coupled_pairs_and_cell_slots_address_their_entries() {
        for order in [Order::Linear, Order::Quadratic] {
            let c = PotCoreMesh {
                h_device_m: 1.0e-3,
                ..Default::default()
            };
            let m = pot_core(order, 50e-6, &c);
            let outer = OuterCondition::Asymptotic { center_z_m: 2.5e-3 };
            let topo = Topology::new(&m, outer).unwrap();
            let nn = nodes_per_cell(order);
            let mut pairs = BTreeSet::new();
            for cell in &topo.cells {
                for i in 0..nn {
                    for j in 0..nn {
                        let (a, b) = (topo.dof[cell[i]], topo.dof[cell[j]]);
                        if a != NONE && b != NONE && a >= b {
                            pairs.insert((b, a));
                        }
                    }
                }
            }
            let mut got = BTreeSet::new();
            for col in 0..topo.n_dof {
                let rows = &topo.row_idx[topo.col_ptr[col]..topo.col_ptr[col + 1]];
                assert!(rows.windows(2).all(|w| w[0] < w[1]), "column {col} sorted");
                got.extend(rows.iter().map(|&r| (col, r)));
            }
            assert_eq!(got, pairs, "{order:?}");
            for (c, cell) in topo.cells.iter().enumerate() {
                for i in 0..nn {
                    for j in 0..nn {
                        let s = topo.cell_slots[c * nn * nn + i * nn + j];
                        let (a, b) = (topo.dof[cell[i]], topo.dof[cell[j]]);
                        if a == NONE || b == NONE || a < b {
                            assert_eq!(s, NONE);
                        } else {
                            assert!(topo.col_ptr[b] <= s && s < topo.col_ptr[b + 1]);
                            assert_eq!(topo.row_idx[s], a);
                        }
                    }
                }
            }
        }
    }
}
