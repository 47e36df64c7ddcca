//! Geometry-level entry points: one solve at a gap and current, and the gap x current sweep
//! (parallel over gaps, each gap's currents continued from the previous solution), with the
//! conversion into the [`MagneticMap`] the mechanics stage reads.

use rayon::prelude::*;
use serde::Serialize;

use super::engine::{CoilSpec, Engine, MagneticModel, Solution, SolveReport};
use super::newton::NewtonSettings;
use super::system::OuterCondition;
use super::FemError;
use crate::geometry::Geometry;
use crate::materials::MagneticLaw;
use crate::mechanics::MagneticMap;
use crate::mesh::{self, Mesh, MorphableMesh, Order};

/// Which far-field condition to use.
/// Serialised as the `--outer` flag spells it: `file`, `dirichlet`, `asymptotic`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OuterChoice {
    /// As the geometry file's `[outer] kind` says ("dirichlet" or "asymptotic").
    #[serde(rename = "file", alias = "FromGeometry")]
    FromGeometry,
    /// A_phi = 0 on the outer boundary.
    #[serde(alias = "Dirichlet")]
    Dirichlet,
    /// Dipole asymptotic (Robin) condition about the middle of the z-range of the non-air cells.
    #[serde(alias = "Asymptotic")]
    Asymptotic,
}

/// Solver settings with documented defaults.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct FemSettings {
    /// Element order (default quadratic).
    pub order: Order,
    /// Factor on all mesh sizes of the geometry file (default 1; < 1 refines).
    pub mesh_scale: crate::geometry::MeshScale,
    /// Newton tolerances and limits.
    pub newton: NewtonSettings,
    /// Far-field condition (default: from the geometry file).
    pub outer: OuterChoice,
}

impl Default for FemSettings {
    fn default() -> Self {
        FemSettings {
            order: Order::Quadratic,
            mesh_scale: crate::geometry::MeshScale::ONE,
            newton: NewtonSettings::default(),
            outer: OuterChoice::FromGeometry,
        }
    }
}

/// A solve together with its mesh (for pictures and VTK export).
#[derive(Debug, Clone)]
pub struct Solved {
    /// The mesh at the solved gap (morphed from the build gap).
    pub mesh: Mesh,
    /// The solve on it: report, A_phi, dA/dI and the refinement indicator.
    pub solution: Solution,
}

/// Builds the morphable mesh of `geom` for `settings`, designed at gap `build_gap_m`.
pub fn build_mesh(
    geom: &Geometry,
    settings: &FemSettings,
    build_gap_m: f64,
) -> Result<MorphableMesh, FemError> {
    let controls = geom.mesh.scaled(settings.mesh_scale);
    Ok(mesh::build_with(
        geom,
        &controls,
        settings.order,
        build_gap_m,
    )?)
}

/// The magnetic model of `geom` on `mesh`: laws by region name ("air" for the surrounding
/// air), coils, and the moving body (moving regions of a magnetic material).
pub fn model_of(geom: &Geometry, mesh: &Mesh) -> Result<MagneticModel, FemError> {
    let mut laws = Vec::new();
    let mut body = Vec::new();
    let mut coils = Vec::new();
    for (i, name) in mesh.region_names.iter().enumerate() {
        match geom.region(name) {
            Some(reg) => {
                let mat = geom.materials.get(&reg.material)?;
                let magnetic = match &mat.magnetic {
                    MagneticLaw::Linear { mu_r } => (mu_r - 1.0).abs() > 1e-12,
                    MagneticLaw::Nonlinear(_) => true,
                };
                laws.push(mat.magnetic.clone());
                body.push(reg.moving && magnetic);
                if let Some(c) = &reg.coil {
                    coils.push(CoilSpec {
                        region: i,
                        turns: c.turns,
                    });
                }
            }
            None if name == "air" => {
                laws.push(MagneticLaw::Linear { mu_r: 1.0 });
                body.push(false);
            }
            None => {
                return Err(FemError::Region {
                    region: name.clone(),
                    problem: "mesh region not found in the geometry".into(),
                })
            }
        }
    }
    // Bad input (exit 2, as a region error): the file has no coil or no plate.
    if coils.is_empty() {
        return Err(FemError::Region {
            region: "(coil)".into(),
            problem: format!(
                "{}: no region carries a coil: give the winding region a coil = {{ turns = N }}",
                geom.source
            ),
        });
    }
    if !body.iter().any(|&b| b) {
        return Err(FemError::Region {
            region: "(plate)".into(),
            problem: format!(
                "{}: no region is both moving (coordinates written with g) and magnetic (a \
                 steel or mu_r != 1): there is no plate for the force to act on",
                geom.source
            ),
        });
    }
    Ok(MagneticModel { laws, coils, body })
}

