//! Monte Carlo tolerance studies: the file's `[tolerances]` section (serde mirror:
//! [`crate::schema::ToleranceFile`]) names numeric values by dotted path with a distribution,
//! e.g.
//!
//! ```toml
//! [tolerances]
//! "gap.nominal_um" = { distribution = "normal", sigma = 15.0 }
//! "spring.thickness_mm" = { distribution = "uniform", half_width = 0.005 }
//! ```
//!
//! Samples are drawn with a seeded ChaCha8 generator, so a study is reproducible: sample k is
//! the same whatever the thread count.

use super::{params, DesignError};
use crate::schema::{DistributionKind, Named, ToleranceFile};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;
use toml::Table;

/// One toleranced parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "distribution", rename_all = "lowercase")]
pub enum Tolerance {
    /// Normal about the file's value with standard deviation `sigma` (file units).
    Normal {
        /// Dotted path of the value in the file ([`super::params`]).
        path: String,
        /// Standard deviation, in the unit of the file's value.
        sigma: f64,
    },
    /// Uniform on [value - half_width, value + half_width] (file units).
    Uniform {
        /// Dotted path of the value in the file ([`super::params`]).
        path: String,
        /// Half the width of the interval, in the unit of the file's value.
        half_width: f64,
    },
}

impl Tolerance {
    /// Dotted path of the toleranced value.
    pub fn path(&self) -> &str {
        match self {
            Tolerance::Normal { path, .. } | Tolerance::Uniform { path, .. } => path,
        }
    }
}

/// Validates the `[tolerances]` section (empty when absent): every path must name a numeric
/// value of the document `raw`.
pub fn from_section(
    section: Option<&Named<ToleranceFile>>,
    raw: &Table,
    file: &str,
) -> Result<Vec<Tolerance>, DesignError> {
    let bad = |field: &str, problem: &str| DesignError::Parameter {
        file: file.to_string(),
        path: format!("tolerances.{field}"),
        problem: problem.to_string(),
    };
    let mut out = Vec::new();
    for (path, spec) in section.iter().flat_map(|s| s.0.iter()) {
        let num = |key: &str, v: Option<f64>| -> Result<f64, DesignError> {
            let v = v.ok_or_else(|| bad(path, &format!("needs a numeric {key}")))?;
            if !v.is_finite() || v < 0.0 {
                return Err(bad(
                    path,
                    &format!("{key} must be finite and >= 0, got {v}"),
                ));
            }
            Ok(v)
        };
        params::get(raw, path, file)?;
        out.push(match spec.distribution {
            DistributionKind::Normal => Tolerance::Normal {
                path: path.clone(),
                sigma: num("sigma", spec.sigma)?,
            },
            DistributionKind::Uniform => Tolerance::Uniform {
                path: path.clone(),
                half_width: num("half_width", spec.half_width)?,
            },
        });
    }
    Ok(out)
}

/// Draws `n` perturbed copies of `raw` (sample k uses its own stream, seed + k).
pub fn samples(
    raw: &Table,
    tolerances: &[Tolerance],
    n: usize,
    seed: u64,
    file: &str,
) -> Result<Vec<Table>, DesignError> {
    (0..n)
        .map(|k| sample(raw, tolerances, k, seed, file))
        .collect()
}

/// Sample `k` of [`samples`] alone (its stream is seed + k), so a study can draw each sample
/// where it evaluates it and hold only the copies in flight.
pub fn sample(
    raw: &Table,
    tolerances: &[Tolerance],
    k: usize,
    seed: u64,
    file: &str,
) -> Result<Table, DesignError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(k as u64));
    let mut t = raw.clone();
    for tol in tolerances {
        let nominal = params::get(raw, tol.path(), file)?;
        let value = match tol {
            Tolerance::Normal { sigma, .. } => {
                if *sigma == 0.0 {
                    nominal
                } else {
                    let d = Normal::new(nominal, *sigma).map_err(|e| DesignError::Parameter {
                        file: file.to_string(),
                        path: tol.path().to_string(),
                        problem: e.to_string(),
                    })?;
                    d.sample(&mut rng)
                }
            }
            Tolerance::Uniform { half_width, .. } => {
                nominal + half_width * (2.0 * rng.random::<f64>() - 1.0)
            }
        };
        params::set(&mut t, tol.path(), value, file)?;
    }
    Ok(t)
}

