//! The geometry sections of a [`DesignFile`] (`[gap]`, `[outer]`, `[mesh]`, `[materials]`,
//! `[[region]]`, lengths in mm) validated into the SI contract types. The schema itself (and
//! its refusal of unknown sections and keys) is `crate::schema`.

use super::context::Ctx;
use super::{Coil, Coord, Gap, GeometryError, MeshControls, MeshMethod, Outer, Region, Shape};
use crate::materials::{BhCurve, MagneticLaw, Material, MaterialLibrary};
use crate::schema::{CoordFile, DesignFile, MaterialFile, RegionFile};

const MM: f64 = 1e-3;
const UM: f64 = 1e-6;

/// Largest |coordinate|, mesh size and outer extent, mm.
pub const MAX_LENGTH_MM: f64 = 1000.0;
const WHY_LENGTH: &str = "an HDD stiffness actuator and its air box fit in 100 mm; lengths of \
     metres are a units mistake";
/// Gap range, um.
pub const GAP_RANGE_UM: (f64, f64) = (0.1, 10_000.0);
const WHY_GAP: &str = "below 0.1 um a gap is within the surface roughness of machined steel; \
     above 10 mm it is no longer the actuator's air gap";
/// Smallest mesh size, mm (0.1 um).
pub const MIN_MESH_SIZE_MM: f64 = 1e-4;
const WHY_MESH_SIZE: &str = "elements below 0.1 um resolve nothing of a gap of >= 0.1 um and \
     make degenerate triangles next to mm-sized ones";
/// Largest polarisation B - mu0 H accepted in a B-H table, T.
pub const MAX_POLARIZATION_T: f64 = 2.6;
/// Most points of a B-H table.
pub const MAX_BH_POINTS: usize = 10_000;
const MU0: f64 = 4e-7 * std::f64::consts::PI;
/// Finest magnet wire considered when bounding a coil's turns, m (AWG 56 is 12 um).
pub const MIN_WIRE_DIAMETER_M: f64 = 10e-6;

/// Parses `"a"`, `"g"`, `"a + g"`, `"a - g"`, `"a + 2*g"`, `"a + 0.5 g"` (mm) into a Coord (m).
pub(super) fn parse_coord(ctx: &Ctx, field: &str, c: &CoordFile) -> Result<Coord, GeometryError> {
    match c {
        CoordFile::Num(v) => Ok(Coord {
            base_m: ctx.within(field, *v, -MAX_LENGTH_MM, MAX_LENGTH_MM, "mm", WHY_LENGTH)? * MM,
            gap_factor: 0.0,
        }),
        CoordFile::Expr(s) => parse_expr(s)
            .map(|(base, factor)| Coord {
                base_m: base * MM,
                gap_factor: factor,
            })
            .ok_or_else(|| {
                ctx.err(
                    field,
                    format!(
                        "cannot read coordinate {s:?}: write a number (mm) or \"X + g\" / \
                         \"X - g\" / \"X + k*g\" where g is the gap"
                    ),
                )
            }),
    }
}

fn parse_expr(s: &str) -> Option<(f64, f64)> {
    let mut base = 0.0;
    let mut factor = 0.0;
    let mut seen = false;
    let text: String = s.chars().filter(|c| !c.is_whitespace()).collect();
    if text.is_empty() {
        return None;
    }
    // Split into signed terms.
    let mut terms = Vec::new();
    let mut cur = String::new();
    for (i, ch) in text.char_indices() {
        let prev_is_e = cur.ends_with(['e', 'E']) && !cur.ends_with('g');
        if (ch == '+' || ch == '-') && i > 0 && !prev_is_e {
            terms.push(std::mem::take(&mut cur));
        }
        cur.push(ch);
    }
    terms.push(cur);
    for t in terms {
        let (sign, body) = match t.strip_prefix('-') {
            Some(b) => (-1.0, b),
            None => (1.0, t.strip_prefix('+').unwrap_or(&t)),
        };
        if body.is_empty() {
            return None;
        }
        if let Some(k) = body.strip_suffix('g') {
            let k = k.strip_suffix('*').unwrap_or(k);
            let k: f64 = if k.is_empty() { 1.0 } else { k.parse().ok()? };
            factor += sign * k;
        } else {
            base += sign * body.parse::<f64>().ok()?;
        }
        seen = true;
    }
    (seen && base.is_finite() && factor.is_finite()).then_some((base, factor))
}