fn outer_condition(
    geom: &Geometry,
    mesh: &Mesh,
    choice: OuterChoice,
) -> Result<OuterCondition, FemError> {
    let asymptotic = match choice {
        OuterChoice::Dirichlet => false,
        OuterChoice::Asymptotic => true,
        OuterChoice::FromGeometry => geom.outer.kind == crate::geometry::OuterKind::Asymptotic,
    };
    if !asymptotic {
        return Ok(OuterCondition::Dirichlet);
    }
    // centre of the device: middle of the z-range of the non-air cells
    let air = mesh.region_names.iter().position(|n| n == "air");
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (c, t) in mesh.triangles.iter().enumerate() {
        if Some(mesh.cell_region[c]) != air {
            for &v in t {
                lo = lo.min(mesh.points[v][1]);
                hi = hi.max(mesh.points[v][1]);
            }
        }
    }
    let zc = if lo.is_finite() { 0.5 * (lo + hi) } else { 0.0 };
    Ok(OuterCondition::Asymptotic { center_z_m: zc })
}

/// Sets up the engine (numbering, symbolic factorization) for a morphable mesh.
pub fn engine_for(
    geom: &Geometry,
    morph: &MorphableMesh,
    settings: &FemSettings,
) -> Result<Engine, FemError> {
    let model = model_of(geom, &morph.base)?;
    let outer = outer_condition(geom, &morph.base, settings.outer)?;
    let newton = match geom.mesh.target_error {
        Some(t) => settings.newton.for_target(t),
        None => settings.newton,
    };
    let mut engine = Engine::new(&morph.base, model, outer, newton)?;
    engine.set_region_materials(
        morph
            .base
            .region_names
            .iter()
            .map(|n| {
                geom.region(n)
                    .map_or_else(|| n.clone(), |r| r.material.clone())
            })
            .collect(),
    );
    Ok(engine)
}

/// Largest |current| of a solve, A.
pub const MAX_CURRENT_A: f64 = 1e4;

fn check_current(i: f64) -> Result<(), FemError> {
    if !i.is_finite() || i.abs() > MAX_CURRENT_A {
        return Err(FemError::out_of_range(
            "current",
            i,
            "A",
            super::Requirement::FiniteUpTo(MAX_CURRENT_A),
        ));
    }
    Ok(())
}

/// One nonlinear solve of `geom` at gap `gap_m` (m) and current `current_a` (A), on a mesh
/// built at that gap.
pub fn solve(
    geom: &Geometry,
    settings: &FemSettings,
    gap_m: f64,
    current_a: f64,
) -> Result<Solved, FemError> {
    check_current(current_a)?;
    Problem::for_range(geom, settings, &[gap_m], &[current_a])?.solve(gap_m, current_a)
}

