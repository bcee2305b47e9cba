//! Myofibre architecture of the LV wall (4.18–4.26, DESIGN §4).
//!
//! Local orthonormal directions at a wall point: e_c circumferential (increasing φ, i.e.
//! anticlockwise seen from the base, looking towards the apex along −Z), e_l longitudinal
//! (apex → base, tangent to the transmural surface) and e_t = e_c × e_l transmural
//! (endo → epi, the surface normal). The fibre angles are projection angles measured from e_c:
//! e_f = normalise(e_c + tan(α_h) e_l + tan(α_t) e_t), so tan α_h = (e_f·e_l)/(e_f·e_c).
//! (The text's (4.24) swaps the roles of e_c and e_l.) Sheet normal and sheet:
//! e_n = normalise(e_f × e_t), e_s = e_n × e_f (4.25–4.26).

use crate::error::Invalid;
use crate::model::geometry::TruncatedEllipsoid;
use crate::numerics::domain::Domain;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How fibre angles vary through the wall (angles in rad unless the field says deg).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum FibreField {
    /// The thesis's fit (4.18–4.19): α_h = p1 + p2 v, α_t = p3 u (1 − v²), v ∈ [−1, 1]
    /// transmural, u longitudinal (−1 apex, 0 equator).
    Thesis { p1: f64, p2: f64, p3: f64 },
    /// A helix angle linear from endo to epi (degrees), no transverse angle (published
    /// benchmarks, e.g. Land et al. 2015: +90° → −90°).
    LinearHelix { endo_deg: f64, epi_deg: f64 },
}

impl Default for FibreField {
    /// Table 4.3: p1 = 0.3533429174, p2 = −1.147553983, p3 = 0.291993585.
    fn default() -> Self {
        FibreField::Thesis { p1: 0.3533429174, p2: -1.147553983, p3: 0.291993585 }
    }
}

/// Local wall directions (e_c, e_l, e_t) at a parameter point (not at the apex itself).
pub fn wall_directions(g: &TruncatedEllipsoid, xi: [f64; 3]) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let (_, j) = g.map(xi);
    let ec = Vector3::from(j.column(2)).normalize();
    // ξ₂ increases from apex to base; remove any component along e_c (none on a spheroid).
    let dl = Vector3::from(j.column(1));
    let el = (dl - ec * ec.dot(&dl)).normalize();
    let et = ec.cross(&el);
    (ec, el, et)
}

impl FibreField {
    /// Checks the angles, naming the field: finite, and within one turn (|p| ≤ 2π rad,
    /// |angle| ≤ 360°) — larger values are typing errors, not fibre architectures.
    pub fn validate(&self) -> Result<(), Invalid> {
        let (fields, limit, unit) = match *self {
            FibreField::Thesis { p1, p2, p3 } => (vec![("p1", p1), ("p2", p2), ("p3", p3)], 2.0 * PI, "rad"),
            FibreField::LinearHelix { endo_deg, epi_deg } => {
                (vec![("endo_deg", endo_deg), ("epi_deg", epi_deg)], 360.0, "°")
            }
        };
        match fields.into_iter().find(|(_, v)| !(v.is_finite() && v.abs() <= limit)) {
            Some((name, v)) => {
                Err(Invalid::new(name, format!("= {v}: an angle of at most {limit:.4} {unit} in magnitude")))
            }
            None => Ok(()),
        }
    }

    /// (α_h, α_t) at a parameter point.
    pub fn angles(&self, g: &TruncatedEllipsoid, xi: [f64; 3]) -> (f64, f64) {
        let v = 2.0 * xi[0] - 1.0;
        match *self {
            FibreField::Thesis { p1, p2, p3 } => {
                let (theta, _) = g.angles(xi);
                let u = -(theta - PI / 2.0) * 2.0 / PI;
                (p1 + p2 * v, p3 * u * (1.0 - v * v))
            }
            FibreField::LinearHelix { endo_deg, epi_deg } => {
                ((endo_deg + xi[0] * (epi_deg - endo_deg)).to_radians(), 0.0)
            }
        }
    }

    /// The material frame [e_f e_s e_n] (columns) at a parameter point.
    pub fn frame(&self, g: &TruncatedEllipsoid, xi: [f64; 3]) -> Matrix3<f64> {
        let (ec, el, et) = wall_directions(g, xi);
        let (ah, at) = self.angles(g, xi);
        // A helix of ±90° is the longitudinal direction itself (tan is unbounded there).
        let ef = if (ah.abs() - PI / 2.0).abs() < 1e-12 {
            (el * ah.signum() + et * at.tan()).normalize()
        } else {
            (ec + el * ah.tan() + et * at.tan()).normalize()
        };
        let en = ef.cross(&et).normalize();
        let es = en.cross(&ef);
        Matrix3::from_columns(&[ef, es, en])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helix_angle_is_p1_plus_p2_v_and_the_frame_is_orthonormal() {
        let g = TruncatedEllipsoid::table_4_1();
        let f = FibreField::default();
        let FibreField::Thesis { p1, p2, .. } = f else { unreachable!() };
        for (t, v) in [(0.0, -1.0), (0.5, 0.0), (1.0, 1.0)] {
            for l in [0.2, 0.55, 0.9] {
                let xi = [t, l, 0.37];
                let r = f.frame(&g, xi);
                assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
                assert!(r.determinant() > 0.0);
                let (ec, el, _) = wall_directions(&g, xi);
                let ef = r.column(0);
                let helix = (ef.dot(&el) / ef.dot(&ec)).atan();
                assert!((helix - (p1 + p2 * v)).abs() < 1e-12, "v = {v}: {helix} vs {}", p1 + p2 * v);
            }
        }
    }

    #[test]
    fn transmural_direction_points_from_endo_to_epi() {
        let g = TruncatedEllipsoid::table_4_1();
        let xi = [0.5, 0.5, 0.1];
        let (_, _, et) = wall_directions(&g, xi);
        let (x0, _) = g.map([0.0, 0.5, 0.1]);
        let (x1, _) = g.map([1.0, 0.5, 0.1]);
        assert!(et.dot(&(Vector3::from(x1) - Vector3::from(x0))) > 0.0);
    }

    #[test]
    fn linear_helix_spans_its_end_angles() {
        let g = TruncatedEllipsoid::table_4_1();
        let f = FibreField::LinearHelix { endo_deg: 60.0, epi_deg: -60.0 };
        for (t, want) in [(0.0, 60.0f64), (0.5, 0.0), (1.0, -60.0)] {
            let xi = [t, 0.5, 0.0];
            let (ec, el, _) = wall_directions(&g, xi);
            let ef = f.frame(&g, xi).column(0).into_owned();
            assert!(((ef.dot(&el)).atan2(ef.dot(&ec)) - want.to_radians()).abs() < 1e-12);
        }
    }
}
