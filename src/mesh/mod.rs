//! Triangular meshes of the r-z half-plane.
//!
//! CONTRACT (shared by all stages; extend, do not rename): [`Mesh`] is plain data; all
//! coordinates in metres, (r, z). Triangles are counter-clockwise. For quadratic (P2) meshes,
//! `points` holds the vertices followed by the edge midpoints and `midpoints[c]` gives the node
//! of the midpoints of edges (v0,v1), (v1,v2), (v2,v0) of cell c.
//!
//! Use: `let mm = mesh::build(&geom, Order::Quadratic, gap_m)?;` then `mm.at_gap(g)?` (or
//! `mm.points_at_gap(g)?`) for every gap of a sweep: same triangles, moved nodes, O(nodes).
//! `mesh::build_with(&geom, &geom.mesh.scaled(s), ..)` (s a [`MeshScale`](crate::geometry::MeshScale)) scales the whole size field by `f` for
//! convergence studies. [`MeshQuality::of`] reports angles, aspect ratios and elements per
//! region; [`export`] writes Gmsh 4.1 and VTK; `report::mesh_picture` draws the mesh.
//!
//! Two meshers (`mesh.method`): a graded tensor-product mesh (`structured.rs`, rectangles and
//! axis-aligned polygons) and a constrained Delaunay triangulation with refinement
//! (`delaunay.rs`, spade; any straight-edged polygon). Both morph with the same 1-D map of z.
//! `auto` (the default) takes the structured mesher whenever it applies: the choice and the
//! measurements behind it are in `validation/geometry_mesh.md`.

mod delaunay;
pub mod export;
pub mod quality;
pub mod refine;
mod structured;

/// The meshers' tolerance on coordinates, m: two region edges closer than this are one edge
/// (1e-9 of the domain's extent).
pub fn breakpoint_tolerance_m(geom: &crate::geometry::Geometry) -> f64 {
    1e-9 * geom.outer.extent_m
}
mod validation;
pub mod velocity;

use thiserror::Error;

pub use quality::{MeshQuality, RegionQuality, TriangulationShape};
pub use validation::validation_cases;

