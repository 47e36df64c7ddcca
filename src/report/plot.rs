//! General line plots (PNG and SVG through plotters), drawn from plain data only.
//!
//! A [`LinePlot`] is one panel: title, axis labels (put the unit in the label, e.g.
//! `"Frequency (Hz)"`), linear or logarithmic axes and named [`Series`]. A [`Figure`] stacks
//! panels vertically (e.g. Bode magnitude over phase, see [`Figure::bode`]).
//!
//! Robustness rules (no input panics, nothing is silently dropped):
//! - a panel without series, a series whose `x` and `y` lengths differ, or a panel with no
//!   plottable point at all is an error ([`ReportError::Plot`]);
//! - points that cannot be drawn (non-finite, or non-positive on a log axis) are skipped, the
//!   line is broken there (no segment is drawn across the gap), and the legend entry says how
//!   many points were skipped, e.g. `"P_v (3 points skipped)"`;
//! - an explicit axis range must be finite, increasing and positive on a log axis.
//!
//! PNG text is rendered with the bundled DejaVu Sans (`assets/DejaVuSans.ttf`, licence in
//! `assets/DejaVuSans-LICENSE.txt`), registered once as the `sans-serif` family.

use super::{write_atomic, ReportError};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The font bundled with the crate for PNG text.
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
/// Family name under which the bundled font is registered.
const FONT_FAMILY: &str = "sans-serif";

/// Default size of one panel, in pixels.
const PANEL_WIDTH_PX: u32 = 1000;
const PANEL_HEIGHT_PX: u32 = 460;
/// Extra height of a figure title above stacked panels, in pixels.
const FIGURE_TITLE_PX: u32 = 40;

/// Line colours, cycled over the series of a panel (colour-blind friendly set).
const COLOURS: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(0, 0, 0),
    RGBColor(120, 120, 120),
];

/// One named curve: `y[i]` plotted against `x[i]` (units given by the panel's axis labels).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// Name of the curve in the legend.
    pub name: String,
    /// Horizontal coordinates, in the unit of the panel's x label.
    pub x: Vec<f64>,
    /// Vertical coordinates, in the unit of the panel's y label (same length as `x`).
    pub y: Vec<f64>,
    /// Draw the points as markers instead of joining them with a line (scatter plots).
    #[serde(default)]
    pub markers: bool,
}

impl Series {
    /// A curve joined by lines.
    pub fn new(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            name: name.into(),
            x,
            y,
            markers: false,
        }
    }

    /// A scatter series: points drawn as markers, not joined.
    pub fn points(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            markers: true,
            ..Series::new(name, x, y)
        }
    }
}

/// One panel of lines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinePlot {
    /// Title of the panel.
    pub title: String,
    /// Label of the horizontal axis, with its unit, e.g. `"Frequency (Hz)"`.
    pub x_label: String,
    /// Label of the vertical axis, with its unit, e.g. `"Magnitude (dB)"`.
    pub y_label: String,
    /// Logarithmic horizontal axis (decades).
    pub x_log: bool,
    /// Logarithmic vertical axis (decades).
    pub y_log: bool,
    /// The curves.
    pub series: Vec<Series>,
    /// Explicit horizontal range `[lo, hi]`; `None` fits the plottable data.
    #[serde(default)]
    pub x_range: Option<[f64; 2]>,
    /// Explicit vertical range `[lo, hi]`; `None` fits the plottable data.
    #[serde(default)]
    pub y_range: Option<[f64; 2]>,
}

/// What [`LinePlot::check`] found: the drawable runs of each series and what was skipped.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlotCheck {
    /// Per series: number of points skipped (non-finite, or non-positive on a log axis).
    pub skipped_points: Vec<usize>,
    /// Horizontal range that will be drawn.
    pub x_range: [f64; 2],
    /// Vertical range that will be drawn.
    pub y_range: [f64; 2],
}

/// Drawable data of one series: contiguous runs of plottable points and a legend label.
struct PreparedSeries {
    label: String,
    runs: Vec<Vec<(f64, f64)>>,
    markers: bool,
}

