//! Active contraction: the Guccione active stress S_a = T_a M_f (3.23–3.31, corrected in
//! DESIGN §5) added to the passive law at every point of the wall.
//!
//! T_a = T_max Ca0² / (Ca0² + ECa50(l)²) · C_t(l, t), with
//! ECa50 = Ca0max / √(exp(B(l − l0)) − 1) for l > l0 and T_a = 0 for l ≤ l0 (the text's
//! "ECa50 = 0" there would give full tension), C_t = (1 − cos ω)/2,
//! ω = π τ/t0 for 0 ≤ τ < t0, ω = π(τ − t0 + t_r)/t_r for t0 ≤ τ < t0 + t_r, 0 after, with
//! τ = t − t_act and t_r = m l + b (3.28–3.29); l = l_R √(2E_ff + 1) (3.26). The tangent
//! includes T_a's dependence on E_ff through l (in ECa50 and in t_r).
//!
//! An extension (not in the thesis): after the twitch's peak the time course may decay with a
//! time constant of its own, C_t · exp(−k_r (τ − t0)) for τ ≥ t0, a first-order loss of
//! tension at rate k_r = 1/τ_r on top of Guccione's shape — what tension-kinetics models
//! (Niederer et al. 2006, Land et al. 2017: the calcium transient's reuptake and the
//! cross-bridges' detachment, each first order) give, and which the law's single cosine cannot
//! (its decay is tied to t_r = m l + b, whose slope m the systolic fit sets). k_r = 0, the
//! default, is Guccione's law exactly.
//!
//! A second extension: the relaxation's onset set apart from the twitch's peak by a delay t_h —
//! the tension held at its peak (ω = π) for t0 ≤ τ < t0 + t_h, then the relaxation branch and
//! the decay on the clock s = τ − t0 − t_h. Guccione's t_r(l) = t_r(l0) + m (l − l0) grows with
//! the fibres' length, so with t_r(l0) > 0 the law's fastest fall at working lengths is slow
//! (t_r > 0.38 s on the thesis's wall with b = −3 s); a heart that holds its pressure through
//! a long ejection and then relaxes fast needs the onset moved, not t0 (which moves the rise
//! too). t_h = 0, the default, is Guccione's law exactly.
//!
//! A third: the relaxation's duration set apart from the fibres' length by a share ζ of
//! Guccione's length dependence removed, t_r(l) = m l + b − ζ m (l − l0) = t_r(l0) + (1 − ζ) m
//! (l − l0). The law's t_r grows with l (length-dependent relaxation: longer sarcomeres relax
//! later, which the m of the thesis's fit sets at 2 s/µm), so its only duration at working
//! lengths is t_r(l0) plus several hundred ms; tension-kinetics models (Niederer et al. 2006,
//! Land et al. 2017) give a relaxation whose time constants are the calcium reuptake's and the
//! cross-bridges' detachment, with a weak length dependence. ζ = 0, the default, is Guccione's
//! law exactly; ζ = 1 relaxes everywhere over t_r(l0) (still > 0: [`Guccione::validate`]).

use crate::error::ParameterError;
use crate::mechanics::kinematics::{to_voigt_stress, Tensor2};
use crate::mechanics::material::{MaterialField, StressTangent};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Guccione's active-tension parameters (Table 7.11). Sarcomere lengths in µm, times in s,
/// calcium in µM, tension in kPa.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Guccione {
    /// Peak isometric tension T_max (kPa); Table 7.11: 136.9, default 90 (see [`Default`]).
    pub t_max_kpa: f64,
    /// Peak intracellular calcium Ca0 (µM); 4.35.
    pub ca0_um: f64,
    /// Maximum peak calcium (Ca0)max (µM); 4.35.
    pub ca0_max_um: f64,
    /// Shape B of the tension–length relation (µm⁻¹); 2.48.
    pub b_per_um: f64,
    /// Sarcomere length l0 below which no tension develops (µm); 1.58.
    pub l0_um: f64,
    /// Time to peak tension t0 (s); 0.1.
    pub t0_s: f64,
    /// Slope m of the relaxation duration t_r = m l + b (s/µm); Table 7.11: 2.047.
    pub m_s_per_um: f64,
    /// Intercept b of t_r = m l + b (s). Not in the thesis; the default −3.0 s gives
    /// t_r = 0.23 s at l0 and 0.48 s at 1.7 µm, and with the other defaults a 363-particle beat
    /// with IVC / ejection / IVR ≈ 43 / 249 / 572 ms (`docs/verification.md`, "The beat"). Guccione's b = −1.429 s
    /// with the thesis's m gives t_r ≈ 2.5 s, slower than a heartbeat. [`Guccione::validate`]
    /// refuses m·l0 + b ≤ 0: a non-positive t_r drops the tension to zero at t0 discontinuously.
    pub b_s: f64,
    /// Rate k_r of the tension's first-order decay after its peak (1/s); 0 (Guccione's time
    /// course alone) by default.
    #[serde(skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub relaxation_rate_per_s: f64,
    /// Delay t_h (s) between the twitch's peak and the onset of its relaxation: the tension is
    /// held at its peak for t0 ≤ τ < t0 + t_h, and the relaxation branch (and the decay at k_r)
    /// starts at t0 + t_h; 0 (Guccione's time course, which relaxes from its peak) by default.
    #[serde(skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub relaxation_delay_s: f64,
    /// Share ζ ∈ [0, 1] (dimensionless) of the relaxation duration's length dependence removed:
    /// t_r = m l + b − ζ m (l − l0); 0 (Guccione's t_r = m l + b) by default, 1 a duration
    /// t_r(l0) at every length.
    #[serde(skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub relaxation_length_independence: f64,
}

