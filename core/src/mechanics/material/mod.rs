//! Hyperelastic materials: a strain-energy function ψ(E) with its second Piola–Kirchhoff stress
//! S = ∂ψ/∂E and tangent ℂ = ∂²ψ/∂E² (chapter 2–3). Every law implements [`Material`]; the
//! assembly needs nothing else, so laws compose (passive + active in later issues).

pub mod dashpot;
pub mod neo_hookean;
pub mod svk;
pub mod usyk;

pub use neo_hookean::NeoHookean;
pub use svk::StVenantKirchhoff;
pub use usyk::{Usyk, UsykParams};

use crate::mechanics::kinematics::{Tensor2, VOIGT};
use nalgebra::Matrix6;

/// Stress and tangent at one point.
#[derive(Clone, Copy, Debug)]
pub struct StressTangent {
    /// Second Piola–Kirchhoff stress S (stress unit of the model).
    pub stress: Tensor2,
    /// ℂ = ∂S/∂E in Voigt form, acting on engineering-shear strain vectors.
    pub tangent: Matrix6<f64>,
}

/// A hyperelastic law in the reference frame.
pub trait Material: Send + Sync + std::fmt::Debug {
    /// Strain energy per reference volume ψ(E).
    fn energy(&self, e: &Tensor2) -> f64;
    /// S(E) and ℂ(E).
    fn stress_tangent(&self, e: &Tensor2) -> StressTangent;
    /// A representative small-strain stiffness (Young's-modulus-like), used to scale
    /// boundary-condition penalties.
    fn reference_modulus(&self) -> f64;
}

/// The bulk term κ (J ln J − J + 1) of the Usyk law (3.1) and of [`NeoHookean`]: its energy,
/// S = κ J ln J C⁻¹ (DESIGN §5; the text's (3.21) prints a wrong factor) and
/// ℂ = κ [J (ln J + 1) C⁻¹⊗C⁻¹ − J ln J (C⁻¹_IK C⁻¹_JL + C⁻¹_IL C⁻¹_JK)].
/// An inverted point (det C ≤ 0) has infinite energy and no stress.
pub fn bulk(kappa: f64, e: &Tensor2) -> (f64, Tensor2, Matrix6<f64>) {
    let c = 2.0 * e + Tensor2::identity();
    let det = c.determinant();
    if kappa == 0.0 || det <= 0.0 {
        let psi = if kappa == 0.0 { 0.0 } else { f64::INFINITY };
        return (psi, Tensor2::zeros(), Matrix6::zeros());
    }
    let j = det.sqrt();
    let lnj = j.ln();
    let ci = c.try_inverse().expect("det C > 0");
    let psi = kappa * (j * lnj - j + 1.0);
    let s = kappa * j * lnj * ci;
    let tangent = Matrix6::from_fn(|p, q| {
        let ((i, jj), (k, l)) = (VOIGT[p], VOIGT[q]);
        kappa
            * (j * (lnj + 1.0) * ci[(i, jj)] * ci[(k, l)]
                - j * lnj * (ci[(i, k)] * ci[(jj, l)] + ci[(i, l)] * ci[(jj, k)]))
    });
    (psi, s, tangent)
}

/// The material at each quadrature point of a discretisation: one law everywhere (every
/// [`Material`] is a field), or one law per point ([`PointMaterials`], e.g. Usyk with the local
/// fibre frame).
pub trait MaterialField: Send + Sync + std::fmt::Debug {
    /// S and ℂ at point `q` for strain E.
    fn stress_tangent_at(&self, q: usize, e: &Tensor2) -> StressTangent;
    /// A representative modulus, for scaling constraint penalties.
    fn reference_modulus(&self) -> f64;
}

impl<M: Material> MaterialField for M {
    fn stress_tangent_at(&self, _: usize, e: &Tensor2) -> StressTangent {
        self.stress_tangent(e)
    }

    fn reference_modulus(&self) -> f64 {
        Material::reference_modulus(self)
    }
}

/// One law per point, indexed like [`crate::numerics::discretisation::Discretisation::points`].
#[derive(Clone, Debug)]
pub struct PointMaterials<M> {
    laws: Vec<M>,
    reference: f64,
}

impl<M: Material> PointMaterials<M> {
    /// The laws, one per point; the reference modulus is the largest of theirs.
    pub fn new(laws: Vec<M>) -> Self {
        let reference = laws.iter().map(|m| m.reference_modulus()).fold(f64::MIN_POSITIVE, f64::max);
        Self { laws, reference }
    }
}

impl<M: Material> MaterialField for PointMaterials<M> {
    fn stress_tangent_at(&self, q: usize, e: &Tensor2) -> StressTangent {
        self.laws[q].stress_tangent(e)
    }

    fn reference_modulus(&self) -> f64 {
        self.reference
    }
}

#[cfg(test)]
pub(crate) mod testing {
    //! Finite-difference checks every law must pass: S = ∂ψ/∂E and ℂ = ∂S/∂E.
    use super::*;
    use crate::mechanics::kinematics::{to_voigt_stress, VOIGT};

    /// Perturb the Voigt strain component `k` (engineering shear for k ≥ 3) by `h`.
    fn perturb(e: &Tensor2, k: usize, h: f64) -> Tensor2 {
        let (i, j) = VOIGT[k];
        let mut out = *e;
        if i == j {
            out[(i, i)] += h;
        } else {
            out[(i, j)] += 0.5 * h;
            out[(j, i)] += 0.5 * h;
        }
        out
    }

    pub fn check_stress_and_tangent(m: &dyn Material, e: &Tensor2, rtol: f64) {
        let st = m.stress_tangent(e);
        let s = to_voigt_stress(&st.stress);
        let scale_s = s.amax().max(m.reference_modulus() * 1e-3);
        let scale_c = st.tangent.amax();
        for k in 0..6 {
            let h = 1e-6;
            let dpsi = (m.energy(&perturb(e, k, h)) - m.energy(&perturb(e, k, -h))) / (2.0 * h);
            assert!((dpsi - s[k]).abs() <= rtol * scale_s, "stress {k}: fd {dpsi} vs {}", s[k]);
            let sp = to_voigt_stress(&m.stress_tangent(&perturb(e, k, h)).stress);
            let sm = to_voigt_stress(&m.stress_tangent(&perturb(e, k, -h)).stress);
            let col = (sp - sm) / (2.0 * h);
            for r in 0..6 {
                assert!(
                    (col[r] - st.tangent[(r, k)]).abs() <= rtol * scale_c,
                    "tangent ({r},{k}): fd {} vs {}",
                    col[r],
                    st.tangent[(r, k)]
                );
            }
        }
    }
}
