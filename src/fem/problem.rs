//! The magnetic problem of a geometry ([`Problem`]: its morphable mesh, the engine on it and,
//! when bounded, the fine level) with its settings and entry points: one solve at a gap and
//! current, and the gap x current sweep (parallel over gaps, each gap's currents continued
//! from the previous solution), with the conversion into a plain `MagneticMap` table
//! (`magnetic_map.json`, in `fem::response`) and the field data of a solve for pictures and
//! exports.

use rayon::prelude::*;
use serde::Serialize;

use super::engine::{CoilSpec, Engine, MagneticModel, Prepared, Solution, SolveReport};
use super::newton::NewtonSettings;
use super::system::LinearSolver;
use super::system::OuterCondition;
use super::twolevel::FineLevel;
use super::FemError;
use crate::geometry::Geometry;
use crate::materials::MagneticLaw;
use crate::mesh::{self, Mesh, MorphableMesh, Order};

/// Most refinements of [`Problem::for_range`] (a refinement splits the cells the bound needs,
/// `adapt::mark`; the bundled files reach their tolerance in a few; `mesh.max_nodes` bounds the
/// cost).
pub const MAX_ADAPT_STEPS: usize = 20;

/// Per refinement step of [`Problem::adapted`]: (nodes, worst relative bound of the force and
/// of the flux linkage over the pairs).
pub type AdaptHistory = Vec<(usize, f64, f64)>;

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
    build_mesh_for(geom, settings, build_gap_m, usize::MAX)
}

/// [`build_mesh`] for at most `parallel_solves` solves at once ([`mesh::build_for`]).
fn build_mesh_for(
    geom: &Geometry,
    settings: &FemSettings,
    build_gap_m: f64,
    parallel_solves: usize,
) -> Result<MorphableMesh, FemError> {
    let controls = geom.mesh.scaled(settings.mesh_scale);
    Ok(mesh::build_for(
        geom,
        &controls,
        settings.order,
        build_gap_m,
        parallel_solves,
    )?)
}

/// The magnetic model of `geom` on `mesh`: laws by region name ("air" for the surrounding
/// air), coils, and the moving body (moving regions of a magnetic material).
pub fn model_of(geom: &Geometry, mesh: &Mesh) -> Result<MagneticModel, FemError> {
    let mut laws = Vec::new();
    let mut body = Vec::new();
    let mut moving = Vec::new();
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
                moving.push(reg.moving);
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
                moving.push(false);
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
    Ok(MagneticModel {
        laws,
        coils,
        body,
        moving,
    })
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
    engine_for_mesh(geom, &morph.base, settings)
}

