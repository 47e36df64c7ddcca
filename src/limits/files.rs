//! Plausibility limits: Files read besides the design file: measured points, spectra, maps, study records, reports.

use super::Limit;

const WHY_CURRENT: &str = "the magnetic solver's limit; the actuator is driven with about \
                           0.15 A";

/// Size of a `--measured` CSV.
pub const MEASURED_BYTES: Limit = Limit::new(
    &["--measured (file)"],
    "bytes",
    0.0,
    1048576.0,
    "at most 200 rows are read",
)
.whole();
/// Rows of a `--measured` CSV.
pub const MEASURED_ROWS: Limit = Limit::new(
    &["--measured (rows)"],
    "",
    1.0,
    200.0,
    "each row is a model evaluation",
)
.whole();
/// Size of a PSD table.
pub const PSD_BYTES: Limit = Limit::new(
    &["servo --spectrum-* (file)"],
    "bytes",
    0.0,
    8388608.0,
    "at most 100000 rows are read",
)
.whole();
/// Rows of a PSD table.
pub const PSD_ROWS: Limit = Limit::new(
    &["servo --spectrum-* (rows)"],
    "",
    2.0,
    100_000.0,
    "a measured spectrum has thousands of lines",
)
.whole();
/// A PSD value.
pub const PSD_M2_PER_HZ: Limit = Limit::new(
    &["servo --spectrum-* (psd)"],
    "m^2/Hz",
    0.0,
    1e-8,
    "a carriage's position noise PSD is below 1e-8 m^2/Hz (10 um rms over 1 Hz)",
);
/// A PSD frequency.
pub const PSD_FREQUENCY_HZ: Limit = Limit::new(
    &["servo --spectrum-* (frequency)"],
    "Hz",
    0.0,
    1e6,
    "the servo's band ends at tens of kHz",
);
/// Size of a `--map` file.
pub const MAP_BYTES: Limit = Limit::new(
    &["mechanics --map (file)"],
    "bytes",
    0.0,
    16777216.0,
    "the maps stiffact writes are a few kB (at most 100 x 100 entries)",
)
.whole();
/// Gaps or currents of a `--map`.
pub const MAP_GRID: Limit = Limit::new(
    &["mechanics --map gaps_m, currents_a (values)"],
    "",
    2.0,
    1000.0,
    "the map is interpolated between at least 2 values",
)
.whole();
/// A gap of a `--map`.
pub const MAP_GAP_M: Limit = Limit::new(
    &["mechanics --map gaps_m"],
    "m",
    1e-7,
    1e-2,
    "the gap range of a geometry file (0.1 um to 10 mm)",
);
/// A current of a `--map`.
pub const MAP_CURRENT_A: Limit =
    Limit::new(&["mechanics --map currents_a"], "A", 0.0, 1e4, WHY_CURRENT);
/// A force of a `--map` (attractive, full revolution).
pub const MAP_FORCE_N: Limit = Limit::new(
    &["mechanics --map force_n"],
    "N",
    0.0,
    1e5,
    "the magnetic force on a soft-steel plate is attractive (never negative), and a \
     polarisation of 2.6 T over a face 100 mm in radius pulls 8.5e4 N (the prototype pulls \
     about 2 N)",
);
/// A flux linkage of a `--map`.
pub const MAP_FLUX_LINKAGE_WB: Limit = Limit::new(
    &["mechanics --map flux_linkage_wb"],
    "Wb",
    0.0,
    1e3,
    "the flux linkage grows from 0 with the current (the prototype links about 2 mWb); 1000 \
     Wb would saturate a core of square metres",
);
/// Size of a study record read back by `merge`.
pub const STUDY_RECORD_BYTES: Limit = Limit::new(
    &["merge: study.json, monte_carlo.json (file)"],
    "bytes",
    0.0,
    67108864.0,
    "10000 points of about 1 kB each, read into typed records (the parse holds at most about \
     twice the file)",
)
.whole();
/// Size of a Pareto front record (`pareto.json`) read back by `merge`.
pub const PARETO_RECORD_BYTES: Limit = Limit::new(
    &["merge: pareto.json (file)"],
    "bytes",
    0.0,
    4194304.0,
    "at most 100 points of a few kB each (30 variables, 16 quantities), read into typed \
     records: a parse holds at most about 16 bytes per byte of text",
)
.whole();
/// Values of one point of a study record.
pub const STUDY_POINT_VALUES: Limit = Limit::new(
    &["merge: points.*.values, samples.*.values"],
    "",
    0.0,
    1000.0,
    "one value per varied or toleranced path",
)
.whole();
/// Size of a design report compared.
pub const REPORT_BYTES: Limit = Limit::new(
    &["compare A.json B.json (files)"],
    "bytes",
    0.0,
    16777216.0,
    "a design report is a few hundred kB; a JSON tree takes up to about 30 bytes per byte of \
     text, so 16 MiB per file bound the comparison to about 1 GB",
)
.whole();
