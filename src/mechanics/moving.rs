//! Mass properties of the moving part from the geometry's regions (solids of revolution).
//!
//! A region is a polygon in the r-z half-plane revolved about the axis. With
//! I_pq = integral of r^p z^q dA over the polygon (exact by Green's theorem, edge by edge with
//! Gauss-Legendre quadrature, exact for these polynomial integrands):
//! volume V = 2 pi I_10 (Pappus; a rectangle gives pi (r1^2 - r0^2)(z1 - z0)), mass m = rho V,
//! axial moment of inertia J_zz = 2 pi rho I_30, centroid z_c = I_11 / I_10, and the inertia
//! about a diametral axis at height z = 0: J_xx = rho (pi I_30 + 2 pi I_12) (since the mean
//! of sin^2 over a turn is 1/2).

use serde::{Deserialize, Serialize};

use super::MechanicsError;
use crate::geometry::Geometry;

/// Mass properties, SI.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MassProperties {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Axial height of the centre of mass, m (geometry's z at the nominal gap).
    pub centroid_z_m: f64,
    /// About the axis of symmetry, kg m^2.
    pub axial_inertia_kg_m2: f64,
    /// About a diametral axis through the centre of mass, kg m^2.
    pub diametral_inertia_kg_m2: f64,
    /// Per region: (name, material, volume m^3, mass kg).
    pub regions: Vec<(String, String, f64, f64)>,
}

/// Integral of r^p z^q over a counter-clockwise polygon, via Green: oint r^(p+1)/(p+1) z^q dz.
pub fn polygon_moment(poly: &[[f64; 2]], p: i32, q: i32) -> f64 {
    const X: [f64; 4] = [
        -0.861_136_311_594_053,
        -0.339_981_043_584_856,
        0.339_981_043_584_856,
        0.861_136_311_594_053,
    ];
    const W: [f64; 4] = [
        0.347_854_845_137_454,
        0.652_145_154_862_546,
        0.652_145_154_862_546,
        0.347_854_845_137_454,
    ];
    let n = poly.len();
    let mut s = 0.0;
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        let dz = b[1] - a[1];
        for g in 0..4 {
            let u = 0.5 * (1.0 + X[g]);
            let r = a[0] + u * (b[0] - a[0]);
            let z = a[1] + u * dz;
            s += 0.5 * W[g] * r.powi(p + 1) / (p + 1) as f64 * z.powi(q) * dz;
        }
    }
    s
}

