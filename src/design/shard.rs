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
pub const MAX_SHARDS: usize = crate::limits::flags::SHARDS.max_count();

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

    /// This shard of a study of `n` points: at most `n` shards, since a shard whose index is
    /// above `n` takes no point. `what` names the study in the refusal ("a front of 3 points
    /// (--points)"), `idle` what such a shard would do instead ("evaluate no point").
    pub fn within(self, n: usize, what: &str, idle: &str) -> Result<Shard, crate::Error> {
        if self.count <= n {
            return Ok(self);
        }
        Err(crate::Error::Argument {
            arg: format!("--shard {}/{}", self.index, self.count),
            problem: format!(
                "{what} splits into at most {n} shards: shards {} to {} would {idle}",
                n + 1,
                self.count
            ),
        })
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

/// A point as `study.json` and `monte_carlo.json` hold it.
#[derive(Deserialize)]
struct PointFile {
    index: u64,
    #[serde(deserialize_with = "point_values")]
    values: Vec<f64>,
    status: String,
    #[serde(default)]
    row: Option<StudyRow>,
    #[serde(default)]
    stage: Option<String>,
    #[serde(default)]
    error: Option<String>,
}

impl PointFile {
    fn into_point(self) -> Result<StudyPoint<StudyRow>, String> {
        let index = usize::try_from(self.index)
            .ok()
            .filter(|&i| i < crate::limits::flags::STUDY_POINTS.max_count())
            .ok_or(format!(
                "point index {} is beyond the largest study ({} points)",
                self.index,
                crate::limits::flags::STUDY_POINTS.max_count()
            ))?;
        let outcome = match self.status.as_str() {
            "evaluated" => Ok(self
                .row
                .ok_or(format!("point {index}: evaluated but no \"row\""))?),
            "failed" => Err(PointFailure {
                stage: self.stage.unwrap_or_default(),
                message: self.error.unwrap_or_default(),
            }),
            other => return Err(format!("point {index}: status {other:?}")),
        };
        Ok(StudyPoint {
            index,
            values: self.values,
            outcome,
        })
    }
}

/// The shard of a record as written (checked before use).
#[derive(Deserialize)]
struct ShardFile {
    index: u64,
    count: u64,
}

impl ShardFile {
    /// The shard, `count` within [`crate::limits::flags::SHARDS`] and `1 <= index <= count`.
    fn checked(&self, src: crate::limits::Source) -> Result<Shard, String> {
        let count = src
            .check(
                &crate::limits::flags::SHARDS,
                "shard.count",
                self.count as f64,
            )
            .map_err(|e| e.to_string())? as usize;
        if self.index < 1 || self.index > self.count {
            return Err(format!(
                "shard.index {} is not in 1..={count} (shard I of N counts from 1)",
                self.index
            ));
        }
        Ok(Shard {
            index: self.index as usize,
            count,
        })
    }
}

/// `study.json` or `monte_carlo.json` as `merge` reads it: every field typed, the derived ones
/// (`yield`, `distributions`) and unknown ones skipped without being stored, every list bounded
/// while it is parsed (so a hostile file cannot make the parse hold more than the table's
/// limits allow: [`crate::limits::flags::STUDY_POINTS`], [`crate::limits::files::STUDY_POINT_VALUES`]).
#[derive(Deserialize)]
struct RecordFile {
    #[serde(default)]
    format_version: Option<u64>,
    input_sha256: String,
    total_points: u64,
    #[serde(default)]
    shard: Option<ShardFile>,
    #[serde(default, deserialize_with = "bounded_opt")]
    vary: Option<Vec<crate::design::params::Vary>>,
    #[serde(default)]
    seed: Option<u64>,
    #[serde(default, deserialize_with = "bounded_opt")]
    paths: Option<Vec<String>>,
    #[serde(default, deserialize_with = "bounded_opt")]
    points: Option<Vec<PointFile>>,
    #[serde(default, deserialize_with = "bounded_opt")]
    samples: Option<Vec<PointFile>>,
}

/// A JSON array of at most [`crate::limits::flags::STUDY_POINTS`] elements, refused as soon as it is
/// longer (nothing beyond the limit is stored).
struct Bounded<T>(usize, std::marker::PhantomData<T>);

impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for Bounded<T> {
    type Value = Vec<T>;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "an array of at most {} elements", self.0)
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
        let mut v = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(self.0).min(1024));
        while let Some(x) = seq.next_element()? {
            if v.len() == self.0 {
                return Err(serde::de::Error::custom(format!(
                    "more than {} elements",
                    self.0
                )));
            }
            v.push(x);
        }
        Ok(v)
    }
}