impl LinePlot {
    /// A panel with linear axes and no series yet.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        LinePlot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_log: false,
            y_log: false,
            series: Vec::new(),
            x_range: None,
            y_range: None,
        }
    }

    /// Same panel with logarithmic horizontal and/or vertical axes.
    pub fn log_axes(mut self, x_log: bool, y_log: bool) -> Self {
        self.x_log = x_log;
        self.y_log = y_log;
        self
    }

    /// Adds a series (builder style).
    pub fn with_series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// Checks the data and returns what would be drawn (ranges, skipped points), or the reason
    /// why nothing can be drawn.
    pub fn check(&self) -> Result<PlotCheck, ReportError> {
        let (check, _) = self.prepare()?;
        Ok(check)
    }

    /// Renders this panel alone as an SVG document.
    pub fn to_svg(&self) -> Result<String, ReportError> {
        self.as_figure().to_svg()
    }

    /// Renders this panel alone as PNG bytes.
    pub fn to_png(&self) -> Result<Vec<u8>, ReportError> {
        self.as_figure().to_png()
    }

    /// Writes this panel as an SVG file (atomically).
    pub fn write_svg(&self, path: &Path) -> Result<(), ReportError> {
        self.as_figure().write_svg(path)
    }

    /// Writes this panel as a PNG file (atomically).
    pub fn write_png(&self, path: &Path) -> Result<(), ReportError> {
        self.as_figure().write_png(path)
    }

    fn as_figure(&self) -> Figure {
        Figure {
            title: String::new(),
            panels: vec![self.clone()],
            width_px: PANEL_WIDTH_PX,
            height_px: PANEL_HEIGHT_PX + 140,
        }
    }

    fn error(&self, problem: impl Into<String>) -> ReportError {
        ReportError::Plot {
            what: format!("plot '{}'", self.title),
            problem: problem.into(),
        }
    }

    fn prepare(&self) -> Result<(PlotCheck, Vec<PreparedSeries>), ReportError> {
        if self.series.is_empty() {
            return Err(self.error("no series to draw"));
        }
        let mut prepared = Vec::with_capacity(self.series.len());
        let mut skipped_points = Vec::with_capacity(self.series.len());
        let mut bounds = Bounds::default();
        for s in &self.series {
            if s.x.len() != s.y.len() {
                return Err(self.error(format!(
                    "series '{}' has {} x values but {} y values",
                    s.name,
                    s.x.len(),
                    s.y.len()
                )));
            }
            let (runs, skipped) = self.runs_of(s);
            for &(x, y) in runs.iter().flatten() {
                bounds.add(x, y);
            }
            let label = match (skipped, s.x.len()) {
                (0, _) => s.name.clone(),
                (k, n) if k == n => format!("{} (no plottable points)", s.name),
                (1, _) => format!("{} (1 point skipped)", s.name),
                (k, _) => format!("{} ({k} points skipped)", s.name),
            };
            skipped_points.push(skipped);
            prepared.push(PreparedSeries {
                label,
                runs,
                markers: s.markers,
            });
        }
        let (Some(xb), Some(yb)) = (bounds.x, bounds.y) else {
            return Err(self.error(
                "no plottable point (all values non-finite, or non-positive on a log axis)",
            ));
        };
        let x_range = self.axis_range("x", self.x_range, xb, self.x_log)?;
        let y_range = self.axis_range("y", self.y_range, yb, self.y_log)?;
        let check = PlotCheck {
            skipped_points,
            x_range,
            y_range,
        };
        Ok((check, prepared))
    }

    /// Splits a series into runs of plottable points; returns the runs and the skipped count.
    fn runs_of(&self, s: &Series) -> (Vec<Vec<(f64, f64)>>, usize) {
        let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut current = Vec::new();
        let mut skipped = 0;
        for (&x, &y) in s.x.iter().zip(&s.y) {
            let ok = x.is_finite()
                && y.is_finite()
                && (!self.x_log || x > 0.0)
                && (!self.y_log || y > 0.0);
            if ok {
                current.push((x, y));
            } else {
                skipped += 1;
                if !current.is_empty() {
                    runs.push(std::mem::take(&mut current));
                }
            }
        }
        if !current.is_empty() {
            runs.push(current);
        }
        (runs, skipped)
    }

    fn axis_range(
        &self,
        axis: &str,
        explicit: Option<[f64; 2]>,
        data: [f64; 2],
        log: bool,
    ) -> Result<[f64; 2], ReportError> {
        if let Some([lo, hi]) = explicit {
            let valid = lo.is_finite() && hi.is_finite() && lo < hi && (!log || lo > 0.0);
            if !valid {
                return Err(self.error(format!(
                    "invalid {axis} range [{lo}, {hi}] (must be finite, increasing{})",
                    if log { ", positive on a log axis" } else { "" }
                )));
            }
            return Ok([lo, hi]);
        }
        let [lo, hi] = data;
        // A range narrower than 1e-9 of its magnitude is collapsed (all values equal up to
        // rounding): widen it, or every tick would carry the same label.
        let collapsed = (hi - lo).partial_cmp(&(1e-9 * lo.abs().max(hi.abs())))
            != Some(std::cmp::Ordering::Greater);
        let hi = if collapsed { lo } else { hi };
        Ok(if log {
            if hi > lo {
                [lo, hi]
            } else {
                [lo / 2.0, hi * 2.0]
            }
        } else if hi > lo {
            let pad = 0.05 * (hi - lo);
            [lo - pad, hi + pad]
        } else {
            let pad = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
            [lo - pad, hi + pad]
        })
    }
}