/// Typed errors of the mesh stage.
#[derive(Debug, Error)]
pub enum MeshError {
    /// spade refused a vertex (coordinates at the build gap, mm).
    #[error("Delaunay mesher: cannot insert ({r_mm:.6}, {z_mm:.6}) mm: {reason}")]
    Insert {
        /// Radius, mm.
        r_mm: f64,
        /// Height, mm.
        z_mm: f64,
        /// spade's error, as it prints it.
        reason: String,
    },
    /// A constraint (region edge or gap line) crosses another one; ends at the build gap, mm.
    #[error(
        "Delaunay mesher: the edge from ({from_r_mm:.6}, {from_z_mm:.6}) mm to ({to_r_mm:.6}, \
         {to_z_mm:.6}) mm crosses another region edge"
    )]
    CrossingEdge {
        /// Start radius, mm.
        from_r_mm: f64,
        /// Start height, mm.
        from_z_mm: f64,
        /// End radius, mm.
        to_r_mm: f64,
        /// End height, mm.
        to_z_mm: f64,
    },
    /// Triangles still exceeded the size field after `rounds` rounds of insertion.
    #[error("Delaunay mesher: the size field was not met after {rounds} rounds")]
    SizeFieldNotMet {
        /// Rounds of centroid insertion made.
        rounds: usize,
    },
    /// A triangle of zero area came out of the triangulation.
    #[error("Delaunay mesher produced a degenerate triangle")]
    DegenerateTriangle,
    /// A boundary edge (first node at (r, z), mm) that is neither on the axis nor on the
    /// outer boundary.
    #[error(
        "Delaunay mesher left a hole: boundary edge at ({r_mm:.6}, {z_mm:.6}) mm is not on the \
         outer boundary"
    )]
    Hole {
        /// Radius, mm.
        r_mm: f64,
        /// Height, mm.
        z_mm: f64,
    },
    /// Morphing the Delaunay mesh from its build gap to `gap_um` (um) inverts the element with
    /// a node at (r, z) (mm, at the morphed gap).
    #[error(
        "the Delaunay mesh built at gap {build_gap_um:.3} um inverts an element near \
         ({r_mm:.4}, {z_mm:.4}) mm when morphed to {gap_um:.3} um; build it nearer the middle of \
         the gap range or use mesh.method = \"structured\""
    )]
    MorphInverts {
        /// The gap the mesh was built at, um.
        build_gap_um: f64,
        /// Radius of the element's first node, mm.
        r_mm: f64,
        /// Height of the element's first node, mm.
        z_mm: f64,
        /// The gap it inverts at (an end of the gap range), um.
        gap_um: f64,
    },
    /// Two region z-coordinates (base mm + factor g) cross or coincide at `gap_um` (um) within
    /// the gap range.
    #[error(
        "z-edges {lower_mm:.4} mm + {lower_factor} g and {upper_mm:.4} mm + {upper_factor} g \
         cross or coincide at gap {gap_um:.3} um within the gap range; the gap morph needs \
         region edges that keep their order over the whole range"
    )]
    EdgesCross {
        /// Base height of the lower edge, mm.
        lower_mm: f64,
        /// Gap factor of the lower edge.
        lower_factor: f64,
        /// Base height of the upper edge, mm.
        upper_mm: f64,
        /// Gap factor of the upper edge.
        upper_factor: f64,
        /// The gap where they cross or coincide, um.
        gap_um: f64,
    },
    /// The material of a mesh region cannot be resolved.
    #[error("region {region:?}: {source}")]
    RegionMaterial {
        /// The mesh region's name.
        region: String,
        /// Why the material cannot be resolved.
        #[source]
        source: crate::materials::MaterialError,
    },
    /// A region the mesher cannot represent (its name and the problem).
    #[error("region {region:?}: {problem}")]
    Unsupported {
        /// The region's name.
        region: String,
        /// Why the mesher cannot represent it.
        problem: String,
    },
    /// The node estimate exceeds `mesh.max_nodes` (refused before meshing).
    #[error(
        "the requested mesh would have about {estimated_nodes:.3e} nodes, above the limit of \
         {max_nodes} (mesh.max_nodes): coarsen mesh.size_mm / fine_size_mm or raise the limit"
    )]
    TooLarge {
        /// Estimated node count.
        estimated_nodes: f64,
        /// The limit (`mesh.max_nodes`).
        max_nodes: usize,
    },
    /// The estimated memory exceeds the limit of the environment variable [`MEMORY_LIMIT_VAR`].
    #[error(
        "the requested mesh would have about {nodes:.3e} nodes and need about {gb:.2} GB to mesh \
         and solve ({bytes_per_node} bytes per node measured, x {threads} parallel solves), above \
         the memory limit of {limit_gb} GB (environment variable {MEMORY_LIMIT_VAR}): coarsen \
         the mesh or raise the limit",
        gb = *nodes * (*bytes_per_node as f64) * (*threads as f64) / 1e9
    )]
    Memory {
        /// Estimated node count.
        nodes: f64,
        /// Measured memory per node, bytes.
        bytes_per_node: usize,
        /// Parallel solves counted.
        threads: usize,
        /// The limit, GB.
        limit_gb: f64,
    },
    /// A flat or extremely stretched triangle.
    #[error("degenerate mesh: {0}")]
    Degenerate(String),
    /// A setting of the limits (environment variable) is malformed.
    #[error("{0}")]
    Limit(String),
    /// A gap outside the range the morphable mesh was built for.
    #[error("gap {gap_um:.4} um is outside the mesh's range [{min_um:.4}, {max_um:.4}] um")]
    GapOutOfRange {
        /// The gap asked for, um.
        gap_um: f64,
        /// Smallest valid gap, um.
        min_um: f64,
        /// Largest valid gap, um.
        max_um: f64,
    },
    /// A shape parameter that moves one region's edge off another region's edge it shares (a
    /// vertex or a face): varied alone it would change the mesh topology.
    #[error(
        "moving this value alone separates region {region:?} from {other} at ({r_mm:.4}, \
         {z_mm:.4}) mm (component {component}): they share that boundary, vary them together"
    )]
    ParameterTears {
        /// The region whose edge moves.
        region: String,
        /// The region (or "the axis or outer boundary") it would separate from.
        other: String,
        /// Radius of the node, mm.
        r_mm: f64,
        /// Height of the node, mm.
        z_mm: f64,
        /// "r" or "z".
        component: &'static str,
    },
    /// A mesh file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The mesh picture could not be drawn or encoded.
    #[error("picture: {0}")]
    Picture(String),
}