fn bounded_opt<'de, D, T>(d: D) -> Result<Option<Vec<T>>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    let max = crate::limits::flags::STUDY_POINTS.max_count();
    d.deserialize_seq(Bounded(max, std::marker::PhantomData))
        .map(Some)
}

/// A point's values: numbers or `null` (a NaN written by serde_json), at most
/// [`crate::limits::files::STUDY_POINT_VALUES`].
fn point_values<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let max = crate::limits::files::STUDY_POINT_VALUES.max_count();
    let v: Vec<Option<f64>> = d.deserialize_seq(Bounded(max, std::marker::PhantomData))?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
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
    /// `points_key` (`points` or `samples`). The file is parsed into typed records (at most
    /// [`crate::limits::files::STUDY_RECORD_BYTES`]), its header checked before anything is sized
    /// by it: `format_version` equal to `version` (the writer's, as for a Pareto record),
    /// `total_points` within [`crate::limits::flags::STUDY_POINTS`], the shard
    /// `1 <= index <= count <= ` [`MAX_SHARDS`], each point's index below `total_points`.
    pub fn read(
        dir: &std::path::Path,
        (file, points_key): (&str, &str),
        version: u32,
    ) -> Result<ShardRecord, MergeError> {
        let name = dir.display().to_string();
        let bad = |problem: String| MergeError::Shard {
            dir: name.clone(),
            problem: format!("{file}: {problem}"),
        };
        let f = open_capped(
            &dir.join(file),
            file,
            &crate::limits::files::STUDY_RECORD_BYTES,
        )
        .map_err(bad)?;
        Self::parse(
            std::io::BufReader::new(f),
            &name,
            (file, points_key),
            version,
        )
    }

    /// [`ShardRecord::read`] from a reader of the file's bytes (`dir` and `file` name it in
    /// errors); the caller bounds the size.
    pub fn parse(
        reader: impl std::io::Read,
        dir: &str,
        (file, points_key): (&str, &str),
        version: u32,
    ) -> Result<ShardRecord, MergeError> {
        let name = dir.to_string();
        let bad = |problem: String| MergeError::Shard {
            dir: name.clone(),
            problem: format!("{file}: {problem}"),
        };
        let src = crate::limits::Source::file(file);
        let doc: RecordFile = serde_json::from_reader(reader)
            .map_err(|e| bad(format!("not a stiffact study record ({e})")))?;
        // after the parse (the record is streamed, not read twice): a record of another
        // version with the same keys is refused here, one with other keys by the parse
        check_format_version(doc.format_version, version).map_err(bad)?;
        let total = src
            .check(
                &crate::limits::flags::STUDY_POINTS,
                "total_points",
                doc.total_points as f64,
            )
            .map_err(|e| bad(e.to_string()))? as usize;
        let shard = doc.shard.as_ref().map(|s| s.checked(src)).transpose();
        let shard = shard.map_err(bad)?;
        if doc.input_sha256.len() != 64 || !doc.input_sha256.bytes().all(|b| b.is_ascii_hexdigit())
        {
            return Err(bad("input_sha256 is not a SHA-256 in hex".into()));
        }
        let (raw_points, rest) = match points_key {
            "points" => (
                doc.points,
                serde_json::json!({ "vary": doc.vary.ok_or_else(|| bad("no \"vary\"".into()))? }),
            ),
            _ => (
                doc.samples,
                serde_json::json!({
                    "paths": doc.paths.ok_or_else(|| bad("no \"paths\"".into()))?,
                    "seed": doc.seed.ok_or_else(|| bad("no \"seed\"".into()))?,
                }),
            ),
        };
        let raw_points = raw_points.ok_or_else(|| bad(format!("no \"{points_key}\" array")))?;
        let mut points = Vec::with_capacity(raw_points.len());
        for p in raw_points {
            let p = p.into_point().map_err(bad)?;
            if p.index >= total {
                return Err(bad(format!(
                    "point {} is beyond total_points = {total}",
                    p.index
                )));
            }
            points.push(p);
        }
        Ok(ShardRecord {
            dir: name,
            header: StudyHeader {
                input_sha256: doc.input_sha256,
                total_points: total,
                shard,
            },
            rest,
            points,
        })
    }
}

