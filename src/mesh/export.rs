//! Mesh export: Gmsh MSH 4.1 (ASCII) and legacy VTK (ASCII unstructured grid), as strings; the
//! CLI writes them (atomically). Coordinates in metres, (x, y, z) = (r, z, 0).
//!
//! Gmsh: one surface entity and one physical group (dim 2, tag k + 1) per region, named as in
//! the geometry file ("air" for the surrounding air); boundary lines on curve entities 1 (axis,
//! physical "axis") and 2 (far field, physical "outer"). Triangles are type 2 (P1) or 9 (P2:
//! vertices, then midpoints of edges 01, 12, 20, as in our `Mesh`); lines type 1 or 8.
//! VTK: cell types 5 / 22 (same node order), cell data `region`, point data `gap_velocity`.

use super::{BoundaryKind, Mesh, Order};
use std::fmt::Write;

fn bbox(mesh: &Mesh, nodes: impl Iterator<Item = usize>) -> [f64; 4] {
    nodes.fold([f64::MAX, f64::MAX, f64::MIN, f64::MIN], |b, k| {
        let p = mesh.points[k];
        [
            b[0].min(p[0]),
            b[1].min(p[1]),
            b[2].max(p[0]),
            b[3].max(p[1]),
        ]
    })
}

fn cell_nodes(mesh: &Mesh, c: usize) -> Vec<usize> {
    let mut v = mesh.triangles[c].to_vec();
    if let Some(m) = &mesh.midpoints {
        v.extend(m[c]);
    }
    v
}

/// The mesh as a Gmsh MSH 4.1 ASCII document.
pub fn to_gmsh(mesh: &Mesh) -> String {
    gmsh(mesh, true)
}

/// [`to_gmsh`] without the boundary line elements (and their physical groups): only the
/// triangles, numbered 1.. region by region, so element data can be given for every element
/// block (meshio refuses a file whose element data skips a block).
pub fn to_gmsh_cells(mesh: &Mesh) -> String {
    gmsh(mesh, false)
}

fn gmsh(mesh: &Mesh, boundary: bool) -> String {
    let mut s = String::with_capacity(64 * mesh.points.len() + 48 * mesh.triangles.len());
    let nreg = mesh.region_names.len();
    let _ = writeln!(s, "$MeshFormat\n4.1 0 8\n$EndMeshFormat");
    let nb = if boundary { 2 } else { 0 };
    let _ = writeln!(s, "$PhysicalNames\n{}", nreg + nb);
    if boundary {
        let _ = writeln!(s, "1 1 \"axis\"\n1 2 \"outer\"");
    }
    for (k, n) in mesh.region_names.iter().enumerate() {
        let _ = writeln!(s, "2 {} \"{}\"", k + 1, n.replace('"', "'"));
    }
    let _ = writeln!(s, "$EndPhysicalNames");

    let kinds: &[(usize, BoundaryKind)] = if boundary {
        &[(1, BoundaryKind::Axis), (2, BoundaryKind::Outer)]
    } else {
        &[]
    };
    gmsh_entities(&mut s, mesh, kinds);
    let _ = writeln!(s, "$EndEntities");

    let n = mesh.points.len();
    let _ = writeln!(s, "$Nodes\n1 {n} 1 {n}\n2 1 0 {n}");
    for k in 1..=n {
        let _ = writeln!(s, "{k}");
    }
    for p in &mesh.points {
        let _ = writeln!(s, "{:.17e} {:.17e} 0", p[0], p[1]);
    }
    let _ = writeln!(s, "$EndNodes");

    gmsh_elements(&mut s, mesh, kinds, boundary);
    let _ = writeln!(s, "$EndElements");
    s
}

/// The `$Entities` of [`gmsh`]: a curve per boundary kind of `kinds` (tag, kind), a surface
/// per region, each with its bounding box.
fn gmsh_entities(s: &mut String, mesh: &Mesh, kinds: &[(usize, BoundaryKind)]) {
    let nreg = mesh.region_names.len();
    let edges_of = |kind: BoundaryKind| mesh.boundary.iter().filter(move |e| e.kind == kind);
    let _ = writeln!(s, "$Entities\n0 {} {nreg} 0", kinds.len());
    for &(tag, kind) in kinds {
        let b = bbox(mesh, edges_of(kind).flat_map(|e| e.nodes));
        let _ = writeln!(s, "{tag} {} {} 0 {} {} 0 1 {tag} 0", b[0], b[1], b[2], b[3]);
    }
    for k in 0..nreg {
        let cells = (0..mesh.triangles.len()).filter(|&c| mesh.cell_region[c] == k);
        let b = bbox(mesh, cells.flat_map(|c| mesh.triangles[c]));
        let b = if b[0] > b[2] { [0.0; 4] } else { b };
        let _ = writeln!(
            s,
            "{} {} {} 0 {} {} 0 1 {} 0",
            k + 1,
            b[0],
            b[1],
            b[2],
            b[3],
            k + 1
        );
    }
}

