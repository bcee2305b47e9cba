//! What a diagnosis needs (its setup, where it gets evaluators) and why one could not be made.

use super::catalogue::Cause;
use crate::calibration::beat::RecordingNoise;
use crate::calibration::measurement::Measurement;
use crate::calibration::objective::{Objective, ObjectiveError};
use crate::calibration::optim::{EvalFailure, Evaluator, Options};
use crate::calibration::parameter::Parameter;
use crate::error::Invalid;
use crate::measured::recording::Recording;
use crate::model::cycle::CycleSettings;
use crate::model::heart::HeartModel;

/// Where the diagnosis gets evaluators: one per objective (in-process, or a pool of workers).
pub trait Evaluators {
    /// An evaluator of `objective` ([`DiagnosisError::NoEvaluator`] when none can be had).
    fn evaluator(&mut self, objective: &Objective) -> Result<Box<dyn Evaluator + '_>, DiagnosisError>;
}

/// Why a diagnosis could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiagnosisError {
    /// A field of the setup or the catalogue is rejected.
    #[error(transparent)]
    Invalid(#[from] Invalid),
    /// No evaluator for an objective (the model cannot be prepared, the workers are gone, a log
    /// cannot be opened).
    #[error("{0}")]
    NoEvaluator(String),
    /// The model fails at the baseline fit.
    #[error("at the baseline fit: {0}")]
    AtBaseline(EvalFailure),
    /// A baseline parameter's sensitivity column could not be formed.
    #[error("sensitivity column `{name}`: {why}")]
    Sensitivity { name: String, why: String },
    /// A fit did not start (its start point could not be evaluated).
    #[error("the fit of {names:?} did not run: {why}")]
    DidNotRun { names: Vec<String>, why: String },
    /// The model fails at a fitted point.
    #[error("at the fit of {names:?}: {failure}")]
    AtFit { names: Vec<String>, failure: EvalFailure },
}

impl From<ObjectiveError> for DiagnosisError {
    fn from(e: ObjectiveError) -> Self {
        DiagnosisError::NoEvaluator(e.to_string())
    }
}

/// A beat predicted, never fitted: its recording and the cycle it was recorded with (another
/// preload, say).
#[derive(Clone, Debug)]
pub struct Heldout {
    /// What the report calls it: the recording's file, or the beat's number in a subject.
    pub label: String,
    pub recording: Recording,
    pub cycle: CycleSettings,
}

/// What a diagnosis needs.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The baseline model (its cycle: the recorded beat's).
    pub model: HeartModel,
    /// The baseline θ: each parameter with its start and bounds.
    pub parameters: Vec<Parameter>,
    /// The recorded beat (with its phase column).
    pub recording: Recording,
    /// Each signal's noise, where it is known from more than this beat (a whole recording's);
    /// `None`: estimated within the beat.
    pub noise: Option<RecordingNoise>,
    /// How the recording measured the beat (its instruments): the fits' measurement, the
    /// measurement causes' ψ set on top of it.
    pub measurement: Measurement,
    pub optimiser: Options,
    /// The candidates.
    pub causes: Vec<Cause>,
    pub heldout: Vec<Heldout>,
    /// Family-wise α.
    pub significance: f64,
    /// How many of the best candidates get a full extended fit.
    pub fit_best: usize,
}
