//! The design report's "What moves each headline" as data: per headline the file values with
//! the largest normalised sensitivities, filled by [`super::sensitivities`] (its types only
//! here, so that the evaluation can hold them).

use serde::Serialize;

/// A file value that moves a headline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Driver {
    /// The file path(s), tied values joined by " = ".
    pub parameter: String,
    /// Its value, in `unit`.
    pub value: f64,
    /// Unit of the value.
    pub unit: String,
    /// dQ/dp, the headline's unit per the parameter's.
    pub derivative: f64,
    /// (p / Q) dQ/dp: % of the headline per % of the parameter (null where p or Q is 0).
    pub normalised_pct_per_pct: Option<f64>,
}

/// One headline and the file values that move it most.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Headline {
    /// report.json key of the headline.
    pub quantity: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// Its value at the design point (the design's number).
    pub value: Option<f64>,
    /// The largest |normalised| sensitivities first (`Sensitivities::largest`).
    pub drivers: Vec<Driver>,
}

/// The design report's "What moves each headline": the few largest sensitivities of each
/// headline (`sensitivities::report_headlines`), from the table of `sensitivities::compute` without the operating time.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct WhatMoves {
    /// Per headline, its largest drivers.
    pub headlines: Vec<Headline>,
    /// Parameters differentiated (rows of the whole table).
    pub parameters: usize,
    /// How each part was differentiated.
    pub method: Vec<String>,
    /// Why the table could not be computed (the design goes on without it).
    pub error: Option<String>,
    /// Wall time, s.
    pub elapsed_s: f64,
}