/// Summary statistics of a sample.
#[derive(Debug, Clone, Serialize)]
pub struct Distribution1 {
    /// Name of the quantity (e.g. `f1_hz`).
    pub quantity: String,
    /// Sample size.
    pub n: usize,
    /// Sample mean, in the quantity's unit.
    pub mean: f64,
    /// Sample standard deviation (n - 1 in the denominator), in the quantity's unit.
    pub std: f64,
    /// 5 % quantile.
    pub p05: f64,
    /// Median.
    pub p50: f64,
    /// 95 % quantile.
    pub p95: f64,
}

/// Mean, sample standard deviation and 5/50/95 % quantiles (linear interpolation between
/// order statistics). Non-finite values are an error, not silently dropped.
pub fn summarize(quantity: &str, values: &[f64]) -> Result<Distribution1, DesignError> {
    if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
        return Err(DesignError::Stage {
            stage: "tolerance study".into(),
            problem: format!("{quantity}: empty sample or non-finite values"),
        });
    }
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let std = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let mut s = values.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let q = |p: f64| {
        let x = p * (n - 1) as f64;
        let i = x.floor() as usize;
        let j = (i + 1).min(n - 1);
        s[i] + (s[j] - s[i]) * (x - i as f64)
    };
    Ok(Distribution1 {
        quantity: quantity.to_string(),
        n,
        mean,
        std,
        p05: q(0.05),
        p50: q(0.5),
        p95: q(0.95),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::DesignFile;

    fn parse_tolerances(raw: &Table, file: &str) -> Result<Vec<Tolerance>, crate::Error> {
        let doc =
            DesignFile::from_table(raw, file).map_err(crate::geometry::GeometryError::from)?;
        Ok(from_section(doc.tolerances.as_ref(), raw, file)?)
    }

    fn doc() -> Table {
        r#"
            [gap]
            nominal_um = 62.4
            min_um = 10
            max_um = 200
            [tolerances]
            "gap.nominal_um" = { distribution = "normal", sigma = 10.0 }
        "#
        .parse()
        .unwrap()
    }

    #[test]
    fn samples_are_reproducible_and_have_the_stated_spread() {
        let raw = doc();
        let tols = parse_tolerances(&raw, "f").unwrap();
        let a = samples(&raw, &tols, 4000, 7, "f").unwrap();
        let b = samples(&raw, &tols, 4000, 7, "f").unwrap();
        let va: Vec<f64> = a
            .iter()
            .map(|t| params::get(t, "gap.nominal_um", "f").unwrap())
            .collect();
        let vb: Vec<f64> = b
            .iter()
            .map(|t| params::get(t, "gap.nominal_um", "f").unwrap())
            .collect();
        assert_eq!(va, vb);
        let d = summarize("gap", &va).unwrap();
        // Standard error of the mean 10/sqrt(4000) = 0.16; of the std about 0.11.
        assert!((d.mean - 62.4).abs() < 0.6, "{}", d.mean);
        assert!((d.std - 10.0).abs() < 0.45, "{}", d.std);
    }

    #[test]
    fn bad_tolerance_specs_are_errors() {
        let mut raw = doc();
        raw["tolerances"]["gap.nominal_um"]["sigma"] = toml::Value::Float(-1.0);
        assert!(parse_tolerances(&raw, "f").is_err());
        let raw2: Table = "[tolerances]\n\"gap.nothere\" = { sigma = 1.0 }\n"
            .parse()
            .unwrap();
        assert!(parse_tolerances(&raw2, "f").is_err());
        let raw3: Table = "[gap]\nnominal_um = 1\nmin_um = 1\nmax_um = 2\n[tolerances]\n\
                           \"gap.nominal_um\" = { sigma = 1.0, sigmaa = 2.0 }\n"
            .parse()
            .unwrap();
        let e = parse_tolerances(&raw3, "f").unwrap_err().to_string();
        assert!(e.contains("sigmaa"), "{e}");
    }

    #[test]
    fn quantiles_of_a_known_sample() {
        let v: Vec<f64> = (0..=100).map(|i| i as f64).collect();
        let d = summarize("x", &v).unwrap();
        assert_eq!(d.p50, 50.0);
        assert!((d.p05 - 5.0).abs() < 1e-12 && (d.p95 - 95.0).abs() < 1e-12);
        assert!(summarize("x", &[1.0, f64::NAN]).is_err());
    }
}
