//! The device at the build gap (step 1's input): the region polygons, which of them move
//! rigidly, the gaps between them (strips) and where a horizontal line from a gap mouth runs.

use crate::geometry::{Geometry, Shape};

/// A gap: between the top edge of one region (z = base + f_lo g) and the bottom edge of
/// another (z = base + f_hi g), over r in [r0, r1].
#[derive(Debug, Clone, Copy)]
pub(super) struct Strip {
    pub(super) r0: f64,
    pub(super) r1: f64,
    pub(super) base: f64,
    pub(super) f_lo: f64,
    pub(super) f_hi: f64,
}

impl Strip {
    /// z and dz/dg of line k (0 = lower face, n = upper face) at gap g.
    pub(super) fn line(&self, k: usize, n: usize, g: f64) -> (f64, f64) {
        let v = self.f_lo + (self.f_hi - self.f_lo) * k as f64 / n as f64;
        (self.base + v * g, v)
    }
}

/// The common gap factor of a region whose z-coordinates all move alike (None if it
/// stretches with g).
pub(super) fn rigid_factor(shape: &Shape) -> Option<f64> {
    let z = shape.z_coords();
    let f = z[0].gap_factor;
    z.iter()
        .all(|c| (c.gap_factor - f).abs() < 1e-12)
        .then_some(f)
}

/// Gaps between horizontal top edges and bottom edges that differ only by a multiple of g.
pub(super) fn find_strips(geom: &Geometry, tol: f64) -> Vec<Strip> {
    let mut tops = Vec::new();
    let mut bottoms = Vec::new();
    for reg in &geom.regions {
        let p = reg.shape.vertices();
        for i in 0..p.len() {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            let horizontal = (a[1].base_m - b[1].base_m).abs() <= tol
                && (a[1].gap_factor - b[1].gap_factor).abs() < 1e-12;
            if !horizontal {
                continue;
            }
            let (ra, rb) = (a[0].base_m, b[0].base_m);
            // Counter-clockwise: a top edge runs towards -r, a bottom edge towards +r.
            if ra > rb + tol {
                tops.push((rb, ra, a[1]));
            } else if rb > ra + tol {
                bottoms.push((ra, rb, a[1]));
            }
        }
    }
    let mut out = Vec::new();
    for &(t0, t1, zt) in &tops {
        for &(b0, b1, zb) in &bottoms {
            if (zt.base_m - zb.base_m).abs() > tol || zb.gap_factor <= zt.gap_factor + 1e-12 {
                continue;
            }
            let (r0, r1) = (t0.max(b0), t1.min(b1));
            if r1 - r0 > tol {
                out.push(Strip {
                    r0,
                    r1,
                    base: zt.base_m,
                    f_lo: zt.gap_factor,
                    f_hi: zb.gap_factor,
                });
            }
        }
    }
    out
}

/// Where the horizontal line at height `z` meets the region edges: (r, r) where it crosses an
/// edge, (r_lo, r_hi) over an edge it runs along.
pub(super) fn edge_hits(polys: &[Vec<[f64; 2]>], z: f64, tol: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for p in polys {
        for i in 0..p.len() {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            let (za, zb) = (a[1] - z, b[1] - z);
            if za.abs() <= tol && zb.abs() <= tol {
                out.push((a[0].min(b[0]), a[0].max(b[0])));
            } else if !((za > tol && zb > tol) || (za < -tol && zb < -tol)) {
                let t = if (zb - za).abs() > 0.0 {
                    (-za / (zb - za)).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let r = a[0] + t * (b[0] - a[0]);
                out.push((r, r));
            }
        }
    }
    out
}

/// Region polygons at the build gap, which of them move rigidly, the outer extent and the
/// geometric tolerance (m).
#[derive(Clone, Copy)]
pub(super) struct Obstacles<'a> {
    pub(super) polys: &'a [Vec<[f64; 2]>],
    pub(super) rigid: &'a [bool],
    pub(super) ext: f64,
    pub(super) tol: f64,
}

