//! Geometric checks of a geometry file: names, materials, shapes (degenerate, self-intersecting,
//! r < 0, outside the outer boundary), coils, and overlaps, including collisions of moving
//! regions with fixed ones anywhere in the declared gap range.
//!
//! Overlap test: two polygons overlap when two of their edges cross properly or when the centre
//! of a cell of the grid spanned by all their vertex coordinates lies strictly inside both.
//! For polygons with axis-aligned edges (all bundled geometries) this is exact. Over the gap
//! range, the overlap state can only change where a z-coordinate of one region meets one of the
//! other; we test at both ends of the range and between every such critical gap.

use super::{Gap, Outer, Region, Shape};
use crate::limits::{Refusal, Source};
use crate::materials::MaterialLibrary;

/// Signed area of a polygon (m^2, > 0 counter-clockwise).
pub fn signed_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}

/// Even-odd point-in-polygon test (points on edges: unspecified).
pub fn point_in_polygon(p: &[[f64; 2]], x: f64, y: f64) -> bool {
    let n = p.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (xi, yi, xj, yj) = (p[i][0], p[i][1], p[j][0], p[j][1]);
        if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Distance from point `p` to segment ab.
pub fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a[0] + t * dx - p[0]).hypot(a[1] + t * dy - p[1])
}

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Segments ab and cd cross at a point interior to both (not collinear, not at an end).
fn proper_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2], tol: f64) -> bool {
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    ((o1 > tol && o2 < -tol) || (o1 < -tol && o2 > tol))
        && ((o3 > tol && o4 < -tol) || (o3 < -tol && o4 > tol))
}

/// Segments ab and cd share any point (touching included).
fn touches(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2], tol: f64) -> bool {
    let on = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        orient(p, q, r).abs() <= tol
            && r[0] >= p[0].min(q[0]) - tol.sqrt()
            && r[0] <= p[0].max(q[0]) + tol.sqrt()
            && r[1] >= p[1].min(q[1]) - tol.sqrt()
            && r[1] <= p[1].max(q[1]) + tol.sqrt()
    };
    proper_cross(a, b, c, d, tol) || on(a, b, c) || on(a, b, d) || on(c, d, a) || on(c, d, b)
}

/// Whether two polygons' interiors intersect (see the module docs).
pub fn polygons_overlap(p: &[[f64; 2]], q: &[[f64; 2]]) -> bool {
    let scale = p
        .iter()
        .chain(q)
        .fold(0.0f64, |m, v| m.max(v[0].abs()).max(v[1].abs()));
    let tol = 1e-14 * scale * scale;
    boundaries_cross(p, q, tol)
        || edge_interior_inside(p, q, scale)
        || grid_cell_inside_both(p, q, scale)
}

/// Whether an edge of `p` properly crosses an edge of `q`.
fn boundaries_cross(p: &[[f64; 2]], q: &[[f64; 2]], tol: f64) -> bool {
    for i in 0..p.len() {
        for j in 0..q.len() {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            let (c, d) = (q[j], q[(j + 1) % q.len()]);
            if proper_cross(a, b, c, d, tol) {
                return true;
            }
        }
    }
    false
}

/// Whether (x, y) is inside `poly` and not within 1e-12 `scale` of one of its edges.
fn strictly_inside(poly: &[[f64; 2]], x: f64, y: f64, scale: f64) -> bool {
    let near_edge = || {
        (0..poly.len()).any(|k| {
            let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
            segment_distance([x, y], a, b) <= 1e-12 * scale
        })
    };
    point_in_polygon(poly, x, y) && !near_edge()
}

