//! lvcal-core: the science of lvcal, free of I/O, in layers — each folder imports only the
//! folders listed before it:
//!
//! 1. [`numerics`] — the reference domain, MLS approximation, quadrature, the EFG
//!    discretisation, assembly, sparse direct and Krylov solvers;
//! 2. [`mechanics`] — kinematics, hyperelastic laws, the quasi-static weak form and its Newton
//!    solver, the cavity volume;
//! 3. [`model`] — the heart's parts (geometry, fibres, passive ventricle, contraction,
//!    afterload, cycle, their parameters) and [`model::heart::Heart`], which simulates a beat;
//! 4. [`benchmarks`] — the cantilever (section 7.2) and Land et al. (2015), with their
//!    published answers;
//! 5. [`measured`] — recordings, and raw traces made into beats through the model of each
//!    instrument;
//! 6. [`calibration`] — the projected Levenberg–Marquardt optimiser and the objectives it fits;
//! 7. [`diagnosis`] — what a calibrated model gets wrong and which cause explains it.
//!
//! Units: the mechanics is unit-consistent; the LV models use mm, kPa, s (DESIGN §3).

pub mod benchmarks;
pub mod calibration;
pub mod diagnosis;
pub mod measured;
pub mod mechanics;
pub mod model;
pub mod numerics;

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
