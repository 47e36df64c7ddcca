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

use plotters::coord::Shift;
use plotters::prelude::*;

use super::ReportError;
use crate::fem::api::FieldData;

/// How values map to colours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    /// 0 (dark) to `top` (bright), viridis; larger values are drawn with the top colour.
    Sequential {
        /// The value of the top colour.
        top: f64,
    },
    /// -`max_abs` (blue) through 0 (white) to +`max_abs` (red).
    Diverging {
        /// The magnitude of the end colours.
        max_abs: f64,
    },
}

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

/// Viridis (5 anchors, linear between them); t in [0, 1].
pub fn viridis(t: f64) -> [u8; 3] {
    const C: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    ramp(&C, t)
}

/// Blue - white - red (Moreland's cool-warm ends); t in [0, 1], 0.5 white.
pub fn diverging(t: f64) -> [u8; 3] {
    const C: [[f64; 3]; 5] = [
        [59.0, 76.0, 192.0],
        [141.0, 176.0, 254.0],
        [245.0, 245.0, 245.0],
        [244.0, 154.0, 123.0],
        [180.0, 4.0, 38.0],
    ];
    ramp(&C, t)
}

fn ramp(c: &[[f64; 3]; 5], t: f64) -> [u8; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let lerp = |k: usize| (c[i][k] + (c[i + 1][k] - c[i][k]) * f).round() as u8;
    [lerp(0), lerp(1), lerp(2)]
}

/// Colour bands of the scale (as FEMM's density plot has bands: fine enough to look smooth,
/// few enough for a compact PNG).
const BANDS: f64 = 64.0;

impl Scale {
    /// The colour of `v`.
    pub fn colour(&self, v: f64) -> [u8; 3] {
        let band = |t: f64| ((t.clamp(0.0, 1.0) * BANDS).floor().min(BANDS - 1.0) + 0.5) / BANDS;
        match *self {
            Scale::Sequential { top } => viridis(band(v / top.max(f64::MIN_POSITIVE))),
            Scale::Diverging { max_abs } => {
                diverging(band(0.5 + 0.5 * v / max_abs.max(f64::MIN_POSITIVE)))
            }
        }
    }

    /// The value range of the colour bar.
    pub fn range(&self) -> (f64, f64) {
        match *self {
            Scale::Sequential { top } => (0.0, top),
            Scale::Diverging { max_abs } => (-max_abs, max_abs),
        }
    }
}

/// Round tick values inside `[lo, hi]`: steps of 1, 2 or 5 times a power of ten, about `n` of
/// them; with the number of decimals their labels need.
pub fn nice_ticks(lo: f64, hi: f64, n: usize) -> (Vec<f64>, usize) {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return (vec![lo], 0);
    }
    let raw = span / n.max(1) as f64;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p);
    let decimals = (-(step.log10().floor() as i32)).max(0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let ticks = (first..=last).map(|k| k as f64 * step).collect();
    (ticks, decimals)
}

/// A tick label with `decimals` decimals, never "-0".
pub fn tick_label(v: f64, decimals: usize) -> String {
    super::format::fixed(v, decimals)
}

/// The full view: the bounding box of the non-air cells with a 15 % margin, m.
pub fn device_window(data: &FieldData) -> [f64; 4] {
    let ([r0, r1], [z0, z1]) = super::field::device_window(data);
    [r0, r1, z0, z1]
}

/// The zoom window on the gap, m: centred on the mid-gap line (when the data has one) where
/// |B| changes most between neighbouring samples, i.e. at a pole's corner where the field
/// fringes; else at the air cell of largest |B| inside the device window; half-size the larger
/// of 4 gaps and 0.15 mm. None when the field is zero everywhere.
pub fn zoom_window(data: &FieldData) -> Option<[f64; 4]> {
    let half = (4.0 * data.gap_m).max(0.15e-3);
    let along_line = data
        .lines
        .iter()
        .find(|l| l.name == "mid-gap")
        .and_then(|l| {
            let b: Vec<(f64, [f64; 2])> = l
                .samples
                .iter()
                .filter(|s| s.b_r_t.is_finite() && s.b_z_t.is_finite())
                .map(|s| (s.b_r_t.hypot(s.b_z_t), [s.r_m, s.z_m]))
                .collect();
            b.windows(2)
                .map(|w| ((w[1].0 - w[0].0).abs(), w[0].1, w[1].1))
                .filter(|x| x.0 > 0.0)
                .max_by(|x, y| x.0.total_cmp(&y.0))
                .map(|(_, p, q)| [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])])
        });
    let centre = along_line.or_else(|| peak_air_cell(data))?;
    let r0 = (centre[0] - half).max(0.0);
    Some([r0, r0 + 2.0 * half, centre[1] - half, centre[1] + half])
}

