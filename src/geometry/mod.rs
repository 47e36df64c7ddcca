//! Geometry files (TOML, lengths in mm) validated into [`Geometry`] (SI units, metres).
//!
//! CONTRACT (shared by all stages; extend, do not rename): the r-z half-plane, axis at r = 0,
//! z up. Regions are named; coordinates of moving regions may depend on the gap g (for example
//! the plate's z-range `3.0 + g .. 3.8 + g`). The whole TOML document is kept in
//! [`Geometry::raw`] so that later stages (mechanics, drive, servo sections) parse their own
//! sections from the same file, and design studies can edit any numeric value by its dotted
//! path and re-validate.

use thiserror::Error;

/// Typed errors of the geometry stage. Every variant names the file and the field.
#[derive(Debug, Error)]
pub enum GeometryError {
    #[error("{file}: {field}: {problem}")]
    Invalid {
        file: String,
        field: String,
        problem: String,
    },
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: TOML syntax: {message}")]
    Syntax { file: String, message: String },
}

/// A coordinate that may move with the gap: value = base + gap_factor * g (metres).
/// `gap_factor` is 0 for fixed coordinates and 1 for coordinates written `"X + g"`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Coord {
    pub base_m: f64,
    pub gap_factor: f64,
}

impl Coord {
    pub fn at(&self, gap_m: f64) -> f64 {
        self.base_m + self.gap_factor * gap_m
    }
}

/// The shape of a region in the r-z half-plane.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub enum Shape {
    /// [r0, r1] x [z0, z1].
    Rect {
        r0: Coord,
        r1: Coord,
        z0: Coord,
        z1: Coord,
    },
    /// A simple polygon, counter-clockwise vertices (r, z).
    Polygon(Vec<[Coord; 2]>),
}

/// A coil: N turns carrying the drive current, uniform current density N I / area.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Coil {
    pub turns: f64,
    pub wire_diameter_m: Option<f64>,
    pub resistance_ohm: Option<f64>,
}

/// A named region.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Region {
    pub name: String,
    /// Material name, resolved in [`Geometry::materials`].
    pub material: String,
    pub shape: Shape,
    /// True when any coordinate depends on the gap (moves with the plate).
    pub moving: bool,
    pub coil: Option<Coil>,
}

/// The working gap between stator and plate.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Gap {
    pub nominal_m: f64,
    pub min_m: f64,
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
}

/// The outer (far-field) boundary.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Outer {
    /// Extent of the air region from the origin, m (r in [0, extent], z in [-extent, extent]
    /// about the device).
    pub extent_m: f64,
    /// "dirichlet" (A = 0) or "asymptotic" (open-boundary condition).
    pub kind: String,
}

/// A validated geometry, SI units.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// The file name (for error messages).
    pub source: String,
    /// The whole document, for sections parsed by other stages.
    pub raw: toml::Table,
    pub regions: Vec<Region>,
    pub materials: crate::materials::MaterialLibrary,
    pub gap: Gap,
    pub outer: Outer,
    pub mesh: MeshControls,
}
