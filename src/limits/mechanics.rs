//! Plausibility limits: The mechanics sections of a design file: `[spring]`, `[moving]`, `[contact]`, `[carriage]`, `[drive]`.

use super::{Limit, Origin};

const WHY_CURRENT: &str = "the magnetic solver's limit; the actuator is driven with about \
                           0.15 A";
const WHY_DAMPING: &str = "above critical damping (1) a part no longer rings; no flat spring \
                           or carriage in air is damped that much";
const WHY_E: &str = "no solid is stiffer than diamond (1050 GPa)";
const WHY_LENGTH: &str = "an HDD stiffness actuator and its air box fit in 100 mm; lengths of \
                          metres are a units mistake";
const WHY_NU: &str = "Poisson's ratio of a stable isotropic solid lies in (-1, 0.5)";
const WHY_STRENGTH: &str = "no engineering alloy is stronger than 10 GPa";

/// Arms of the cross spring.
pub const SPRING_ARMS: Limit = Limit::new(
    &["spring.arms"],
    "",
    2.0,
    64.0,
    "a flat spring needs two arms to guide the shaft; 64 arms are a membrane",
)
.whole()
.default(4.0, Origin::Paper);
/// `[[spring.arm]]` tables.
pub const SPRING_ARM_TABLES: Limit = Limit::new(
    &["[[spring.arm]] (tables)"],
    "",
    1.0,
    64.0,
    "one to 64 arms (the frame model is dense)",
)
.whole();
/// Points of one `[[spring.arm]]`.
pub const SPRING_ARM_POINTS: Limit = Limit::new(
    &["spring.arm.*.points_mm (points)"],
    "",
    2.0,
    1000.0,
    "an arm runs from the hub to the ring through at most 1000 points",
)
.whole();
/// Coordinates of `[[spring.arm]]` points.
pub const SPRING_ARM_POINT_MM: Limit = Limit::new(
    &["spring.arm.*.points_mm"],
    "mm",
    -1000.0,
    1000.0,
    WHY_LENGTH,
);
/// Hub radius of the cross spring.
pub const SPRING_HUB_RADIUS_MM: Limit =
    Limit::new(&["spring.hub_radius_mm"], "mm", 0.0, 1000.0, WHY_LENGTH)
        .above()
        .default(1.5, Origin::Assumed("no spring drawing in the paper"));
/// Inner radius of the clamped ring.
pub const SPRING_RING_RADIUS_MM: Limit =
    Limit::new(&["spring.ring_radius_mm"], "mm", 0.0, 1000.0, WHY_LENGTH)
        .above()
        .default(6.5, Origin::Assumed("inside the 15 mm outer diameter"));
/// Width of the spring's arms.
pub const SPRING_ARM_WIDTH_MM: Limit = Limit::new(
    &["spring.arm_width_mm", "spring.arm.*.width_mm"],
    "mm",
    0.01,
    100.0,
    "no arm narrower than 10 um is etched or stamped (its stiffness vanishes with its width), \
     and one wider than 100 mm is no arm of this device",
)
.default(1.5, Origin::Assumed("round value; not fitted to k"));
/// Thickness of the spring sheet.
pub const SPRING_THICKNESS_MM: Limit = Limit::new(
    &["spring.thickness_mm", "spring.arm.*.thickness_mm"],
    "mm",
    0.005,
    5.0,
    "spring sheet is rolled from 5 um to a few mm; thicker, a flat spring is a block and its \
     beam model meaningless",
)
.default(0.1, Origin::Assumed("typical spring sheet"));
/// Young's modulus of the spring, the shaft, the tip and the carriage.
pub const SPRING_E_GPA: Limit =
    Limit::new(&["spring.youngs_modulus_gpa"], "GPa", 0.0, 1200.0, WHY_E)
        .above()
        .derived("from the material library (spring.material)");
/// Poisson's ratio of the spring.
pub const SPRING_POISSON: Limit = Limit::new(&["spring.poisson"], "", -1.0, 0.5, WHY_NU)
    .above()
    .below()
    .derived("from the material library (spring.material)");