/// Whether a point just inside one polygon, next to the middle of one of its edges, is
/// strictly inside the other.
fn edge_interior_inside(p: &[[f64; 2]], q: &[[f64; 2]], scale: f64) -> bool {
    // Boundaries that do not cross: the interiors still meet if a point just inside one
    // polygon (next to the middle of any of its edges) is strictly inside the other. This
    // catches containment and shared edges with both interiors on the same side, and never
    // fires for polygons that only touch (e.g. two triangles sharing a slanted edge).
    for (a_poly, b_poly) in [(p, q), (q, p)] {
        let ccw = signed_area(a_poly) > 0.0;
        for k in 0..a_poly.len() {
            let (a, b) = (a_poly[k], a_poly[(k + 1) % a_poly.len()]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = dx.hypot(dy);
            if len == 0.0 {
                continue;
            }
            let s = if ccw { 1e-6 } else { -1e-6 };
            let (x, y) = (0.5 * (a[0] + b[0]) - s * dy, 0.5 * (a[1] + b[1]) + s * dx);
            if strictly_inside(b_poly, x, y, scale) {
                return true;
            }
        }
    }
    false
}

/// Whether the centre of a cell of the grid of both polygons' vertex coordinates is strictly
/// inside both.
fn grid_cell_inside_both(p: &[[f64; 2]], q: &[[f64; 2]], scale: f64) -> bool {
    // And the centres of the cells of the grid of all vertex coordinates (the rectilinear
    // cases), skipping centres that lie on an edge, where inside/outside is ambiguous.
    // Only cells inside both bounding boxes can be inside both polygons: the grid is cut to
    // their intersection (the cost stays with the vertices there, not n^2 cells of n each).
    let bbox = |poly: &[[f64; 2]]| {
        poly.iter()
            .fold([f64::MAX, f64::MIN, f64::MAX, f64::MIN], |b, v| {
                [
                    b[0].min(v[0]),
                    b[1].max(v[0]),
                    b[2].min(v[1]),
                    b[3].max(v[1]),
                ]
            })
    };
    let (bp, bq) = (bbox(p), bbox(q));
    let (r_lo, r_hi) = (bp[0].max(bq[0]), bp[1].min(bq[1]));
    let (z_lo, z_hi) = (bp[2].max(bq[2]), bp[3].min(bq[3]));
    if r_lo >= r_hi || z_lo >= z_hi {
        return false;
    }
    let clip = |x: f64, lo: f64, hi: f64| x.clamp(lo, hi);
    let mut rs: Vec<f64> = p.iter().chain(q).map(|v| clip(v[0], r_lo, r_hi)).collect();
    let mut zs: Vec<f64> = p.iter().chain(q).map(|v| clip(v[1], z_lo, z_hi)).collect();
    for v in [&mut rs, &mut zs] {
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * scale);
    }
    for r in rs.windows(2) {
        for z in zs.windows(2) {
            let (x, y) = (0.5 * (r[0] + r[1]), 0.5 * (z[0] + z[1]));
            if strictly_inside(p, x, y, scale) && strictly_inside(q, x, y, scale) {
                return true;
            }
        }
    }
    false
}

fn check_polygon(ctx: &Source, field: &str, p: &[[f64; 2]], g: f64) -> Result<(), Refusal> {
    let n = p.len();
    if n < 3 {
        return Err(ctx.err(
            field,
            format!("a polygon needs at least 3 vertices, got {n}"),
        ));
    }
    let scale = p
        .iter()
        .fold(0.0f64, |m, v| m.max(v[0].abs()).max(v[1].abs()))
        .max(1e-9);
    let tol = 1e-14 * scale * scale;
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        if (a[0] - b[0]).abs().max((a[1] - b[1]).abs()) <= 1e-12 * scale {
            return Err(ctx.err(
                field,
                format!(
                    "vertices {i} and {} coincide at ({:.6}, {:.6}) mm (gap {:.3} um): \
                     degenerate edge",
                    (i + 1) % n,
                    a[0] * 1e3,
                    a[1] * 1e3,
                    g * 1e6
                ),
            ));
        }
    }
    for i in 0..n {
        for j in i + 1..n {
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            let (a, b) = (p[i], p[(i + 1) % n]);
            let (c, d) = (p[j], p[(j + 1) % n]);
            let bad = if adjacent {
                // Adjacent edges may only share their common vertex: reject folding back.
                let shared = if j == i + 1 { b } else { a };
                let (u, w) = if j == i + 1 { (a, d) } else { (b, c) };
                orient(u, shared, w).abs() <= tol
                    && (u[0] - shared[0]) * (w[0] - shared[0])
                        + (u[1] - shared[1]) * (w[1] - shared[1])
                        > 0.0
            } else {
                touches(a, b, c, d, tol)
            };
            if bad {
                return Err(ctx.err(
                    field,
                    format!(
                        "polygon is self-intersecting: edge {i}-{} meets edge {j}-{} \
                         (gap {:.3} um); list the vertices of a simple polygon in order",
                        (i + 1) % n,
                        (j + 1) % n,
                        g * 1e6
                    ),
                ));
            }
        }
    }
    let area = signed_area(p);
    if area.abs() <= 1e-12 * scale * scale {
        return Err(ctx.err(field, "polygon has zero area"));
    }
    Ok(())
}