pub(super) fn read_gap(ctx: &Ctx, doc: &DesignFile) -> Result<Gap, GeometryError> {
    let g = ctx.section(&doc.gap, "gap")?;
    let (lo, hi) = GAP_RANGE_UM;
    let min = ctx.within("gap.min_um", g.min_um, lo, hi, "um", WHY_GAP)? * UM;
    let max = ctx.within("gap.max_um", g.max_um, lo, hi, "um", WHY_GAP)? * UM;
    let nominal = ctx.within("gap.nominal_um", g.nominal_um, lo, hi, "um", WHY_GAP)? * UM;
    if max < min {
        return Err(ctx.err(
            "gap.max_um",
            format!("{} um is below gap.min_um = {} um", g.max_um, g.min_um),
        ));
    }
    if nominal < min || nominal > max {
        return Err(ctx.err(
            "gap.nominal_um",
            format!(
                "{} um is outside the range [{}, {}] um given by gap.min_um and gap.max_um",
                g.nominal_um, g.min_um, g.max_um
            ),
        ));
    }
    Ok(Gap {
        nominal_m: nominal,
        min_m: min,
        max_m: max,
    })
}

pub(super) fn read_outer(ctx: &Ctx, doc: &DesignFile) -> Result<Outer, GeometryError> {
    let o = ctx.section(&doc.outer, "outer")?;
    let extent = ctx.number("outer.extent_mm", o.extent_mm, true)?;
    let extent = ctx.within(
        "outer.extent_mm",
        extent,
        0.0,
        MAX_LENGTH_MM,
        "mm",
        WHY_LENGTH,
    )? * MM;
    Ok(Outer {
        extent_m: extent,
        kind: o.kind,
    })
}

pub(super) fn read_mesh(ctx: &Ctx, doc: &DesignFile) -> Result<MeshControls, GeometryError> {
    let m = ctx.section(&doc.mesh, "mesh")?;
    let refine = match m.refine {
        None => super::MeshScale::ONE,
        Some(v) => super::MeshScale::new(v).map_err(|e| ctx.err("mesh.refine", e))?,
    };
    let (slo, shi) = (MIN_MESH_SIZE_MM, MAX_LENGTH_MM);
    let size = ctx.within("mesh.size_mm", m.size_mm, slo, shi, "mm", WHY_MESH_SIZE)? * MM;
    let fine = match m.fine_size_mm {
        Some(v) => ctx.within("mesh.fine_size_mm", v, slo, shi, "mm", WHY_MESH_SIZE)? * MM,
        None => size / 10.0,
    };
    let far = match m.far_size_mm {
        Some(v) => ctx.within("mesh.far_size_mm", v, slo, shi, "mm", WHY_MESH_SIZE)? * MM,
        None => 10.0 * size,
    };
    if fine > size {
        return Err(ctx.err(
            "mesh.fine_size_mm",
            format!("{} mm exceeds mesh.size_mm = {} mm", fine / MM, m.size_mm),
        ));
    }
    if far < size {
        return Err(ctx.err(
            "mesh.far_size_mm",
            format!("{} mm is below mesh.size_mm = {} mm", far / MM, m.size_mm),
        ));
    }
    let growth = ctx.number("mesh.growth", m.growth, true)?;
    if !(growth > 1.0 && growth <= 3.0) {
        return Err(ctx.err(
            "mesh.growth",
            format!("{growth} must be in (1, 3] (ratio of neighbouring element sizes)"),
        ));
    }
    if !(1..=1000).contains(&m.gap_layers) {
        return Err(ctx.err(
            "mesh.gap_layers",
            format!("{} must be an integer in [1, 1000]", m.gap_layers),
        ));
    }
    let max_nodes = m
        .max_nodes
        .unwrap_or(MeshControls::DEFAULT_MAX_NODES as i64);
    if !(100..=50_000_000).contains(&max_nodes) {
        return Err(ctx.err(
            "mesh.max_nodes",
            format!("{max_nodes} must be in [100, 50000000]"),
        ));
    }
    let method = m.method.unwrap_or(MeshMethod::Auto);
    let target_error = match m.target_error {
        None => None,
        Some(t) => {
            let (lo, hi) = MeshControls::TARGET_ERROR_RANGE;
            Some(ctx.within(
                "mesh.target_error",
                t,
                lo,
                hi,
                "(relative)",
                "the error estimate cannot resolve less than 1e-4, and more than 10 % is not a \
                 result",
            )?)
        }
    };
    let c = MeshControls {
        target_error,
        method,
        size_m: size,
        gap_layers: m.gap_layers as usize,
        growth,
        fine_size_m: fine,
        far_size_m: far,
        max_nodes: max_nodes as usize,
    };
    Ok(c.scaled(refine))
}

