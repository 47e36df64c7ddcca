//! Studies split over machines. `stiffact study ... --shard I/N` evaluates the points whose
//! 0-based index k has k mod N = I - 1 (I from 1 to N, so a Slurm job array `--array=1-N`
//! passes `$SLURM_ARRAY_TASK_ID` straight through) and writes them, with their indices, into
//! the usual outputs; `stiffact merge DIR... --out DIR` checks that the shards belong to one
//! study (same input file hash, same grid or tolerance sample, every shard of N present once,
//! every point once) and writes the outputs of the whole study from their points.
//!
//! Whatever the split, the merged outputs are the same bytes as one run's: every point is
//! evaluated from its own copy of the file (a point does not depend on which others run
//! beside it), Monte Carlo sample k is drawn from the seed and k alone, and the points travel
//! through JSON, whose numbers round-trip exactly (serde_json `float_roundtrip`).

use super::point::{PointFailure, StudyPoint, StudyRow};
use serde::{Deserialize, Serialize};

/// Largest number of shards.
pub const MAX_SHARDS: usize = 10_000;

/// The part of a study one run evaluates: shard `index` (1-based) of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1 to `count`.
    pub index: usize,
    /// Number of shards, 1 to [`MAX_SHARDS`].
    pub count: usize,
}

impl Shard {
    /// The whole study.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `I/N` (`--shard`): 1 <= I <= N <= [`MAX_SHARDS`].
    pub fn parse(spec: &str) -> Result<Shard, crate::Error> {
        let bad = |problem: String| crate::Error::Argument {
            arg: "--shard".into(),
            problem,
        };
        let (i, n) = spec
            .split_once('/')
            .ok_or_else(|| bad(format!("'{spec}': give I/N, e.g. 2/8")))?;
        let parse = |s: &str, what: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| bad(format!("'{spec}': {what} '{s}' is not a whole number")))
        };
        let (index, count) = (parse(i, "I")?, parse(n, "N")?);
        if !(1..=MAX_SHARDS).contains(&count) || !(1..=count).contains(&index) {
            return Err(bad(format!(
                "'{spec}': need 1 <= I <= N <= {MAX_SHARDS} (I counts from 1)"
            )));
        }
        Ok(Shard { index, count })
    }

    /// Whether this shard evaluates point `k` (0-based).
    pub fn takes(&self, k: usize) -> bool {
        k % self.count == self.index - 1
    }

    /// `None` for the whole study (what the outputs record), the shard otherwise.
    pub fn recorded(self) -> Option<Shard> {
        (self != Shard::WHOLE).then_some(self)
    }
}

/// What identifies a study besides its points: written at the top of `study.json` and
/// `monte_carlo.json`, compared by `merge`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyHeader {
    /// SHA-256 of the geometry file's bytes, hex.
    pub input_sha256: String,
    /// Points of the whole study (grid points or Monte Carlo samples).
    pub total_points: usize,
    /// The shard these points are (absent: the whole study).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
}

/// Why shards cannot be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// One shard's directory is unreadable or does not belong to the others' study.
    #[error("{dir}: {problem}")]
    Shard {
        /// The shard's directory.
        dir: String,
        /// What is wrong with it.
        problem: String,
    },
    /// The set of shards is wrong as a whole (none given, one missing or given twice).
    #[error("{0}")]
    Set(String),
}

impl From<MergeError> for crate::Error {
    fn from(e: MergeError) -> crate::Error {
        crate::Error::Argument {
            arg: "merge".into(),
            problem: e.to_string(),
        }
    }
}

