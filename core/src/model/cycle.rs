//! One heartbeat of the LV (chapters 3.5–3.6, 5.3–5.4; DESIGN §5–§6), as settings and results:
//! quasi-static diastolic filling to the end-diastolic pressure, then in time (t = 0 at
//! end-diastole) isovolumetric contraction until P ≥ P_open, ejection against the afterload
//! until the flow reaches zero, isovolumetric relaxation until P ≤ P_end, and optionally
//! refilling. [`crate::model::heart::Heart`] simulates it; a beat that cannot complete ends with a
//! [`BeatFailure`], never a panic or a hang.

use crate::error::Invalid;
use crate::model::parameters::{parameter_table, ParameterError, Parameters};
use serde::{Deserialize, Serialize};

/// Valve pressures, filling and time stepping of a beat.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CycleSettings {
    /// End-diastolic pressure (kPa); Table 7.2: 1.
    pub end_diastolic_pressure_kpa: f64,
    /// Pressure steps of the quasi-static filling.
    pub filling_steps: usize,
    /// Aortic valve opening pressure P_open (kPa); Table 7.2: 10.
    pub aortic_opening_kpa: f64,
    /// Pressure P_end at which IVR ends (kPa): the mitral valve opens when the ventricle falls
    /// to the atrial pressure, by default 1 kPa — the default end-diastolic pressure, where atrium
    /// and ventricle are equal. Table 7.2's 0 kPa ends IVR only on a wall whose relaxed pressure
    /// at its end-systolic volume is ≤ 0; the finer lattices' (964, 2884) is positive, and their
    /// beats never ended (`docs/verification.md`, "The beat").
    pub mitral_opening_kpa: f64,
    /// Refill after IVR: the pressure rises linearly from P_end back to the end-diastolic
    /// pressure over this time (s), with the active law still running. `None`: stop at end-IVR
    /// (unless `atrial_pressure` is given).
    pub refill_s: Option<f64>,
    /// The atrium's pressure on the beat's clock instead of the ramp: (time since end-diastole
    /// (s), kPa) pairs, times increasing, linear between them, `mitral_opening_kpa` before the
    /// first and held after the last — the measured diastolic pressure from the recording's
    /// mitral opening. IVR ends when the ventricle falls to it, and the refilling follows it to
    /// its last time: the atrium does not wait for the model's valve, so a ventricle that relaxes
    /// late opens onto the pressure the atrium has reached by then (a relaxed wall that holds a
    /// few pascals above the opening pressure opens when the diastolic pressure rises past it,
    /// instead of never). Its first pressure should be `mitral_opening_kpa`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub atrial_pressure: Option<Vec<[f64; 2]>>,
    /// Mitral resistance R_mv (kPa·s/mm³) between the refilling's pressure — then the atrium's —
    /// and the cavity: the inflow is (P_a − P)/R_mv, so the cavity's pressure falls below the
    /// atrium's by R_mv V′ while it fills. 0 (the ventricle at the refilling's pressure, the
    /// baseline) by default.
    #[serde(skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub mitral_resistance_kpa_s_per_mm3: f64,
    /// Error tolerance per step, relative to the pressure scale P_open and the volume scale EDV.
    pub tolerance: f64,
    /// First step of each phase (s).
    pub initial_step_s: f64,
    /// Smallest step before a beat is declared failed (s).
    pub min_step_s: f64,
    /// Largest step (s).
    pub max_step_s: f64,
    /// The beat must end by this time after end-diastole (s).
    pub max_time_s: f64,
    /// Events are located until |g| ≤ this × the event's scale (pressure P_open, flow EDV/s).
    pub event_tolerance: f64,
    /// Newton tolerance of every step of the beat: ‖R‖ ≤ newton_rtol × the force scale, and
    /// the side condition (volume, Windkessel, pressure) to the same relative tolerance.
    pub newton_rtol: f64,
    /// How step lengths are chosen: error-controlled (`"adaptive"`) or a fixed schedule per
    /// phase (`{"geometric": {"growth": 1.25}}`), which calibrations need.
    pub step_control: StepControl,
}

/// The choice of step lengths within a phase.
///
/// Adaptive steps follow the error estimate; which steps get rejected changes discretely with
/// the parameters, so the trace jumps by up to the tolerance between nearby parameter sets —
/// noise that swamps a finite-difference Jacobian (the thesis's failure, 7.3.2.2; DESIGN §7).
/// A geometric schedule — `initial_step_s`, then each step `growth` times the last, capped at
/// `max_step_s`, restarted at every event — places every step at a smooth function of the
/// event times, so the trace, and residuals sampled from it, vary smoothly with θ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum StepControl {
    /// Error-controlled steps (`tolerance`).
    Adaptive,
    /// Steps h_k = min(initial_step_s · growth^k, max_step_s) from each phase's start.
    Geometric { growth: f64 },
}