/// Element order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Order {
    /// P1: 3-node triangles (`linear`, as `design.element_order` spells it).
    #[serde(alias = "Linear")]
    Linear,
    /// P2: 6-node triangles, edge midpoints added (`quadratic`).
    #[serde(alias = "Quadratic")]
    Quadratic,
}

/// Kind of a boundary edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryKind {
    /// r = 0: A_phi = 0 by symmetry.
    Axis,
    /// The far-field boundary of the air region.
    Outer,
}

/// An edge on the boundary of the meshed domain.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BoundaryEdge {
    /// Its two vertex nodes.
    pub nodes: [usize; 2],
    /// Midpoint node for quadratic meshes.
    pub mid: Option<usize>,
    /// Which boundary it lies on.
    pub kind: BoundaryKind,
}

/// A conforming triangular mesh.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Mesh {
    /// Element order.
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
    /// Edges on the domain boundary (axis and outer).
    pub boundary: Vec<BoundaryEdge>,
    /// dz/dg of each point: 0 on fixed parts, 1 on parts moving with the gap, in between in the
    /// layers that stretch. Used for gap morphing and for virtual-work force.
    pub gap_velocity: Vec<f64>,
    /// The gap this mesh is at, m.
    pub gap_m: f64,
}

impl Mesh {
    /// Number of vertices (P1 nodes); for P2 the midpoints follow them in `points`.
    pub fn vertex_count(&self) -> usize {
        match &self.midpoints {
            None => self.points.len(),
            Some(m) => m
                .iter()
                .flatten()
                .copied()
                .min()
                .unwrap_or(self.points.len()),
        }
    }

    /// Signed area of triangle `c`, m^2 (> 0: counter-clockwise).
    pub fn triangle_area(&self, c: usize) -> f64 {
        let [a, b, d] = self.triangles[c].map(|k| self.points[k]);
        0.5 * ((b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]))
    }

    /// Total area of region `k` (index into `region_names`), m^2.
    pub fn region_area_m2(&self, k: usize) -> f64 {
        (0..self.triangles.len())
            .filter(|&c| self.cell_region[c] == k)
            .map(|c| self.triangle_area(c))
            .sum()
    }

    /// The material of each mesh region (same order as `region_names`; "air" is the library's
    /// `air`), or the name of a region whose material is unknown.
    pub fn region_materials<'g>(
        &self,
        geom: &'g crate::geometry::Geometry,
    ) -> Result<Vec<&'g crate::materials::Material>, MeshError> {
        self.region_names
            .iter()
            .map(|n| {
                let mat = geom.region(n).map(|r| r.material.as_str()).unwrap_or("air");
                geom.materials
                    .get(mat)
                    .map_err(|e| MeshError::RegionMaterial {
                        region: n.clone(),
                        source: e,
                    })
            })
            .collect()
    }

    /// Index of the region called `name` in `region_names`.
    pub fn region_index(&self, name: &str) -> Option<usize> {
        self.region_names.iter().position(|n| n == name)
    }

    /// The quadratic (P2) version of a linear mesh: one midpoint node per edge, appended after
    /// the vertices; `gap_velocity` of a midpoint is the mean of its ends (edges stay straight
    /// under morphing).
    pub fn to_quadratic(&self) -> Mesh {
        if self.order == Order::Quadratic {
            return self.clone();
        }
        let mut edges: Vec<(usize, usize, usize)> = Vec::with_capacity(3 * self.triangles.len());
        for (c, t) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                edges.push((a.min(b), a.max(b), 3 * c + k));
            }
        }
        edges.sort_unstable();
        let mut points = self.points.clone();
        let mut vel = self.gap_velocity.clone();
        let mut mids = vec![[0usize; 3]; self.triangles.len()];
        let mut boundary = self.boundary.clone();
        let mut on_boundary: std::collections::HashMap<(usize, usize), usize> = boundary
            .iter()
            .enumerate()
            .map(|(k, e)| ((e.nodes[0].min(e.nodes[1]), e.nodes[0].max(e.nodes[1])), k))
            .collect();
        let mut i = 0;
        while i < edges.len() {
            let (a, b, _) = edges[i];
            let id = points.len();
            points.push([
                0.5 * (self.points[a][0] + self.points[b][0]),
                0.5 * (self.points[a][1] + self.points[b][1]),
            ]);
            vel.push(0.5 * (self.gap_velocity[a] + self.gap_velocity[b]));
            let mut count = 0;
            while i < edges.len() && edges[i].0 == a && edges[i].1 == b {
                let slot = edges[i].2;
                mids[slot / 3][slot % 3] = id;
                i += 1;
                count += 1;
            }
            if count == 1 {
                if let Some(k) = on_boundary.remove(&(a, b)) {
                    boundary[k].mid = Some(id);
                }
            }
        }
        Mesh {
            order: Order::Quadratic,
            points,
            triangles: self.triangles.clone(),
            midpoints: Some(mids),
            cell_region: self.cell_region.clone(),
            region_names: self.region_names.clone(),
            boundary,
            gap_velocity: vel,
            gap_m: self.gap_m,
        }
    }
}

