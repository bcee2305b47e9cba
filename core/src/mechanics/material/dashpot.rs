//! A Kelvin–Voigt dashpot in parallel with a material field: S = S_e(E) + η Ė, the strain rate
//! by backward Euler over the time step, Ė = (E − E_n)/h, so ℂ = ℂ_e + (η/h) 𝕀 (𝕀 the
//! symmetric identity: S_IJ = c E_IJ is c on the Voigt normal rows and c/2 on the shear rows,
//! which act on engineering shear strains). It is the wall's viscosity: a stress that resists
//! the rate of deformation, zero at rest, so a quasi-static filling never sees it and a beat
//! sees it most where the wall moves fastest (rapid filling, ejection).

use super::{MaterialField, StressTangent};
use crate::mechanics::kinematics::{green_lagrange, Tensor2};
use crate::numerics::discretisation::Discretisation;
use std::sync::Arc;

/// `inner` with a dashpot of viscosity η (stress unit × s) over one step of length h (s) from
/// the strains `previous` (one per point of the discretisation).
#[derive(Clone, Debug)]
pub struct Dashpot {
    inner: Arc<dyn MaterialField>,
    /// η/h (stress unit).
    rate_modulus: f64,
    previous: Arc<Vec<Tensor2>>,
}

impl Dashpot {
    /// The dashpot of viscosity `eta` over a step of `h` seconds from displacement `u_previous`
    /// on `disc` (its Green–Lagrange strain at every point is the step's start).
    pub fn over_step(
        inner: Arc<dyn MaterialField>,
        eta: f64,
        h: f64,
        disc: &Discretisation,
        u_previous: &[f64],
    ) -> Self {
        use rayon::prelude::*;
        let previous = disc
            .points
            .par_iter()
            .map(|p| {
                let h = p.field(u_previous).1;
                green_lagrange(&Tensor2::from_fn(|r, c| h[r][c]))
            })
            .collect();
        Self::from_strains(inner, eta / h, Arc::new(previous))
    }

    /// The dashpot with modulus η/h = `rate_modulus` and the step's starting strains.
    pub fn from_strains(inner: Arc<dyn MaterialField>, rate_modulus: f64, previous: Arc<Vec<Tensor2>>) -> Self {
        Self { inner, rate_modulus, previous }
    }
}

impl MaterialField for Dashpot {
    fn stress_tangent_at(&self, q: usize, e: &Tensor2) -> StressTangent {
        let mut st = self.inner.stress_tangent_at(q, e);
        let c = self.rate_modulus;
        st.stress += c * (e - self.previous[q]);
        for k in 0..3 {
            st.tangent[(k, k)] += c;
            st.tangent[(k + 3, k + 3)] += 0.5 * c;
        }
        st
    }

    fn reference_modulus(&self) -> f64 {
        self.inner.reference_modulus()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::kinematics::to_voigt_stress;
    use crate::mechanics::material::StVenantKirchhoff;

    /// S − S_e = (η/h)(E − E_n) exactly, zero at the step's start, and ℂ against central
    /// differences of S in every Voigt direction (engineering shear on the shear rows).
    #[test]
    fn the_dashpot_adds_the_rate_stress_and_its_exact_tangent() {
        let svk: Arc<dyn MaterialField> = Arc::new(StVenantKirchhoff { youngs_modulus: 100.0, poisson_ratio: 0.3 });
        let e_n = Tensor2::new(0.02, 0.01, -0.005, 0.01, -0.03, 0.004, -0.005, 0.004, 0.05);
        let e = Tensor2::new(0.05, 0.02, 0.01, 0.02, -0.01, -0.002, 0.01, -0.002, 0.08);
        let d = Dashpot::from_strains(svk.clone(), 40.0, Arc::new(vec![e_n]));
        let extra = d.stress_tangent_at(0, &e).stress - svk.stress_tangent_at(0, &e).stress;
        assert!((extra - 40.0 * (e - e_n)).amax() < 1e-13);
        assert!((d.stress_tangent_at(0, &e_n).stress - svk.stress_tangent_at(0, &e_n).stress).amax() == 0.0);
        let c = d.stress_tangent_at(0, &e).tangent;
        for k in 0..6 {
            let (i, j) = crate::mechanics::kinematics::VOIGT[k];
            let h = 1e-6;
            let shift = |s: f64| {
                let mut x = e;
                x[(i, j)] += if i == j { s } else { 0.5 * s };
                if i != j {
                    x[(j, i)] += 0.5 * s;
                }
                to_voigt_stress(&d.stress_tangent_at(0, &x).stress)
            };
            let col = (shift(h) - shift(-h)) / (2.0 * h);
            assert!((col - c.column(k)).amax() < 1e-6 * c.amax(), "column {k}: {col} vs {}", c.column(k));
        }
    }
}