/// The centroid of the air cell of largest |B| inside the device window.
fn peak_air_cell(data: &FieldData) -> Option<[f64; 2]> {
    let air = data.region_names.iter().position(|n| n == "air")?;
    let w = device_window(data);
    let mut best: Option<(f64, [f64; 2])> = None;
    for (c, t) in data.triangles.iter().enumerate() {
        if data.cell_region[c] != air {
            continue;
        }
        let p = t.map(|v| data.points[v]);
        let m = [
            (p[0][0] + p[1][0] + p[2][0]) / 3.0,
            (p[0][1] + p[1][1] + p[2][1]) / 3.0,
        ];
        let inside = m[0] >= w[0] && m[0] <= w[1] && m[1] >= w[2] && m[1] <= w[3];
        let b = data.cell_b_t[c][0].hypot(data.cell_b_t[c][1]);
        if inside && b > 0.0 && best.is_none_or(|(x, _)| b > x) {
            best = Some((b, m));
        }
    }
    best.map(|(_, m)| m)
}

/// Values and regions of the pixels of a panel: the window (m) and the pixel size.
pub struct Raster {
    /// [r0, r1, z0, z1] of the window, m.
    pub window: [f64; 4],
    /// Width, pixels.
    pub w: usize,
    /// Height, pixels.
    pub h: usize,
    /// Value at each pixel centre (row-major from the top), NaN outside the mesh.
    pub value: Vec<f64>,
    /// Region index at each pixel (`usize::MAX` outside the mesh).
    pub region: Vec<usize>,
}