impl Guccione {
    /// The thesis's final values (Table 7.11), with our b = −3.0 s.
    pub const TABLE_7_11: Guccione = Guccione {
        t_max_kpa: 136.9,
        ca0_um: 4.35,
        ca0_max_um: 4.35,
        b_per_um: 2.48,
        l0_um: 1.58,
        t0_s: 0.1,
        m_s_per_um: 2.047,
        b_s: -3.0,
        relaxation_rate_per_s: 0.0,
        relaxation_delay_s: 0.0,
        relaxation_length_independence: 0.0,
    };
}

/// Table 7.11 with T_max = 90 kPa: with the default Windkessel the 363-particle beat then ends
/// its ejection just below the unloaded volume at a physiological pressure (≈ 12.5 kPa), so the
/// loop closes as in the thesis (7.3.4.5). With Table 7.11's 136.9 kPa our wall ejects to 31 ml,
/// far below the unloaded 44 ml (`docs/verification.md`, "The beat").
impl Default for Guccione {
    fn default() -> Self {
        Guccione { t_max_kpa: 90.0, ..Guccione::TABLE_7_11 }
    }
}

/// The active law: Guccione's, or a constant tension for verification problems (Land et al.
/// 2015 Problem 3), or none.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ActiveLaw {
    /// Time- and length-dependent tension (3.23–3.29).
    Guccione(Guccione),
    /// T_a (kPa) at every point and time.
    Constant { tension_kpa: f64 },
    /// Passive only.
    None,
}

impl Default for ActiveLaw {
    fn default() -> Self {
        ActiveLaw::Guccione(Guccione::default())
    }
}

impl Guccione {
    /// Checks every field, naming it.
    pub fn validate(&self) -> Result<(), ParameterError> {
        ParameterError::check("t_max_kpa", self.t_max_kpa, -f64::MIN_POSITIVE, f64::INFINITY)?;
        ParameterError::check("ca0_um", self.ca0_um, 0.0, f64::INFINITY)?;
        ParameterError::check("ca0_max_um", self.ca0_max_um, 0.0, f64::INFINITY)?;
        ParameterError::check("b_per_um", self.b_per_um, 0.0, f64::INFINITY)?;
        ParameterError::check("l0_um", self.l0_um, 0.0, f64::INFINITY)?;
        ParameterError::check("t0_s", self.t0_s, 0.0, f64::INFINITY)?;
        ParameterError::check("m_s_per_um", self.m_s_per_um, f64::NEG_INFINITY, f64::INFINITY)?;
        ParameterError::check("b_s", self.b_s, f64::NEG_INFINITY, f64::INFINITY)?;
        ParameterError::check("relaxation_rate_per_s", self.relaxation_rate_per_s, -f64::MIN_POSITIVE, f64::INFINITY)?;
        ParameterError::check("relaxation_delay_s", self.relaxation_delay_s, -f64::MIN_POSITIVE, f64::INFINITY)?;
        ParameterError::check(
            "relaxation_length_independence",
            self.relaxation_length_independence,
            -f64::MIN_POSITIVE,
            1.0 + f64::EPSILON,
        )?;
        // Tension acts only where l > l0, so t_r(l0) > 0 keeps t_r > 0 wherever it matters;
        // t_r ≤ 0 would drop the tension to zero at t0 discontinuously (no time step resolves it).
        let tr0 = self.relaxation_s(self.l0_um);
        if tr0 > 0.0 {
            return Ok(());
        }
        Err(ParameterError::Inapplicable {
            name: "m_s_per_um".into(),
            why: format!(
                "the relaxation duration t_r = m l0 + b = {tr0:.4} s at l0 = {} µm (m = {} s/µm, b = {} s) must be positive: m > {:.4} s/µm",
                self.l0_um,
                self.m_s_per_um,
                self.b_s,
                -self.b_s / self.l0_um
            ),
        })
    }

