//! The Usyk orthotropic passive law (3.1–3.2, DESIGN §5):
//! ψ = A/2 (e^Q − 1) + A_comp (J ln J − J + 1),
//! Q = b_ff E_ff² + b_ss E_ss² + b_nn E_nn² + 2 b_fs E_fs² + 2 b_fn E_fn² + 2 b_sn E_sn²,
//! with E in the local fibre–sheet–normal frame. The invariant form (3.7) uses a1…a6; the
//! conversion is [`UsykParams::from_invariant`] (the thesis's (3.18–3.20) are garbled; DESIGN
//! §5 gives the corrected relations). The Guccione transversely isotropic law is the special
//! case b_ss = b_nn = b_sn = b_t, b_fs = b_fn = b_fst ([`UsykParams::guccione`]).
//!
//! The volumetric stress is S_vol = A_comp J ln J C⁻¹ (the text's (3.21) prints a wrong
//! factor); stresses and tangents are derived from ψ and checked against finite differences.

use super::{bulk, Material, StressTangent};
use crate::error::{Invalid, ParameterError};
use crate::mechanics::kinematics::{from_voigt_stress, Tensor2, VOIGT};
use nalgebra::{Matrix6, Vector6};
use serde::{Deserialize, Serialize};

/// Usyk parameters (stresses in kPa, exponents dimensionless). In JSON the exponent weights are
/// given either as `b` [b_ff, b_ss, b_nn, b_fs, b_fn, b_sn] or as `invariant` [a1 … a6] (3.7).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(try_from = "UsykSpec")]
pub struct UsykParams {
    /// Stiffness scale A (kPa); Table 7.4: 0.301.
    pub a: f64,
    /// Bulk penalty A_comp (kPa); Table 7.4: 98.8.
    pub a_comp: f64,
    /// Exponent weights [b_ff, b_ss, b_nn, b_fs, b_fn, b_sn] (dimensionless).
    pub b: [f64; 6],
}

/// The JSON form of [`UsykParams`].
#[derive(Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct UsykSpec {
    a: f64,
    a_comp: f64,
    b: Option<[f64; 6]>,
    invariant: Option<[f64; 6]>,
}

impl TryFrom<UsykSpec> for UsykParams {
    type Error = Invalid;

    fn try_from(s: UsykSpec) -> Result<Self, Invalid> {
        match (s.b, s.invariant) {
            (Some(b), None) => Ok(Self { a: s.a, a_comp: s.a_comp, b }),
            (None, Some(c)) => Ok(Self::from_invariant(s.a, s.a_comp, c)),
            _ => Err(Invalid::new(
                "b, invariant",
                "give exactly one of `b` [b_ff, b_ss, b_nn, b_fs, b_fn, b_sn] and `invariant` [a1 … a6]",
            )),
        }
    }
}

impl Default for UsykParams {
    /// Table 7.4: A = 0.301 kPa, A_comp = 98.8 kPa, a1…a6 = −6.21, −5.11, 9.07, 12, 12, −5.33.
    fn default() -> Self {
        Self::from_invariant(0.301, 98.8, [-6.21, -5.11, 9.07, 12.0, 12.0, -5.33])
    }
}

impl UsykParams {
    /// From the invariant-form coefficients a1…a6 (3.7):
    /// a1 = b_ff − b_fs − b_fn + b_sn, a2 = b_ss − b_fs + b_fn − b_sn,
    /// a3 = b_nn + b_fs − b_fn − b_sn, a4 = b_fs + b_fn − b_sn, a5 = b_fs − b_fn + b_sn,
    /// a6 = −b_fs + b_fn + b_sn.
    pub fn from_invariant(a: f64, a_comp: f64, c: [f64; 6]) -> Self {
        let b_fs = 0.5 * (c[3] + c[4]);
        let b_fn = 0.5 * (c[3] + c[5]);
        let b_sn = 0.5 * (c[4] + c[5]);
        let b_ff = c[0] + b_fs + b_fn - b_sn;
        let b_ss = c[1] + b_fs - b_fn + b_sn;
        let b_nn = c[2] - b_fs + b_fn + b_sn;
        Self { a, a_comp, b: [b_ff, b_ss, b_nn, b_fs, b_fn, b_sn] }
    }

    /// The invariant-form coefficients a1…a6.
    pub fn invariant(&self) -> [f64; 6] {
        let [ff, ss, nn, fs, fnn, sn] = self.b;
        [ff - fs - fnn + sn, ss - fs + fnn - sn, nn + fs - fnn - sn, fs + fnn - sn, fs - fnn + sn, -fs + fnn + sn]
    }

