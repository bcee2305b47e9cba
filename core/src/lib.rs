//! lvcal-core: the science of lvcal, free of I/O.
//!
//! Entry points:
//! * [`discretisation::Discretisation`] — particles, MLS shape functions and quadrature of a
//!   reference domain, built once and reused by every solve on that geometry;
//! * [`statics::Problem`] and [`solver::Solver`] — quasi-static large-deformation equilibrium
//!   with load stepping;
//! * [`cantilever`] — the thesis's verification beam (section 7.2);
//! * [`ventricle`] — the passive LV: wall, fibres, Usyk law, base conditions, filling, and the
//!   filling curve as a calibration model;
//! * [`heart`] — the heart model composed of its parts (passive ventricle, [`contraction`],
//!   [`afterload`], [`cycle`] settings) and [`heart::Heart`], which simulates its beats;
//! * [`systolic`] — the beat as a calibration model against a recording;
//! * [`optim`] — the projected Levenberg–Marquardt calibrator.
//!
//! Units: the mechanics is unit-consistent; the LV models use mm, kPa, s (DESIGN §3).

pub mod active;
pub mod afterload;
pub mod assembly;
pub mod cantilever;
pub mod cavity;
pub mod contraction;
pub mod cycle;
pub mod diagnosis;
pub mod discretisation;
pub mod fibres;
pub mod geometry;
pub mod heart;
pub mod kinematics;
pub mod krylov;
pub mod land2015;
pub mod linear;
pub mod material;
pub mod measured;
pub mod mls;
pub mod objective;
pub mod optim;
pub mod parameters;
pub mod quadrature;
pub mod recording;
pub mod solver;
pub mod statics;
pub mod systolic;
pub mod ventricle;
pub mod windkessel;

/// A parameter outside its admissible range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{name} = {value} is outside its admissible range ({lower}, {upper})")]
pub struct ParamError {
    /// Field name as in the job file.
    pub name: String,
    /// The rejected value.
    pub value: f64,
    /// Exclusive lower bound.
    pub lower: f64,
    /// Exclusive upper bound.
    pub upper: f64,
}

impl ParamError {
    /// `Ok` when `lower < value < upper` (and finite), otherwise the error naming `name`.
    pub fn check(name: &str, value: f64, lower: f64, upper: f64) -> Result<(), ParamError> {
        if value.is_finite() && value > lower && value < upper {
            Ok(())
        } else {
            Err(ParamError { name: name.to_string(), value, lower, upper })
        }
    }
}
