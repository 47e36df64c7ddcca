//! Fillets: a corner of a rectangle or polygon replaced by a circular arc tangent to both of
//! its edges, written as straight segments (the meshers take straight edges). The arc is
//! computed once on the base coordinates and moves with the gap like its corner, which is why
//! the corner and both its neighbours must share their gap factor.

use super::{Coord, Shape};
use crate::limits::{Refusal, Source};
use std::f64::consts::FRAC_PI_2;

/// A fillet request: polygon vertex (or rectangle corner, counter-clockwise from (r0, z0)),
/// radius in m, segments per quarter turn.
#[derive(Debug, Clone, Copy)]
pub(super) struct Fillet {
    pub corner: usize,
    pub radius_m: f64,
    pub segments_per_quarter: usize,
}

/// The base coordinates (m) of vertex `k`.
fn base(v: &[[Coord; 2]], k: usize) -> [f64; 2] {
    [v[k][0].base_m, v[k][1].base_m]
}

/// The fillet of every corner (`None`: kept sharp) and the length it takes of both its
/// edges, m.
struct Corners {
    by_corner: Vec<Option<Fillet>>,
    tangent: Vec<f64>,
}

/// Checks every request (an existing corner, filleted once, whose edges move together and are
/// not collinear) and computes its tangent length r / tan(phi / 2).
fn corners(
    ctx: &Source,
    field: &str,
    v: &[[Coord; 2]],
    fillets: &[Fillet],
) -> Result<Corners, Refusal> {
    let n = v.len();
    let mut tangent = vec![0.0; n]; // tangent length used at each vertex
    let mut by_corner: Vec<Option<Fillet>> = vec![None; n];
    for (i, f) in fillets.iter().enumerate() {
        let fld = format!("{field}.fillets[{i}]");
        if f.corner >= n {
            return Err(ctx.err(
                &fld,
                format!(
                    "corner {} does not exist: the shape has corners 0..{}",
                    f.corner,
                    n - 1
                ),
            ));
        }
        if by_corner[f.corner].is_some() {
            return Err(ctx.err(&fld, format!("corner {} is filleted twice", f.corner)));
        }
        let k = f.corner;
        let (prev, next) = ((k + n - 1) % n, (k + 1) % n);
        let fz = v[k][1].gap_factor;
        if v[prev][1].gap_factor != fz || v[next][1].gap_factor != fz {
            return Err(ctx.err(
                &fld,
                format!(
                    "corner {k} and its neighbours {prev} and {next} move differently with the \
                     gap; a fillet needs a corner whose two edges move together"
                ),
            ));
        }
        let (p, a, b) = (base(v, k), base(v, prev), base(v, next));
        let (u, w) = (unit(p, a), unit(p, b));
        let phi = (u[0] * w[0] + u[1] * w[1]).clamp(-1.0, 1.0).acos();
        if phi < 1e-6 || std::f64::consts::PI - phi < 1e-6 {
            return Err(ctx.err(
                &fld,
                format!("corner {k} is not a corner (its edges are collinear)"),
            ));
        }
        tangent[k] = f.radius_m / (0.5 * phi).tan();
        by_corner[k] = Some(*f);
    }
    Ok(Corners { by_corner, tangent })
}

/// Refuses fillets whose tangent lengths together use up an edge.
fn check_edges_fit(
    ctx: &Source,
    field: &str,
    v: &[[Coord; 2]],
    c: &Corners,
) -> Result<(), Refusal> {
    let n = v.len();
    let (tangent, by_corner) = (&c.tangent, &c.by_corner);
    for k in 0..n {
        let next = (k + 1) % n;
        let len = dist(base(v, k), base(v, next));
        if tangent[k] + tangent[next] >= len * (1.0 - 1e-9) {
            let which: Vec<String> = [k, next]
                .iter()
                .filter(|&&c| by_corner[c].is_some())
                .map(|c| format!("corner {c}"))
                .collect();
            if which.is_empty() {
                continue;
            }
            return Err(ctx.err(
                format!("{field}.fillets"),
                format!(
                    "the fillet radius at {} needs {:.6} mm of the edge {k}-{next}, which is \
                     only {:.6} mm long",
                    which.join(" and "),
                    (tangent[k] + tangent[next]) * 1e3,
                    len * 1e3
                ),
            ));
        }
    }
    Ok(())
}

/// The arc replacing corner `k` (tangent length `t`, m), from its tangent point on the edge
/// to the previous vertex to that on the edge to the next, moving with the corner's gap factor.
fn arc(v: &[[Coord; 2]], k: usize, f: &Fillet, t: f64) -> Vec<[Coord; 2]> {
    let n = v.len();
    let (prev, next) = ((k + n - 1) % n, (k + 1) % n);
    let p = base(v, k);
    let (u, w) = (unit(p, base(v, prev)), unit(p, base(v, next)));
    let phi = (u[0] * w[0] + u[1] * w[1]).clamp(-1.0, 1.0).acos();
    let bis = {
        let s = [u[0] + w[0], u[1] + w[1]];
        let l = s[0].hypot(s[1]);
        [s[0] / l, s[1] / l]
    };
    let d = f.radius_m / (0.5 * phi).sin();
    let c = [p[0] + bis[0] * d, p[1] + bis[1] * d];
    let t1 = [p[0] + u[0] * t, p[1] + u[1] * t];
    let t2 = [p[0] + w[0] * t, p[1] + w[1] * t];
    let a1 = (t1[1] - c[1]).atan2(t1[0] - c[0]);
    let a2 = (t2[1] - c[1]).atan2(t2[0] - c[0]);
    let mut sweep = a2 - a1;
    while sweep > std::f64::consts::PI {
        sweep -= 2.0 * std::f64::consts::PI;
    }
    while sweep <= -std::f64::consts::PI {
        sweep += 2.0 * std::f64::consts::PI;
    }
    let m = ((f.segments_per_quarter as f64 * sweep.abs() / FRAC_PI_2).ceil() as usize).max(2);
    let fz = v[k][1].gap_factor;
    let coord = |q: [f64; 2]| {
        [
            Coord {
                base_m: q[0],
                gap_factor: 0.0,
            },
            Coord {
                base_m: q[1],
                gap_factor: fz,
            },
        ]
    };
    let mut out = Vec::with_capacity(m + 1);
    out.push(coord(t1));
    for j in 1..m {
        let a = a1 + sweep * j as f64 / m as f64;
        out.push(coord([
            c[0] + f.radius_m * a.cos(),
            c[1] + f.radius_m * a.sin(),
        ]));
    }
    out.push(coord(t2));
    out
}

/// `shape` with the requested corners rounded, as a polygon; errors name `field`.
pub(super) fn apply(
    ctx: &Source,
    field: &str,
    shape: Shape,
    fillets: &[Fillet],
) -> Result<Shape, Refusal> {
    if fillets.is_empty() {
        return Ok(shape);
    }
    let v = shape.vertices();
    let c = corners(ctx, field, &v, fillets)?;
    check_edges_fit(ctx, field, &v, &c)?;
    let mut out: Vec<[Coord; 2]> = Vec::with_capacity(v.len() + 16 * fillets.len());
    for k in 0..v.len() {
        match c.by_corner[k] {
            Some(f) => out.extend(arc(&v, k, &f, c.tangent[k])),
            None => out.push(v[k]),
        }
    }
    Ok(Shape::Polygon(out))
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

/// The unit vector from `a` towards `b`.
fn unit(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let l = dist(a, b);
    [(b[0] - a[0]) / l, (b[1] - a[1]) / l]
}
