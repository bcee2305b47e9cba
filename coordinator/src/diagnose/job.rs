//! The `diagnose` job: everything a beat `calibrate` job takes, plus the catalogue of causes to
//! try, held-out beats and the family-wise significance.

use crate::calibrate::job::{CalibrateJob, CalibrationModel};
use crate::form::{recording, typed, JobError};
use lvcal_core::calibration::beat::Comparison;
use lvcal_core::calibration::parameter::Parameter;
use lvcal_core::diagnosis::catalogue::{self, Cause};
use lvcal_core::diagnosis::Heldout;
use lvcal_core::model::cycle::CycleSettings;
use serde::Deserialize;
use std::path::Path;

/// The fields a diagnosis adds to a calibration's (its keys are taken out of the job by name,
/// so no other field reaches it).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
pub(crate) struct Extras {
    /// Beats predicted, never fitted.
    #[serde(default)]
    heldout: Vec<HeldoutFile>,
    #[serde(flatten)]
    options: DiagnosisOptions,
}

/// How a diagnosis searches: the causes, its significance and how many it fits in full.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DiagnosisOptions {
    /// Cause names to try (default: the whole catalogue).
    #[serde(default)]
    pub catalogue: Option<Vec<String>>,
    /// Family-wise α (default 0.01).
    #[serde(default = "default_significance")]
    pub significance: f64,
    /// How many of the best candidates get a full extended fit (default 3).
    #[serde(default = "default_fit_best")]
    pub fit_best: usize,
}

impl DiagnosisOptions {
    /// The causes to try, checked against the baseline's parameters: Err((field, reason)).
    pub fn causes(&self, baseline: &[Parameter]) -> Result<Vec<Cause>, (String, String)> {
        let causes = match &self.catalogue {
            Some(names) => {
                if names.is_empty() {
                    return Err((
                        "catalogue".into(),
                        "at least one cause (leave it out for the whole catalogue)".into(),
                    ));
                }
                if let Some((k, n)) = names.iter().enumerate().find(|(k, n)| names[..*k].contains(n)) {
                    return Err((format!("catalogue[{k}]"), format!("`{n}` is listed twice")));
                }
                catalogue::named(names).map_err(|e| (e.field, e.reason))?
            }
            None => catalogue::all(),
        };
        if !(self.significance > 0.0 && self.significance < 0.5) {
            return Err(("significance".into(), format!("{}: a family-wise α in (0, 0.5)", self.significance)));
        }
        if self.fit_best == 0 {
            return Err(("fit_best".into(), "at least one candidate is fitted".into()));
        }
        for c in &causes {
            if let Some(x) = c.parameters.iter().find(|x| baseline.iter().any(|p| p.name == x.parameter)) {
                return Err((
                    "catalogue".into(),
                    format!("cause `{}` adds `{}`, which the baseline already fits (parameters)", c.name, x.parameter),
                ));
            }
        }
        Ok(causes)
    }
}

/// A held-out beat: its recording (path relative to the job file) and the cycle fields that
/// differ from the job's (`end_diastolic_pressure_kpa`, say).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct HeldoutFile {
    /// The beat's recording (CSV, path relative to the job file).
    recording: String,
    /// The cycle fields that differ from the job's (`end_diastolic_pressure_kpa`, say).
    #[serde(default)]
    cycle: serde_json::Map<String, serde_json::Value>,
}

fn default_significance() -> f64 {
    0.01
}

fn default_fit_best() -> usize {
    3
}

/// A diagnosis job.
#[derive(Debug, Clone)]
pub struct DiagnoseJob {
    /// The baseline calibration (a ventricle and a recorded beat).
    pub calibrate: CalibrateJob,
    /// The candidates.
    pub causes: Vec<Cause>,
    /// Held-out beats with their cycles.
    pub heldout: Vec<Heldout>,
    /// Family-wise α.
    pub significance: f64,
    /// Extended fits of the best candidates.
    pub fit_best: usize,
}

/// Parses a diagnose job's body (the `kind` removed).
pub fn parse(mut value: serde_json::Value, origin: &str, dir: &Path) -> Result<DiagnoseJob, JobError> {
    let invalid =
        |field: &str, reason: String| JobError::Invalid { path: origin.to_string(), field: field.into(), reason };
    let object = value.as_object_mut().expect("checked by the caller");
    let mut extras = serde_json::Map::new();
    for key in ["catalogue", "heldout", "significance", "fit_best"] {
        if let Some(v) = object.remove(key) {
            extras.insert(key.to_string(), v);
        }
    }
    let extras: Extras = typed(serde_json::Value::Object(extras), origin)?;
    let calibrate = crate::calibrate::job::read(value, origin, dir)?;
    let causes = extras.options.causes(&calibrate.parameters).map_err(|(f, why)| invalid(&f, why))?;
    let CalibrationModel::Ventricle(model) = &calibrate.model else {
        return Err(invalid("ventricle", "a diagnosis needs a ventricle and a recorded beat".into()));
    };
    let mut heldout = Vec::new();
    for (k, h) in extras.heldout.iter().enumerate() {
        let field = format!("heldout[{k}]");
        let recording = recording(&dir.join(&h.recording), &format!("{field}.recording"), origin)?;
        let mut cycle = serde_json::to_value(&model.cycle).expect("settings serialise");
        for (key, v) in &h.cycle {
            cycle[key] = v.clone();
        }
        let cycle: CycleSettings = typed(cycle, &format!("{origin}: {field}.cycle"))?;
        cycle.validate().map_err(|e| invalid(&format!("{field}.{}", e.field), e.reason))?;
        heldout.push(Heldout { label: h.recording.clone(), recording, cycle });
    }
    let job = DiagnoseJob {
        calibrate,
        causes,
        heldout,
        significance: extras.options.significance,
        fit_best: extras.options.fit_best,
    };
    validate(&job).map_err(|(field, reason)| invalid(&field, reason))?;
    Ok(job)
}

/// Checks the calibration and that it is of a recorded beat with its phases, compared as a
/// series.
fn validate(d: &DiagnoseJob) -> Result<(), (String, String)> {
    crate::calibrate::job::validate(&d.calibrate)?;
    let rec = d
        .calibrate
        .recording
        .as_ref()
        .ok_or_else(|| ("data.recording".to_string(), "a diagnosis needs a recorded beat".to_string()))?;
    if rec.phase.is_none() {
        return Err((
            "data.recording".into(),
            "a diagnosis needs the recording's `phase` column (the noise is estimated within phases)".into(),
        ));
    }
    if d.calibrate.data.compare.is_some_and(|c| c != Comparison::Series) {
        return Err(("data.compare".into(), "a diagnosis compares the series".into()));
    }
    Ok(())
}