/// A gap x current sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepResult {
    /// Gaps, m, increasing.
    pub gaps_m: Vec<f64>,
    /// Currents, A, increasing.
    pub currents_a: Vec<f64>,
    /// Row-major `points[ig * currents.len() + ic]`.
    pub points: Vec<SolveReport>,
    /// Nodes of the mesh the sweep ran on (after adaptation, when there was one).
    pub nodes: usize,
    /// Mesh adaptation to `mesh.target_error` per refinement: (nodes, worst estimated
    /// |force| and |flux linkage| relative error); empty when the file's sizes were used.
    /// Serialised as objects ([`serialize_adaptation`]).
    #[serde(serialize_with = "serialize_adaptation")]
    pub adaptation: AdaptHistory,
    /// Element order of the sweep.
    pub order: Order,
    /// Wall time of the sweep, s.
    pub elapsed_s: f64,
}

impl SweepResult {
    /// The report at gap index `ig` and current index `ic`. Both must be in range: only the flat
    /// index `ig * currents + ic` is bounds-checked (it panics past the end).
    pub fn at(&self, ig: usize, ic: usize) -> &SolveReport {
        &self.points[ig * self.currents_a.len() + ic]
    }

    /// The force and flux linkage tables for the mechanics stage; a zero-current column
    /// (force and flux linkage 0, exact without permanent magnets) is added when the sweep has
    /// none, and negative currents are dropped (the force is even in I).
    pub fn magnetic_map(&self) -> MagneticMap {
        let cols: Vec<usize> = (0..self.currents_a.len())
            .filter(|&c| self.currents_a[c] > 0.0)
            .collect();
        let mut currents = vec![0.0];
        currents.extend(cols.iter().map(|&c| self.currents_a[c]));
        let mut force = Vec::new();
        let mut flux = Vec::new();
        for ig in 0..self.gaps_m.len() {
            force.push(0.0);
            flux.push(0.0);
            for &c in &cols {
                force.push(self.at(ig, c).force_n);
                flux.push(self.at(ig, c).flux_linkage_wb);
            }
        }
        MagneticMap {
            gaps_m: self.gaps_m.clone(),
            currents_a: currents,
            force_n: force,
            flux_linkage_wb: flux,
        }
    }
}

