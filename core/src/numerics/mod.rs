//! Numerics: the mathematics the mechanics is solved with, free of any physics — the reference
//! domain as a parametric map, moving-least-squares (MLS) approximation, Gauss quadrature, the
//! EFG discretisation (particles, shape functions, integration points), the sparse assembly
//! pattern, and the sparse direct and Krylov linear solvers.
//!
//! Imports nothing of lvcal.

pub mod assembly;
pub mod discretisation;
pub mod domain;
pub mod krylov;
pub mod linear;
pub mod mls;
pub mod quadrature;
