//! Three-element Windkessel afterload (3.35, 5.35–5.45; DESIGN §6):
//! P_lv = P_c + R0 I, C dP_c/dt = I − P_c/R, with the aortic flow I = −dV/dt during ejection;
//! optionally four-element, with an inertance L in series with R0 (the "serial" topology of
//! Stergiopulos et al. 1999: the blood mass in the proximal aorta), P_lv = P_c + R0 I + L dI/dt.
//! L = 0, the default, is the three-element model exactly.
//!
//! An outflow pressure loss K between the ventricle and the Windkessel's input — the aortic
//! valve, the outflow tract or a narrowing — may be added: the Bernoulli drop of a jet through
//! an effective orifice of area A, ΔP = ½ρ(I/A)², i.e. P_lv = P_ao + K I|I| with K = ρ/(2A²)
//! (ρ = 1.06·10⁻⁶ kg/mm³: K = 5.3·10⁻⁷/A² kPa·s²/mm⁶ for A in mm², ≈ 6·10⁻¹² for a healthy
//! 3 cm² valve, whose 300 ml/s peak flow then loses 0.5 kPa). P_ao = P_c + R0 I (+ L dI/dt)
//! is what a catheter in the ascending aorta reads, downstream of the loss. K = 0, the
//! default, is the model without it exactly. So may an outflow inertance L_o there — the blood
//! between the ventricle and the catheter, the unsteady term of Bernoulli's equation,
//! ΔP = ρ ∫ ∂v/∂t ds: P_lv = P_ao + K I|I| + L_o dI/dt, L_o = ρ ℓ/A for a column of length ℓ
//! and area A (≈ 7·10⁻⁸ kPa·s²/mm³ for 2 cm of a 3 cm² outflow tract). Decelerating flow makes
//! it negative, so the ventricle's pressure falls below the catheter's before the flow stops.
//! On the ventricle it acts as L does (the sum L + L_o enters the step); only the catheter tells
//! them apart. L_o = 0, the default, is the model without it exactly. The loss makes P_lv quadratic in V: the step's
//! side condition carries it ([`crate::mechanics::side`]) and Newton linearises it at every iterate.
//!
//! Discretised implicitly with variable-step BDF2 (backward Euler on the first step of a
//! phase): given the cavity volume at the end of a step, the flow, the capacitor pressure and
//! hence the LV pressure follow, and P_lv is an affine function of V. The cycle solves that
//! relation together with the mechanics every step ([`crate::model::cycle`]), so nothing is lagged.

use crate::mechanics::side::{FlowLoss, SideCondition};
use crate::model::parameters::{parameter_table, ParameterError, Parameters};
use serde::{Deserialize, Serialize};

/// Windkessel parameters (Table 7.12, with a higher peripheral resistance by default).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Windkessel {
    /// Arterial compliance C (mm³/kPa); Table 7.12: 4476.2.
    pub compliance_mm3_per_kpa: f64,
    /// Peripheral resistance R (kPa·s/mm³); Table 7.12: 8.13e-5, default 1.2e-4.
    pub resistance_kpa_s_per_mm3: f64,
    /// Characteristic (aortic) resistance R0 (kPa·s/mm³); 6.43e-6.
    pub characteristic_resistance_kpa_s_per_mm3: f64,
    /// Arterial inertance L in series with R0 (kPa·s²/mm³); 0 (three elements) by default.
    #[serde(skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub inertance_kpa_s2_per_mm3: f64,
    /// Outflow pressure loss K of P_lv = P_ao + K I|I| (kPa·s²/mm⁶); 0 (no loss) by default.
    #[serde(skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub outflow_loss_kpa_s2_per_mm6: f64,
    /// Outflow inertance L_o between the ventricle and the aortic catheter, P_lv = P_ao + K I|I|
    /// + L_o dI/dt (kPa·s²/mm³); 0 (none) by default.
    #[serde(skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub outflow_inertance_kpa_s2_per_mm3: f64,
}

impl Windkessel {
    /// The thesis's final values (Table 7.12).
    pub const TABLE_7_12: Windkessel = Windkessel {
        compliance_mm3_per_kpa: 4476.2,
        resistance_kpa_s_per_mm3: 8.13e-5,
        characteristic_resistance_kpa_s_per_mm3: 6.43e-6,
        inertance_kpa_s2_per_mm3: 0.0,
        outflow_loss_kpa_s2_per_mm6: 0.0,
        outflow_inertance_kpa_s2_per_mm3: 0.0,
    };
}

/// Table 7.12 with R = 1.2e-4 kPa·s/mm³: with the default (weaker) active tension it keeps the
/// end-systolic pressure physiological (≈ 12.5 kPa, 94 mmHg) while the loop closes
/// ([`crate::model::active::Guccione`]'s default).
impl Default for Windkessel {
    fn default() -> Self {
        Windkessel { resistance_kpa_s_per_mm3: 1.2e-4, ..Windkessel::TABLE_7_12 }
    }
}

