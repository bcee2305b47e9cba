//! The cavity: its volume V(u) = −∫_endo (z − H) (cof F N)_z dA over the current endocardium
//! with the exact derivative dV/du (DESIGN §6), and the pressure–volume points of a filling.
//! A leaf every part of the beat can use without reaching into the model.

use crate::mechanics::kinematics::{cofactor, cofactor_derivative_dot, deformation_gradient};
use crate::mechanics::statics::field_at;
use crate::numerics::discretisation::{Discretisation, Point, PointKind};
use serde::{Deserialize, Serialize};

/// One point of the filling curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PvPoint {
    /// Cavity pressure (kPa).
    #[serde(rename = "pressure_kPa")]
    pub pressure_kpa: f64,
    /// Cavity volume (mm³).
    pub volume_mm3: f64,
}

/// Cavity volume V = −∫_endo (z − H) (cof F N)_z dA over the current endocardium (the base
/// plane z = H closes the cavity and adds nothing), and dV/du (length 3N).
pub fn cavity_volume(disc: &Discretisation, u: &[f64], base_height: f64) -> (f64, Vec<f64>) {
    let endo = disc.face("endo").expect("an endocardium");
    let mut v = 0.0;
    let mut grad = vec![0.0; u.len()];
    for p in disc.points.iter().filter(|p| p.kind == PointKind::Surface(endo)) {
        volume_point(p, u, base_height, &mut v, &mut grad);
    }
    (v, grad)
}

fn volume_point(p: &Point, u: &[f64], h: f64, v: &mut f64, grad: &mut [f64]) {
    let (up, grad_u) = field_at(p, u);
    let f = deformation_gradient(&grad_u);
    let n = nalgebra::Vector3::from(p.normal);
    let area_z = (cofactor(&f) * n)[2];
    let height = p.x[2] + up[2] - h;
    *v -= height * area_z * p.weight;
    let d = cofactor_derivative_dot(&f, &p.normal);
    for (m, &i) in p.shape.index.iter().enumerate() {
        let (phi, g) = (p.shape.phi[m], p.shape.grad[m]);
        for k in 0..3 {
            let mut dv = if k == 2 { phi * area_z } else { 0.0 };
            for (b, db) in d.iter().enumerate() {
                dv += height * db[(2, k)] * g[b];
            }
            grad[3 * i as usize + k] -= dv * p.weight;
        }
    }
}