/// Checks the shard record `r` against the `first` of the set (one file, one study, one
/// split into `count`, each point of `width` values and of this shard) and marks it in `seen`
/// (per shard index, the directory that gave it), refusing a shard given twice.
fn check_record(
    r: &ShardRecord,
    first: &ShardRecord,
    (width, count): (Option<usize>, usize),
    seen: &mut [Option<String>],
) -> Result<(), MergeError> {
    let bad = |problem: String| MergeError::Shard {
        dir: r.dir.clone(),
        problem,
    };
    if r.header.input_sha256 != first.header.input_sha256 {
        return Err(bad(format!(
            "input file hash {} differs from {}'s {}: shards of different files",
            r.header.input_sha256, first.dir, first.header.input_sha256
        )));
    }
    if r.header.total_points != first.header.total_points || r.rest != first.rest {
        return Err(bad(format!(
            "a different study from {}'s (grid, tolerances, seed or size differ)",
            first.dir
        )));
    }
    let s = r.header.shard.unwrap_or(Shard::WHOLE);
    if s.index == 0 || s.index > s.count {
        return Err(bad(format!("shard {}/{} does not exist", s.index, s.count)));
    }
    if let Some(p) = r
        .points
        .iter()
        .find(|p| Some(p.values.len()) != width && width.is_some())
    {
        return Err(bad(format!(
            "point {} has {} values for {} varied paths",
            p.index,
            p.values.len(),
            width.unwrap_or(0)
        )));
    }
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
    Ok(())
}

/// Joins shard records into the whole study's points, in index order, after checking that
/// they are the N shards of one study, each once, covering every point once.
pub fn merge(records: Vec<ShardRecord>) -> Result<Vec<StudyPoint<StudyRow>>, MergeError> {
    let first = records
        .first()
        .ok_or_else(|| MergeError::Set("no shard directories given".into()))?;
    let (total, rest) = (first.header.total_points, first.rest.clone());
    let count = first.header.shard.unwrap_or(Shard::WHOLE).count;
    if count > MAX_SHARDS {
        return Err(MergeError::Shard {
            dir: first.dir.clone(),
            problem: format!("a {count}-way split; at most {MAX_SHARDS} shards"),
        });
    }
    // One value per varied (grid) or toleranced (Monte Carlo) path.
    let width = rest["vary"]
        .as_array()
        .or_else(|| rest["paths"].as_array())
        .map(Vec::len);
    let mut seen = vec![None::<String>; count];
    for r in &records {
        check_record(r, first, (width, count), &mut seen)?;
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

/// A record read back is of the writer's format version `version` (`found`: its
/// `format_version`, `None` when missing); the refusal names what was found.
pub(super) fn check_format_version(found: Option<u64>, version: u32) -> Result<(), String> {
    if found == Some(u64::from(version)) {
        return Ok(());
    }
    Err(format!(
        "format_version {}: this stiffact reads records of format version {version}",
        found.map_or("missing".to_string(), |v| v.to_string())
    ))
}

/// The file `path` (named `name` in messages) opened for reading when its size is within
/// `limit` (a record read back by `merge`: the size is checked before anything is parsed).
pub(super) fn open_capped(
    path: &std::path::Path,
    name: &str,
    limit: &crate::limits::Limit,
) -> Result<std::fs::File, String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    crate::limits::Source::file(name)
        .check(limit, "size", meta.len() as f64)
        .map_err(|e| e.problem)?;
    std::fs::File::open(path).map_err(|e| e.to_string())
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
        let s = Shard { index: 5, count: 6 };
        let e = s.within(2, "a study of 2 points", "idle").unwrap_err();
        let e = e.to_string();
        assert!(
            e.contains("--shard 5/6") && e.contains("at most 2 shards"),
            "{e}"
        );
        assert!(e.contains("shards 3 to 6 would idle"), "{e}");
        assert_eq!(s.within(6, "", "").unwrap(), s);
    }

    fn record(dir: &str, shard: Shard, total: usize) -> ShardRecord {
        ShardRecord {
            dir: dir.into(),
            header: StudyHeader {
                input_sha256: "ab".into(),
                total_points: total,
                shard: shard.recorded(),
            },
            rest: serde_json::json!({"vary": [{"path": "p", "from": 0.0, "to": 1.0, "n": total}]}),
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
