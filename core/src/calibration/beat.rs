//! The beat as a calibration model (thesis 7.3.2.2; DESIGN §7): θ (active, Windkessel or
//! passive parameters) ↦ what a recording of the beat is compared with — the pressure and
//! volume at the recording's own times (a fixed-length vector that varies smoothly with θ),
//! the thesis's three landmarks (7.17–7.21), or both.
//!
//! [`BeatData`] is the other half: the recording as a data vector in the outputs' order, with
//! the weights of (7.17, 7.20–7.21) — one place for both, tested together.
//!
//! ```
//! use lvcal_core::measured::recording::Recording;
//! use lvcal_core::calibration::beat::{BeatData, BeatWeights, Comparison};
//! let rec = Recording::from_csv("time_s,pressure_mmHg,volume_ml\n0,7.5,80\n0.05,90,80\n0.1,110,60\n").unwrap();
//! let d = BeatData::new(&rec, Comparison::Series, BeatWeights::default()).unwrap();
//! // P at every time, then V, in kPa and mm³.
//! assert_eq!(d.data.len(), 6);
//! assert!((d.data[1] - 12.0).abs() < 1e-2 && d.data[5] == 60_000.0);
//! assert_eq!(d.outputs.len(), d.data.len());
//! ```
//!
//! Every evaluation simulates a whole beat on one prepared [`Heart`]; the end-diastolic state
//! is reused while θ leaves the passive problem alone (a systolic θ), and the beat restarts
//! from a fresh factorisation either way, so an evaluation is a pure function of θ.

use crate::calibration::measurement::{Measurement, MeasurementParameter};
use crate::calibration::optim::{EvalFailure, Evaluator};
use crate::calibration::parameter::Param;
use crate::error::Invalid;
use crate::measured::instrument::{aortic_pressure, filtered_pressure, proximal_trace, volume_means};
use crate::measured::recording::Recording;
use crate::measured::transducer::transduced;
use crate::model::afterload::Afterload;
use crate::model::cycle::{Beat, BeatFailure, Landmark, LandmarkKind, Sample};
use crate::model::heart::HeartParameter;
use crate::model::heart::{Heart, HeartModel};
use crate::model::parameters::{Named, ParameterError, Parameters};
use crate::model::ventricle::VentricleError;
use faer::Par;
use serde::{Deserialize, Serialize};

/// What a beat is compared with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Comparison {
    /// P(t_i) for every time, then V(t_i) (kPa, mm³) — or, where the outputs give the signals
    /// times of their own, the LV pressure at its times, the volume at the frames', then the
    /// aortic pressure at its times.
    Series,
    /// (7.18–7.19): P at end-IVC, peak pressure, end-ejection, then V at the same three.
    Landmarks,
    /// The series, then the landmarks.
    Both,
}

/// The model outputs of one evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BeatOutputs {
    /// The recording's times since end-diastole (s).
    pub times_s: Vec<f64>,
    /// Which outputs.
    pub comparison: Comparison,
    /// How the recording measured the beat (neutral by default: the beat itself).
    #[serde(default, skip_serializing_if = "Measurement::is_neutral")]
    pub measurement: Measurement,
    /// The LV pressure's own times (s) — a catheter's rate — where they differ from the volume
    /// frames' `times_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_times_s: Option<Vec<f64>>,
    /// The aortic pressure's times (s), where it is compared.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aortic_times_s: Option<Vec<f64>>,
}

impl BeatOutputs {
    /// Length of the output vector.
    pub fn len(&self) -> usize {
        let series =
            self.pressure_times().len() + self.times_s.len() + self.aortic_times_s.as_ref().map_or(0, Vec::len);
        match self.comparison {
            Comparison::Series => series,
            Comparison::Landmarks => 6,
            Comparison::Both => series + 6,
        }
    }

    /// True when nothing is compared.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// P and V at `times_s` (one time base), measured by `measurement`.
    pub fn series(times_s: Vec<f64>, measurement: Measurement) -> Self {
        Self { times_s, comparison: Comparison::Series, measurement, pressure_times_s: None, aortic_times_s: None }
    }

    /// The outputs that predict `rec` — each signal at its own times — measured by
    /// `measurement`.
    pub fn of_recording(rec: &Recording, comparison: Comparison, measurement: Measurement) -> Self {
        Self {
            times_s: rec.time_s.clone(),
            comparison,
            measurement,
            pressure_times_s: rec.lv_pressure.as_ref().map(|s| s.time_s.clone()),
            aortic_times_s: rec.aortic_pressure.as_ref().map(|s| s.time_s.clone()),
        }
    }

    /// The LV pressure's times: its own, or the frames'.
    pub fn pressure_times(&self) -> &[f64] {
        self.pressure_times_s.as_deref().unwrap_or(&self.times_s)
    }