/// One mesh topology valid for every gap of a declared range: nodes move with
/// `z(g) = z(g0) + gap_velocity (g - g0)` (see the docs of `mesh/structured.rs`); O(nodes) per gap.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MorphableMesh {
    /// The mesh at the build gap `base.gap_m`.
    pub base: Mesh,
    /// Smallest gap the topology is valid for, m.
    pub min_gap_m: f64,
    /// Largest gap the topology is valid for, m.
    pub max_gap_m: f64,
    /// Element layers across the gap.
    pub gap_layers: usize,
    /// The mesher that built it (never `Auto`).
    pub method: crate::geometry::MeshMethod,
    /// The gap the mesher triangulated at, m: the Delaunay mesher triangulates with its gaps
    /// closed (0) and opens them into layers where it can, else at the build gap (so do the
    /// structured mesher and refinement). Its 25 deg angle limit holds at this gap, outside the
    /// gap layers.
    pub triangulated_gap_m: f64,
    /// The r-grid lines, m (structured meshes; empty for Delaunay meshes).
    pub r_lines_m: Vec<f64>,
    /// The z-grid lines at the build gap, m, and their dz/dg (structured meshes).
    pub z_lines_m: Vec<f64>,
    /// dz/dg of each z-grid line.
    pub z_line_velocity: Vec<f64>,
}

impl MorphableMesh {
    /// Checks that `gap_m` is in the valid range.
    pub fn check_gap(&self, gap_m: f64) -> Result<(), MeshError> {
        let tol = 1e-9 * self.max_gap_m;
        if !gap_m.is_finite() || gap_m < self.min_gap_m - tol || gap_m > self.max_gap_m + tol {
            return Err(MeshError::GapOutOfRange {
                gap_um: gap_m * 1e6,
                min_um: self.min_gap_m * 1e6,
                max_um: self.max_gap_m * 1e6,
            });
        }
        Ok(())
    }

    /// Node coordinates at gap `gap_m` (same order as `base.points`), m.
    pub fn points_at_gap(&self, gap_m: f64) -> Result<Vec<[f64; 2]>, MeshError> {
        self.check_gap(gap_m)?;
        let dg = gap_m - self.base.gap_m;
        Ok(self
            .base
            .points
            .iter()
            .zip(&self.base.gap_velocity)
            .map(|(p, v)| [p[0], p[1] + v * dg])
            .collect())
    }

    /// The mesh at gap `gap_m`: same topology, moved nodes.
    pub fn at_gap(&self, gap_m: f64) -> Result<Mesh, MeshError> {
        let points = self.points_at_gap(gap_m)?;
        Ok(Mesh {
            points,
            gap_m,
            ..self.base.clone()
        })
    }

    /// The same morphable mesh refined at the marked cells (conforming, see [`refine`]): valid
    /// for the same gap range, the refined nodes morph with it.
    pub fn refined(&self, marked: &[bool]) -> MorphableMesh {
        MorphableMesh {
            base: refine::refine(&self.base, marked),
            // the grid lines describe the unrefined structured mesh only
            r_lines_m: Vec::new(),
            z_lines_m: Vec::new(),
            z_line_velocity: Vec::new(),
            ..self.clone()
        }
    }

    /// The same morphable mesh with the marked cells split into four (conforming, see
    /// [`refine::refine_split`]): valid for the same gap range, the new nodes morph with it.
    pub fn split(&self, marked: &[bool]) -> MorphableMesh {
        MorphableMesh {
            base: refine::refine_split(&self.base, marked),
            r_lines_m: Vec::new(),
            z_lines_m: Vec::new(),
            z_line_velocity: Vec::new(),
            ..self.clone()
        }
    }