impl Raster {
    /// Samples `values` of `data` at the centres of a `w` x `h` pixel grid over `window`.
    pub fn sample(
        data: &FieldData,
        values: Values,
        window: [f64; 4],
        w: usize,
        h: usize,
    ) -> Raster {
        let (mut value, mut region) = (vec![f64::NAN; w * h], vec![usize::MAX; w * h]);
        let [r0, r1, z0, z1] = window;
        let (dr, dz) = ((r1 - r0) / w as f64, (z1 - z0) / h as f64);
        let mesh = &data.mesh;
        for (c, t) in data.triangles.iter().enumerate() {
            let v = t.map(|i| data.points[i]);
            let (lo_r, hi_r) = (
                v.iter().map(|p| p[0]).fold(f64::MAX, f64::min),
                v.iter().map(|p| p[0]).fold(f64::MIN, f64::max),
            );
            let (lo_z, hi_z) = (
                v.iter().map(|p| p[1]).fold(f64::MAX, f64::min),
                v.iter().map(|p| p[1]).fold(f64::MIN, f64::max),
            );
            if hi_r < r0 || lo_r > r1 || hi_z < z0 || lo_z > z1 {
                continue;
            }
            let px = |r: f64| ((r - r0) / dr - 0.5).clamp(-1.0, w as f64);
            let py = |z: f64| ((z1 - z) / dz - 0.5).clamp(-1.0, h as f64);
            let (x0, x1) = (
                px(lo_r).ceil().max(0.0) as usize,
                px(hi_r).floor().min(w as f64 - 1.0),
            );
            let (y0, y1) = (
                py(hi_z).ceil().max(0.0) as usize,
                py(lo_z).floor().min(h as f64 - 1.0),
            );
            if x1 < 0.0 || y1 < 0.0 {
                continue;
            }
            let det = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1])
                - (v[2][0] - v[0][0]) * (v[1][1] - v[0][1]);
            if det == 0.0 {
                continue;
            }
            let nodes = cell_nodes(mesh, c);
            for y in y0..=(y1 as usize) {
                let z = z1 - (y as f64 + 0.5) * dz;
                for x in x0..=(x1 as usize) {
                    let k = y * w + x;
                    if region[k] != usize::MAX {
                        continue;
                    }
                    let r = r0 + (x as f64 + 0.5) * dr;
                    let l1 = ((r - v[0][0]) * (v[2][1] - v[0][1])
                        - (v[2][0] - v[0][0]) * (z - v[0][1]))
                        / det;
                    let l2 = ((v[1][0] - v[0][0]) * (z - v[0][1])
                        - (r - v[0][0]) * (v[1][1] - v[0][1]))
                        / det;
                    let l = [1.0 - l1 - l2, l1, l2];
                    if l.iter().any(|x| *x < -1e-12) {
                        continue;
                    }
                    value[k] = match values {
                        Values::BAbs => {
                            let b = crate::fem::post::b_at(mesh, &nodes, &data.a_nodes, &l);
                            b[0].hypot(b[1])
                        }
                        Values::Corners(cv) => cv
                            .get(c)
                            .map_or(f64::NAN, |q| l[0] * q[0] + l[1] * q[1] + l[2] * q[2]),
                    };
                    region[k] = data.cell_region[c];
                }
            }
        }
        Raster {
            window,
            w,
            h,
            value,
            region,
        }
    }

    /// The largest |value| of the raster.
    pub fn max_abs(&self) -> f64 {
        self.value
            .iter()
            .filter(|v| v.is_finite())
            .fold(0.0f64, |a, v| a.max(v.abs()))
    }

    /// RGB pixels by `scale` (white outside the mesh).
    pub fn rgb(&self, scale: &Scale) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.value.len() * 3);
        for v in &self.value {
            out.extend(if v.is_finite() {
                scale.colour(*v)
            } else {
                [255, 255, 255]
            });
        }
        out
    }

    /// Per region, the pixel farthest from any other region and that distance (pixels): where
    /// its name is written (chamfer distance transform of the region image).
    pub fn label_spots(&self, n_regions: usize) -> Vec<Option<(usize, usize, f64)>> {
        let (w, h) = (self.w, self.h);
        let mut d = vec![f64::INFINITY; w * h];
        for y in 0..h {
            for x in 0..w {
                let k = y * w + x;
                let edge = x == 0 || y == 0 || x + 1 == w || y + 1 == h;
                let differs = |j: usize| self.region[j] != self.region[k];
                if edge || differs(k - 1) || differs(k + 1) || differs(k - w) || differs(k + w) {
                    d[k] = 0.0;
                }
            }
        }
        let s2 = std::f64::consts::SQRT_2;
        for y in 1..h {
            for x in 1..w - 1 {
                let k = y * w + x;
                d[k] = d[k]
                    .min(d[k - 1] + 1.0)
                    .min(d[k - w] + 1.0)
                    .min(d[k - w - 1] + s2)
                    .min(d[k - w + 1] + s2);
            }
        }
        for y in (0..h - 1).rev() {
            for x in (1..w - 1).rev() {
                let k = y * w + x;
                d[k] = d[k]
                    .min(d[k + 1] + 1.0)
                    .min(d[k + w] + 1.0)
                    .min(d[k + w + 1] + s2)
                    .min(d[k + w - 1] + s2);
            }
        }
        let mut best: Vec<Option<(usize, usize, f64)>> = vec![None; n_regions];
        for (k, &r) in self.region.iter().enumerate() {
            if r < n_regions && best[r].is_none_or(|b| d[k] > b.2) {
                best[r] = Some((k % w, k / w, d[k]));
            }
        }
        best
    }
}

fn cell_nodes(mesh: &crate::mesh::Mesh, c: usize) -> [usize; 6] {
    let t = mesh.triangles[c];
    let mut nodes = [t[0], t[1], t[2], 0, 0, 0];
    if let Some(m) = mesh.midpoints.as_ref().and_then(|x| x.get(c)) {
        nodes[3..].copy_from_slice(m);
    }
    nodes
}

