//! Mesh adaptation to a tolerance on the error bounds of force and flux linkage, in the four
//! steps of deal.II's step-15 loop:
//!
//! 1. **solve**: every (gap, current) pair on the one morphable mesh (gaps in parallel, each
//!    gap's currents in increasing |I|), each from the previous round's fine solution
//!    injected onto this mesh (nested in it, so the start is exact where the mesh was split);
//! 2. **estimate**: each solve's two-level estimate and bound ([`super::twolevel`],
//!    [`super::estimate::Estimate::two_level`]); the adaptation stops when every bound is
//!    within the tolerance;
//! 3. **mark**: per pair and functional whose bound misses the tolerance, the cells with the
//!    largest shares of the two-level difference, as many as the predicted bound after
//!    splitting them needs to reach [`MARK_AIM`] of the tolerance, at most those holding
//!    [`MARK_MAX_SHARE`] of the shares ([`mark_cells`]); the union over the pairs;
//! 4. **refine**: the marked cells split into four (the cells of the fine level), their
//!    neighbours bisected to keep the mesh conforming ([`crate::mesh::refine::refine_split`]).

use rayon::prelude::*;
use std::collections::HashMap;

use super::engine::Solution;
use super::estimate::BOUND_SAFETY;
use super::problem::{
    check_current, engine_for, sorted_unique, AdaptHistory, FemSettings, Problem, WarmStart,
};
use super::FemError;
use crate::geometry::Geometry;
use crate::mesh::{Mesh, MorphableMesh};

/// The marking aims the predicted bound after a refinement at this share of the tolerance.
pub const MARK_AIM: f64 = 0.5;

/// The share of a cell's two-level difference left after the cell is split into four (the
/// error reduction of one halving: 2^-4 for smooth solutions, 2^(-4/3) = 0.40 at the
/// strongest corner singularity; the prediction takes a value between).
pub const SPLIT_REDUCTION: f64 = 0.3;

/// One solved and estimated pair of a round.
struct Pair {
    gap_index: usize,
    solution: Solution,
}

impl Problem {
    /// Adapts the mesh to `target` at every gap of `gaps_m` at current `current_a`: see
    /// [`Problem::adapted_over`].
    pub fn adapted(
        geom: &Geometry,
        settings: &FemSettings,
        gaps_m: &[f64],
        current_a: f64,
        target: f64,
        max_steps: usize,
    ) -> Result<(Problem, AdaptHistory), FemError> {
        Problem::adapted_over(geom, settings, gaps_m, &[current_a], target, max_steps)
    }

    /// Adapts the mesh until the error bounds of force and flux linkage, relative, are at most
    /// `target` for every pair of `gaps_m` x `currents_a` (see the module docs for the steps; at
    /// most `max_steps` refinements, [`FemError::TargetNotReached`] when they are not enough;
    /// [`FemError::AdaptedMeshTooLarge`] before the mesh passes half of `mesh.max_nodes`). The
    /// mesh keeps one topology for the whole gap range: refine where any gap needs it, then
    /// morph. Returns the problem (bounded, its solves at the pairs kept in
    /// [`Problem::warm`]) and, per step, (nodes, worst relative bounds).
    pub fn adapted_over(
        geom: &Geometry,
        settings: &FemSettings,
        gaps_m: &[f64],
        currents_a: &[f64],
        target: f64,
        max_steps: usize,
    ) -> Result<(Problem, AdaptHistory), FemError> {
        for &c in currents_a {
            check_current(c)?;
        }
        if !(target.is_finite() && target > 0.0 && target < 1.0) {
            return Err(FemError::out_of_range(
                "target error",
                target,
                "",
                super::Requirement::OpenUnitInterval,
            ));
        }
        let gaps = sorted_unique(gaps_m, "gaps")?;
        let currents = sorted_unique(currents_a, "currents")?;
        let mut p =
            Problem::new_for(&start_geometry(geom), settings, gaps[0], gaps.len())?.bounded()?;
        let mut history = Vec::new();
        let mut starts: Vec<Vec<Option<Vec<f64>>>> = vec![Vec::new(); gaps.len()];
        for step in 0..=max_steps {
            let pairs = p.solve_and_estimate(&gaps, &currents, &starts)?;
            let (worst_f, worst_l) = worst_bounds(&pairs);
            history.push((p.nodes(), worst_f, worst_l));
            if worst_f <= target && worst_l <= target {
                p.warm = pairs
                    .into_iter()
                    .map(|q| WarmStart {
                        gap_m: gaps[q.gap_index],
                        current_a: q.solution.report.current_a,
                        solution: q.solution,
                    })
                    .collect();
                break;
            }
            if step == max_steps {
                return Err(FemError::TargetNotReached {
                    target,
                    steps: step,
                    nodes: p.nodes(),
                    force_rel: worst_f,
                    flux_rel: worst_l,
                });
            }
            let max_nodes = geom.mesh.max_nodes;
            if p.nodes() > max_nodes / 2 {
                return Err(FemError::AdaptedMeshTooLarge {
                    target,
                    nodes: p.nodes(),
                    step,
                    force_error: worst_f,
                    flux_error: worst_l,
                    max_nodes,
                });
            }
            let tol = p.engine.newton.error_tol.unwrap_or(0.0)
                * (1.0 + super::twolevel::FINE_NEWTON_FACTOR + 1.0 / BOUND_SAFETY);
            let marked = mark(&pairs, p.engine.topo.cells.len(), target, tol);
            let next = p.refine(geom, settings, &marked)?;
            starts = injected_starts(&p, &next, &pairs, gaps.len(), currents.len())?;
            p = next;
        }
        p.adaptation = history.clone();
        Ok((p, history))
    }