/// [`engine_for`] on the topology of `mesh` (e.g. a refinement of a morphable mesh's base).
pub fn engine_for_mesh(
    geom: &Geometry,
    mesh: &Mesh,
    settings: &FemSettings,
) -> Result<Engine, FemError> {
    let model = model_of(geom, mesh)?;
    let outer = outer_condition(geom, mesh, settings.outer)?;
    let newton = match geom.mesh.target_error {
        Some(t) => settings.newton.for_target(t),
        None => settings.newton,
    };
    let mut engine = Engine::new(mesh, model, outer, newton)?;
    engine.set_region_materials(
        mesh.region_names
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
pub const MAX_CURRENT_A: f64 = crate::limits::flags::CURRENT_A.max;

pub(super) fn check_current(i: f64) -> Result<(), FemError> {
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
}

pub(super) fn sorted_unique(v: &[f64], what: &str) -> Result<Vec<f64>, FemError> {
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
    Problem::for_range(geom, settings, &gaps, currents_a)?.sweep(&gaps, currents_a, &|| {})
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
    /// The adaptation's solves on this mesh (empty without adaptation): a solve at exactly one
    /// of these (gap, current) pairs returns it as it is.
    pub warm: Vec<WarmStart>,
    /// The uniform refinement whose solves make every solve's error bound
    /// ([`super::estimate::EstimateMethod::TwoLevel`]); `None`: the recovered estimate, an
    /// indicator only (a problem on the file's sizes, [`Problem::new`]).
    pub fine: Option<FineLevel>,
}

/// A solve at one (gap, current) pair of a [`Problem`]'s mesh, kept for reuse.
#[derive(Debug, Clone)]
pub struct WarmStart {
    /// Gap, m.
    pub gap_m: f64,
    /// Current, A.
    pub current_a: f64,
    /// The solve (report with its bound, nodal A_phi and dA/dI on the mesh at `gap_m`).
    pub solution: Solution,
}

/// One gap's solver state: the mesh morphed to it, its quadrature data and factorization
/// buffers, and the fine level's.
pub struct AtGap {
    /// The mesh at the gap.
    pub mesh: Mesh,
    pub(super) prep: Prepared,
    ls: LinearSolver,
    fine: Option<(Prepared, LinearSolver)>,
}

impl Problem {
    /// Meshes `geom` at build gap `build_gap_m` (the gap the element sizes in the gap are
    /// designed for: take the smallest gap the problem will be solved at) and sets up the engine.
    pub fn new(
        geom: &Geometry,
        settings: &FemSettings,
        build_gap_m: f64,
    ) -> Result<Problem, FemError> {
        Problem::new_for(geom, settings, build_gap_m, usize::MAX)
    }

    /// [`Problem::new`] for at most `parallel_solves` solves at once (the gaps solved in
    /// parallel): the mesh's memory estimate counts only those.
    pub(super) fn new_for(
        geom: &Geometry,
        settings: &FemSettings,
        build_gap_m: f64,
        parallel_solves: usize,
    ) -> Result<Problem, FemError> {
        let morph = build_mesh_for(geom, settings, build_gap_m, parallel_solves)?;
        let engine = engine_for(geom, &morph, settings)?;
        Ok(Problem {
            morph,
            engine,
            settings: settings.clone(),
            adaptation: Vec::new(),
            warm: Vec::new(),
            fine: None,
        })
    }

    /// The same problem with the fine level that bounds every solve's error (the recovered
    /// estimate is then not computed).
    pub fn bounded(mut self) -> Result<Problem, FemError> {
        self.engine.recovered_estimate = false;
        self.fine = Some(FineLevel::new(&self.morph, &self.engine)?);
        Ok(self)
    }

    /// The problem for solves at `gaps_m` x `currents_a`: with a mesh tolerance
    /// ([`crate::geometry::MeshControls::target_error`]: the file's `mesh.target_error`, the
    /// default, or `--tolerance`), the mesh adapted to it ([`Problem::adapted_over`], from the
    /// start mesh [`crate::geometry::MeshControls::start`],
    /// at the smallest, middle and largest gap of the range and the smallest, median and
    /// largest non-zero |current|, at most [`MAX_ADAPT_STEPS`] refinements), every solve on it
    /// bounded; otherwise (`mesh.adapt = false`) the file's sizes built at the smallest gap. The
    /// adaptation history is in [`Problem::adaptation`] (empty without adaptation).
    pub fn for_range(
        geom: &Geometry,
        settings: &FemSettings,
        gaps_m: &[f64],
        currents_a: &[f64],
    ) -> Result<Problem, FemError> {
        let gaps = sorted_unique(gaps_m, "gaps")?;
        let Some(target) = geom.mesh.target_error else {
            return Problem::new_for(geom, settings, gaps[0], gaps.len());
        };
        let mut mags: Vec<f64> = currents_a
            .iter()
            .map(|i| i.abs())
            .filter(|i| *i > 0.0)
            .collect();
        mags.sort_by(f64::total_cmp);
        let Some(&current) = mags.get(mags.len() / 2) else {
            return Problem::new_for(geom, settings, gaps[0], gaps.len())?.bounded();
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

    /// The solver state at gap `gap_m`.
    pub fn at_gap(&self, gap_m: f64) -> Result<AtGap, FemError> {
        let mesh = self.morph.at_gap(gap_m)?;
        let prep = self.engine.prepare(&mesh)?;
        let ls = self.engine.linear_solver();
        let fine = match &self.fine {
            Some(f) => Some((f.prepare(gap_m)?, f.engine.linear_solver())),
            None => None,
        };
        Ok(AtGap {
            mesh,
            prep,
            ls,
            fine,
        })
    }

    /// Solve, then estimate: the nonlinear solve at `current_a` from `start` (A = 0 when
    /// `None`) and, with a fine level, its two-level estimate and bound (the recovered
    /// estimate otherwise).
    pub fn solve_point(
        &self,
        at: &mut AtGap,
        current_a: f64,
        start: Option<&[f64]>,
    ) -> Result<Solution, FemError> {
        let mut s = self.engine.solve(&at.prep, current_a, start, &mut at.ls)?;
        self.estimate_point(at, &mut s)?;
        Ok(s)
    }

    /// The two-level estimate of the solve `s` just computed in `at` (its factorization is
    /// still in `at`): the fine solve from the prolongated `s`, the signed estimates, the
    /// bounds ([`super::estimate::Estimate::two_level`]) and the fine data for marking. Nothing
    /// without a fine level.
    fn estimate_point(&self, at: &mut AtGap, s: &mut Solution) -> Result<(), FemError> {
        let (Some(fine), Some((fprep, fls))) = (&self.fine, at.fine.as_mut()) else {
            return Ok(());
        };
        let (current, force, flux) = (
            s.report.current_a,
            s.report.force_n,
            s.report.flux_linkage_wb,
        );
        let fs = fine.solve(fprep, current, &self.engine, &at.prep, s, &mut at.ls, fls)?;
        let tol = |n: &super::NewtonSettings| n.error_tol.unwrap_or(0.0);
        s.report.estimated_error = super::estimate::Estimate::two_level(
            (force, flux),
            (fs.force_n, fs.flux_linkage_wb),
            fs.energy_rel,
            (tol(&self.engine.newton), tol(&fine.engine.newton)),
        );
        let (f, l) = (force.abs(), flux.abs());
        let rel = |x: f64, v: f64| if v > 0.0 { x.abs() / v } else { 0.0 };
        s.cell_indicator = fs
            .force_share
            .iter()
            .zip(&fs.flux_share)
            .map(|(a, b)| rel(*a, f) + rel(*b, l))
            .collect();
        s.fine = Some(Box::new(fs));
        Ok(())
    }

    /// One nonlinear solve at gap `gap_m` (morphed) and current `current_a`, from A = 0 (or
    /// the adaptation's solve at exactly this pair, [`Problem::warm`], returned as it is).
    pub fn solve(&self, gap_m: f64, current_a: f64) -> Result<Solved, FemError> {
        check_current(current_a)?;
        if let Some(w) = self.kept(gap_m, current_a) {
            return Ok(Solved {
                mesh: self.morph.at_gap(gap_m)?,
                solution: w.clone(),
            });
        }
        let mut at = self.at_gap(gap_m)?;
        let solution = self.solve_point(&mut at, current_a, None)?;
        Ok(Solved {
            mesh: at.mesh,
            solution,
        })
    }

    /// The adaptation's solve at (`gap_m`, `current_a`) from [`Problem::warm`], where the pair
    /// is bitwise one it solved.
    fn kept(&self, gap_m: f64, current_a: f64) -> Option<&Solution> {
        self.warm
            .iter()
            .find(|w| {
                w.gap_m.to_bits() == gap_m.to_bits() && w.current_a.to_bits() == current_a.to_bits()
            })
            .map(|w| &w.solution)
    }

    /// Solves at gap `gap_m` for every current of `currents` (each finite, in any order), in
    /// increasing |I|, each continued from the previous solution (tangent predictor); results
    /// in the order of `currents`, each handed to `keep` as soon as it is computed (so a long
    /// sweep holds one field at a time, not one per current, and copies nothing it keeps). A
    /// pair the adaptation solved ([`Problem::warm`]) is taken as it is.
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
        let mut at = self.at_gap(gap_m)?;
        let mut order: Vec<usize> = (0..currents.len()).collect();
        order.sort_by(|&a, &b| currents[a].abs().total_cmp(&currents[b].abs()));
        let mut out: Vec<Option<T>> = (0..currents.len()).map(|_| None).collect();
        // Continuation: (|I|, A, dA/dI) of the previous point, for +|I| (A_phi is odd in I,
        // dA/dI even); the start is the first-order (tangent) predictor.
        let mut warm: Option<(f64, Vec<f64>, Vec<f64>)> = None;
        for (k, &ic) in order.iter().enumerate() {
            let i = currents[ic];
            let sign = if i < 0.0 { -1.0 } else { 1.0 };
            let s = match self.kept(gap_m, i) {
                Some(w) => w.clone(),
                None => {
                    let given = starts.get(ic).copied().flatten();
                    // the next larger |I| with a given (or kept) start: the predictor
                    // interpolates towards it
                    let ahead = order[k + 1..].iter().find_map(|&j| {
                        let s = starts
                            .get(j)
                            .copied()
                            .flatten()
                            .or_else(|| self.kept(gap_m, currents[j]).map(|w| &w.a_phi[..]))?;
                        (currents[j].abs() > i.abs()).then_some((currents[j], s))
                    });
                    let predicted = match given {
                        None if i != 0.0 => warm.as_ref().map(|w| predict(w, i, ahead)),
                        _ => None,
                    };
                    self.solve_point(&mut at, i, given.or(predicted.as_deref()))?
                }
            };
            let a_pos = s.a_phi.iter().map(|x| sign * x).collect();
            warm = Some((i.abs(), a_pos, s.da_di.clone()));
            out[ic] = Some(keep(s));
        }
        Ok(out.into_iter().flatten().collect())
    }

    /// Sweeps `gaps_m` x `currents_a` on this topology: gaps in parallel (rayon), each gap's
    /// currents in increasing |I| continued from the previous solution. The result does not
    /// depend on the number of threads. `on_solve` is called after every solve (from any
    /// thread), e.g. to draw a progress bar.
    pub fn sweep(
        &self,
        gaps_m: &[f64],
        currents_a: &[f64],
        on_solve: &(dyn Fn() + Sync),
    ) -> Result<SweepResult, FemError> {
        let t0 = std::time::Instant::now();
        let gaps = sorted_unique(gaps_m, "gaps")?;
        let currents = sorted_unique(currents_a, "currents")?;
        for &i in &currents {
            check_current(i)?;
        }
        for &g in &gaps {
            self.morph.check_gap(g)?;
        }
        let rows: Vec<Result<Vec<SolveReport>, FemError>> = gaps
            .par_iter()
            .map(|&g| {
                self.solve_continued(g, &currents, &[], |s| {
                    on_solve();
                    s.report
                })
            })
            .collect();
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

/// The continuation predictor at current `i` from the previous point `(|I_p|, A_p, dA/dI_p)`
/// (for +|I|): the tangent A_p + t dA/dI, or, when `ahead` gives a solution at a larger |I|,
/// the quadratic through both that is tangent at the first.
fn predict(warm: &(f64, Vec<f64>, Vec<f64>), i: f64, ahead: Option<(f64, &[f64])>) -> Vec<f64> {
    let (ip, a, d) = warm;
    let sign = if i < 0.0 { -1.0 } else { 1.0 };
    let t = i.abs() - ip;
    match ahead {
        // A(t) = A0 + t dA/dI + (t/h)^2 (A1 - A0 - h dA/dI): through both solutions, tangent
        // at the first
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
    }
}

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