pub(super) fn read_materials(
    ctx: &Ctx,
    doc: &DesignFile,
) -> Result<MaterialLibrary, GeometryError> {
    let mut lib = MaterialLibrary::builtin();
    for (name, m) in doc.materials.iter().flat_map(|m| m.0.iter()) {
        let field = format!("materials.{name}");
        lib.insert(read_material(ctx, &field, name, m, &lib)?);
    }
    Ok(lib)
}

/// A `bh = [[H A/m, B T], ...]` table of material `name` (at `field`): at most
/// [`MAX_BH_POINTS`] points, each with a polarisation B - mu0 H within
/// +-[`MAX_POLARIZATION_T`], then the curve's own checks.
fn read_bh(
    ctx: &Ctx,
    field: &str,
    name: &str,
    bh: &[[f64; 2]],
) -> Result<MagneticLaw, GeometryError> {
    if bh.len() > MAX_BH_POINTS {
        return Err(ctx.err(
            format!("{field}.bh"),
            format!("{} points; at most {MAX_BH_POINTS} are read", bh.len()),
        ));
    }
    for (k, p) in bh.iter().enumerate() {
        // The polarisation J = B - mu0 H saturates: no steel or alloy exceeds ~2.45 T
        // (Fe-Co); a larger value is a units mistake (e.g. gauss or mT for tesla).
        let j = p[1] - MU0 * p[0];
        if p[0].is_finite() && p[1].is_finite() && j.abs() > MAX_POLARIZATION_T {
            let problem = if j > 0.0 {
                format!(
                    "B = {} T at H = {} A/m means a polarisation B - mu0 H of {j:.3} T, \
                     above {MAX_POLARIZATION_T} T: no steel saturates that high (Fe-Co \
                     alloys reach 2.45 T); is B in tesla?",
                    p[1], p[0]
                )
            } else {
                format!(
                    "B = {} T at H = {} A/m means a polarisation B - mu0 H of {j:.3} T, \
                     below -{MAX_POLARIZATION_T} T: B is far below mu0 H, less permeable \
                     than vacuum; is H in A/m?",
                    p[1], p[0]
                )
            };
            return Err(ctx.err(format!("{field}.bh[{k}]"), problem));
        }
    }
    let (h, b): (Vec<f64>, Vec<f64>) = bh.iter().map(|p| (p[0], p[1])).unzip();
    let c = BhCurve::new_named(name, h, b)
        .map_err(|e| ctx.err(format!("{field}.bh"), e.to_string()))?;
    Ok(MagneticLaw::Nonlinear(c))
}