    /// The uniform refinement (every cell split into four, see [`refine::refine_uniform`]):
    /// valid for the same gap range, the new nodes morph with it.
    pub fn refined_uniformly(&self) -> MorphableMesh {
        MorphableMesh {
            base: refine::refine_uniform(&self.base),
            r_lines_m: Vec::new(),
            z_lines_m: Vec::new(),
            z_line_velocity: Vec::new(),
            ..self.clone()
        }
    }

    /// The mesher's guarantee, measured where it holds: angles and aspect ratios outside the
    /// gap layers at [`MorphableMesh::triangulated_gap_m`], and the layers' shape.
    pub fn triangulation_shape(&self) -> TriangulationShape {
        TriangulationShape::of(&self.base, self.triangulated_gap_m)
    }

    /// Quality report at gap `gap_m`.
    pub fn quality_at(&self, gap_m: f64) -> Result<MeshQuality, MeshError> {
        Ok(MeshQuality::of(&self.at_gap(gap_m)?, self.gap_layers))
    }
}

/// Meshes a geometry at build gap `gap_m` (the element sizes in the gap are designed for this
/// gap; the result morphs to any gap of `geom.gap`'s range). Fails with a typed error for gaps
/// outside the range, unsupported shapes and absurd sizes (checked before allocating).
pub fn build(
    geom: &crate::geometry::Geometry,
    order: Order,
    gap_m: f64,
) -> Result<MorphableMesh, MeshError> {
    build_with(geom, &geom.mesh, order, gap_m)
}

/// Environment variable of the memory limit, GB (decimal), default [`DEFAULT_MEMORY_LIMIT_GB`].
pub const MEMORY_LIMIT_VAR: &str = "STIFFACT_MEMORY_LIMIT_GB";
/// Default memory limit, GB: well below the 24 GB of the machines it runs on.
pub const DEFAULT_MEMORY_LIMIT_GB: f64 = 2.0;
/// Peak memory of one nonlinear solve per mesh node, bytes: measured 1.74-1.82 kB (P2) and
/// 2.0 kB (P1) of peak RSS per node for `stiffact solve` on the prototype at mesh scales 1, 0.5
/// and 0.35 (54 k to 424 k nodes), rounded up.
pub const BYTES_PER_NODE: usize = 2000;

/// The memory limit in GB, from [`MEMORY_LIMIT_VAR`].
pub fn memory_limit_gb() -> Result<f64, MeshError> {
    match std::env::var(MEMORY_LIMIT_VAR) {
        Err(_) => Ok(DEFAULT_MEMORY_LIMIT_GB),
        Ok(v) => match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() && x > 0.0 && x <= 1e4 => Ok(x),
            _ => Err(MeshError::Limit(format!(
                "environment variable {MEMORY_LIMIT_VAR}={v:?} must be a number of GB in (0, 1e4]"
            ))),
        },
    }
}

/// Largest triangle aspect ratio accepted (the bundled structured meshes reach ~330 at the
/// nominal gap and ~2000 morphed to 10 um; 1e6 means a size field spanning > 1e6 in length).
pub const MAX_ASPECT_RATIO: f64 = 1e6;
/// Largest triangle angle accepted, deg (a flat triangle has no usable gradient).
pub const MAX_ANGLE_DEG: f64 = 179.9;

/// Refuses a degenerate mesh: a flat triangle (angle near 180 deg, zero area) or an aspect
/// ratio above [`MAX_ASPECT_RATIO`] makes the stiffness matrix singular to rounding.
fn check_shape(m: &Mesh) -> Result<(), MeshError> {
    let mut worst = (0.0f64, 0.0f64, 0usize);
    for (c, t) in m.triangles.iter().enumerate() {
        let (_, max_angle, aspect) =
            quality::triangle_angles(m.points[t[0]], m.points[t[1]], m.points[t[2]]);
        let aspect = if aspect.is_finite() { aspect } else { f64::MAX };
        if aspect > worst.1 || max_angle > worst.0 {
            worst = (worst.0.max(max_angle), worst.1.max(aspect), c);
        }
    }
    if worst.0 > MAX_ANGLE_DEG || worst.1 > MAX_ASPECT_RATIO {
        let c = worst.2;
        return Err(MeshError::Degenerate(format!(
            "triangle {c} in region {:?}: largest angle {:.4} deg, aspect ratio {:.3e} (limits \
             {MAX_ANGLE_DEG} deg, {MAX_ASPECT_RATIO:e}): the mesh sizes (mesh.size_mm, \
             fine_size_mm, far_size_mm, refine) span too many orders of magnitude",
            m.region_names
                .get(m.cell_region[c])
                .map_or("?", String::as_str),
            worst.0,
            worst.1
        )));
    }
    Ok(())
}