    /// The outputs of a simulated beat ejecting into `afterload` (which gives the aortic
    /// pressure with the valve closed); a beat that failed, or lacks a compared landmark, is an
    /// error naming why.
    pub fn of(&self, beat: &Beat, afterload: &Afterload) -> Result<Vec<f64>, OutputError> {
        if let Some(f) = &beat.failure {
            return Err(OutputError::Failed(f.clone()));
        }
        let m = &self.measurement;
        let mut out = Vec::with_capacity(self.len());
        if self.comparison != Comparison::Landmarks {
            let trace = &beat.trace;
            // The catheters' reading at t is the beat's at t − lag, through their transducer
            // and low-pass.
            let catheter = |trace: &[Sample], times: &[f64]| {
                let delayed: Vec<f64> = times.iter().map(|t| t - m.pressure_lag_s).collect();
                let at = if m.pressure_lag_s != 0.0 { &delayed } else { times };
                (filtered_pressure(&transduced(trace, &m.transducer()), at, m.pressure_filter_s), delayed)
            };
            let p = catheter(trace, self.pressure_times()).0;
            let v = if m.volume_window_s > 0.0 {
                volume_means(trace, &self.times_s, m.volume_window_s, m.volume_stamp)
            } else {
                crate::measured::recording::sample(trace, &self.times_s).1
            };
            out.extend(p.iter().map(|p| p + m.pressure_offset_kpa));
            out.extend(v.iter().map(|v| v + m.volume_offset_mm3));
            if let Some(times) = &self.aortic_times_s {
                let (proximal, delayed) = catheter(&proximal_trace(trace, afterload), times);
                let ao =
                    aortic_pressure(beat, afterload, &delayed, &proximal).ok_or(OutputError::Missing("ejection"))?;
                out.extend(ao.iter().map(|p| p + m.pressure_offset_kpa));
            }
        }
        if self.comparison != Comparison::Series {
            let marks: Vec<Landmark> = COMPARED_LANDMARKS
                .into_iter()
                .map(|kind| beat.landmarks.get(kind).ok_or(OutputError::Missing(kind.name())))
                .collect::<Result<_, _>>()?;
            out.extend(marks.iter().map(|l| l.pressure_kpa + m.pressure_offset_kpa));
            out.extend(marks.iter().map(|l| l.volume_mm3 + m.volume_offset_mm3));
        }
        Ok(out)
    }

    /// Checks the times and the instruments, naming the field.
    pub fn validate(&self) -> Result<(), Invalid> {
        if self.times_s.is_empty() && self.comparison != Comparison::Landmarks {
            return Err(Invalid::new("times_s", "the series needs at least one time"));
        }
        let times = [
            ("times_s", Some(&self.times_s)),
            ("pressure_times_s", self.pressure_times_s.as_ref()),
            ("aortic_times_s", self.aortic_times_s.as_ref()),
        ];
        for (field, t) in times.iter().filter_map(|(f, t)| Some((f, (*t)?))) {
            if t.iter().any(|t| !(t.is_finite() && *t >= 0.0)) || t.windows(2).any(|w| w[1] <= w[0]) {
                return Err(Invalid::new(*field, "must be finite, ≥ 0 and strictly increasing"));
            }
        }
        let m = &self.measurement;
        let operators = [
            ("volume_window_s", m.volume_window_s, "s"),
            ("pressure_filter_s", m.pressure_filter_s, "s"),
            ("catheter_damping_s", m.catheter_damping_s, "s"),
            ("catheter_inertia_s2", m.catheter_inertia_s2, "s²"),
        ];
        for (field, v, unit) in operators {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(Invalid::new(format!("measurement.{field}"), format!("{v} {unit} must lie in [0, 1]")));
            }
        }
        Ok(())
    }
}

/// The landmarks a landmark comparison (7.18–7.19) compares, in order.
pub const COMPARED_LANDMARKS: [LandmarkKind; 3] =
    [LandmarkKind::EndIvc, LandmarkKind::PeakPressure, LandmarkKind::EndEjection];

/// Why a simulated beat gives no outputs to compare.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OutputError {
    /// The beat did not complete.
    #[error(transparent)]
    Failed(BeatFailure),
    /// The beat lacks a phase or landmark the comparison needs.
    #[error("the beat has no {0}")]
    Missing(&'static str),
}

/// The weights ω of (7.17) for a recorded beat, dimensionless.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct BeatWeights {
    /// ω₁: pressures.
    pub pressure: f64,
    /// ω₂: volumes.
    pub volume: f64,
    /// The landmarks relative to the series (with `compare: both`).
    pub landmarks: f64,
}

impl Default for BeatWeights {
    fn default() -> Self {
        Self { pressure: 1.0, volume: 1.0, landmarks: 1.0 }
    }
}

