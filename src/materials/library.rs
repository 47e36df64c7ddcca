//! The built-in material library, SI units. Every entry states its source in `Material::source`;
//! `validation/geometry_mesh.md` discusses the steels.
//!
//! | name | magnetic law | notes |
//! |---|---|---|
//! | `air` | mu_r = 1 | |
//! | `copper` | mu_r = 1 | annealed copper, IACS resistivity |
//! | `aluminium` | mu_r = 1 | A5056-class wrought alloy, typical handbook values |
//! | `C5191P-H` | mu_r = 1 | phosphor bronze spring sheet, JIS H3110 (proxies for yield/fatigue) |
//! | `steel_reference` | B-H table of the reference actuator (15 points) | authoritative for `geometries/reference.toml` |
//! | `steel_1010` | B-H table "1010 Steel" | FEMM 4.2 `matlib.dat`, commit-pinned copy |
//! | `steel_1018` | B-H table "1018 Steel" | FEMM 4.2 `matlib.dat`, commit-pinned copy |
//! | `steel_1020` | B-H table "1020 Steel" | FEMM 4.2 `matlib.dat`, commit-pinned copy |
//! | `S15C` | = `steel_reference` curve | ASSUMPTION: no published S15C curve found |

use super::{BhCurve, MagneticLaw, Material, MaterialLibrary};

/// The reference steel's B-H table, given with the reference actuator (`geometries/reference.toml`,
/// the project's verification geometry): (H A/m, B T).
pub fn reference_steel_table() -> (Vec<f64>, Vec<f64>) {
    let pts: [(f64, f64); 15] = [
        (0.0, 0.0),
        (100.0, 0.20),
        (200.0, 0.55),
        (300.0, 0.85),
        (500.0, 1.12),
        (700.0, 1.26),
        (1000.0, 1.37),
        (2000.0, 1.53),
        (4000.0, 1.65),
        (8000.0, 1.76),
        (16000.0, 1.87),
        (32000.0, 1.98),
        (64000.0, 2.09),
        (128000.0, 2.20),
        (256000.0, 2.36),
    ];
    pts.iter().copied().unzip()
}

/// "1010 Steel" of the FEMM 4.2 magnetics material library (David Meeker, `matlib.dat`, folder
/// "Soft Magnetic Materials" / "Low Carbon Steel"; Aladdin Free Public License, Version 8).
/// Copied point for point from `bin/matlib.dat` of `github.com/cenit/FEMM` at commit
/// 544172cc4ebd95ae19f88a30571a2ed346a7260c ("B H" per line, T and A/m); identical in
/// `release/matlib.dat` there at 2238f5d35674161f62488afdbf596bd1ca7c1b53 and in
/// `mfemm/matlib.dat` of `github.com/Reoptimize-Systems/xfemm` at
/// 96a56fe966de842d1b16e1e8e9e20f0ac407874f. 38 points, H log-spaced at ten per decade from
/// 1 Oe. (Until this commit the library held a 23-point table under this name that matches none
/// of these copies; see `validation/geometry_mesh.md`.)
pub fn steel_1010_table() -> (Vec<f64>, Vec<f64>) {
    let pts: [(f64, f64); 38] = [
        (0.0, 0.0),
        (79.577472, 0.211862),
        (100.182101, 0.265665),
        (126.121793, 0.332377),
        (158.77793, 0.414377),
        (199.889571, 0.513811),
        (251.646061, 0.631899),
        (316.80362, 0.767784),
        (398.832128, 0.917018),
        (502.099901, 1.070353),
        (632.106325, 1.214255),
        (795.774715, 1.334637),
        (1001.821011, 1.422981),
        (1261.217929, 1.480634),
        (1587.779301, 1.517214),
        (1998.89571, 1.544515),
        (2516.460605, 1.571296),
        (3168.036204, 1.602049),
        (3988.321282, 1.638404),
        (5020.999013, 1.68049),
        (6321.06325, 1.727311),
        (7957.747155, 1.776659),
        (10018.210114, 1.825401),
        (12612.179293, 1.870557),
        (15877.79301, 1.910809),
        (19988.957103, 1.947222),
        (25164.606052, 1.982328),
        (31680.362037, 2.018252),
        (39883.212823, 2.055398),
        (50209.990127, 2.092545),
        (63210.632497, 2.128095),
        (79577.471546, 2.161612),
        (100182.101136, 2.194644),
        (126121.792926, 2.230339),
        (158777.930096, 2.272386),
        (199889.57103, 2.324282),
        (251646.060522, 2.389356),
        (316803.62037, 2.471238),
    ];
    pts.iter().copied().unzip()
}

