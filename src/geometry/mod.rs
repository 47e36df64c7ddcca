//! Geometry files (TOML, lengths in mm) validated into [`Geometry`] (SI units, metres).
//!
//! CONTRACT (shared by all stages; extend, do not rename): the r-z half-plane, axis at r = 0,
//! z up. Regions are named; coordinates of moving regions may depend on the gap g (for example
//! the plate's z-range `3.0 + g .. 3.8 + g`). The whole document is deserialised once into a
//! [`crate::schema::DesignFile`] (which refuses unknown sections and keys); this module
//! validates its geometry sections. The typed document is kept in [`Geometry::doc`] for the
//! stages that read other sections (mechanics, the mesh command); the TOML table is kept in
//! [`Geometry::raw`] only for the editors, which change a value by its dotted path and
//! validate the edited document again (`design::input::DesignInput::from_table`).
//!
//! # Error control: `mesh.target_error`, `mesh.adapt`, `--tolerance`
//! Every file is solved to a tolerance on the relative error of force and flux linkage: the
//! mesh is adapted until the two-level bound of every solve (`fem::twolevel`,
//! `fem::estimate::BOUND_SAFETY` times the difference to the uniformly refined mesh) is within
//! it (`fem::Problem::for_range`), and the design's gap x current model is sampled to the same
//! tolerance (`design::model`). Three cases, one rule each ([`MeshControls::target_error`],
//! [`MeshControls::start_factor`]):
//! - `target_error = E` (1e-4 to 0.1): tolerance E; the `[mesh]` sizes (times `refine`) are
//!   the adaptation's start mesh.
//! - no `target_error`: tolerance [`DEFAULT_TARGET_ERROR`] = 1e-3; the sizes are read as the
//!   fixed mesh such a file was written for, and the adaptation starts from them times
//!   [`DEFAULT_START_COARSENING`] = 6 (what the bundled files write as `refine = 6`; the
//!   transient's start rule, `fem::transient::adapt`). Starting from the written sizes would
//!   only add nodes: the adaptation refines, it never coarsens (reference geometry, sweep
//!   10/62.4/200 um x 0.05/0.15/0.6 A at 1e-3: 109,813 nodes and 54.6 s CPU from its
//!   hand-tuned sizes, 7,427 nodes and 4.7 s from 6x them, both within 1e-3).
//! - `adapt = false`: no adaptation; the sizes (times `refine`) are the mesh, every solve
//!   reports the recovered estimate (an indicator, not a bound). `adapt = false` together with
//!   `target_error` is refused (one of them is a mistake).
//!
//! Why 1e-3: it is the order a designer quotes the actuator's force and flux linkage to (the
//! prototype's contact force, 2.29 N, to a few mN; the measured forces of the paper scatter by
//! more). The two-level estimate is a bound (its factor `BOUND_SAFETY` puts the effectivity
//! between 1.2 and 2 in the asymptotic range, validation/fem.md), so the default is the error
//! wanted, not half of it as the older recovered estimate needed. A tighter default costs
//! every run without a reader using it: the bound's fine level quadruples each solve, and each
//! halving of the tolerance adds refinements. The transient's default is the same number
//! (`fem::transient::adapt::DEFAULT_TOLERANCE`), so a design carries one tolerance.
//!
//! The command-line `--tolerance REL` of every solving command replaces the tolerance for the
//! run ([`Geometry::with_tolerance`]: the document is edited as if the file said
//! `target_error = REL`, with its start mesh kept; the same limit as the key, refused naming
//! the flag), and turns the adaptation on for a file with `adapt = false`.

mod file;
mod fillet;
mod validate;

use crate::schema::{DesignFile, SchemaError};
use thiserror::Error;

pub use crate::schema::{MeshMethod, OuterKind};
pub use file::{
    GAP_RANGE_UM, MAX_BH_POINTS, MAX_LENGTH_MM, MAX_POLARIZATION_T, MIN_MESH_SIZE_MM,
    MIN_WIRE_DIAMETER_M,
};
pub use validate::{point_in_polygon, polygons_overlap, segment_distance, signed_area};

