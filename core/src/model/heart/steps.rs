//! Step control within a phase of the beat: the scales errors are measured in, the local
//! error estimate, and the schedule of step lengths (adaptive or geometric).

use crate::model::cycle::{CycleSettings, Phase, StepControl};

/// A converged state of the beat.
#[derive(Clone, Debug)]
pub(super) struct State {
    /// Time since end-diastole (s).
    pub t: f64,
    /// Displacement coefficients.
    pub u: Vec<f64>,
    /// Cavity pressure (kPa).
    pub p: f64,
    /// Cavity volume (mm³).
    pub v: f64,
    /// Aortic outflow (mm³/s).
    pub flow: f64,
    /// Windkessel capacitor pressure P_c (kPa).
    pub capacitor: f64,
}

/// The scales errors and events are measured in: the pressure P_open, the volume at the phase's
/// start, and the flow — the largest so far, at least that volume per 0.25 s.
pub(super) struct Scales {
    pub pressure: f64,
    pub volume: f64,
    pub flow: f64,
}

impl Scales {
    pub fn new(c: &CycleSettings, start: &State) -> Self {
        let volume = start.v.abs().max(1.0);
        Self { pressure: c.aortic_opening_kpa.abs().max(1.0), volume, flow: volume / 0.25 }
    }
}

/// A step's local error estimate and the order of the extrapolation it came from.
#[derive(Clone, Copy, Debug)]
pub(super) struct Estimate {
    error: f64,
    order: usize,
}

/// The local error from the distance of the converged state to the extrapolation through the
/// last steps (Milne's device): ≈ 0.2 × it for the quadratic (BDF2's error constant 2/9
/// against the extrapolation's 1), h/(h + h₁) × it for the linear one; none on a phase's
/// first step. In ejection the flow is resolved too: its end is where the flow vanishes.
pub(super) fn error_estimate(
    past: &[State],
    now: &State,
    trial: &State,
    h: f64,
    phase: Phase,
    scales: &Scales,
) -> Estimate {
    if past.is_empty() {
        return Estimate { error: 0.0, order: 1 };
    }
    let w = extrapolation_weights(past, now, trial.t);
    let at = |f: &dyn Fn(&State) -> f64| past.iter().chain([now]).zip(&w).map(|(s, w)| w * f(s)).sum::<f64>();
    let mut d =
        ((trial.p - at(&|s| s.p)) / scales.pressure).abs().max(((trial.v - at(&|s| s.v)) / scales.volume).abs());
    if phase == Phase::Ejection {
        d = d.max(((trial.flow - at(&|s| s.flow)) / scales.flow).abs());
    }
    if past.len() == 1 {
        Estimate { error: d * h / (trial.t - past[0].t), order: 2 }
    } else {
        Estimate { error: 0.2 * d, order: 3 }
    }
}

/// The step lengths of one phase. Adaptive: grown or shrunk by the error estimate. Geometric:
/// the next scheduled time and step; a Newton failure cuts the step towards it, and the
/// schedule resumes once the cut step converges.
pub(super) struct Schedule {
    h: f64,
    scheduled_h: f64,
    scheduled_t: f64,
}

impl Schedule {
    pub fn start(c: &CycleSettings, t: f64) -> Self {
        Self { h: c.initial_step_s, scheduled_h: c.initial_step_s, scheduled_t: t + c.initial_step_s }
    }

    /// The step to try from `t`: capped by the schedule, `max_step_s`, the beat's end and the
    /// end of refilling.
    pub fn next(&mut self, c: &CycleSettings, t: f64, end: Option<f64>) -> f64 {
        if let StepControl::Geometric { .. } = c.step_control {
            self.h = self.h.min(self.scheduled_t - t);
        }
        self.h = self.h.min(c.max_step_s).min(c.max_time_s - t + c.min_step_s);
        if let Some(end) = end {
            self.h = self.h.min(end - t);
        }
        self.h
    }

    /// Newton failed: halve the step; false once it falls below `min_step_s`.
    pub fn cut(&mut self, c: &CycleSettings) -> bool {
        self.h *= 0.5;
        self.h >= c.min_step_s
    }

    /// The factor that brings the estimate to the tolerance, times a safety factor of 0.8 (the
    /// common choice for a step controller whose rejections cost a full implicit solve: with 0.9
    /// the default beat took 69 steps and rejected 14 more, with 0.8 it takes 74 and rejects 5,
    /// for 5 % fewer Newton iterations — `cargo bench -p lvcal-core --bench beat`).
    fn factor(c: &CycleSettings, e: Estimate) -> f64 {
        0.8 * (c.tolerance / e.error).powf(1.0 / e.order as f64)
    }

    /// Whether an adaptive schedule rejects the step for its error (and shrinks it).
    pub fn rejects(&mut self, c: &CycleSettings, e: Estimate) -> bool {
        let reject = c.step_control == StepControl::Adaptive && e.error > c.tolerance && self.h > 2.0 * c.min_step_s;
        if reject {
            self.h *= Self::factor(c, e).clamp(0.2, 0.9);
        }
        reject
    }

    /// After a step accepted at `t`.
    pub fn accepted(&mut self, c: &CycleSettings, t: f64, e: Estimate) {
        match c.step_control {
            StepControl::Adaptive => self.h *= if e.error > 0.0 { Self::factor(c, e) } else { 2.0 }.clamp(0.5, 2.0),
            StepControl::Geometric { growth } => {
                if t >= self.scheduled_t - c.min_step_s {
                    self.scheduled_h = (self.scheduled_h * growth).min(c.max_step_s);
                    self.scheduled_t += self.scheduled_h;
                }
                self.h = self.scheduled_t - t;
            }
        }
    }
}

/// Lagrange weights at time `t` over the states `past` then `now` (polynomial extrapolation).
pub(super) fn extrapolation_weights(past: &[State], now: &State, t: f64) -> Vec<f64> {
    let times: Vec<f64> = past.iter().chain([now]).map(|s| s.t).collect();
    (0..times.len())
        .map(|j| (0..times.len()).filter(|&k| k != j).map(|k| (t - times[k]) / (times[j] - times[k])).product())
        .collect()
}
