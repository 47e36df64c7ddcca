//! The drawing of a field picture on a plotters backend (the bitmap for the PNG, the SVG): the
//! layout in pixels, the panels with their axes, flux lines, outlines and region names, the
//! colour bar.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::colour::{nice_ticks, tick_label, Scale};
use super::lines::{chain, clip_segment, flux_levels};
use super::raster::Raster;
use super::{plot_err, Picture};
use crate::report::ReportError;

/// Layout of the picture, pixels.
pub(super) struct Layout {
    /// Width and height.
    pub(super) size: (u32, u32),
    /// Plotting rectangles (x, y, w, h) of the full view and the zoom.
    pub(super) panels: Vec<(i32, i32, u32, u32)>,
    /// The colour bar's rectangle.
    bar: (i32, i32, u32, u32),
}

const TITLE_PX: i32 = 40;
const PANEL_TITLE_PX: i32 = 26;
const Y_LABELS_PX: i32 = 64;
const X_LABELS_PX: i32 = 44;
const PLOT_H: u32 = 560;
const BAR_PX: i32 = 150;

pub(super) fn layout(full: [f64; 4], zoom: Option<[f64; 4]>) -> Layout {
    let aspect = (full[1] - full[0]) / (full[3] - full[2]);
    let full_w = (PLOT_H as f64 * aspect).clamp(300.0, 1100.0) as u32;
    let mut x = Y_LABELS_PX + 10;
    let y = TITLE_PX + PANEL_TITLE_PX;
    let mut panels = vec![(x, y, full_w, PLOT_H)];
    x += full_w as i32;
    if zoom.is_some() {
        x += 30 + Y_LABELS_PX;
        panels.push((x, y, PLOT_H, PLOT_H));
        x += PLOT_H as i32;
    }
    let bar = (x + 40, y, 28, PLOT_H);
    let width = (x + BAR_PX) as u32;
    let height = (y + PLOT_H as i32 + X_LABELS_PX + 10) as u32;
    Layout {
        size: (width, height),
        panels,
        bar,
    }
}

pub(super) fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pic: &Picture,
    lay: &Layout,
    rasters: &[Raster],
    scale: &Scale,
    images: Option<&[Vec<u8>]>,
) -> Result<(), ReportError> {
    root.fill(&WHITE).map_err(plot_err)?;
    root.draw(&Text::new(
        pic.title.clone(),
        (Y_LABELS_PX + 10, 10),
        ("sans-serif", 19).into_font().color(&BLACK),
    ))
    .map_err(plot_err)?;
    let names = ["device", "zoom on the gap"];
    for (k, (rect, raster)) in lay.panels.iter().zip(rasters).enumerate() {
        if let Some(imgs) = images {
            root.draw(
                &BitMapElement::<(i32, i32)>::with_ref(
                    (rect.0, rect.1),
                    (rect.2, rect.3),
                    &imgs[k],
                )
                .ok_or_else(|| plot_err("raster size"))?,
            )
            .map_err(plot_err)?;
        }
        let title = if k == 0 {
            names[0].to_string()
        } else {
            format!("{} ({} um)", names[1], crate::format::um(pic.data.gap_m))
        };
        let kind = PanelKind {
            full: k == 0,
            bitmap: images.is_some(),
        };
        panel(root, pic, *rect, raster, &title, kind, rasters.get(1))?;
    }
    colour_bar(root, lay.bar, scale, &pic.bar)
}

/// Which panel is drawn, on which kind of backend.
#[derive(Clone, Copy)]
struct PanelKind {
    /// The full view (else the zoom).
    full: bool,
    /// A bitmap backend (its 1-pixel lines leave their end points out: they are filled in).
    bitmap: bool,
}