/// Running min/max of plottable coordinates.
#[derive(Default)]
struct Bounds {
    x: Option<[f64; 2]>,
    y: Option<[f64; 2]>,
}

impl Bounds {
    fn add(&mut self, x: f64, y: f64) {
        let grow = |b: &mut Option<[f64; 2]>, v: f64| {
            *b = Some(match *b {
                None => [v, v],
                Some([lo, hi]) => [lo.min(v), hi.max(v)],
            })
        };
        grow(&mut self.x, x);
        grow(&mut self.y, y);
    }
}

/// Panels stacked vertically under an optional figure title.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    /// Figure title drawn above all panels (empty: none).
    pub title: String,
    /// The panels, top to bottom.
    pub panels: Vec<LinePlot>,
    /// Image width, in pixels.
    pub width_px: u32,
    /// Image height, in pixels.
    pub height_px: u32,
}

impl Figure {
    /// Stacks `panels` vertically with the default size per panel.
    pub fn stacked(title: impl Into<String>, panels: Vec<LinePlot>) -> Self {
        let title = title.into();
        let n = panels.len().max(1) as u32;
        let extra = if title.is_empty() { 0 } else { FIGURE_TITLE_PX };
        Figure {
            title,
            panels,
            width_px: PANEL_WIDTH_PX,
            height_px: n * PANEL_HEIGHT_PX + extra,
        }
    }

    /// A Bode figure: magnitude (dB) over phase (deg) against log frequency (Hz), one
    /// [`BodeCurve`] per series.
    pub fn bode(title: impl Into<String>, curves: &[BodeCurve]) -> Self {
        let mut mag =
            LinePlot::new("Magnitude", "Frequency (Hz)", "Magnitude (dB)").log_axes(true, false);
        let mut phase =
            LinePlot::new("Phase", "Frequency (Hz)", "Phase (deg)").log_axes(true, false);
        for c in curves {
            mag.series.push(Series::new(
                c.name.clone(),
                c.frequency_hz.clone(),
                c.magnitude_db.clone(),
            ));
            phase.series.push(Series::new(
                c.name.clone(),
                c.frequency_hz.clone(),
                c.phase_deg.clone(),
            ));
        }
        Figure::stacked(title, vec![mag, phase])
    }

    fn error(&self, problem: impl Into<String>) -> ReportError {
        ReportError::Plot {
            what: format!("figure '{}'", self.title),
            problem: problem.into(),
        }
    }

    fn check_size(&self) -> Result<(), ReportError> {
        if self.panels.is_empty() {
            return Err(self.error("no panels"));
        }
        let ok = (200..=8000).contains(&self.width_px) && (150..=16000).contains(&self.height_px);
        if !ok {
            return Err(self.error(format!(
                "image size {}x{} px outside 200..8000 x 150..16000",
                self.width_px, self.height_px
            )));
        }
        Ok(())
    }

