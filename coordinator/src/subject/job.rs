//! The `subject` job: a measured recording to a fitted heart and its diagnosis, in one run —
//! the import, the reference wall sized to the subject, the passive law fitted to the
//! end-diastolic pressure–volume pairs of all trusted beats (with the catheter's pressure
//! offset), then the active and afterload parameters fitted to one beat — or to several at
//! once, an occlusion family — each with its own preload, valve pressures and timing, and, if
//! asked, the diagnosis of the one beat with other beats held out. Everything the later stages
//! need from the data is checked here, so a bad beat number or parameter is a job error before
//! any simulation; [`super::plan`] builds the stages from it.

use crate::calibrate::job::{CalibrateJob, CalibrationModel};
use crate::diagnose::job::DiagnosisOptions;
use crate::form::{typed, ventricle, JobError};
use crate::import::job::{self as import, ImportJob};
use lvcal_core::calibration::optim::Options;
use lvcal_core::calibration::parameter::Param;
use lvcal_core::calibration::parameter::Parameter;
use lvcal_core::measured::{self, Imported};
use lvcal_core::model::cycle::CycleSettings;
use lvcal_core::model::heart::HeartModel;
use lvcal_core::model::ventricle::PassiveParameter;
use serde::Deserialize;
use std::path::Path;

#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct SubjectFile {
    /// The `import` job file of the recording (path relative to this job file).
    import: String,
    /// The LV: a model file's path (relative to the job file) or the model inline.
    #[schemars(with = "crate::form::ModelRef")]
    ventricle: serde_json::Value,
    /// The beat's cycle settings, replacing the model's.
    #[serde(default)]
    cycle: Option<CycleSettings>,
    /// Size the reference wall to the subject's measured wall volume (default true).
    #[serde(default = "yes")]
    size_to_wall: bool,
    /// The passive stage.
    passive: PassiveSpec,
    /// The fitted beats (1-based, as in `beats.csv`): one, or several fitted at once.
    beats: Vec<usize>,
    /// The fitted beats' parameters: name, start, bounds, each in its own unit.
    parameters: Vec<Parameter>,
    /// Beats predicted, never fitted (1-based).
    #[serde(default)]
    heldout: Vec<usize>,
    /// The diagnosis of the fitted beat, if asked.
    #[serde(default)]
    diagnose: Option<DiagnosisOptions>,
    /// Optimiser settings (defaults: the thesis's, DESIGN §7).
    #[serde(default)]
    optimiser: Options,
    /// How the fitted beats' signals are weighted.
    #[serde(default)]
    weights: Weighting,
}

/// How the fitted beats' signals are weighted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    /// Each signal alike: ω/(N s²), s its largest magnitude (its mean squared relative misfit).
    /// The default: on the swine beat the model's misfit is 30–250 noise σ per sample, and
    /// weights from the noise alone let the pressures' 230 precise samples decide the fit — it
    /// abandons the volume (20 ml RMS, no ejection; `docs/methods.md`).
    #[default]
    Scale,
    /// Each signal by its own noise, 1/(σ̂² κ), from the whole recording
    /// ([`crate::import::recording_noise`]): the statistically weighted fit, right where the
    /// model's misfit is at the noise.
    Noise,
}

fn yes() -> bool {
    true
}

/// The passive stage: what is fitted to the end-diastolic pairs, and of which beats.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PassiveSpec {
    /// Passive parameters (`a`, `a1`…`a6`, `reference_scale`, …) and `pressure_offset_kpa`;
    /// a `reference_scale` starts at the wall-sized scale where the wall was sized.
    pub parameters: Vec<Parameter>,
    /// Beats whose (EDP, EDV) are fitted (default: the occlusion's unflagged beats,
    /// [`SubjectJob::passive_beats`]).
    #[serde(default)]
    pub beats: Option<Vec<usize>>,
    /// Optimiser settings of this stage (default: the job's).
    #[serde(default)]
    pub optimiser: Option<Options>,
}

/// A subject job, its recording imported.
#[derive(Debug, Clone)]
pub struct SubjectJob {
    /// The import (its traces read).
    pub import: ImportJob,
    /// The imported beats.
    pub imported: Imported,
    /// The model, its reference wall sized to the subject when `size_to_wall` (the default)
    /// and the import measured the wall.
    pub model: HeartModel,
    /// The reference scale the sizing chose (`None`: not sized).
    pub sized_scale: Option<f64>,
    /// The passive stage.
    pub passive: PassiveSpec,
    /// The fitted beats (1-based, as in `beats.csv`): one, or several fitted at once.
    pub beats: Vec<usize>,
    /// The fitted beats' parameters.
    pub parameters: Vec<Parameter>,
    /// Beats predicted, never fitted.
    pub heldout: Vec<usize>,
    /// The diagnosis, if asked.
    pub diagnose: Option<DiagnosisOptions>,
    /// Each signal's noise over the whole recording (`None`: too few samples to tell; the
    /// beats are then weighted by their scale).
    pub noise: Option<lvcal_core::calibration::beat::RecordingNoise>,
    /// How the fitted beats' signals are weighted (`weights`: `scale`, the default, or `noise`).
    pub weights: Weighting,
    /// Optimiser settings.
    pub optimiser: Options,
}

