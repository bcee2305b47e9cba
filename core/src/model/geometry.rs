//! The truncated ellipsoidal LV wall (chapter 4, DESIGN §4).
//!
//! Parameter coordinates: ξ₁ ∈ [0, 1] transmural (endo → epi), ξ₂ ∈ [0, 1] longitudinal
//! (apex → base), ξ₃ ∈ [0, 1) circumferential (periodic). Each transmural surface is a
//! spheroid of short radius a(ξ₁) and long radius c(ξ₁):
//! X = a sin θ cos φ, Y = a sin θ sin φ, Z = c cos θ, with θ = π − ξ₂ (π − θ_base), the base
//! plane Z = H cutting it at θ_base = arccos(H / c), and φ = 2π ξ₃. The apex is θ = π (Z < 0).
//! (The text prints the y and z formulas (4.2–4.3) wrongly.)
//!
//! * Confocal (Table 4.1): a = C sinh η, c = C cosh η, η linear from η_endo to η_epi.
//! * Radii (Land et al. 2015): a and c linear in ξ₁ between the endo and epi radii.

use crate::error::Invalid;
use crate::numerics::domain::{BoundaryFace, Counts, Domain, Lattice};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How the wall's transmural surfaces are defined (lengths in mm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum Shape {
    /// Confocal prolate spheroids: focal length C and η_endo < η_epi (dimensionless).
    Confocal { focal_length_mm: f64, eta_endo: f64, eta_epi: f64 },
    /// Short and long radii of the endo- and epicardium (non-confocal in general).
    Radii { endo_short_mm: f64, endo_long_mm: f64, epi_short_mm: f64, epi_long_mm: f64 },
}

/// A truncated ellipsoidal wall with its base plane at Z = H.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TruncatedEllipsoid {
    /// The transmural surfaces.
    pub shape: Shape,
    /// Height H of the base plane above the equator (mm).
    pub base_height_mm: f64,
}

impl TruncatedEllipsoid {
    /// The canine LV of Table 4.1: H = 24.8 mm, C = 43.0 mm, η_endo = 0.37, η_epi = 0.68.
    pub fn table_4_1() -> Self {
        Self { shape: Shape::Confocal { focal_length_mm: 43.0, eta_endo: 0.37, eta_epi: 0.68 }, base_height_mm: 24.8 }
    }

    /// The same wall with every length multiplied by `s` (a similar ellipsoid: the cavity's
    /// volume × s³, the wall's thickness × s, the shape unchanged).
    pub fn scaled(&self, s: f64) -> Self {
        let shape = match self.shape {
            Shape::Confocal { focal_length_mm, eta_endo, eta_epi } => {
                Shape::Confocal { focal_length_mm: s * focal_length_mm, eta_endo, eta_epi }
            }
            Shape::Radii { endo_short_mm, endo_long_mm, epi_short_mm, epi_long_mm } => Shape::Radii {
                endo_short_mm: s * endo_short_mm,
                endo_long_mm: s * endo_long_mm,
                epi_short_mm: s * epi_short_mm,
                epi_long_mm: s * epi_long_mm,
            },
        };
        Self { shape, base_height_mm: s * self.base_height_mm }
    }

    /// Radii (a, c) at transmural ξ₁ and their derivatives.
    pub fn radii(&self, t: f64) -> (f64, f64, f64, f64) {
        match self.shape {
            Shape::Confocal { focal_length_mm: cf, eta_endo, eta_epi } => {
                let d = eta_epi - eta_endo;
                let eta = eta_endo + t * d;
                (cf * eta.sinh(), cf * eta.cosh(), cf * eta.cosh() * d, cf * eta.sinh() * d)
            }
            Shape::Radii { endo_short_mm, endo_long_mm, epi_short_mm, epi_long_mm } => (
                endo_short_mm + t * (epi_short_mm - endo_short_mm),
                endo_long_mm + t * (epi_long_mm - endo_long_mm),
                epi_short_mm - endo_short_mm,
                epi_long_mm - endo_long_mm,
            ),
        }
    }