    /// Renders the figure as an SVG document.
    pub fn to_svg(&self) -> Result<String, ReportError> {
        self.check_size()?;
        // Text layout needs the font's metrics in SVG too.
        register_bundled_font().map_err(|p| self.error(p))?;
        let prepared = self.prepare_all()?;
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, (self.width_px, self.height_px))
                .into_drawing_area();
            self.draw(&root, &prepared)?;
            root.present().map_err(|e| self.error(e.to_string()))?;
        }
        Ok(out)
    }

    /// Renders the figure as PNG bytes (8-bit RGB).
    pub fn to_png(&self) -> Result<Vec<u8>, ReportError> {
        self.check_size()?;
        register_bundled_font().map_err(|p| self.error(p))?;
        let prepared = self.prepare_all()?;
        let (w, h) = (self.width_px, self.height_px);
        let mut rgb = vec![255u8; (w as usize) * (h as usize) * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            self.draw(&root, &prepared)?;
            root.present().map_err(|e| self.error(e.to_string()))?;
        }
        super::png::encode_rgb(&rgb, w, h).map_err(|e| self.error(e))
    }

    /// Writes the figure as an SVG file (atomically).
    pub fn write_svg(&self, path: &Path) -> Result<(), ReportError> {
        let svg = self.to_svg()?;
        write_atomic(path, svg.as_bytes())
    }

    /// Writes the figure as a PNG file (atomically).
    pub fn write_png(&self, path: &Path) -> Result<(), ReportError> {
        let png = self.to_png()?;
        write_atomic(path, &png)
    }

    fn prepare_all(&self) -> Result<Vec<(PlotCheck, Vec<PreparedSeries>)>, ReportError> {
        self.panels.iter().map(LinePlot::prepare).collect()
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        prepared: &[(PlotCheck, Vec<PreparedSeries>)],
    ) -> Result<(), ReportError> {
        let fail = |e: DrawingAreaErrorKind<DB::ErrorType>| self.error(e.to_string());
        root.fill(&WHITE).map_err(fail)?;
        let body = if self.title.is_empty() {
            root.clone()
        } else {
            root.titled(&self.title, (FONT_FAMILY, 26)).map_err(fail)?
        };
        let areas = body.split_evenly((self.panels.len(), 1));
        for ((panel, (check, series)), area) in self.panels.iter().zip(prepared).zip(&areas) {
            draw_panel_dispatch(area, panel, check, series)?;
        }
        Ok(())
    }
}

/// One curve of a Bode figure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodeCurve {
    /// Name of the curve in the legend.
    pub name: String,
    /// Frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// Magnitude at each frequency, dB.
    pub magnitude_db: Vec<f64>,
    /// Phase at each frequency, deg.
    pub phase_deg: Vec<f64>,
}

/// One axis of a panel: log axes are drawn as linear axes in `log10` of the value (plotters'
/// own log coordinates drop ticks below `f64::EPSILON`, e.g. PSDs in m^2/Hz), labelled with
/// the value itself, with minor grid lines at 2..9 times each decade.
#[derive(Clone, Copy)]
struct Axis {
    log: bool,
    lo: f64,
    hi: f64,
}

impl Axis {
    fn new(log: bool, [lo, hi]: [f64; 2]) -> Self {
        if log {
            Axis {
                log,
                lo: lo.log10(),
                hi: hi.log10(),
            }
        } else {
            Axis { log, lo, hi }
        }
    }

    fn map(&self, v: f64) -> f64 {
        if self.log {
            v.log10()
        } else {
            v
        }
    }

    fn label(&self, t: f64) -> String {
        if self.log {
            format_tick(10f64.powf(t))
        } else {
            format_tick(t)
        }
    }

    /// Number of labels to ask plotters for: one per decade on log axes (integer exponents).
    fn label_count(&self) -> usize {
        if self.log {
            ((self.hi.floor() - self.lo.ceil()) as usize + 1).clamp(2, 12)
        } else {
            10
        }
    }

    /// Minor grid positions (transformed) of a log axis spanning at most 12 decades.
    fn minor(&self) -> Vec<f64> {
        if !self.log || self.hi - self.lo > 12.0 {
            return vec![];
        }
        let mut out = Vec::new();
        let mut d = self.lo.floor();
        while d <= self.hi {
            for k in 2..=9 {
                let t = d + (k as f64).log10();
                if t > self.lo && t < self.hi {
                    out.push(t);
                }
            }
            d += 1.0;
        }
        out
    }
}