/// Typed errors of the geometry stage. Every variant names the file and the field.
#[derive(Debug, Error)]
pub enum GeometryError {
    /// A value or combination of values the geometry stage refuses.
    #[error("{file}: {field}: {problem}")]
    Invalid {
        /// The geometry file.
        file: String,
        /// The field, as a dotted path (`regions[2].coil.turns`).
        field: String,
        /// What is wrong, with the value and the accepted range.
        problem: String,
    },
    /// The file cannot be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The geometry file.
        file: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not fit the schema (TOML syntax, unknown section or key, wrong type,
    /// refused duplicate key): names the file, the line and the key.
    #[error("{0}")]
    Schema(#[from] SchemaError),
}

impl From<crate::limits::Refusal> for GeometryError {
    fn from(r: crate::limits::Refusal) -> Self {
        GeometryError::Invalid {
            field: r.field(),
            file: r.file.unwrap_or_default(),
            problem: r.problem,
        }
    }
}

/// A coordinate that may move with the gap: value = base + gap_factor * g (metres).
/// `gap_factor` is 0 for fixed coordinates and 1 for coordinates written `"X + g"` (the file
/// reader accepts no other factor: [`crate::limits::geometry::GAP_FACTOR`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Coord {
    /// Value at zero gap, m.
    pub base_m: f64,
    /// dz/dg (or dr/dg): 0 fixed, 1 moving with the plate.
    pub gap_factor: f64,
}

impl Coord {
    /// The coordinate at gap `gap_m` (m), m.
    pub fn at(&self, gap_m: f64) -> f64 {
        self.base_m + self.gap_factor * gap_m
    }
}

/// The shape of a region in the r-z half-plane.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// [r0, r1] x [z0, z1].
    Rect {
        /// Inner radius.
        r0: Coord,
        /// Outer radius.
        r1: Coord,
        /// Bottom.
        z0: Coord,
        /// Top.
        z1: Coord,
    },
    /// A simple polygon, counter-clockwise vertices (r, z).
    Polygon(Vec<[Coord; 2]>),
}

/// A coil: N turns carrying the drive current, uniform current density N I / area.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Coil {
    /// Number of turns (the drive current flows N times through the region).
    pub turns: f64,
    /// Wire diameter, m (file `wire_diameter_mm`; informative, for the fill factor).
    pub wire_diameter_m: Option<f64>,
    /// Coil resistance, ohm (file `resistance_ohm`; used by the drive when given).
    pub resistance_ohm: Option<f64>,
}

/// The bare copper cross-section of `turns` turns of round wire of diameter `d` (m): N pi d^2
/// / 4, m^2 (what the coil's fill factor puts over its window).
pub fn bare_copper_m2(turns: f64, d: f64) -> f64 {
    turns * std::f64::consts::PI * d * d / 4.0
}

/// A named region.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Region {
    /// Region name as in the file (unique; `air` is the surrounding air).
    pub name: String,
    /// Material name, resolved in [`Geometry::materials`].
    pub material: String,
    /// The shape at zero gap, coordinates that may move with the gap.
    pub shape: Shape,
    /// True when any coordinate depends on the gap (moves with the plate).
    pub moving: bool,
    /// The winding, when the region carries the drive current.
    pub coil: Option<Coil>,
    /// Eddy currents allowed in this region (file key `eddy`, default true; transient solver
    /// only: a conducting material with `eddy = false` models a laminated or slotted part).
    pub eddy: bool,
}

/// The working gap between stator and plate.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Gap {
    /// Nominal (rest) gap, m.
    pub nominal_m: f64,
    /// Smallest gap the meshes and sweeps must cover, m.
    pub min_m: f64,
    /// Largest gap the meshes and sweeps must cover, m.
    pub max_m: f64,
}

