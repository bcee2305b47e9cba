//! The cardiac-mechanics benchmark of Land et al. (2015, Proc. R. Soc. A 471): Problem 1, a
//! Guccione beam bent by a follower pressure on its bottom face; Problem 2, the inflation of a
//! truncated ellipsoid; Problem 3, its inflation with active contraction (constant tension
//! along a helical fibre field). Incompressible in the
//! original; here nearly so through the bulk term A_comp (J ln J − J + 1), integrated with a
//! reduced rule ([`Settings::bulk_order`]) so that it does not lock, and the answer's
//! convergence in A_comp is shown by the caller.

use crate::mechanics::material::{PointMaterials, Usyk, UsykParams};
use crate::mechanics::solver::{load_steps, NewtonSettings, SideCondition, SolveError, Solver, SolverStats, Stuck};
use crate::mechanics::statics::{field_at, Constraint, Load, Problem};
use crate::model::geometry::{Shape, TruncatedEllipsoid};
use crate::numerics::discretisation::{Discretisation, DiscretisationError, PointKind, Settings};
use crate::numerics::domain::Block;
use faer::Par;
use nalgebra::Matrix3;
use std::sync::Arc;

/// A benchmark's reported points (mm) and the solver's work for them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Answer<P> {
    /// The points the problem reports.
    pub points: P,
    /// Newton iterations, factorisations and the time split of the solve.
    pub stats: SolverStats,
}

/// The endocardial and epicardial apex (mm).
pub type Apices = ([f64; 3], [f64; 3]);

