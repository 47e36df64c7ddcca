//! Plausibility limits: The geometry file: `[gap]`, `[outer]`, `[mesh]`, `[materials]`, `[[region]]`, `[[report.lines]]`.

use super::{Limit, Origin};

const WHY_E: &str = "no solid is stiffer than diamond (1050 GPa)";
const WHY_LENGTH: &str = "an HDD stiffness actuator and its air box fit in 100 mm; lengths of \
                          metres are a units mistake";
const WHY_STRENGTH: &str = "no engineering alloy is stronger than 10 GPa";

/// Size of a geometry file read.
pub const GEOMETRY_FILE_BYTES: Limit = Limit::new(
    &["geometry file", "merge: points/point-K.toml (file)"],
    "bytes",
    0.0,
    1048576.0,
    "the bundled files are a few kB; a study copies the parsed file once per point",
)
.whole();
/// The working gap and its sweep range.
pub const GAP_UM: Limit = Limit::new(
    &[
        "gap.nominal_um",
        "gap.min_um",
        "gap.max_um",
        "--gap-um",
        "--gaps-um",
    ],
    "um",
    0.1,
    10_000.0,
    "below 0.1 um a gap is within the surface roughness of machined steel; above 10 mm it is \
     no longer the actuator's air gap",
);
/// Every coordinate of a region.
pub const COORDINATE_MM: Limit = Limit::new(
    &["region.*.rect.*", "region.*.polygon.*.*"],
    "mm",
    -1000.0,
    1000.0,
    WHY_LENGTH,
);
/// The factor k of a coordinate written "X + k*g".
pub const GAP_FACTOR: Limit = Limit::new(
    &["region.*: k of a coordinate \"X + k*g\""],
    "",
    0.0,
    1.0,
    "a coordinate is fixed (k = 0) or moves with the plate (k = 1): the plate moves rigidly by \
     the gap g, so any other k would make the real gap k*g and the two force methods disagree",
)
.whole();
/// Vertices of one region's polygon, fillets included.
pub const POLYGON_VERTICES: Limit = Limit::new(
    &["region.*.polygon (vertices, fillet arcs included)"],
    "",
    3.0,
    1000.0,
    "the overlap and self-intersection checks grow with the square of the vertices (1000 take \
     about a second); an arc is drawn well with 16 segments per quarter",
)
.whole();
/// The outer boundary.
pub const OUTER_EXTENT_MM: Limit =
    Limit::new(&["outer.extent_mm"], "mm", 0.0, 1000.0, WHY_LENGTH).above();