/// Draws one panel from its checked ranges and prepared series.
fn draw_panel_dispatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &LinePlot,
    check: &PlotCheck,
    series: &[PreparedSeries],
) -> Result<(), ReportError> {
    let xa = Axis::new(panel.x_log, check.x_range);
    let ya = Axis::new(panel.y_log, check.y_range);
    let fail = |e: DrawingAreaErrorKind<DB::ErrorType>| panel.error(e.to_string());
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT_FAMILY, 20))
        .margin(12)
        .margin_right(36)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(xa.lo..xa.hi, ya.lo..ya.hi)
        .map_err(fail)?;
    let minor_style = ShapeStyle::from(&RGBColor(235, 235, 235)).stroke_width(1);
    for t in xa.minor() {
        chart
            .draw_series(LineSeries::new([(t, ya.lo), (t, ya.hi)], minor_style))
            .map_err(fail)?;
    }
    for t in ya.minor() {
        chart
            .draw_series(LineSeries::new([(xa.lo, t), (xa.hi, t)], minor_style))
            .map_err(fail)?;
    }
    let x_fmt = |v: &f64| xa.label(*v);
    let y_fmt = |v: &f64| ya.label(*v);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_labels(xa.label_count())
        .y_labels(ya.label_count())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style((FONT_FAMILY, 14))
        .axis_desc_style((FONT_FAMILY, 16))
        .light_line_style(RGBColor(235, 235, 235));
    if xa.log {
        mesh.x_max_light_lines(0);
    }
    if ya.log {
        mesh.y_max_light_lines(0);
    }
    mesh.draw().map_err(fail)?;
    for (i, s) in series.iter().enumerate() {
        draw_series(&mut chart, panel, COLOURS[i % COLOURS.len()], s, (&xa, &ya))?;
    }
    chart
        .configure_series_labels()
        .label_font((FONT_FAMILY, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(legend_corner(series, &xa, &ya))
        .draw()
        .map_err(fail)?;
    Ok(())
}

/// A panel's chart: linear coordinates (log axes are mapped by their [`Axis`]).
type PanelChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// One series of a panel in `colour`: its runs as lines (marked when sparse) or as markers,
/// and its legend entry (also for a series with nothing drawable).
fn draw_series<'a, DB: DrawingBackend + 'a>(
    chart: &mut PanelChart<'a, DB>,
    panel: &LinePlot,
    colour: RGBColor,
    s: &PreparedSeries,
    (xa, ya): (&Axis, &Axis),
) -> Result<(), ReportError> {
    let fail = |e: DrawingAreaErrorKind<DB::ErrorType>| panel.error(e.to_string());
    let style = ShapeStyle::from(&colour).stroke_width(2);
    let sparse = s.runs.iter().map(Vec::len).sum::<usize>() <= SPARSE_POINTS;
    let mut first = true;
    for run in &s.runs {
        let pts = run.iter().map(|&(x, y)| (xa.map(x), ya.map(y)));
        let drawn = if s.markers {
            chart
                .draw_series(pts.map(|p| Circle::new(p, 5, style.filled())))
                .map_err(fail)?
        } else {
            if sparse {
                // Few points: mark them, so a one-point run is visible and the samples
                // are not mistaken for a smooth curve.
                let marks = run.iter().map(|&(x, y)| (xa.map(x), ya.map(y)));
                chart
                    .draw_series(marks.map(|p| Circle::new(p, 4, style.filled())))
                    .map_err(fail)?;
            }
            chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(fail)?
        };
        if first {
            if s.markers {
                drawn
                    .label(s.label.as_str())
                    .legend(move |(x, y)| Circle::new((x + 10, y), 5, colour.filled()));
            } else if sparse {
                drawn.label(s.label.as_str()).legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (20, 0)], colour.stroke_width(2))
                        + Circle::new((10, 0), 4, colour.filled())
                });
            } else {
                drawn.label(s.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            }
            first = false;
        }
    }
    if s.runs.is_empty() {
        // Nothing drawable: still list the series in the legend, so the gap is visible.
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(fail)?
            .label(s.label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    Ok(())
}

/// Series with at most this many plottable points get point markers on their line.
const SPARSE_POINTS: usize = 12;

/// The legend's corner: the one whose quarter-by-third of the panel holds the fewest data
/// points (ties: upper right, upper left, lower right, lower left), so it covers as little of
/// the curves as possible.
fn legend_corner(series: &[PreparedSeries], xa: &Axis, ya: &Axis) -> SeriesLabelPosition {
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let (dx, dy) = (xa.hi - xa.lo, ya.hi - ya.lo);
    let count = |right: bool, upper: bool| {
        series
            .iter()
            .flat_map(|s| s.runs.iter().flatten())
            .filter(|&&(x, y)| {
                let u = (xa.map(x) - xa.lo) / dx;
                let v = (ya.map(y) - ya.lo) / dy;
                (if right { u > 0.55 } else { u < 0.45 }) && (if upper { v > 0.6 } else { v < 0.4 })
            })
            .count()
    };
    let mut best = (usize::MAX, SeriesLabelPosition::UpperRight);
    for (pos, right, upper) in corners {
        let c = count(right, upper);
        if c < best.0 {
            best = (c, pos);
        }
    }
    best.1
}

/// Tick label: plain for moderate magnitudes, scientific otherwise; never prints `-0`.
fn format_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || !v.is_finite() {
        return "0".into();
    }
    if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".into()
        } else {
            s.to_string()
        }
    } else {
        format!("{v:.0e}")
    }
}

