//! Conforming local refinement of any triangle mesh (either mesher): longest-edge bisection
//! with the red-green-blue closure.
//!
//! 1. Every marked triangle marks its longest edge.
//! 2. Closure: a triangle with any marked edge also marks its longest edge, until nothing
//!    changes (terminates: edges are only added).
//! 3. Every marked edge gets one midpoint node; each triangle is bisected across its longest
//!    edge, and each child again across the one parent edge it holds if that edge is marked
//!    (2, 3 or 4 children). Both neighbours of a marked edge split it at the same node, so the
//!    mesh stays conforming; the angles stay bounded below (longest-edge bisection, Rivara
//!    1984).
//!
//! A new node gets the mean `gap_velocity` of its edge's ends: the gap morph is then the same
//! affine map on every child as on its parent, so a refined morphable mesh stays valid (no
//! inverted cell) at every gap its parent was valid for, and the refined nodes morph with it.
//! Boundary edges split into two of the same kind; cells keep their region.

use super::{BoundaryEdge, Mesh, Order};
use std::collections::HashMap;

fn key(a: usize, b: usize) -> (usize, usize) {
    (a.min(b), a.max(b))
}

/// Local index k of the longest edge (t[k], t[k+1]) of triangle `t` (ties: smallest key).
fn longest_edge(points: &[[f64; 2]], t: &[usize; 3]) -> usize {
    let mut best = 0;
    let mut best_len = -1.0;
    let mut best_key = (usize::MAX, usize::MAX);
    for k in 0..3 {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        let (p, q) = (points[a], points[b]);
        let len = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
        let kk = key(a, b);
        if len > best_len * (1.0 + 1e-12)
            || ((len - best_len).abs() <= 1e-12 * len && kk < best_key)
        {
            best = k;
            best_len = len;
            best_key = kk;
        }
    }
    best
}

/// Marked edges (as sorted node pairs) -> their midpoint node (`usize::MAX` until numbered).
type EdgeMidpoints = HashMap<(usize, usize), usize>;

/// The cells on each edge.
fn edge_cells(tris: &[[usize; 3]]) -> HashMap<(usize, usize), Vec<usize>> {
    let mut edge_cells: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (c, t) in tris.iter().enumerate() {
        for k in 0..3 {
            edge_cells
                .entry(key(t[k], t[(k + 1) % 3]))
                .or_default()
                .push(c);
        }
    }
    edge_cells
}

/// Steps 1 and 2 of the module docs: the longest edge of every marked cell, closed so that
/// every cell with a marked edge has its longest edge marked.
fn marked_edges(tris: &[[usize; 3]], longest: &[usize], marked: &[bool]) -> EdgeMidpoints {
    let edge_cells = edge_cells(tris);
    let mut marked_edges: EdgeMidpoints = HashMap::new();
    let mut stack: Vec<usize> = Vec::new();
    for (c, &m) in marked.iter().enumerate() {
        if m {
            stack.push(c);
        }
    }
    // closure: a cell on the stack has (or must get) its longest edge marked
    while let Some(c) = stack.pop() {
        let t = tris[c];
        let k = longest[c];
        let e = key(t[k], t[(k + 1) % 3]);
        if marked_edges.contains_key(&e) {
            continue;
        }
        marked_edges.insert(e, usize::MAX);
        for &n in &edge_cells[&e] {
            if n != c {
                stack.push(n);
            }
        }
    }
    close(tris, longest, &mut marked_edges);
    marked_edges
}

/// Marks the longest edge of every cell with a marked edge, to a fixed point (so that every
/// cell with a marked edge is bisected across its longest edge first).
fn close(tris: &[[usize; 3]], longest: &[usize], marked_edges: &mut EdgeMidpoints) {
    loop {
        let mut added = false;
        for (c, t) in tris.iter().enumerate() {
            let k = longest[c];
            let le = key(t[k], t[(k + 1) % 3]);
            if marked_edges.contains_key(&le) {
                continue;
            }
            let any = (0..3).any(|j| marked_edges.contains_key(&key(t[j], t[(j + 1) % 3])));
            if any {
                marked_edges.insert(le, usize::MAX);
                added = true;
            }
        }
        if !added {
            break;
        }
    }
}

