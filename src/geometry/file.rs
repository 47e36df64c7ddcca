//! The geometry sections of a [`DesignFile`] (`[gap]`, `[outer]`, `[mesh]`, `[materials]`,
//! `[[region]]`, lengths in mm) validated into the SI contract types. The schema itself (and
//! its refusal of unknown sections and keys) is `crate::schema`.

use super::{Coil, Coord, Gap, MeshControls, MeshMethod, Outer, Region, Shape};
use crate::limits::{self, Refusal, Source};
use crate::materials::{BhCurve, MagneticLaw, Material, MaterialLibrary};
use crate::schema::{CoordFile, DesignFile, MaterialFile, RegionFile};

const MM: f64 = 1e-3;
const UM: f64 = 1e-6;

/// Largest |coordinate|, mesh size and outer extent, mm ([`limits::geometry::COORDINATE_MM`]).
pub const MAX_LENGTH_MM: f64 = limits::geometry::COORDINATE_MM.max;
/// Gap range, um ([`limits::geometry::GAP_UM`]).
pub const GAP_RANGE_UM: (f64, f64) = (limits::geometry::GAP_UM.min, limits::geometry::GAP_UM.max);
/// Smallest mesh size, mm ([`limits::geometry::MESH_SIZE_MM`]).
pub const MIN_MESH_SIZE_MM: f64 = limits::geometry::MESH_SIZE_MM.min;
/// Largest polarisation B - mu0 H accepted in a B-H table, T ([`limits::geometry::BH_POLARIZATION_T`]).
pub const MAX_POLARIZATION_T: f64 = limits::geometry::BH_POLARIZATION_T.max;
/// Most points of a B-H table ([`limits::geometry::BH_POINTS`]).
pub const MAX_BH_POINTS: usize = limits::geometry::BH_POINTS.max_count();
const MU0: f64 = 4e-7 * std::f64::consts::PI;
/// Finest magnet wire considered when bounding a coil's turns, m (AWG 56 is 12 um).
pub const MIN_WIRE_DIAMETER_M: f64 = 10e-6;

