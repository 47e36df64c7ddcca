//! Field exports that ParaView, Gmsh and meshio read, from [`FieldData`] only (coordinates in
//! m, (x, y, z) = (r, z, 0)):
//!
//! - [`vtu_text`]: VTK XML unstructured grid (`.vtu`, ASCII) on the solved mesh itself: P2
//!   meshes as quadratic triangles (VTK type 22: corners, then the midpoints of edges 01, 12,
//!   20), P1 as triangles (5); point data `A_phi` (Wb/m), `flux` (2 pi r A_phi, Wb), `B_r`,
//!   `B_z`, `|B|` (T) at every node; cell data `region` (index) and any extra cell arrays;
//!   field data naming each region index (`region:yoke` = 1). B is discontinuous between
//!   elements: the nodal value is the mean over the cells around the node of each cell's own
//!   B there (from its P2 A_phi), the smoothing FEMM and GetDP apply for nodal plots too.
//! - [`pvd_text`]: a ParaView collection (`.pvd`) listing `.vtu` files with their times: one
//!   time series that ParaView animates.
//! - [`msh_text`]: Gmsh MSH 4.1 of the triangles (no boundary lines, so every element block
//!   has its element data) with `$NodeData` A_phi, flux and the nodal B, `$ElementData` B at
//!   the centroid and the peak |B| over each cell's quadrature points.

use std::fmt::Write as _;

use crate::fem::problem::FieldData;
use crate::mesh::Order;

fn cell_nodes(data: &FieldData, c: usize) -> [usize; 6] {
    let m = &data.mesh;
    let t = m.triangles[c];
    let mut nodes = [t[0], t[1], t[2], 0, 0, 0];
    if let Some(mid) = m.midpoints.as_ref().and_then(|x| x.get(c)) {
        nodes[3..].copy_from_slice(mid);
    }
    nodes
}

/// Barycentric coordinates of the local nodes of a triangle (corners, then edge midpoints).
const LOCAL: [[f64; 3]; 6] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.5, 0.5, 0.0],
    [0.0, 0.5, 0.5],
    [0.5, 0.0, 0.5],
];

/// (B_r, B_z) at every node of the mesh, T: the mean over the cells around the node of each
/// cell's B at it (module docs). A node on the axis is evaluated a hair inside the cell (r = 0
/// is a removable singularity of A/r).
pub fn nodal_b(data: &FieldData) -> Vec<[f64; 2]> {
    let m = &data.mesh;
    let nn = crate::fem::element::nodes_per_cell(m.order);
    let mut sum = vec![[0.0f64; 2]; m.points.len()];
    let mut count = vec![0u32; m.points.len()];
    for c in 0..m.triangles.len() {
        let nodes = cell_nodes(data, c);
        for (k, l) in LOCAL.iter().enumerate().take(nn) {
            let n = nodes[k];
            let l = if m.points[n][0] == 0.0 {
                let e = 1e-7;
                [
                    (1.0 - e) * l[0] + e / 3.0,
                    (1.0 - e) * l[1] + e / 3.0,
                    (1.0 - e) * l[2] + e / 3.0,
                ]
            } else {
                *l
            };
            let b = crate::fem::post::b_at(m, &nodes, &data.a_nodes, &l);
            if b[0].is_finite() && b[1].is_finite() {
                sum[n][0] += b[0];
                sum[n][1] += b[1];
                count[n] += 1;
            }
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &k)| {
            if k > 0 {
                [s[0] / k as f64, s[1] / k as f64]
            } else {
                [0.0, 0.0]
            }
        })
        .collect()
}

fn data_array(
    s: &mut String,
    ty: &str,
    name: &str,
    comps: usize,
    values: impl Iterator<Item = String>,
) {
    let _ = writeln!(
        s,
        "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"ascii\">"
    );
    let mut n = 0;
    for v in values {
        s.push_str(&v);
        n += 1;
        s.push(if n % 8 == 0 { '\n' } else { ' ' });
    }
    s.push_str("\n</DataArray>\n");
}

