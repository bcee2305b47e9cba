//! The quasi-static total-Lagrangian boundary-value problem (5.11):
//! ∫_Ω P : ∇δu dV − ∫_Γt t̄·δu dA + ∫_Γp p cof(F)N·δu dA + Nitsche terms on Γu = 0.
//!
//! # Essential conditions: Nitsche's method
//! MLS functions do not interpolate, so u = ḡ on Γu is imposed weakly by
//! −∫_Γu δu·M(PN) dA + β ∫_Γu δu·M(u − ḡ) dA, M the projector on the constrained components,
//! β = γ·E_ref/h (γ the dimensionless `penalty`, E_ref the material's reference modulus, h the
//! particle spacing). The first term makes the method consistent — the exact solution satisfies
//! the discrete equations for any γ, unlike a pure penalty whose error is O(1/γ) — so the
//! answer settles once γ is large enough for stability, which tests check.

use crate::assembly::PointTerms;
use crate::discretisation::{Discretisation, Point};
use crate::kinematics::{cofactor, cofactor_derivative_dot, first_elasticity, green_lagrange, Tensor2};
use crate::material::Material;
use nalgebra::Vector3;
use std::sync::Arc;

/// An affine field g(X) = A X + c (used for prescribed displacements).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Affine {
    /// A (row-major).
    pub gradient: [[f64; 3]; 3],
    /// c.
    pub offset: [f64; 3],
}

impl Affine {
    /// g(X).
    pub fn at(&self, x: &[f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|i| self.offset[i] + (0..3).map(|j| self.gradient[i][j] * x[j]).sum::<f64>())
    }
}

/// Displacement components prescribed on a boundary face, imposed by Nitsche's method.
#[derive(Clone, Debug)]
pub struct Constraint {
    /// Face index in the discretisation.
    pub face: usize,
    /// Which components are prescribed.
    pub components: [bool; 3],
    /// Prescribed displacement at load factor 1 (scaled by the load factor).
    pub displacement: Affine,
    /// Dimensionless Nitsche stabilisation γ (β = γ E_ref / h).
    pub penalty: f64,
}

/// A load on a boundary face, scaled by the load factor.
#[derive(Clone, Debug)]
pub enum Load {
    /// Dead traction per reference area, fixed direction.
    Traction { face: usize, traction: [f64; 3] },
    /// Follower pressure acting against the outward normal of the current surface.
    Pressure { face: usize, pressure: f64 },
}

/// A boundary-value problem on one discretisation.
#[derive(Clone, Debug)]
pub struct Problem {
    /// Geometry and quadrature.
    pub disc: Arc<Discretisation>,
    /// The material everywhere.
    pub material: Arc<dyn Material>,
    /// Essential conditions.
    pub constraints: Vec<Constraint>,
    /// Loads.
    pub loads: Vec<Load>,
}

/// Displacement u(X) and deformation gradient F(X) at a point.
pub fn field_at(p: &Point, u: &[f64]) -> ([f64; 3], Tensor2) {
    let mut up = [0.0; 3];
    let mut f = Tensor2::identity();
    for (m, &i) in p.shape.index.iter().enumerate() {
        let ui = &u[3 * i as usize..3 * i as usize + 3];
        let g = p.shape.grad[m];
        for r in 0..3 {
            up[r] += p.shape.phi[m] * ui[r];
            for c in 0..3 {
                f[(r, c)] += ui[r] * g[c];
            }
        }
    }
    (up, f)
}

impl Problem {
    /// G and T of every point at displacement `u` and load factor `lambda`.
    pub fn point_terms(&self, u: &[f64], lambda: f64, with_tangent: bool) -> Vec<PointTerms> {
        use rayon::prelude::*;
        self.disc.points.par_iter().map(|p| self.terms_at(p, u, lambda, with_tangent)).collect()
    }

    fn terms_at(&self, p: &Point, u: &[f64], lambda: f64, with_tangent: bool) -> PointTerms {
        let mut out = PointTerms::zero();
        let (up, f) = field_at(p, u);
        let w = p.weight;
        let Some(face) = p.face else {
            let (pk1, a) = self.stress(&f, with_tangent);
            for ia in 0..3 {
                for i in 0..3 {
                    out.g[1 + ia][i] = pk1[(i, ia)] * w;
                }
            }
            if let Some(a) = a {
                let t = out.tangent_mut();
                for i in 0..3 {
                    for ia in 0..3 {
                        for k in 0..3 {
                            for b in 0..3 {
                                t[((1 + ia) * 3 + i) * 12 + k * 4 + 1 + b] = a[((i * 3 + ia) * 3 + k) * 3 + b] * w;
                            }
                        }
                    }
                }
            }
            return out;
        };
        let n = Vector3::from(p.normal);
        for c in self.constraints.iter().filter(|c| c.face == face) {
            let beta = c.penalty * self.material.reference_modulus() / self.disc.spacing;
            let (pk1, a) = self.stress(&f, with_tangent);
            let traction = pk1 * n;
            let g = c.displacement.at(&p.x);
            for i in (0..3).filter(|&i| c.components[i]) {
                out.g[0][i] += (-traction[i] + beta * (up[i] - lambda * g[i])) * w;
                if let Some(a) = &a {
                    let t = out.tangent_mut();
                    for k in 0..3 {
                        for b in 0..3 {
                            let an: f64 = (0..3).map(|ia| a[((i * 3 + ia) * 3 + k) * 3 + b] * n[ia]).sum();
                            t[i * 12 + k * 4 + 1 + b] -= an * w;
                        }
                    }
                    t[i * 12 + i * 4] += beta * w;
                }
            }
        }
        for load in &self.loads {
            match *load {
                Load::Traction { face: lf, traction } if lf == face => {
                    for i in 0..3 {
                        out.g[0][i] -= lambda * traction[i] * w;
                    }
                }
                Load::Pressure { face: lf, pressure } if lf == face => {
                    let pl = lambda * pressure;
                    let area = cofactor(&f) * n;
                    for i in 0..3 {
                        out.g[0][i] += pl * area[i] * w;
                    }
                    if with_tangent {
                        let d = cofactor_derivative_dot(&f, &p.normal);
                        let t = out.tangent_mut();
                        for i in 0..3 {
                            for k in 0..3 {
                                for (b, db) in d.iter().enumerate() {
                                    t[i * 12 + k * 4 + 1 + b] += pl * db[(i, k)] * w;
                                }
                            }
                        }
                    }
                }
                _ => {}
            }
        }
        out
    }

    /// First Piola–Kirchhoff stress P = F S and, if asked, 𝔸 = ∂P/∂F.
    fn stress(&self, f: &Tensor2, with_tangent: bool) -> (Tensor2, Option<[f64; 81]>) {
        let st = self.material.stress_tangent(&green_lagrange(f));
        let a = with_tangent.then(|| first_elasticity(f, &st.stress, &st.tangent));
        (f * st.stress, a)
    }
}