parameter_table! {
    /// The Windkessel's parameters (its fields).
    pub enum WindkesselParameter {
        /// C (mm³/kPa).
        Compliance = "compliance_mm3_per_kpa",
        /// R (kPa·s/mm³).
        Resistance = "resistance_kpa_s_per_mm3",
        /// R₀ (kPa·s/mm³).
        CharacteristicResistance = "characteristic_resistance_kpa_s_per_mm3",
        /// L (kPa·s²/mm³).
        Inertance = "inertance_kpa_s2_per_mm3",
        /// K (kPa·s²/mm⁶).
        OutflowLoss = "outflow_loss_kpa_s2_per_mm6",
        /// L_o (kPa·s²/mm³).
        OutflowInertance = "outflow_inertance_kpa_s2_per_mm3",
    }
}

impl Parameters for Windkessel {
    type Id = WindkesselParameter;

    fn slot(&mut self, id: WindkesselParameter) -> Result<&mut f64, ParameterError> {
        use WindkesselParameter as P;
        Ok(match id {
            P::Compliance => &mut self.compliance_mm3_per_kpa,
            P::Resistance => &mut self.resistance_kpa_s_per_mm3,
            P::CharacteristicResistance => &mut self.characteristic_resistance_kpa_s_per_mm3,
            P::Inertance => &mut self.inertance_kpa_s2_per_mm3,
            P::OutflowLoss => &mut self.outflow_loss_kpa_s2_per_mm6,
            P::OutflowInertance => &mut self.outflow_inertance_kpa_s2_per_mm3,
        })
    }
}

/// Backward-difference weights for y′ at the end of a step of length `h`: y′ ≈ (c₀ y_new +
/// c₁ y_now + c₂ y_before)/h — BDF2 for a variable step (`previous` = the step before, if any)
/// or backward Euler.
pub fn bdf_weights(h: f64, previous: Option<f64>) -> [f64; 3] {
    match previous {
        None => [1.0, -1.0, 0.0],
        Some(hp) => {
            let w = h / hp;
            [(1.0 + 2.0 * w) / (1.0 + w), -(1.0 + w), w * w / (1.0 + w)]
        }
    }
}

/// History of one quantity at the last two accepted times.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct History {
    /// Value at the current time t_n.
    pub now: f64,
    /// Value at t_{n−1} and the step length t_n − t_{n−1}, if there was a step.
    pub before: Option<(f64, f64)>,
}

impl History {
    /// Start of a phase: no previous step.
    pub fn start(value: f64) -> Self {
        Self { now: value, before: None }
    }

    /// (c₀, c₁ y_now + c₂ y_before) for a step of length `h`.
    fn derivative_terms(&self, h: f64) -> (f64, f64) {
        let c = bdf_weights(h, self.before.map(|(_, hp)| hp));
        (c[0], c[1] * self.now + c[2] * self.before.map_or(0.0, |(y, _)| y))
    }

    /// The history after accepting `value` a step `h` later.
    pub fn advance(&self, value: f64, h: f64) -> Self {
        Self { now: value, before: Some((self.now, h)) }
    }
}

/// The Windkessel's relation over one step: I and P_c and P_lv as affine functions of the
/// volume at the step's end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRelation {
    /// I = flow.0 + flow.1 V (mm³/s).
    pub flow: (f64, f64),
    /// P_c = capacitor.0 + capacitor.1 V (kPa).
    pub capacitor: (f64, f64),
    /// (L + L_o) dI/dt = inertial.0 + inertial.1 V (kPa); zero without an inertance.
    pub inertial: (f64, f64),
}

impl StepRelation {
    /// P_lv = P_c + R0 I (+ (L + L_o) dI/dt) as (intercept kPa, slope kPa/mm³), the outflow's
    /// loss K I|I| aside.
    pub fn pressure(&self, wk: &Windkessel) -> (f64, f64) {
        let r0 = wk.characteristic_resistance_kpa_s_per_mm3;
        let (a, b) = (self.capacitor.0 + r0 * self.flow.0, self.capacitor.1 + r0 * self.flow.1);
        if wk.inertances() == 0.0 {
            return (a, b);
        }
        (a + self.inertial.0, b + self.inertial.1)
    }

    /// The step's side condition P_lv = P_ao(V) + K I|I| with I = flow.0 + flow.1 V.
    pub fn side(&self, wk: &Windkessel) -> SideCondition {
        let (a, b) = self.pressure(wk);
        SideCondition::affine(a, b).with_loss(FlowLoss { coefficient: wk.outflow_loss_kpa_s2_per_mm6, flow: self.flow })
    }
}