/// The interpolated 1010 curve.
pub fn steel_1010_curve() -> BhCurve {
    let (h, b) = steel_1010_table();
    BhCurve::new_named("steel_1010", h, b).expect("built-in 1010 table is valid")
}

/// "1018 Steel" of the FEMM 4.2 magnetics material library (David Meeker, `matlib.dat`, folder
/// "Soft Magnetic Materials" / "Low Carbon Steel"; FEMM is distributed under the Aladdin Free
/// Public License, Version 8). Copied point for point from `bin/matlib.dat` of the FEMM 4.2
/// source mirror `github.com/cenit/FEMM` at commit 544172cc4ebd95ae19f88a30571a2ed346a7260c
/// (FEMM 4.2 30Apr2020), which stores each point as "B H" (T, A/m); identical in that
/// repository's `release/matlib.dat` at 2238f5d35674161f62488afdbf596bd1ca7c1b53 (21Apr2019)
/// and in `mfemm/matlib.dat` of `github.com/Reoptimize-Systems/xfemm` at
/// 96a56fe966de842d1b16e1e8e9e20f0ac407874f. The H values are round oersted (238.7325 A/m =
/// 3 Oe). FEMM gives no measurement source for this table.
pub fn steel_1018_table() -> (Vec<f64>, Vec<f64>) {
    let pts: [(f64, f64); 13] = [
        (0.0, 0.0),
        (238.7325, 0.2503),
        (795.775, 0.925),
        (1591.55, 1.25),
        (2387.325, 1.39),
        (3978.875, 1.525),
        (7957.75, 1.71),
        (15915.5, 1.87),
        (23873.25, 1.955),
        (39788.75, 2.02),
        (79577.5, 2.11),
        (159155.0, 2.225),
        (318310.0, 2.43),
    ];
    pts.iter().copied().unzip()
}

/// The interpolated 1018 curve.
pub fn steel_1018_curve() -> BhCurve {
    let (h, b) = steel_1018_table();
    BhCurve::new_named("steel_1018", h, b).expect("built-in 1018 table is valid")
}

/// "1020 Steel" of the FEMM 4.2 magnetics material library (same file, folder, licence and
/// three agreeing copies as [`steel_1018_table`]: `github.com/cenit/FEMM` `bin/matlib.dat` at
/// 544172cc4ebd95ae19f88a30571a2ed346a7260c, "B H" per line). 38 points, H log-spaced at ten
/// per decade from 1 Oe (79.577472 A/m) to 3981 Oe. FEMM gives no measurement source.
pub fn steel_1020_table() -> (Vec<f64>, Vec<f64>) {
    let pts: [(f64, f64); 38] = [
        (0.0, 0.0),
        (79.577472, 0.166252),
        (100.182101, 0.208725),
        (126.121793, 0.261635),
        (158.77793, 0.327146),
        (199.889571, 0.407495),
        (251.646061, 0.504604),
        (316.80362, 0.619366),
        (398.832128, 0.750502),
        (502.099901, 0.893195),
        (632.106325, 1.038258),
        (795.774715, 1.173276),
        (1001.821011, 1.286731),
        (1261.217929, 1.373533),
        (1587.779301, 1.437658),
        (1998.89571, 1.489189),
        (2516.460605, 1.538344),
        (3168.036204, 1.591321),
        (3988.321282, 1.649723),
        (5020.999013, 1.711927),
        (6321.06325, 1.774712),
        (7957.747155, 1.834976),
        (10018.210114, 1.891442),
        (12612.179293, 1.945262),
        (15877.79301, 1.998705),
        (19988.957103, 2.052852),
        (25164.606052, 2.106184),
        (31680.362037, 2.155149),
        (39883.212823, 2.196375),
        (50209.990127, 2.229008),
        (63210.632497, 2.25545),
        (79577.471546, 2.280053),
        (100182.101136, 2.307136),
        (126121.792926, 2.339975),
        (158777.930096, 2.381044),
        (199889.57103, 2.432708),
        (251646.060522, 2.497748),
        (316803.62037, 2.579627),
    ];
    pts.iter().copied().unzip()
}