fn sorted_unique(v: &[f64], what: &str) -> Result<Vec<f64>, FemError> {
    if v.is_empty() || v.iter().any(|x| !x.is_finite()) {
        return Err(FemError::NonFiniteList {
            what: what.to_string(),
            values: v.to_vec(),
        });
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.dedup();
    Ok(s)
}

/// Sweeps `gaps_m` x `currents_a` on one mesh topology built at the smallest gap and morphed
/// (see [`Problem::sweep`]).
pub fn sweep(
    geom: &Geometry,
    settings: &FemSettings,
    gaps_m: &[f64],
    currents_a: &[f64],
) -> Result<SweepResult, FemError> {
    let gaps = sorted_unique(gaps_m, "gaps")?;
    for &i in &sorted_unique(currents_a, "currents")? {
        check_current(i)?;
    }
    Problem::for_range(geom, settings, &gaps, currents_a)?.sweep(&gaps, currents_a)
}

/// One magnetic problem: the morphable mesh (one topology for every gap of the geometry's
/// range), the engine on it (numbering, model, one symbolic factorization) and the settings.
/// A design builds one and uses it for the sweep, the operating point, the field picture and
/// the mesh-quality report, so all of them are computed on the same mesh.
pub struct Problem {
    /// The mesh, built once and morphed to each gap.
    pub morph: MorphableMesh,
    /// Numbering, model and symbolic factorization on the mesh's topology.
    pub engine: Engine,
    /// The settings it was built with (order, mesh scale, Newton, far field).
    pub settings: FemSettings,
    /// Per refinement of the mesh adaptation that built it (empty: the file's sizes).
    pub adaptation: AdaptHistory,
    /// The adaptation's converged fields on this mesh (empty without adaptation): Newton
    /// starts for solves at exactly these (gap, current) pairs.
    pub warm: Vec<WarmStart>,
}

/// A converged field at one (gap, current) pair of a [`Problem`]'s mesh, kept as a Newton start.
#[derive(Debug, Clone)]
pub struct WarmStart {
    /// Gap, m.
    pub gap_m: f64,
    /// Current, A.
    pub current_a: f64,
    /// Nodal A_phi on the mesh morphed to `gap_m`.
    pub a_phi: Vec<f64>,
}

impl Problem {
    /// Meshes `geom` at build gap `build_gap_m` (the gap the element sizes in the gap are
    /// designed for: take the smallest gap the problem will be solved at) and sets up the engine.
    pub fn new(
        geom: &Geometry,
        settings: &FemSettings,
        build_gap_m: f64,
    ) -> Result<Problem, FemError> {
        let morph = build_mesh(geom, settings, build_gap_m)?;
        let engine = engine_for(geom, &morph, settings)?;
        Ok(Problem {
            morph,
            engine,
            settings: settings.clone(),
            adaptation: Vec::new(),
            warm: Vec::new(),
        })
    }

    /// Adapts the mesh to `target` (relative error of force and flux linkage, as estimated by
    /// [`super::estimate`]) for every gap of `gaps_m` at current `current_a`: see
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

    /// Adapts the mesh to `target` (relative error of force and flux linkage, as estimated by
    /// [`super::estimate`]) for every pair of `gaps_m` x `currents_a`: solve each pair on the
    /// one morphable mesh (in parallel), mark the cells carrying the largest share of the
    /// estimated error at any of them (Doerfler marking, [`DOERFLER_THETA`], union over the pairs),
    /// refine conformingly, repeat (at most `max_steps` refinements; [`FemError::TargetNotReached`] when they are not enough). The mesh keeps one
    /// topology for the whole gap range: refine where any gap needs it, then morph. Returns the
    /// problem and, per step, (nodes, worst estimated |force| and |flux linkage| relative error).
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
        let mut p = Problem::new(geom, settings, gaps[0])?;
        // the passes only estimate and mark: Newton stops at a looser share of the target than
        // for the solves reported on the returned mesh
        let reported = p.engine.newton;
        let pass = reported.stopping_at(super::newton::ADAPTATION_SHARE * target);
        p.engine.newton = pass;
        let mut history = Vec::new();
        // Per gap: the mesh at that gap and the field at every current of the last refinement.
        let mut previous: Vec<Option<(Mesh, Vec<Vec<f64>>)>> = vec![None; gaps.len()];
        for step in 0..=max_steps {
            let mut marked = vec![false; p.morph.base.triangles.len()];
            let (mut worst_f, mut worst_l) = (0.0f64, 0.0f64);
            // The gaps in parallel; marking is a union and the worst a maximum, so the mesh
            // does not depend on the thread count. Each current starts from its own solution
            // on the previous mesh, prolongated (exact for the element order): a few Newton
            // steps, against 6-9 from the continuation predictor across a wide current step.
            type Seen = (super::estimate::Estimate, Vec<f64>, Vec<f64>);
            let solved: Vec<Result<(Mesh, Vec<Seen>), FemError>> = gaps
                .par_iter()
                .zip(&previous)
                .map(|(&g, prev)| {
                    let mesh = p.morph.at_gap(g)?;
                    let prolongated: Vec<Option<Vec<f64>>> = match prev {
                        Some((m, fields)) => fields
                            .iter()
                            .map(|a| super::probe::prolongate(m, a, &mesh))
                            .collect(),
                        None => Vec::new(),
                    };
                    let starts: Vec<Option<&[f64]>> =
                        prolongated.iter().map(Option::as_deref).collect();
                    let seen = p.solve_continued(g, &currents, &starts, |s| {
                        (s.report.estimated_error, s.cell_indicator, s.a_phi)
                    })?;
                    Ok((mesh, seen))
                })
                .collect();
            previous.clear();
            for r in solved {
                let (mesh, seen) = r?;
                let mut fields = Vec::with_capacity(seen.len());
                for (e, indicator, a) in seen {
                    worst_f = worst_f.max(e.force_rel.abs());
                    worst_l = worst_l.max(e.flux_linkage_rel.abs());
                    doerfler_mark(&indicator, DOERFLER_THETA, &mut marked);
                    fields.push(a);
                }
                previous.push(Some((mesh, fields)));
            }
            history.push((p.nodes(), worst_f, worst_l));
            if worst_f <= target && worst_l <= target {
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
            let morph = p.morph.refined(&marked);
            let mut engine = engine_for(geom, &morph, settings)?;
            engine.newton = pass;
            p = Problem {
                morph,
                engine,
                settings: settings.clone(),
                adaptation: Vec::new(),
                warm: Vec::new(),
            };
        }
        p.adaptation = history.clone();
        p.engine.newton = reported;
        // The last pass solved on the mesh returned: its fields start the solves that follow.
        for (&g, prev) in gaps.iter().zip(previous) {
            if let Some((_, fields)) = prev {
                p.warm
                    .extend(currents.iter().zip(fields).map(|(&c, a)| WarmStart {
                        gap_m: g,
                        current_a: c,
                        a_phi: a,
                    }));
            }
        }
        Ok((p, history))
    }

    /// The problem for solves at `gaps_m` x `currents_a`: with `mesh.target_error` set, the
    /// mesh adapted to it ([`Problem::adapted_over`], from the file's sizes as the start mesh,
    /// at the smallest, middle and largest gap of the range and the smallest, median and
    /// largest non-zero |current|, at most
    /// [`MAX_ADAPT_STEPS`] refinements); otherwise the file's sizes built at the smallest gap.
    /// The adaptation history is in [`Problem::adaptation`] (empty without `target_error`).
    pub fn for_range(
        geom: &Geometry,
        settings: &FemSettings,
        gaps_m: &[f64],
        currents_a: &[f64],
    ) -> Result<Problem, FemError> {
        let gaps = sorted_unique(gaps_m, "gaps")?;
        let Some(target) = geom.mesh.target_error else {
            return Problem::new(geom, settings, gaps[0]);
        };
        let mut mags: Vec<f64> = currents_a
            .iter()
            .map(|i| i.abs())
            .filter(|i| *i > 0.0)
            .collect();
        mags.sort_by(f64::total_cmp);
        let Some(&current) = mags.get(mags.len() / 2) else {
            return Problem::new(geom, settings, gaps[0]);
        };
        let picks = [gaps[0], gaps[gaps.len() / 2], gaps[gaps.len() - 1]];
        let at = [mags[0], current, mags[mags.len() - 1]];
        Ok(Problem::adapted_over(geom, settings, &picks, &at, target, MAX_ADAPT_STEPS)?.0)
    }

    /// Mesh nodes (P2: vertices and midpoints).
    pub fn nodes(&self) -> usize {
        self.morph.base.points.len()
    }

    /// Quality report of the mesh morphed to `gap_m`.
    pub fn quality_at(&self, gap_m: f64) -> Result<crate::mesh::MeshQuality, FemError> {
        Ok(self.morph.quality_at(gap_m)?)
    }

    /// One nonlinear solve at gap `gap_m` (morphed) and current `current_a`, from A = 0.
    pub fn solve(&self, gap_m: f64, current_a: f64) -> Result<Solved, FemError> {
        check_current(current_a)?;
        let mesh = self.morph.at_gap(gap_m)?;
        let prep = self.engine.prepare(&mesh)?;
        let mut ls = self.engine.linear_solver();
        let start = self.warm_start(gap_m, current_a);
        let solution = self.engine.solve(&prep, current_a, start, &mut ls)?;
        Ok(Solved { mesh, solution })
    }

    /// The Newton start at (`gap_m`, `current_a`) from [`Problem::warm`]: the adaptation's
    /// field where the pair is bitwise one it solved, else `None`.
    fn warm_start(&self, gap_m: f64, current_a: f64) -> Option<&[f64]> {
        self.warm
            .iter()
            .find(|w| {
                w.gap_m.to_bits() == gap_m.to_bits() && w.current_a.to_bits() == current_a.to_bits()
            })
            .map(|w| w.a_phi.as_slice())
    }

    /// Solves at gap `gap_m` for every current of `currents` (each finite, in any order), in
    /// increasing |I|, each continued from the previous solution (tangent predictor); results
    /// in the order of `currents`, each handed to `keep` as soon as it is computed (so a long
    /// sweep holds one field at a time, not one per current, and copies nothing it keeps).
    ///
    /// `starts`: empty, or one entry per current of `currents`: a start for that current in
    /// place of the continuation predictor (or A = 0 for the first), e.g. its solution on a
    /// coarser mesh prolongated onto this one; `None` entries fall back to continuation.
    pub fn solve_continued<T>(
        &self,
        gap_m: f64,
        currents: &[f64],
        starts: &[Option<&[f64]>],
        mut keep: impl FnMut(Solution) -> T,
    ) -> Result<Vec<T>, FemError> {
        let eng = &self.engine;
        let mesh = self.morph.at_gap(gap_m)?;
        let prep = eng.prepare(&mesh)?;
        let mut ls = eng.linear_solver();
        let mut order: Vec<usize> = (0..currents.len()).collect();
        order.sort_by(|&a, &b| currents[a].abs().total_cmp(&currents[b].abs()));
        let mut out: Vec<Option<T>> = (0..currents.len()).map(|_| None).collect();
        // Continuation: (|I|, A, dA/dI) of the previous point, for +|I| (A_phi is odd in I,
        // dA/dI even); the start is the first-order (tangent) predictor.
        let mut warm: Option<(f64, Vec<f64>, Vec<f64>)> = None;
        for (k, &ic) in order.iter().enumerate() {
            let i = currents[ic];
            let sign = if i < 0.0 { -1.0 } else { 1.0 };
            let given = starts.get(ic).copied().flatten();
            // the next larger |I| with a given start: the predictor interpolates towards it
            let ahead = order[k + 1..].iter().find_map(|&j| {
                let s = starts.get(j).copied().flatten()?;
                (currents[j].abs() > i.abs()).then(|| (currents[j], s))
            });
            // the continuation predictor, only where no start was given
            let predicted: Option<Vec<f64>> = match (&warm, given) {
                (Some((ip, a, d)), None) if i != 0.0 => {
                    let t = i.abs() - ip;
                    Some(match ahead {
                        // A(t) = A0 + t dA/dI + (t/h)^2 (A1 - A0 - h dA/dI): through both
                        // solutions, tangent at the first
                        Some((i1, a1)) => {
                            let s1 = if i1 < 0.0 { -1.0 } else { 1.0 };
                            let h = i1.abs() - ip;
                            let w = (t / h) * (t / h);
                            a.iter()
                                .zip(d)
                                .zip(a1)
                                .map(|((a, d), a1)| sign * (a + t * d + w * (s1 * a1 - a - h * d)))
                                .collect()
                        }
                        _ => a.iter().zip(d).map(|(a, d)| sign * (a + t * d)).collect(),
                    })
                }
                _ => None,
            };
            let mut s = eng.solve(&prep, i, given.or(predicted.as_deref()), &mut ls)?;
            let a_pos = s.a_phi.iter().map(|x| sign * x).collect();
            warm = Some((i.abs(), a_pos, std::mem::take(&mut s.da_di)));
            out[ic] = Some(keep(s));
        }
        Ok(out.into_iter().flatten().collect())
    }

    /// Sweeps `gaps_m` x `currents_a` on this topology: gaps in parallel (rayon), each gap's
    /// currents in increasing |I| continued from the previous solution. The result does not
    /// depend on the number of threads. A progress bar is drawn only when stderr is a terminal.
    pub fn sweep(&self, gaps_m: &[f64], currents_a: &[f64]) -> Result<SweepResult, FemError> {
        let t0 = std::time::Instant::now();
        let gaps = sorted_unique(gaps_m, "gaps")?;
        let currents = sorted_unique(currents_a, "currents")?;
        for &i in &currents {
            check_current(i)?;
        }
        for &g in &gaps {
            self.morph.check_gap(g)?;
        }
        let bar = progress_bar((gaps.len() * currents.len()) as u64);
        let rows: Vec<Result<Vec<SolveReport>, FemError>> = gaps
            .par_iter()
            .map(|&g| {
                let starts: Vec<Option<&[f64]>> =
                    currents.iter().map(|&c| self.warm_start(g, c)).collect();
                self.solve_continued(g, &currents, &starts, |s| {
                    if let Some(b) = &bar {
                        b.inc(1);
                    }
                    s.report
                })
            })
            .collect();
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        let mut points = Vec::with_capacity(gaps.len() * currents.len());
        for r in rows {
            points.extend(r?);
        }
        Ok(SweepResult {
            gaps_m: gaps,
            currents_a: currents,
            points,
            nodes: self.nodes(),
            adaptation: self.adaptation.clone(),
            order: self.settings.order,
            elapsed_s: t0.elapsed().as_secs_f64(),
        })
    }
}

/// Doerfler's bulk parameter: each refinement marks the fewest cells carrying this share of
/// the estimated error.
pub const DOERFLER_THETA: f64 = 0.5;

/// Most refinements of [`Problem::for_range`] (each refines the cells holding half the
/// estimated error, [`DOERFLER_THETA`], and cuts the worst estimate by 1.4-2x: the bundled
/// files' start meshes reach 5e-4 in 8-9; a start 6x coarser still did in 12 and needed 13-14
/// for the flux linkage, so 20 leaves room; `mesh.max_nodes` bounds the cost).
pub const MAX_ADAPT_STEPS: usize = 20;

/// Per refinement step of [`Problem::adapted`]: (nodes, worst estimated |force| and |flux
/// linkage| relative error).
pub type AdaptHistory = Vec<(usize, f64, f64)>;

/// Serialises an [`AdaptHistory`] as one object per refinement, keyed like
/// [`super::estimate::Estimate`]: `{"nodes": 2365, "force_rel": 0.044, "flux_linkage_rel": 0.012}`.
pub fn serialize_adaptation<S: serde::Serializer>(
    history: &AdaptHistory,
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    #[derive(Serialize)]
    struct Step {
        nodes: usize,
        force_rel: f64,
        flux_linkage_rel: f64,
    }
    let mut seq = s.serialize_seq(Some(history.len()))?;
    for &(nodes, force_rel, flux_linkage_rel) in history {
        seq.serialize_element(&Step {
            nodes,
            force_rel,
            flux_linkage_rel,
        })?;
    }
    seq.end()
}

/// Marks (sets `marked[c]`) the fewest cells with the largest indicators whose sum is at least
/// `theta` of the total (Doerfler 1996).
fn doerfler_mark(indicator: &[f64], theta: f64, marked: &mut [bool]) {
    let total: f64 = indicator.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return;
    }
    let mut order: Vec<usize> = (0..indicator.len()).collect();
    order.sort_by(|&a, &b| indicator[b].total_cmp(&indicator[a]).then(a.cmp(&b)));
    let mut s = 0.0;
    for c in order {
        if s >= theta * total {
            break;
        }
        s += indicator[c];
        marked[c] = true;
    }
}

