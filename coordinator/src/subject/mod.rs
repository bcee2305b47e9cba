//! Runs a `subject` job ([`job`]): each stage is a job of its own kind run into
//! its own folder — `import/`, `passive/` (the end-diastolic fit), then `beat-<k>/` (the
//! beat's fit), `beats-<k1>-<k2>…/` (several beats fitted at once) or `diagnosis/` (one beat's
//! diagnosis, the baseline fit included) — so each writes the
//! files, plots and evaluation log it writes alone, and `--resume` resumes each. The top
//! `result.json` gathers what the stages found.

use crate::calibrate::found::Calibration;
use crate::diagnose::job::DiagnoseJob;
use crate::diagnose::Diagnosed;
use crate::dispatch::Dispatch;
use crate::outcome::{create, Finding, Outcome};
use job::SubjectJob;
use lvcal_core::calibration::parameter::Param;
use lvcal_core::diagnosis::Heldout;
use lvcal_core::model::cycle::CycleSettings;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

pub mod job;
pub mod plan;

/// Runs the stages in order.
pub fn run(job: &SubjectJob, out_dir: &Path, threads: usize, dispatch: &Dispatch) -> anyhow::Result<Outcome<Subject>> {
    let mut summary = Vec::new();
    stage("import", out_dir, &mut summary, |_| crate::import::run(&job.import))?;
    let passive = stage("passive", out_dir, &mut summary, |dir| {
        crate::calibrate::run(&job.passive_job(), dir, threads, dispatch)
    })?;
    let (model, offset) = job.passive_fit(&passive)?;
    let calibrate = job.beat_job(&model, offset);
    let (folder, stage_result) = match &job.diagnose {
        Some(options) => {
            let heldout = job
                .heldout
                .iter()
                .map(|&k| {
                    let (recording, cycle) = job.beat_data(k, &model, offset);
                    Heldout { label: format!("beat {k}"), recording, cycle }
                })
                .collect();
            // The diagnosis weighs each signal by its noise (DESIGN §9): the recording's own.
            let mut calibrate = calibrate;
            calibrate.data.noise = job.noise;
            let diagnose = DiagnoseJob {
                causes: options.causes(&job.parameters).map_err(|(f, why)| anyhow::anyhow!("diagnose.{f}: {why}"))?,
                calibrate,
                heldout,
                significance: options.significance,
                fit_best: options.fit_best,
            };
            let run = |dir: &Path| crate::diagnose::run(&diagnose, dir, threads, dispatch);
            ("diagnosis".to_string(), Last::Diagnosis(Box::new(stage("diagnosis", out_dir, &mut summary, run)?)))
        }
        None => {
            let folder = job.beats_folder();
            let run = |dir: &Path| crate::calibrate::run(&calibrate, dir, threads, dispatch);
            let result = Last::Beats(Box::new(stage(&folder, out_dir, &mut summary, run)?));
            (folder, result)
        }
    };
    let result = Subject {
        kind: "subject",
        beats: job.beats.clone(),
        heldout: job.heldout.clone(),
        shift_s: job.imported.shift_s,
        wall_volume_mm3: crate::import::wall_volume(&job.import.traces),
        sized_reference_scale: job.sized_scale,
        model_wall_volume_mm3: model.ventricle.reference().wall_volume(),
        passive_beats: job.passive_beats(),
        passive: passive.parameters.iter().map(|e| Fitted { name: e.name, value: e.value }).collect(),
        pressure_offset_kpa: offset,
        cycle: job.beat_data(job.beats[0], &model, offset).1,
        stages: ["import".into(), "passive".into(), folder.clone()],
        last: [(folder, stage_result)].into(),
    };
    Ok(Outcome { result, summary, files: Vec::new() })
}

/// Runs one stage into `out_dir/name`, writes its files, and gives its typed result; its
/// summary lines join `summary` under its name.
fn stage<R: Finding>(
    name: &str,
    out_dir: &Path,
    summary: &mut Vec<String>,
    run: impl FnOnce(&Path) -> anyhow::Result<Outcome<R>>,
) -> anyhow::Result<R> {
    crate::progress::stage(&format!("subject: {name}"));
    let dir = out_dir.join(name);
    create(&dir)?;
    let outcome = run(&dir)?;
    outcome.write(&dir)?;
    summary.extend(outcome.summary.iter().map(|l| format!("[{name}] {l}")));
    Ok(outcome.result)
}

/// What a subject's stages found: the sizing, the passive fit, the beats' cycle and the last
/// stage's result under its folder's name (volumes mm³, pressures kPa, times s).
#[derive(Debug, Serialize)]
pub struct Subject {
    /// `"subject"`.
    pub kind: &'static str,
    pub beats: Vec<usize>,
    pub heldout: Vec<usize>,
    pub shift_s: f64,
    pub wall_volume_mm3: Option<f64>,
    pub sized_reference_scale: Option<f64>,
    pub model_wall_volume_mm3: f64,
    pub passive_beats: Vec<usize>,
    /// The passive stage's fitted values.
    pub passive: Vec<Fitted>,
    pub pressure_offset_kpa: f64,
    /// The (first) fitted beat's cycle settings, as the beats' stage used them.
    pub cycle: CycleSettings,
    pub stages: [String; 3],
    /// The last stage's result, keyed by its folder.
    #[serde(flatten)]
    pub last: BTreeMap<String, Last>,
}

/// The last stage's result: the beats' fit, or the diagnosis.
#[derive(Debug, Serialize)]
#[serde(untagged)]
pub enum Last {
    Beats(Box<Calibration>),
    Diagnosis(Box<Diagnosed>),
}

/// A fitted parameter's value (its unit).
#[derive(Debug, Serialize)]
pub struct Fitted {
    pub name: Param,
    pub value: f64,
}

impl Finding for Subject {}
