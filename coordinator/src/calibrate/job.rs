//! The `calibrate` job's file form: the model (a beam, or a ventricle with its cycle), the
//! parameters with their bounds, the data (tip deflections, a filling curve or a recorded beat)
//! and the optimiser — read, then checked against what that model may fit.

use crate::cantilever::{validate_beam, BeamSpec};
use crate::form::{recording, typed, ventricle, JobError};
use lvcal_core::calibration::beat::Comparison;
use lvcal_core::calibration::optim::Options;
use lvcal_core::calibration::parameter::{Param, Parameter, PRESSURE_OFFSET};
use lvcal_core::measured::recording::Recording;
use lvcal_core::model::cycle::CycleSettings;
use lvcal_core::model::heart::HeartModel;
use lvcal_core::model::parameters::Named;
use serde::Deserialize;
use std::path::Path;

/// Measured data of a calibration: beam tip deflections, a filling curve, or a recorded beat.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DataSpec {
    /// A recorded beat: a CSV file (path relative to the job file) with columns `time_s`,
    /// `pressure_kPa` (or `pressure_mmHg`), `volume_mm3` (or `volume_ml`) and optionally
    /// `phase`; t = 0 is end-diastole.
    #[serde(default)]
    pub recording: Option<String>,
    /// What of the beat is compared with the recording: `series` (P and V at the recording's
    /// times; the default), `landmarks` (7.18–7.19; needs the `phase` column) or `both`.
    #[serde(default)]
    pub compare: Option<Comparison>,
    /// Weights of the recording's parts (dimensionless, default 1 each; see `calibrate`).
    #[serde(default)]
    pub weights: lvcal_core::calibration::beat::BeatWeights,
    /// Vertical (downward) tip deflection per traction of the beam (m).
    #[serde(default)]
    pub tip_deflection_m: Option<Vec<f64>>,
    /// Filling curve: cavity volume at given pressures (kPa, mm³), pressures ascending.
    #[serde(default)]
    pub filling: Option<Vec<lvcal_core::mechanics::cavity::PvPoint>>,
    /// Each signal's noise — σ in its unit (kPa, mm³) and κ ≥ 1, the long-run variance factor
    /// of its serial correlation — weighting the recording by 1/(σ²κ) instead of `weights`
    /// (a `subject` job sets it from the recording's own noise).
    #[serde(default)]
    pub noise: Option<lvcal_core::calibration::beat::RecordingNoise>,
    /// How the recording measured the beat: the volume frames' acquisition window
    /// (`volume_window_s`, s) and stamp (`volume_stamp`: `start` or `centre`), the catheter
    /// pressures' low-pass (`pressure_filter_s`, the Gaussian's σ in s), fixed offsets (kPa, mm³)
    /// and lag (s). Default: the recording is the beat itself.
    #[serde(default)]
    pub measurement: Option<lvcal_core::calibration::measurement::Measurement>,
}

/// The job-file form of a calibration: the model is a `beam`, or a `ventricle` (inline or a
/// model file's path, relative to the job file).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct CalibrateFile {
    /// The cantilever, fitted to tip deflections (give `beam` or `ventricle`).
    #[serde(default)]
    beam: Option<BeamSpec>,
    /// The LV: a model file's path (relative to the job file) or the model inline.
    #[serde(default)]
    #[schemars(with = "Option<crate::form::ModelRef>")]
    ventricle: Option<serde_json::Value>,
    /// The calibrated parameters: name, start, bounds, each in its own unit.
    parameters: Vec<Parameter>,
    /// The measured data.
    data: DataSpec,
    /// The beat's cycle settings for the calibration, replacing the model file's.
    #[serde(default)]
    cycle: Option<CycleSettings>,
    /// Optimiser settings (defaults: the thesis's, DESIGN §7).
    #[serde(default)]
    optimiser: Options,
}

/// The model a calibration fits.
#[derive(Debug, Clone)]
pub enum CalibrationModel {
    /// The cantilever, fitted to tip deflections.
    Beam(Box<BeamSpec>),
    /// The LV, fitted to a filling curve or a recorded beat. A job's `cycle` (the beat's
    /// settings for the calibration) replaces the model file's.
    Ventricle(Box<HeartModel>),
}

