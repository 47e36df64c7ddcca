//! The windows of a field picture (the device, the zoom on the gap) and the raster of each
//! panel: the value and the region at every pixel centre, from the element's interpolation.

use super::colour::Scale;
use super::Values;
use crate::fem::problem::FieldData;

/// The full view: the bounding box of the non-air cells with a 15 % margin, m.
pub fn device_window(data: &FieldData) -> [f64; 4] {
    let ([r0, r1], [z0, z1]) = crate::report::field::device_window(data);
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
            let Some((x0, x1, y0, y1)) = pixel_range(&v, window, w, h) else {
                continue;
            };
            let det = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1])
                - (v[2][0] - v[0][0]) * (v[1][1] - v[0][1]);
            if det == 0.0 {
                continue;
            }
            let nodes = cell_nodes(mesh, c);
            for y in y0..=y1 {
                let z = z1 - (y as f64 + 0.5) * dz;
                for x in x0..=x1 {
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

/// The pixels (x0, x1, y0, y1, inclusive) whose centres the bounding box of the triangle `v`
/// covers in a `w` x `h` raster over `window`; None when it misses the window.
fn pixel_range(
    v: &[[f64; 2]; 3],
    window: [f64; 4],
    w: usize,
    h: usize,
) -> Option<(usize, usize, usize, usize)> {
    let [r0, r1, z0, z1] = window;
    let (dr, dz) = ((r1 - r0) / w as f64, (z1 - z0) / h as f64);
    let (lo_r, hi_r) = (
        v.iter().map(|p| p[0]).fold(f64::MAX, f64::min),
        v.iter().map(|p| p[0]).fold(f64::MIN, f64::max),
    );
    let (lo_z, hi_z) = (
        v.iter().map(|p| p[1]).fold(f64::MAX, f64::min),
        v.iter().map(|p| p[1]).fold(f64::MIN, f64::max),
    );
    if hi_r < r0 || lo_r > r1 || hi_z < z0 || lo_z > z1 {
        return None;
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
        return None;
    }
    Some((x0, x1 as usize, y0, y1 as usize))
}

fn cell_nodes(mesh: &crate::mesh::Mesh, c: usize) -> [usize; 6] {
    let t = mesh.triangles[c];
    let mut nodes = [t[0], t[1], t[2], 0, 0, 0];
    if let Some(m) = mesh.midpoints.as_ref().and_then(|x| x.get(c)) {
        nodes[3..].copy_from_slice(m);
    }
    nodes
}