/// Mesh controls from the file.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MeshControls {
    /// Global (largest) element size inside the device, m.
    pub size_m: f64,
    /// Element layers across the gap (at least).
    pub gap_layers: usize,
    /// Geometric growth rate of element sizes away from refined lines (> 1).
    pub growth: f64,
    /// Element size at region edges and corners (the refined lines), m.
    pub fine_size_m: f64,
    /// Largest element size in the far air, m.
    pub far_size_m: f64,
    /// Refuse to build meshes with more nodes than this (absurd requests).
    pub max_nodes: usize,
    /// Which mesher builds the mesh.
    pub method: MeshMethod,
    /// The relative error bound of force and flux linkage the mesh is adapted to
    /// (`fem::Problem::for_range`): `mesh.target_error`, else [`DEFAULT_TARGET_ERROR`];
    /// `None`: `mesh.adapt = false`, the sizes as given (see the module docs).
    pub target_error: Option<f64>,
    /// Factor from the sizes above to the adaptation's start mesh: 1 when the file sets
    /// `mesh.target_error` (its sizes are the start mesh), else [`DEFAULT_START_COARSENING`]
    /// (the sizes are a fixed mesh; the transient's start mesh uses the same factor).
    pub start_factor: f64,
}

/// The tolerance of a file without `mesh.target_error` (relative bound on force and flux
/// linkage; see the module docs for why 1e-3): the default of
/// [`crate::limits::geometry::MESH_TARGET_ERROR`].
pub const DEFAULT_TARGET_ERROR: f64 = match crate::limits::geometry::MESH_TARGET_ERROR.default {
    crate::limits::Default::Value(v, _) => v,
    _ => panic!("mesh.target_error has a default"),
};

/// The coarsening of a file's sizes the adaptation starts from when the file has no
/// `mesh.target_error` (its sizes then describe the fixed mesh it was written for).
pub const DEFAULT_START_COARSENING: f64 = 6.0;

/// A factor on every element size of a mesh (< 1 refines, > 1 coarsens), validated once:
/// the one type behind `mesh.refine`, `[design] mesh_scale`, `FemSettings::mesh_scale` and every
/// `--mesh-scale` / `--refine` flag, so all of them accept the same range
/// [`MeshScale::MIN`, `MeshScale::MAX`]. (The node budget `mesh.max_nodes` still guards the
/// size of what a small factor asks for.)
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "f64", into = "f64")]
pub struct MeshScale(f64);

impl MeshScale {
    /// Smallest accepted factor (100x finer than the file's sizes; [`crate::limits::geometry::MESH_SCALE`]).
    pub const MIN: f64 = crate::limits::geometry::MESH_SCALE.min;
    /// Largest accepted factor (100x coarser than the file's sizes).
    pub const MAX: f64 = crate::limits::geometry::MESH_SCALE.max;
    /// The file's sizes as they are.
    pub const ONE: MeshScale = MeshScale(1.0);

    /// Validates a factor: finite and in [`MIN`](Self::MIN), [`MAX`](Self::MAX); the error
    /// text states the problem (callers prefix the file/flag and field).
    pub fn new(factor: f64) -> Result<MeshScale, String> {
        if factor.is_finite() && (Self::MIN..=Self::MAX).contains(&factor) {
            Ok(MeshScale(factor))
        } else {
            Err(format!(
                "{factor} is not a mesh scale factor in [{}, {}] (< 1 refines, > 1 coarsens)",
                Self::MIN,
                Self::MAX
            ))
        }
    }

    /// The factor.
    pub fn get(self) -> f64 {
        self.0
    }

    /// `factor` applied on top of this scale (a flag's factor on the file's `[design]
    /// mesh_scale`), validated as [`MeshScale::new`].
    pub fn then(self, factor: f64) -> Result<MeshScale, String> {
        MeshScale::new(self.0 * factor)
    }
}

impl Default for MeshScale {
    fn default() -> Self {
        MeshScale::ONE
    }
}