/// The interpolated 1020 curve.
pub fn steel_1020_curve() -> BhCurve {
    let (h, b) = steel_1020_table();
    BhCurve::new_named("steel_1020", h, b).expect("built-in 1020 table is valid")
}

fn reference_curve(name: &str) -> BhCurve {
    let (h, b) = reference_steel_table();
    BhCurve::new_named(name, h, b).expect("built-in reference table is valid")
}

fn nonmagnetic(name: &str) -> Material {
    Material {
        name: name.into(),
        magnetic: MagneticLaw::Linear { mu_r: 1.0 },
        density: 0.0,
        youngs_modulus: 0.0,
        poisson: 0.0,
        yield_strength: 0.0,
        fatigue_strength: 0.0,
        resistivity: 0.0,
        source: String::new(),
    }
}

/// Electrical resistivity of AISI 1010, annealed, 0 C: 1.43e-5 ohm cm (MatWeb's AISI 1010
/// data sheet, from the ASM handbooks; the same 1.43e-7 ohm m in matmake.com's 1010 table and
/// 12 % IACS in makeitfrom.com's), ohm m.
pub const RESISTIVITY_1010_OHM_M: f64 = 1.43e-7;
/// Electrical resistivity of AISI 1018, annealed, 0 C: 1.59e-5 ohm cm (MatWeb's AISI 1018 data
/// sheet; 2.19e-5 at 100 C), ohm m. JIS S15C (~AISI 1015) lies between 1010 and 1018; the
/// library gives S15C, 1020 and the reference steel this value (the upper end: less eddy
/// current; at 20 C the resistivity is ~8 % higher than at 0 C by the 0-100 C slope).
pub const RESISTIVITY_1018_OHM_M: f64 = 1.59e-7;

/// Low-carbon steel mechanics (typical handbook values for AISI 1010-1018 / JIS S15C).
fn steel(name: &str, curve: BhCurve, source: &str, resistivity: f64) -> Material {
    Material {
        magnetic: MagneticLaw::Nonlinear(curve),
        density: 7870.0,
        youngs_modulus: 205e9,
        poisson: 0.29,
        // JIS G4051 S15C (normalised) minimum yield point 235 MPa.
        yield_strength: 235e6,
        fatigue_strength: 0.0,
        resistivity,
        source: source.into(),
        ..nonmagnetic(name)
    }
}

/// Builds the built-in library.
pub fn builtin() -> MaterialLibrary {
    let mut lib = MaterialLibrary::default();
    insert_nonmagnetic(&mut lib);
    insert_steels(&mut lib);
    lib
}

/// Air, copper, aluminium and the spring's phosphor bronze.
fn insert_nonmagnetic(lib: &mut MaterialLibrary) {
    lib.insert(Material {
        density: 1.204,
        source: "dry air at 20 C, 1 atm; mu_r = 1".into(),
        ..nonmagnetic("air")
    });
    lib.insert(Material {
        density: 8960.0,
        youngs_modulus: 117e9,
        poisson: 0.34,
        yield_strength: 70e6,
        resistivity: 1.7241e-8,
        source: "annealed copper: IACS resistivity 1.7241e-8 ohm m; typical E, nu, yield".into(),
        ..nonmagnetic("copper")
    });
    lib.insert(Material {
        density: 2640.0,
        youngs_modulus: 71e9,
        poisson: 0.33,
        yield_strength: 145e6,
        resistivity: 5.9e-8,
        source: "A5056-class aluminium (annealed), typical handbook values; E 71 GPa, nu 0.33 \
                 (ENGINEERING-NOTES)"
            .into(),
        ..nonmagnetic("aluminium")
    });
    lib.insert(Material {
        density: 8800.0,
        youngs_modulus: 110e9,
        poisson: 0.33,
        yield_strength: 586e6,
        fatigue_strength: 150e6,
        resistivity: 1.33e-7,
        source: "phosphor bronze C5191P-H, JIS H3110: tensile 590-685 MPa, E 105-115 GPa (110 \
                 nominal), nu 0.33; yield and fatigue not published for this grade: proxies \
                 C51900 H04 yield 586 MPa and C51000 fatigue 150 MPa (low end); resistivity \
                 ~13 % IACS"
            .into(),
        ..nonmagnetic("C5191P-H")
    });
}