/// Whether [`sweep`] draws its own progress bar on a terminal (a study or Monte Carlo run
/// switches it off while it shows its own "point k of N").
pub static SWEEP_PROGRESS: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(true);

fn progress_bar(n: u64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal()
        || !SWEEP_PROGRESS.load(std::sync::atomic::Ordering::Relaxed)
    {
        return None;
    }
    let b = indicatif::ProgressBar::new(n);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "magnetic sweep: solve {pos} of {len} [{elapsed_precise}, ETA {eta_precise}] {bar:40}",
    ) {
        b.set_style(style);
    }
    Some(b)
}

/// Field data for pictures and VTK export, computed from a solve (vertices and straight
/// triangles; quadratic fields are sampled at the vertices and cell centroids).
#[derive(Debug, Clone, Serialize)]
pub struct FieldData {
    /// Vertex coordinates (r, z), m.
    pub points: Vec<[f64; 2]>,
    /// Vertex indices of each (straight) triangle.
    pub triangles: Vec<[usize; 3]>,
    /// Region index of each triangle (into `region_names`).
    pub cell_region: Vec<usize>,
    /// Region names of the mesh ("air" for the surrounding air).
    pub region_names: Vec<String>,
    /// A_phi at the vertices, Wb/m.
    pub a_phi: Vec<f64>,
    /// Flux through the circle of each vertex, 2 pi r A_phi, Wb (flux lines are its contours).
    pub flux_wb: Vec<f64>,
    /// (B_r, B_z) at the cell centroids, T.
    pub cell_b_t: Vec<[f64; 2]>,
    /// Peak |B| over each cell's quadrature points, T: the samples of the saturation table
    /// (`SolveReport::region_b_max`), so the picture's scale and the table agree.
    pub cell_b_peak_t: Vec<f64>,
    /// Gap of the solve, m.
    pub gap_m: f64,
    /// Coil current of the solve, A.
    pub current_a: f64,
    /// The solved mesh (all nodes; for the Gmsh export and probes).
    #[serde(skip)]
    pub mesh: Mesh,
    /// A_phi at every node of `mesh` (P2: midpoints too), Wb/m.
    #[serde(skip)]
    pub a_nodes: Vec<f64>,
    /// B along lines (the mid-gap line and any line given in the file), filled by the caller
    /// with [`super::probe::probe_line`].
    pub lines: Vec<super::probe::LineProbe>,
}