/// A study point read back from its JSON (`index`, `values`, `status`, `row` or
/// `stage`/`error`), exactly as written.
pub fn point_from_json(v: &serde_json::Value) -> Result<StudyPoint<StudyRow>, String> {
    let index = v["index"]
        .as_u64()
        .ok_or("a point without a whole-number \"index\"")? as usize;
    let values = v["values"]
        .as_array()
        .ok_or(format!("point {index}: no \"values\" array"))?
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::NAN))
        .collect();
    let outcome = match v["status"].as_str() {
        Some("evaluated") => Ok(serde_json::from_value::<StudyRow>(v["row"].clone())
            .map_err(|e| format!("point {index}: row: {e}"))?),
        Some("failed") => Err(PointFailure {
            stage: v["stage"].as_str().unwrap_or_default().to_string(),
            message: v["error"].as_str().unwrap_or_default().to_string(),
        }),
        other => return Err(format!("point {index}: status {other:?}")),
    };
    Ok(StudyPoint {
        index,
        values,
        outcome,
    })
}

/// One shard's record as read from its directory.
pub struct ShardRecord {
    /// The directory (for messages).
    pub dir: String,
    /// The study's header as the shard recorded it.
    pub header: StudyHeader,
    /// Everything of the record but the header and the points (the grid's `vary`, the Monte
    /// Carlo `paths` and `seed`): must be equal across shards.
    pub rest: serde_json::Value,
    /// The shard's points (grid points or Monte Carlo samples), with their global indices.
    pub points: Vec<StudyPoint<StudyRow>>,
}

impl ShardRecord {
    /// Reads `file` (`study.json` or `monte_carlo.json`) of `dir`, whose points are in
    /// `points_key`; `derived` lists keys recomputed at merge (not compared).
    pub fn read(
        dir: &std::path::Path,
        file: &str,
        points_key: &str,
        derived: &[&str],
    ) -> Result<ShardRecord, MergeError> {
        let name = dir.display().to_string();
        let bad = |problem: String| MergeError::Shard {
            dir: name.clone(),
            problem,
        };
        let path = dir.join(file);
        let meta = std::fs::metadata(&path).map_err(|e| bad(format!("{file}: {e}")))?;
        if meta.len() > 256 * 1024 * 1024 {
            return Err(bad(format!("{file}: {} bytes, above 256 MiB", meta.len())));
        }
        let text = std::fs::read_to_string(&path).map_err(|e| bad(format!("{file}: {e}")))?;
        let mut doc: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(&text).map_err(|e| bad(format!("{file}: {e}")))?;
        let header: StudyHeader = serde_json::from_value(serde_json::Value::Object(doc.clone()))
            .map_err(|e| bad(format!("{file}: not a stiffact study record ({e})")))?;
        let points = match doc.remove(points_key) {
            Some(serde_json::Value::Array(a)) => a
                .iter()
                .map(point_from_json)
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| bad(format!("{file}: {e}")))?,
            _ => return Err(bad(format!("{file}: no \"{points_key}\" array"))),
        };
        for k in ["format_version", "input_sha256", "total_points", "shard"]
            .iter()
            .chain(derived)
        {
            doc.remove(*k);
        }
        Ok(ShardRecord {
            dir: name,
            header,
            rest: serde_json::Value::Object(doc),
            points,
        })
    }
}