/// A calibration job.
#[derive(Debug, Clone)]
pub struct CalibrateJob {
    /// The model, with the values of parameters that are not calibrated.
    pub model: CalibrationModel,
    /// The calibrated parameters.
    pub parameters: Vec<Parameter>,
    /// The data.
    pub data: DataSpec,
    /// The recorded beat `data.recording` names, read.
    pub recording: Option<Recording>,
    /// Further recorded beats fitted at once with the first, each with its own cycle (a
    /// multi-beat fit of an occlusion family; built by `subject` jobs). Empty: one beat.
    pub family: Vec<(Recording, CycleSettings)>,
    /// Optimiser settings (defaults: the thesis's, DESIGN §7).
    pub optimiser: Options,
}

/// A calibration's file form, its model and recording read.
pub(crate) fn read(value: serde_json::Value, origin: &str, dir: &Path) -> Result<CalibrateJob, JobError> {
    let schema =
        |field: &str, reason: String| JobError::Schema { path: origin.to_string(), field: field.to_string(), reason };
    let f: CalibrateFile = typed(value, origin)?;
    let model = match (f.beam, f.ventricle, f.cycle) {
        (Some(b), None, None) => CalibrationModel::Beam(Box::new(b)),
        (None, Some(v), cycle) => {
            let mut lv = ventricle(v, origin, dir)?;
            lv.cycle = cycle.unwrap_or(lv.cycle);
            CalibrationModel::Ventricle(Box::new(lv))
        }
        (Some(_), _, Some(_)) => return Err(schema("cycle", "a beam has no cycle".into())),
        _ => return Err(schema("beam", "give exactly one model: `beam` or `ventricle`".into())),
    };
    let recording = match &f.data.recording {
        Some(rel) => Some(recording(&dir.join(rel), "data.recording", origin)?),
        None => None,
    };
    Ok(CalibrateJob {
        model,
        parameters: f.parameters,
        data: f.data,
        recording,
        family: Vec::new(),
        optimiser: f.optimiser,
    })
}

/// Parses and validates a `calibrate` job's body (the `kind` removed).
pub fn parse(value: serde_json::Value, origin: &str, dir: &Path) -> Result<CalibrateJob, JobError> {
    let job = read(value, origin, dir)?;
    validate(&job).map_err(|(field, reason)| JobError::invalid(origin, &field, reason))?;
    Ok(job)
}