/// The steels: the reference table, FEMM's 1010, 1018 and 1020, and S15C.
fn insert_steels(lib: &mut MaterialLibrary) {
    lib.insert(steel(
        "steel_reference",
        reference_curve("steel_reference"),
        "B-H table of the reference actuator (geometries/reference.toml, the project's verification \
         geometry); monotone cubic H(B), mu0 tail; \
         resistivity 1.59e-7 ohm m (AISI 1018, MatWeb, 0 C)",
        RESISTIVITY_1018_OHM_M,
    ));
    lib.insert(steel(
        "steel_1010",
        steel_1010_curve(),
        "\"1010 Steel\" of the FEMM 4.2 material library (matlib.dat, D. Meeker, Aladdin Free \
         Public License; copy github.com/cenit/FEMM bin/matlib.dat @ 544172cc); monotone cubic \
         H(B), mu0 tail; resistivity 1.43e-7 ohm m (AISI 1010, MatWeb, 0 C)",
        RESISTIVITY_1010_OHM_M,
    ));
    lib.insert(steel(
        "steel_1018",
        steel_1018_curve(),
        "\"1018 Steel\" of the FEMM 4.2 material library (matlib.dat, D. Meeker, Aladdin Free \
         Public License; copy github.com/cenit/FEMM bin/matlib.dat @ 544172cc); monotone cubic \
         H(B), mu0 tail; resistivity 1.59e-7 ohm m (AISI 1018, MatWeb, 0 C)",
        RESISTIVITY_1018_OHM_M,
    ));
    lib.insert(steel(
        "steel_1020",
        steel_1020_curve(),
        "\"1020 Steel\" of the FEMM 4.2 material library (matlib.dat, D. Meeker, Aladdin Free \
         Public License; copy github.com/cenit/FEMM bin/matlib.dat @ 544172cc); monotone cubic \
         H(B), mu0 tail; resistivity taken as AISI 1018's 1.59e-7 ohm m (MatWeb, 0 C)",
        RESISTIVITY_1018_OHM_M,
    ));
    lib.insert(steel(
        "S15C",
        reference_curve("S15C"),
        "ASSUMPTION: JIS S15C (~AISI 1015, 0.13-0.18 % C) has no published B-H curve we could \
         find; this entry uses the reference steel table. Its carbon neighbours in the FEMM 4.2 \
         library, steel_1010 and steel_1018 (with steel_1020), bracket it at H = 100, 1000 and \
         4000 A/m but not at 170-660 A/m, where the reference is more permeable than all three \
         (0.85 T vs 0.73 T for 1010 and 0.32 T for 1018 at 300 A/m); resistivity \
         1.59e-7 ohm m (AISI 1018, MatWeb, 0 C; S15C ~1015 lies between 1010's 1.43e-7 and \
         1018's)",
        RESISTIVITY_1018_OHM_M,
    ));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_library_has_every_documented_material() {
        let lib = builtin();
        for name in [
            "air",
            "copper",
            "aluminium",
            "C5191P-H",
            "steel_reference",
            "steel_1010",
            "steel_1018",
            "steel_1020",
            "S15C",
        ] {
            let m = lib.get(name).unwrap();
            assert!(!m.source.is_empty(), "{name} has no source");
        }
        let pb = lib.get("C5191P-H").unwrap();
        assert_eq!(pb.youngs_modulus, 110e9);
        assert_eq!(pb.poisson, 0.33);
        assert!(lib.get("unobtainium").is_err());
    }

    #[test]
    fn steel_1010_is_softer_than_reference_at_300_a_per_m() {
        let r = reference_curve("r");
        let s = steel_1010_curve();
        let (br, bs) = (r.b_of_h(300.0), s.b_of_h(300.0));
        assert!((br - 0.85).abs() < 1e-9);
        // FEMM 4.2: 0.6319 T at 251.6 A/m, 0.7678 T at 316.8 A/m.
        assert!(bs > 0.6319 && bs < 0.7678, "{bs}");
    }

    /// (H, B) columns of a B-H table.
    type Table = (Vec<f64>, Vec<f64>);

    /// The FEMM low-carbon steel tables: (name, table, curve, number of points in `matlib.dat`).
    fn femm_steels() -> Vec<(&'static str, Table, BhCurve, usize)> {
        vec![
            ("1010", steel_1010_table(), steel_1010_curve(), 38),
            ("1018", steel_1018_table(), steel_1018_curve(), 13),
            ("1020", steel_1020_table(), steel_1020_curve(), 38),
        ]
    }

    #[test]
    fn femm_steel_tables_build_monotone_curves_through_their_points() {
        for (name, (h, b), c, n) in femm_steels() {
            assert_eq!(h.len(), n, "{name}: point count");
            assert_eq!((h[0], b[0]), (0.0, 0.0), "{name}: starts at the origin");
            for (&hi, &bi) in h.iter().zip(&b) {
                assert!((c.b_of_h(hi) - bi).abs() <= 1e-9, "{name}: B({hi}) != {bi}");
                assert!(
                    (c.h_of_b(bi) - hi).abs() <= 1e-9 * hi.max(1.0),
                    "{name}: H({bi}) != {hi}"
                );
            }
            let bmax = 1.3 * b[b.len() - 1];
            let bs: Vec<f64> = (0..=4000).map(|k| bmax * k as f64 / 4000.0).collect();
            for w in bs.windows(2) {
                assert!(
                    c.h_of_b(w[1]) > c.h_of_b(w[0]),
                    "{name}: H not increasing at {}",
                    w[1]
                );
            }
            for &bk in &bs {
                assert!(c.dh_db(bk) > 0.0, "{name}: dH/dB <= 0 at B = {bk}");
            }
        }
    }

    /// The S15C bracket, stated as it is: the reference table (used for S15C) against the FEMM
    /// 4.2 low-carbon steels. Inside the 1018..1010 range at 100 and 1000 A/m and inside the
    /// 1018..1020 range at 4000 A/m; above every FEMM curve at 300 A/m (16 % above 1010).
    #[test]
    fn s15c_reference_curve_against_the_femm_low_carbon_steels() {
        let r = reference_curve("r");
        let (s1010, s1018, s1020) = (steel_1010_curve(), steel_1018_curve(), steel_1020_curve());
        let b = |c: &BhCurve, h: f64| c.b_of_h(h);
        // 100 A/m: 1018 (0.102 T) < reference (0.200 T) < 1010 (0.265 T).
        assert!(b(&s1018, 100.0) < b(&r, 100.0) && b(&r, 100.0) < b(&s1010, 100.0));
        // 1000 A/m: 1018 (1.044) < 1020 (1.286) < reference (1.370) < 1010 (1.422).
        assert!(b(&s1018, 1000.0) < b(&s1020, 1000.0));
        assert!(b(&s1020, 1000.0) < b(&r, 1000.0) && b(&r, 1000.0) < b(&s1010, 1000.0));
        // 4000 A/m: 1018 (1.526) < 1010 (1.639) < reference (1.650) <= 1020 (1.6505).
        assert!(b(&s1018, 4000.0) < b(&s1010, 4000.0) && b(&s1010, 4000.0) < b(&r, 4000.0));
        assert!(b(&r, 4000.0) <= b(&s1020, 4000.0));
        // 300 A/m: NOT bracketed. Reference 0.85 T above 1010 0.734, 1020 0.591, 1018 0.324.
        let (r300, m300) = (b(&r, 300.0), b(&s1010, 300.0));
        assert!(m300 > b(&s1020, 300.0) && b(&s1020, 300.0) > b(&s1018, 300.0));
        assert!(r300 / m300 > 1.15 && r300 / m300 < 1.17, "{}", r300 / m300);
    }
}