fn check_shape(ctx: &Source, field: &str, s: &Shape, gap: &Gap) -> Result<(), Refusal> {
    let rs: Vec<super::Coord> = match s {
        Shape::Rect { r0, r1, .. } => vec![*r0, *r1],
        Shape::Polygon(p) => p.iter().map(|v| v[0]).collect(),
    };
    if let Some(c) = rs.iter().find(|c| c.gap_factor != 0.0) {
        return Err(ctx.err(
            field,
            format!(
                "radial coordinate {:.6} mm + {} g depends on the gap; only z moves with the \
                 plate",
                c.base_m * 1e3,
                c.gap_factor
            ),
        ));
    }
    if let Some(c) = rs.iter().find(|c| c.base_m < 0.0) {
        return Err(ctx.err(
            field,
            format!(
                "r = {:.6} mm is negative: the r-z half-plane has r >= 0 (the axis is r = 0)",
                c.base_m * 1e3
            ),
        ));
    }
    for g in [gap.min_m, gap.max_m] {
        match s {
            Shape::Rect { r0, r1, z0, z1 } => {
                if r1.at(g) <= r0.at(g) {
                    return Err(ctx.err(
                        format!("{field}.rect"),
                        format!(
                            "r1 = {:.6} mm is not above r0 = {:.6} mm: degenerate rectangle",
                            r1.at(g) * 1e3,
                            r0.at(g) * 1e3
                        ),
                    ));
                }
                if z1.at(g) <= z0.at(g) {
                    return Err(ctx.err(
                        format!("{field}.rect"),
                        format!(
                            "z1 = {:.6} mm is not above z0 = {:.6} mm at gap {:.3} um: \
                             degenerate rectangle",
                            z1.at(g) * 1e3,
                            z0.at(g) * 1e3,
                            g * 1e6
                        ),
                    ));
                }
            }
            Shape::Polygon(_) => {
                check_polygon(ctx, &format!("{field}.polygon"), &s.polygon_at(g), g)?
            }
        }
    }
    Ok(())
}