/// Numbers the midpoints of the marked edges (in sorted edge order, after the existing nodes)
/// and returns the points (m) and `gap_velocity` with them appended.
fn add_midpoints(mesh: &Mesh, marked_edges: &mut EdgeMidpoints) -> (Vec<[f64; 2]>, Vec<f64>) {
    let pts = &mesh.points;
    let mut points = pts.clone();
    let mut vel = mesh.gap_velocity.clone();
    let mut edges: Vec<(usize, usize)> = marked_edges.keys().copied().collect();
    edges.sort_unstable();
    for e in edges {
        let id = points.len();
        let (p, q) = (pts[e.0], pts[e.1]);
        points.push([0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]);
        vel.push(0.5 * (mesh.gap_velocity[e.0] + mesh.gap_velocity[e.1]));
        marked_edges.insert(e, id);
    }
    (points, vel)
}

/// Step 3: every cell bisected across its longest edge when marked, each child again across
/// its parent edge when that is marked; the children keep the parent's region.
fn bisect_cells(
    mesh: &Mesh,
    longest: &[usize],
    mid: impl Fn(usize, usize) -> Option<usize>,
) -> (Vec<[usize; 3]>, Vec<usize>) {
    let tris = &mesh.triangles;
    let mut triangles = Vec::with_capacity(tris.len() * 2);
    let mut cell_region = Vec::with_capacity(tris.len() * 2);
    // split triangle q = (q0, q1, q2) across edge (q_i, q_i+1) at x
    let split = |q: [usize; 3], i: usize, x: usize| -> ([usize; 3], [usize; 3]) {
        let (a, b, c) = (q[i], q[(i + 1) % 3], q[(i + 2) % 3]);
        ([a, x, c], [x, b, c])
    };
    for (c, t) in tris.iter().enumerate() {
        let k = longest[c];
        let Some(m) = mid(t[k], t[(k + 1) % 3]) else {
            triangles.push(*t);
            cell_region.push(mesh.cell_region[c]);
            continue;
        };
        let (c1, c2) = split(*t, k, m);
        // c1 = [t_k, m, t_k+2] holds the parent edge (t_k+2, t_k) at local index 2;
        // c2 = [m, t_k+1, t_k+2] holds the parent edge (t_k+1, t_k+2) at local index 1.
        for (child, i) in [(c1, 2usize), (c2, 1usize)] {
            match mid(child[i], child[(i + 1) % 3]) {
                Some(x) => {
                    let (g1, g2) = split(child, i, x);
                    triangles.push(g1);
                    triangles.push(g2);
                    cell_region.push(mesh.cell_region[c]);
                    cell_region.push(mesh.cell_region[c]);
                }
                None => {
                    triangles.push(child);
                    cell_region.push(mesh.cell_region[c]);
                }
            }
        }
    }
    (triangles, cell_region)
}

/// Boundary edges, the marked ones split in two of the same kind.
fn split_boundary(mesh: &Mesh, mid: impl Fn(usize, usize) -> Option<usize>) -> Vec<BoundaryEdge> {
    let mut boundary = Vec::with_capacity(mesh.boundary.len());
    for e in &mesh.boundary {
        match mid(e.nodes[0], e.nodes[1]) {
            Some(x) => {
                boundary.push(BoundaryEdge {
                    nodes: [e.nodes[0], x],
                    mid: None,
                    kind: e.kind,
                });
                boundary.push(BoundaryEdge {
                    nodes: [x, e.nodes[1]],
                    mid: None,
                    kind: e.kind,
                });
            }
            None => boundary.push(*e),
        }
    }
    boundary
}