/// Samples a solve for pictures and VTK export.
pub fn field_data(solved: &Solved) -> FieldData {
    field_data_of(
        &solved.mesh,
        &solved.solution.a_phi,
        solved.solution.report.current_a,
    )
}

/// [`field_data`] of any nodal A_phi on `m` (e.g. a transient's field at one time) driven by
/// `current_a`.
pub fn field_data_of(m: &Mesh, a: &[f64], current_a: f64) -> FieldData {
    let nv = m.vertex_count();
    let cells = (0..m.triangles.len()).map(|c| {
        let t = m.triangles[c];
        let mut nodes = [t[0], t[1], t[2], 0, 0, 0];
        if let Some(mids) = m.midpoints.as_ref().and_then(|x| x.get(c)) {
            nodes[3..].copy_from_slice(mids);
        }
        nodes
    });
    let rule = super::element::stiffness_rule(m.order);
    let (cell_b_t, cell_b_peak_t) = cells
        .map(|nodes| {
            let peak = rule
                .points
                .iter()
                .map(|l| {
                    let b = super::post::b_at(m, &nodes, a, l);
                    (b[0] * b[0] + b[1] * b[1]).sqrt()
                })
                .fold(0.0f64, f64::max);
            (super::post::b_at(m, &nodes, a, &[1.0 / 3.0; 3]), peak)
        })
        .unzip();
    let points: Vec<[f64; 2]> = m.points[..nv].to_vec();
    let a_phi: Vec<f64> = a[..nv].to_vec();
    let flux_wb = points
        .iter()
        .zip(&a_phi)
        .map(|(p, a)| 2.0 * std::f64::consts::PI * p[0] * a)
        .collect();
    FieldData {
        points,
        triangles: m.triangles.clone(),
        cell_region: m.cell_region.clone(),
        region_names: m.region_names.clone(),
        a_phi,
        flux_wb,
        cell_b_t,
        cell_b_peak_t,
        gap_m: m.gap_m,
        current_a,
        mesh: m.clone(),
        a_nodes: a.to_vec(),
        lines: Vec::new(),
    }
}