impl Default for CycleSettings {
    fn default() -> Self {
        Self {
            end_diastolic_pressure_kpa: 1.0,
            filling_steps: 5,
            aortic_opening_kpa: 10.0,
            mitral_opening_kpa: 1.0,
            refill_s: None,
            atrial_pressure: None,
            mitral_resistance_kpa_s_per_mm3: 0.0,
            tolerance: 1e-3,
            initial_step_s: 2e-3,
            min_step_s: 1e-7,
            max_step_s: 0.05,
            max_time_s: 2.0,
            event_tolerance: 1e-7,
            newton_rtol: 1e-8,
            step_control: StepControl::Adaptive,
        }
    }
}

impl CycleSettings {
    /// Checks the settings can serve a calibration: a fixed step schedule. Adaptive steps make
    /// the simulated beat jump with the parameters by up to the step tolerance, which a
    /// difference Jacobian cannot tell from signal (DESIGN §7). Err names `cycle.step_control`.
    pub fn calibration_ready(&self) -> Result<(), Invalid> {
        match self.step_control {
            StepControl::Adaptive => Err(Invalid::new(
                "cycle.step_control",
                "a beat calibration needs a fixed schedule ({\"geometric\": {\"growth\": 1.25}}): adaptive steps \
                 make the simulated beat jump with the parameters (DESIGN §7)",
            )),
            StepControl::Geometric { .. } => Ok(()),
        }
    }

    /// The atrium's pressure (kPa) at `t` s after end-diastole: the `atrial_pressure` table's, or
    /// `mitral_opening_kpa` before it and without one. IVR ends when the ventricle falls to it.
    pub fn atrial_kpa(&self, t: f64) -> f64 {
        let Some(table) = &self.atrial_pressure else { return self.mitral_opening_kpa };
        let k = table.partition_point(|[ti, _]| *ti < t);
        match k {
            0 => self.mitral_opening_kpa,
            _ if k == table.len() => table[k - 1][1],
            _ => {
                let ([t0, p0], [t1, p1]) = (table[k - 1], table[k]);
                p0 + (p1 - p0) * (t - t0) / (t1 - t0)
            }
        }
    }

    /// Whether the beat refills after IVR, and until when (s after end-diastole) given the
    /// mitral valve opened at `opened_s`: the ramp's `refill_s` after it, or the atrial
    /// pressure's last time.
    pub fn refill_end_s(&self, opened_s: f64) -> Option<f64> {
        match (&self.atrial_pressure, self.refill_s) {
            (Some(table), _) => table.last().map(|[t, _]| *t),
            (None, r) => r.map(|r| opened_s + r),
        }
    }

    /// Checks every field, naming it (the message is `cycle.<field> …`).
    pub fn validate(&self) -> Result<(), Invalid> {
        let bad = |field: &str, why: &str| Err(Invalid::new(field, why).within("cycle"));
        let positive = [
            ("end_diastolic_pressure_kpa", self.end_diastolic_pressure_kpa),
            ("tolerance", self.tolerance),
            ("initial_step_s", self.initial_step_s),
            ("min_step_s", self.min_step_s),
            ("max_step_s", self.max_step_s),
            ("max_time_s", self.max_time_s),
            ("event_tolerance", self.event_tolerance),
            ("newton_rtol", self.newton_rtol),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, &format!("{v}: must be positive"));
            }
        }
        if self.filling_steps == 0 {
            return bad("filling_steps", "must be at least 1");
        }
        if self.aortic_opening_kpa.is_nan() || self.aortic_opening_kpa <= self.end_diastolic_pressure_kpa {
            return bad("aortic_opening_kpa", "must exceed end_diastolic_pressure_kpa");
        }
        if !(self.mitral_opening_kpa.is_finite() && self.mitral_opening_kpa < self.aortic_opening_kpa) {
            return bad("mitral_opening_kpa", "must be finite and below aortic_opening_kpa");
        }
        if self.min_step_s > self.initial_step_s || self.initial_step_s > self.max_step_s {
            return bad("initial_step_s", "need min_step_s ≤ initial_step_s ≤ max_step_s");
        }
        if let StepControl::Geometric { growth } = self.step_control {
            if !(growth.is_finite() && (1.0..=4.0).contains(&growth)) {
                return bad("step_control.geometric.growth", &format!("{growth}: must lie in [1, 4]"));
            }
        }
        if let Some(r) = self.refill_s {
            if !(r.is_finite() && r > 0.0) {
                return bad("refill_s", &format!("{r}: must be positive"));
            }
        }
        let r = self.mitral_resistance_kpa_s_per_mm3;
        if !(r.is_finite() && r >= 0.0) {
            return bad("mitral_resistance_kpa_s_per_mm3", &format!("{r}: must be finite and ≥ 0 (kPa·s/mm³)"));
        }
        if let Some(table) = &self.atrial_pressure {
            let finite = table.iter().all(|[t, p]| t.is_finite() && *t >= 0.0 && p.is_finite());
            if table.is_empty() || !finite || table.windows(2).any(|w| w[1][0] <= w[0][0]) {
                return bad("atrial_pressure", "need finite (s, kPa) pairs, times ≥ 0 strictly increasing");
            }
            if self.refill_s.is_some() {
                return bad("refill_s", "a ramp; with atrial_pressure the refilling ends at the table's last time");
            }
        }
        Ok(())
    }
}