/// One panel: axes over the raster, flux lines, outlines, region names, and in the full view
/// the zoom's frame.
fn panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pic: &Picture,
    rect: (i32, i32, u32, u32),
    raster: &Raster,
    title: &str,
    kind: PanelKind,
    zoom: Option<&Raster>,
) -> Result<(), ReportError> {
    let full = kind.full;
    let (x, y, w, h) = rect;
    root.draw(&Text::new(
        title.to_string(),
        (x, y - PANEL_TITLE_PX + 4),
        ("sans-serif", 16).into_font().color(&BLACK),
    ))
    .map_err(plot_err)?;
    let area = root.clone().shrink(
        (x - Y_LABELS_PX, y),
        (w + Y_LABELS_PX as u32, h + X_LABELS_PX as u32),
    );
    let win = raster.window;
    let mut chart = ChartBuilder::on(&area)
        .x_label_area_size(X_LABELS_PX as u32)
        .y_label_area_size(Y_LABELS_PX as u32)
        .build_cartesian_2d(win[0] * 1e3..win[1] * 1e3, win[2] * 1e3..win[3] * 1e3)
        .map_err(plot_err)?;
    let (xt, xd) = nice_ticks(win[0] * 1e3, win[1] * 1e3, 6);
    let (yt, yd) = nice_ticks(win[2] * 1e3, win[3] * 1e3, 6);
    let xf = move |v: &f64| tick_label(*v, xd);
    let yf = move |v: &f64| tick_label(*v, yd);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("r (mm)")
        .y_desc("z (mm)")
        .x_labels(xt.len().max(2))
        .y_labels(yt.len().max(2))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(plot_err)?;
    overlays(&mut chart, pic, raster, kind)?;
    if let (true, Some(z)) = (full, zoom) {
        let zw = z.window;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(zw[0] * 1e3, zw[2] * 1e3), (zw[1] * 1e3, zw[3] * 1e3)],
                RGBColor(255, 60, 60).stroke_width(2),
            )))
            .map_err(plot_err)?;
    }
    labels(root, pic, rect, raster)
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Flux lines and region outlines of a panel, clipped to its window.
fn overlays<DB: DrawingBackend>(
    chart: &mut Chart<DB>,
    pic: &Picture,
    raster: &Raster,
    kind: PanelKind,
) -> Result<(), ReportError> {
    let full = kind.full;
    let data = pic.data;
    let win = raster.window;
    let touches = |c: usize| {
        let p = data.triangles[c].map(|v| data.points[v]);
        let lo_r = p.iter().map(|q| q[0]).fold(f64::MAX, f64::min);
        let hi_r = p.iter().map(|q| q[0]).fold(f64::MIN, f64::max);
        let lo_z = p.iter().map(|q| q[1]).fold(f64::MAX, f64::min);
        let hi_z = p.iter().map(|q| q[1]).fold(f64::MIN, f64::max);
        hi_r >= win[0] && lo_r <= win[1] && hi_z >= win[2] && lo_z <= win[3]
    };
    let cells: Vec<usize> = (0..data.triangles.len()).filter(|&c| touches(c)).collect();
    let sub = crate::fem::probe::refined_flux_cells(&data.mesh, &data.a_nodes, 3, &cells);
    // the zoom has its own levels over the flux inside it, so lines cross it there too
    let levels = if full {
        flux_levels(&data.flux_wb, pic.flux_lines)
    } else {
        flux_levels(&sub.2, 16)
    };
    let mm = |p: [f64; 2]| (p[0] * 1e3, p[1] * 1e3);
    let line = RGBColor(15, 15, 15).stroke_width(1);
    for level in levels {
        let segs: Vec<[[f64; 2]; 2]> =
            crate::report::field::iso_on_cells(&sub.0, &sub.1, &sub.2, level)
                .into_iter()
                .filter_map(|s| clip_segment(s[0], s[1], win))
                .collect();
        // one polyline per connected piece: isolated segments leave a pixel out at every
        // joint in the bitmap (dashed lines), and cost one SVG element each
        let tol = 1e-9 * (win[1] - win[0]).max(win[3] - win[2]);
        let lines = chain(&segs, tol);
        if kind.bitmap {
            chart
                .draw_series(
                    lines
                        .iter()
                        .flatten()
                        .map(|&p| Pixel::new(mm(p), RGBColor(15, 15, 15))),
                )
                .map_err(plot_err)?;
        }
        chart
            .draw_series(
                lines
                    .into_iter()
                    .map(|l| PathElement::new(l.into_iter().map(mm).collect::<Vec<_>>(), line)),
            )
            .map_err(plot_err)?;
    }
    let outline = WHITE.stroke_width(2);
    chart
        .draw_series(
            crate::report::field::region_edges(data)
                .into_iter()
                .filter_map(|e| clip_segment(data.points[e[0]], data.points[e[1]], win))
                .map(|s| PathElement::new(vec![mm(s[0]), mm(s[1])], outline)),
        )
        .map_err(plot_err)?;
    Ok(())
}