    /// Relaxation duration t_r = m l + b (s) at sarcomere length `l` (µm) (3.29), less the
    /// share ζ of its length dependence: − ζ m (l − l0) (zero, bit for bit, at ζ = 0).
    pub fn relaxation_s(&self, l: f64) -> f64 {
        self.m_s_per_um * l + self.b_s - self.relaxation_length_independence * self.m_s_per_um * (l - self.l0_um)
    }

    /// ∂t_r/∂l = (1 − ζ) m (s/µm).
    fn relaxation_slope(&self) -> f64 {
        self.m_s_per_um * (1.0 - self.relaxation_length_independence)
    }

    /// (T_a, ∂T_a/∂l) at sarcomere length `l` (µm) and time since activation `tau` (s).
    pub fn tension(&self, l: f64, tau: f64) -> (f64, f64) {
        if l <= self.l0_um || tau < 0.0 {
            return (0.0, 0.0);
        }
        // Calcium sensitivity: Ca0²/(Ca0² + ECa50²) = Ca0²(e − 1)/(Ca0²(e − 1) + Ca0max²).
        let (c2, cm2) = (self.ca0_um.powi(2), self.ca0_max_um.powi(2));
        let e = (self.b_per_um * (l - self.l0_um)).exp();
        let den = c2 * (e - 1.0) + cm2;
        let (f, df) = (c2 * (e - 1.0) / den, c2 * cm2 * self.b_per_um * e / (den * den));
        // Time course ω(l, τ); only the relaxation branch depends on l (through t_r). A delay
        // t_h holds the peak (ω = π) and shifts the relaxation's clock: s = τ − t0 − t_h.
        let (t0, th) = (self.t0_s, self.relaxation_delay_s);
        let tr = self.relaxation_s(l);
        let pi = std::f64::consts::PI;
        let s = tau - t0 - th;
        let (omega, domega) = if tau < t0 {
            (pi * tau / t0, 0.0)
        } else if s < 0.0 {
            (pi, 0.0)
        } else if tr > 0.0 && tau < t0 + th + tr {
            (pi * (s + tr) / tr, -pi * s / (tr * tr) * self.relaxation_slope())
        } else {
            return (0.0, 0.0);
        };
        let ct = 0.5 * (1.0 - omega.cos());
        let dct = 0.5 * omega.sin() * domega;
        let (t, dt) = (self.t_max_kpa * f * ct, self.t_max_kpa * (df * ct + f * dct));
        if self.relaxation_rate_per_s == 0.0 || s < 0.0 {
            return (t, dt);
        }
        // The decay factor depends on time alone, not on l.
        let decay = (-self.relaxation_rate_per_s * s).exp();
        (t * decay, dt * decay)
    }
}

/// Local activation time t_act (s) over the wall (normalised coordinates: transmural 0 endo → 1
/// epi, longitudinal 0 apex → 1 base): synchronous by default (the thesis's assumption).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Activation {
    /// The same time everywhere (s).
    Uniform { time_s: f64 },
    /// t_act = time_s + per_transmural_s · ξ_transmural + per_longitudinal_s · ξ_longitudinal.
    Linear { time_s: f64, per_transmural_s: f64, per_longitudinal_s: f64 },
}

impl Default for Activation {
    fn default() -> Self {
        Activation::Uniform { time_s: 0.0 }
    }
}

impl Activation {
    /// t_act (s) at normalised coordinates (transmural, longitudinal).
    pub fn at(&self, transmural: f64, longitudinal: f64) -> f64 {
        match *self {
            Activation::Uniform { time_s } => time_s,
            Activation::Linear { time_s, per_transmural_s, per_longitudinal_s } => {
                time_s + per_transmural_s * transmural + per_longitudinal_s * longitudinal
            }
        }
    }
}