    /// Steps 1 and 2 of a round: every pair solved (from `starts[gap][current]` where given,
    /// else by continuation) and estimated, gaps in parallel (marking is a union and the
    /// stop a maximum, so nothing depends on the thread count).
    fn solve_and_estimate(
        &self,
        gaps: &[f64],
        currents: &[f64],
        starts: &[Vec<Option<Vec<f64>>>],
    ) -> Result<Vec<Pair>, FemError> {
        let given =
            |k: usize| starts[k].len() == currents.len() && starts[k].iter().all(Option::is_some);
        if (0..gaps.len()).all(given) {
            return self.solve_given(gaps, currents, starts);
        }
        let rows: Vec<Result<Vec<Pair>, FemError>> = gaps
            .par_iter()
            .enumerate()
            .map(|(k, &g)| {
                let given: Vec<Option<&[f64]>> = starts[k].iter().map(Option::as_deref).collect();
                self.solve_continued(g, currents, &given, |solution| Pair {
                    gap_index: k,
                    solution,
                })
            })
            .collect();
        let mut pairs = Vec::new();
        for r in rows {
            pairs.extend(r?);
        }
        Ok(pairs)
    }

    /// Steps 1 and 2 when every pair has its start (the rounds after the first): the pairs
    /// are independent, so all of them are solved in parallel (what
    /// [`Problem::solve_continued`] computes for a given start; the same pairs in the same
    /// order, bitwise). Each worker keeps the quadrature data and buffers of the gap it
    /// solved last, so consecutive pairs of one gap prepare it once (the buffers carry no
    /// state from solve to solve).
    fn solve_given(
        &self,
        gaps: &[f64],
        currents: &[f64],
        starts: &[Vec<Option<Vec<f64>>>],
    ) -> Result<Vec<Pair>, FemError> {
        let jobs: Vec<(usize, usize)> = (0..gaps.len())
            .flat_map(|k| (0..currents.len()).map(move |c| (k, c)))
            .collect();
        jobs.par_iter()
            .map_init(
                || None,
                |held: &mut Option<(usize, super::problem::AtGap)>, &(k, c)| {
                    if held.as_ref().is_none_or(|(g, _)| *g != k) {
                        *held = Some((k, self.at_gap(gaps[k])?));
                    }
                    let (_, at) = held.as_mut().expect("just set");
                    let solution = self.solve_point(at, currents[c], starts[k][c].as_deref())?;
                    Ok(Pair {
                        gap_index: k,
                        solution,
                    })
                },
            )
            .collect()
    }

    /// Step 4: the problem on the mesh with the marked cells split (bounded, as this one).
    fn refine(
        &self,
        geom: &Geometry,
        settings: &FemSettings,
        marked: &[bool],
    ) -> Result<Problem, FemError> {
        let morph = self.morph.split(marked);
        let mut engine = engine_for(geom, &morph, settings)?;
        engine.newton = self.engine.newton;
        Problem {
            morph,
            engine,
            settings: settings.clone(),
            adaptation: Vec::new(),
            warm: Vec::new(),
            fine: None,
        }
        .bounded()
    }
}

/// The geometry the adaptation's start mesh is built from: `geom` with its start mesh controls
/// ([`crate::geometry::MeshControls::start`]: the sizes times `start_factor`, 6 for a file
/// without `mesh.target_error`), meshed by the Delaunay mesher where `mesh.method` is `auto`. Its graded triangles and anisotropic gap layers
/// (`crate::mesh::delaunay`) adapt to a tolerance on far fewer nodes than the structured
/// mesher's tensor-product grid, whose fine lines run across the whole domain (reference
/// geometry, 5-current sweep at 10 um, bound 1e-4: 11,677 against 37,158 nodes).
pub fn start_geometry(geom: &Geometry) -> Geometry {
    let mut g = geom.clone();
    g.mesh = g.mesh.start();
    if g.mesh.method == crate::geometry::MeshMethod::Auto {
        g.mesh.method = crate::geometry::MeshMethod::Delaunay;
    }
    g
}

