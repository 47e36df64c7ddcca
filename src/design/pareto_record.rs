//! The record of a Pareto front (`pareto.json`): what identifies the front besides its points
//! (file hash, request), reading a shard's record back with its checks, and joining the shards
//! of one front ([`merge`]; the method is in [`super::pareto`]).

use serde::{Deserialize, Serialize};

use super::optimum::Request;
use super::pareto::{check_points, mark_dominated, Front, FrontPoint, PointDetail, MAX_POINTS};
use super::shard::{MergeError, Shard, StudyHeader};

/// What identifies a front besides its points: compared across shards by `merge`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrontRequest {
    /// The variables: first path, bounds, the file's value.
    pub variables: Vec<FrontVariable>,
    /// The constraints of every run, by name and source.
    pub constraints: Vec<String>,
    /// Evaluations, rounds and move limit of each run.
    pub max_evaluations: usize,
    /// Rounds of each run.
    pub max_rounds: usize,
    /// Move limit of each run.
    pub move_limit: f64,
}

/// A variable of the front.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrontVariable {
    /// Its paths (the first one's value is the variable).
    pub paths: Vec<String>,
    /// Unit of the value (the file's: `mm` for a region coordinate).
    pub unit: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// The file's value.
    pub file_value: f64,
}

impl FrontRequest {
    /// The request of `req` (its variables' start values the file's).
    pub fn of(req: &Request, file_values: &[f64]) -> FrontRequest {
        FrontRequest {
            variables: req
                .vars
                .iter()
                .zip(file_values)
                .map(|(v, &x)| FrontVariable {
                    paths: v.paths.clone(),
                    unit: super::sensitivities::path_unit(&v.paths[0]),
                    lo: v.lo,
                    hi: v.hi,
                    file_value: x,
                })
                .collect(),
            constraints: req
                .constraints
                .iter()
                .map(|c| format!("{} ({})", c.name(), c.source))
                .collect(),
            max_evaluations: req.max_evaluations,
            max_rounds: req.max_rounds,
            move_limit: req.move_limit,
        }
    }
}

/// `pareto.json`: the header (file hash, N, shard), the request and the front.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FrontRecord<D> {
    /// File hash, points of the whole front, shard.
    #[serde(flatten)]
    pub header: StudyHeader,
    /// The variables and constraints.
    pub request: FrontRequest,
    /// The front.
    pub front: Front<D>,
}

/// One shard's record against the first's (`first_dir`, `first`): the same input, front,
/// anchors and levels, a shard of the same `count`-way split not seen before, holding only its
/// own points. Marks it in `seen`.
fn check_shard<D>(
    dir: &str,
    r: &FrontRecord<D>,
    (first_dir, first): (&str, &FrontRecord<D>),
    count: usize,
    seen: &mut [Option<String>],
) -> Result<(), MergeError> {
    let (a, b) = (first.front.a, first.front.b);
    let bad = |problem: String| MergeError::Shard {
        dir: dir.to_string(),
        problem: format!("pareto.json: {problem}"),
    };
    if r.header.input_sha256 != first.header.input_sha256 {
        return Err(bad(format!(
            "input file hash differs from {first_dir}'s: shards of different files"
        )));
    }
    let same = r.header.total_points == first.header.total_points
        && r.request == first.request
        && r.front.a == a
        && r.front.b == b
        && r.front.n == first.front.n;
    if !same {
        return Err(bad(format!(
            "a different front from {first_dir}'s (quantities, variables, constraints, \
             settings or points differ)"
        )));
    }
    if r.front.anchors != first.front.anchors || r.front.levels != first.front.levels {
        return Err(bad(format!(
            "its anchors or levels differ from {first_dir}'s: the anchors' runs were not \
             reproduced, so the levels between them are not one front's"
        )));
    }
    let s = r.header.shard.unwrap_or(Shard::WHOLE);
    if s.count != count || s.index == 0 || s.index > s.count {
        return Err(bad(format!(
            "shard {}/{} of a {}-way split, but {first_dir} is of a {count}-way split",
            s.index, s.count, s.count
        )));
    }
    if let Some(other) = &seen[s.index - 1] {
        return Err(bad(format!(
            "shard {}/{count} given twice (also {other})",
            s.index
        )));
    }
    seen[s.index - 1] = Some(dir.to_string());
    if let Some(p) = r.front.points.iter().find(|p| !s.takes(p.k)) {
        return Err(bad(format!(
            "point {} does not belong to shard {}/{count}",
            p.k, s.index
        )));
    }
    Ok(())
}