/// Checks `nodes` (of the final order) against `mesh.max_nodes` and the memory limit, with
/// `threads` solves on the mesh at once.
fn check_budget(nodes: f64, max_nodes: usize, threads: usize) -> Result<(), MeshError> {
    if nodes > max_nodes as f64 {
        return Err(MeshError::TooLarge {
            estimated_nodes: nodes,
            max_nodes,
        });
    }
    let limit_gb = memory_limit_gb()?;
    if nodes * (BYTES_PER_NODE * threads) as f64 > limit_gb * 1e9 {
        return Err(MeshError::Memory {
            nodes,
            bytes_per_node: BYTES_PER_NODE,
            threads,
            limit_gb,
        });
    }
    Ok(())
}

/// [`build`] with explicit mesh controls, e.g. `geom.mesh.scaled(scale)` for a finer mesh; the
/// memory estimate counts rayon's whole pool of solves at once (see [`build_for`]).
pub fn build_with(
    geom: &crate::geometry::Geometry,
    controls: &crate::geometry::MeshControls,
    order: Order,
    gap_m: f64,
) -> Result<MorphableMesh, MeshError> {
    build_for(geom, controls, order, gap_m, usize::MAX)
}

/// The P1 mesh of `g` at `gap_m` by its mesher (`Auto`: structured where every region edge
/// is axis-aligned, Delaunay otherwise; `relabel` words a refusal): the method with (mesh,
/// gap layers, r lines, z lines with their gap velocity, the gap it was triangulated at).
#[allow(clippy::type_complexity)]
fn p1_mesh(
    g: &crate::geometry::Geometry,
    gap_m: f64,
    relabel: &dyn Fn(MeshError) -> MeshError,
) -> Result<
    (
        crate::geometry::MeshMethod,
        (Mesh, usize, Vec<f64>, Vec<(f64, f64)>, f64),
    ),
    MeshError,
> {
    let method = match g.mesh.method {
        crate::geometry::MeshMethod::Auto if structured::is_axis_aligned(g, gap_m) => {
            crate::geometry::MeshMethod::Structured
        }
        crate::geometry::MeshMethod::Auto => crate::geometry::MeshMethod::Delaunay,
        m => m,
    };
    let mesh = match method {
        crate::geometry::MeshMethod::Structured => {
            let grid = structured::grids(g, gap_m).map_err(relabel)?;
            let p1 = structured::mesh_from_grid(g, &grid, gap_m);
            let z = grid.z.iter().map(|l| (l.z0, l.v)).collect();
            (p1, grid.gap_layers, grid.r, z, gap_m)
        }
        _ => {
            let (p1, layers, at) = delaunay::mesh(g, gap_m).map_err(relabel)?;
            (p1, layers, Vec::new(), Vec::new(), at)
        }
    };
    Ok((method, mesh))
}