    /// Checks the shape, naming the field and the reason.
    pub fn validate(&self) -> Result<(), Invalid> {
        let h = self.base_height_mm;
        match self.shape {
            Shape::Confocal { focal_length_mm, eta_endo, eta_epi } => {
                if !(focal_length_mm.is_finite() && focal_length_mm > 0.0) {
                    return Err(Invalid::new(
                        "shape.focal_length_mm",
                        format!("= {focal_length_mm}: must be positive"),
                    ));
                }
                if !(eta_endo > 0.0 && eta_endo < eta_epi && eta_epi.is_finite()) {
                    return Err(Invalid::new(
                        "shape.eta_endo",
                        format!("= {eta_endo}, eta_epi = {eta_epi}: need 0 < eta_endo < eta_epi"),
                    ));
                }
            }
            Shape::Radii { endo_short_mm, endo_long_mm, epi_short_mm, epi_long_mm } => {
                if !(endo_short_mm > 0.0 && endo_long_mm > 0.0) {
                    return Err(Invalid::new("shape.endo_short_mm, endo_long_mm", "must be positive"));
                }
                if !(epi_short_mm > endo_short_mm
                    && epi_long_mm > endo_long_mm
                    && epi_long_mm.is_finite()
                    && epi_short_mm.is_finite())
                {
                    return Err(Invalid::new(
                        "shape",
                        "the epicardium must enclose the endocardium (epi radii > endo radii)",
                    ));
                }
            }
        }
        let (_, c_endo, _, _) = self.radii(0.0);
        if !(h.is_finite() && h > -c_endo && h < c_endo) {
            let why = format!("= {h}: the base must cut the endocardium (|H| < {c_endo:.3} mm)");
            return Err(Invalid::new("base_height_mm", why));
        }
        Ok(())
    }

    /// Closed-form volume enclosed by the spheroid (a, c) between its apex and the base plane:
    /// π a² (H − H³/(3c²) + 2c/3).
    pub fn cap_volume(a: f64, c: f64, h: f64) -> f64 {
        PI * a * a * (h - h * h * h / (3.0 * c * c) + 2.0 * c / 3.0)
    }

    /// Unloaded cavity volume (endocardium up to the base plane), closed form (mm³).
    pub fn cavity_volume(&self) -> f64 {
        let (a, c, _, _) = self.radii(0.0);
        Self::cap_volume(a, c, self.base_height_mm)
    }

    /// Wall volume, closed form (mm³).
    pub fn wall_volume(&self) -> f64 {
        let (a, c, _, _) = self.radii(1.0);
        Self::cap_volume(a, c, self.base_height_mm) - self.cavity_volume()
    }

    /// θ of the base at transmural ξ₁, and dθ_base/dξ₁.
    fn theta_base(&self, t: f64) -> (f64, f64) {
        let (_, c, _, dc) = self.radii(t);
        let h = self.base_height_mm / c;
        let th = h.clamp(-1.0, 1.0).acos();
        // d/dt arccos(H/c) = (H/c²) c' / √(1 − (H/c)²)
        (th, self.base_height_mm / (c * c) * dc / (1.0 - h * h).sqrt())
    }

    /// Prolate coordinates (θ, φ) of a parameter point.
    pub fn angles(&self, xi: [f64; 3]) -> (f64, f64) {
        let (tb, _) = self.theta_base(xi[0]);
        (PI - xi[1] * (PI - tb), 2.0 * PI * xi[2])
    }
}

impl Domain for TruncatedEllipsoid {
    fn map(&self, xi: [f64; 3]) -> ([f64; 3], Matrix3<f64>) {
        let (a, c, da, dc) = self.radii(xi[0]);
        let (tb, dtb) = self.theta_base(xi[0]);
        let (theta, phi) = self.angles(xi);
        let (st, ct, sp, cp) = (theta.sin(), theta.cos(), phi.sin(), phi.cos());
        let x = [a * st * cp, a * st * sp, c * ct];
        // ∂/∂θ and ∂/∂φ of the surface point, and the chain through θ(ξ₁, ξ₂).
        let d_theta = [a * ct * cp, a * ct * sp, -c * st];
        let d_phi = [-a * st * sp, a * st * cp, 0.0];
        let dth_dxi1 = xi[1] * dtb;
        let dth_dxi2 = -(PI - tb);
        let mut j = Matrix3::zeros();
        let d_radius = [da * st * cp, da * st * sp, dc * ct];
        for r in 0..3 {
            j[(r, 0)] = d_radius[r] + d_theta[r] * dth_dxi1;
            j[(r, 1)] = d_theta[r] * dth_dxi2;
            j[(r, 2)] = d_phi[r] * 2.0 * PI;
        }
        (x, j)
    }