impl Windkessel {
    /// Checks C, R > 0 and R0 ≥ 0, naming the field.
    pub fn validate(&self) -> Result<(), ParameterError> {
        ParameterError::check("compliance_mm3_per_kpa", self.compliance_mm3_per_kpa, 0.0, f64::INFINITY)?;
        ParameterError::check("resistance_kpa_s_per_mm3", self.resistance_kpa_s_per_mm3, 0.0, f64::INFINITY)?;
        ParameterError::check(
            "characteristic_resistance_kpa_s_per_mm3",
            self.characteristic_resistance_kpa_s_per_mm3,
            -f64::MIN_POSITIVE,
            f64::INFINITY,
        )?;
        for (field, v) in [
            ("inertance_kpa_s2_per_mm3", self.inertance_kpa_s2_per_mm3),
            ("outflow_loss_kpa_s2_per_mm6", self.outflow_loss_kpa_s2_per_mm6),
            ("outflow_inertance_kpa_s2_per_mm3", self.outflow_inertance_kpa_s2_per_mm3),
        ] {
            ParameterError::check(field, v, -f64::MIN_POSITIVE, f64::INFINITY)?;
        }
        Ok(())
    }

    /// The outflow's pressure loss K I|I| (kPa) at the flow I (mm³/s): P_lv − P_ao, the
    /// outflow's inertance aside.
    pub fn outflow_loss(&self, flow: f64) -> f64 {
        self.outflow_loss_kpa_s2_per_mm6 * flow * flow.abs()
    }

    /// L + L_o (kPa·s²/mm³): every inertance the ventricle's outflow accelerates.
    pub fn inertances(&self) -> f64 {
        self.inertance_kpa_s2_per_mm3 + self.outflow_inertance_kpa_s2_per_mm3
    }

    /// The step relation for a step `h` (s) from the histories of V (mm³), P_c (kPa) and I
    /// (mm³/s): I = −V′, C P_c′ = I − P_c/R and L I′, every derivative by [`bdf_weights`].
    pub fn step(&self, h: f64, volume: &History, capacitor: &History, flow: &History) -> StepRelation {
        let (cv, hv) = volume.derivative_terms(h);
        let (cp, hp) = capacitor.derivative_terms(h);
        let i = (-hv / h, -cv / h);
        // C (cp P_c + hp)/h = I − P_c/R  ⇒  P_c = (I − C hp/h) / (C cp/h + 1/R).
        let c = self.compliance_mm3_per_kpa;
        let den = c * cp / h + 1.0 / self.resistance_kpa_s_per_mm3;
        let capacitor = ((i.0 - c * hp / h) / den, i.1 / den);
        // L (ci I + hi)/h with I affine in V.
        let (ci, hi) = flow.derivative_terms(h);
        let l = self.inertances();
        let inertial = (l * (ci * i.0 + hi) / h, l * ci * i.1 / h);
        StepRelation { flow: i, capacitor, inertial }
    }

    /// L dI/dt at the end of a step `h` with the flow prescribed there (mm³/s): the same
    /// discretisation as [`Self::step`], for testing it against closed forms.
    pub fn inertial_for_flow(&self, h: f64, flow: f64, history: &History) -> f64 {
        let (ci, hi) = history.derivative_terms(h);
        self.inertance_kpa_s2_per_mm3 * (ci * flow + hi) / h
    }

