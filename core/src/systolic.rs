//! The beat as a calibration model (thesis 7.3.2.2; DESIGN §7): θ (active, Windkessel or
//! passive parameters) ↦ what a recording of the beat is compared with — the pressure and
//! volume at the recording's own times (a fixed-length vector that varies smoothly with θ),
//! the thesis's three landmarks (7.17–7.21), or both.
//!
//! [`BeatData`] is the other half: the recording as a data vector in the outputs' order, with
//! the weights of (7.17, 7.20–7.21) — one place for both, tested together.
//!
//! ```
//! use lvcal_core::recording::Recording;
//! use lvcal_core::systolic::{BeatData, BeatWeights, Comparison};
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

use crate::cycle::{Beat, Landmark};
use crate::heart::{Heart, HeartModel};
use crate::optim::{EvalFailure, Evaluator};
use crate::parameters::{owned_by, unknown, ParameterError, Parameters};
use crate::recording::Recording;
use crate::ventricle::VentricleError;
use faer::Par;
use serde::{Deserialize, Serialize};

/// What a beat is compared with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Comparison {
    /// P(t_i) for every time, then V(t_i) (kPa, mm³).
    Series,
    /// (7.18–7.19): P at end-IVC, peak pressure, end-ejection, then V at the same three.
    Landmarks,
    /// The series, then the landmarks.
    Both,
}

/// The model outputs of one evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeatOutputs {
    /// The recording's times since end-diastole (s).
    pub times_s: Vec<f64>,
    /// Which outputs.
    pub comparison: Comparison,
    /// How the recording measured the beat (neutral by default: the beat itself).
    #[serde(default, skip_serializing_if = "Measurement::is_neutral")]
    pub measurement: Measurement,
}

/// How a recording relates to the simulated beat: additive offsets of the recorded signals
/// (a pressure transducer's zero, a volume calibration's intercept) and a delay of the
/// recorded pressure behind the volume (sensor or filter lag). All zero: the recording is the
/// beat plus noise. These are parameters of the objective, not of the heart: the diagnosis's
/// measurement causes fit them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Measurement {
    /// Added to every simulated pressure (kPa).
    pub pressure_offset_kpa: f64,
    /// Added to every simulated volume (mm³).
    pub volume_offset_mm3: f64,
    /// The recorded pressure at t is the beat's at t − lag (s); the volume is not delayed.
    pub pressure_lag_s: f64,
}

impl Measurement {
    /// True when the recording is the beat itself.
    pub fn is_neutral(&self) -> bool {
        *self == Measurement::default()
    }
}

impl Parameters for Measurement {
    const NAMES: &'static [&'static str] = &["pressure_offset_kpa", "volume_offset_mm3", "pressure_lag_s"];

    fn slot(&mut self, name: &str) -> Result<&mut f64, ParameterError> {
        self.field(name)
    }
}

impl Measurement {
    fn field(&mut self, name: &str) -> Result<&mut f64, ParameterError> {
        Ok(match name {
            "pressure_offset_kpa" => &mut self.pressure_offset_kpa,
            "volume_offset_mm3" => &mut self.volume_offset_mm3,
            "pressure_lag_s" => &mut self.pressure_lag_s,
            _ => return Err(unknown::<Measurement>(name)),
        })
    }
}

impl BeatOutputs {
    /// Length of the output vector.
    pub fn len(&self) -> usize {
        let series = 2 * self.times_s.len();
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

    /// The outputs of a simulated beat; a beat that failed, or lacks a compared landmark, is an
    /// error naming why.
    pub fn of(&self, beat: &Beat) -> Result<Vec<f64>, String> {
        if let Some(f) = &beat.failure {
            return Err(f.to_string());
        }
        let m = &self.measurement;
        let mut out = Vec::with_capacity(self.len());
        if self.comparison != Comparison::Landmarks {
            let (mut p, v) = crate::recording::sample(&beat.trace, &self.times_s);
            if m.pressure_lag_s != 0.0 {
                let delayed: Vec<f64> = self.times_s.iter().map(|t| t - m.pressure_lag_s).collect();
                p = crate::recording::sample(&beat.trace, &delayed).0;
            }
            out.extend(p.iter().map(|p| p + m.pressure_offset_kpa));
            out.extend(v.iter().map(|v| v + m.volume_offset_mm3));
        }
        if self.comparison != Comparison::Series {
            let l = &beat.landmarks;
            let marks: Vec<Landmark> =
                [("end_ivc", l.end_ivc), ("peak_pressure", l.peak_pressure), ("end_ejection", l.end_ejection)]
                    .into_iter()
                    .map(|(name, m)| m.ok_or(format!("the beat has no {name}")))
                    .collect::<Result<_, _>>()?;
            out.extend(marks.iter().map(|l| l.pressure_kpa + m.pressure_offset_kpa));
            out.extend(marks.iter().map(|l| l.volume_mm3 + m.volume_offset_mm3));
        }
        Ok(out)
    }

    /// Checks the times, naming the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.times_s.is_empty() && self.comparison != Comparison::Landmarks {
            return Err("times_s: the series needs at least one time".into());
        }
        if self.times_s.iter().any(|t| !(t.is_finite() && *t >= 0.0)) || self.times_s.windows(2).any(|w| w[1] <= w[0]) {
            return Err("times_s: must be finite, ≥ 0 and strictly increasing".into());
        }
        Ok(())
    }
}

