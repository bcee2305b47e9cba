//! The filling curve as a calibration model (chapter 7.3): the passive LV filled through the
//! data's pressures, θ ↦ cavity volumes, with the recorded pressure's offset as one more
//! parameter.

use crate::calibration::optim::{EvalFailure, Evaluator};
use crate::calibration::parameter::{Param, PRESSURE_OFFSET};
use crate::error::Invalid;
use crate::mechanics::cavity::cavity_volume;
use crate::mechanics::solver::Solver;
use crate::model::geometry::TruncatedEllipsoid;
use crate::model::parameters::{Named, ParameterError, Parameters};
use crate::model::ventricle::{PassiveVentricle, VentricleError};
use crate::numerics::discretisation::Discretisation;
use faer::Par;
use std::sync::Arc;

/// The passive LV as a calibration model: θ (of [`PassiveVentricle`]'s parameters, and the
/// recorded pressure's offset [`PRESSURE_OFFSET`]) ↦ cavity volumes at the data's pressures — a fixed-length vector. The
/// discretisation, pattern and symbolic factorisation are built once and reused by every
/// evaluation, and built anew only when θ changes the reference wall (`reference_scale`).
#[derive(Debug)]
pub struct FillingModel {
    lv: PassiveVentricle,
    disc: Arc<Discretisation>,
    solver: Solver,
    /// The reference wall `disc` discretises.
    wall: TruncatedEllipsoid,
    ids: Vec<Param>,
    pressures: Vec<f64>,
    par: Par,
}

impl FillingModel {
    /// Prepares the LV for repeated fillings through `pressures` (kPa, ascending), fitting the
    /// parameters `ids` (others keep the model's values). The recorded pressure's offset δ
    /// (kPa, [`PRESSURE_OFFSET`]) is the one that is not the ventricle's: the model is filled to
    /// p − δ for a recorded p. A catheter has no zero reference (measured diastolic pressures
    /// are often negative), so a fit to measured end-diastolic pairs frees it, as the beat's
    /// [`crate::calibration::measurement::Measurement`] does.
    pub fn new(lv: PassiveVentricle, ids: Vec<Param>, pressures: Vec<f64>, par: Par) -> Result<Self, VentricleError> {
        if let Some(bad) = ids.iter().find(|p| !p.in_filling()) {
            let why = "a filling sets the passive wall's parameters and the pressure offset".into();
            return Err(ParameterError::Inapplicable { name: bad.name().into(), why }.into());
        }
        let disc = lv.discretise()?;
        let solver = Solver::new(&lv.problem(disc.clone()), lv.newton.clone(), par)?;
        Ok(Self { wall: lv.reference(), lv, disc, solver, ids, pressures, par })
    }

    /// Cavity volumes (mm³) at the pressures for parameters θ; an error when an offset makes a
    /// pressure non-positive (the filling starts from the unloaded wall at 0).
    pub fn volumes(&mut self, theta: &[f64]) -> Result<Vec<f64>, VentricleError> {
        let mut lv = self.lv.clone();
        let passive: Vec<_> = self.ids.iter().zip(theta).filter_map(|(p, v)| Some((p.passive()?, *v))).collect();
        lv.set(&passive)?;
        lv.validate()?;
        let offset = self.ids.iter().zip(theta).find(|(p, _)| **p == PRESSURE_OFFSET).map_or(0.0, |(_, v)| *v);
        let pressures: Vec<f64> = self.pressures.iter().map(|p| p - offset).collect();
        if let Some(p) = pressures.iter().find(|p| p.is_nan() || **p <= 0.0) {
            let why = format!("= {offset} kPa leaves a filling pressure of {p} kPa; the filling needs pressures > 0");
            return Err(Invalid::new(PRESSURE_OFFSET.name(), why).into());
        }
        let wall = lv.reference();
        if wall != self.wall {
            self.disc = lv.discretise()?;
            self.solver = Solver::new(&lv.problem(self.disc.clone()), lv.newton.clone(), self.par)?;
            self.wall = wall;
        }
        let problem = lv.problem(self.disc.clone());
        let steps = self.solver.solve(&problem, &pressures)?;
        let h = wall.base_height_mm;
        Ok(steps.iter().map(|s| cavity_volume(&self.disc, &s.u, h).0).collect())
    }
}

impl Evaluator for FillingModel {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        points.iter().map(|t| self.volumes(t).map_err(|e| EvalFailure::model(e.to_string()))).collect()
    }
}
