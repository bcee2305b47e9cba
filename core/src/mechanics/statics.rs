//! The quasi-static total-Lagrangian boundary-value problem (5.11):
//! ∫_Ω P : ∇δu dV − ∫_Γt t̄·δu dA + ∫_Γp p cof(F)N·δu dA + ∫_Γk k (u·N)(δu·N) dA
//! + Nitsche terms on Γu = 0 (the Γk term: an elastic foundation, [`Spring`]).
//!
//! # Essential conditions: consistent collocation penalty
//! MLS functions do not interpolate, so u = ḡ on Γu is imposed by
//! −∫_Γu δu·M(PN) dA + Σ_J β w_J δu(X_J)·M(u(X_J) − ḡ(X_J)),
//! M the projector on the constrained components, X_J the particles on Γu with tributary areas
//! w_J, β = γ·E_ref/h (γ the dimensionless `penalty`, E_ref the material's reference modulus,
//! h the particle spacing).
//! * The boundary integral is Nitsche's consistency term: an exact affine solution satisfies
//!   the discrete equations for every γ, so the patch test is passed exactly.
//! * The penalty acts at the boundary particles only, not at every surface quadrature point:
//!   as many constraints as the particles can honour. Penalising all quadrature points (plain
//!   Nitsche) over-constrains the non-interpolating trial space and locks as γ grows; here the
//!   answer converges like 1/γ to the collocated limit, which tests check.

use crate::mechanics::kinematics::{
    cofactor, cofactor_derivative_dot, deformation_gradient, first_elasticity, green_lagrange, Tensor2,
};
use crate::mechanics::material::MaterialField;
use crate::numerics::assembly::{PointTerms, TestRows};
use crate::numerics::discretisation::{Discretisation, Point, PointKind};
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

/// The dimensionless penalty γ of essential conditions unless a model says otherwise: the
/// answer converges like 1/γ and γ = 1000 is within 1e-4 of the limit (`docs/methods.md`).
pub fn default_penalty() -> f64 {
    1000.0
}

/// Displacement components prescribed on a boundary face (see the module docs for the method).
#[derive(Clone, Debug)]
pub struct Constraint {
    /// Face index in the discretisation.
    pub face: usize,
    /// Which components are prescribed.
    pub components: [bool; 3],
    /// Prescribed displacement at load factor 1 (scaled by the load factor).
    pub displacement: Affine,
    /// Dimensionless penalty γ (β = γ E_ref / h).
    pub penalty: f64,
    /// Only the face's particles on the line `ξ[axis] == value` of it (e.g. the LV's
    /// endocardial base ring, axis 0 at 0); the consistency term then does not apply (a curve
    /// has no surface traction).
    pub edge: Option<(usize, f64)>,
}

impl Constraint {
    /// Components `components` of face `face` held at zero displacement.
    pub fn fixed(face: usize, components: [bool; 3], penalty: f64) -> Self {
        Self { face, components, displacement: Affine::default(), penalty, edge: None }
    }

    fn holds_node(&self, face: usize, xi: &[f64; 3]) -> bool {
        self.face == face && self.edge.is_none_or(|(axis, value)| xi[axis] == value)
    }
}

/// A load on a boundary face, scaled by the load factor.
#[derive(Clone, Debug)]
pub enum Load {
    /// Dead traction per reference area, fixed direction.
    Traction { face: usize, traction: [f64; 3] },
    /// Follower pressure acting against the outward normal of the current surface.
    Pressure { face: usize, pressure: f64 },
}

impl Load {
    /// The face it acts on.
    pub fn face(&self) -> usize {
        match *self {
            Load::Traction { face, .. } | Load::Pressure { face, .. } => face,
        }
    }
}

/// An elastic foundation on a boundary face: a traction −k (u·N) N per reference area along the
/// reference outward normal N, k in kPa/mm (the pericardium's restraint of the epicardium, a
/// linear spring normal to the wall). It is part of the body's response, not a load: the load
/// factor does not scale it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spring {
    /// Face index in the discretisation.
    pub face: usize,
    /// k (kPa/mm).
    pub stiffness: f64,
}

/// A boundary-value problem on one discretisation.
#[derive(Clone, Debug)]
pub struct Problem {
    /// Geometry and quadrature.
    pub disc: Arc<Discretisation>,
    /// The material at every point (one law everywhere, or one per point).
    pub material: Arc<dyn MaterialField>,
    /// Essential conditions.
    pub constraints: Vec<Constraint>,
    /// Loads.
    pub loads: Vec<Load>,
    /// Elastic foundations.
    pub springs: Vec<Spring>,
}

/// Displacement u(X) and its gradient H(X) = ∇u at a point (F = I + H).
pub fn field_at(p: &Point, u: &[f64]) -> ([f64; 3], Tensor2) {
    let (up, h) = p.field(u);
    (up, Tensor2::from_fn(|r, c| h[r][c]))
}

impl Problem {
    /// G and T of every point at displacement `u` and load factor `lambda`.
    pub fn point_terms(&self, u: &[f64], lambda: f64, with_tangent: bool) -> Vec<PointTerms> {
        let mut terms = Vec::new();
        self.point_terms_into(u, lambda, with_tangent, &mut terms);
        terms
    }

    /// [`Self::point_terms`] into `terms`, reusing its tangent buffers (Newton's passes).
    pub fn point_terms_into(&self, u: &[f64], lambda: f64, with_tangent: bool, terms: &mut Vec<PointTerms>) {
        use rayon::prelude::*;
        terms.resize_with(self.disc.points.len(), || PointTerms::zero(TestRows::Value));
        terms
            .par_iter_mut()
            .zip(&self.disc.points)
            .enumerate()
            .for_each(|(q, (out, p))| self.terms_at(q, p, u, lambda, with_tangent, out));
    }