/// Parses `"a"`, `"g"`, `"a + g"` (mm) into a Coord (m): the constant within
/// [`limits::geometry::COORDINATE_MM`], the factor of g 0 or 1 ([`limits::geometry::GAP_FACTOR`]; other forms such
/// as `"a - g"` or `"a + 2*g"` are read and refused).
pub(super) fn parse_coord(ctx: &Source, field: &str, c: &CoordFile) -> Result<Coord, Refusal> {
    let (base, factor) = match c {
        CoordFile::Num(v) => (*v, 0.0),
        CoordFile::Expr(s) => parse_expr(s).ok_or_else(|| {
            ctx.err(
                field,
                format!(
                    "cannot read coordinate {s:?}: write a number (mm) or \"X + g\" where g is \
                     the gap"
                ),
            )
        })?,
    };
    let base = ctx.check(&limits::geometry::COORDINATE_MM, field, base)?;
    if let Some(p) = limits::geometry::GAP_FACTOR.problem(factor) {
        return Err(ctx.err(field, format!("the factor of g: {p}")));
    }
    Ok(Coord {
        base_m: base * MM,
        gap_factor: factor,
    })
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

pub(super) fn read_gap(ctx: &Source, doc: &DesignFile) -> Result<Gap, Refusal> {
    let g = ctx.required(&doc.gap, "gap")?;
    let gap = &limits::geometry::GAP_UM;
    let min = ctx.check(gap, "gap.min_um", g.min_um)? * UM;
    let max = ctx.check(gap, "gap.max_um", g.max_um)? * UM;
    let nominal = ctx.check(gap, "gap.nominal_um", g.nominal_um)? * UM;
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

pub(super) fn read_outer(ctx: &Source, doc: &DesignFile) -> Result<Outer, Refusal> {
    let o = ctx.required(&doc.outer, "outer")?;
    let extent = ctx.check(
        &limits::geometry::OUTER_EXTENT_MM,
        "outer.extent_mm",
        o.extent_mm,
    )? * MM;
    Ok(Outer {
        extent_m: extent,
        kind: o.kind,
    })
}

pub(super) fn read_mesh(ctx: &Source, doc: &DesignFile) -> Result<MeshControls, Refusal> {
    let m = ctx.required(&doc.mesh, "mesh")?;
    let refine = match m.refine {
        None => super::MeshScale::ONE,
        Some(v) => super::MeshScale::new(v).map_err(|e| ctx.err("mesh.refine", e))?,
    };
    let sizes = &limits::geometry::MESH_SIZE_MM;
    let size = ctx.check(sizes, "mesh.size_mm", m.size_mm)? * MM;
    let fine = match m.fine_size_mm {
        Some(v) => ctx.check(sizes, "mesh.fine_size_mm", v)? * MM,
        None => size / 10.0,
    };
    let far = match m.far_size_mm {
        Some(v) => ctx.check(sizes, "mesh.far_size_mm", v)? * MM,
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
    let growth = ctx.check(&limits::geometry::MESH_GROWTH, "mesh.growth", m.growth)?;
    let layers = ctx.check(
        &limits::geometry::MESH_GAP_LAYERS,
        "mesh.gap_layers",
        m.gap_layers as f64,
    )?;
    let max_nodes = match m.max_nodes {
        Some(n) => ctx.check(
            &limits::geometry::MESH_MAX_NODES,
            "mesh.max_nodes",
            n as f64,
        )?,
        None => MeshControls::DEFAULT_MAX_NODES as f64,
    };
    let method = m.method.unwrap_or(MeshMethod::Auto);
    let given = ctx.check_opt(
        &limits::geometry::MESH_TARGET_ERROR,
        "mesh.target_error",
        m.target_error,
    )?;
    let (target_error, start_factor) = match (m.adapt, given) {
        (Some(false), Some(e)) => {
            return Err(ctx.err(
                "mesh.adapt",
                format!(
                    "false together with mesh.target_error = {e}: adapt = false solves on the \
                     sizes as given, target_error adapts the mesh; remove one of them"
                ),
            ))
        }
        (Some(false), None) => (None, super::DEFAULT_START_COARSENING),
        (_, Some(e)) => (Some(e), 1.0),
        (_, None) => (
            Some(super::DEFAULT_TARGET_ERROR),
            super::DEFAULT_START_COARSENING,
        ),
    };
    let c = MeshControls {
        target_error,
        start_factor,
        method,
        size_m: size,
        gap_layers: layers as usize,
        growth,
        fine_size_m: fine,
        far_size_m: far,
        max_nodes: max_nodes as usize,
    };
    Ok(c.scaled(refine))
}

pub(super) fn read_materials(ctx: &Source, doc: &DesignFile) -> Result<MaterialLibrary, Refusal> {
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
fn read_bh(ctx: &Source, field: &str, name: &str, bh: &[[f64; 2]]) -> Result<MagneticLaw, Refusal> {
    ctx.count(
        &limits::geometry::BH_POINTS,
        &format!("{field}.bh (points)"),
        bh.len(),
    )?;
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

/// The magnetic law of material `name` (`field` its place in the file): `mu_r`, a B-H table,
/// or with `like` alone the library material's.
fn read_magnetic_law(
    ctx: &Source,
    field: &str,
    name: &str,
    m: &MaterialFile,
    lib: &MaterialLibrary,
) -> Result<MagneticLaw, Refusal> {
    let law = match (m.mu_r, &m.bh) {
        (Some(mu), None) => {
            let mu = ctx.check(&limits::geometry::MU_R, &format!("{field}.mu_r"), mu)?;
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
    Ok(law)
}

fn read_material(
    ctx: &Source,
    field: &str,
    name: &str,
    m: &MaterialFile,
    lib: &MaterialLibrary,
) -> Result<Material, Refusal> {
    let magnetic = read_magnetic_law(ctx, field, name, m, lib)?;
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
    let opt = |limit: &limits::Limit, v: Option<f64>, scale: f64, dflt: f64| {
        let key = limit.name().rsplit('.').next().unwrap_or_default();
        ctx.check_opt(limit, &format!("{field}.{key}"), v)
            .map(|x| x.map_or(dflt, |x| x * scale))
    };
    let strength = |key: &str, v: Option<f64>, dflt: f64| {
        ctx.check_opt(
            &limits::geometry::MATERIAL_STRENGTH_MPA,
            &format!("{field}.{key}"),
            v,
        )
        .map(|x| x.map_or(dflt, |x| x * 1e6))
    };
    Ok(Material {
        name: name.to_string(),
        magnetic,
        density: opt(
            &limits::geometry::DENSITY_KG_M3,
            m.density_kg_m3,
            1.0,
            base.density,
        )?,
        youngs_modulus: opt(
            &limits::geometry::MATERIAL_E_GPA,
            m.youngs_modulus_gpa,
            1e9,
            base.youngs_modulus,
        )?,
        poisson: opt(
            &limits::geometry::MATERIAL_POISSON,
            m.poisson,
            1.0,
            base.poisson,
        )?,
        yield_strength: strength(
            "yield_strength_mpa",
            m.yield_strength_mpa,
            base.yield_strength,
        )?,
        fatigue_strength: strength(
            "fatigue_strength_mpa",
            m.fatigue_strength_mpa,
            base.fatigue_strength,
        )?,
        resistivity: opt(
            &limits::geometry::RESISTIVITY_OHM_M,
            m.resistivity_ohm_m,
            1.0,
            base.resistivity,
        )?,
        source: m
            .source
            .clone()
            .unwrap_or_else(|| format!("defined inline in {}", ctx.file_name())),
    })
}

pub(super) fn read_regions(ctx: &Source, doc: &DesignFile) -> Result<Vec<Region>, Refusal> {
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

fn read_region(ctx: &Source, field: &str, r: &RegionFile) -> Result<Region, Refusal> {
    let shape = read_shape(ctx, field, r)?;
    let fillets = read_fillets(ctx, field, r)?;
    let shape = super::fillet::apply(ctx, field, shape, &fillets)?;
    if let Shape::Polygon(p) = &shape {
        let key = format!("{field}.polygon (vertices, fillet arcs included)");
        ctx.count(&limits::geometry::POLYGON_VERTICES, &key, p.len())?;
    }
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
fn read_shape(ctx: &Source, field: &str, r: &RegionFile) -> Result<Shape, Refusal> {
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
            let key = format!("{field}.polygon (vertices)");
            ctx.count(&limits::geometry::POLYGON_VERTICES, &key, poly.len())?;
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
    ctx: &Source,
    field: &str,
    r: &RegionFile,
) -> Result<Vec<super::fillet::Fillet>, Refusal> {
    let mut fillets = Vec::new();
    for (i, f) in r.fillets.iter().flatten().enumerate() {
        let fld = format!("{field}.fillets[{i}]");
        let radius = ctx.check(
            &limits::geometry::FILLET_RADIUS_MM,
            &format!("{fld}.radius_mm"),
            f.radius_mm,
        )? * MM;
        ctx.check(
            &limits::geometry::FILLET_CORNER,
            &format!("{fld}.corner"),
            f.corner as f64,
        )?;
        let segments = ctx.or_default(
            &limits::geometry::FILLET_SEGMENTS,
            &format!("{fld}.segments"),
            f.segments.map(|s| s as f64),
            &mut Vec::new(),
        )? as i64;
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
    ctx: &Source,
    field: &str,
    r: &RegionFile,
    shape: &Shape,
) -> Result<Option<Coil>, Refusal> {
    Ok(match &r.coil {
        None => None,
        Some(c) => {
            let turns = c.turns.ok_or_else(|| {
                ctx.err(
                    format!("{field}.coil.turns"),
                    "missing: a coil needs its number of turns",
                )
            })?;
            let turns = ctx.check(
                &limits::geometry::TURNS,
                &format!("{field}.coil.turns"),
                turns,
            )?;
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
            let wire = ctx
                .check_opt(
                    &limits::geometry::WIRE_DIAMETER_MM,
                    &format!("{field}.coil.wire_diameter_mm"),
                    c.wire_diameter_mm,
                )?
                .map(|d| d * MM);
            if let Some(d) = wire {
                check_fill(ctx, field, turns, d, window)?;
            }
            let res = ctx.check_opt(
                &limits::geometry::COIL_RESISTANCE_OHM,
                &format!("{field}.coil.resistance_ohm"),
                c.resistance_ohm,
            )?;
            Some(Coil {
                turns,
                wire_diameter_m: wire,
                resistance_ohm: res,
            })
        }
    })
}

/// The copper of `turns` turns of bare round wire of diameter `d` (m) fits the coil's window of
/// area `window` (m^2): at most [`limits::geometry::ROUND_WIRE_FILL_MAX`] of it, the densest
/// packing of round wire (a fill factor above it, let alone above 1, is more copper than the
/// window holds).
fn check_fill(ctx: &Source, field: &str, turns: f64, d: f64, window: f64) -> Result<(), Refusal> {
    let copper = super::bare_copper_m2(turns, d);
    let fill = copper / window;
    if fill > limits::geometry::ROUND_WIRE_FILL_MAX {
        return Err(ctx.err(
            format!("{field}.coil.wire_diameter_mm"),
            format!(
                "{turns} turns of {} mm wire need {:.4} mm^2 of copper, but the coil's window is \
                 {:.4} mm^2: a copper fill factor of {fill:.3}, above {:.4}, the densest packing \
                 of round wire (orthocyclic): fewer turns, a finer wire or a larger window",
                d * 1e3,
                copper * 1e6,
                window * 1e6,
                limits::geometry::ROUND_WIRE_FILL_MAX
            ),
        ));
    }
    Ok(())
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