/// The region names, each where its region is widest, on a dark box for contrast; a region
/// too thin for its name is not labelled.
fn labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pic: &Picture,
    rect: (i32, i32, u32, u32),
    raster: &Raster,
) -> Result<(), ReportError> {
    let names = &pic.data.region_names;
    for (k, spot) in raster.label_spots(names.len()).into_iter().enumerate() {
        let Some((px, py, dist)) = spot else { continue };
        let name = &names[k];
        let half_w = 3.7 * name.chars().count() as f64 + 5.0;
        if dist < half_w.clamp(12.0, 40.0) {
            continue;
        }
        let (cx, cy) = (rect.0 + px as i32, rect.1 + py as i32);
        let hw = half_w as i32;
        root.draw(&Rectangle::new(
            [(cx - hw, cy - 10), (cx + hw, cy + 10)],
            BLACK.mix(0.55).filled(),
        ))
        .map_err(plot_err)?;
        root.draw(&Text::new(
            name.clone(),
            (cx - hw + 4, cy - 8),
            ("sans-serif", 14).into_font().color(&WHITE),
        ))
        .map_err(plot_err)?;
    }
    Ok(())
}

/// The colour bar: the scale's colours from its bottom to its top, ticks at round values, the
/// top value written at the top ("max" for a sequential scale).
fn colour_bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (x, y, w, h): (i32, i32, u32, u32),
    scale: &Scale,
    caption: &str,
) -> Result<(), ReportError> {
    let (lo, hi) = scale.range();
    let to_y = |v: f64| y + ((hi - v) / (hi - lo).max(f64::MIN_POSITIVE) * h as f64).round() as i32;
    for py in 0..h as i32 {
        let v = hi - (py as f64 + 0.5) / h as f64 * (hi - lo);
        let c = scale.colour(v);
        root.draw(&Rectangle::new(
            [(x, y + py), (x + w as i32, y + py + 1)],
            RGBColor(c[0], c[1], c[2]).filled(),
        ))
        .map_err(plot_err)?;
    }
    root.draw(&Rectangle::new(
        [(x, y), (x + w as i32, y + h as i32)],
        BLACK.stroke_width(1),
    ))
    .map_err(plot_err)?;
    root.draw(&Text::new(
        caption.to_string(),
        (x - 20, y - 22),
        ("sans-serif", 15).into_font().color(&BLACK),
    ))
    .map_err(plot_err)?;
    let (ticks, decimals) = nice_ticks(lo, hi, 6);
    let top_label = crate::format::readable(hi);
    for t in ticks {
        let ty = to_y(t);
        // a tick too close to the top label would overlap it
        let near_end = (ty - y).abs() < 16 || (lo < 0.0 && (ty - y - h as i32).abs() < 16);
        if near_end {
            continue;
        }
        root.draw(&PathElement::new(
            vec![(x + w as i32, ty), (x + w as i32 + 6, ty)],
            BLACK,
        ))
        .map_err(plot_err)?;
        root.draw(&Text::new(
            tick_label(t, decimals),
            (x + w as i32 + 9, ty - 7),
            ("sans-serif", 14).into_font().color(&BLACK),
        ))
        .map_err(plot_err)?;
    }
    let top_text = match scale {
        Scale::Sequential { .. } => format!("max {top_label}"),
        Scale::Diverging { .. } => format!("+{top_label}"),
    };
    let label = |text: String, ty: i32| {
        root.draw(&Text::new(
            text,
            (x + w as i32 + 9, ty - 7),
            ("sans-serif", 14).into_font().color(&BLACK),
        ))
        .map_err(plot_err)
    };
    label(top_text, y)?;
    if let Scale::Diverging { .. } = scale {
        label(format!("-{top_label}"), y + h as i32)?;
    }
    Ok(())
}