fn xml_escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The field as a VTK XML unstructured grid (module docs); `cell_extra` are further cell
/// arrays (name, one value per cell), e.g. the eddy-current density of a snapshot.
pub fn vtu_text(data: &FieldData, cell_extra: &[(&str, &[f64])]) -> String {
    let m = &data.mesh;
    let (np, nc) = (m.points.len(), m.triangles.len());
    let (nn, vtk_type) = match m.order {
        Order::Linear => (3, 5),
        Order::Quadratic => (6, 22),
    };
    let mut s = String::with_capacity(200 * np);
    s.push_str("<?xml version=\"1.0\"?>\n");
    let _ = writeln!(
        s,
        "<!-- stiffact magnetostatic field: gap {} m, current {} A; coordinates (r, z, 0) in m -->",
        data.gap_m, data.current_a
    );
    s.push_str("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n<FieldData>\n");
    for (k, name) in data.region_names.iter().enumerate() {
        let _ = writeln!(
            s,
            "<DataArray type=\"Int32\" Name=\"region:{}\" NumberOfTuples=\"1\" format=\"ascii\">{k}</DataArray>",
            xml_escape(name)
        );
    }
    s.push_str("</FieldData>\n");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{nc}\">");
    vtu_points_and_cells(&mut s, data, nn, vtk_type);
    vtu_point_data(&mut s, data);
    s.push_str("</PointData>\n<CellData Scalars=\"region\">\n");
    data_array(
        &mut s,
        "Int32",
        "region",
        1,
        m.cell_region.iter().map(|r| r.to_string()),
    );
    for (name, values) in cell_extra {
        data_array(
            &mut s,
            "Float64",
            name,
            1,
            values.iter().map(|v| format!("{v:e}")),
        );
    }
    s.push_str("</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

/// The `<Points>` and `<Cells>` of [`vtu_text`]: coordinates, connectivity (`nn` nodes per
/// cell), offsets and the VTK cell type.
fn vtu_points_and_cells(s: &mut String, data: &FieldData, nn: usize, vtk_type: u8) {
    let m = &data.mesh;
    let nc = m.triangles.len();
    s.push_str("<Points>\n");
    data_array(
        s,
        "Float64",
        "Points",
        3,
        m.points.iter().map(|p| format!("{:e} {:e} 0", p[0], p[1])),
    );
    s.push_str("</Points>\n<Cells>\n");
    data_array(
        s,
        "Int64",
        "connectivity",
        1,
        (0..nc)
            .flat_map(|c| cell_nodes(data, c)[..nn].to_vec())
            .map(|v| v.to_string()),
    );
    data_array(
        s,
        "Int64",
        "offsets",
        1,
        (1..=nc).map(|c| (c * nn).to_string()),
    );
    data_array(
        s,
        "UInt8",
        "types",
        1,
        (0..nc).map(|_| vtk_type.to_string()),
    );
}

/// The `<PointData>` of [`vtu_text`] (opened): A_phi, flux, B_r, B_z, |B| and B at the nodes.
fn vtu_point_data(s: &mut String, data: &FieldData) {
    let m = &data.mesh;
    s.push_str("</Cells>\n<PointData Scalars=\"|B|\">\n");
    let b = nodal_b(data);
    let two_pi = 2.0 * std::f64::consts::PI;
    data_array(
        s,
        "Float64",
        "A_phi",
        1,
        data.a_nodes.iter().map(|a| format!("{a:e}")),
    );
    data_array(
        s,
        "Float64",
        "flux",
        1,
        data.a_nodes
            .iter()
            .zip(&m.points)
            .map(|(a, p)| format!("{:e}", two_pi * p[0] * a)),
    );
    data_array(
        s,
        "Float64",
        "B_r",
        1,
        b.iter().map(|x| format!("{:e}", x[0])),
    );
    data_array(
        s,
        "Float64",
        "B_z",
        1,
        b.iter().map(|x| format!("{:e}", x[1])),
    );
    data_array(
        s,
        "Float64",
        "|B|",
        1,
        b.iter().map(|x| format!("{:e}", x[0].hypot(x[1]))),
    );
    data_array(
        s,
        "Float64",
        "B",
        3,
        b.iter().map(|x| format!("{:e} {:e} 0", x[0], x[1])),
    );
}

/// A ParaView collection of `(time s, file relative to the .pvd)` entries: one time series.
pub fn pvd_text(entries: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n",
    );
    for (t, file) in entries {
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{}\"/>",
            xml_escape(file)
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

/// The solved mesh and field as Gmsh MSH 4.1 (module docs). Open with `gmsh field.msh` (the
/// data are views).
pub fn msh_text(data: &FieldData) -> String {
    let mesh = &data.mesh;
    let mut s = crate::mesh::export::to_gmsh_cells(mesh);
    let n = mesh.points.len();
    let header = |s: &mut String, kind: &str, name: &str, comps: usize, count: usize| {
        let _ = writeln!(s, "${kind}\n1\n\"{name}\"\n1\n0\n3\n0\n{comps}\n{count}");
    };
    if data.a_nodes.len() == n {
        header(&mut s, "NodeData", "A_phi (Wb/m)", 1, n);
        for (k, a) in data.a_nodes.iter().enumerate() {
            let _ = writeln!(s, "{} {a:e}", k + 1);
        }
        let _ = writeln!(s, "$EndNodeData");
        header(&mut s, "NodeData", "flux 2 pi r A_phi (Wb)", 1, n);
        for (k, (a, p)) in data.a_nodes.iter().zip(&mesh.points).enumerate() {
            let _ = writeln!(s, "{} {:e}", k + 1, 2.0 * std::f64::consts::PI * p[0] * a);
        }
        let _ = writeln!(s, "$EndNodeData");
        header(&mut s, "NodeData", "B nodal mean (T)", 3, n);
        for (k, b) in nodal_b(data).iter().enumerate() {
            let _ = writeln!(s, "{} {:e} {:e} 0", k + 1, b[0], b[1]);
        }
        let _ = writeln!(s, "$EndNodeData");
    }
    // element tags as to_gmsh_cells numbers them: triangles region by region from 1
    let nreg = mesh.region_names.len();
    let tags: Vec<usize> = (0..nreg)
        .flat_map(|k| (0..mesh.triangles.len()).filter(move |&c| mesh.cell_region[c] == k))
        .collect();
    let nc = tags.len();
    header(&mut s, "ElementData", "B at the centroid (T)", 3, nc);
    for (t, &c) in tags.iter().enumerate() {
        let b = data.cell_b_t[c];
        let _ = writeln!(s, "{} {:e} {:e} 0", t + 1, b[0], b[1]);
    }
    let _ = writeln!(s, "$EndElementData");
    header(&mut s, "ElementData", "|B| peak (T)", 1, nc);
    for (t, &c) in tags.iter().enumerate() {
        let _ = writeln!(s, "{} {:e}", t + 1, data.cell_b_peak_t[c]);
    }
    let _ = writeln!(s, "$EndElementData");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One P2 triangle carrying A_phi = B0 r / 2 (a uniform axial field B0).
    fn uniform(b0: f64) -> FieldData {
        let points = vec![
            [1.0, 0.0],
            [2.0, 0.0],
            [1.0, 1.0],
            [1.5, 0.0],
            [1.5, 0.5],
            [1.0, 0.5],
        ];
        let mesh = crate::mesh::Mesh {
            order: Order::Quadratic,
            gap_velocity: vec![0.0; 6],
            points,
            triangles: vec![[0, 1, 2]],
            midpoints: Some(vec![[3, 4, 5]]),
            cell_region: vec![0],
            region_names: vec!["yoke".into()],
            boundary: vec![],
            gap_m: 1e-4,
        };
        let a: Vec<f64> = mesh.points.iter().map(|p| b0 * p[0] / 2.0).collect();
        crate::fem::field_data_of(&mesh, &a, 0.1)
    }

    #[test]
    fn nodal_b_of_a_uniform_field_is_that_field_at_every_node() {
        let d = uniform(0.7);
        for b in nodal_b(&d) {
            assert!(b[0].abs() < 1e-12 && (b[1] - 0.7).abs() < 1e-12, "{b:?}");
        }
    }

    #[test]
    fn vtu_holds_quadratic_cells_named_arrays_and_region_names() {
        let d = uniform(0.7);
        let s = vtu_text(&d, &[("j_phi_a_per_m2", &[3.0])]);
        for needle in [
            "NumberOfPoints=\"6\" NumberOfCells=\"1\"",
            "Name=\"types\" NumberOfComponents=\"1\" format=\"ascii\">\n22",
            "Name=\"A_phi\"",
            "Name=\"|B|\"",
            "Name=\"region:yoke\"",
            "Name=\"j_phi_a_per_m2\"",
        ] {
            assert!(s.contains(needle), "{needle}\n{s}");
        }
        let p = pvd_text(&[(1e-4, "a.vtu".into()), (3e-4, "b.vtu".into())]);
        assert!(
            p.contains("timestep=\"1e-4\"") && p.contains("file=\"b.vtu\""),
            "{p}"
        );
    }
}