/// Where a horizontal line at height `z` runs from `r_start` in direction `dir` (+1 or -1):
/// the r of every region edge it crosses or runs along and of its end. It runs through the air,
/// along region edges and through regions that stretch with the gap, and stops at the first
/// rigid region, at the axis or the outer boundary, or at `r_stop`. Empty if it cannot start.
pub(super) fn band_run(obs: &Obstacles, z: f64, r_start: f64, dir: f64, r_stop: f64) -> Vec<f64> {
    let Obstacles {
        polys,
        rigid,
        ext,
        tol,
    } = *obs;
    let end = if dir > 0.0 {
        r_stop.min(ext) - r_start
    } else {
        r_start - r_stop.max(0.0)
    };
    // Split the run at every edge it crosses and at the ends of every edge it runs along.
    let mut cross: Vec<f64> = edge_hits(polys, z, tol)
        .into_iter()
        .flat_map(|(lo, hi)| [(lo - r_start) * dir, (hi - r_start) * dir])
        .collect();
    cross.push(end);
    cross.sort_by(f64::total_cmp);
    cross.dedup_by(|x, y| (*x - *y).abs() <= tol);
    let mut out = Vec::new();
    let mut from = 0.0;
    for d in cross {
        if d > end + tol || d <= tol {
            continue;
        }
        // A line meeting a region edge at a small angle (a face ending in a tangent fillet)
        // would make a sliver no refinement can fix: the run stops before it.
        let (a, b) = (r_start + dir * from, r_start + dir * d);
        if opens_a_sliver(polys, [a, z], dir, tol) || opens_a_sliver(polys, [b, z], -dir, tol) {
            break;
        }
        // Inside a rigid region when both sides of the interval are (running along its
        // boundary is allowed).
        let mid = r_start + dir * 0.5 * (from + d);
        let delta = 1e3 * tol;
        if polys.iter().zip(rigid).any(|(p, &rg)| {
            rg && crate::geometry::point_in_polygon(p, mid, z + delta)
                && crate::geometry::point_in_polygon(p, mid, z - delta)
        }) {
            break;
        }
        out.push(r_start + dir * d);
        from = d;
    }
    out
}

/// True when a horizontal line leaving `p` in direction `dir` (+1 or -1) would make an angle
/// below 45 deg with a region edge that ends at `p`.
pub(super) fn opens_a_sliver(polys: &[Vec<[f64; 2]>], p: [f64; 2], dir: f64, tol: f64) -> bool {
    let min_cos = std::f64::consts::FRAC_1_SQRT_2;
    polys.iter().any(|poly| {
        (0..poly.len()).any(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            [(a, b), (b, a)].iter().any(|&(from, to)| {
                if (from[0] - p[0]).abs() > tol || (from[1] - p[1]).abs() > tol {
                    return false;
                }
                let (dr, dz) = (to[0] - from[0], to[1] - from[1]);
                let l = dr.hypot(dz);
                let cos = dir * dr / l;
                // Running along the edge itself is fine (collinear: cos = 1, dz = 0).
                dz.abs() > tol && cos > min_cos
            })
        })
    })
}

/// True when the horizontal segment r in [r0, r1] at height z lies inside a region and
/// crosses no region edge between its ends.
pub(super) fn collar_fits(polys: &[Vec<[f64; 2]>], z: f64, r0: f64, r1: f64, tol: f64) -> bool {
    // Crossing at an end is fine (the collar ends on the body's side).
    if edge_hits(polys, z, tol)
        .into_iter()
        .any(|(lo, hi)| hi > r0 + tol && lo < r1 - tol)
    {
        return false;
    }
    let mid = 0.5 * (r0 + r1);
    polys
        .iter()
        .any(|p| crate::geometry::point_in_polygon(p, mid, z))
}

/// The region polygons at the build gap and what the steps need to know of them.
pub(super) struct Device {
    /// Region polygons at the build gap (m), in the geometry's region order.
    pub(super) polys: Vec<Vec<[f64; 2]>>,
    /// Which regions move rigidly with the gap (gap lines stop at them).
    pub(super) rigid: Vec<bool>,
    /// The regions' bounding box [r_min, r_max, z_min, z_max] at the build gap (m).
    pub(super) bbox: [f64; 4],
    /// Outer extent (m): the domain is [0, ext] x [-ext, ext].
    pub(super) ext: f64,
    /// Geometric tolerance (m).
    pub(super) tol: f64,
}

impl Device {
    pub(super) fn at(geom: &Geometry, g0: f64) -> Self {
        let ext = geom.outer.extent_m;
        let polys: Vec<Vec<[f64; 2]>> = geom
            .regions
            .iter()
            .map(|r| r.shape.polygon_at(g0))
            .collect();
        let rigid = geom
            .regions
            .iter()
            .map(|r| rigid_factor(&r.shape).is_some())
            .collect();
        let bbox = polys
            .iter()
            .flatten()
            .fold([f64::MAX, f64::MIN, f64::MAX, f64::MIN], |b, v| {
                [
                    b[0].min(v[0]),
                    b[1].max(v[0]),
                    b[2].min(v[1]),
                    b[3].max(v[1]),
                ]
            });
        Device {
            polys,
            rigid,
            bbox,
            ext,
            tol: 1e-9 * ext,
        }
    }

    pub(super) fn obstacles(&self) -> Obstacles<'_> {
        Obstacles {
            polys: &self.polys,
            rigid: &self.rigid,
            ext: self.ext,
            tol: self.tol,
        }
    }
}
