//! St Venant–Kirchhoff: ψ = ½λ (tr E)² + μ E:E, S = λ tr(E) I + 2μ E (2.49). The law of the
//! thesis's cantilever (section 7.2); valid for large rotations, small strains.

use super::{Material, StressTangent};
use crate::mechanics::kinematics::Tensor2;
use nalgebra::Matrix6;
use serde::{Deserialize, Serialize};

/// Isotropic St Venant–Kirchhoff law given by Young's modulus and Poisson's ratio.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
pub struct StVenantKirchhoff {
    /// Young's modulus E (stress unit of the model).
    pub youngs_modulus: f64,
    /// Poisson's ratio ν (dimensionless, −1 < ν < 0.5).
    pub poisson_ratio: f64,
}

impl StVenantKirchhoff {
    /// Lamé constants (λ, μ).
    pub fn lame(&self) -> (f64, f64) {
        let (e, nu) = (self.youngs_modulus, self.poisson_ratio);
        (e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), e / (2.0 * (1.0 + nu)))
    }

    /// Checks that the law is positive definite; names the bad field.
    pub fn validate(&self) -> Result<(), crate::error::ParameterError> {
        crate::error::ParameterError::check("youngs_modulus", self.youngs_modulus, 0.0, f64::INFINITY)?;
        crate::error::ParameterError::check("poisson_ratio", self.poisson_ratio, -1.0, 0.5)
    }
}

impl Material for StVenantKirchhoff {
    fn energy(&self, e: &Tensor2) -> f64 {
        let (l, m) = self.lame();
        let tr = e.trace();
        0.5 * l * tr * tr + m * e.component_mul(e).sum()
    }

    fn stress_tangent(&self, e: &Tensor2) -> StressTangent {
        let (l, m) = self.lame();
        let stress = l * e.trace() * Tensor2::identity() + 2.0 * m * e;
        let mut tangent = Matrix6::zeros();
        for i in 0..3 {
            for j in 0..3 {
                tangent[(i, j)] = l;
            }
            tangent[(i, i)] += 2.0 * m;
            tangent[(i + 3, i + 3)] = m;
        }
        StressTangent { stress, tangent }
    }

    fn reference_modulus(&self) -> f64 {
        self.youngs_modulus
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::material::testing::check_stress_and_tangent;

    #[test]
    fn stress_and_tangent_match_finite_differences() {
        let m = StVenantKirchhoff { youngs_modulus: 2100.0, poisson_ratio: 0.3 };
        let e = Tensor2::new(0.1, 0.02, -0.03, 0.02, -0.05, 0.04, -0.03, 0.04, 0.07);
        check_stress_and_tangent(&m, &e, 1e-7);
    }

    #[test]
    fn uniaxial_stress_gives_youngs_modulus() {
        // Small uniaxial stress state: E11 = σ/E, E22 = E33 = −νσ/E.
        let m = StVenantKirchhoff { youngs_modulus: 2100.0, poisson_ratio: 0.3 };
        let s = 1e-3;
        let e = Tensor2::from_diagonal(&nalgebra::Vector3::new(s / 2100.0, -0.3 * s / 2100.0, -0.3 * s / 2100.0));
        let st = m.stress_tangent(&e);
        assert!((st.stress[(0, 0)] - s).abs() < 1e-15);
        assert!(st.stress[(1, 1)].abs() < 1e-15);
    }
}