/// What the active law needs at one quadrature point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FibreSite {
    /// Reference fibre direction e_f (unit).
    pub fibre: Vector3<f64>,
    /// Sarcomere rest length l_R (µm).
    pub rest_length_um: f64,
    /// Activation time t_act (s).
    pub activation_s: f64,
}

/// One site per point of `disc` that carries active stress — volume and surface points (the
/// surface ones for the Nitsche traction); the bulk points of a reduced rule and boundary nodes
/// carry none. `site` gives the fibre, rest length and activation time at a point.
pub fn sites(
    disc: &crate::numerics::discretisation::Discretisation,
    site: impl Fn(&crate::numerics::discretisation::Point) -> FibreSite,
) -> Vec<Option<FibreSite>> {
    use crate::numerics::discretisation::PointKind;
    disc.points.iter().map(|p| matches!(p.kind, PointKind::Volume | PointKind::Surface(_)).then(|| site(p))).collect()
}

/// Passive law plus S_a = T_a(l, t) M_f at time `time_s`: the material of one instant of the
/// beat. Points without a site (the bulk points of a reduced rule, boundary nodes) carry the
/// passive part only.
#[derive(Clone, Debug)]
pub struct Contracting {
    /// The passive field.
    pub passive: Arc<dyn MaterialField>,
    /// Per point, indexed like the discretisation's points.
    pub sites: Arc<Vec<Option<FibreSite>>>,
    /// The active law.
    pub law: ActiveLaw,
    /// Time since the start of the beat (s).
    pub time_s: f64,
}

impl Contracting {
    /// (T_a, ∂T_a/∂E_ff) at a site for fibre strain `eff`.
    pub fn tension(&self, site: &FibreSite, eff: f64) -> (f64, f64) {
        match self.law {
            ActiveLaw::None => (0.0, 0.0),
            ActiveLaw::Constant { tension_kpa } => (tension_kpa, 0.0),
            ActiveLaw::Guccione(g) => {
                let stretch2 = 2.0 * eff + 1.0;
                if stretch2 <= 0.0 {
                    return (0.0, 0.0);
                }
                let l = site.rest_length_um * stretch2.sqrt();
                let (t, dt_dl) = g.tension(l, self.time_s - site.activation_s);
                // dl/dE_ff = l_R² / l.
                (t, dt_dl * site.rest_length_um * site.rest_length_um / l)
            }
        }
    }
}

impl MaterialField for Contracting {
    fn stress_tangent_at(&self, q: usize, e: &Tensor2) -> StressTangent {
        let mut st = self.passive.stress_tangent_at(q, e);
        if let Some(site) = &self.sites[q] {
            let mf = site.fibre * site.fibre.transpose();
            let (t, dt) = self.tension(site, site.fibre.dot(&(e * site.fibre)));
            st.stress += t * mf;
            // ∂E_ff/∂ε = Voigt(M_f) on engineering-shear strain vectors.
            let m = to_voigt_stress(&mf);
            st.tangent += dt * m * m.transpose();
        }
        st
    }