/// The `$Elements` of [`gmsh`] (without the `$EndElements`): the boundary lines of `kinds`
/// (when `boundary`), then the triangles region by region, numbered from 1.
fn gmsh_elements(s: &mut String, mesh: &Mesh, kinds: &[(usize, BoundaryKind)], boundary: bool) {
    let nreg = mesh.region_names.len();
    let edges_of = |kind: BoundaryKind| mesh.boundary.iter().filter(move |e| e.kind == kind);
    let (tri_type, line_type) = match mesh.order {
        Order::Linear => (2, 1),
        Order::Quadratic => (9, 8),
    };
    let ne = mesh.triangles.len() + if boundary { mesh.boundary.len() } else { 0 };
    let _ = writeln!(s, "$Elements\n{} {ne} 1 {ne}", nreg + kinds.len());
    let mut tag = 1;
    for &(etag, kind) in kinds {
        let edges: Vec<_> = edges_of(kind).collect();
        let _ = writeln!(s, "1 {etag} {line_type} {}", edges.len());
        for e in edges {
            let _ = write!(s, "{tag} {} {}", e.nodes[0] + 1, e.nodes[1] + 1);
            if let Some(m) = e.mid {
                let _ = write!(s, " {}", m + 1);
            }
            s.push('\n');
            tag += 1;
        }
    }
    for k in 0..nreg {
        let cells: Vec<usize> = (0..mesh.triangles.len())
            .filter(|&c| mesh.cell_region[c] == k)
            .collect();
        let _ = writeln!(s, "2 {} {tri_type} {}", k + 1, cells.len());
        for c in cells {
            let _ = write!(s, "{tag}");
            for v in cell_nodes(mesh, c) {
                let _ = write!(s, " {}", v + 1);
            }
            s.push('\n');
            tag += 1;
        }
    }
}

/// The mesh as a legacy VTK ASCII unstructured grid.
pub fn to_vtk(mesh: &Mesh) -> String {
    let mut s = String::with_capacity(64 * mesh.points.len() + 48 * mesh.triangles.len());
    let _ = writeln!(s, "# vtk DataFile Version 3.0");
    let _ = writeln!(
        s,
        "stiffact mesh, gap {:.6} um, regions: {}",
        mesh.gap_m * 1e6,
        mesh.region_names
            .iter()
            .enumerate()
            .map(|(k, n)| format!("{k}={n}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let _ = writeln!(s, "ASCII\nDATASET UNSTRUCTURED_GRID");
    let _ = writeln!(s, "POINTS {} double", mesh.points.len());
    for p in &mesh.points {
        let _ = writeln!(s, "{:.17e} {:.17e} 0", p[0], p[1]);
    }
    let (k, ty) = match mesh.order {
        Order::Linear => (3, 5),
        Order::Quadratic => (6, 22),
    };
    let nc = mesh.triangles.len();
    let _ = writeln!(s, "CELLS {nc} {}", nc * (k + 1));
    for c in 0..nc {
        let _ = write!(s, "{k}");
        for v in cell_nodes(mesh, c) {
            let _ = write!(s, " {v}");
        }
        s.push('\n');
    }
    let _ = writeln!(s, "CELL_TYPES {nc}");
    for _ in 0..nc {
        let _ = writeln!(s, "{ty}");
    }
    let _ = writeln!(
        s,
        "CELL_DATA {nc}\nSCALARS region int 1\nLOOKUP_TABLE default"
    );
    for r in &mesh.cell_region {
        let _ = writeln!(s, "{r}");
    }
    let _ = writeln!(
        s,
        "POINT_DATA {}\nSCALARS gap_velocity double 1\nLOOKUP_TABLE default",
        mesh.points.len()
    );
    for v in &mesh.gap_velocity {
        let _ = writeln!(s, "{v}");
    }
    s
}