/// Gaps in [min, max] at which to test overlaps of regions a and b.
fn critical_gaps(a: &Shape, b: &Shape, gap: &Gap) -> Vec<f64> {
    let za: Vec<_> = z_coords(a);
    let zb: Vec<_> = z_coords(b);
    let mut gs = vec![gap.min_m, gap.max_m];
    for ca in &za {
        for cb in &zb {
            let df = ca.gap_factor - cb.gap_factor;
            if df != 0.0 {
                let g = (cb.base_m - ca.base_m) / df;
                if g > gap.min_m && g < gap.max_m {
                    gs.push(g);
                }
            }
        }
    }
    gs.sort_by(f64::total_cmp);
    gs.dedup();
    let mut out = gs.clone();
    out.extend(gs.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    out
}

fn z_coords(s: &Shape) -> Vec<super::Coord> {
    match s {
        Shape::Rect { z0, z1, .. } => vec![*z0, *z1],
        Shape::Polygon(p) => p.iter().map(|v| v[1]).collect(),
    }
}

pub(super) fn validate(
    ctx: &Source,
    regions: &mut [Region],
    materials: &MaterialLibrary,
    gap: &Gap,
    outer: &Outer,
) -> Result<(), Refusal> {
    if regions.is_empty() {
        return Err(ctx.err("region", "no regions"));
    }
    for (i, r) in regions.iter().enumerate() {
        let field = format!("region[{i}] ({:?})", r.name);
        if r.name.trim().is_empty() {
            return Err(ctx.err(format!("region[{i}].name"), "empty region name"));
        }
        if r.name == "air" {
            return Err(ctx.err(
                format!("region[{i}].name"),
                "\"air\" is reserved for the surrounding air; choose another name",
            ));
        }
        if let Some(j) = regions[..i].iter().position(|q| q.name == r.name) {
            return Err(ctx.err(
                format!("region[{i}].name"),
                format!("{:?} is already the name of region[{j}]", r.name),
            ));
        }
        materials
            .get(&r.material)
            .map_err(|e| ctx.err(format!("{field}.material"), e.to_string()))?;
        check_shape(ctx, &field, &r.shape, gap)?;
        for g in [gap.min_m, gap.max_m] {
            for v in r.shape.polygon_at(g) {
                if v[0] >= outer.extent_m || v[1].abs() >= outer.extent_m {
                    return Err(ctx.err(
                        &field,
                        format!(
                            "vertex ({:.3}, {:.3}) mm at gap {:.3} um is not inside the outer \
                             boundary (r < {:.3} mm, |z| < {:.3} mm): enlarge outer.extent_mm",
                            v[0] * 1e3,
                            v[1] * 1e3,
                            g * 1e6,
                            outer.extent_m * 1e3,
                            outer.extent_m * 1e3
                        ),
                    ));
                }
            }
        }
    }
    // Normalise polygons to counter-clockwise order (the contract).
    for r in regions.iter_mut() {
        let clockwise = signed_area(&r.shape.polygon_at(gap.nominal_m)) < 0.0;
        if let Shape::Polygon(p) = &mut r.shape {
            if clockwise {
                p.reverse();
            }
        }
    }
    if !regions.iter().any(|r| r.coil.is_some()) {
        return Err(ctx.err(
            "region",
            "no coil: give the winding region a [region.coil] table with turns = N",
        ));
    }
    check_overlaps(ctx, regions, gap)
}

fn check_overlaps(ctx: &Source, regions: &[Region], gap: &Gap) -> Result<(), Refusal> {
    for i in 0..regions.len() {
        for j in 0..i {
            let (a, b) = (&regions[i], &regions[j]);
            let gaps = if a.moving || b.moving {
                critical_gaps(&a.shape, &b.shape, gap)
            } else {
                vec![gap.nominal_m]
            };
            for g in gaps {
                if polygons_overlap(&a.shape.polygon_at(g), &b.shape.polygon_at(g)) {
                    let what = if a.moving != b.moving {
                        format!(
                            "moving region {:?} collides with fixed region {:?} at gap {:.3} um, \
                             inside the declared range [{:.3}, {:.3}] um: change the shapes or \
                             narrow the gap range",
                            if a.moving { &a.name } else { &b.name },
                            if a.moving { &b.name } else { &a.name },
                            g * 1e6,
                            gap.min_m * 1e6,
                            gap.max_m * 1e6
                        )
                    } else {
                        format!(
                            "regions {:?} and {:?} overlap (at gap {:.3} um); regions may touch \
                             but not overlap",
                            a.name,
                            b.name,
                            g * 1e6
                        )
                    };
                    return Err(ctx.err(format!("region[{i}] ({:?})", a.name), what));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sq(x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<[f64; 2]> {
        vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    }

    #[test]
    fn touching_rectangles_do_not_overlap_but_crossing_ones_do() {
        assert!(!polygons_overlap(&sq(0., 1., 0., 1.), &sq(1., 2., 0., 1.)));
        assert!(polygons_overlap(
            &sq(0., 1., 0., 1.),
            &sq(0.5, 2., 0.5, 1.5)
        ));
        // Nested.
        assert!(polygons_overlap(&sq(0., 3., 0., 3.), &sq(1., 2., 1., 2.)));
        // A cross: no vertex inside the other, edges cross.
        assert!(polygons_overlap(&sq(0., 3., 1., 2.), &sq(1., 2., 0., 3.)));
    }

    #[test]
    fn triangles_sharing_a_slanted_edge_touch_but_do_not_overlap() {
        // The two halves of a rectangle split along either diagonal (in mm-like metres).
        let (a, b, c, d) = (3.5e-3, 8e-3, -4.5e-3, -0.5e-3);
        let t1 = vec![[a, c], [b, c], [a, d]];
        let t2 = vec![[b, c], [b, d], [a, d]];
        assert!(!polygons_overlap(&t1, &t2));
        assert!(!polygons_overlap(&t2, &t1));
        let u1 = vec![[a, c], [b, c], [b, d]];
        let u2 = vec![[a, c], [b, d], [a, d]];
        assert!(!polygons_overlap(&u1, &u2));
        // Clockwise input too.
        let mut r2 = u2.clone();
        r2.reverse();
        assert!(!polygons_overlap(&u1, &r2));
        // But a triangle overlaps the rectangle it was cut from, and itself.
        assert!(polygons_overlap(&t1, &sq(a, b, c, d)));
        assert!(polygons_overlap(&t1, &t1));
        // And the two triangles overlap once one is moved across the diagonal.
        let shifted: Vec<[f64; 2]> = t2.iter().map(|v| [v[0] - 1e-4, v[1]]).collect();
        assert!(polygons_overlap(&t1, &shifted));
    }

    #[test]
    fn polygon_area_sign_gives_orientation() {
        assert!((signed_area(&sq(0., 2., 0., 1.)) - 2.0).abs() < 1e-15);
        let mut p = sq(0., 2., 0., 1.);
        p.reverse();
        assert!(signed_area(&p) < 0.0);
    }
}