/// Mass properties of the named regions (all moving regions when `names` is empty) at the
/// geometry's nominal gap, densities from the geometry's materials.
pub fn from_geometry(geo: &Geometry, names: &[String]) -> Result<MassProperties, MechanicsError> {
    let pi = std::f64::consts::PI;
    let g = geo.gap.nominal_m;
    let chosen: Vec<_> = if names.is_empty() {
        geo.regions.iter().filter(|r| r.moving).collect()
    } else {
        names
            .iter()
            .map(|n| {
                geo.region(n).ok_or_else(|| {
                    MechanicsError::field("moving", "regions", format!("no region named {n:?}"))
                        .in_file(&geo.source)
                })
            })
            .collect::<Result<_, _>>()?
    };
    if chosen.is_empty() {
        return Err(MechanicsError::field(
            "moving",
            "regions",
            "the geometry has no moving region; give mass_g explicitly".into(),
        )
        .in_file(&geo.source));
    }
    let (mut m, mut mz, mut jzz, mut jxx0) = (0.0, 0.0, 0.0, 0.0);
    let mut regions = Vec::new();
    for r in chosen {
        let mat = geo.materials.get(&r.material).map_err(|e| {
            MechanicsError::field("moving", "regions", format!("region {}: {e}", r.name))
                .in_file(&geo.source)
        })?;
        let rho = mat.density;
        if !(rho.is_finite() && rho >= 0.0) {
            return Err(MechanicsError::field(
                "moving",
                "regions",
                format!("material {} has density {rho}", mat.name),
            )
            .in_file(&geo.source));
        }
        let mut poly = r.shape.polygon_at(g);
        if r.shape.area_at(g) < 0.0 {
            poly.reverse();
        }
        let i10 = polygon_moment(&poly, 1, 0);
        let vol = 2.0 * pi * i10;
        m += rho * vol;
        mz += rho * 2.0 * pi * polygon_moment(&poly, 1, 1);
        jzz += rho * 2.0 * pi * polygon_moment(&poly, 3, 0);
        jxx0 += rho * (pi * polygon_moment(&poly, 3, 0) + 2.0 * pi * polygon_moment(&poly, 1, 2));
        regions.push((r.name.clone(), r.material.clone(), vol, rho * vol));
    }
    if m.is_nan() || m <= 0.0 {
        return Err(MechanicsError::field(
            "moving",
            "regions",
            format!("moving mass is {m} kg (densities zero?); give mass_g explicitly"),
        )
        .in_file(&geo.source));
    }
    let zc = mz / m;
    Ok(MassProperties {
        mass_kg: m,
        centroid_z_m: zc,
        axial_inertia_kg_m2: jzz,
        diametral_inertia_kg_m2: jxx0 - m * zc * zc,
        regions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(r0: f64, r1: f64, z0: f64, z1: f64) -> Vec<[f64; 2]> {
        vec![[r0, z0], [r1, z0], [r1, z1], [r0, z1]]
    }

    #[test]
    fn revolved_rectangle_volume_is_pi_r1sq_minus_r0sq_times_height() {
        let (r0, r1, z0, z1) = (1e-3, 7.5e-3, 3.2e-3, 3.9e-3);
        let v = 2.0 * std::f64::consts::PI * polygon_moment(&rect(r0, r1, z0, z1), 1, 0);
        let exact = std::f64::consts::PI * (r1 * r1 - r0 * r0) * (z1 - z0);
        assert!((v / exact - 1.0).abs() < 1e-12);
    }

    #[test]
    fn annulus_inertias_match_textbook_formulas() {
        // Hollow cylinder: J_zz = m (r0^2 + r1^2)/2; J_xx about its centre = m ((r0^2 + r1^2)/4
        // + h^2/12).
        let (r0, r1, z0, z1) = (1e-3, 7.5e-3, 3.2e-3, 3.9e-3);
        let p = rect(r0, r1, z0, z1);
        let pi = std::f64::consts::PI;
        let m = 2.0 * pi * polygon_moment(&p, 1, 0);
        let jzz = 2.0 * pi * polygon_moment(&p, 3, 0);
        let zc = 2.0 * pi * polygon_moment(&p, 1, 1) / m;
        let jxx = pi * polygon_moment(&p, 3, 0) + 2.0 * pi * polygon_moment(&p, 1, 2) - m * zc * zc;
        let h = z1 - z0;
        assert!((jzz / (m * (r0 * r0 + r1 * r1) / 2.0) - 1.0).abs() < 1e-12);
        assert!((jxx / (m * ((r0 * r0 + r1 * r1) / 4.0 + h * h / 12.0)) - 1.0).abs() < 1e-9);
        assert!((zc - 0.5 * (z0 + z1)).abs() < 1e-15);
    }

    #[test]
    fn prototype_moving_mass_comes_from_shaft_and_plate() {
        let geo = Geometry::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/geometries/prototype.toml"
        ))
        .unwrap();
        let mp = from_geometry(&geo, &[]).unwrap();
        let pi = std::f64::consts::PI;
        // plate S15C 7870 kg/m^3 [1.0, 7.5] x 0.7 mm; shaft aluminium [0, 1.0] x 3.6 mm.
        let plate = 7870.0 * pi * (7.5e-3f64.powi(2) - 1e-6) * 0.7e-3;
        let shaft_rho = geo.materials.get("aluminium").unwrap().density;
        let shaft = shaft_rho * pi * 1e-6 * 3.6e-3;
        assert!(
            (mp.mass_kg / (plate + shaft) - 1.0).abs() < 1e-9,
            "{}",
            mp.mass_kg
        );
        assert!(from_geometry(&geo, &["nope".into()])
            .unwrap_err()
            .to_string()
            .contains("nope"));
    }
}