fn read_material(
    ctx: &Ctx,
    field: &str,
    name: &str,
    m: &MaterialFile,
    lib: &MaterialLibrary,
) -> Result<Material, GeometryError> {
    let magnetic = match (m.mu_r, &m.bh) {
        (Some(mu), None) => {
            let mu = ctx.number(&format!("{field}.mu_r"), mu, true)?;
            if mu < 1.0 {
                return Err(ctx.err(
                    format!("{field}.mu_r"),
                    format!("{mu} < 1: diamagnetic materials are treated as mu_r = 1"),
                ));
            }
            MagneticLaw::Linear { mu_r: mu }
        }
        (None, Some(bh)) => read_bh(ctx, field, name, bh)?,
        // `like` alone: the library material's magnetic law (e.g. to override only its
        // resistivity, a calibration parameter)
        (None, None) if m.like.is_some() => {
            let l = m.like.as_deref().unwrap_or_default();
            lib.get(l)
                .map_err(|e| ctx.err(format!("{field}.like"), e.to_string()))?
                .magnetic
                .clone()
        }
        _ => {
            return Err(ctx.err(
                field,
                "give exactly one of mu_r (linear) or bh = [[H A/m, B T], ...] (nonlinear), \
                 or only `like` to keep that material's law",
            ))
        }
    };
    let base = match &m.like {
        Some(l) => lib
            .get(l)
            .map_err(|e| ctx.err(format!("{field}.like"), e.to_string()))?
            .clone(),
        None => lib
            .get("air")
            .map_err(|e| ctx.err(field, e.to_string()))?
            .clone(),
    };
    let opt = |key: &str, v: Option<f64>, scale: f64, dflt: f64| -> Result<f64, GeometryError> {
        match v {
            Some(x) => {
                let x = ctx.number(&format!("{field}.{key}"), x, false)?;
                if x < 0.0 {
                    return Err(ctx.err(format!("{field}.{key}"), format!("{x} is negative")));
                }
                Ok(x * scale)
            }
            None => Ok(dflt),
        }
    };
    Ok(Material {
        name: name.to_string(),
        magnetic,
        density: opt("density_kg_m3", m.density_kg_m3, 1.0, base.density)?,
        youngs_modulus: opt(
            "youngs_modulus_gpa",
            m.youngs_modulus_gpa,
            1e9,
            base.youngs_modulus,
        )?,
        poisson: opt("poisson", m.poisson, 1.0, base.poisson)?,
        yield_strength: opt(
            "yield_strength_mpa",
            m.yield_strength_mpa,
            1e6,
            base.yield_strength,
        )?,
        fatigue_strength: opt(
            "fatigue_strength_mpa",
            m.fatigue_strength_mpa,
            1e6,
            base.fatigue_strength,
        )?,
        resistivity: opt(
            "resistivity_ohm_m",
            m.resistivity_ohm_m,
            1.0,
            base.resistivity,
        )?,
        source: m
            .source
            .clone()
            .unwrap_or_else(|| format!("defined inline in {}", ctx.file)),
    })
}

pub(super) fn read_regions(ctx: &Ctx, doc: &DesignFile) -> Result<Vec<Region>, GeometryError> {
    let arr = doc
        .region
        .as_ref()
        .ok_or_else(|| ctx.err("region", "missing [[region]] entries"))?;
    let mut out = Vec::with_capacity(arr.len());
    for (i, r) in arr.iter().enumerate() {
        out.push(read_region(ctx, &format!("region[{i}] ({:?})", r.name), r)?);
    }
    Ok(out)
}

fn read_region(ctx: &Ctx, field: &str, r: &RegionFile) -> Result<Region, GeometryError> {
    let shape = read_shape(ctx, field, r)?;
    let fillets = read_fillets(ctx, field, r)?;
    let shape = super::fillet::apply(ctx, field, shape, &fillets)?;
    let coil = read_coil(ctx, field, r, &shape)?;
    let moving = shape_coords(&shape).any(|c| c.gap_factor != 0.0);
    if let Some(stated) = r.moving {
        if stated != moving {
            return Err(ctx.err(
                format!("{field}.moving"),
                format!(
                    "says {stated} but the coordinates {} the gap g",
                    if moving {
                        "depend on"
                    } else {
                        "do not depend on"
                    }
                ),
            ));
        }
    }
    Ok(Region {
        name: r.name.clone(),
        material: r.material.clone(),
        shape,
        moving,
        coil,
        eddy: r.eddy.unwrap_or(true),
    })
}

/// The rectangle or polygon of a region (before fillets).
fn read_shape(ctx: &Ctx, field: &str, r: &RegionFile) -> Result<Shape, GeometryError> {
    Ok(match (&r.rect, &r.polygon) {
        (Some(rect), None) => {
            if rect.len() != 4 {
                return Err(ctx.err(
                    format!("{field}.rect"),
                    format!("has {} values; write [r0, r1, z0, z1] in mm", rect.len()),
                ));
            }
            let c: Vec<Coord> = rect
                .iter()
                .enumerate()
                .map(|(k, c)| parse_coord(ctx, &format!("{field}.rect[{k}]"), c))
                .collect::<Result<_, _>>()?;
            Shape::Rect {
                r0: c[0],
                r1: c[1],
                z0: c[2],
                z1: c[3],
            }
        }
        (None, Some(poly)) => {
            let mut pts = Vec::with_capacity(poly.len());
            for (k, p) in poly.iter().enumerate() {
                if p.len() != 2 {
                    return Err(ctx.err(
                        format!("{field}.polygon[{k}]"),
                        format!("has {} values; write [r, z] in mm", p.len()),
                    ));
                }
                pts.push([
                    parse_coord(ctx, &format!("{field}.polygon[{k}][0]"), &p[0])?,
                    parse_coord(ctx, &format!("{field}.polygon[{k}][1]"), &p[1])?,
                ]);
            }
            Shape::Polygon(pts)
        }
        _ => {
            return Err(ctx.err(
                field,
                "give exactly one of rect = [r0, r1, z0, z1] or polygon = [[r, z], ...] (mm)",
            ))
        }
    })
}