/// Strengths of the spring material.
pub const SPRING_STRENGTH_MPA: Limit = Limit::new(
    &["spring.proof_strength_mpa", "spring.fatigue_strength_mpa"],
    "MPa",
    0.0,
    10_000.0,
    WHY_STRENGTH,
)
.above()
.derived("from the material library (spring.material)");
/// Tensile strength of the spring material.
pub const SPRING_TENSILE_MPA: Limit = Limit::new(
    &["spring.tensile_strength_mpa"],
    "MPa",
    0.0,
    10_000.0,
    WHY_STRENGTH,
)
.above()
.default(590.0, Origin::Handbook);
/// Beam elements per arm segment.
pub const SPRING_ELEMENTS: Limit = Limit::new(
    &["spring.elements_per_segment"],
    "",
    1.0,
    1000.0,
    "beam elements per arm segment; 6 already converge the stiffness",
)
.whole()
.default(6.0, Origin::Numerical);
/// Override of the spring's axial stiffness.
pub const SPRING_AXIAL_K: Limit = Limit::new(
    &["spring.axial_stiffness_n_per_m"],
    "N/m",
    0.0,
    1e10,
    "the paper's spring has 5000 N/m; 1e10 N/m would not move under any force of the device",
)
.above();
/// Nodes of the spring's frame model.
pub const FRAME_NODES: Limit = Limit::new(
    &["spring (frame nodes: arms x segments x elements_per_segment)"],
    "",
    1.0,
    1000.0,
    "the frame stiffness is dense, 6 dofs per node: 1000 nodes need 2 x 288 MB",
)
.whole();
/// Moving mass.
pub const MOVING_MASS_G: Limit = Limit::new(
    &["moving.mass_g"],
    "g",
    0.0,
    1000.0,
    "the plate and shaft of the device weigh about a gram; a kilogram is a units mistake",
)
.above()
.derived("from the geometry's moving regions");
/// Extra moving mass.
pub const MOVING_EXTRA_MASS_G: Limit = Limit::new(
    &["moving.extra_mass_g"],
    "g",
    0.0,
    1000.0,
    "the plate and shaft of the device weigh about a gram; a kilogram is a units mistake",
)
.default(0.0, Origin::Assumed("spring hub and glue neglected"));
/// Diametral moment of inertia of the moving part.
pub const MOVING_INERTIA_KG_MM2: Limit = Limit::new(
    &["moving.diametral_inertia_kg_mm2"],
    "kg mm^2",
    0.0,
    1e6,
    "a gram over millimetres is 1e-3 kg mm^2",
)
.above()
.derived("from the geometry's moving regions");
/// Shaft diameter.
pub const SHAFT_DIAMETER_MM: Limit =
    Limit::new(&["moving.shaft_diameter_mm"], "mm", 0.0, 1000.0, WHY_LENGTH)
        .above()
        .derived("2 x the shaft region's outer radius, else 2.0 (ASSUMED)");
/// Height of the contact end above the spring plane.
pub const TIP_HEIGHT_MM: Limit =
    Limit::new(&["moving.tip_height_mm"], "mm", 0.0, 1000.0, WHY_LENGTH)
        .above()
        .default(
            3.6,
            Origin::Assumed("spring plane to contact end, not in the paper"),
        );
/// Young's modulus of the shaft.
pub const SHAFT_E_GPA: Limit = Limit::new(
    &["moving.shaft_youngs_modulus_gpa"],
    "GPa",
    0.0,
    1200.0,
    WHY_E,
)
.above()
.default(71.0, Origin::Handbook);
/// Poisson's ratio of the shaft.
pub const SHAFT_POISSON: Limit = Limit::new(&["moving.shaft_poisson"], "", -1.0, 0.5, WHY_NU)
    .above()
    .below()
    .default(0.33, Origin::Handbook);
/// Damping ratio of the plate on its spring.
pub const MOVING_DAMPING: Limit = Limit::new(&["moving.damping_ratio"], "", 0.0, 1.0, WHY_DAMPING)
    .default(0.02, Origin::Assumed("not measured in the paper"));
/// Travel to the carriage.
pub const CLEARANCE_UM: Limit = Limit::new(
    &["contact.clearance_um"],
    "um",
    0.0,
    10_000.0,
    "the travel to the carriage, smaller than the gap (itself at most 10 mm)",
)
.above()
.default(50.0, Origin::Paper);
/// Radius of a spherical tip.
pub const TIP_RADIUS_MM: Limit =
    Limit::new(&["contact.tip_radius_mm"], "mm", 0.0, 1000.0, WHY_LENGTH)
        .above()
        .default(2.0, Origin::Assumed("crowned shaft tip"));
/// Land radius of a flat tip's face.
pub const FACE_RADIUS_MM: Limit =
    Limit::new(&["contact.face_radius_mm"], "mm", 0.0, 1000.0, WHY_LENGTH).above();
/// Friction coefficient of the contact.
pub const FRICTION: Limit = Limit::new(
    &["contact.friction_coefficient"],
    "",
    0.0,
    10.0,
    "dry metal pairs have 0.1-1.4; above 10 it is adhesion, not friction",
)
.above()
.default(0.3, Origin::Assumed("Al on Al with surface films"));
/// Young's modulus of the tip.
pub const TIP_E_GPA: Limit = Limit::new(
    &["contact.tip_youngs_modulus_gpa"],
    "GPa",
    0.0,
    1200.0,
    WHY_E,
)
.above()
.default(71.0, Origin::Handbook);
/// Poisson's ratio of the tip.
pub const TIP_POISSON: Limit = Limit::new(&["contact.tip_poisson"], "", -1.0, 0.5, WHY_NU)
    .above()
    .below()
    .default(0.33, Origin::Handbook);
/// Young's modulus of the carriage surface.
pub const CARRIAGE_E_GPA: Limit = Limit::new(
    &["contact.carriage_youngs_modulus_gpa"],
    "GPa",
    0.0,
    1200.0,
    WHY_E,
)
.above()
.default(71.0, Origin::Assumed("aluminium carriage"));
/// Poisson's ratio of the carriage surface.
pub const CARRIAGE_POISSON: Limit =
    Limit::new(&["contact.carriage_poisson"], "", -1.0, 0.5, WHY_NU)
        .above()
        .below()
        .default(0.33, Origin::Assumed("aluminium carriage"));