    /// P_c after a step `h` with the flow prescribed at its end (mm³/s): the same discretisation
    /// as [`Self::step`], for testing it against closed-form solutions.
    pub fn capacitor_for_flow(&self, h: f64, flow: f64, capacitor: &History) -> f64 {
        let (cp, hp) = capacitor.derivative_terms(h);
        let c = self.compliance_mm3_per_kpa;
        (flow - c * hp / h) / (c * cp / h + 1.0 / self.resistance_kpa_s_per_mm3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The inertial pressure of a flow I = a t + b t² is L (a + 2bt): backward Euler is exact
    /// on the first step for the linear part, variable-step BDF2 exact on every later step for
    /// the whole quadratic; and L = 0 gives the three-element relation bit for bit.
    #[test]
    fn the_inertance_differentiates_quadratic_flows_exactly() {
        let wk = Windkessel { inertance_kpa_s2_per_mm3: 3e-6, ..Windkessel::default() };
        let (a, b) = (4.0e5, -6.0e5);
        let flow = |t: f64| a * t + b * t * t;
        let times = [0.0, 0.002, 0.0045, 0.009, 0.016, 0.03];
        let mut hist = History::start(0.0);
        for k in 1..times.len() {
            let h = times[k] - times[k - 1];
            let got = wk.inertial_for_flow(h, flow(times[k]), &hist);
            let exact = wk.inertance_kpa_s2_per_mm3 * (a + 2.0 * b * times[k]);
            let tol = if k == 1 { (wk.inertance_kpa_s2_per_mm3 * b * h).abs() * 1.01 } else { 1e-12 * exact.abs() };
            assert!((got - exact).abs() <= tol, "step {k}: {got} vs {exact}");
            hist = hist.advance(flow(times[k]), h);
        }
        let three = Windkessel::default();
        let v = History { now: 80_000.0, before: Some((80_500.0, 0.002)) };
        let (pc, i) = (History::start(10.0), History { now: 2e5, before: Some((1e5, 0.002)) });
        let r3 = three.step(0.002, &v, &pc, &i);
        assert_eq!(r3.pressure(&three), {
            let r0 = three.characteristic_resistance_kpa_s_per_mm3;
            (r3.capacitor.0 + r0 * r3.flow.0, r3.capacitor.1 + r0 * r3.flow.1)
        });
        let r4 = wk.step(0.002, &v, &pc, &i);
        assert!(r4.inertial.0 != 0.0 && r4.pressure(&wk).0 == r3.pressure(&three).0 + r4.inertial.0);
    }

    /// For I(t) = I₀ sin(πt/T) from P_c(0) = P₀, C P_c′ = I − P_c/R has the closed form
    /// P_c = P₀ e^(−t/τ) + (I₀ R/(1 + (ωτ)²)) (sin ωt − ωτ cos ωt + ωτ e^(−t/τ)), τ = RC, ω = π/T.
    /// BDF2 must converge to it at second order.
    #[test]
    fn capacitor_pressure_converges_at_second_order_to_the_closed_form() {
        let wk = Windkessel::default();
        let (p0, i0, t_end) = (10.0, 3.0e5, 0.25);
        let tau = wk.resistance_kpa_s_per_mm3 * wk.compliance_mm3_per_kpa;
        let w = std::f64::consts::PI / t_end;
        let exact = |t: f64| {
            let wt = w * tau;
            p0 * (-t / tau).exp()
                + i0 * wk.resistance_kpa_s_per_mm3 / (1.0 + wt * wt)
                    * ((w * t).sin() - wt * (w * t).cos() + wt * (-t / tau).exp())
        };
        let error = |n: usize| {
            // Uneven steps: BDF2's variable-step weights are exercised too.
            let times: Vec<f64> = (0..=n).map(|k| t_end * (k as f64 / n as f64).powf(1.2)).collect();
            let mut hist = History::start(p0);
            let mut worst: f64 = 0.0;
            for k in 1..=n {
                let h = times[k] - times[k - 1];
                let pc = wk.capacitor_for_flow(h, i0 * (w * times[k]).sin(), &hist);
                worst = worst.max((pc - exact(times[k])).abs());
                hist = hist.advance(pc, h);
            }
            worst
        };
        let (e1, e2, e3) = (error(40), error(80), error(160));
        let (o1, o2) = ((e1 / e2).log2(), (e2 / e3).log2());
        assert!(e3 < 1e-3 * p0, "{e3}");
        assert!(o1 > 1.8 && o2 > 1.8, "observed orders {o1}, {o2} (errors {e1:.3e} {e2:.3e} {e3:.3e})");
    }

    /// The step relation reproduces the flow and pressure of a volume history exactly when V is
    /// quadratic in time (BDF2 differentiates quadratics exactly).
    #[test]
    fn step_relation_differentiates_quadratic_volumes_exactly() {
        let wk = Windkessel::default();
        let v = |t: f64| 9e4 - 2e5 * t + 3e5 * t * t;
        let (t0, t1, t2) = (0.0, 0.01, 0.025);
        let vol = History::start(v(t0)).advance(v(t1), t1 - t0);
        let cap = History::start(10.0).advance(10.5, t1 - t0);
        let rel = wk.step(t2 - t1, &vol, &cap, &History::start(0.0));
        let flow = rel.flow.0 + rel.flow.1 * v(t2);
        assert!((flow - -(-2e5 + 6e5 * t2)).abs() < 1e-6 * 2e5, "{flow}");
        let pc = rel.capacitor.0 + rel.capacitor.1 * v(t2);
        assert!((pc - wk.capacitor_for_flow(t2 - t1, flow, &cap)).abs() < 1e-12);
        let (a, b) = rel.pressure(&wk);
        assert!((a + b * v(t2) - (pc + wk.characteristic_resistance_kpa_s_per_mm3 * flow)).abs() < 1e-12);
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let err = Windkessel { compliance_mm3_per_kpa: 0.0, ..Windkessel::default() }.validate().unwrap_err();
        assert_eq!(err.name(), "compliance_mm3_per_kpa");
    }
}