/// The fillet requests of a region (radii in m).
fn read_fillets(
    ctx: &Ctx,
    field: &str,
    r: &RegionFile,
) -> Result<Vec<super::fillet::Fillet>, GeometryError> {
    let mut fillets = Vec::new();
    for (i, f) in r.fillets.iter().flatten().enumerate() {
        let fld = format!("{field}.fillets[{i}]");
        let radius = ctx.number(&format!("{fld}.radius_mm"), f.radius_mm, true)? * MM;
        if f.corner < 0 {
            return Err(ctx.err(format!("{fld}.corner"), format!("{} is negative", f.corner)));
        }
        let segments = f.segments.unwrap_or(16);
        if !(2..=1000).contains(&segments) {
            return Err(ctx.err(
                format!("{fld}.segments"),
                format!("{segments} must be an integer in [2, 1000]"),
            ));
        }
        fillets.push(super::fillet::Fillet {
            corner: f.corner as usize,
            radius_m: radius,
            segments_per_quarter: segments as usize,
        });
    }
    Ok(fillets)
}

/// The coil of a region, if it has one.
fn read_coil(
    ctx: &Ctx,
    field: &str,
    r: &RegionFile,
    shape: &Shape,
) -> Result<Option<Coil>, GeometryError> {
    Ok(match &r.coil {
        None => None,
        Some(c) => {
            let turns = c.turns.ok_or_else(|| {
                ctx.err(
                    format!("{field}.coil.turns"),
                    "missing: a coil needs its number of turns",
                )
            })?;
            let turns = ctx.number(&format!("{field}.coil.turns"), turns, false)?;
            if turns < 1.0 {
                return Err(ctx.err(
                    format!("{field}.coil.turns"),
                    format!("{turns}: a coil needs at least one turn"),
                ));
            }
            // The winding window bounds the turns: each turn needs at least the cross-section
            // of the finest magnet wire.
            let window = shape.area_at(0.0).abs();
            let max_turns = (window / (MIN_WIRE_DIAMETER_M * MIN_WIRE_DIAMETER_M)).floor();
            if turns > max_turns {
                return Err(ctx.err(
                    format!("{field}.coil.turns"),
                    format!(
                        "{turns} turns do not fit in the coil's {:.4} mm^2 window: even 10 um \
                         wire (finer than any magnet wire) allows at most {max_turns} turns",
                        window * 1e6
                    ),
                ));
            }
            let wire = match c.wire_diameter_mm {
                Some(d) => {
                    Some(ctx.number(&format!("{field}.coil.wire_diameter_mm"), d, true)? * MM)
                }
                None => None,
            };
            let res = match c.resistance_ohm {
                Some(v) => Some(ctx.number(&format!("{field}.coil.resistance_ohm"), v, true)?),
                None => None,
            };
            Some(Coil {
                turns,
                wire_diameter_m: wire,
                resistance_ohm: res,
            })
        }
    })
}

/// All coordinates of a shape.
pub(super) fn shape_coords(s: &Shape) -> Box<dyn Iterator<Item = Coord> + '_> {
    match s {
        Shape::Rect { r0, r1, z0, z1 } => Box::new([*r0, *r1, *z0, *z1].into_iter()),
        Shape::Polygon(p) => Box::new(p.iter().flat_map(|v| v.iter().copied())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinate_expressions_parse() {
        assert_eq!(parse_expr("3.0 + g"), Some((3.0, 1.0)));
        assert_eq!(parse_expr("3.0+g"), Some((3.0, 1.0)));
        assert_eq!(parse_expr("g"), Some((0.0, 1.0)));
        assert_eq!(parse_expr("-1.5 - g"), Some((-1.5, -1.0)));
        assert_eq!(parse_expr("2 + 0.5*g"), Some((2.0, 0.5)));
        assert_eq!(parse_expr("1e-1 + g"), Some((0.1, 1.0)));
        assert_eq!(parse_expr("4"), Some((4.0, 0.0)));
        for bad in ["", "3 +", "x", "3 + h", "3 ++ g", "nan + g", "1 + inf"] {
            assert!(parse_expr(bad).is_none(), "{bad:?} parsed");
        }
    }
}
