//! Study outputs, from study results only: the table (CSV, JSON, text) and the Pareto plot of
//! secondary-actuator stroke reduction against the 120 Hz current penalty, coloured by
//! operating time, with designs that break a requirement marked.

use super::data::{col, Cell, Column, Table};
use super::plot::{LinePlot, Series};
use super::section::{write_files, SectionOutput};
use super::ReportError;
use crate::design::params::Vary;
use crate::design::shard::StudyHeader;
use crate::design::study::{PointFailure, StudyPoint, StudyRow};
use crate::design::tolerance::Distribution1;
use std::path::Path;

fn row_columns() -> Vec<Column> {
    vec![
        col("status", "", "evaluated or failed"),
        col(
            "f1_hz",
            "Hz",
            "new first resonance with the actuator engaged",
        ),
        col(
            "contact_force_n",
            "N",
            "contact force at the contact current",
        ),
        col(
            "operating_time_s",
            "s",
            "voltage step to contact (empty: no contact)",
        ),
        col(
            "stroke_reduction_pct",
            "%",
            "secondary-actuator stroke reduction, SAS vs DSA, 3 sigma",
        ),
        col(
            "nrpe_reduction_pct",
            "%",
            "NRPE reduction, SAS vs DSA, 3 sigma",
        ),
        col(
            "current_120hz_ratio",
            "1",
            "120 Hz RRO current, SAS over a typical VCM servo",
        ),
        col(
            "stick_margin_ratio",
            "1",
            "friction limit over expected vibration",
        ),
        col(
            "all_requirements_pass",
            "",
            "true or false (false for a failed evaluation)",
        ),
        col(
            "failed_requirements",
            "",
            "names of the broken requirements, ';'-separated",
        ),
        col(
            "error",
            "",
            "why the evaluation failed (empty when evaluated)",
        ),
    ]
}

fn row_cells(outcome: &Result<StudyRow, PointFailure>) -> Vec<Cell> {
    match outcome {
        Ok(r) => vec![
            "evaluated".into(),
            r.f1_hz.into(),
            r.contact_force_n.into(),
            r.operating_time_s.into(),
            r.stroke_reduction_pct.into(),
            r.nrpe_reduction_pct.into(),
            r.current_120hz_ratio.into(),
            r.stick_margin.into(),
            r.all_requirements_pass.into(),
            r.failed_requirements.join(";").into(),
            Cell::Empty,
        ],
        Err(e) => {
            let mut v = vec![Cell::from("failed")];
            v.extend(std::iter::repeat_n(Cell::Empty, 7));
            v.extend([false.into(), Cell::Empty, e.to_string().into()]);
            v
        }
    }
}

/// A grid study as a table: the varied values (columns named by their dotted path, in the
/// file's units), then the row (empty cells where evaluation failed).
pub fn study_table(varies: &[Vary], points: &[StudyPoint<StudyRow>]) -> Table {
    let mut cols: Vec<Column> = varies
        .iter()
        .map(|v| col(&v.path, "file units", "varied geometry-file value"))
        .collect();
    cols.extend(row_columns());
    let mut t = Table::new("parameter study: one row per grid point", cols);
    for p in points {
        let mut cells: Vec<Cell> = p.values.iter().map(|&v| v.into()).collect();
        cells.extend(row_cells(&p.outcome));
        t.row(cells);
    }
    t
}

/// CSV text of a grid study ([`study_table`]).
pub fn study_csv(varies: &[Vary], points: &[StudyPoint<StudyRow>]) -> String {
    study_table(varies, points)
        .to_csv_string()
        .unwrap_or_default()
}

/// Operating-time classes used to colour the Pareto plot.
const TIME_CLASSES: [(f64, &str); 3] = [
    (0.5e-3, "t_op < 0.5 ms"),
    (1.0e-3, "0.5 ms <= t_op < 1 ms"),
    (f64::INFINITY, "t_op >= 1 ms"),
];

