//! Nearly incompressible neo-Hookean law, ψ = μ/2 (J^(−2/3) I₁ − 3) + κ (J ln J − J + 1): the
//! isotropic reference solid of finite-strain verification problems (the thick-walled sphere
//! under internal pressure has a closed-form pressure–radius relation for it), with the same
//! bulk term as the Usyk law (3.1).

use super::{bulk, Material, StressTangent};
use crate::error::ParameterError;
use crate::mechanics::kinematics::{Tensor2, VOIGT};
use nalgebra::Matrix6;
use serde::{Deserialize, Serialize};

/// Neo-Hookean solid with a deviatoric–volumetric split.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NeoHookean {
    /// Shear modulus μ (kPa).
    pub shear_modulus: f64,
    /// Bulk penalty κ (kPa); κ ≫ μ makes the solid nearly incompressible.
    pub bulk_modulus: f64,
}

impl NeoHookean {
    /// Checks μ > 0 and κ ≥ 0, naming the field.
    pub fn validate(&self) -> Result<(), ParameterError> {
        ParameterError::check("shear_modulus", self.shear_modulus, 0.0, f64::INFINITY)?;
        ParameterError::check("bulk_modulus", self.bulk_modulus, -f64::MIN_POSITIVE, f64::INFINITY)
    }

    /// The part a point integrates when the bulk term has its own reduced rule (as
    /// [`super::UsykParams::part`]).
    pub fn part(&self, reduced_bulk: bool, bulk_point: bool) -> Self {
        match (reduced_bulk, bulk_point) {
            (false, _) => *self,
            (true, true) => Self { shear_modulus: 0.0, ..*self },
            (true, false) => Self { bulk_modulus: 0.0, ..*self },
        }
    }

    /// (J^(−2/3), I₁, C⁻¹), or `None` for an inverted point.
    fn invariants(e: &Tensor2) -> Option<(f64, f64, Tensor2)> {
        let c = 2.0 * e + Tensor2::identity();
        let det = c.determinant();
        (det > 0.0).then(|| (det.powf(-1.0 / 3.0), c.trace(), c.try_inverse().expect("det C > 0")))
    }
}

impl Material for NeoHookean {
    fn energy(&self, e: &Tensor2) -> f64 {
        let iso = match Self::invariants(e) {
            Some((j23, i1, _)) => 0.5 * self.shear_modulus * (j23 * i1 - 3.0),
            None => f64::INFINITY,
        };
        iso + bulk(self.bulk_modulus, e).0
    }

    fn stress_tangent(&self, e: &Tensor2) -> StressTangent {
        let (_, s_vol, c_vol) = bulk(self.bulk_modulus, e);
        let Some((j23, i1, ci)) = Self::invariants(e) else {
            return StressTangent { stress: s_vol, tangent: c_vol };
        };
        let mu = self.shear_modulus;
        // S = μ J^(−2/3) (I − I₁/3 C⁻¹); ℂ = 2 ∂S/∂C =
        // 2μ J^(−2/3) [−⅓ (I⊗C⁻¹ + C⁻¹⊗I) + I₁/9 C⁻¹⊗C⁻¹ + I₁/6 (C⁻¹_IK C⁻¹_JL + C⁻¹_IL C⁻¹_JK)].
        let stress = mu * j23 * (Tensor2::identity() - i1 / 3.0 * ci) + s_vol;
        let delta = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
        let tangent = Matrix6::from_fn(|p, q| {
            let ((i, j), (k, l)) = (VOIGT[p], VOIGT[q]);
            2.0 * mu
                * j23
                * (-(delta(i, j) * ci[(k, l)] + ci[(i, j)] * delta(k, l)) / 3.0
                    + i1 / 9.0 * ci[(i, j)] * ci[(k, l)]
                    + i1 / 6.0 * (ci[(i, k)] * ci[(j, l)] + ci[(i, l)] * ci[(j, k)]))
        }) + c_vol;
        StressTangent { stress, tangent }
    }

    fn reference_modulus(&self) -> f64 {
        // 3μ (Young's modulus of the incompressible solid) plus κ, as the Usyk law's
        // 2A b_ff + A_comp: additive, so each part of a split law keeps a positive scale.
        3.0 * self.shear_modulus + self.bulk_modulus
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::material::testing::check_stress_and_tangent;

    #[test]
    fn stress_and_tangent_match_finite_differences() {
        let m = NeoHookean { shear_modulus: 10.0, bulk_modulus: 200.0 };
        let e = Tensor2::new(0.3, 0.05, -0.04, 0.05, -0.1, 0.08, -0.04, 0.08, 0.15);
        check_stress_and_tangent(&m, &e, 1e-7);
    }

    #[test]
    fn small_strain_limit_is_linear_elasticity() {
        // Simple shear γ: S_12 → μ γ; volumetric ε I: S_11 → 3κ ε.
        let m = NeoHookean { shear_modulus: 10.0, bulk_modulus: 200.0 };
        let g = 1e-7;
        let shear = m.stress_tangent(&Tensor2::new(0.0, 0.5 * g, 0.0, 0.5 * g, 0.0, 0.0, 0.0, 0.0, 0.0)).stress;
        assert!((shear[(0, 1)] / (10.0 * g) - 1.0).abs() < 1e-6);
        let vol = m.stress_tangent(&(g * Tensor2::identity())).stress;
        assert!((vol[(0, 0)] / (3.0 * 200.0 * g) - 1.0).abs() < 1e-5);
    }

    #[test]
    fn isochoric_energy_is_zero_at_rest_and_unaffected_by_dilatation() {
        let m = NeoHookean { shear_modulus: 10.0, bulk_modulus: 0.0 };
        assert_eq!(m.energy(&Tensor2::zeros()), 0.0);
        // Pure dilatation F = s I: E = (s² − 1)/2 I.
        assert!(m.energy(&(0.5 * (1.3f64.powi(2) - 1.0) * Tensor2::identity())).abs() < 1e-12);
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let err = NeoHookean { shear_modulus: -1.0, bulk_modulus: 1.0 }.validate().unwrap_err();
        assert_eq!(err.name(), "shear_modulus");
    }
}
