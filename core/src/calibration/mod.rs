//! Calibration: the projected Levenberg–Marquardt optimiser (chapter 6) and the models it
//! fits — the cantilever's tip deflections, the filling curve, and one or several beats
//! against their recordings, measured through [`measurement::Measurement`] — gathered in the
//! [`objective::Objective`] a worker evaluates (DESIGN §7–§8). What they fit is named by the
//! typed handles of [`parameter::Param`], resolved from the job file's names once.
//!
//! Imports every layer below it: [`crate::numerics`], [`crate::mechanics`], [`crate::model`],
//! [`crate::benchmarks`] and [`crate::measured`].

pub mod beat;
pub mod filling;
pub mod measurement;
pub mod objective;
pub mod optim;
pub mod parameter;
pub mod tip_deflection;