/// Layout of the picture, pixels.
struct Layout {
    size: (u32, u32),
    /// Plotting rectangles (x, y, w, h) of the full view and the zoom.
    panels: Vec<(i32, i32, u32, u32)>,
    /// The colour bar's rectangle.
    bar: (i32, i32, u32, u32),
}

const TITLE_PX: i32 = 40;
const PANEL_TITLE_PX: i32 = 26;
const Y_LABELS_PX: i32 = 64;
const X_LABELS_PX: i32 = 44;
const PLOT_H: u32 = 560;
const BAR_PX: i32 = 150;

fn layout(full: [f64; 4], zoom: Option<[f64; 4]>) -> Layout {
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

/// The colours a picture is made of, for its indexed PNG: the scale's bands, the same darkened
/// as under a label box, greys (text, axes, flux lines), white and the zoom frame's red.
fn palette(scale: &Scale) -> Vec<[u8; 3]> {
    let (lo, hi) = scale.range();
    let bands: Vec<[u8; 3]> = (0..BANDS as usize)
        .map(|k| scale.colour(lo + (k as f64 + 0.5) / BANDS * (hi - lo)))
        .collect();
    let mut p = bands.clone();
    p.extend(
        bands
            .iter()
            .map(|c| c.map(|x| (x as f64 * 0.45).round() as u8)),
    );
    p.extend((0..=255u32).step_by(9).map(|g| [g as u8; 3]));
    p.extend([[255, 255, 255], [0, 0, 0], [255, 60, 60], [15, 15, 15]]);
    p.truncate(256);
    p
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
    let png = super::png::encode_indexed(&buf, w, h, &palette(&scale)).map_err(plot_err)?;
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

fn draw<DB: DrawingBackend>(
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
            format!("{} ({} um)", names[1], super::format::um(pic.data.gap_m))
        };
        let kind = PanelKind {
            full: k == 0,
            bitmap: images.is_some(),
        };
        panel(root, pic, *rect, raster, &title, kind, rasters.get(1))?;
    }
    colour_bar(root, lay.bar, scale, &pic.bar)
}

/// One panel: axes over the raster, flux lines, outlines, region names, and in the full view
/// the zoom's frame.
/// Which panel is drawn, on which kind of backend.
#[derive(Clone, Copy)]
struct PanelKind {
    /// The full view (else the zoom).
    full: bool,
    /// A bitmap backend (its 1-pixel lines leave their end points out: they are filled in).
    bitmap: bool,
}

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
        let segs: Vec<[[f64; 2]; 2]> = super::field::iso_on_cells(&sub.0, &sub.1, &sub.2, level)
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
            super::field::region_edges(data)
                .into_iter()
                .filter_map(|e| clip_segment(data.points[e[0]], data.points[e[1]], win))
                .map(|s| PathElement::new(vec![mm(s[0]), mm(s[1])], outline)),
        )
        .map_err(plot_err)?;
    Ok(())
}

/// Joins segments that share end points (within `tol`) into polylines.
pub fn chain(segs: &[[[f64; 2]; 2]], tol: f64) -> Vec<Vec<[f64; 2]>> {
    use std::collections::HashMap;
    let key = |p: [f64; 2]| ((p[0] / tol).round() as i64, (p[1] / tol).round() as i64);
    let mut at: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, s) in segs.iter().enumerate() {
        at.entry(key(s[0])).or_default().push(i);
        at.entry(key(s[1])).or_default().push(i);
    }
    let mut used = vec![false; segs.len()];
    let mut out = Vec::new();
    for start in 0..segs.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let mut line = std::collections::VecDeque::from(vec![segs[start][0], segs[start][1]]);
        for forward in [true, false] {
            loop {
                let end = if forward {
                    *line.back().unwrap()
                } else {
                    *line.front().unwrap()
                };
                let next = at
                    .get(&key(end))
                    .and_then(|v| v.iter().find(|&&j| !used[j]).copied());
                let Some(j) = next else { break };
                used[j] = true;
                let s = segs[j];
                let far = if key(s[0]) == key(end) { s[1] } else { s[0] };
                if forward {
                    line.push_back(far);
                } else {
                    line.push_front(far);
                }
            }
        }
        out.push(line.into_iter().collect());
    }
    out
}

