//! Field pictures in the manner of FEMM's density plot, drawn from [`FieldData`] only: the
//! colour of every pixel is the field's value at the pixel's centre, evaluated from the
//! element's own interpolation (|B| from the P2 A_phi: B = curl(A e_phi) on the cell holding
//! the pixel; a cell-corner field such as the eddy-current density linearly), never a cell
//! mean. Two panels side by side, the whole device and a zoom on the gap, on one colour scale
//! whose top is the largest value drawn (the colour bar says so); region outlines, region
//! names, flux lines (iso-lines of 2 pi r A_phi on the P2 field refined 3x3 per cell); the
//! colour bar with ticks at round values. Signed fields (J_phi) use a diverging map symmetric
//! about 0 ([`Scale::Diverging`]); a run's snapshots share one scale when the caller passes it.
//!
//! The colour field is one raster per panel: embedded as a PNG `<image>` in the SVG (the
//! outlines, lines and text stay vector), drawn into the bitmap for the PNG. Every pixel of a
//! panel lies inside its window and the mesh covers the window, so the border is straight.

mod colour;
mod draw;
mod lines;
mod raster;

use plotters::prelude::*;

pub use colour::{diverging, nice_ticks, tick_label, viridis, Scale};
pub use lines::{chain, clip_segment};
pub use raster::{device_window, zoom_window, Raster};

use super::ReportError;
use crate::fem::problem::FieldData;
use draw::{draw, layout, Layout};

/// What colours the pixels.
#[derive(Debug, Clone, Copy)]
pub enum Values<'a> {
    /// |B| (T) from the element's interpolation of A_phi at each pixel.
    BAbs,
    /// A value per cell corner (`[cell][corner]`, corners as `FieldData::triangles`),
    /// interpolated linearly in each cell.
    Corners(&'a [[f64; 3]]),
}

/// A picture to draw.
pub struct Picture<'a> {
    /// The solved field (mesh, A_phi, flux, regions).
    pub data: &'a FieldData,
    /// The coloured quantity.
    pub values: Values<'a>,
    /// The colour scale; `None`: sequential up to the largest value drawn.
    pub scale: Option<Scale>,
    /// Title above both panels.
    pub title: String,
    /// Caption of the colour bar, with its unit.
    pub bar: String,
    /// Flux lines in the full view.
    pub flux_lines: usize,
}

/// A drawn picture: SVG text, PNG bytes and the scale used (with the largest |value| drawn).
pub struct Rendered {
    /// The SVG document.
    pub svg: String,
    /// The PNG file's bytes.
    pub png: Vec<u8>,
    /// The colour scale the picture was drawn with.
    pub scale: Scale,
    /// The largest |value| of any pixel drawn (both panels).
    pub max_drawn: f64,
    /// The zoom window, m ([r0, r1, z0, z1]; None: one panel).
    pub zoom_m: Option<[f64; 4]>,
}

fn plot_err(e: impl ToString) -> ReportError {
    ReportError::Plot {
        what: "field picture".into(),
        problem: e.to_string(),
    }
}

/// Draws `pic` (module docs): SVG, PNG and the scale used.
pub fn render(pic: &Picture) -> Result<Rendered, ReportError> {
    if !super::field::register_font() {
        return Err(plot_err("the bundled font could not be loaded"));
    }
    let full = device_window(pic.data);
    let zoom = zoom_window(pic.data);
    let lay = layout(full, zoom);
    let windows: Vec<[f64; 4]> = std::iter::once(full).chain(zoom).collect();
    let rasters: Vec<Raster> = windows
        .iter()
        .zip(&lay.panels)
        .map(|(win, p)| Raster::sample(pic.data, pic.values, *win, p.2 as usize, p.3 as usize))
        .collect();
    let max_drawn = rasters.iter().map(Raster::max_abs).fold(0.0, f64::max);
    let scale = pic.scale.unwrap_or(Scale::Sequential {
        top: if max_drawn > 0.0 { max_drawn } else { 1.0 },
    });
    let images: Vec<Vec<u8>> = rasters.iter().map(|r| r.rgb(&scale)).collect();
    let (w, h) = lay.size;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root, pic, &lay, &rasters, &scale, Some(&images))?;
        root.present().map_err(plot_err)?;
    }
    let png = super::png::encode_indexed(&buf, w, h, &colour::palette(&scale)).map_err(plot_err)?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw(&root, pic, &lay, &rasters, &scale, None)?;
        root.present().map_err(plot_err)?;
    }
    let svg = embed_rasters(svg, &lay, &rasters, &images)?;
    Ok(Rendered {
        svg,
        png,
        scale,
        max_drawn,
        zoom_m: zoom,
    })
}

/// Puts each panel's raster into the SVG as a PNG `<image>` right after the background, so
/// the vector outlines, lines and text are drawn over it.
fn embed_rasters(
    svg: String,
    lay: &Layout,
    rasters: &[Raster],
    images: &[Vec<u8>],
) -> Result<String, ReportError> {
    let mut tags = String::new();
    for ((x, y, w, h), (r, img)) in lay.panels.iter().zip(rasters.iter().zip(images)) {
        let png = super::png::encode_indexed(img, r.w as u32, r.h as u32, &[]).map_err(plot_err)?;
        tags.push_str(&format!(
            "<image x=\"{x}\" y=\"{y}\" width=\"{w}\" height=\"{h}\" preserveAspectRatio=\"none\" \
             href=\"data:image/png;base64,{}\"/>\n",
            super::png::base64(&png)
        ));
    }
    let at = svg
        .find("<rect")
        .and_then(|i| svg[i..].find("/>").map(|j| i + j + 2))
        .ok_or_else(|| plot_err("the SVG has no background rectangle"))?;
    let mut out = svg;
    out.insert_str(at, &format!("\n{tags}"));
    Ok(out)
}

/// The |B| picture of a solve : SVG, PNG and the scale drawn.
pub fn b_picture(data: &FieldData, flux_lines: usize) -> Result<Rendered, ReportError> {
    render(&Picture {
        data,
        values: Values::BAbs,
        scale: None,
        title: format!(
            "|B| (colour, interpolated from the P2 field) and flux lines (2 pi r A_phi); gap {} um, I = {} A",
            crate::format::um(data.gap_m),
            crate::format::readable(data.current_a)
        ),
        bar: "|B| (T)".into(),
        flux_lines,
    })
}

/// Draws the field picture (SVG text).
pub fn field_svg(data: &FieldData, flux_lines: usize) -> Result<String, ReportError> {
    Ok(b_picture(data, flux_lines)?.svg)
}

/// Draws the field picture as PNG bytes.
pub fn field_png(data: &FieldData, flux_lines: usize) -> Result<Vec<u8>, ReportError> {
    Ok(b_picture(data, flux_lines)?.png)
}

/// Writes the field picture as PNG.
pub fn write_field_png(data: &FieldData, path: &std::path::Path) -> Result<(), ReportError> {
    super::write_atomic(path, &field_png(data, 24)?)
}

/// Writes the field picture as SVG.
pub fn write_field_svg(data: &FieldData, path: &std::path::Path) -> Result<(), ReportError> {
    let svg = field_svg(data, 24)?;
    super::write_atomic(path, svg.as_bytes())
}
