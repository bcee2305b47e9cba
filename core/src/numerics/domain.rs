//! The reference domain as a parametric map ξ ∈ [0, 1]³ → X ∈ ℝ³.
//!
//! Everything the discretisation needs is generated in the parameter space: the particle
//! lattice, the background integration cells and the boundary faces. MLS supports are measured
//! in ξ as well (see [`crate::numerics::mls`]), so on a thin curved wall (the LV) they follow the wall
//! instead of reaching across the cavity, while the MLS basis stays linear in physical X.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// A side of the parameter cube that lies on the physical boundary.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BoundaryFace {
    /// Parameter direction normal to the face (0, 1, 2).
    pub axis: usize,
    /// 0 for ξ_axis = 0, 1 for ξ_axis = 1.
    pub side: usize,
    /// Name used by loads and constraints ("x0", "endo", ...).
    pub name: String,
}

/// A reference domain given as a smooth parametric map.
pub trait Domain: Send + Sync + std::fmt::Debug {
    /// X(ξ) and the Jacobian ∂X/∂ξ (columns are ∂X/∂ξ_j).
    fn map(&self, xi: [f64; 3]) -> ([f64; 3], Matrix3<f64>);
    /// Faces of the parameter cube that are physical boundary, with their names.
    fn boundary(&self) -> Vec<BoundaryFace>;
    /// Parameter directions that are periodic (none for a block).
    fn periodic(&self) -> [bool; 3] {
        [false; 3]
    }

    /// The particle lattice for `n` particles per direction, with its spacing in ξ, and the
    /// particles whose support ignores a direction (e.g. the apex of an ellipsoid, where the
    /// circumferential coordinate is degenerate: `f64::INFINITY` half-width there).
    fn lattice(&self, n: Counts) -> Lattice {
        let periodic = self.periodic();
        let spacing = [0, 1, 2].map(|k| if periodic[k] { 1.0 / n[k] as f64 } else { 1.0 / (n[k] - 1) as f64 });
        let cells = [0, 1, 2].map(|k| if periodic[k] { n[k] } else { n[k] - 1 });
        Lattice { xi: lattice(n, periodic), spacing, axis: Vec::new(), cells }
    }

    /// ξ(X) by Newton's method from the cube centre; `None` outside the domain.
    fn inverse(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        let target = Vector3::from(x);
        let mut xi = Vector3::new(0.5, 0.5, 0.5);
        for _ in 0..50 {
            let (p, j) = self.map(xi.into());
            let r = Vector3::from(p) - target;
            let step = j.lu().solve(&r)?;
            xi -= step;
            if step.norm() < 1e-14 {
                break;
            }
        }
        let tol = 1e-9;
        xi.iter().all(|v| (-tol..=1.0 + tol).contains(v)).then(|| xi.map(|v| v.clamp(0.0, 1.0)).into())
    }
}

/// An axis-aligned box [origin, origin + size].
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
pub struct Block {
    /// Corner with the smallest coordinates (length unit of the model).
    pub origin: [f64; 3],
    /// Edge lengths (length unit of the model).
    pub size: [f64; 3],
}

impl Domain for Block {
    fn map(&self, xi: [f64; 3]) -> ([f64; 3], Matrix3<f64>) {
        let x = [0, 1, 2].map(|k| self.origin[k] + self.size[k] * xi[k]);
        (x, Matrix3::from_diagonal(&Vector3::from(self.size)))
    }

    fn boundary(&self) -> Vec<BoundaryFace> {
        let names = ["x", "y", "z"];
        (0..3)
            .flat_map(|axis| {
                (0..2).map(move |side| BoundaryFace { axis, side, name: format!("{}{}", names[axis], side) })
            })
            .collect()
    }

    fn inverse(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        let xi = [0, 1, 2].map(|k| (x[k] - self.origin[k]) / self.size[k]);
        xi.iter().all(|v| (-1e-12..=1.0 + 1e-12).contains(v)).then_some(xi)
    }
}

/// Counts of a regular lattice in parameter space: particles or cells per direction.
pub type Counts = [usize; 3];

/// A particle lattice in parameter space.
#[derive(Clone, Debug, PartialEq)]
pub struct Lattice {
    /// Parameter coordinates of the particles.
    pub xi: Vec<[f64; 3]>,
    /// Lattice spacing per direction.
    pub spacing: [f64; 3],
    /// (particle, direction) pairs whose support ignores that direction.
    pub axis: Vec<(usize, usize)>,
    /// Default background cells: one per lattice interval.
    pub cells: Counts,
}

/// Parameter coordinates of an `n[0] × n[1] × n[2]` particle lattice including the faces,
/// x-index fastest. Periodic directions omit the duplicate point at ξ = 1.
pub fn lattice(n: Counts, periodic: [bool; 3]) -> Vec<[f64; 3]> {
    let coord = |k: usize, i: usize| {
        if periodic[k] {
            i as f64 / n[k] as f64
        } else if n[k] == 1 {
            0.5
        } else {
            i as f64 / (n[k] - 1) as f64
        }
    };
    let mut out = Vec::with_capacity(n[0] * n[1] * n[2]);
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                out.push([coord(0, i), coord(1, j), coord(2, k)]);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_inverse_round_trips_and_rejects_outside() {
        let b = Block { origin: [1.0, -2.0, 0.5], size: [10.0, 1.0, 2.0] };
        let (x, _) = b.map([0.3, 0.7, 0.1]);
        let xi = b.inverse(x).unwrap();
        assert!((xi[0] - 0.3).abs() < 1e-14 && (xi[1] - 0.7).abs() < 1e-14);
        assert!(b.inverse([0.0, 0.0, 0.0]).is_none());
        // The generic Newton inverse agrees with the closed form.
        #[derive(Debug)]
        struct Generic(Block);
        impl Domain for Generic {
            fn map(&self, xi: [f64; 3]) -> ([f64; 3], Matrix3<f64>) {
                self.0.map(xi)
            }
            fn boundary(&self) -> Vec<BoundaryFace> {
                vec![]
            }
        }
        let g = Generic(b).inverse(x).unwrap();
        assert!((g[2] - 0.1).abs() < 1e-12);
    }

    #[test]
    fn lattice_counts_and_corners() {
        let l = lattice([21, 3, 3], [false; 3]);
        assert_eq!(l.len(), 189);
        assert_eq!(l[0], [0.0, 0.0, 0.0]);
        assert_eq!(l[188], [1.0, 1.0, 1.0]);
    }
}
