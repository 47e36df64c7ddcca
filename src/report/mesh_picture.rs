//! The mesh picture: two panels, the device with its regions coloured and a zoom on the gap,
//! drawn with plotters from the [`Mesh`] only (SVG string, or PNG file).

use crate::mesh::{Mesh, MeshError};
use plotters::coord::Shift;
use plotters::prelude::*;

/// What to draw: the two windows (mm) and a colour per region.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PictureSpec {
    /// [r0, r1, z0, z1] of the overview, mm.
    pub overview_mm: [f64; 4],
    /// [r0, r1, z0, z1] of the zoom, mm.
    pub zoom_mm: [f64; 4],
    /// RGB colour per region (same order as `Mesh::region_names`).
    pub colours: Vec<[u8; 3]>,
    /// Title of the picture.
    pub title: String,
}

/// A colour for a material name: steels grey, copper orange, aluminium blue, bronze gold, air
/// white, anything else from a small palette.
pub fn material_colour(material: &str, k: usize) -> [u8; 3] {
    let m = material.to_ascii_lowercase();
    if m == "air" {
        [255, 255, 255]
    } else if m.contains("steel") || m.contains("s15c") || m.contains("iron") {
        [150, 155, 165]
    } else if m.contains("copper") {
        [230, 140, 60]
    } else if m.contains("alumin") {
        [140, 190, 235]
    } else if m.contains("bronze") || m.contains("c519") {
        [220, 190, 90]
    } else {
        const P: [[u8; 3]; 4] = [
            [160, 210, 140],
            [210, 160, 210],
            [240, 220, 120],
            [180, 180, 240],
        ];
        P[k % P.len()]
    }
}

fn font_registered() -> bool {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ONCE.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/DejaVuSans.ttf"),
        )
        .is_ok()
    })
}

fn err<E: std::fmt::Display>(e: E) -> MeshError {
    MeshError::Picture(e.to_string())
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    mesh: &Mesh,
    spec: &PictureSpec,
    win: [f64; 4],
    caption: &str,
) -> Result<(), MeshError>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(45)
        .build_cartesian_2d(win[0]..win[1], win[2]..win[3])
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("r (mm)")
        .y_desc("z (mm)")
        .draw()
        .map_err(err)?;
    let inside = |p: [f64; 2]| {
        let (x, y) = (p[0] * 1e3, p[1] * 1e3);
        x >= win[0] && x <= win[1] && y >= win[2] && y <= win[3]
    };
    let mut fills = Vec::new();
    let mut lines = Vec::new();
    for (c, t) in mesh.triangles.iter().enumerate() {
        let ps = t.map(|k| mesh.points[k]);
        let (rmin, rmax) = (
            ps.iter().map(|p| p[0]).fold(f64::MAX, f64::min),
            ps.iter().map(|p| p[0]).fold(f64::MIN, f64::max),
        );
        let (zmin, zmax) = (
            ps.iter().map(|p| p[1]).fold(f64::MAX, f64::min),
            ps.iter().map(|p| p[1]).fold(f64::MIN, f64::max),
        );
        let overlaps = rmax * 1e3 >= win[0]
            && rmin * 1e3 <= win[1]
            && zmax * 1e3 >= win[2]
            && zmin * 1e3 <= win[3];
        if !overlaps && !ps.iter().any(|&p| inside(p)) {
            continue;
        }
        let clip = |p: [f64; 2]| (p[0] * 1e3).clamp(win[0], win[1]);
        let clipz = |p: [f64; 2]| (p[1] * 1e3).clamp(win[2], win[3]);
        let poly: Vec<(f64, f64)> = ps.iter().map(|&p| (clip(p), clipz(p))).collect();
        let col = spec
            .colours
            .get(mesh.cell_region[c])
            .copied()
            .unwrap_or([255, 0, 255]);
        fills.push(Polygon::new(
            poly.clone(),
            RGBColor(col[0], col[1], col[2]).filled(),
        ));
        let mut closed = poly;
        closed.push(closed[0]);
        lines.push(PathElement::new(closed, BLACK.mix(0.35).stroke_width(1)));
    }
    chart.draw_series(fills).map_err(err)?;
    chart.draw_series(lines).map_err(err)?;
    Ok(())
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    mesh: &Mesh,
    spec: &PictureSpec,
) -> Result<(), MeshError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(&spec.title, ("sans-serif", 18)).map_err(err)?;
    let panels = root.split_evenly((1, 2));
    panel(
        &panels[0],
        mesh,
        spec,
        spec.overview_mm,
        "device (regions coloured)",
    )?;
    panel(
        &panels[1],
        mesh,
        spec,
        spec.zoom_mm,
        &format!("zoom on the gap ({:.1} um)", mesh.gap_m * 1e6),
    )?;
    root.present().map_err(err)?;
    Ok(())
}

/// The picture as an SVG document.
pub fn render_svg(mesh: &Mesh, spec: &PictureSpec) -> Result<String, MeshError> {
    font_registered();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
        draw(root, mesh, spec)?;
    }
    Ok(out)
}

/// Picture size, pixels.
const SIZE: (u32, u32) = (1400, 700);