/// The weights ω of (7.17) for a recorded beat, dimensionless.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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
    /// Checks that every weight is finite and ≥ 0: Err((field, why)).
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        for (field, v) in [("pressure", self.pressure), ("volume", self.volume), ("landmarks", self.landmarks)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((field, format!("{v}: must be finite and ≥ 0")));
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
}

impl BeatData {
    /// The data vector and weights of `rec` for the comparison `compare`; an error when the
    /// landmarks are compared and the recording has no phases to find them by.
    pub fn new(rec: &Recording, compare: Comparison, w: BeatWeights) -> Result<Self, String> {
        let outputs =
            BeatOutputs { times_s: rec.time_s.clone(), comparison: compare, measurement: Measurement::default() };
        let (mut data, mut weights) = (Vec::with_capacity(outputs.len()), Vec::with_capacity(outputs.len()));
        if compare != Comparison::Landmarks {
            let n = rec.len() as f64;
            for (values, omega) in [(&rec.pressure_kpa, w.pressure), (&rec.volume_mm3, w.volume)] {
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
        Ok(Self { outputs, data, weights })
    }
}

/// Every parameter a beat objective may fit: the heart model's
/// ([`HeartModel::parameter_names`]), then the measurement's.
pub fn beat_parameter_names() -> Vec<&'static str> {
    [HeartModel::parameter_names(), Measurement::NAMES.to_vec()].concat()
}

/// The beat with θ mapped onto the model's parameters and the measurement's.
pub struct BeatModel {
    heart: Heart,
    base: HeartModel,
    names: Vec<String>,
    outputs: BeatOutputs,
}

impl BeatModel {
    /// Prepares `lv` for repeated beats setting the parameters `names` (of
    /// [`beat_parameter_names`]). Calibrations need a fixed step schedule
    /// ([`crate::cycle::StepControl::Geometric`]): adaptive steps make the outputs jump with θ by
    /// up to the step tolerance, which a difference Jacobian cannot tell from signal.
    pub fn new(lv: HeartModel, names: Vec<String>, outputs: BeatOutputs, par: Par) -> Result<Self, VentricleError> {
        lv.cycle.calibration_ready().map_err(VentricleError::Field)?;
        outputs.validate().map_err(VentricleError::Field)?;
        let known = beat_parameter_names();
        if let Some(bad) = names.iter().find(|n| !known.contains(&n.as_str())) {
            return Err(ParameterError::Unknown { name: bad.clone(), known }.into());
        }
        let disc = lv.discretise()?;
        let heart = Heart::new(lv.clone(), disc, par)?;
        Ok(Self { heart, base: lv, names, outputs })
    }

    /// The beat at θ (its heart parameters); an error when θ gives no valid model (a parameter
    /// out of its range).
    pub fn beat(&mut self, theta: &[f64]) -> Result<Beat, VentricleError> {
        let (names, values): (Vec<String>, Vec<f64>) =
            self.names.iter().zip(theta).filter(|(n, _)| !Measurement::owns(n)).map(|(n, v)| (n.clone(), *v)).unzip();
        let lv = self.base.with_parameters(&names, &values)?;
        self.heart.with_model(lv)?;
        Ok(self.heart.beat())
    }

    /// The outputs at θ: the beat, measured with θ's measurement parameters.
    pub fn outputs(&mut self, theta: &[f64]) -> Result<Vec<f64>, EvalFailure> {
        let mut outputs = self.outputs.clone();
        outputs
            .measurement
            .set(&owned_by::<Measurement>(&self.names, theta))
            .map_err(|e| EvalFailure::model(e.to_string()))?;
        let beat = self.beat(theta).map_err(|e| EvalFailure::model(e.to_string()))?;
        outputs.of(&beat).map_err(EvalFailure::model)
    }
}

impl Evaluator for BeatModel {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        points.iter().map(|theta| self.outputs(theta)).collect()
    }
}

/// One beat of a family: the cycle it is simulated with (its preload, valve pressures, refill)
/// and what of it is compared.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeatCase {
    /// The beat's cycle settings (replacing the model's).
    pub cycle: crate::cycle::CycleSettings,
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
    pub fn new(lv: &HeartModel, names: &[String], cases: &[BeatCase], par: Par) -> Result<Self, VentricleError> {
        let beats = cases
            .iter()
            .map(|c| {
                let lv = HeartModel { cycle: c.cycle.clone(), ..lv.clone() };
                BeatModel::new(lv, names.to_vec(), c.outputs.clone(), par)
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
