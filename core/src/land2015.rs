//! Problem 1 of the cardiac-mechanics benchmark of Land et al. (2015, Proc. R. Soc. A 471):
//! a Guccione beam bent by a follower pressure on its bottom face. Incompressible in the
//! original; here nearly so through the bulk term A_comp (J ln J − J + 1), integrated with a
//! reduced rule ([`Settings::bulk_order`]) so that it does not lock, and the answer's
//! convergence in A_comp is shown by the caller.

use crate::discretisation::{Discretisation, DiscretisationError, PointKind, Settings};
use crate::geometry::Block;
use crate::material::{PointMaterials, Usyk, UsykParams};
use crate::solver::{NewtonSettings, SolveError, Solver};
use crate::statics::{field_at, Constraint, Load, Problem};
use faer::Par;
use nalgebra::Matrix3;
use std::sync::Arc;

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
pub fn problem1(settings: Settings, bulk_kpa: f64, steps: usize, par: Par) -> Result<[f64; 3], BenchmarkError> {
    let domain = Arc::new(Block { origin: [0.0; 3], size: [10.0, 1.0, 1.0] });
    let disc = Arc::new(Discretisation::new(domain, settings)?);
    let face = |n: &str| disc.face(n).expect("block faces");
    let law = UsykParams::guccione(2.0, bulk_kpa, 8.0, 2.0, 4.0);
    let split = disc.settings.bulk_order.is_some();
    let laws = disc
        .points
        .iter()
        .map(|p| {
            let params = match (split, p.kind) {
                (true, PointKind::Bulk) => UsykParams { a: 0.0, ..law },
                (true, _) => UsykParams { a_comp: 0.0, ..law },
                (false, _) => law,
            };
            Usyk { params, frame: Matrix3::identity() }
        })
        .collect();
    let problem = Problem {
        material: Arc::new(PointMaterials::new(laws)),
        constraints: vec![Constraint::fixed(face("x0"), [true; 3], 1000.0)],
        loads: vec![Load::Pressure { face: face("z0"), pressure: 0.004 }],
        disc: disc.clone(),
    };
    let mut solver = Solver::new(&problem, NewtonSettings::default(), par)?;
    let loads: Vec<f64> = (1..=steps).map(|k| k as f64 / steps as f64).collect();
    let u = solver.solve(&problem, &loads)?.pop().expect("one step").u;
    let x = [10.0, 0.5, 1.0];
    let (d, _) = field_at(&disc.probe(x)?, &u);
    Ok([x[0] + d[0], x[1] + d[1], x[2] + d[2]])
}