/// Joins shard records of one front into the whole front, after checking that they are the S
/// shards of one front (same file, request, goals, anchors and levels), each once, covering
/// every point once; `dirs` name the records in messages.
pub fn merge<D: Clone>(
    records: Vec<(String, FrontRecord<D>)>,
) -> Result<FrontRecord<D>, MergeError> {
    let Some((first_dir, first)) = records.first().cloned() else {
        return Err(MergeError::Set("no shard directories given".into()));
    };
    let (a, b) = (first.front.a, first.front.b);
    let count = first.header.shard.unwrap_or(Shard::WHOLE).count;
    let mut seen = vec![None::<String>; count];
    for (dir, r) in &records {
        check_shard(dir, r, (&first_dir, &first), count, &mut seen)?;
    }
    let missing: Vec<String> = (0..count)
        .filter(|&i| seen[i].is_none())
        .map(|i| format!("{}/{count}", i + 1))
        .collect();
    if !missing.is_empty() {
        return Err(MergeError::Set(format!(
            "shards missing: {}",
            missing.join(", ")
        )));
    }
    let n = first.front.n;
    let mut points: Vec<FrontPoint<D>> = records
        .into_iter()
        .flat_map(|(_, r)| r.front.points)
        .collect();
    points.sort_by_key(|p| p.k);
    if points.len() != n || points.iter().enumerate().any(|(k, p)| p.k != k) {
        return Err(MergeError::Set(format!(
            "the shards hold {} points with indices that are not 0 to {} once each",
            points.len(),
            n.saturating_sub(1)
        )));
    }
    mark_dominated(&mut points, a, b);
    Ok(FrontRecord {
        header: StudyHeader {
            shard: None,
            ..first.header
        },
        request: first.request,
        front: Front {
            points,
            ..first.front
        },
    })
}

/// Reads `pareto.json` of `dir` (a shard's `--out`), at most
/// [`crate::limits::files::PARETO_RECORD_BYTES`], and checks it before use: `format_version`
/// equal to `version` (the writer's), N within [`check_points`], `total_points` equal to it, the
/// shard `1 <= I <= S <=` [`super::shard::MAX_SHARDS`], N - 2 levels, each point's index below
/// N and one value per variable, and each feasible point feasible by its own numbers
/// ([`check_feasible`]).
pub fn read_record(
    dir: &std::path::Path,
    version: u32,
) -> Result<FrontRecord<PointDetail>, MergeError> {
    let name = dir.display().to_string();
    let bad = |problem: String| MergeError::Shard {
        dir: name.clone(),
        problem: format!("pareto.json: {problem}"),
    };
    let bytes = read_capped(
        &dir.join("pareto.json"),
        "pareto.json",
        &crate::limits::files::PARETO_RECORD_BYTES,
    )
    .map_err(bad)?;
    parse_record(&bytes, &name, version)
}

/// [`read_record`]'s checks of the bytes of a `pareto.json` (`dir` names it in messages).
pub fn parse_record(
    bytes: &[u8],
    dir: &str,
    version: u32,
) -> Result<FrontRecord<PointDetail>, MergeError> {
    let bad = |problem: String| MergeError::Shard {
        dir: dir.to_string(),
        problem: format!("pareto.json: {problem}"),
    };
    #[derive(Deserialize)]
    struct Version {
        format_version: Option<u32>,
    }
    let not_a_record =
        |e: serde_json::Error| bad(format!("not a stiffact Pareto front record ({e})"));
    let v = serde_json::from_slice::<Version>(bytes)
        .map_err(not_a_record)?
        .format_version;
    super::shard::check_format_version(v.map(u64::from), version).map_err(bad)?;
    let r: FrontRecord<PointDetail> = serde_json::from_slice(bytes).map_err(not_a_record)?;
    check_header(&r).map_err(bad)?;
    for p in &r.front.points {
        check_place(&r, p).map_err(bad)?;
        check_feasible(&r, p).map_err(bad)?;
    }
    Ok(r)
}

/// The bytes of `path` (named `name` in messages) when its size is within `limit`.
fn read_capped(
    path: &std::path::Path,
    name: &str,
    limit: &crate::limits::Limit,
) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let mut bytes = Vec::new();
    super::shard::open_capped(path, name, limit)?
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    Ok(bytes)
}

/// N, `total_points`, the shard, the levels and every point's index and width.
fn check_header(r: &FrontRecord<PointDetail>) -> Result<(), String> {
    let n = r.front.n;
    if check_points(n).is_err() || r.header.total_points != n {
        return Err(format!(
            "{n} points (total_points {}): a front has 2 to {MAX_POINTS}",
            r.header.total_points
        ));
    }
    if let Some(s) = r.header.shard {
        if s.count > super::shard::MAX_SHARDS || s.index < 1 || s.index > s.count {
            return Err(format!(
                "shard {}/{} does not exist (1 <= I <= S <= {})",
                s.index,
                s.count,
                super::shard::MAX_SHARDS
            ));
        }
    }
    if r.front.levels.len() != n - 2 {
        return Err(format!("{} levels for {n} points", r.front.levels.len()));
    }
    let width = r.request.variables.len();
    if let Some(p) = r
        .front
        .points
        .iter()
        .find(|p| p.k >= n || p.x.as_ref().is_some_and(|x| x.len() != width))
    {
        return Err(format!(
            "point {} is not one of the {n} points or has not {width} variables",
            p.k
        ));
    }
    Ok(())
}