/// Element sizes.
pub const MESH_SIZE_MM: Limit = Limit::new(
    &["mesh.size_mm", "mesh.fine_size_mm", "mesh.far_size_mm"],
    "mm",
    1e-4,
    1000.0,
    "elements below 0.1 um resolve nothing of a gap of >= 0.1 um and make degenerate \
     triangles next to mm-sized ones",
);
/// Grading of element sizes.
pub const MESH_GROWTH: Limit = Limit::new(
    &["mesh.growth"],
    "",
    1.0,
    3.0,
    "the ratio of neighbouring element sizes: above 1 (a graded mesh) and at most 3 (steeper \
     grading makes poorly shaped elements)",
)
.above();
/// Element layers across the gap.
pub const MESH_GAP_LAYERS: Limit = Limit::new(
    &["mesh.gap_layers"],
    "",
    1.0,
    1000.0,
    "at least one layer; 4 resolve the gap field, 1000 are only cost",
)
.whole();
/// A factor on every element size.
pub const MESH_SCALE: Limit = Limit::new(
    &[
        "mesh.refine",
        "design.mesh_scale",
        "--mesh-scale",
        "--refine",
    ],
    "",
    0.01,
    100.0,
    "100x finer or coarser than the file's sizes (< 1 refines); mesh.max_nodes still bounds \
     what a small factor asks for",
)
.default(1.0, Origin::Numerical);
/// Mesh scale of the fits' FEM solves.
pub const FIT_MESH_SCALE: Limit = Limit::new(
    &[
        "calibrate --mesh-scale",
        "calibrate --verify-mesh-scale",
        "check-force --mesh-scale",
    ],
    "",
    0.1,
    10.0,
    "a fit solves every target per parameter per iteration: 10x finer is already hours, 10x \
     coarser resolves no force",
);
/// Node budget.
pub const MESH_MAX_NODES: Limit = Limit::new(
    &["mesh.max_nodes"],
    "",
    100.0,
    5e7,
    "fewer than 100 nodes mesh nothing of the device; 5e7 nodes need about 100 GB",
)
.whole()
.default(2e6, Origin::Numerical);
/// Target of the mesh adaptation.
pub const MESH_TARGET_ERROR: Limit = Limit::new(
    &["mesh.target_error", "--tolerance"],
    "(relative)",
    1e-4,
    0.1,
    "the error estimate cannot resolve less than 1e-4, and more than 10 % is not a result; \
     the default 1e-3 is the bound a designer quotes (`[mesh] adapt = false` opts out)",
)
.default(1e-3, Origin::Numerical);
/// Relative permeability of a linear material.
pub const MU_R: Limit = Limit::new(
    &["materials.*.mu_r"],
    "",
    1.0,
    1e6,
    "diamagnetic materials are treated as mu_r = 1; the most permeable alloys (supermalloy) \
     reach 1e6",
);
/// Points of a B-H table.
pub const BH_POINTS: Limit = Limit::new(
    &["materials.*.bh (points)"],
    "",
    2.0,
    10_000.0,
    "a measured curve has tens of points; 10000 are read, more are a mistake",
)
.whole();
/// Polarisation B - mu0 H of every B-H point.
pub const BH_POLARIZATION_T: Limit = Limit::new(
    &["materials.*.bh (B - mu0 H)"],
    "T",
    -2.6,
    2.6,
    "no steel saturates above 2.45 T (Fe-Co alloys); more is a units mistake (gauss or mT for \
     tesla, or H not in A/m)",
);
/// Density of a material.
pub const DENSITY_KG_M3: Limit = Limit::new(
    &["materials.*.density_kg_m3", "spring.density_kg_m3"],
    "kg/m^3",
    0.0,
    25_000.0,
    "osmium, the densest element, has 22590 kg/m^3",
);
/// Young's modulus of a material (0: not a structural part).
pub const MATERIAL_E_GPA: Limit = Limit::new(
    &["materials.*.youngs_modulus_gpa"],
    "GPa",
    0.0,
    1200.0,
    WHY_E,
);
/// Poisson's ratio of a material (0: not given).
pub const MATERIAL_POISSON: Limit = Limit::new(
    &["materials.*.poisson"],
    "",
    0.0,
    0.5,
    "Poisson's ratio of an engineering material lies in [0, 0.5)",
)
.below();
/// Strengths of a material.
pub const MATERIAL_STRENGTH_MPA: Limit = Limit::new(
    &[
        "materials.*.yield_strength_mpa",
        "materials.*.fatigue_strength_mpa",
    ],
    "MPa",
    0.0,
    10_000.0,
    WHY_STRENGTH,
);
/// Electrical resistivity of a material.
pub const RESISTIVITY_OHM_M: Limit = Limit::new(
    &["materials.*.resistivity_ohm_m"],
    "ohm m",
    1e-8,
    1e18,
    "silver, the best conductor, has 1.6e-8 ohm m (0 would be a superconductor) and the best \
     insulators about 1e18; to model a part without eddy currents set eddy = false on its \
     region",
);
/// The densest packing of equal round wires, pi / (2 sqrt 3): the share of a winding window
/// that bare round copper can fill at most (hexagonal, orthocyclic packing). A coil whose turns
/// of its wire need more is refused ([`WIRE_DIAMETER_MM`]).
pub const ROUND_WIRE_FILL_MAX: f64 = 0.906_899_682_117_108_9;
/// Turns of a coil.
pub const TURNS: Limit = Limit::new(
    &["region.*.coil.turns"],
    "",
    1.0,
    1e9,
    "a winding has a whole number of turns, at least one (and at most what the window holds \
     in 10 um wire)",
)
.whole();
/// Wire diameter of a coil.
pub const WIRE_DIAMETER_MM: Limit = Limit::new(
    &["region.*.coil.wire_diameter_mm"],
    "mm",
    0.01,
    10.0,
    "magnet wire runs from AWG 56 (0.012 mm) to about 10 mm",
);
/// Resistance of a coil.
pub const COIL_RESISTANCE_OHM: Limit = Limit::new(
    &[
        "region.*.coil.resistance_ohm",
        "drive.coil_resistance_ohm",
        "transient --resistance-ohm",
    ],
    "ohm",
    0.0,
    1e6,
    "a coil of the device's size has ohms to kilo-ohms; 0 would draw infinite current",
)
.above();
/// Radius of a fillet.
pub const FILLET_RADIUS_MM: Limit = Limit::new(
    &["region.*.fillets.*.radius_mm"],
    "mm",
    0.0,
    1000.0,
    WHY_LENGTH,
)
.above();
/// Segments of a fillet arc.
pub const FILLET_SEGMENTS: Limit = Limit::new(
    &["region.*.fillets.*.segments"],
    "per quarter turn",
    2.0,
    1000.0,
    "16 segments per quarter turn draw an arc to 0.1 % of its radius",
)
.whole()
.default(16.0, Origin::Numerical);
/// Corner of a fillet.
pub const FILLET_CORNER: Limit = Limit::new(
    &["region.*.fillets.*.corner"],
    "",
    0.0,
    999.0,
    "a vertex index of the shape (counter-clockwise from 0)",
)
.whole();
/// Points of a report line.
pub const REPORT_LINE_POINTS: Limit = Limit::new(
    &["report.lines.*.points"],
    "",
    2.0,
    2000.0,
    "a line needs two points; 2000 already resolve any element along it",
)
.whole()
.default(201.0, Origin::Numerical);
/// Report lines.
pub const REPORT_LINES: Limit = Limit::new(
    &["[[report.lines]] (tables)"],
    "",
    0.0,
    20.0,
    "each line is a plot and a CSV per gap of the report",
)
.whole();
