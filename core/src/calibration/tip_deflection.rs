//! The thesis's verification beam as a calibration model (section 7.2): θ = [E, ν] ↦ the tip
//! deflections of [`Cantilever`] at the given tractions.

use crate::benchmarks::cantilever::{Cantilever, CantileverError};
use crate::calibration::optim::{EvalFailure, Evaluator};
use crate::mechanics::material::StVenantKirchhoff;
use crate::mechanics::solver::Solver;
use crate::mechanics::statics::field_at;
use crate::model::parameters::parameter_table;
use crate::numerics::discretisation::{Discretisation, Point};
use faer::Par;
use std::sync::Arc;

parameter_table! {
    /// The beam's fittable material parameters.
    pub enum BeamParameter {
        /// Young's modulus E (the beam's stress unit).
        YoungsModulus = "youngs_modulus_pa",
        /// Poisson's ratio ν (dimensionless).
        PoissonRatio = "poisson_ratio",
    }
}

/// The cantilever as a calibration model: θ = [E, ν] ↦ vertical tip deflections (positive
/// downwards) at the given tractions. The discretisation, pattern and symbolic factorisation
/// are built once and reused by every evaluation.
#[derive(Debug)]
pub struct TipDeflectionModel {
    beam: Cantilever,
    disc: Arc<Discretisation>,
    solver: Solver,
    probe: Point,
    tractions: Vec<f64>,
}

impl TipDeflectionModel {
    /// Prepares the beam for repeated solves at `tractions`.
    pub fn new(beam: Cantilever, tractions: Vec<f64>, par: Par) -> Result<Self, CantileverError> {
        let disc = beam.discretise()?;
        let problem = beam.problem(disc.clone())?;
        let solver = Solver::new(&problem, beam.newton.clone(), par)?;
        let probe = disc.probe(beam.tip_point())?;
        Ok(Self { beam, disc, solver, probe, tractions })
    }

    /// Tip deflections for Young's modulus E and Poisson's ratio ν.
    pub fn deflections(&mut self, youngs_modulus: f64, poisson_ratio: f64) -> Result<Vec<f64>, CantileverError> {
        let beam = Cantilever { material: StVenantKirchhoff { youngs_modulus, poisson_ratio }, ..self.beam.clone() };
        let problem = beam.problem(self.disc.clone())?;
        let steps = self.solver.solve(&problem, &self.tractions)?;
        Ok(steps.iter().map(|s| -field_at(&self.probe, &s.u).0[2]).collect())
    }
}

impl Evaluator for TipDeflectionModel {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        points.iter().map(|t| self.deflections(t[0], t[1]).map_err(|e| EvalFailure::model(e.to_string()))).collect()
    }
}