/// Parses a `subject` job, importing its recording.
pub fn parse(value: serde_json::Value, origin: &str, dir: &Path) -> Result<SubjectJob, JobError> {
    let f: SubjectFile = typed(value, origin)?;
    let invalid =
        |field: &str, reason: String| JobError::Invalid { path: origin.to_string(), field: field.into(), reason };
    let import_path = dir.join(&f.import);
    let import_text = std::fs::read_to_string(&import_path).map_err(|source| JobError::Read {
        what: "import job",
        path: import_path.display().to_string(),
        source,
    })?;
    let mut import_value = crate::form::strict::parse(&import_text).map_err(|e| invalid("import", e.to_string()))?;
    if let Some(o) = import_value.as_object_mut() {
        if o.remove("kind").is_some_and(|k| k != "import") {
            return Err(invalid("import", format!("{}: not an `import` job", f.import)));
        }
    }
    let import_origin = import_path.display().to_string();
    let import = import::parse(import_value, &import_origin, import_path.parent().unwrap_or(Path::new(".")))?;
    let imported = measured::import_with(import.traces.clone(), import.alignment, import.instruments).map_err(|e| {
        let (field, why) = crate::import::failure(&import, &e);
        invalid("import", format!("{}: field `{field}`: {why}", f.import))
    })?;
    let mut model = ventricle(f.ventricle, origin, dir)?;
    model.cycle = f.cycle.unwrap_or(model.cycle);
    let sized_scale = match (f.size_to_wall, crate::import::wall_volume(&import.traces)) {
        (true, Some(w)) => {
            let s = model.ventricle.reference_scale * (w / model.ventricle.reference().wall_volume()).cbrt();
            model.ventricle.reference_scale = s;
            Some(s)
        }
        _ => None,
    };
    let mut passive = f.passive;
    if let (Some(s), Some(p)) =
        (sized_scale, passive.parameters.iter_mut().find(|p| p.name == Param::from(PassiveParameter::ReferenceScale)))
    {
        p.start = s.max(p.lower).min(p.upper);
    }
    let known: Vec<usize> = imported.beats.iter().map(|b| b.summary.beat).collect();
    // A list of beats: each imported, none twice.
    let check = |field: &str, beats: &[usize]| {
        for (i, &k) in beats.iter().enumerate() {
            if !known.contains(&k) {
                return Err(invalid(
                    &format!("{field}[{i}]"),
                    format!("beat {k} is not among the imported beats {known:?}"),
                ));
            }
            if beats[..i].contains(&k) {
                return Err(invalid(&format!("{field}[{i}]"), format!("beat {k} is listed twice")));
            }
        }
        Ok(())
    };
    if f.beats.is_empty() {
        return Err(invalid("beats", "at least one beat is fitted".into()));
    }
    check("beats", &f.beats)?;
    if f.diagnose.is_some() && f.beats.len() > 1 {
        return Err(invalid("beats", format!("{:?}: a diagnosis fits one beat", f.beats)));
    }
    if !f.heldout.is_empty() && f.diagnose.is_none() {
        return Err(invalid("heldout", "held-out beats are predicted by a diagnosis: give `diagnose` too".into()));
    }
    check("heldout", &f.heldout)?;
    for (i, &k) in f.heldout.iter().enumerate() {
        if f.beats.contains(&k) {
            return Err(invalid(&format!("heldout[{i}]"), format!("beat {k} is a fitted beat")));
        }
    }
    let passive_beats = passive.beats.as_deref().unwrap_or_default();
    if passive.beats.is_some() && passive_beats.is_empty() {
        return Err(invalid("passive.beats", "at least one beat (leave it out for the trusted beats)".into()));
    }
    check("passive.beats", passive_beats)?;
    let noise = crate::import::recording_noise(&imported, &import.traces).map(|n| n.0);
    let job = SubjectJob {
        noise,
        weights: f.weights,
        import,
        imported,
        model,
        sized_scale,
        passive,
        beats: f.beats,
        parameters: f.parameters,
        heldout: f.heldout,
        diagnose: f.diagnose,
        optimiser: f.optimiser,
    };
    let stage = |prefix: &str, calibration: CalibrateJob| {
        crate::calibrate::job::validate(&calibration)
            .map_err(|(field, reason)| invalid(&format!("{prefix}{field}"), reason))
    };
    stage("passive.", job.passive_job())?;
    // The beats' names and bounds (their cycles come from the passive fit's offset, at run
    // time).
    let mut beat = job.beat_job(&job.model, 0.0);
    beat.family.clear();
    if let CalibrationModel::Ventricle(m) = &mut beat.model {
        m.cycle = job.model.cycle.clone();
    }
    stage("", beat)?;
    if let Some(d) = &job.diagnose {
        d.causes(&job.parameters).map_err(|(field, reason)| invalid(&format!("diagnose.{field}"), reason))?;
    }
    Ok(job)
}