/// The part of the segment a-b inside the window w = [r0, r1, z0, z1] (Liang-Barsky).
pub fn clip_segment(a: [f64; 2], b: [f64; 2], w: [f64; 4]) -> Option<[[f64; 2]; 2]> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d[0], a[0] - w[0]),
        (d[0], w[1] - a[0]),
        (-d[1], a[1] - w[2]),
        (d[1], w[3] - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then(|| {
        let at = |t: f64| [a[0] + t * d[0], a[1] + t * d[1]];
        [at(t0), at(t1)]
    })
}

/// Flux levels: `n` evenly spaced contours strictly inside the range of `values`.
fn flux_levels(values: &[f64], n: usize) -> Vec<f64> {
    let (lo, hi) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return vec![];
    }
    (1..=n)
        .map(|k| lo + (hi - lo) * k as f64 / (n + 1) as f64)
        .collect()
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
    let top_label = super::format::readable(hi);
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

/// The |B| picture of a solve : SVG, PNG and the scale drawn.
pub fn b_picture(data: &FieldData, flux_lines: usize) -> Result<Rendered, ReportError> {
    render(&Picture {
        data,
        values: Values::BAbs,
        scale: None,
        title: format!(
            "|B| (colour, interpolated from the P2 field) and flux lines (2 pi r A_phi); gap {} um, I = {} A",
            super::format::um(data.gap_m),
            super::format::readable(data.current_a)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_labels_have_the_decimals_they_need() {
        let (t, d) = nice_ticks(0.0, 2.478, 6);
        assert_eq!(t, vec![0.0, 0.5, 1.0, 1.5, 2.0]);
        assert_eq!(d, 1);
        assert_eq!(tick_label(1.5, d), "1.5");
        let (t, d) = nice_ticks(-0.4, 0.4, 6);
        assert!(t.contains(&0.0) && d == 1, "{t:?}");
        assert_eq!(tick_label(-1e-17, 1), "0.0");
        let (t, _) = nice_ticks(3.0, 3.6, 6);
        assert!(
            t.len() >= 3 && t.iter().all(|x| (3.0..=3.6).contains(x)),
            "{t:?}"
        );
    }

    #[test]
    fn segments_are_clipped_to_the_window() {
        let w = [0.0, 1.0, 0.0, 1.0];
        // crossing the whole window, both ends outside: kept, cut at the border
        let s = clip_segment([-1.0, 0.5], [2.0, 0.5], w).unwrap();
        assert_eq!(s, [[0.0, 0.5], [1.0, 0.5]]);
        assert!(clip_segment([-1.0, 2.0], [2.0, 2.0], w).is_none());
        let s = clip_segment([0.5, 0.5], [0.5, 3.0], w).unwrap();
        assert_eq!(s, [[0.5, 0.5], [0.5, 1.0]]);
    }

    #[test]
    fn segments_sharing_ends_chain_into_one_polyline() {
        let segs = [
            [[1.0, 0.0], [2.0, 0.0]],
            [[0.0, 0.0], [1.0, 1e-15]],
            [[2.0, 0.0], [3.0, 1.0]],
            [[5.0, 5.0], [6.0, 5.0]],
        ];
        let lines = chain(&segs, 1e-9);
        assert_eq!(lines.len(), 2);
        let long = lines
            .iter()
            .find(|l| l.len() == 4)
            .expect("three joined segments");
        assert!(long[0] == [0.0, 0.0] || long[0] == [3.0, 1.0], "{long:?}");
    }

    #[test]
    fn scales_map_their_ends_to_the_ends_of_the_colour_maps() {
        let s = Scale::Sequential { top: 2.0 };
        assert_eq!(s.colour(0.0), viridis(0.5 / BANDS));
        assert_eq!(s.colour(5.0), s.colour(2.0), "clipped at the top");
        let d = Scale::Diverging { max_abs: 3.0 };
        let white = d.colour(0.0);
        assert!(white.iter().all(|&c| c > 230), "{white:?}");
        let (neg, pos) = (d.colour(-3.0), d.colour(3.0));
        assert!(neg[2] > neg[0] && pos[0] > pos[2], "blue below, red above");
        assert_eq!(d.range(), (-3.0, 3.0));
    }
}
