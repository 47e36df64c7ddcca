//! The size function h(p) (step 2): graded from every region edge and gap line, capped by
//! `size` inside the device and `far_size` outside; segments subdivided by equidistributing
//! int ds/h.

use super::device::Device;
use crate::geometry::{segment_distance, MeshControls};

/// A segment of the size field.
#[derive(Debug, Clone, Copy)]
pub(super) struct SizeSeg {
    pub(super) a: [f64; 2],
    pub(super) b: [f64; 2],
    pub(super) h: f64,
}

/// The 2-D size function (m).
pub(super) struct SizeField {
    pub(super) segs: Vec<SizeSeg>,
    pub(super) slope: f64,
    pub(super) size: f64,
    pub(super) far: f64,
    pub(super) bbox: [f64; 4],
}

impl SizeField {
    pub(super) fn h(&self, p: [f64; 2]) -> f64 {
        let dr = (self.bbox[0] - p[0]).max(p[0] - self.bbox[1]).max(0.0);
        let dz = (self.bbox[2] - p[1]).max(p[1] - self.bbox[3]).max(0.0);
        let mut h = (self.size + self.slope * (dr * dr + dz * dz).sqrt()).min(self.far);
        for s in &self.segs {
            // Cheap reject: the cone cannot beat h from farther than (h - h_s) / slope.
            let reach = (h - s.h) / self.slope;
            if reach <= 0.0 {
                continue;
            }
            let lo_r = s.a[0].min(s.b[0]) - reach;
            let hi_r = s.a[0].max(s.b[0]) + reach;
            let lo_z = s.a[1].min(s.b[1]) - reach;
            let hi_z = s.a[1].max(s.b[1]) + reach;
            if p[0] < lo_r || p[0] > hi_r || p[1] < lo_z || p[1] > hi_z {
                continue;
            }
            h = h.min(s.h + self.slope * segment_distance(p, s.a, s.b));
        }
        h
    }

    /// Parameters t in (0, 1) of the interior points that subdivide segment a-b so that
    /// int ds/h is equal between consecutive points; None past `cap` points.
    pub(super) fn subdivide(&self, a: [f64; 2], b: [f64; 2], cap: f64) -> Option<Vec<f64>> {
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let at = |t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        let (mut ts, mut phi) = (vec![0.0], vec![0.0]);
        let (mut t, mut inv) = (0.0, 1.0 / self.h(a));
        while t < 1.0 {
            let step = (0.25 * self.h(at(t)) / len).min(1.0 - t);
            let tn = if 1.0 - (t + step) < 1e-3 * step {
                1.0
            } else {
                t + step
            };
            let invn = 1.0 / self.h(at(tn));
            let p = phi[phi.len() - 1] + 0.5 * (inv + invn) * (tn - t) * len;
            if p > cap || !p.is_finite() {
                return None;
            }
            ts.push(tn);
            phi.push(p);
            (t, inv) = (tn, invn);
        }
        Some(crate::mesh::structured::equidistribute(&ts, &phi))
    }

    /// A rough upper estimate of the vertex count (a graded band of density ~1.15/h^2 around
    /// every segment, plus the capped interior), to refuse absurd requests before meshing.
    pub(super) fn estimated_vertices(&self, domain_area: f64) -> f64 {
        let band: f64 = self
            .segs
            .iter()
            .map(|s| {
                let l = ((s.b[0] - s.a[0]).powi(2) + (s.b[1] - s.a[1]).powi(2)).sqrt();
                // A point source (l = 0): a graded disc out to where its cone meets `size`.
                let disc = 1.15 * std::f64::consts::TAU / (self.slope * self.slope)
                    * (self.size / s.h).max(1.0).ln();
                2.3 * l / (self.slope * s.h) + 1.0 + if l == 0.0 { disc } else { 0.0 }
            })
            .sum();
        let dev = (self.bbox[1] - self.bbox[0]) * (self.bbox[3] - self.bbox[2]);
        band + 1.15 * dev / (self.size * self.size) + 1.15 * domain_area / (self.far * self.far)
    }
}

impl SizeField {
    /// `fine_size` on every region edge of `dev`, plus the sources `more`; the grading,
    /// `size` and `far_size` of `c`.
    pub(super) fn from_edges(
        c: &MeshControls,
        dev: &Device,
        more: impl Iterator<Item = SizeSeg>,
    ) -> Self {
        let mut segs: Vec<SizeSeg> = Vec::new();
        for p in &dev.polys {
            for i in 0..p.len() {
                segs.push(SizeSeg {
                    a: p[i],
                    b: p[(i + 1) % p.len()],
                    h: c.fine_size_m,
                });
            }
        }
        segs.extend(more);
        SizeField {
            segs,
            slope: c.growth - 1.0,
            size: c.size_m,
            far: c.far_size_m,
            bbox: dev.bbox,
        }
    }
}