/// The Pareto plot: x the 120 Hz current ratio (penalty), y the stroke reduction (%).
pub fn pareto_plot(points: &[StudyPoint<StudyRow>]) -> LinePlot {
    let mut plot = LinePlot::new(
        "Stroke reduction versus 120 Hz current penalty",
        "120 Hz RRO current ratio SAS / typical VCM servo (-)",
        "Secondary-actuator stroke reduction, 3 sigma (%)",
    );
    let ok: Vec<&StudyRow> = points
        .iter()
        .filter_map(|p| p.outcome.as_ref().ok())
        .collect();
    let mut lo = 0.0;
    for (hi, name) in TIME_CLASSES {
        let sel: Vec<&&StudyRow> = ok
            .iter()
            .filter(|r| r.all_requirements_pass)
            .filter(|r| r.operating_time_s.is_some_and(|t| t >= lo && t < hi))
            .collect();
        if !sel.is_empty() {
            plot = plot.with_series(Series::points(
                format!("{name}, all requirements met"),
                sel.iter().map(|r| r.current_120hz_ratio).collect(),
                sel.iter().map(|r| r.stroke_reduction_pct).collect(),
            ));
        }
        lo = hi;
    }
    // Room around the points, and headroom above them for the legend (upper right).
    let xs: Vec<f64> = ok
        .iter()
        .map(|r| r.current_120hz_ratio)
        .filter(|v| v.is_finite())
        .collect();
    let ys: Vec<f64> = ok
        .iter()
        .map(|r| r.stroke_reduction_pct)
        .filter(|v| v.is_finite())
        .collect();
    if let (Some(x0), Some(x1), Some(y0), Some(y1)) = (
        xs.iter().cloned().reduce(f64::min),
        xs.iter().cloned().reduce(f64::max),
        ys.iter().cloned().reduce(f64::min),
        ys.iter().cloned().reduce(f64::max),
    ) {
        // All points equal (e.g. a study whose parameter does not reach these numbers): a
        // range of +-10 % of the value (or +-1 at 0) instead of a collapsed one.
        let widen = |lo: f64, hi: f64| {
            if hi - lo > 1e-9 * lo.abs().max(hi.abs()) {
                (lo, hi)
            } else {
                let h = if hi != 0.0 { 0.1 * hi.abs() } else { 1.0 };
                (lo - h, hi + h)
            }
        };
        let ((x0, x1), (y0, y1)) = (widen(x0, x1), widen(y0, y1));
        let (dx, dy) = (x1 - x0, y1 - y0);
        plot.x_range = Some([x0 - 0.08 * dx, x1 + 0.08 * dx]);
        plot.y_range = Some([y0 - 0.08 * dy, y1 + 0.45 * dy]);
    }
    let bad: Vec<&&StudyRow> = ok.iter().filter(|r| !r.all_requirements_pass).collect();
    if !bad.is_empty() {
        plot = plot.with_series(Series::points(
            "breaks a requirement",
            bad.iter().map(|r| r.current_120hz_ratio).collect(),
            bad.iter().map(|r| r.stroke_reduction_pct).collect(),
        ));
    }
    plot
}

/// Writes study.csv, study.json, the Pareto plot (PNG, SVG) and README.txt into `dir`.
pub fn write_study(
    dir: &Path,
    header: &StudyHeader,
    varies: &[Vary],
    points: &[StudyPoint<StudyRow>],
) -> Result<(), ReportError> {
    let mut out = SectionOutput::new("study");
    out.table("study.csv", &study_table(varies, points))?;
    #[derive(serde::Serialize)]
    struct Doc<'a> {
        #[serde(flatten)]
        header: &'a StudyHeader,
        vary: &'a [Vary],
        points: &'a [StudyPoint<StudyRow>],
    }
    out.json(
        "study.json",
        "the study: input file hash, size, shard (if one), varied parameters and every point (index, status, row or error)",
        &Doc {
            header,
            vary: varies,
            points,
        },
    )?;
    let plot = pareto_plot(points);
    if !plot.series.is_empty() {
        out.line_plot_files("pareto", &plot, &plot.title)?;
    }
    write_files(dir, "stiffact parameter study", &out.files)?;
    Ok(())
}

/// Text table of a study for the terminal.
pub fn study_text(varies: &[Vary], points: &[StudyPoint<StudyRow>]) -> String {
    let mut s = String::new();
    for v in varies {
        s.push_str(&format!("{:>22} ", v.path));
    }
    s.push_str("     f1 Hz   F_c N   t_op ms  stroke-%  NRPE-%  I120 x  verdict\n");
    for p in points {
        for v in &p.values {
            s.push_str(&format!("{:>22} ", super::data::num(*v)));
        }
        match &p.outcome {
            Ok(r) => s.push_str(&format!(
                "{:10.1} {:7.4} {:>9} {:9.1} {:7.1} {:7.1}  {}\n",
                r.f1_hz,
                r.contact_force_n,
                r.operating_time_s
                    .map(|t| format!("{:.3}", t * 1e3))
                    .unwrap_or_else(|| "none".into()),
                r.stroke_reduction_pct,
                r.nrpe_reduction_pct,
                r.current_120hz_ratio,
                if r.all_requirements_pass {
                    "pass".to_string()
                } else {
                    format!("FAIL ({})", r.failed_requirements.join(", "))
                }
            )),
            Err(e) => s.push_str(&format!("  evaluation failed: {e}\n")),
        }
    }
    s
}