/// [`build_with`] for a caller that runs at most `parallel_solves` solves on the mesh at once
/// (e.g. a sweep's gaps): the memory estimate counts the threads that will really run, rayon's
/// pool clamped by that work (`RAYON_NUM_THREADS=1000` makes a one-point solve no larger).
pub fn build_for(
    geom: &crate::geometry::Geometry,
    controls: &crate::geometry::MeshControls,
    order: Order,
    gap_m: f64,
    parallel_solves: usize,
) -> Result<MorphableMesh, MeshError> {
    // Nodes per vertex: a P2 triangulation has V + E = 2V + T - 1 ~ 4V nodes (Euler).
    let per_vertex = match order {
        Order::Linear => 1.0,
        Order::Quadratic => 4.0,
    };
    let threads = rayon::current_num_threads().clamp(1, parallel_solves.max(1));
    let memory_nodes = memory_limit_gb()? * 1e9 / (BYTES_PER_NODE * threads) as f64;
    let max_nodes = controls.max_nodes;
    let node_budget = (max_nodes as f64).min(memory_nodes);
    // The meshers refuse, before allocating, a vertex count above this.
    let mut controls = controls.clone();
    controls.max_nodes = ((node_budget / per_vertex) as usize).max(1);
    let relabel = |e: MeshError| match e {
        MeshError::TooLarge {
            estimated_nodes, ..
        } => check_budget(estimated_nodes * per_vertex, max_nodes, threads)
            .err()
            .unwrap_or(MeshError::TooLarge {
                estimated_nodes: estimated_nodes * per_vertex,
                max_nodes,
            }),
        e => e,
    };
    let controls = &controls;
    geom.check_gap(gap_m)
        .map_err(|_| MeshError::GapOutOfRange {
            gap_um: gap_m * 1e6,
            min_um: geom.gap.min_m * 1e6,
            max_um: geom.gap.max_m * 1e6,
        })?;
    let g = crate::geometry::Geometry {
        mesh: controls.clone(),
        ..geom.clone()
    };
    let (method, (p1, gap_layers, r_lines_m, z_lines, triangulated_gap_m)) =
        p1_mesh(&g, gap_m, &relabel)?;
    let nodes = match order {
        Order::Linear => p1.points.len(),
        Order::Quadratic => 2 * p1.points.len() + p1.triangles.len().saturating_sub(1),
    };
    check_budget(nodes as f64, max_nodes, threads)?;
    check_shape(&p1)?;
    let base = match order {
        Order::Linear => p1,
        Order::Quadratic => p1.to_quadratic(),
    };
    let (z_lines_m, z_line_velocity): (Vec<f64>, Vec<f64>) = z_lines.into_iter().unzip();
    Ok(MorphableMesh {
        base,
        min_gap_m: geom.gap.min_m,
        max_gap_m: geom.gap.max_m,
        gap_layers,
        method,
        triangulated_gap_m,
        r_lines_m,
        z_lines_m,
        z_line_velocity,
    })
}

#[cfg(test)]
mod shape_tests {
    use super::*;

    fn one_triangle(c: [f64; 2]) -> Mesh {
        Mesh {
            order: Order::Linear,
            points: vec![[0.0, 0.0], [1e-3, 0.0], c],
            triangles: vec![[0, 1, 2]],
            midpoints: None,
            cell_region: vec![0],
            region_names: vec!["air".into()],
            boundary: Vec::new(),
            gap_velocity: vec![0.0; 3],
            gap_m: 0.0,
        }
    }

    #[test]
    fn a_flat_or_needle_triangle_is_refused_and_a_stretched_right_one_kept() {
        // Right triangle 1 mm x 1 um: aspect ~ 1e3, largest angle 90 deg (kept, as the
        // structured gap layers).
        assert!(check_shape(&one_triangle([0.0, 1e-6])).is_ok());
        // Apex 1e-12 m above the middle of the base: largest angle ~180 deg.
        let err = check_shape(&one_triangle([0.5e-3, 1e-12])).unwrap_err();
        assert!(err.to_string().contains("largest angle"), "{err}");
        // Right triangle 1 mm x 1e-12 m: aspect ~ 1e9.
        assert!(check_shape(&one_triangle([0.0, 1e-12])).is_err());
    }
}

#[cfg(test)]
mod error_tests {
    use super::MeshError;

    #[test]
    fn typed_mesher_errors_print_the_place_in_mm_and_the_remedy() {
        let e = MeshError::CrossingEdge {
            from_r_mm: 1.0,
            from_z_mm: 2.5,
            to_r_mm: 3.0,
            to_z_mm: 2.5,
        };
        assert_eq!(
            e.to_string(),
            "Delaunay mesher: the edge from (1.000000, 2.500000) mm to (3.000000, 2.500000) mm \
             crosses another region edge"
        );
        let e = MeshError::MorphInverts {
            build_gap_um: 100.0,
            r_mm: 1.5,
            z_mm: 3.0,
            gap_um: 10.0,
        };
        assert_eq!(
            e.to_string(),
            "the Delaunay mesh built at gap 100.000 um inverts an element near (1.5000, 3.0000) \
             mm when morphed to 10.000 um; build it nearer the middle of the gap range or use \
             mesh.method = \"structured\""
        );
        let e = MeshError::EdgesCross {
            lower_mm: 3.0,
            lower_factor: 1.0,
            upper_mm: 3.0,
            upper_factor: 0.5,
            gap_um: 0.0,
        };
        assert!(e
            .to_string()
            .starts_with("z-edges 3.0000 mm + 1 g and 3.0000 mm + 0.5 g cross or coincide"));
    }
}