/// Refines the linear (P1) mesh `mesh` so that every cell with `marked[c]` is split
/// (see the module docs). Returns the refined P1 mesh.
pub fn refine_linear(mesh: &Mesh, marked: &[bool]) -> Mesh {
    assert_eq!(mesh.order, Order::Linear, "refine_linear takes a P1 mesh");
    let longest: Vec<usize> = mesh
        .triangles
        .iter()
        .map(|t| longest_edge(&mesh.points, t))
        .collect();
    let marked_edges = marked_edges(&mesh.triangles, &longest, marked);
    with_edges(mesh, &longest, marked_edges)
}

/// The P1 mesh `mesh` with the marked edges bisected (see [`bisect_cells`]).
fn with_edges(mesh: &Mesh, longest: &[usize], mut marked_edges: EdgeMidpoints) -> Mesh {
    let (points, vel) = add_midpoints(mesh, &mut marked_edges);
    let mid = |a: usize, b: usize| marked_edges.get(&key(a, b)).copied();
    let (triangles, cell_region) = bisect_cells(mesh, longest, mid);
    let boundary = split_boundary(mesh, mid);
    Mesh {
        order: Order::Linear,
        points,
        triangles,
        midpoints: None,
        cell_region,
        region_names: mesh.region_names.clone(),
        boundary,
        gap_velocity: vel,
        gap_m: mesh.gap_m,
    }
}

/// Refines the P1 mesh `mesh` so that every cell with `marked[c]` is split into four (all
/// three edges bisected: across the longest edge, then both children across their parent
/// edges), the closure bisecting the neighbours as [`refine_linear`] does. With every cell
/// marked this is the uniform refinement, the common refinement of every refinement either
/// function makes of `mesh` (a cell split in two or three is a union of its four children):
/// the finite-element space of any such refinement lies in the uniform one's.
pub fn refine_split_linear(mesh: &Mesh, marked: &[bool]) -> Mesh {
    assert_eq!(
        mesh.order,
        Order::Linear,
        "refine_split_linear takes a P1 mesh"
    );
    let longest: Vec<usize> = mesh
        .triangles
        .iter()
        .map(|t| longest_edge(&mesh.points, t))
        .collect();
    let mut marked_edges: EdgeMidpoints = HashMap::new();
    for (t, _) in mesh.triangles.iter().zip(marked).filter(|(_, &m)| m) {
        for k in 0..3 {
            marked_edges.insert(key(t[k], t[(k + 1) % 3]), usize::MAX);
        }
    }
    close(&mesh.triangles, &longest, &mut marked_edges);
    with_edges(mesh, &longest, marked_edges)
}

/// [`refine_split_linear`] of a mesh of either order; the result has the order of the input.
pub fn refine_split(mesh: &Mesh, marked: &[bool]) -> Mesh {
    let p1 = refine_split_linear(&linear_part(mesh), marked);
    match mesh.order {
        Order::Linear => p1,
        Order::Quadratic => p1.to_quadratic(),
    }
}

/// The uniform refinement: [`refine_split`] with every cell marked.
pub fn refine_uniform(mesh: &Mesh) -> Mesh {
    refine_split(mesh, &vec![true; mesh.triangles.len()])
}

/// The P1 (vertex) mesh of a P1 or P2 mesh.
pub fn linear_part(mesh: &Mesh) -> Mesh {
    if mesh.order == Order::Linear {
        return mesh.clone();
    }
    let nv = mesh.vertex_count();
    Mesh {
        order: Order::Linear,
        points: mesh.points[..nv].to_vec(),
        triangles: mesh.triangles.clone(),
        midpoints: None,
        cell_region: mesh.cell_region.clone(),
        region_names: mesh.region_names.clone(),
        boundary: mesh
            .boundary
            .iter()
            .map(|e| BoundaryEdge { mid: None, ..*e })
            .collect(),
        gap_velocity: mesh.gap_velocity[..nv].to_vec(),
        gap_m: mesh.gap_m,
    }
}