/// A point is what its index makes it: point 0 the anchor of A and point N-1 that of B (no
/// level, started from the file's values), every other one an epsilon point at its level
/// started from a point before it; its variables within their bounds.
fn check_place(r: &FrontRecord<PointDetail>, p: &FrontPoint<PointDetail>) -> Result<(), String> {
    let (n, k) = (r.front.n, p.k);
    let (role, level, from_ok) = match k {
        0 => ("anchor_a", None, p.start_from.is_none()),
        _ if k + 1 == n => ("anchor_b", None, p.start_from.is_none()),
        _ => (
            "epsilon",
            r.front.levels.get(k - 1).copied(),
            p.start_from.is_some_and(|j| j < k),
        ),
    };
    let bad = |why: String| Err(format!("point {k} of {n} {why}"));
    if p.role != role || p.level != level {
        let shown = |l: Option<f64>| l.map_or("none".into(), crate::format::num);
        return bad(format!(
            "is recorded as {} at level {}, but is the {role} at level {}",
            p.role,
            shown(p.level),
            shown(level)
        ));
    }
    if !from_ok {
        let from = p
            .start_from
            .map_or("the file's values".into(), |j| format!("point {j}"));
        return bad(format!(
            "is recorded as started from {from}: an anchor starts from the file's values, an \
             epsilon point from a point before it"
        ));
    }
    let vars = &r.request.variables;
    for (v, &x) in vars.iter().zip(p.x.iter().flatten()) {
        let slack = 1e-6 * (v.hi - v.lo).abs();
        if !(x >= v.lo - slack && x <= v.hi + slack) {
            return bad(format!(
                "has {} = {} outside its bounds [{}, {}]",
                v.paths.join(","),
                crate::format::num(x),
                crate::format::num(v.lo),
                crate::format::num(v.hi)
            ));
        }
    }
    Ok(())
}

/// A point recorded feasible is feasible by its own numbers: its A and B are the quantities
/// it records, every constraint value g it records is >= 0, and every `--require`-form
/// constraint of the request (`NAME >= V`, `NAME <= V`) holds for its recorded quantity.
pub fn check_feasible(
    r: &FrontRecord<PointDetail>,
    p: &FrontPoint<PointDetail>,
) -> Result<(), String> {
    use super::pareto::Status;
    if p.status != Status::Feasible {
        return Ok(());
    }
    let bad = |why: String| Err(format!("point {} is recorded feasible, but {why}", p.k));
    let Some(d) = &p.detail else {
        return bad("records no quantities".into());
    };
    let q =
        |quantity: super::chain::Quantity| d.quantities.get(quantity.index()).copied().flatten();
    for (goal, v, name) in [(r.front.a, p.a, "A"), (r.front.b, p.b, "B")] {
        if v.is_none() || v != q(goal.quantity) {
            return bad(format!(
                "its {name} ({}) is not the {} it records",
                v.map_or("none".into(), crate::format::num),
                goal.quantity.key()
            ));
        }
    }
    if let Some((k, g)) = d
        .constraints
        .iter()
        .enumerate()
        .find(|(_, g)| !g.is_some_and(|g| g >= 0.0))
    {
        let g = g.map_or("none".to_string(), crate::format::num);
        return bad(format!("its constraint {k} has the value {g} (met: >= 0)"));
    }
    for c in &r.request.constraints {
        let Some((quantity, met)) = required(c) else {
            continue;
        };
        match q(quantity) {
            Some(v) if met(v) => {}
            v => {
                let v = v.map_or("none".to_string(), crate::format::num);
                return bad(format!("{} = {v} does not meet {c}", quantity.key()));
            }
        }
    }
    Ok(())
}

/// A request constraint written `NAME >= V (source)` or `NAME <= V (source)`: its quantity and
/// whether a value meets it (to within 1e-9 of V).
fn required(c: &str) -> Option<(super::chain::Quantity, impl Fn(f64) -> bool)> {
    let head = c.split(" (").next()?;
    let (name, at_least, v) = if let Some((n, v)) = head.split_once(" >= ") {
        (n, true, v)
    } else {
        let (n, v) = head.split_once(" <= ")?;
        (n, false, v)
    };
    let quantity = super::chain::Quantity::parse(name.trim())?;
    let limit: f64 = v.trim().parse().ok()?;
    let tol = 1e-9 * limit.abs().max(1e-30);
    Some((quantity, move |x: f64| {
        if at_least {
            x >= limit - tol
        } else {
            x <= limit + tol
        }
    }))
}

/// The bytes of a point's file `name` (`points/point-K.toml`) in a shard's `dir`, at most
/// [`crate::limits::geometry::GEOMETRY_FILE_BYTES`] (it is a geometry file).
pub fn read_point_file(dir: &std::path::Path, name: &str) -> Result<Vec<u8>, MergeError> {
    let bad = |problem: String| MergeError::Shard {
        dir: dir.display().to_string(),
        problem: format!("{name}: {problem}"),
    };
    read_capped(
        &dir.join(name),
        name,
        &crate::limits::geometry::GEOMETRY_FILE_BYTES,
    )
    .map_err(bad)
}