impl TryFrom<f64> for MeshScale {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        MeshScale::new(v)
    }
}

impl From<MeshScale> for f64 {
    fn from(s: MeshScale) -> f64 {
        s.0
    }
}

impl std::str::FromStr for MeshScale {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| format!("{s:?} is not a number"))?;
        MeshScale::new(v)
    }
}

impl std::fmt::Display for MeshScale {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl MeshControls {
    /// Default node budget.
    pub const DEFAULT_MAX_NODES: usize = 2_000_000;
    /// Accepted range of `mesh.target_error`: below 1e-4 the estimate itself (effectivity
    /// 0.8-4.5, validation/fem.md section 7) cannot tell the error apart; above 0.1 the mesh
    /// is not worth the name.
    pub const TARGET_ERROR_RANGE: (f64, f64) = (
        crate::limits::geometry::MESH_TARGET_ERROR.min,
        crate::limits::geometry::MESH_TARGET_ERROR.max,
    );

    /// The whole size field multiplied by `factor` (< 1 refines), for convergence studies
    /// (`factor` = 2, 1, 0.5, 0.25): every size is scaled, the grading slope `growth - 1` too
    /// (sizes grow linearly with distance, so h(x) scales exactly), and the gap layers are
    /// divided by `factor` (rounded up, at least 1).
    pub fn scaled(&self, scale: MeshScale) -> MeshControls {
        let factor = scale.get();
        MeshControls {
            size_m: self.size_m * factor,
            gap_layers: ((self.gap_layers as f64 / factor).ceil() as usize).clamp(1, 100_000),
            growth: 1.0 + (self.growth - 1.0) * factor,
            fine_size_m: self.fine_size_m * factor,
            far_size_m: self.far_size_m * factor,
            max_nodes: self.max_nodes,
            method: self.method,
            target_error: self.target_error,
            start_factor: self.start_factor,
        }
    }

    /// The controls of the adaptation's start mesh: these times [`MeshControls::start_factor`]
    /// (capped at [`MeshScale::MAX`]), with a start factor of 1; without adaptation
    /// (`target_error` `None`) these as they are, the mesh the solves run on.
    pub fn start(&self) -> MeshControls {
        if self.target_error.is_none() {
            return self.clone();
        }
        let f = self.start_factor.min(MeshScale::MAX);
        let mut c = match MeshScale::new(f) {
            Ok(s) if f != 1.0 => self.scaled(s),
            _ => self.clone(),
        };
        c.start_factor = 1.0;
        c
    }
}

/// The outer (far-field) boundary.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Outer {
    /// Extent of the air region from the origin, m (r in [0, extent], z in [-extent, extent]
    /// about the device).
    pub extent_m: f64,
    /// Dirichlet (A = 0) or asymptotic (open-boundary condition).
    pub kind: OuterKind,
}

/// A validated geometry, SI units.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// The file name (for error messages).
    pub source: String,
    /// The whole document, deserialised once ([`Geometry::from_document`]): the sections
    /// other stages read (`mechanics::MechanicsInput::from_geometry`, `[drive]` for the mesh
    /// command). It is the file as read: code that changes a typed field below (a mesh
    /// scale) does not change it.
    pub doc: std::sync::Arc<DesignFile>,
    /// The same document as a TOML table, kept only to be edited: a value is changed by its
    /// dotted path and the edited table validated again ([`Geometry::from_table`]). Its
    /// editors: `--tolerance` ([`Geometry::with_tolerance`], `DesignInput::with_tolerance`),
    /// studies and Monte Carlo (`design::study`, `cli::study`), `calibrate`, `check-force`,
    /// the optimiser's morph and variables (`design::shape`, `design::size`,
    /// `design::design_model`), the moved file values of the sensitivities and the chain rule
    /// (`design::sensitivities`, `design::chain`); and the report keeps it as the record of
    /// its inputs (`design::evaluate`). Every other reader reads [`Geometry::doc`] or the
    /// typed fields; `tests/integration/modules.rs` refuses a read of `raw` elsewhere.
    pub raw: toml::Table,
    /// The regions in file order (air excluded).
    pub regions: Vec<Region>,
    /// The materials named by the regions.
    pub materials: crate::materials::MaterialLibrary,
    /// The working gap and its range.
    pub gap: Gap,
    /// The outer (air) boundary.
    pub outer: Outer,
    /// Mesh controls (`[mesh]`).
    pub mesh: MeshControls,
}