/// Checks a calibration: its data against its model, and each parameter against what that
/// model may fit.
pub fn validate(c: &CalibrateJob) -> Result<(), (String, String)> {
    let allowed: fn(Param) -> bool = match (&c.model, &c.data) {
        (CalibrationModel::Beam(b), DataSpec { tip_deflection_m: Some(d), filling: None, recording: None, .. }) => {
            validate_beam(b, "beam")?;
            if d.len() != b.tractions_pa.len() {
                return Err((
                    "data.tip_deflection_m".into(),
                    format!("{} values for {} tractions", d.len(), b.tractions_pa.len()),
                ));
            }
            if d.iter().any(|v| !v.is_finite() || *v == 0.0) {
                return Err((
                    "data.tip_deflection_m".into(),
                    "values must be finite and non-zero (weights are 1/d²)".into(),
                ));
            }
            |p| p.beam().is_some()
        }
        (
            CalibrationModel::Ventricle(lv),
            DataSpec { filling: Some(f), tip_deflection_m: None, recording: None, .. },
        ) => {
            lv.validate().map_err(|e| ("ventricle".to_string(), e.to_string()))?;
            if f.is_empty()
                || f.iter().any(|p| !(p.pressure_kpa.is_finite() && p.volume_mm3 > 0.0 && p.volume_mm3.is_finite()))
            {
                return Err((
                    "data.filling".into(),
                    "needs points with finite pressure_kPa and positive, finite volume_mm3".into(),
                ));
            }
            if f.windows(2).any(|w| w[1].pressure_kpa <= w[0].pressure_kpa) {
                return Err(("data.filling".into(), "pressures must be strictly ascending".into()));
            }
            validate_filling_offset(c, f[0].pressure_kpa)?;
            Param::in_filling
        }
        (
            CalibrationModel::Ventricle(lv),
            DataSpec { recording: Some(_), tip_deflection_m: None, filling: None, .. },
        ) => {
            lv.validate().map_err(|e| ("ventricle".to_string(), e.to_string()))?;
            validate_beat_data(c)?;
            Param::in_beat
        }
        (CalibrationModel::Beam(_), _) => {
            return Err(("data".into(), "a beam is fitted to `tip_deflection_m` only".into()))
        }
        (CalibrationModel::Ventricle(_), _) => {
            return Err(("data".into(), "a ventricle is fitted to one of `filling` or `recording`".into()))
        }
    };
    if c.parameters.is_empty() {
        return Err(("parameters".into(), "at least one parameter to calibrate is needed".into()));
    }
    for (k, p) in c.parameters.iter().enumerate() {
        let field = |f: &str| format!("parameters[{k}].{f}");
        if !allowed(p.name) {
            let known: Vec<&str> = Param::all().into_iter().filter(|p| allowed(*p)).map(Param::name).collect();
            return Err((field("name"), format!("`{}` is not a parameter of this model; one of {known:?}", p.name)));
        }
        if c.parameters[..k].iter().any(|q| q.name == p.name) {
            return Err((field("name"), format!("`{}` is listed twice", p.name)));
        }
        lvcal_core::calibration::optim::check_bounds(p.start, p.lower, p.upper, true)
            .map_err(|e| (field(&e.field), e.reason))?;
        if let (CalibrationModel::Ventricle(lv), Some(h)) = (&c.model, p.name.heart()) {
            for (bound, value) in [("lower", p.lower), ("upper", p.upper)] {
                lv.with_parameters(&[h], &[value])
                    .map_err(|e| (field(bound), format!("{value}: the model refuses it: {e}")))?;
            }
        }
    }
    c.optimiser.validate().map_err(|e| ("optimiser".into(), e.to_string()))
}

fn validate_beat_data(c: &CalibrateJob) -> Result<(), (String, String)> {
    let rec = c.recording.as_ref().expect("read with the job");
    let compare = c.data.compare.unwrap_or(Comparison::Series);
    if compare != Comparison::Series {
        rec.landmarks().map_err(|e| ("data.compare".to_string(), format!("{e} (data.recording)")))?;
    }
    c.data.weights.validate().map_err(|e| (format!("data.weights.{}", e.field), e.reason))?;
    if let CalibrationModel::Ventricle(lv) = &c.model {
        lv.cycle.calibration_ready().map_err(|e| (e.field, e.reason))?;
    }
    if !c.family.is_empty() && compare != Comparison::Series {
        return Err(("data.compare".into(), "a multi-beat fit compares the series".into()));
    }
    for (k, (_, cycle)) in c.family.iter().enumerate() {
        cycle.validate().map_err(|e| (format!("family[{k}].{}", e.field), e.reason))?;
        cycle.calibration_ready().map_err(|e| (format!("family[{k}].{}", e.field), e.reason))?;
    }
    Ok(())
}

/// The filling is simulated from 0 kPa up: a recorded pressure p is filled to p − δ, so every
/// p − δ must be positive — the lowest pressure needs an offset bounded below it.
fn validate_filling_offset(c: &CalibrateJob, lowest_kpa: f64) -> Result<(), (String, String)> {
    match c.parameters.iter().position(|p| p.name == PRESSURE_OFFSET) {
        Some(k) if c.parameters[k].upper >= lowest_kpa => Err((
            format!("parameters[{k}].upper"),
            format!(
                "{} kPa: the offset must stay below the lowest filling pressure, {lowest_kpa} kPa (the model is filled to p − offset > 0)",
                c.parameters[k].upper
            ),
        )),
        None if lowest_kpa <= 0.0 => Err((
            "data.filling".into(),
            format!("a pressure of {lowest_kpa} kPa needs the `{PRESSURE_OFFSET}` parameter (the model fills from 0 kPa up)"),
        )),
        _ => Ok(()),
    }
}
