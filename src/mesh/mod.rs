//! Triangular meshes of the r-z half-plane.
//!
//! CONTRACT (shared by all stages; extend, do not rename): [`Mesh`] is plain data; all
//! coordinates in metres, (r, z). Triangles are counter-clockwise. For quadratic (P2) meshes,
//! `points` holds the vertices followed by the edge midpoints and `midpoints[c]` gives the node
//! of the midpoints of edges (v0,v1), (v1,v2), (v2,v0) of cell c.

use thiserror::Error;

/// Typed errors of the mesh stage.
#[derive(Debug, Error)]
pub enum MeshError {
    #[error("{0}")]
    Invalid(String),
}

/// Element order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Order {
    Linear,
    Quadratic,
}

/// Kind of a boundary edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum BoundaryKind {
    /// r = 0: A_phi = 0 by symmetry.
    Axis,
    /// The far-field boundary of the air region.
    Outer,
}

/// An edge on the boundary of the meshed domain.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BoundaryEdge {
    pub nodes: [usize; 2],
    /// Midpoint node for quadratic meshes.
    pub mid: Option<usize>,
    pub kind: BoundaryKind,
}

/// A conforming triangular mesh.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Mesh {
    pub order: Order,
    /// (r, z), m.
    pub points: Vec<[f64; 2]>,
    /// Vertex triangles, counter-clockwise.
    pub triangles: Vec<[usize; 3]>,
    /// P2 only: midpoint nodes of edges (v0,v1), (v1,v2), (v2,v0).
    pub midpoints: Option<Vec<[usize; 3]>>,
    /// Region index of each triangle, into `region_names`.
    pub cell_region: Vec<usize>,
    /// Region names as in the geometry file, plus "air" for the surrounding air.
    pub region_names: Vec<String>,
    pub boundary: Vec<BoundaryEdge>,
    /// dz/dg of each point: 0 on fixed parts, 1 on parts moving with the gap, in between in the
    /// layers that stretch. Used for gap morphing and for virtual-work force.
    pub gap_velocity: Vec<f64>,
    /// The gap this mesh is at, m.
    pub gap_m: f64,
}