impl BeatWeights {
    /// Checks that every weight is finite and ≥ 0, naming the field.
    pub fn validate(&self) -> Result<(), Invalid> {
        for (field, v) in [("pressure", self.pressure), ("volume", self.volume), ("landmarks", self.landmarks)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Invalid::new(field, format!("{v}: must be finite and ≥ 0")));
            }
        }
        Ok(())
    }
}

/// A recording as a calibration sees it: the outputs compared, the data in their order and the
/// weight of each datum.
///
/// Weights (7.17, DESIGN §7): the series parts get ω / (N s²), s the largest magnitude of that
/// quantity in the recording — so each part weighs like its mean squared relative misfit and a
/// pressure near zero (end of IVR) does not get the near-infinite weight 1/P̂² of (6.13); the
/// landmarks keep the thesis's 1/d̂² (7.20–7.21), times ω_landmarks.
#[derive(Clone, Debug, PartialEq)]
pub struct BeatData {
    /// What is compared, at the recording's times.
    pub outputs: BeatOutputs,
    /// The recording's values in the order of [`BeatOutputs::of`].
    pub data: Vec<f64>,
    /// One weight per datum.
    pub weights: Vec<f64>,
    /// The number of independent data, where the weights come from serially correlated noise
    /// ([`crate::calibration::optim::Problem::effective_size`]).
    pub effective_size: Option<f64>,
}

/// One signal's noise as the weights see it: σ (the signal's unit) and the long-run variance
/// factor κ of its serial correlation (1: white; (1 + φ)/(1 − φ) for AR(1)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SignalNoise {
    /// σ̂ of one sample (kPa or mm³).
    pub sd: f64,
    /// κ ≥ 1 (dimensionless).
    pub kappa: f64,
    /// Degrees of freedom of σ̂² (`None`: known exactly).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dof: Option<f64>,
}

/// The noise of each signal of a recording.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RecordingNoise {
    /// The LV pressure (kPa).
    pub pressure: SignalNoise,
    /// The volume frames (mm³).
    pub volume: SignalNoise,
    /// The aortic pressure (kPa), where recorded.
    #[serde(default)]
    pub aortic: Option<SignalNoise>,
}

impl RecordingNoise {
    /// The noise of the signal `name` (as [`Recording::signals`] names them).
    pub fn of(&self, name: &str) -> Option<SignalNoise> {
        match name {
            "pressure" => Some(self.pressure),
            "volume" => Some(self.volume),
            _ => self.aortic,
        }
    }
}

impl BeatData {
    /// The data vector and weights of `rec` for the comparison `compare`; an error when the
    /// landmarks are compared and the recording has no phases to find them by.
    pub fn new(rec: &Recording, compare: Comparison, w: BeatWeights) -> Result<Self, Invalid> {
        let outputs = BeatOutputs::of_recording(rec, compare, Measurement::default());
        let (mut data, mut weights) = (Vec::with_capacity(outputs.len()), Vec::with_capacity(outputs.len()));
        if compare != Comparison::Landmarks {
            // ω_pressure weighs both catheters.
            let omegas = [w.pressure, w.volume, w.pressure];
            for ((_, signal), omega) in rec.signals().iter().zip(omegas) {
                let values = &signal.values;
                let n = values.len() as f64;
                let scale = values.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
                data.extend(values.iter());
                weights.extend(values.iter().map(|_| omega / (n * scale * scale)));
            }
        }
        if compare != Comparison::Series {
            let marks = rec.landmarks()?;
            let p: Vec<f64> = marks.iter().map(|m| m.pressure_kpa).collect();
            let v: Vec<f64> = marks.iter().map(|m| m.volume_mm3).collect();
            for (values, omega) in [(p, w.pressure), (v, w.volume)] {
                weights.extend(values.iter().map(|d| w.landmarks * omega / (d * d).max(f64::MIN_POSITIVE)));
                data.extend(values);
            }
        }
        Ok(Self { outputs, data, weights, effective_size: None })
    }

    /// The series of `rec` through its instruments (`measurement`), each signal weighted by its
    /// own noise: 1/(σ̂² κ) per sample, so a correlated signal's samples count as the
    /// independent data they hold (n/κ each), and the fit's χ² is in units of the noise.
    /// Err names the signal whose noise is missing or not positive.
    pub fn with_noise(rec: &Recording, measurement: Measurement, noise: &RecordingNoise) -> Result<Self, Invalid> {
        let outputs = BeatOutputs::of_recording(rec, Comparison::Series, measurement);
        let (mut data, mut weights, mut effective) = (Vec::new(), Vec::new(), 0.0);
        for (name, signal) in rec.signals() {
            let field = || format!("noise.{name}");
            let n = noise.of(name).ok_or_else(|| Invalid::new(field(), "the recording has this signal"))?;
            let values = &signal.values;
            if !(n.sd.is_finite() && n.sd > 0.0 && n.kappa.is_finite() && n.kappa >= 1.0) {
                return Err(Invalid::new(field(), format!("σ = {} and κ = {} (need σ > 0, κ ≥ 1)", n.sd, n.kappa)));
            }
            data.extend(values.iter());
            weights.extend(values.iter().map(|_| 1.0 / (n.sd * n.sd * n.kappa)));
            effective += values.len() as f64 / n.kappa;
        }
        Ok(Self { outputs, data, weights, effective_size: Some(effective) })
    }
}