impl Shape {
    /// The shape as a counter-clockwise polygon at gap `gap_m`, (r, z) in m.
    pub fn polygon_at(&self, gap_m: f64) -> Vec<[f64; 2]> {
        match self {
            Shape::Rect { r0, r1, z0, z1 } => {
                let (a, b, c, d) = (r0.at(gap_m), r1.at(gap_m), z0.at(gap_m), z1.at(gap_m));
                vec![[a, c], [b, c], [b, d], [a, d]]
            }
            Shape::Polygon(p) => p.iter().map(|v| [v[0].at(gap_m), v[1].at(gap_m)]).collect(),
        }
    }

    /// The vertices as coordinates, in order (a rectangle's counter-clockwise from (r0, z0):
    /// the same order as [`Shape::polygon_at`]).
    pub fn vertices(&self) -> Vec<[Coord; 2]> {
        match self {
            Shape::Rect { r0, r1, z0, z1 } => {
                vec![[*r0, *z0], [*r1, *z0], [*r1, *z1], [*r0, *z1]]
            }
            Shape::Polygon(p) => p.clone(),
        }
    }

    /// Signed area (m^2, > 0 counter-clockwise) at gap `gap_m`.
    pub fn area_at(&self, gap_m: f64) -> f64 {
        validate::signed_area(&self.polygon_at(gap_m))
    }

    /// All coordinates of the shape.
    pub fn coords(&self) -> Vec<Coord> {
        file::shape_coords(self).collect()
    }

    /// The z-coordinates of the shape (rectangle edges or polygon vertices).
    pub fn z_coords(&self) -> Vec<Coord> {
        match self {
            Shape::Rect { z0, z1, .. } => vec![*z0, *z1],
            Shape::Polygon(p) => p.iter().map(|v| v[1]).collect(),
        }
    }
}