/// Joins shard records into the whole study's points, in index order, after checking that
/// they are the N shards of one study, each once, covering every point once.
pub fn merge(records: Vec<ShardRecord>) -> Result<Vec<StudyPoint<StudyRow>>, MergeError> {
    let first = records
        .first()
        .ok_or_else(|| MergeError::Set("no shard directories given".into()))?;
    let (sha, total, rest) = (
        first.header.input_sha256.clone(),
        first.header.total_points,
        first.rest.clone(),
    );
    let count = first.header.shard.unwrap_or(Shard::WHOLE).count;
    let mut seen = vec![None::<String>; count];
    for r in &records {
        let bad = |problem: String| MergeError::Shard {
            dir: r.dir.clone(),
            problem,
        };
        if r.header.input_sha256 != sha {
            return Err(bad(format!(
                "input file hash {} differs from {}'s {sha}: shards of different files",
                r.header.input_sha256, first.dir
            )));
        }
        if r.header.total_points != total || r.rest != rest {
            return Err(bad(format!(
                "a different study from {}'s (grid, tolerances, seed or size differ)",
                first.dir
            )));
        }
        let s = r.header.shard.unwrap_or(Shard::WHOLE);
        if s.count != count {
            return Err(bad(format!(
                "shard {}/{} of a {}-way split, but {} is of a {count}-way split",
                s.index, s.count, s.count, first.dir
            )));
        }
        if let Some(other) = &seen[s.index - 1] {
            return Err(bad(format!(
                "shard {}/{count} given twice (also {other})",
                s.index
            )));
        }
        seen[s.index - 1] = Some(r.dir.clone());
        if let Some(p) = r.points.iter().find(|p| !s.takes(p.index)) {
            return Err(bad(format!(
                "point {} does not belong to shard {}/{count}",
                p.index, s.index
            )));
        }
    }
    let missing: Vec<String> = seen
        .iter()
        .enumerate()
        .filter(|(_, d)| d.is_none())
        .map(|(i, _)| format!("{}/{count}", i + 1))
        .collect();
    if !missing.is_empty() {
        return Err(MergeError::Set(format!(
            "shards missing: {}",
            missing.join(", ")
        )));
    }
    let mut points: Vec<StudyPoint<StudyRow>> =
        records.into_iter().flat_map(|r| r.points).collect();
    points.sort_by_key(|p| p.index);
    let ok = points.len() == total && points.iter().enumerate().all(|(k, p)| p.index == k);
    if !ok {
        return Err(MergeError::Set(format!(
            "the shards hold {} points with indices that are not 0 to {} once each",
            points.len(),
            total.saturating_sub(1)
        )));
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_points() {
        let n = 3;
        for k in 0..20 {
            let owners = (1..=n)
                .filter(|&i| Shard { index: i, count: n }.takes(k))
                .count();
            assert_eq!(owners, 1, "point {k}");
        }
        assert!(Shard::WHOLE.takes(17));
    }

    #[test]
    fn shard_specs_out_of_range_are_refused() {
        for bad in ["0/3", "4/3", "1/0", "x/2", "2", "1/10001", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(Shard::parse("2/8").unwrap(), Shard { index: 2, count: 8 });
    }

    fn record(dir: &str, shard: Shard, total: usize) -> ShardRecord {
        ShardRecord {
            dir: dir.into(),
            header: StudyHeader {
                input_sha256: "ab".into(),
                total_points: total,
                shard: shard.recorded(),
            },
            rest: serde_json::json!({"vary": []}),
            points: (0..total)
                .filter(|&k| shard.takes(k))
                .map(|k| StudyPoint {
                    index: k,
                    values: vec![k as f64],
                    outcome: Err(PointFailure {
                        stage: "s".into(),
                        message: "m".into(),
                    }),
                })
                .collect(),
        }
    }

    #[test]
    fn merge_orders_points_and_refuses_missing_or_repeated_shards() {
        let s = |i| Shard { index: i, count: 2 };
        let pts = merge(vec![record("b", s(2), 5), record("a", s(1), 5)]).unwrap();
        assert_eq!(
            pts.iter().map(|p| p.index).collect::<Vec<_>>(),
            vec![0, 1, 2, 3, 4]
        );
        let e = merge(vec![record("a", s(1), 5)]).unwrap_err().to_string();
        assert!(e.contains("missing: 2/2"), "{e}");
        let e = merge(vec![record("a", s(1), 5), record("c", s(1), 5)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("given twice"), "{e}");
        let mut other = record("d", s(2), 5);
        other.header.input_sha256 = "cd".into();
        let e = merge(vec![record("a", s(1), 5), other])
            .unwrap_err()
            .to_string();
        assert!(e.contains("different files"), "{e}");
    }
}
