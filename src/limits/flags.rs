//! Plausibility limits: Command-line flags.

use super::{Limit, Origin};

const WHY_CURRENT: &str = "the magnetic solver's limit; the actuator is driven with about \
                           0.15 A";

/// A drive current.
pub const CURRENT_A: Limit = Limit::new(
    &[
        "--current-a",
        "--currents-a",
        "design.sweep_currents_a",
        "--measured (current_a)",
    ],
    "A",
    -1e4,
    1e4,
    WHY_CURRENT,
);
/// Values of one list flag.
pub const LIST_VALUES: Limit = Limit::new(
    &["--gaps-um, --currents-a (values)"],
    "",
    1.0,
    100.0,
    "each value is a solve per value of the other list",
)
.whole();
/// Points of a sweep.
pub const SWEEP_POINTS: Limit = Limit::new(
    &["sweep (gaps x currents)"],
    "",
    1.0,
    1000.0,
    "each point is a nonlinear solve (about a second)",
)
.whole();
/// End of the transient.
pub const T_END_MS: Limit = Limit::new(
    &["transient --t-end-ms", "transient --off-ms"],
    "ms",
    0.0,
    1000.0,
    "the plate reaches the carriage within about a millisecond; beyond 1 s the run only \
     exhausts its step budget",
)
.above()
.default(2.0, Origin::Numerical);
/// Local-error tolerance of the transient.
pub const RTOL: Limit = Limit::new(
    &["transient --rtol"],
    "",
    1e-8,
    0.1,
    "below 1e-8 the steps chase the Newton tolerance; above 10 % the steps are not a solution",
)
.default(1e-4, Origin::Numerical);
/// Snapshots of the transient.
pub const SNAPSHOTS: Limit = Limit::new(
    &["transient --snapshots-ms (times)"],
    "",
    0.0,
    20.0,
    "each snapshot is three files of about 1 MB and a step landed on it",
)
.whole();
/// Spacing of the snapshot times (from each other and from t = 0).
pub const SNAPSHOT_SPACING_MS: Limit = Limit::new(
    &["transient --snapshots-ms (spacing)"],
    "ms",
    0.001,
    1000.0,
    "the file names resolve 1 ns and a step shorter than 1 us resolves nothing of the \
     millisecond transient",
);
/// The f1 values of the servo study.
pub const F1_HZ: Limit = Limit::new(
    &["servo --f1", "optimize --require f1_hz"],
    "Hz",
    0.0,
    1e5,
    "the carriage's first mode is tens to hundreds of Hz; above 100 kHz the plant is no model",
)
.above();
/// Values of `--f1`.
pub const F1_VALUES: Limit = Limit::new(
    &["servo --f1 (values)"],
    "",
    1.0,
    1000.0,
    "each value is a servo evaluation",
)
.whole();
/// Damping ratios of the servo flags.
pub const SERVO_ZETA: Limit = Limit::new(
    &[
        "servo --zeta-free",
        "servo --zeta-engaged",
        "optimize --require zeta1",
    ],
    "",
    0.0,
    1.0,
    "a resonance mode has a damping ratio in (0, 1]; above 1 it is no mode",
)
.above();
/// Gain of the displacement estimate.
pub const K_ESTIMATOR: Limit = Limit::new(
    &["servo --k-estimator"],
    "",
    -1e6,
    1e6,
    "the paper's gain K is of order 1",
);
/// Samples of a Monte Carlo study.
pub const MONTE_CARLO: Limit = Limit::new(
    &["study --monte-carlo"],
    "",
    2.0,
    10_000.0,
    "two samples make a spread; each sample is a design evaluation",
)
.whole();
/// Points of a study (grid or samples); also `total_points` of a study record read back.
pub const STUDY_POINTS: Limit = Limit::new(
    &[
        "study (points)",
        "study.json, monte_carlo.json total_points",
    ],
    "",
    1.0,
    10_000.0,
    "each point is a design evaluation",
)
.whole();
/// Shards of a study.
pub const SHARDS: Limit = Limit::new(
    &[
        "study --shard I/N (N)",
        "merge (directories)",
        "shard.count, shard.index",
    ],
    "",
    1.0,
    10_000.0,
    "one shard per point of the largest study",
)
.whole();
/// Fitted parameters.
pub const FIT_PARAMS: Limit = Limit::new(
    &["calibrate --fit, check-force --fit (parameters)"],
    "",
    1.0,
    20.0,
    "each parameter costs one magnetic sweep per iteration for its Jacobian column",
)
.whole();
/// Targets of a calibration.
pub const TARGETS: Limit = Limit::new(
    &["calibrate --target (targets)"],
    "",
    1.0,
    100.0,
    "each target is a model evaluation per parameter per iteration",
)
.whole();
/// SIGMA of a target relative to its VALUE.
pub const TARGET_SIGMA: Limit = Limit::new(
    &["calibrate --target SIGMA / |VALUE|"],
    "",
    1e-9,
    1e3,
    "no measurement of this device is known to 1 part in 1e9 (the solver's own error is about \
     1e-4), and a sigma 1000 times the value constrains nothing",
);
/// The worst miss of a target (in its sigmas) a calibration accepts.
pub const TARGET_MISS_SIGMA: Limit = Limit::new(
    &["calibrate (fitted target - VALUE) / SIGMA"],
    "sigma",
    -3.0,
    3.0,
    "a fit that misses a target by more than 3 of its sigmas does not reproduce it: the \
     calibration fails (exit 1) naming the target",
);
/// Levenberg-Marquardt iterations.
pub const MAX_ITERATIONS: Limit = Limit::new(
    &["calibrate --max-iterations"],
    "",
    1.0,
    1000.0,
    "a fit converges in a few iterations; each costs a model evaluation per parameter",
)
.whole()
.default(30.0, Origin::Numerical);
/// Model evaluations of an optimisation (all rounds).
pub const MAX_EVALUATIONS: Limit = Limit::new(
    &["optimize --max-evaluations"],
    "",
    2.0,
    10_000.0,
    "the start and at least one step; each evaluation solves the design model, so ten thousand \
     already take hours",
)
.whole()
.default(100.0, Origin::Numerical);
/// Rounds of an optimisation.
pub const MAX_ROUNDS: Limit = Limit::new(
    &["optimize --max-rounds"],
    "",
    1.0,
    20.0,
    "each round re-adapts the mesh where the last one ended and runs transients for the \
     operating time; the rounds end after a few, when one ends inside its move limits",
)
.whole()
.default(10.0, Origin::Numerical);
/// Move limit of an optimisation round, as a share of each variable's range.
pub const MOVE_LIMIT: Limit = Limit::new(
    &["optimize --move-limit"],
    "",
    0.0,
    1.0,
    "a share of each variable's range: at 0 nothing moves, and 1 already lets one round cross \
     the whole range",
)
.above()
.default(0.2, Origin::Numerical);
/// Variables of an optimisation.
pub const OPTIMIZE_VARIABLES: Limit = Limit::new(
    &["optimize --vary (variables)"],
    "",
    1.0,
    30.0,
    "each variable adds a column to every gradient of the design model; pareto.json's size cap \
     counts 30 a point",
)
.whole();
/// Points of a Pareto front; also `front.n` of a Pareto record read back.
pub const PARETO_POINTS: Limit = Limit::new(
    &[
        "optimize --pareto --points",
        "pareto.json front.n, total_points",
    ],
    "",
    2.0,
    100.0,
    "the two anchors first; each point is one optimisation (minutes)",
)
.whole()
.default(5.0, Origin::Numerical);
/// Rows printed per quantity by `sensitivities`.
pub const SENSITIVITY_TOP: Limit = Limit::new(
    &["sensitivities --top"],
    "",
    1.0,
    1000.0,
    "rows printed per quantity, largest first; --json and --out hold every row",
)
.whole()
.default(10.0, Origin::Numerical);
/// A required contact force.
pub const REQUIRED_FORCE_N: Limit = Limit::new(
    &[
        "optimize --require contact_force_n",
        "requirements.contact_force_min_n",
    ],
    "N",
    0.0,
    1000.0,
    "the actuator pulls about 2 N at 0.15 A; below 0 N a \"contact\" would admit a plate pulled \
     away from the carriage, and no 15 mm device reaches 1 kN",
);
/// A required operating time.
pub const REQUIRED_TIME_S: Limit = Limit::new(
    &[
        "optimize --require operating_time_s",
        "requirements.operating_time_max_s",
    ],
    "s",
    0.0,
    1.0,
    "the plate reaches the carriage within about a millisecond; the transient that judges it \
     runs at most 1 s (transient --t-end-ms)",
)
.above();
/// A required ratio (stick margin, fatigue safety factor, 120 Hz current ratio).
pub const REQUIRED_RATIO: Limit = Limit::new(
    &[
        "optimize --require stick_margin",
        "optimize --require spring_safety_factor_fatigue",
        "optimize --require current_120hz_ratio",
        "requirements.stick_margin_min",
        "requirements.fatigue_safety_factor_min",
        "requirements.current_120hz_ratio_max",
    ],
    "",
    0.0,
    1e6,
    "ratios of positive quantities, of order 1 to 100 for this device",
);
/// A required stroke or NRPE reduction.
pub const REQUIRED_REDUCTION_PCT: Limit = Limit::new(
    &[
        "optimize --require stroke_reduction_pct",
        "optimize --require nrpe_reduction_pct",
    ],
    "%",
    -1000.0,
    100.0,
    "a reduction is at most 100 % (nothing left); below -1000 % (eleven times the single-stage \
     servo's) no servo is designed",
);
/// A required gain margin.
pub const REQUIRED_GAIN_MARGIN_DB: Limit = Limit::new(
    &[
        "optimize --require dsa_gain_margin_db",
        "optimize --require sas_gain_margin_db",
        "requirements.dsa_gain_margin_min_db",
    ],
    "dB",
    0.0,
    100.0,
    "a loop's gain margin is tens of dB (the paper asks for 6 dB); a required margin below 0 dB \
     would admit a loop past its stability limit",
);
/// A required phase margin.
pub const REQUIRED_PHASE_MARGIN_DEG: Limit = Limit::new(
    &[
        "optimize --require dsa_phase_margin_deg",
        "optimize --require sas_phase_margin_deg",
        "requirements.dsa_phase_margin_min_deg",
    ],
    "deg",
    0.0,
    180.0,
    "a phase margin lies within 180 deg (the paper asks for 30 deg); a required margin below \
     0 deg would admit a loop past its stability limit",
);
/// A required actuator size.
pub const REQUIRED_SIZE_MM: Limit = Limit::new(
    &[
        "optimize --require actuator_height_mm",
        "optimize --require actuator_outer_diameter_mm",
        "requirements.total_height_max_mm",
        "requirements.diameter_max_mm",
    ],
    "mm",
    0.0,
    2000.0,
    "every coordinate lies within 1000 mm (region.*.rect.*), so no size exceeds 2000 mm",
)
.above();
/// A required volume of magnetic material.
pub const REQUIRED_VOLUME_MM3: Limit = Limit::new(
    &["optimize --require magnet_volume_mm3"],
    "mm^3",
    0.0,
    1e10,
    "every region lies within 1000 mm of the axis and of z = 0 (2 pi 1000^3 = 6.3e9 mm^3)",
);
/// A required copper fill factor of a coil (its turns' bare-wire cross-section over the
/// window's area in the r-z plane).
pub const REQUIRED_FILL_FACTOR: Limit = Limit::new(
    &[
        "optimize --require coil_fill_factor",
        "requirements.coil_fill_factor_max",
    ],
    "",
    0.0,
    super::geometry::ROUND_WIRE_FILL_MAX,
    "equal round wires pack at most hexagonally, pi / (2 sqrt 3) = 0.9069 of the window in \
     bare copper (orthocyclic winding); a larger bound admits more copper than round wire can \
     hold, and a bound of 0 no winding at all",
)
.above();