    fn boundary(&self) -> Vec<BoundaryFace> {
        vec![
            BoundaryFace { axis: 0, side: 0, name: "endo".into() },
            BoundaryFace { axis: 0, side: 1, name: "epi".into() },
            BoundaryFace { axis: 1, side: 1, name: "base".into() },
        ]
    }

    fn periodic(&self) -> [bool; 3] {
        [false, false, true]
    }

    /// `n = [transmural, longitudinal rings, circumferential]`: per transmural layer one apex
    /// particle plus `n[1]` rings of `n[2]` (the last ring on the base): 363 = 3 × (15 × 8 + 1).
    fn lattice(&self, n: Counts) -> Lattice {
        let mut xi = Vec::with_capacity(n[0] * (n[1] * n[2] + 1));
        let mut axis = Vec::new();
        for i in 0..n[0] {
            let t = i as f64 / (n[0] - 1) as f64;
            axis.push((xi.len(), 2));
            xi.push([t, 0.0, 0.0]);
            for j in 1..=n[1] {
                for k in 0..n[2] {
                    xi.push([t, j as f64 / n[1] as f64, k as f64 / n[2] as f64]);
                }
            }
        }
        Lattice {
            xi,
            spacing: [1.0 / (n[0] - 1) as f64, 1.0 / n[1] as f64, 1.0 / n[2] as f64],
            axis,
            cells: [n[0] - 1, n[1], n[2]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_4_1_cavity_volume_closed_form() {
        // π a² (H − H³/3c² + 2c/3) with a = 43 sinh 0.37, c = 43 cosh 0.37, H = 24.8 mm.
        let v = TruncatedEllipsoid::table_4_1().cavity_volume();
        assert!((v - 44_144.14).abs() < 0.1, "{v}");
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        for g in [
            TruncatedEllipsoid::table_4_1(),
            TruncatedEllipsoid {
                shape: Shape::Radii { endo_short_mm: 7.0, endo_long_mm: 17.0, epi_short_mm: 10.0, epi_long_mm: 20.0 },
                base_height_mm: 5.0,
            },
        ] {
            let xi = [0.3, 0.6, 0.2];
            let (_, j) = g.map(xi);
            for c in 0..3 {
                let (mut p, mut m) = (xi, xi);
                p[c] += 1e-6;
                m[c] -= 1e-6;
                let (xp, xm) = (g.map(p).0, g.map(m).0);
                for r in 0..3 {
                    let fd = (xp[r] - xm[r]) / 2e-6;
                    assert!((fd - j[(r, c)]).abs() < 1e-6 * (1.0 + fd.abs()), "({r},{c}): {fd} vs {}", j[(r, c)]);
                }
            }
        }
    }

    #[test]
    fn base_lies_on_the_base_plane_and_apex_on_the_axis() {
        let g = TruncatedEllipsoid::table_4_1();
        for t in [0.0, 0.5, 1.0] {
            assert!((g.map([t, 1.0, 0.3]).0[2] - 24.8).abs() < 1e-12);
            let apex = g.map([t, 0.0, 0.7]).0;
            assert!(apex[0].abs() < 1e-12 && apex[1].abs() < 1e-12 && apex[2] < 0.0);
        }
    }

    #[test]
    fn preset_counts_match_the_thesis() {
        let g = TruncatedEllipsoid::table_4_1();
        assert_eq!(g.lattice([3, 15, 8]).xi.len(), 363);
        assert_eq!(g.lattice([4, 30, 24]).xi.len(), 2884);
    }

    #[test]
    fn impossible_shapes_are_rejected_by_name() {
        let bad = TruncatedEllipsoid {
            shape: Shape::Confocal { focal_length_mm: 43.0, eta_endo: 0.7, eta_epi: 0.68 },
            base_height_mm: 24.8,
        };
        assert!(bad.validate().unwrap_err().to_string().contains("eta_endo"));
        let above = TruncatedEllipsoid { base_height_mm: 60.0, ..TruncatedEllipsoid::table_4_1() };
        assert!(above.validate().unwrap_err().to_string().contains("base_height_mm"));
    }
}