    fn reference_modulus(&self) -> f64 {
        self.passive.reference_modulus()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::kinematics::VOIGT;
    use crate::mechanics::material::{Usyk, UsykParams};

    fn contracting(time_s: f64) -> Contracting {
        let fibre = Vector3::new(0.6, 0.64, 0.48).normalize();
        let frame = crate::model::fibres::FibreField::default()
            .frame(&crate::model::geometry::TruncatedEllipsoid::table_4_1(), [0.3, 0.6, 0.2]);
        Contracting {
            passive: Arc::new(Usyk { params: UsykParams::default(), frame }),
            sites: Arc::new(vec![Some(FibreSite { fibre, rest_length_um: 1.85, activation_s: 0.01 })]),
            law: ActiveLaw::default(),
            time_s,
        }
    }

    /// ℂ = ∂S/∂E by central differences, including T_a's l-dependence in ECa50 (contraction)
    /// and in t_r (relaxation).
    #[test]
    fn tangent_matches_finite_differences_in_contraction_and_relaxation() {
        let e = Tensor2::new(0.08, 0.02, -0.03, 0.02, -0.04, 0.05, -0.03, 0.05, 0.06);
        let decaying = ActiveLaw::Guccione(Guccione { relaxation_rate_per_s: 15.0, ..Guccione::default() });
        let delayed = ActiveLaw::Guccione(Guccione {
            relaxation_delay_s: 0.1,
            relaxation_rate_per_s: 15.0,
            ..Guccione::default()
        });
        let shortened = ActiveLaw::Guccione(Guccione { relaxation_length_independence: 0.6, ..Guccione::default() });
        let cases = [0.05, 0.2, 0.3].map(|t| (t, ActiveLaw::default())).into_iter().chain([
            (0.3, decaying),
            (0.15, delayed),
            (0.35, delayed),
            (0.2, shortened),
        ]);
        for (time_s, law) in cases {
            let m = Contracting { law, ..contracting(time_s) };
            let st = m.stress_tangent_at(0, &e);
            let (_, dt) =
                m.tension(&m.sites[0].unwrap(), m.sites[0].unwrap().fibre.dot(&(e * m.sites[0].unwrap().fibre)));
            if time_s > 0.15 {
                assert!(dt.abs() > 1.0, "relaxation depends on l at t = {time_s}: {dt}");
            }
            let h = 1e-6;
            for k in 0..6 {
                let (i, j) = VOIGT[k];
                let mut d = Tensor2::zeros();
                let v = if i == j { h } else { 0.5 * h };
                d[(i, j)] = v;
                d[(j, i)] = v;
                let sp = to_voigt_stress(&m.stress_tangent_at(0, &(e + d)).stress);
                let sm = to_voigt_stress(&m.stress_tangent_at(0, &(e - d)).stress);
                let col = (sp - sm) / (2.0 * h);
                for r in 0..6 {
                    let scale = st.tangent.amax();
                    assert!(
                        (col[r] - st.tangent[(r, k)]).abs() <= 1e-6 * scale,
                        "t = {time_s}: ({r},{k}) fd {} vs {}",
                        col[r],
                        st.tangent[(r, k)]
                    );
                }
            }
        }
    }

    #[test]
    fn tension_follows_the_time_course() {
        let g = Guccione::default();
        let l = 2.0;
        let peak = g.tension(l, g.t0_s).0;
        // Full calcium activation factor at l: Ca0²(e − 1)/(Ca0²(e − 1) + Ca0max²).
        let e = (g.b_per_um * (l - g.l0_um)).exp();
        let f = (e - 1.0) / e;
        assert!((peak - g.t_max_kpa * f).abs() < 1e-9 * peak, "{peak}");
        assert!((g.tension(l, 0.5 * g.t0_s).0 - 0.5 * peak).abs() < 1e-9 * peak);
        let tr = g.relaxation_s(l);
        assert!((g.tension(l, g.t0_s + 0.5 * tr).0 - 0.5 * peak).abs() < 1e-9 * peak);
        assert_eq!(g.tension(l, g.t0_s + tr + 1e-9).0, 0.0);
        assert_eq!(g.tension(l, -1e-9).0, 0.0);
        assert_eq!(g.tension(g.l0_um, g.t0_s).0, 0.0, "no tension at or below l0");
    }

    /// With k_r the relaxation branch's logarithmic slope is Guccione's less k_r (central
    /// differences of ln T_a against the law without it), and the peak and the rise are
    /// untouched.
    #[test]
    fn the_relaxation_rate_decays_the_tension_at_its_own_time_constant() {
        let g = Guccione::default();
        let k = Guccione { relaxation_rate_per_s: 12.0, ..g };
        let l = 2.0;
        for tau in [0.3 * g.t0_s, g.t0_s] {
            assert_eq!(k.tension(l, tau), g.tension(l, tau));
        }
        let h = 1e-5;
        let slope =
            |law: &Guccione, tau: f64| (law.tension(l, tau + h).0.ln() - law.tension(l, tau - h).0.ln()) / (2.0 * h);
        for tau in [g.t0_s + 0.05, g.t0_s + 0.2] {
            let extra = slope(&k, tau) - slope(&g, tau);
            assert!((extra + 12.0).abs() < 1e-5, "at {tau}: {extra}");
        }
        let err = Guccione { relaxation_rate_per_s: -1.0, ..g }.validate().unwrap_err();
        assert_eq!(err.name(), "relaxation_rate_per_s");
    }

    /// The delay holds the peak for t_h and then runs Guccione's relaxation (with the decay)
    /// on a clock shifted by t_h: T(τ; t_h) = T(τ − t_h; 0) after the onset, T(t0) during the
    /// hold, the rise untouched; t_h = 0 is the law bit for bit.
    #[test]
    fn the_relaxation_delay_holds_the_peak_and_shifts_the_relaxation() {
        let g = Guccione { relaxation_rate_per_s: 8.0, ..Guccione::default() };
        let d = Guccione { relaxation_delay_s: 0.15, ..g };
        let l = 2.0;
        let peak = g.tension(l, g.t0_s);
        for tau in [0.02, 0.07] {
            assert_eq!(d.tension(l, tau), g.tension(l, tau));
        }
        for tau in [g.t0_s, g.t0_s + 0.05, g.t0_s + 0.149] {
            assert!((d.tension(l, tau).0 - peak.0).abs() < 1e-12 * peak.0, "hold at {tau}");
        }
        for tau in [0.27, 0.4, 0.6] {
            let (a, b) = (d.tension(l, tau), g.tension(l, tau - 0.15));
            assert!(
                (a.0 - b.0).abs() < 1e-9 * peak.0 && (a.1 - b.1).abs() < 1e-9 * peak.0.max(1.0),
                "at {tau}: {a:?} vs {b:?}"
            );
        }
        let zero = Guccione { relaxation_delay_s: 0.0, ..g };
        for tau in [0.05, 0.1, 0.2, 0.5, 1.0] {
            assert_eq!(zero.tension(l, tau), g.tension(l, tau));
        }
        assert_eq!(Guccione { relaxation_delay_s: -0.1, ..g }.validate().unwrap_err().name(), "relaxation_delay_s");
    }

    /// ζ removes that share of t_r's length dependence: t_r(l) = t_r(l0) + (1 − ζ) m (l − l0) in
    /// closed form, ζ = 0 is the law bit for bit, ζ = 1 relaxes over t_r(l0) at every length, and
    /// ζ outside [0, 1] is refused, naming it.
    #[test]
    fn the_length_independence_shortens_the_relaxation_at_working_lengths() {
        let g = Guccione::default();
        for zeta in [0.0, 0.3, 1.0] {
            let k = Guccione { relaxation_length_independence: zeta, ..g };
            for l in [1.7, 1.9, 2.2] {
                let tr0 = g.m_s_per_um * g.l0_um + g.b_s;
                let want = tr0 + (1.0 - zeta) * g.m_s_per_um * (l - g.l0_um);
                assert!((k.relaxation_s(l) - want).abs() < 1e-12, "ζ {zeta}, l {l}");
                // Half the peak halfway through the (shorter) relaxation.
                let peak = k.tension(l, g.t0_s).0;
                assert!((k.tension(l, g.t0_s + 0.5 * want).0 - 0.5 * peak).abs() < 1e-9 * peak);
            }
        }
        let zero = Guccione { relaxation_length_independence: 0.0, ..g };
        for (l, tau) in [(1.7, 0.05), (1.9, 0.2), (2.2, 0.6)] {
            assert_eq!(zero.tension(l, tau), g.tension(l, tau));
        }
        for zeta in [-0.1, 1.1] {
            let err = Guccione { relaxation_length_independence: zeta, ..g }.validate().unwrap_err();
            assert_eq!(err.name(), "relaxation_length_independence");
        }
        assert!(Guccione { relaxation_length_independence: 1.0, ..g }.validate().is_ok());
    }

    #[test]
    fn tension_acts_along_the_fibre_only() {
        let m = Contracting { law: ActiveLaw::Constant { tension_kpa: 60.0 }, ..contracting(0.1) };
        let passive = m.passive.stress_tangent_at(0, &Tensor2::zeros()).stress;
        let s = m.stress_tangent_at(0, &Tensor2::zeros()).stress - passive;
        let f = m.sites[0].unwrap().fibre;
        assert!((f.dot(&(s * f)) - 60.0).abs() < 1e-12);
        let other = f.cross(&Vector3::z()).normalize();
        assert!(other.dot(&(s * other)).abs() < 1e-12);
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let err = Guccione { t0_s: 0.0, ..Guccione::default() }.validate().unwrap_err();
        assert_eq!(err.name(), "t0_s");
    }

    /// m l0 + b ≤ 0 is refused, naming m and the least m that keeps t_r(l0) positive.
    #[test]
    fn a_relaxation_duration_that_is_not_positive_at_l0_is_refused() {
        let g = Guccione::default();
        let edge = -g.b_s / g.l0_um;
        let err = Guccione { m_s_per_um: edge * (1.0 - 1e-9), ..g }.validate().unwrap_err();
        assert_eq!(err.name(), "m_s_per_um");
        assert!(err.to_string().contains(&format!("m > {edge:.4}")), "{err}");
        assert!(Guccione { m_s_per_um: edge * (1.0 + 1e-9), ..g }.validate().is_ok());
    }
}
