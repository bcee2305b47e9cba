//! The heart model: the LV's reference geometry and fibres, the passive ventricle (wall, Usyk
//! law, base conditions, filling), the contraction (Guccione's active law and the activation),
//! the afterload (the 3-element Windkessel), the cycle's settings and results, the parameters
//! each part exposes, and the composed heart that simulates a beat (chapters 3–5, 7;
//! DESIGN §4–§6).
//!
//! Imports [`crate::numerics`] and [`crate::mechanics`].

pub mod active;
pub mod afterload;
pub mod contraction;
pub mod cycle;
pub mod fibres;
pub mod geometry;
pub mod heart;
pub mod parameters;
pub mod ventricle;
pub mod windkessel;