/// Registers the bundled DejaVu Sans once for bitmap text.
fn register_bundled_font() -> Result<(), String> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("the bundled font assets/DejaVuSans.ttf could not be loaded".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decades() -> Vec<f64> {
        (0..=40).map(|i| 10f64.powf(1.0 + i as f64 * 0.1)).collect()
    }

    fn sample_plot() -> LinePlot {
        let f = decades();
        let y: Vec<f64> = f.iter().map(|f| -20.0 * f.log10()).collect();
        LinePlot::new("Sample", "Frequency (Hz)", "Magnitude (dB)")
            .log_axes(true, false)
            .with_series(Series::new("1/s", f, y))
    }

    #[test]
    fn svg_contains_title_labels_and_legend() {
        let svg = sample_plot().to_svg().expect("svg");
        assert!(svg.starts_with("<svg"));
        for text in ["Sample", "Frequency (Hz)", "Magnitude (dB)", "1/s"] {
            assert!(svg.contains(text), "missing {text}");
        }
    }

    #[test]
    fn png_has_signature_and_nonwhite_pixels() {
        let bytes = sample_plot().to_png().expect("png");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let decoder = png::Decoder::new(bytes.as_slice());
        let mut reader = decoder.read_info().expect("header");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("frame");
        let dark = buf[..info.buffer_size()]
            .iter()
            .filter(|&&b| b < 128)
            .count();
        assert!(dark > 1000, "only {dark} dark bytes: nothing drawn?");
    }

    #[test]
    fn empty_plot_is_an_error_not_a_panic() {
        let p = LinePlot::new("Empty", "x (m)", "y (m)");
        assert!(matches!(p.to_svg(), Err(ReportError::Plot { .. })));
        let p = p.with_series(Series::new("nothing", vec![], vec![]));
        assert!(matches!(p.to_svg(), Err(ReportError::Plot { .. })));
    }

    #[test]
    fn mismatched_lengths_are_an_error() {
        let p = LinePlot::new("Bad", "x (m)", "y (m)").with_series(Series::new(
            "s",
            vec![1.0, 2.0],
            vec![1.0],
        ));
        let err = p.to_svg().expect_err("must fail");
        assert!(err.to_string().contains("2 x values but 1 y values"));
    }

    #[test]
    fn non_plottable_points_are_skipped_and_counted_in_legend() {
        let x = vec![-1.0, 0.0, 1.0, 10.0, f64::NAN, 100.0, 1000.0];
        let y = vec![1.0, 1.0, 1.0, f64::INFINITY, 2.0, 3.0, 4.0];
        let p = LinePlot::new("Skips", "f (Hz)", "y (1)")
            .log_axes(true, false)
            .with_series(Series::new("s", x, y));
        let check = p.check().expect("drawable");
        assert_eq!(check.skipped_points, vec![4]);
        assert_eq!(check.x_range, [1.0, 1000.0]);
        let svg = p.to_svg().expect("svg");
        assert!(svg.contains("s (4 points skipped)"));
    }

    #[test]
    fn all_points_non_positive_on_log_axis_is_an_error() {
        let p = LinePlot::new("Neg", "f (Hz)", "y (1)")
            .log_axes(false, true)
            .with_series(Series::new("s", vec![1.0, 2.0], vec![-1.0, 0.0]));
        assert!(p.to_png().is_err());
        assert!(p.to_svg().is_err());
    }

    #[test]
    fn invalid_explicit_range_is_an_error() {
        let mut p = sample_plot();
        p.x_range = Some([0.0, 100.0]);
        assert!(p.check().is_err());
        p.x_range = Some([100.0, 10.0]);
        assert!(p.check().is_err());
        p.x_range = Some([10.0, 100.0]);
        assert_eq!(p.check().expect("ok").x_range, [10.0, 100.0]);
    }

    #[test]
    fn constant_series_gets_a_nonempty_range() {
        let p = LinePlot::new("Const", "x (m)", "y (m)").with_series(Series::new(
            "c",
            vec![1.0, 1.0],
            vec![0.0, 0.0],
        ));
        let c = p.check().expect("ok");
        assert!(c.x_range[0] < c.x_range[1] && c.y_range[0] < c.y_range[1]);
        assert!(p.to_svg().is_ok());
    }

    #[test]
    fn bode_figure_writes_both_formats_atomically() {
        let f = decades();
        let curve = BodeCurve {
            name: "G".into(),
            frequency_hz: f.clone(),
            magnitude_db: f.iter().map(|f| -20.0 * f.log10()).collect(),
            phase_deg: vec![-90.0; f.len()],
        };
        let fig = Figure::bode("Bode test", &[curve]);
        let dir = std::env::temp_dir().join(format!("stiffact-plot-{}", std::process::id()));
        fig.write_png(&dir.join("b.png")).expect("png");
        fig.write_svg(&dir.join("b.svg")).expect("svg");
        assert!(
            std::fs::metadata(dir.join("b.png"))
                .expect("png file")
                .len()
                > 1000
        );
        let svg = std::fs::read_to_string(dir.join("b.svg")).expect("svg file");
        assert!(svg.contains("Phase (deg)"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn tiny_values_on_a_log_axis_get_tick_labels() {
        // PSDs in m^2/Hz are ~1e-25: plotters' own log axis would drop every tick below 2e-16.
        let f = decades();
        let y: Vec<f64> = f.iter().map(|f| 1e-20 / (f * f)).collect();
        let p = LinePlot::new("PSD", "Frequency (Hz)", "PSD (m^2/Hz)")
            .log_axes(true, true)
            .with_series(Series::new("psd", f, y));
        let svg = p.to_svg().expect("svg");
        let labels: Vec<&str> = svg
            .split("</text>")
            .filter_map(|t| t.rsplit('>').next())
            .map(str::trim)
            .collect();
        for want in ["1e-25", "1e-22", "100", "1000"] {
            assert!(
                labels.contains(&want),
                "missing tick label {want}: {labels:?}"
            );
        }
    }

    #[test]
    fn a_one_point_line_is_drawn_as_a_marker() {
        let p = LinePlot::new("One", "I (A)", "F (N)").with_series(Series::new(
            "computed",
            vec![0.15],
            vec![2.6],
        ));
        let svg = p.to_svg().expect("svg");
        assert!(svg.contains("<circle"), "no marker drawn");
        let dense = sample_plot().to_svg().expect("svg");
        assert!(!dense.contains("<circle"), "markers on a dense curve");
    }

    #[test]
    fn a_range_collapsed_by_rounding_is_widened() {
        let p = LinePlot::new("Flat", "x (1)", "y (1)").with_series(Series::new(
            "c",
            vec![1.0, 2.0, 3.0],
            vec![200.0, 200.0 + 1e-12, 200.0],
        ));
        let c = p.check().expect("ok");
        assert!(c.y_range[1] - c.y_range[0] >= 20.0, "{:?}", c.y_range);
    }

    #[test]
    fn the_legend_goes_to_the_emptiest_corner() {
        let xa = Axis::new(false, [0.0, 1.0]);
        let ya = Axis::new(false, [0.0, 1.0]);
        // a curve rising to the upper right and filling the lower right
        let run: Vec<(f64, f64)> = (0..50)
            .map(|i| {
                let x = i as f64 / 49.0;
                (x, x * x)
            })
            .collect();
        let s = PreparedSeries {
            label: "s".into(),
            runs: vec![run],
            markers: false,
        };
        assert!(matches!(
            legend_corner(&[s], &xa, &ya),
            SeriesLabelPosition::UpperLeft
        ));
    }

    #[test]
    fn tick_labels_are_readable() {
        assert_eq!(format_tick(1000.0), "1000");
        assert_eq!(format_tick(0.5), "0.5");
        assert_eq!(format_tick(-0.0), "0");
        assert_eq!(format_tick(1e6), "1e6");
    }
}