    /// Guccione's transversely isotropic law: b_f, b_t (= b_ss = b_nn = b_sn), b_fs (= b_fn).
    pub fn guccione(c: f64, a_comp: f64, b_f: f64, b_t: f64, b_fs: f64) -> Self {
        Self { a: c, a_comp, b: [b_f, b_t, b_t, b_fs, b_fs, b_t] }
    }

    /// Checks A > 0, A_comp ≥ 0, b_ij ≥ 0, naming the field.
    pub fn validate(&self) -> Result<(), ParameterError> {
        ParameterError::check("a", self.a, 0.0, f64::INFINITY)?;
        ParameterError::check("a_comp", self.a_comp, -f64::MIN_POSITIVE, f64::INFINITY)?;
        for (name, v) in ["b_ff", "b_ss", "b_nn", "b_fs", "b_fn", "b_sn"].iter().zip(self.b) {
            ParameterError::check(name, v, -f64::MIN_POSITIVE, f64::INFINITY)?;
        }
        Ok(())
    }

    /// The part of the law a point integrates: all of it, or — when the bulk term has its own
    /// reduced rule — the fibrous part at ordinary volume points and the bulk part at bulk
    /// points (see `discretisation::Settings::bulk_order`).
    pub fn part(&self, reduced_bulk: bool, bulk_point: bool) -> Self {
        match (reduced_bulk, bulk_point) {
            (false, _) => *self,
            (true, true) => Self { a: 0.0, ..*self },
            (true, false) => Self { a_comp: 0.0, ..*self },
        }
    }

    /// Weights c_k of Q = Σ_k c_k ε_k² on the local Voigt strain with engineering shears
    /// (2 b_fs E_fs² = ½ b_fs γ_fs²).
    fn voigt_weights(&self) -> [f64; 6] {
        let [ff, ss, nn, fs, fnn, sn] = self.b;
        // Voigt order [ff, ss, nn, sn, fn, fs].
        [ff, ss, nn, 0.5 * sn, 0.5 * fnn, 0.5 * fs]
    }
}

/// The Usyk law at one material point: parameters and the local frame R = [e_f e_s e_n].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Usyk {
    /// Parameters.
    pub params: UsykParams,
    /// Columns e_f, e_s, e_n (orthonormal).
    pub frame: Tensor2,
}

/// Engineering-shear Voigt vector of a symmetric tensor.
fn strain_voigt(e: &Tensor2) -> Vector6<f64> {
    Vector6::from_fn(|k, _| {
        let (i, j) = VOIGT[k];
        if i == j {
            e[(i, j)]
        } else {
            2.0 * e[(i, j)]
        }
    })
}

impl Usyk {
    /// T with ε_local = T ε_global (engineering-shear Voigt vectors), for Ē = Rᵀ E R.
    fn transform(&self) -> Matrix6<f64> {
        let mut t = Matrix6::zeros();
        for k in 0..6 {
            let (i, j) = VOIGT[k];
            let mut unit = Tensor2::zeros();
            if i == j {
                unit[(i, i)] = 1.0;
            } else {
                unit[(i, j)] = 0.5;
                unit[(j, i)] = 0.5;
            }
            t.set_column(k, &strain_voigt(&(self.frame.transpose() * unit * self.frame)));
        }
        t
    }
}

impl Material for Usyk {
    fn energy(&self, e: &Tensor2) -> f64 {
        let el = strain_voigt(&(self.frame.transpose() * e * self.frame));
        let w = self.params.voigt_weights();
        let q: f64 = (0..6).map(|k| w[k] * el[k] * el[k]).sum();
        0.5 * self.params.a * (q.exp() - 1.0) + bulk(self.params.a_comp, e).0
    }

    fn stress_tangent(&self, e: &Tensor2) -> StressTangent {
        let t = self.transform();
        let el = t * strain_voigt(e);
        let w = self.params.voigt_weights();
        let q: f64 = (0..6).map(|k| w[k] * el[k] * el[k]).sum();
        let ae = self.params.a * q.exp();
        // Local: s̄_k = A e^Q c_k ε̄_k, ℂ̄_kl = A e^Q (c_k δ_kl + 2 c_k ε̄_k c_l ε̄_l).
        let sl = Vector6::from_fn(|k, _| ae * w[k] * el[k]);
        let cl = Matrix6::from_fn(|k, l| ae * (if k == l { w[k] } else { 0.0 } + 2.0 * w[k] * el[k] * w[l] * el[l]));
        let (_, s_vol, c_vol) = bulk(self.params.a_comp, e);
        let stress = from_voigt_stress(&(t.transpose() * sl)) + s_vol;
        let tangent = t.transpose() * cl * t + c_vol;
        StressTangent { stress, tangent }
    }