impl Geometry {
    /// Reads and validates a geometry file.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Geometry, GeometryError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        check_file_size(path)?;
        let text = std::fs::read_to_string(path).map_err(|source| GeometryError::Io {
            file: name.clone(),
            source,
        })?;
        Geometry::from_str(&text, &name)
    }

    /// Largest geometry file read, bytes (the bundled ones are a few kB; a study copies the
    /// parsed file once per point).
    pub const MAX_FILE_BYTES: u64 = crate::limits::geometry::GEOMETRY_FILE_BYTES.max as u64;

    /// Parses and validates a geometry document; `source_name` names it in errors. The whole
    /// document must fit the schema; only the geometry sections are validated here.
    #[allow(clippy::should_implement_trait)]
    pub fn from_str(text: &str, source_name: &str) -> Result<Geometry, GeometryError> {
        let (doc, raw) = DesignFile::parse(text, source_name)?;
        Geometry::from_document(doc, raw, source_name)
    }

    /// Validates an already parsed document (design studies edit values and call this again).
    pub fn from_table(raw: toml::Table, source_name: &str) -> Result<Geometry, GeometryError> {
        let doc = DesignFile::from_table(&raw, source_name)?;
        Geometry::from_document(doc, raw, source_name)
    }

    /// Validates the geometry sections of a deserialised document and keeps it
    /// ([`Geometry::doc`]); `raw` is the same document as a TOML table (kept for the editors).
    pub fn from_document(
        doc: DesignFile,
        raw: toml::Table,
        source_name: &str,
    ) -> Result<Geometry, GeometryError> {
        let ctx = crate::limits::Source::file(source_name);
        let gap = file::read_gap(&ctx, &doc)?;
        let outer = file::read_outer(&ctx, &doc)?;
        let mesh = file::read_mesh(&ctx, &doc)?;
        let materials = file::read_materials(&ctx, &doc)?;
        let mut regions = file::read_regions(&ctx, &doc)?;
        validate::validate(&ctx, &mut regions, &materials, &gap, &outer)?;
        Ok(Geometry {
            source: source_name.to_string(),
            doc: std::sync::Arc::new(doc),
            raw,
            regions,
            materials,
            gap,
            outer,
            mesh,
        })
    }

    /// The geometry solved to `tolerance` instead of the file's (`--tolerance`): the document
    /// edited by [`set_tolerance`] and validated again (so a study or fit that re-validates
    /// the document keeps it).
    pub fn with_tolerance(&self, tolerance: f64) -> Result<Geometry, GeometryError> {
        let mut raw = self.raw.clone();
        set_tolerance(&mut raw, tolerance);
        Geometry::from_table(raw, &self.source)
    }

    /// The region called `name`.
    pub fn region(&self, name: &str) -> Option<&Region> {
        self.regions.iter().find(|r| r.name == name)
    }

    /// The regions carrying a coil.
    pub fn coils(&self) -> impl Iterator<Item = &Region> {
        self.regions.iter().filter(|r| r.coil.is_some())
    }

    /// Checks that `gap_m` lies in the declared range.
    pub fn check_gap(&self, gap_m: f64) -> Result<(), GeometryError> {
        let tol = 1e-9 * self.gap.max_m;
        if !gap_m.is_finite() || gap_m < self.gap.min_m - tol || gap_m > self.gap.max_m + tol {
            // shortest form: 1e308 um as "1e308", not its 309 digits
            let um = |m: f64| {
                if m.is_finite() {
                    crate::format::um(m)
                } else {
                    format!("{}", m * 1e6)
                }
            };
            return Err(GeometryError::Invalid {
                file: self.source.clone(),
                field: "gap".into(),
                problem: format!(
                    "gap {} um is outside the declared range [{}, {}] um",
                    um(gap_m),
                    um(self.gap.min_m),
                    um(self.gap.max_m)
                ),
            });
        }
        Ok(())
    }
}

/// Edits a document to be solved to `tolerance`: `mesh.target_error = tolerance`; a document
/// without `target_error` (or with `adapt = false`) also gets `refine` times
/// [`DEFAULT_START_COARSENING`] and loses `adapt`, so its start mesh is the one its default
/// adaptation starts from (see the module docs). The value is checked by the validator.
pub fn set_tolerance(raw: &mut toml::Table, tolerance: f64) {
    let Some(toml::Value::Table(m)) = raw.get_mut("mesh") else {
        return;
    };
    if !m.contains_key("target_error") {
        let refine = match m.get("refine") {
            Some(toml::Value::Float(v)) => *v,
            Some(toml::Value::Integer(v)) => *v as f64,
            _ => 1.0,
        };
        let start = (refine * DEFAULT_START_COARSENING).min(MeshScale::MAX);
        m.insert("refine".into(), toml::Value::Float(start));
        m.remove("adapt");
    }
    m.insert("target_error".into(), toml::Value::Float(tolerance));
}

/// Refuses a geometry file above [`Geometry::MAX_FILE_BYTES`] before reading it.
pub fn check_file_size(path: &std::path::Path) -> Result<(), GeometryError> {
    let name = path.display().to_string();
    let len = std::fs::metadata(path)
        .map_err(|source| GeometryError::Io {
            file: name.clone(),
            source,
        })?
        .len();
    if len > Geometry::MAX_FILE_BYTES {
        return Err(GeometryError::Invalid {
            file: name,
            field: "(file)".into(),
            problem: format!(
                "{len} bytes; a geometry file is at most {} bytes (is it the right file?)",
                Geometry::MAX_FILE_BYTES
            ),
        });
    }
    Ok(())
}