/// Writes the Monte Carlo samples (monte_carlo.csv), the distributions (monte_carlo.json)
/// and README.txt into `dir`.
pub fn write_monte_carlo(
    dir: &Path,
    header: &StudyHeader,
    seed: u64,
    samples: &[StudyPoint<StudyRow>],
    paths: &[String],
    dists: &[Distribution1],
    yield_: &crate::design::study::MonteCarloYield,
) -> Result<(), ReportError> {
    let mut cols: Vec<Column> = paths
        .iter()
        .map(|p| col(p, "file units", "sampled geometry-file value"))
        .collect();
    cols.extend(row_columns());
    let mut t = Table::new("Monte Carlo tolerance study: one row per sample", cols);
    for p in samples {
        let mut cells: Vec<Cell> = p.values.iter().map(|&v| v.into()).collect();
        cells.extend(row_cells(&p.outcome));
        t.row(cells);
    }
    let mut out = SectionOutput::new("monte carlo");
    out.table("monte_carlo.csv", &t)?;
    out.json(
        "monte_carlo.json",
        "input file hash, size, shard (if one), seed, toleranced paths; yield over all samples (infeasible ones count as failures, with reasons), distributions of the evaluated samples (mean, std, 5/50/95 % quantiles), and every sample (index, values, status, row or error)",
        &serde_json::json!({
            "input_sha256": header.input_sha256,
            "total_points": header.total_points,
            "shard": header.shard,
            "seed": seed,
            "paths": paths,
            "yield": yield_,
            "distributions": dists,
            "samples": samples,
        }),
    )?;
    write_files(dir, "stiffact Monte Carlo tolerance study", &out.files)?;
    Ok(())
}

/// Writes `stiffact check-force --out`: check_force.json, check_force.csv, the plot and
/// README.txt.
pub fn write_check_force(
    dir: &Path,
    check: &crate::design::check_force::ForceCheck,
) -> Result<(), ReportError> {
    let mut t = Table::new(
        "measured against computed contact force: one row per measured point",
        vec![
            col("current_a", "A", "coil current"),
            col("measured_n", "N", "measured force"),
            col(
                "computed_n",
                "N",
                "computed contact force (0 where there is no contact, never negative)",
            ),
            col(
                "contact",
                "",
                "true: the plate presses on the carriage (Eq. 10 > 0)",
            ),
            col(
                "eq10_balance_n",
                "N",
                "Eq. 10 magnetic minus spring force by the file's reading (<= 0: no contact)",
            ),
            col("error_n", "N", "computed - measured"),
        ],
    );
    for p in &check.points {
        t.row(vec![
            p.current_a.into(),
            p.measured_n.into(),
            p.computed_n.into(),
            p.contact.into(),
            p.eq10_balance_n.into(),
            p.error_n.into(),
        ]);
    }
    let mut out = SectionOutput::new("check-force");
    out.table("check_force.csv", &t)?;
    out.json(
        "check_force.json",
        "the comparison, its errors and any fit",
        check,
    )?;
    let i: Vec<f64> = check.points.iter().map(|p| p.current_a).collect();
    let plot = LinePlot::new(
        format!(
            "Contact force versus current (paper Fig. 13 form; Eq. 10 read as {}, 0 = no contact)",
            crate::format::spelling(&check.eq10_reading)
        ),
        "Current (A)",
        "Contact force (N)",
    )
    .with_series(Series::points(
        "measured",
        i.clone(),
        check.points.iter().map(|p| p.measured_n).collect(),
    ))
    // The computed curve over 0..max current, with the measured points.
    .with_series(Series::new(
        "computed",
        check.curve_currents_a.clone(),
        check.curve_force_n.clone(),
    ));
    out.line_plot_files("check_force", &plot, "the comparison plot")?;
    write_files(dir, "stiffact check-force", &out.files)?;
    Ok(())
}