/// Refines a mesh of either order at the marked cells (cells are the same for P1 and P2);
/// the result has the order of the input.
pub fn refine(mesh: &Mesh, marked: &[bool]) -> Mesh {
    let p1 = refine_linear(&linear_part(mesh), marked);
    match mesh.order {
        Order::Linear => p1,
        Order::Quadratic => p1.to_quadratic(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::BoundaryKind;

    fn square() -> Mesh {
        // unit square, 2 triangles, axis on r = 0
        Mesh {
            order: Order::Linear,
            points: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            midpoints: None,
            cell_region: vec![0, 1],
            region_names: vec!["a".into(), "b".into()],
            boundary: vec![
                BoundaryEdge {
                    nodes: [3, 0],
                    mid: None,
                    kind: BoundaryKind::Axis,
                },
                BoundaryEdge {
                    nodes: [1, 2],
                    mid: None,
                    kind: BoundaryKind::Outer,
                },
            ],
            gap_velocity: vec![0.0, 0.0, 1.0, 1.0],
            gap_m: 0.0,
        }
    }

    /// Every interior edge is shared by exactly two cells and boundary edges by one: no
    /// hanging node.
    fn assert_conforming(m: &Mesh) {
        let mut count: HashMap<(usize, usize), usize> = HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                *count.entry(key(t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        let once = count.values().filter(|&&n| n == 1).count();
        assert!(count.values().all(|&n| n <= 2));
        // the boundary of the square: edges used once lie on its perimeter
        for (e, n) in &count {
            if *n == 1 {
                let (p, q) = (m.points[e.0], m.points[e.1]);
                let on = |i: usize, v: f64| (p[i] - v).abs() < 1e-12 && (q[i] - v).abs() < 1e-12;
                assert!(
                    on(0, 0.0) || on(0, 1.0) || on(1, 0.0) || on(1, 1.0),
                    "{e:?}"
                );
            }
        }
        assert!(once >= 4);
    }

    #[test]
    fn repeated_local_refinement_stays_conforming_keeps_area_regions_and_angles() {
        let mut m = square();
        let area0: f64 = (0..m.triangles.len()).map(|c| m.triangle_area(c)).sum();
        for _ in 0..8 {
            // refine the cells touching the corner (1, 1)
            let marked: Vec<bool> = m
                .triangles
                .iter()
                .map(|t| t.iter().any(|&v| m.points[v] == [1.0, 1.0]))
                .collect();
            let n0 = m.triangles.len();
            m = refine_linear(&m, &marked);
            assert!(m.triangles.len() > n0);
            assert_conforming(&m);
            let area: f64 = (0..m.triangles.len()).map(|c| m.triangle_area(c)).sum();
            assert!((area - area0).abs() < 1e-12);
            assert!(
                (0..m.triangles.len()).all(|c| m.triangle_area(c) > 0.0),
                "CCW kept"
            );
            // region areas: each half of the square keeps its area
            assert!((m.region_area_m2(0) - 0.5).abs() < 1e-12);
        }
        let q = crate::mesh::MeshQuality::of(&m, 1);
        assert!(q.min_angle_deg > 20.0, "min angle {}", q.min_angle_deg);
        // boundary edges split with their kind and cover the same length
        let len = |k: BoundaryKind| -> f64 {
            m.boundary
                .iter()
                .filter(|e| e.kind == k)
                .map(|e| {
                    let (p, q) = (m.points[e.nodes[0]], m.points[e.nodes[1]]);
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
                })
                .sum()
        };
        assert!((len(BoundaryKind::Axis) - 1.0).abs() < 1e-12);
        assert!((len(BoundaryKind::Outer) - 1.0).abs() < 1e-12);
        // new nodes morph with the mean velocity of their edge: linear in z here
        for (p, v) in m.points.iter().zip(&m.gap_velocity) {
            assert!(
                (v - p[1]).abs() < 1e-12,
                "velocity {v} at z {} (linear field kept)",
                p[1]
            );
        }
    }
}