parameter_table! {
    /// The cycle's parameters: the mitral valve's resistance.
    pub enum CycleParameter {
        /// R_mv (kPa·s/mm³).
        MitralResistance = "mitral_resistance_kpa_s_per_mm3",
    }
}

impl Parameters for CycleSettings {
    type Id = CycleParameter;

    fn slot(&mut self, id: CycleParameter) -> Result<&mut f64, ParameterError> {
        match id {
            CycleParameter::MitralResistance => Ok(&mut self.mitral_resistance_kpa_s_per_mm3),
        }
    }
}

/// A phase of the beat.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Ivc,
    Ejection,
    Ivr,
    Refilling,
}

impl Phase {
    /// Name as in `trace.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Ivc => "ivc",
            Phase::Ejection => "ejection",
            Phase::Ivr => "ivr",
            Phase::Refilling => "refilling",
        }
    }
}

/// One accepted time step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Sample {
    /// Time since end-diastole (s).
    pub time_s: f64,
    /// Cavity pressure (kPa).
    #[serde(rename = "pressure_kPa")]
    pub pressure_kpa: f64,
    /// Cavity volume (mm³).
    pub volume_mm3: f64,
    /// Aortic outflow I = −dV/dt (mm³/s; 0 in the isovolumetric phases).
    pub flow_mm3_per_s: f64,
    /// The phase the step belongs to.
    pub phase: Phase,
}

/// A point of the PV loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Landmark {
    /// Time since end-diastole (s).
    pub time_s: f64,
    /// Cavity pressure (kPa).
    #[serde(rename = "pressure_kPa")]
    pub pressure_kpa: f64,
    /// Cavity volume (mm³).
    pub volume_mm3: f64,
}

impl From<&Sample> for Landmark {
    fn from(s: &Sample) -> Self {
        Self { time_s: s.time_s, pressure_kpa: s.pressure_kpa, volume_mm3: s.volume_mm3 }
    }
}

/// The beat's landmarks; those a failed beat did not reach are `None`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Landmarks {
    pub end_diastole: Option<Landmark>,
    pub end_ivc: Option<Landmark>,
    /// The pressure maximum (vertex of the parabola through the largest sample and its
    /// neighbours).
    pub peak_pressure: Option<Landmark>,
    pub end_ejection: Option<Landmark>,
    pub end_ivr: Option<Landmark>,
}

/// Which landmark of the beat.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LandmarkKind {
    EndDiastole,
    EndIvc,
    PeakPressure,
    EndEjection,
    EndIvr,
}

impl LandmarkKind {
    /// Name as in `result.json`.
    pub fn name(self) -> &'static str {
        match self {
            LandmarkKind::EndDiastole => "end_diastole",
            LandmarkKind::EndIvc => "end_ivc",
            LandmarkKind::PeakPressure => "peak_pressure",
            LandmarkKind::EndEjection => "end_ejection",
            LandmarkKind::EndIvr => "end_ivr",
        }
    }
}

impl Landmarks {
    /// The landmark `kind`, if the beat reached it.
    pub fn get(&self, kind: LandmarkKind) -> Option<Landmark> {
        // Landmarks are Copy: one match serves reading and writing.
        let mut copy = *self;
        *copy.slot(kind)
    }