    /// Point terms of ∂R/∂λ at `u`, at the points λ enters (`(point index, terms)`). R is
    /// affine in λ (loads and prescribed displacements scale with it; the interior terms do not
    /// depend on it), so this is R(u, 1) − R(u, 0) there — exact — and every other point
    /// contributes nothing.
    pub fn load_rate_terms(&self, u: &[f64]) -> Vec<(usize, PointTerms)> {
        use rayon::prelude::*;
        self.disc
            .points
            .par_iter()
            .enumerate()
            .filter(|(_, p)| self.scales_with_load(p))
            .map(|(q, p)| {
                let (mut one, mut zero) = (PointTerms::zero(TestRows::Value), PointTerms::zero(TestRows::Value));
                self.terms_at(q, p, u, 1.0, false, &mut one);
                self.terms_at(q, p, u, 0.0, false, &mut zero);
                for (a, b) in one.g.iter_mut().flatten().zip(zero.g.iter().flatten()) {
                    *a -= b;
                }
                (q, one)
            })
            .collect()
    }

    /// Whether a point carries any term: volume points always; boundary points where λ enters
    /// (below) or a surface constraint or spring acts. The free surface's points contribute
    /// nothing and need no field.
    fn carries_terms(&self, p: &Point) -> bool {
        match p.kind {
            PointKind::Volume | PointKind::Bulk => true,
            PointKind::Node(_) => self.scales_with_load(p),
            PointKind::Surface(face) => {
                self.scales_with_load(p)
                    || self.constraints.iter().any(|c| c.face == face && c.edge.is_none())
                    || self.springs.iter().any(|s| s.face == face)
            }
        }
    }

    /// Whether a point's terms depend on λ: constrained nodes (prescribed λ g) and loaded
    /// surface points (λ t, λ p). Elsewhere R(u, 1) − R(u, 0) is exactly zero.
    fn scales_with_load(&self, p: &Point) -> bool {
        match p.kind {
            PointKind::Volume | PointKind::Bulk => false,
            PointKind::Node(face) => self.constraints.iter().any(|c| c.holds_node(face, &p.xi)),
            PointKind::Surface(face) => self.loads.iter().any(|l| l.face() == face),
        }
    }

    /// The terms of point `q` into `out` (reset first).
    fn terms_at(&self, q: usize, p: &Point, u: &[f64], lambda: f64, with_tangent: bool, out: &mut PointTerms) {
        let interior = matches!(p.kind, PointKind::Volume | PointKind::Bulk);
        out.reset(if interior { TestRows::Gradient } else { TestRows::Value });
        if !self.carries_terms(p) {
            return;
        }
        let (up, h) = field_at(p, u);
        let w = p.weight;
        let face = match p.kind {
            PointKind::Volume | PointKind::Bulk => {
                self.volume_terms(q, out, &h, w, with_tangent);
                return;
            }
            PointKind::Node(face) => {
                for c in self.constraints.iter().filter(|c| c.holds_node(face, &p.xi)) {
                    let beta = c.penalty * self.material.reference_modulus() / self.disc.spacing;
                    let g = c.displacement.at(&p.x);
                    for i in (0..3).filter(|&i| c.components[i]) {
                        out.g[0][i] += beta * (up[i] - lambda * g[i]) * w;
                        if with_tangent {
                            out.tangent_mut()[i * 12 + i * 4] += beta * w;
                        }
                    }
                }
                return;
            }
            PointKind::Surface(face) => face,
        };
        let n = Vector3::from(p.normal);
        let f = deformation_gradient(&h);
        for c in self.constraints.iter().filter(|c| c.face == face && c.edge.is_none()) {
            let (pk1, a) = self.stress(q, &h, with_tangent);
            let traction = pk1 * n;
            for i in (0..3).filter(|&i| c.components[i]) {
                out.g[0][i] -= traction[i] * w;
                if let Some(a) = &a {
                    let t = out.tangent_mut();
                    for k in 0..3 {
                        for b in 0..3 {
                            let an: f64 = (0..3).map(|ia| a[((i * 3 + ia) * 3 + k) * 3 + b] * n[ia]).sum();
                            t[i * 12 + k * 4 + 1 + b] -= an * w;
                        }
                    }
                }
            }
        }
        for spring in self.springs.iter().filter(|s| s.face == face) {
            let kw = spring.stiffness * w;
            let un: f64 = (0..3).map(|i| up[i] * n[i]).sum();
            for i in 0..3 {
                out.g[0][i] += kw * un * n[i];
            }
            if with_tangent {
                let t = out.tangent_mut();
                for i in 0..3 {
                    for k in 0..3 {
                        t[i * 12 + k * 4] += kw * n[i] * n[k];
                    }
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
    }

    /// ∫ P : ∇̃δu dV at a volume point: G = Pᵀ w, T = 𝔸 w.
    fn volume_terms(&self, q: usize, out: &mut PointTerms, h: &Tensor2, w: f64, with_tangent: bool) {
        let (pk1, a) = self.stress(q, h, with_tangent);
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
    }

    /// First Piola–Kirchhoff stress P = F S (2.18) and, if asked, 𝔸 = ∂P/∂F, at displacement
    /// gradient H.
    fn stress(&self, q: usize, h: &Tensor2, with_tangent: bool) -> (Tensor2, Option<[f64; 81]>) {
        let f = deformation_gradient(h);
        let st = self.material.stress_tangent_at(q, &green_lagrange(h));
        let a = with_tangent.then(|| first_elasticity(&f, &st.stress, &st.tangent));
        (f * st.stress, a)
    }
}
