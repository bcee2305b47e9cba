//! Runs a `subject` job ([`crate::job::subject`]): each stage is a job of its own kind run into
//! its own folder — `import/`, `passive/` (the end-diastolic fit), then `beat-<k>/` (the
//! beat's fit), `beats-<k1>-<k2>…/` (several beats fitted at once) or `diagnosis/` (one beat's
//! diagnosis, the baseline fit included) — so each writes the
//! files, plots and evaluation log it writes alone, and `--resume` resumes each. The top
//! `result.json` gathers what the stages found.

use crate::job::subject::SubjectJob;
use crate::job::{diagnose::DiagnoseJob, Job};
use crate::{Dispatch, JobResult, Outcome};
use lvcal_core::calibration::parameter::{Param, PRESSURE_OFFSET};
use lvcal_core::diagnosis::Heldout;
use lvcal_core::model::cycle::CycleSettings;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Runs the stages in order.
pub fn run(job: &SubjectJob, out_dir: &Path, threads: usize, dispatch: &Dispatch) -> anyhow::Result<Outcome> {
    let mut summary = Vec::new();
    let mut stage = |name: &str, stage_job: Job| -> anyhow::Result<JobResult> {
        eprintln!("lvcal: subject: {name}");
        let outcome = crate::run(&stage_job, &out_dir.join(name), threads, dispatch)?;
        summary.extend(outcome.summary.iter().map(|l| format!("[{name}] {l}")));
        Ok(outcome.result)
    };
    stage("import", Job::Import(job.import.clone()))?;
    let JobResult::Calibrate(passive) = stage("passive", Job::Calibrate(job.passive_job()))? else {
        unreachable!("a calibration's result")
    };
    let fitted: Vec<(Param, f64)> = passive.parameters.iter().map(|e| (e.name, e.value)).collect();
    let offset = fitted.iter().find(|(p, _)| *p == PRESSURE_OFFSET).map_or(0.0, |(_, v)| *v);
    let (ids, values): (Vec<_>, Vec<f64>) = fitted.iter().filter_map(|(p, v)| Some((p.heart()?, *v))).unzip();
    let model = job.model.with_parameters(&ids, &values)?;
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
            ("diagnosis".to_string(), stage("diagnosis", Job::Diagnose(diagnose))?)
        }
        None => {
            let folder = job.beats_folder();
            let result = stage(&folder, Job::Calibrate(calibrate))?;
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
        passive: fitted.iter().map(|&(name, value)| Fitted { name, value }).collect(),
        pressure_offset_kpa: offset,
        cycle: job.beat_data(job.beats[0], &model, offset).1,
        stages: ["import".into(), "passive".into(), folder.clone()],
        last: [(folder, stage_result)].into(),
    };
    Ok(Outcome { result: JobResult::Subject(Box::new(result)), summary, files: Vec::new() })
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
    pub last: BTreeMap<String, JobResult>,
}

/// A fitted parameter's value (its unit).
#[derive(Debug, Serialize)]
pub struct Fitted {
    pub name: Param,
    pub value: f64,
}