/// The picture as PNG bytes (indexed colour when it has at most 256 colours, see
/// [`super::png`]).
pub fn render_png_bytes(mesh: &Mesh, spec: &PictureSpec) -> Result<Vec<u8>, MeshError> {
    if !font_registered() {
        return Err(MeshError::Picture("cannot load the bundled font".into()));
    }
    let (w, h) = SIZE;
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        draw(root, mesh, spec)?;
    }
    super::png::encode_rgb(&rgb, w, h).map_err(MeshError::Picture)
}

/// The picture as a PNG file at `path`.
pub fn render_png(
    mesh: &Mesh,
    spec: &PictureSpec,
    path: &std::path::Path,
) -> Result<(), MeshError> {
    let bytes = render_png_bytes(mesh, spec)?;
    std::fs::write(path, bytes).map_err(|e| MeshError::Picture(format!("{}: {e}", path.display())))
}

impl PictureSpec {
    /// Default windows for a geometry: the device's bounding box (square, with a margin), and a
    /// zoom on the gap at the outer corner of the centre pole (the second fixed vertex, by
    /// radius, on the gap's lower face; the first if there is only one).
    pub fn for_geometry(geom: &crate::geometry::Geometry, mesh: &Mesh) -> PictureSpec {
        let g = mesh.gap_m;
        let pts: Vec<[f64; 2]> = geom
            .regions
            .iter()
            .flat_map(|r| r.shape.polygon_at(g))
            .collect();
        let fold = |f: fn(&[f64; 2]) -> f64, init: f64, op: fn(f64, f64) -> f64| {
            pts.iter().map(f).fold(init, op) * 1e3
        };
        let (r1, z0, z1) = (
            fold(|p| p[0], 0.0, f64::max),
            fold(|p| p[1], f64::MAX, f64::min),
            fold(|p| p[1], f64::MIN, f64::max),
        );
        let span = r1.max(z1 - z0) * 1.15;
        let zc = 0.5 * (z0 + z1);
        let overview_mm = [0.0, span, zc - 0.5 * span, zc + 0.5 * span];
        // The gap's lower face: a fixed z-edge at the base of a gap-dependent coordinate
        // (z = b fixed, z = b + g moving); the lowest such face.
        let fixed_z: Vec<f64> = geom
            .regions
            .iter()
            .flat_map(|r| r.shape.z_coords())
            .filter(|c| c.gap_factor == 0.0)
            .map(|c| c.base_m)
            .collect();
        let tol = 1e-9 * geom.outer.extent_m;
        let moving_bottom = geom
            .regions
            .iter()
            .filter(|r| r.moving)
            .flat_map(|r| r.shape.z_coords())
            .filter(|c| c.gap_factor > 0.0)
            .filter(|c| fixed_z.iter().any(|z| (z - c.base_m).abs() <= tol))
            .map(|c| c.at(g))
            .fold(f64::MAX, f64::min);
        if !moving_bottom.is_finite() || moving_bottom == f64::MAX {
            // No moving region: zoom on the middle of the device.
            let q = 0.125 * span;
            let (rm, zm) = (0.5 * r1, zc);
            return PictureSpec {
                overview_mm,
                zoom_mm: [rm - q, rm + q, zm - q, zm + q],
                colours: Self::colours(geom, mesh),
                title: format!("{}: mesh", geom.source),
            };
        }
        let face = moving_bottom - g;
        let mut corners: Vec<f64> = geom
            .regions
            .iter()
            .filter(|r| !r.moving)
            .flat_map(|r| r.shape.polygon_at(g))
            .filter(|p| (p[1] - face).abs() < 1e-9)
            .map(|p| p[0])
            .collect();
        corners.sort_by(f64::total_cmp);
        corners.dedup();
        let rc = corners
            .get(1)
            .or(corners.first())
            .copied()
            .unwrap_or(0.5 * r1 * 1e-3);
        let half = (4.0 * g).max(0.15e-3) * 1e3;
        let zmid = (face + 0.5 * g) * 1e3;
        let zoom_mm = [rc * 1e3 - half, rc * 1e3 + half, zmid - half, zmid + half];
        let colours = Self::colours(geom, mesh);
        PictureSpec {
            overview_mm,
            zoom_mm,
            colours,
            title: format!("{}: mesh at gap {:.1} um", geom.source, g * 1e6),
        }
    }

    /// A colour per mesh region from its material.
    fn colours(geom: &crate::geometry::Geometry, mesh: &Mesh) -> Vec<[u8; 3]> {
        mesh
            .region_names
            .iter()
            .enumerate()
            .map(|(k, n)| {
                let mat = geom.region(n).map(|r| r.material.as_str()).unwrap_or("air");
                let is_nonlinear = geom
                    .materials
                    .get(mat)
                    .map(|m| !m.magnetic.is_linear())
                    .unwrap_or(false);
                let lin_mag = geom
                    .materials
                    .get(mat)
                    .map(|m| matches!(m.magnetic, crate::materials::MagneticLaw::Linear { mu_r } if mu_r > 1.5))
                    .unwrap_or(false);
                if is_nonlinear || lin_mag {
                    [150, 155, 165]
                } else {
                    material_colour(mat, k)
                }
            })
            .collect()
    }
}