    fn reference_modulus(&self) -> f64 {
        // Small-strain fibre stiffness ≈ 2 A b_ff, plus the bulk term.
        2.0 * self.params.a * self.params.b[0] + self.params.a_comp
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::material::testing::check_stress_and_tangent;
    use nalgebra::{Rotation3, Vector3};

    fn frame() -> Tensor2 {
        Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8)), 0.9).into_inner()
    }

    fn strain() -> Tensor2 {
        Tensor2::new(0.08, 0.02, -0.03, 0.02, -0.05, 0.04, -0.03, 0.04, 0.06)
    }

    #[test]
    fn stress_and_tangent_match_finite_differences() {
        let m = Usyk { params: UsykParams::default(), frame: frame() };
        check_stress_and_tangent(&m, &strain(), 1e-6);
        check_stress_and_tangent(&m, &(0.3 * strain()), 1e-6);
    }

    #[test]
    fn invariant_coefficients_round_trip_and_match_table_7_4() {
        let p = UsykParams::default();
        let a = p.invariant();
        for (x, y) in a.iter().zip([-6.21, -5.11, 9.07, 12.0, 12.0, -5.33]) {
            assert!((x - y).abs() < 1e-12);
        }
        assert!(p.b.iter().all(|b| *b > 0.0), "Table 7.4 gives a convex law: {:?}", p.b);
        let q = UsykParams { a: 1.0, a_comp: 2.0, b: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0] };
        let back = UsykParams::from_invariant(1.0, 2.0, q.invariant());
        for k in 0..6 {
            assert!((back.b[k] - q.b[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn rotating_frame_and_strain_together_rotates_the_stress() {
        let rot = Rotation3::from_euler_angles(0.4, -1.1, 0.7).into_inner();
        let a = Usyk { params: UsykParams::default(), frame: frame() };
        let b = Usyk { params: UsykParams::default(), frame: rot * frame() };
        let e = strain();
        let (sa, sb) = (a.stress_tangent(&e).stress, b.stress_tangent(&(rot * e * rot.transpose())).stress);
        assert!((rot * sa * rot.transpose() - sb).norm() < 1e-12 * sa.norm());
    }

    #[test]
    fn superposed_rotation_rotates_the_cauchy_stress() {
        let m = Usyk { params: UsykParams::default(), frame: frame() };
        let f = Tensor2::new(1.1, 0.1, 0.0, -0.05, 0.95, 0.1, 0.02, 0.0, 1.05);
        let q = Rotation3::from_euler_angles(1.0, 0.2, -0.6).into_inner();
        let cauchy = |f: &Tensor2| {
            let s = m.stress_tangent(&crate::mechanics::kinematics::green_lagrange(&(f - Tensor2::identity()))).stress;
            f * s * f.transpose() / f.determinant()
        };
        let (s1, s2) = (cauchy(&f), cauchy(&(q * f)));
        assert!((q * s1 * q.transpose() - s2).norm() < 1e-12 * s1.norm());
    }

    #[test]
    fn guccione_is_transversely_isotropic() {
        // Rotating the sheet and normal about the fibre leaves the stress unchanged.
        let p = UsykParams::guccione(0.876, 50.0, 18.48, 3.58, 1.627);
        let base = Tensor2::identity();
        let spun = Rotation3::from_axis_angle(&Vector3::x_axis(), 0.7).into_inner();
        let e = strain();
        let (sa, sb) =
            (Usyk { params: p, frame: base }.stress_tangent(&e), Usyk { params: p, frame: spun }.stress_tangent(&e));
        let e_rot = spun.transpose() * e * spun;
        let sc = Usyk { params: p, frame: base }.stress_tangent(&e_rot);
        assert!((spun * sc.stress * spun.transpose() - sb.stress).norm() < 1e-12 * sa.stress.norm());
    }

    #[test]
    fn json_takes_either_b_or_invariant_coefficients() {
        let b: UsykParams = serde_json::from_str(r#"{"a": 1, "a_comp": 2, "b": [1, 2, 3, 4, 5, 6]}"#).unwrap();
        let a: UsykParams =
            serde_json::from_str(&format!(r#"{{"a": 1, "a_comp": 2, "invariant": {:?}}}"#, b.invariant())).unwrap();
        assert!(a.b.iter().zip(b.b).all(|(x, y)| (x - y).abs() < 1e-12));
        assert!(serde_json::from_str::<UsykParams>(r#"{"a": 1, "a_comp": 2}"#)
            .unwrap_err()
            .to_string()
            .contains("exactly one"));
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let p = UsykParams { a: -1.0, ..UsykParams::default() };
        assert_eq!(p.validate().unwrap_err().name(), "a");
        let p = UsykParams { b: [1.0, 1.0, -1.0, 1.0, 1.0, 1.0], ..UsykParams::default() };
        assert_eq!(p.validate().unwrap_err().name(), "b_nn");
    }
}
