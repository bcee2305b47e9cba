//! Mechanics: large-deformation hyperelasticity on a discretisation — kinematics (F, E, the
//! cofactor), the hyperelastic laws, the quasi-static weak form with its loads and
//! constraints, its Newton solver with load stepping, and the cavity volume a pressure does
//! work on (chapters 2–3, 5; DESIGN §5–§6).
//!
//! Imports [`crate::numerics`] only.

pub mod cavity;
pub mod kinematics;
pub mod material;
pub mod side;
pub mod solver;
pub mod statics;
