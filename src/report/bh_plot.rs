//! The B-H curves of the nonlinear materials a design uses, with each region's operating
//! point marked: the peak |B| over the region's quadrature points (the saturation table's
//! value) at the rest gap and at the contact gap, placed on its material's curve at
//! H = H(B). Drawn from the evaluation and the geometry's material tables; the curve is the
//! solver's own interpolation of the table ([`crate::materials::BhCurve::h_of_b`]).

use super::plot::{LinePlot, Series};
use crate::design::evaluate::Evaluation;
use crate::geometry::Geometry;
use crate::materials::MagneticLaw;

/// Samples of the curve from its first positive table point to `b_top` (T): (H A/m, B T).
fn curve_samples(c: &crate::materials::BhCurve, b_top: f64) -> (Vec<f64>, Vec<f64>) {
    let b_first = c.b.iter().copied().find(|&b| b > 0.0).unwrap_or(1e-3);
    let n = 240;
    // geometric spacing in B shows the low-field part of a log-H axis
    let ratio = (b_top / b_first).max(1.0 + 1e-9);
    let bs: Vec<f64> = (0..=n)
        .map(|k| b_first * ratio.powf(k as f64 / n as f64))
        .collect();
    let hs = bs.iter().map(|&b| c.h_of_b(b)).collect();
    (hs, bs)
}

/// The plot (None when no region of the design has a nonlinear material).
pub fn bh_plot(eval: &Evaluation, geom: &Geometry) -> Option<LinePlot> {
    let ops: Vec<(&str, &crate::fem::SolveReport)> = [
        ("rest gap", eval.operating_point.as_ref()),
        ("contact gap", eval.operating_point_contact.as_ref()),
    ]
    .into_iter()
    .filter_map(|(w, op)| op.map(|o| (w, o)))
    .collect();
    let mut materials: Vec<&str> = Vec::new();
    for r in &geom.regions {
        let nonlinear = geom
            .materials
            .get(&r.material)
            .is_ok_and(|m| matches!(m.magnetic, MagneticLaw::Nonlinear(_)));
        if nonlinear && !materials.contains(&r.material.as_str()) {
            materials.push(&r.material);
        }
    }
    if materials.is_empty() {
        return None;
    }
    let mut plot = LinePlot::new(
        "B-H curves of the materials used, each region's peak |B| marked (rest and contact gap)",
        "H (A/m)",
        "B (T)",
    )
    .log_axes(true, false);
    for mat in materials {
        let Ok(m) = geom.materials.get(mat) else {
            continue;
        };
        let MagneticLaw::Nonlinear(c) = &m.magnetic else {
            continue;
        };
        let peak = ops
            .iter()
            .flat_map(|(_, o)| o.region_b_max.iter())
            .map(|p| p.b_max_t)
            .fold(0.0f64, f64::max);
        let b_top = c.b.last().copied().unwrap_or(2.0).max(1.05 * peak);
        let (h, b) = curve_samples(c, b_top);
        plot = plot.with_series(Series::new(format!("{mat} (B-H)"), h, b));
        for r in geom.regions.iter().filter(|r| r.material == mat) {
            for (what, op) in &ops {
                let Some(p) = op.region_b_max.iter().find(|p| p.region == r.name) else {
                    continue;
                };
                plot = plot.with_series(Series::points(
                    format!(
                        "{} at the {what} ({} T)",
                        r.name,
                        crate::format::readable(p.b_max_t)
                    ),
                    vec![c.h_of_b(p.b_max_t)],
                    vec![p.b_max_t],
                ));
            }
        }
    }
    Some(plot)
}
