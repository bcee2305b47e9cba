//! The contraction: the active law with its activation over the wall and the sarcomere rest
//! lengths it reads the fibre stretch against (3.23–3.31, DESIGN §5) — the part of a heart
//! model that makes it beat. It owns the active law's fittable parameters.

use crate::error::Invalid;
use crate::model::active::{Activation, ActiveLaw, Guccione};
use crate::model::parameters::{parameter_table, Named, ParameterError, Parameters};
use serde::{Deserialize, Serialize};

/// Active law, activation times and sarcomere rest lengths.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Contraction {
    /// Active law (Guccione: Table 7.11 with T_max = 90 kPa by default).
    pub law: ActiveLaw,
    /// Local activation time (synchronous at t = 0 by default).
    pub activation: Activation,
    /// Sarcomere rest length l_R (µm) at the endocardium and epicardium, linear across the wall
    /// (DESIGN §5: 1.78 and 1.91).
    pub rest_sarcomere_um: [f64; 2],
}

impl Default for Contraction {
    fn default() -> Self {
        Self { law: ActiveLaw::default(), activation: Activation::default(), rest_sarcomere_um: [1.78, 1.91] }
    }
}

impl Contraction {
    /// Checks every field; the message names it as in the job file (`active.guccione.…`,
    /// `rest_sarcomere_um[k]`).
    pub fn validate(&self) -> Result<(), Invalid> {
        if let ActiveLaw::Guccione(g) = &self.law {
            g.validate().map_err(|e| Invalid::from(e).within("active.guccione"))?;
        }
        for (k, l) in self.rest_sarcomere_um.into_iter().enumerate() {
            ParameterError::check(&format!("rest_sarcomere_um[{k}]"), l, 0.0, f64::INFINITY)?;
        }
        Ok(())
    }

    /// Sarcomere rest length l_R (µm) at transmural coordinate ξ₀ (0 endo, 1 epi): linear between
    /// [`Self::rest_sarcomere_um`].
    pub fn sarcomere_rest_length(&self, xi0: f64) -> f64 {
        let [endo, epi] = self.rest_sarcomere_um;
        endo + xi0 * (epi - endo)
    }

    /// Whether the contraction can put tension into the wall at end-diastole (t = 0): a
    /// Guccione tension is exactly zero until a point activates, so only an activation before
    /// t = 0, or a law that does not wait for activation, acts on the filling.
    pub fn acts_at_end_diastole(&self) -> bool {
        let earliest = match self.activation {
            Activation::Uniform { time_s } => time_s,
            Activation::Linear { time_s, per_transmural_s, per_longitudinal_s } => {
                time_s + per_transmural_s.min(0.0) + per_longitudinal_s.min(0.0)
            }
        };
        match self.law {
            ActiveLaw::Guccione(_) => earliest.is_nan() || earliest < 0.0,
            ActiveLaw::Constant { .. } => true,
            ActiveLaw::None => false,
        }
    }
}

parameter_table! {
    /// The contraction's parameters: the Guccione law's (its fields, [`Guccione`]) — the
    /// thesis's systolic θ (7.16) holds `t_max_kpa`, `b_per_um` and `m_s_per_um` — and the
    /// activation delays across the wall (s per unit of the normalised coordinate: how much
    /// later the epicardium activates than the endocardium, and the base than the apex; zero:
    /// synchronous activation, the thesis's assumption).
    pub enum ContractionParameter {
        /// T_max (kPa).
        TMax = "t_max_kpa",
        /// The peak intracellular calcium Ca₀ (µM).
        Ca0 = "ca0_um",
        /// (Ca₀)max (µM).
        Ca0Max = "ca0_max_um",
        /// B (1/µm).
        B = "b_per_um",
        /// l₀ (µm).
        L0 = "l0_um",
        /// t₀ (s).
        T0 = "t0_s",
        /// m (s/µm).
        M = "m_s_per_um",
        /// b (s).
        Bs = "b_s",
        /// The rate k_r of the tension's decay after its peak (1/s).
        RelaxationRate = "relaxation_rate_per_s",
        /// The delay t_h of the relaxation's onset after the twitch's peak (s).
        RelaxationDelay = "relaxation_delay_s",
        /// The share ζ of the relaxation duration's length dependence removed (dimensionless).
        RelaxationLengthIndependence = "relaxation_length_independence",
        /// The transmural activation delay (s).
        TransmuralDelay = "activation_transmural_s",
        /// The longitudinal (apex → base) activation delay (s).
        LongitudinalDelay = "activation_longitudinal_s",
    }
}

impl Parameters for Contraction {
    type Id = ContractionParameter;

    /// An activation delay turns a uniform activation into the linear one with the same start
    /// and zero delays (the same activation times exactly).
    fn slot(&mut self, id: ContractionParameter) -> Result<&mut f64, ParameterError> {
        use ContractionParameter as P;
        if let P::TransmuralDelay | P::LongitudinalDelay = id {
            if let Activation::Uniform { time_s } = self.activation {
                self.activation = Activation::Linear { time_s, per_transmural_s: 0.0, per_longitudinal_s: 0.0 };
            }
            let Activation::Linear { per_transmural_s, per_longitudinal_s, .. } = &mut self.activation else {
                unreachable!("made linear above")
            };
            return Ok(if id == P::TransmuralDelay { per_transmural_s } else { per_longitudinal_s });
        }
        let ActiveLaw::Guccione(g) = &mut self.law else {
            return Err(ParameterError::Inapplicable {
                name: id.name().into(),
                why: "needs the Guccione active law".into(),
            });
        };
        let g: &mut Guccione = g;
        Ok(match id {
            P::TMax => &mut g.t_max_kpa,
            P::Ca0 => &mut g.ca0_um,
            P::Ca0Max => &mut g.ca0_max_um,
            P::B => &mut g.b_per_um,
            P::L0 => &mut g.l0_um,
            P::T0 => &mut g.t0_s,
            P::M => &mut g.m_s_per_um,
            P::Bs => &mut g.b_s,
            P::RelaxationRate => &mut g.relaxation_rate_per_s,
            P::RelaxationDelay => &mut g.relaxation_delay_s,
            P::RelaxationLengthIndependence => &mut g.relaxation_length_independence,
            P::TransmuralDelay | P::LongitudinalDelay => unreachable!("set above"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_reads_back_what_was_set() {
        let mut c = Contraction::default();
        for (k, id) in ContractionParameter::all().into_iter().enumerate() {
            c.set(&[(id, 10.0 + k as f64)]).unwrap();
            assert_eq!(c.value(id).unwrap(), 10.0 + k as f64, "{id}");
            assert_eq!(ContractionParameter::from_name(id.name()), Some(id));
        }
        assert!(matches!(ContractionParameter::parse("a"), Err(ParameterError::Unknown { .. })));
        let passive = Contraction { law: ActiveLaw::None, ..c };
        assert!(matches!(passive.value(ContractionParameter::TMax), Err(ParameterError::Inapplicable { .. })));
    }

    #[test]
    fn only_an_early_activation_acts_on_the_filling() {
        let c = Contraction::default();
        assert!(!c.acts_at_end_diastole());
        let early = Activation::Linear { time_s: 0.01, per_transmural_s: -0.02, per_longitudinal_s: 0.0 };
        assert!(Contraction { activation: early, ..c }.acts_at_end_diastole());
        assert!(Contraction { law: ActiveLaw::Constant { tension_kpa: 1.0 }, ..c }.acts_at_end_diastole());
    }
}
