//! lvcal-core: the science of lvcal, free of I/O, in layers — each folder imports only the
//! folders listed before it (`core/tests/layers.rs` checks it):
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
//! Beneath them, [`error`]: the input and parameter errors every layer shares.
//!
//! Units: the mechanics is unit-consistent; the LV models use mm, kPa, s (DESIGN §3).

pub mod benchmarks;
pub mod calibration;
pub mod diagnosis;
pub mod error;
pub mod measured;
pub mod mechanics;
pub mod model;
pub mod numerics;