/// Failure of a benchmark run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BenchmarkError {
    /// Bad discretisation.
    #[error(transparent)]
    Discretisation(#[from] DiscretisationError),
    /// The solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

/// Problem 1: the beam [0, 10] × [0, 1] × [0, 1] mm clamped at x = 0, Guccione law with
/// C = 2 kPa, b_f = 8, b_t = 2, b_fs = 4 and fibres along x, pressure 0.004 kPa on the face
/// z = 0 applied in `steps` equal steps. Returns the deformed position of (10, 0.5, 1) (mm).
pub fn problem1(settings: Settings, bulk_kpa: f64, steps: usize, par: Par) -> Result<Answer<[f64; 3]>, BenchmarkError> {
    let domain = Arc::new(Block { origin: [0.0; 3], size: [10.0, 1.0, 1.0] });
    let disc = Arc::new(Discretisation::new(domain, settings)?);
    let face = |n: &str| disc.face(n).expect("block faces");
    let problem = Problem {
        material: Arc::new(laws(&disc, UsykParams::guccione(2.0, bulk_kpa, 8.0, 2.0, 4.0))),
        constraints: vec![Constraint::fixed(face("x0"), [true; 3], 1000.0)],
        loads: vec![Load::Pressure { face: face("z0"), pressure: 0.004 }],
        springs: Vec::new(),
        disc: disc.clone(),
    };
    let (u, stats) = solve(&problem, steps, par)?;
    Ok(Answer { points: deformed(&disc.probe([10.0, 0.5, 1.0])?, &u), stats })
}

/// Problem 2: the ellipsoid with endocardial radii 7 and 17 mm, epicardial 10 and 20 mm, cut
/// at z = 5 mm, its base fixed in all directions, isotropic Guccione law C = 10 kPa,
/// b_f = b_t = b_fs = 1, inflated to 10 kPa in `steps` steps; `particles` as for the LV.
/// Returns the deformed endocardial and epicardial apex (mm).
pub fn problem2(settings: Settings, bulk_kpa: f64, steps: usize, par: Par) -> Result<Answer<Apices>, BenchmarkError> {
    let geometry = land_ellipsoid();
    let disc = Arc::new(Discretisation::new(Arc::new(geometry), settings)?);
    let face = |n: &str| disc.face(n).expect("ellipsoid faces");
    let problem = Problem {
        material: Arc::new(laws(&disc, UsykParams::guccione(10.0, bulk_kpa, 1.0, 1.0, 1.0))),
        constraints: vec![Constraint::fixed(face("base"), [true; 3], 1000.0)],
        loads: vec![Load::Pressure { face: face("endo"), pressure: 10.0 }],
        springs: Vec::new(),
        disc: disc.clone(),
    };
    let (u, stats) = solve(&problem, steps, par)?;
    let apex = |t: f64| disc.probe_xi([t, 0.0, 0.0]).map(|p| deformed(&p, &u));
    Ok(Answer { points: (apex(0.0)?, apex(1.0)?), stats })
}

/// Problem 3: the ellipsoid of Problem 2 with the Guccione law of Problem 1 (C = 2 kPa,
/// b_f = 8, b_t = 2, b_fs = 4) along fibres whose helix angle runs linearly from +90° at the
/// endocardium to −90° at the epicardium, base fixed in all directions, inflated to 15 kPa
/// while the active tension T_a (S_a = T_a f₀⊗f₀) rises to 60 kPa, both in `steps` equal steps.
/// Returns the deformed endocardial and epicardial apex (mm).
pub fn problem3(settings: Settings, bulk_kpa: f64, steps: usize, par: Par) -> Result<Answer<Apices>, BenchmarkError> {
    use crate::model::active::{ActiveLaw, Contracting, FibreSite};
    use crate::model::fibres::FibreField;
    let geometry = land_ellipsoid();
    let disc = Arc::new(Discretisation::new(Arc::new(geometry), settings)?);
    let face = |n: &str| disc.face(n).expect("ellipsoid faces");
    let fibres = FibreField::LinearHelix { endo_deg: 90.0, epi_deg: -90.0 };
    let frame = |p: &crate::numerics::discretisation::Point| {
        let f = fibres.frame(&geometry, [p.xi[0], p.xi[1].max(1e-9), p.xi[2]]);
        if f.iter().all(|v| v.is_finite()) {
            f
        } else {
            Matrix3::identity()
        }
    };
    let law = UsykParams::guccione(2.0, bulk_kpa, 8.0, 2.0, 4.0);
    let split = disc.settings.bulk_order.is_some();
    let passive = PointMaterials::new(
        disc.points
            .iter()
            .map(|p| Usyk { params: law.part(split, p.kind == PointKind::Bulk), frame: frame(p) })
            .collect(),
    );
    let sites = crate::model::active::sites(&disc, |p| FibreSite {
        fibre: frame(p).column(0).into_owned(),
        rest_length_um: 1.0,
        activation_s: 0.0,
    });
    let base = Problem {
        material: Arc::new(passive),
        constraints: vec![Constraint::fixed(face("base"), [true; 3], 1000.0)],
        loads: vec![Load::Pressure { face: face("endo"), pressure: 15.0 }],
        springs: Vec::new(),
        disc: disc.clone(),
    };
    let sites = Arc::new(sites);
    let mut solver = Solver::new(&base, NewtonSettings::default(), par)?;
    let (mut u, mut lambda) = (vec![0.0; disc.dofs()], 0.0);
    let (mut increment, mut cuts) = (1.0 / steps as f64, 0);
    // Load and tension together in equal steps, halved where Newton fails.
    while lambda < 1.0 {
        let target = (lambda + increment).min(1.0);
        let tension = ActiveLaw::Constant { tension_kpa: 60.0 * target };
        let material = Contracting { passive: base.material.clone(), sites: sites.clone(), law: tension, time_s: 0.0 };
        let problem = Problem { material: Arc::new(material), ..base.clone() };
        let (mut trial, mut l) = (u.clone(), target);
        match solver.solve_bordered(&problem, &mut trial, &mut l, SideCondition::load(target), &no_volume) {
            Ok(_) => (u, lambda) = (trial, target),
            Err(e) if cuts >= solver.settings.max_cuts => return Err(e.into()),
            Err(_) => (increment, cuts) = (0.5 * increment, cuts + 1),
        }
    }
    let apex = |t: f64| disc.probe_xi([t, 0.0, 0.0]).map(|p| deformed(&p, &u));
    Ok(Answer { points: (apex(0.0)?, apex(1.0)?), stats: solver.stats })
}

/// The ellipsoid of Problems 2 and 3.
fn land_ellipsoid() -> TruncatedEllipsoid {
    TruncatedEllipsoid {
        shape: Shape::Radii { endo_short_mm: 7.0, endo_long_mm: 17.0, epi_short_mm: 10.0, epi_long_mm: 20.0 },
        base_height_mm: 5.0,
    }
}

/// The law at every point (fibres along x), split between volume and bulk points when the
/// bulk term has its own rule.
fn laws(disc: &Discretisation, law: UsykParams) -> PointMaterials<Usyk> {
    let split = disc.settings.bulk_order.is_some();
    PointMaterials::new(
        disc.points
            .iter()
            .map(|p| Usyk { params: law.part(split, p.kind == PointKind::Bulk), frame: Matrix3::identity() })
            .collect(),
    )
}

/// Loads `problem` to λ = 1 in `steps` equal steps ([`load_steps`]: secant predictor, a step
/// halved where it fails), each solved by bordered Newton with λ held
/// ([`Solver::solve_bordered`]: a factorisation kept across iterations and steps, Krylov
/// updates on it, damped overshoots) — on Problem 2 at 2005 particles 5× fewer
/// factorisations than plain Newton's one per iteration (`cargo bench -p lvcal-core --bench
/// land2015`).
fn solve(problem: &Problem, steps: usize, par: Par) -> Result<(Vec<f64>, SolverStats), BenchmarkError> {
    let mut solver = Solver::new(problem, NewtonSettings::default(), par)?;
    let loads: Vec<f64> = (1..=steps).map(|k| k as f64 / steps as f64).collect();
    let max_cuts = solver.settings.max_cuts;
    let reached = load_steps(vec![0.0; problem.disc.dofs()], &loads, max_cuts, |lambda, u| {
        let mut held = lambda;
        solver.solve_bordered(problem, u, &mut held, SideCondition::load(lambda), &no_volume)
    });
    match reached {
        Ok(mut steps) => Ok((steps.pop().expect("one step").0, solver.stats)),
        Err(Stuck { error: SolveError::NotConverged { residual, iterations, .. }, load, last_converged }) => {
            Err(SolveError::NotConverged { load_factor: load, last_converged, residual, iterations }.into())
        }
        Err(stuck) => Err(stuck.error.into()),
    }
}

/// The side "volume" of a bordered solve that holds the load factor: none.
fn no_volume(u: &[f64]) -> (f64, Vec<f64>) {
    (0.0, vec![0.0; u.len()])
}

fn deformed(p: &crate::numerics::discretisation::Point, u: &[f64]) -> [f64; 3] {
    let (d, _) = field_at(p, u);
    [p.x[0] + d[0], p.x[1] + d[1], p.x[2] + d[2]]
}