/// The beat with θ mapped onto the model's parameters and the measurement's.
pub struct BeatModel {
    heart: Heart,
    base: HeartModel,
    ids: Vec<Param>,
    outputs: BeatOutputs,
}

impl BeatModel {
    /// Prepares `lv` for repeated beats setting the parameters `ids` (the heart's and the
    /// measurement's, [`Param::in_beat`]). Calibrations need a fixed step schedule
    /// ([`crate::model::cycle::StepControl::Geometric`]): adaptive steps make the outputs jump with θ by
    /// up to the step tolerance, which a difference Jacobian cannot tell from signal.
    pub fn new(lv: HeartModel, ids: Vec<Param>, outputs: BeatOutputs, par: Par) -> Result<Self, VentricleError> {
        lv.cycle.calibration_ready()?;
        outputs.validate()?;
        if let Some(bad) = ids.iter().find(|p| !p.in_beat()) {
            let why = "a beam's parameter; a beat sets the heart's and the measurement's".into();
            return Err(ParameterError::Inapplicable { name: bad.name().into(), why }.into());
        }
        let disc = lv.discretise()?;
        let heart = Heart::new(lv.clone(), disc, par)?;
        Ok(Self { heart, base: lv, ids, outputs })
    }

    /// The beat at θ (its heart parameters); an error when θ gives no valid model (a parameter
    /// out of its range).
    pub fn beat(&mut self, theta: &[f64]) -> Result<Beat, VentricleError> {
        let (ids, values): (Vec<HeartParameter>, Vec<f64>) =
            self.ids.iter().zip(theta).filter_map(|(p, v)| Some((p.heart()?, *v))).unzip();
        let lv = self.base.with_parameters(&ids, &values)?;
        self.heart.with_model(lv)?;
        Ok(self.heart.beat())
    }

    /// The outputs at θ: the beat, measured with θ's measurement parameters.
    pub fn outputs(&mut self, theta: &[f64]) -> Result<Vec<f64>, EvalFailure> {
        let mut outputs = self.outputs.clone();
        let measured: Vec<(MeasurementParameter, f64)> =
            self.ids.iter().zip(theta).filter_map(|(p, v)| Some((p.measurement()?, *v))).collect();
        outputs.measurement.set(&measured).map_err(|e| EvalFailure::model(e.to_string()))?;
        let beat = self.beat(theta).map_err(|e| EvalFailure::model(e.to_string()))?;
        outputs.of(&beat, &self.heart.model().afterload).map_err(|e| EvalFailure::model(e.to_string()))
    }
}

impl Evaluator for BeatModel {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        points.iter().map(|theta| self.outputs(theta)).collect()
    }
}

/// One beat of a family: the cycle it is simulated with (its preload, valve pressures, refill)
/// and what of it is compared.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BeatCase {
    /// The beat's cycle settings (replacing the model's).
    pub cycle: crate::model::cycle::CycleSettings,
    /// Its outputs.
    pub outputs: BeatOutputs,
}

/// Several beats of one heart with θ shared — an occlusion family, each beat at its own
/// preload: the outputs of each beat, in order. One prepared [`BeatModel`] per beat, so each
/// keeps its own end-diastolic state while θ leaves the passive problem alone.
pub struct BeatFamily {
    beats: Vec<BeatModel>,
}

impl BeatFamily {
    /// Prepares every beat of `cases` on `lv` (its cycle replaced by each case's).
    pub fn new(lv: &HeartModel, ids: &[Param], cases: &[BeatCase], par: Par) -> Result<Self, VentricleError> {
        let beats = cases
            .iter()
            .map(|c| {
                let lv = HeartModel { cycle: c.cycle.clone(), ..lv.clone() };
                BeatModel::new(lv, ids.to_vec(), c.outputs.clone(), par)
            })
            .collect::<Result<_, _>>()?;
        Ok(Self { beats })
    }
}

impl Evaluator for BeatFamily {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        points
            .iter()
            .map(|theta| {
                let mut out = Vec::new();
                for b in &mut self.beats {
                    out.extend(b.outputs(theta)?);
                }
                Ok(out)
            })
            .collect()
    }
}