    /// Records the landmark `kind`.
    pub fn set(&mut self, kind: LandmarkKind, at: Landmark) {
        *self.slot(kind) = Some(at);
    }

    fn slot(&mut self, kind: LandmarkKind) -> &mut Option<Landmark> {
        match kind {
            LandmarkKind::EndDiastole => &mut self.end_diastole,
            LandmarkKind::EndIvc => &mut self.end_ivc,
            LandmarkKind::PeakPressure => &mut self.peak_pressure,
            LandmarkKind::EndEjection => &mut self.end_ejection,
            LandmarkKind::EndIvr => &mut self.end_ivr,
        }
    }
}

/// Why a beat ended early.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, thiserror::Error, schemars::JsonSchema)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum BeatFailure {
    /// The passive filling failed.
    #[error("the diastolic filling failed: {message}")]
    Filling { message: String },
    /// Newton failed even at the smallest step.
    #[error("Newton did not converge in {} at t = {time_s:.6} s even with the smallest step", phase.name())]
    NotConverged { phase: Phase, time_s: f64 },
    /// The pressure peaked below P_open during IVC.
    #[error("the aortic valve never opens: IVC pressure peaked at {peak_kpa:.3} kPa at t = {time_s:.4} s")]
    ValveNeverOpens { time_s: f64, peak_kpa: f64 },
    /// The cavity volume became non-positive.
    #[error("the cavity volume became non-positive in {} at t = {time_s:.6} s", phase.name())]
    NegativeVolume { phase: Phase, time_s: f64 },
    /// A phase had not ended by `max_time_s`: the LV pressure it stopped at, and the pressure
    /// its event needs (the valve's opening pressure; none where the event is not a pressure).
    #[error("{} had not ended by t = {time_s:.4} s (LV pressure {pressure_kpa:.3} kPa{})", phase.name(),
        ends_at_kpa.map_or(String::new(), |p| format!(", the valve opens at {p:.3} kPa")))]
    NoEnd { phase: Phase, time_s: f64, pressure_kpa: f64, ends_at_kpa: Option<f64> },
}

/// Cost accounting of a beat.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct BeatStats {
    /// Accepted steps (filling steps included).
    pub steps: usize,
    /// Steps rejected by the error estimate or by Newton failure.
    pub rejected_steps: usize,
    /// Bordered solves spent locating events.
    pub event_solves: usize,
    /// Newton iterations, factorisations and the time split of the solver.
    pub solver: crate::mechanics::solver::SolverStats,
}

/// A simulated beat.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Beat {
    /// The quasi-static filling curve (kPa, mm³), unloaded first.
    pub filling: Vec<crate::mechanics::cavity::PvPoint>,
    /// Accepted time steps from end-diastole (t = 0).
    pub trace: Vec<Sample>,
    /// Landmarks reached.
    pub landmarks: Landmarks,
    /// Why the beat stopped early, if it did.
    pub failure: Option<BeatFailure>,
    /// Displacement coefficients at the landmarks reached (the valve events and end-diastole).
    pub states: Vec<(LandmarkKind, Vec<f64>)>,
    /// Cost accounting.
    pub stats: BeatStats,
}

impl Beat {
    /// Durations (s) of IVC, ejection and IVR, where reached.
    pub fn durations_s(&self) -> [Option<f64>; 3] {
        let l = &self.landmarks;
        let span = |a: Option<Landmark>, b: Option<Landmark>| Some(b?.time_s - a?.time_s);
        [span(l.end_diastole, l.end_ivc), span(l.end_ivc, l.end_ejection), span(l.end_ejection, l.end_ivr)]
    }

    /// Stroke volume EDV − V_end-ejection (mm³).
    pub fn stroke_volume_mm3(&self) -> Option<f64> {
        Some(self.landmarks.end_diastole?.volume_mm3 - self.landmarks.end_ejection?.volume_mm3)
    }

    /// Stroke volume / EDV.
    pub fn ejection_fraction(&self) -> Option<f64> {
        Some(self.stroke_volume_mm3()? / self.landmarks.end_diastole?.volume_mm3)
    }
}