/// Distance of the contact from the carriage pivot.
pub const RADIUS_FROM_PIVOT_MM: Limit = Limit::new(
    &["contact.radius_from_pivot_mm"],
    "mm",
    0.0,
    1000.0,
    WHY_LENGTH,
)
.above()
.default(17.0, Origin::Paper);
/// Carriage vibration amplitude at the contact point.
pub const AIRFLOW_NM: Limit = Limit::new(
    &["contact.airflow_amplitude_nm"],
    "nm",
    0.0,
    1e6,
    "air-flow vibration of a carriage is tens of nm; 1 mm would be a crash",
)
.above()
.default(50.0, Origin::Assumed("not given by the paper"));
/// Hysteretic loss factor of the support path.
pub const LOSS_FACTOR: Limit = Limit::new(
    &["contact.loss_factor"],
    "",
    0.0,
    1.0,
    "a loss factor above 1 dissipates more than the energy stored per radian: no solid contact \
     does",
)
.default(0.02, Origin::Assumed("not measured"));
/// Carriage moment of inertia.
pub const CARRIAGE_INERTIA: Limit = Limit::new(
    &["carriage.inertia_kg_m2"],
    "kg m^2",
    0.0,
    1.0,
    "a 3.5-inch carriage has about 6.4e-6 kg m^2; 1 kg m^2 is a flywheel",
)
.above()
.default(
    6.4e-6,
    Origin::Assumed("textbook 3.5-inch carriage; the paper gives no J"),
);
/// Equivalent mass at the head.
pub const CARRIAGE_MASS_KG: Limit = Limit::new(
    &["carriage.equivalent_mass_kg"],
    "kg",
    0.0,
    100.0,
    "the HDD benchmark plant's equivalent mass is 1e-3 kg",
)
.above();
/// Head radius for the equivalent mass.
pub const HEAD_RADIUS_MM: Limit =
    Limit::new(&["carriage.head_radius_mm"], "mm", 0.0, 1000.0, WHY_LENGTH).above();
/// The carriage's own first mode.
pub const CARRIAGE_MODE_HZ: Limit = Limit::new(
    &["carriage.own_mode_hz"],
    "Hz",
    0.0,
    1e5,
    "the benchmark carriage's first mode is 90 Hz; above 100 kHz nothing of the servo remains",
)
.above()
.default(90.0, Origin::Paper);
/// The carriage's own damping ratio.
pub const CARRIAGE_DAMPING: Limit =
    Limit::new(&["carriage.own_damping_ratio"], "", 0.0, 1.0, WHY_DAMPING)
        .default(0.5, Origin::Paper);
/// Supply voltage.
pub const SUPPLY_VOLTAGE_V: Limit = Limit::new(
    &["drive.supply_voltage_v", "transient --voltage-v"],
    "V",
    0.0,
    1000.0,
    "the paper's supply is 5 V; the coil's magnet wire is not insulated for more than 1 kV",
)
.above()
.default(5.0, Origin::Paper);
/// Operating current that sets the series resistance.
pub const OPERATING_CURRENT_A: Limit =
    Limit::new(&["drive.operating_current_a"], "A", 0.0, 1e4, WHY_CURRENT)
        .above()
        .default(0.145, Origin::Paper);
/// Series resistance of the drive.
pub const SERIES_RESISTANCE_OHM: Limit = Limit::new(
    &["drive.series_resistance_ohm"],
    "ohm",
    0.0,
    1e9,
    "a series resistor of the drive circuit (ohms to kilo-ohms)",
)
.derived("V / operating_current_a - the coil's resistance");
/// Current of the contact-force estimate.
pub const CONTACT_CURRENT_A: Limit =
    Limit::new(&["drive.contact_current_a"], "A", 0.0, 1e4, WHY_CURRENT)
        .above()
        .default(0.15, Origin::Paper);
/// Frequency of the sine test.
pub const SINE_FREQUENCY_HZ: Limit = Limit::new(
    &["drive.sine_frequency_hz"],
    "Hz",
    1.0,
    1e5,
    "the paper's sine test is at 50 Hz; 3 periods below 1 Hz exceed the integrator's step \
     budget, and above 100 kHz the rigid plate on a spring is no model",
)
.default(50.0, Origin::Paper);
/// Amplitude of the sine test.
pub const SINE_AMPLITUDE_A: Limit =
    Limit::new(&["drive.sine_amplitude_a"], "A", 0.0, 1e4, WHY_CURRENT)
        .above()
        .derived("0.5 x the static pull-in current (ASSUMED: Fig. 12 gives no amplitude)");
/// Hold of the voltage step.
pub const HOLD_MS: Limit = Limit::new(
    &["drive.hold_ms"],
    "ms",
    0.0,
    1000.0,
    "the plate settles within milliseconds; a longer hold only exhausts the transient's step \
     budget",
)
.above()
.derived("8 electrical time constants after contact");
