//! The planar straight-line graph at the build gap (step 1): region edges, the outer boundary
//! and every gap's lines, collars and column box; constraints split at the vertices on them.

use super::device::{band_run, collar_fits, Device, Strip};
use crate::geometry::segment_distance;

/// Vertices merged within `tol`.
pub(super) struct VertexTable {
    pub(super) points: Vec<[f64; 2]>,
    pub(super) tol: f64,
}

impl VertexTable {
    pub(super) fn id(&mut self, p: [f64; 2]) -> usize {
        if let Some(k) = self
            .points
            .iter()
            .position(|q| (q[0] - p[0]).abs() <= self.tol && (q[1] - p[1]).abs() <= self.tol)
        {
            return k;
        }
        self.points.push(p);
        self.points.len() - 1
    }
}

/// A piece of a gap line (or collar) at the build gap, with its layer height h (m).
#[derive(Debug, Clone, Copy)]
pub(super) struct GapLine {
    pub(super) a: [f64; 2],
    pub(super) b: [f64; 2],
    pub(super) h: f64,
}

/// One gap's block of columns: its z-range (faces, or collars where they fit) and the r of
/// every line end (m), sorted.
pub(super) struct ColumnBox {
    pub(super) z_lo: f64,
    pub(super) z_hi: f64,
    pub(super) ends: Vec<f64>,
}

/// The planar straight-line graph at the build gap (step 1).
pub(super) struct Pslg {
    pub(super) vertices: VertexTable,
    /// Constraints as vertex ids, not yet split at the vertices lying on them.
    pub(super) edges: Vec<(usize, usize)>,
    pub(super) gap_lines: Vec<GapLine>,
    pub(super) column_boxes: Vec<ColumnBox>,
}

impl Pslg {
    /// Every region edge, the outer boundary and the lines of every gap, in that order (the
    /// vertex ids, hence spade's insertion order, follow it).
    pub(super) fn build(
        dev: &Device,
        strips: &[Strip],
        n_layers: usize,
        g0: f64,
        size: f64,
    ) -> Self {
        let mut g = Pslg {
            vertices: VertexTable {
                points: Vec::new(),
                tol: dev.tol,
            },
            edges: Vec::new(),
            gap_lines: Vec::new(),
            column_boxes: Vec::new(),
        };
        for p in &dev.polys {
            for i in 0..p.len() {
                g.edge(p[i], p[(i + 1) % p.len()]);
            }
        }
        let ext = dev.ext;
        let corners = [[0.0, -ext], [ext, -ext], [ext, ext], [0.0, ext]];
        for i in 0..4 {
            g.edge(corners[i], corners[(i + 1) % 4]);
        }
        for s in strips {
            g.add_gap(dev, s, n_layers, g0, size);
        }
        g
    }

    pub(super) fn edge(&mut self, a: [f64; 2], b: [f64; 2]) {
        let (a, b) = (self.vertices.id(a), self.vertices.id(b));
        self.edges.push((a, b));
    }

    pub(super) fn gap_line(&mut self, a: [f64; 2], b: [f64; 2], h: f64) {
        self.edge(a, b);
        self.gap_lines.push(GapLine { a, b, h });
    }

    /// The N + 1 lines of gap `s`, continued out of each mouth through the air and the
    /// stretching regions (up to `size` outside the device), so that every triangle in the
    /// layer of z that stretches is aligned with it; then its collars and its column box.
    pub(super) fn add_gap(&mut self, dev: &Device, s: &Strip, n_layers: usize, g0: f64, size: f64) {
        let tol = dev.tol;
        let h = (s.f_hi - s.f_lo) * g0 / n_layers as f64;
        let obs = dev.obstacles();
        let mut ends = vec![s.r0, s.r1];
        for k in 0..=n_layers {
            let (z, _) = s.line(k, n_layers, g0);
            let left = band_run(&obs, z, s.r0, -1.0, dev.bbox[0] - size);
            let right = band_run(&obs, z, s.r1, 1.0, dev.bbox[1] + size);
            let mut rs: Vec<f64> = left.iter().rev().copied().collect();
            rs.push(s.r0);
            rs.push(s.r1);
            rs.extend(right.iter().copied());
            for w in rs.windows(2) {
                if w[1] - w[0] > tol {
                    self.gap_line([w[0], z], [w[1], z], h);
                }
            }
            ends.extend(rs);
        }
        crate::mesh::structured::dedup_sorted(&mut ends, tol);
        let (mut z_lo, _) = s.line(0, n_layers, g0);
        let (mut z_hi, _) = s.line(n_layers, n_layers, g0);
        // A collar: one more layer of columns on the far side of each face, inside the body,
        // so that no triangle of the body encroaches on a face (the refinement would split
        // it and break the columns).
        for (z, sign) in [(z_lo - h, -1.0), (z_hi + h, 1.0)] {
            if collar_fits(&dev.polys, z, s.r0, s.r1, tol) {
                self.gap_line([s.r0, z], [s.r1, z], h);
                if sign < 0.0 {
                    z_lo = z;
                } else {
                    z_hi = z;
                }
            }
        }
        self.column_boxes.push(ColumnBox { z_lo, z_hi, ends });
    }
}

/// The constraints split at every vertex lying on them, as sorted unique (low id, high id).
pub(super) fn split_at_vertices(vt: &VertexTable, raw: &[(usize, usize)]) -> Vec<(usize, usize)> {
    let tol = vt.tol;
    let mut segs: Vec<(usize, usize)> = Vec::new();
    for &(a, b) in raw {
        let (pa, pb) = (vt.points[a], vt.points[b]);
        let len = ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2)).sqrt();
        let mut on: Vec<(f64, usize)> = vt
            .points
            .iter()
            .enumerate()
            .filter(|&(k, _)| k != a && k != b)
            .filter_map(|(k, q)| {
                let t = ((q[0] - pa[0]) * (pb[0] - pa[0]) + (q[1] - pa[1]) * (pb[1] - pa[1]))
                    / (len * len);
                (t > 0.0 && t < 1.0 && segment_distance(*q, pa, pb) <= tol).then_some((t, k))
            })
            .collect();
        on.sort_by(|x, y| x.0.total_cmp(&y.0));
        let chain: Vec<usize> = std::iter::once(a)
            .chain(on.into_iter().map(|x| x.1))
            .chain(std::iter::once(b))
            .collect();
        for w in chain.windows(2) {
            segs.push((w[0].min(w[1]), w[0].max(w[1])));
        }
    }
    segs.sort_unstable();
    segs.dedup();
    segs
}