/// The pressure maximum of the trace, refined by a parabola through its neighbours; the volume
/// interpolated linearly at that time.
pub(crate) fn peak(trace: &[Sample]) -> Option<Landmark> {
    let k = (0..trace.len()).max_by(|&a, &b| trace[a].pressure_kpa.total_cmp(&trace[b].pressure_kpa))?;
    if k == 0 || k + 1 == trace.len() {
        return Some(Landmark::from(&trace[k]));
    }
    let pts = [k - 1, k, k + 1].map(|i| (trace[i].time_s, trace[i].pressure_kpa));
    let (t, p) = parabola_vertex(pts);
    let (a, b) = if t < trace[k].time_s { (&trace[k - 1], &trace[k]) } else { (&trace[k], &trace[k + 1]) };
    let w = if b.time_s > a.time_s { (t - a.time_s) / (b.time_s - a.time_s) } else { 0.0 };
    Some(Landmark { time_s: t, pressure_kpa: p, volume_mm3: a.volume_mm3 + w * (b.volume_mm3 - a.volume_mm3) })
}

/// The vertex of the parabola through three points (t, y) around a maximum; the middle point
/// if they are collinear or degenerate.
pub(crate) fn parabola_vertex(p: [(f64, f64); 3]) -> (f64, f64) {
    let [(t0, y0), (t1, y1), (t2, y2)] = p;
    let d01 = (y1 - y0) / (t1 - t0);
    let d12 = (y2 - y1) / (t2 - t1);
    let a = (d12 - d01) / (t2 - t0);
    if a.is_nan() || a >= 0.0 || !a.is_finite() {
        return (t1, y1);
    }
    let b = d01 - a * (t0 + t1);
    let tv = (-b / (2.0 * a)).clamp(t0, t2);
    (tv, y0 + d01 * (tv - t0) + a * (tv - t0) * (tv - t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parabola_vertex_is_exact_for_a_parabola() {
        let y = |t: f64| 3.0 - 2.0 * (t - 0.37).powi(2);
        let (t, v) = parabola_vertex([(0.2, y(0.2)), (0.35, y(0.35)), (0.6, y(0.6))]);
        assert!((t - 0.37).abs() < 1e-12 && (v - 3.0).abs() < 1e-12);
    }

    /// The atrium's pressure: the opening pressure before the table, the table's values at its
    /// times, linear between them, held after the last; the opening pressure without a table.
    #[test]
    fn the_atrial_pressure_interpolates_its_table() {
        let table = vec![[0.4, -0.5], [0.5, -0.9], [0.7, 0.1]];
        let c = CycleSettings { mitral_opening_kpa: -0.5, atrial_pressure: Some(table), ..Default::default() };
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(c.atrial_kpa(0.1), -0.5) && close(c.atrial_kpa(0.5), -0.9) && close(c.atrial_kpa(0.7), 0.1));
        assert!(close(c.atrial_kpa(0.45), -0.7) && close(c.atrial_kpa(0.6), -0.4));
        assert_eq!(c.atrial_kpa(2.0), 0.1);
        assert_eq!(c.refill_end_s(0.9), Some(0.7));
        let ramp = CycleSettings { refill_s: Some(0.3), ..Default::default() };
        assert_eq!((ramp.atrial_kpa(0.6), ramp.refill_end_s(0.5)), (1.0, Some(0.8)));
    }

    #[test]
    fn bad_settings_name_the_field() {
        let err = CycleSettings { aortic_opening_kpa: 0.5, ..CycleSettings::default() }.validate().unwrap_err();
        assert!(err.to_string().starts_with("cycle.aortic_opening_kpa"), "{err}");
        let err = CycleSettings { tolerance: -1.0, ..CycleSettings::default() }.validate().unwrap_err();
        assert!(err.to_string().starts_with("cycle.tolerance"), "{err}");
        for table in [vec![], vec![[-0.1, 1.0]], vec![[0.4, 1.0], [0.4, 2.0]], vec![[0.4, f64::NAN]]] {
            let err =
                CycleSettings { atrial_pressure: Some(table), ..CycleSettings::default() }.validate().unwrap_err();
            assert!(err.to_string().starts_with("cycle.atrial_pressure"), "{err}");
        }
        let both = CycleSettings { atrial_pressure: Some(vec![[0.4, 1.0]]), refill_s: Some(0.5), ..Default::default() };
        assert!(both.validate().unwrap_err().to_string().starts_with("cycle.refill_s"));
        for r in [-1e-6, f64::NAN, f64::INFINITY] {
            let err = CycleSettings { mitral_resistance_kpa_s_per_mm3: r, ..CycleSettings::default() }
                .validate()
                .unwrap_err();
            assert!(err.to_string().starts_with("cycle.mitral_resistance_kpa_s_per_mm3"), "{err}");
        }
    }
}