/// The worst relative bounds of force and flux linkage over `pairs`.
fn worst_bounds(pairs: &[Pair]) -> (f64, f64) {
    pairs.iter().fold((0.0f64, 0.0f64), |(f, l), q| {
        let e = &q.solution.report.estimated_error;
        (f.max(e.force_bound_rel), l.max(e.flux_linkage_bound_rel))
    })
}

/// Step 3: the cells to split (see the module docs). For each pair and functional J whose
/// relative bound exceeds `target`: the allowed two-level difference after the refinement is
/// e = (MARK_AIM target / S - tol) |J| (S = [`BOUND_SAFETY`]); with shares s_K of the cells
/// (summing to about D = J_f - J_h) and c = |D| / sum |s_K| the cancellation between them,
/// splitting a set M is predicted to leave |D| - c (1 - kappa) sum over M of |s_K|, kappa =
/// [`SPLIT_REDUCTION`]. Cells are taken in decreasing |s_K| until the prediction is at most
/// e, but no more than the largest ones holding [`MARK_MAX_SHARE`] of sum |s_K| (Doerfler
/// marking where the tolerance is far).
pub fn mark_cells(shares: &[f64], difference: f64, allowed: f64, marked: &mut [bool]) {
    let total: f64 = shares.iter().map(|s| s.abs()).sum();
    if !(total > 0.0 && total.is_finite()) || allowed <= 0.0 {
        return;
    }
    let d = difference.abs().min(total);
    let c = d / total;
    let mut order: Vec<usize> = (0..shares.len()).collect();
    order.sort_by(|&a, &b| shares[b].abs().total_cmp(&shares[a].abs()).then(a.cmp(&b)));
    let (mut left, mut taken) = (d, 0.0);
    for k in order {
        if left <= allowed || taken >= MARK_MAX_SHARE * total {
            break;
        }
        marked[k] = true;
        taken += shares[k].abs();
        left -= c * (1.0 - SPLIT_REDUCTION) * shares[k].abs();
    }
}

/// Most of the cells' shares one refinement splits, for one pair and functional (see
/// [`mark_cells`]).
pub const MARK_MAX_SHARE: f64 = 0.7;

/// [`mark_cells`] for every pair and functional over the tolerance: the union.
fn mark(pairs: &[Pair], n_cells: usize, target: f64, tol: f64) -> Vec<bool> {
    let mut marked = vec![false; n_cells];
    for q in pairs {
        let s = &q.solution;
        let e = &s.report.estimated_error;
        let Some(fine) = &s.fine else { continue };
        for (bound, est, value, shares) in [
            (
                e.force_bound_rel,
                e.force_rel,
                s.report.force_n,
                &fine.force_share,
            ),
            (
                e.flux_linkage_bound_rel,
                e.flux_linkage_rel,
                s.report.flux_linkage_wb,
                &fine.flux_share,
            ),
        ] {
            if bound > target {
                let allowed = (MARK_AIM * target / BOUND_SAFETY - tol) * value.abs();
                mark_cells(shares, est * value.abs(), allowed, &mut marked);
            }
        }
    }
    marked
}

/// For each node of `to`, the node of `from` at the same position (`None` when one is
/// missing): `to` nested in `from` at the same build gap, both from the same coordinates.
fn injection(from: &Mesh, to: &Mesh) -> Option<Vec<usize>> {
    let key = |p: &[f64; 2]| (p[0].to_bits(), p[1].to_bits());
    let at: HashMap<(u64, u64), usize> = from
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| (key(p), i))
        .collect();
    to.points.iter().map(|p| at.get(&key(p)).copied()).collect()
}

/// The next round's starts: each pair's fine solution on `p`'s fine level injected onto
/// `next`'s mesh (nested in it), per gap and current.
fn injected_starts(
    p: &Problem,
    next: &Problem,
    pairs: &[Pair],
    n_gaps: usize,
    n_currents: usize,
) -> Result<Vec<Vec<Option<Vec<f64>>>>, FemError> {
    let fine: &MorphableMesh = match &p.fine {
        Some(f) => &f.morph,
        None => return Ok(vec![Vec::new(); n_gaps]),
    };
    let map = injection(&fine.base, &next.morph.base);
    let mut starts = vec![Vec::with_capacity(n_currents); n_gaps];
    for q in pairs {
        let start = match (&map, &q.solution.fine) {
            (Some(m), Some(f)) => Some(m.iter().map(|&i| f.a_phi[i]).collect()),
            _ => None,
        };
        starts[q.gap_index].push(start);
    }
    Ok(starts)
}
