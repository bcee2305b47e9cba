//! Runs a `subject` job ([`crate::job::subject`]): each stage is a job of its own kind run into
//! its own folder — `import/`, `passive/` (the end-diastolic fit), then `beat-<k>/` (the
//! beat's fit), `beats-<k1>-<k2>…/` (several beats fitted at once) or `diagnosis/` (one beat's
//! diagnosis, the baseline fit included) — so each writes the
//! files, plots and evaluation log it writes alone, and `--resume` resumes each. The top
//! `result.json` gathers what the stages found.

use crate::job::subject::SubjectJob;
use crate::job::{diagnose::DiagnoseJob, Job};
use crate::{Dispatch, Outcome};
use lvcal_core::calibration::filling::FILLING_OFFSET;
use lvcal_core::diagnosis::Heldout;
use serde_json::{json, Value};
use std::path::Path;

/// Runs the stages in order.
pub fn run(job: &SubjectJob, out_dir: &Path, threads: usize, dispatch: &Dispatch) -> anyhow::Result<Outcome> {
    let mut summary = Vec::new();
    let mut stage = |name: &str, stage_job: Job| -> anyhow::Result<Value> {
        eprintln!("lvcal: subject: {name}");
        let outcome = crate::run(&stage_job, &out_dir.join(name), threads, dispatch)?;
        summary.extend(outcome.summary.iter().map(|l| format!("[{name}] {l}")));
        Ok(outcome.result)
    };
    stage("import", Job::Import(job.import.clone()))?;
    let passive = stage("passive", Job::Calibrate(job.passive_job()))?;
    let fitted: Vec<(String, f64)> = passive["parameters"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| Some((p["name"].as_str()?.to_string(), p["value"].as_f64()?)))
        .collect();
    let offset = fitted.iter().find(|(n, _)| n == FILLING_OFFSET).map_or(0.0, |(_, v)| *v);
    let (names, values): (Vec<String>, Vec<f64>) = fitted.iter().filter(|(n, _)| n != FILLING_OFFSET).cloned().unzip();
    let model = job.model.with_parameters(&names, &values)?;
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
    let mut result = json!({
        "kind": "subject",
        "beats": job.beats,
        "heldout": job.heldout,
        "shift_s": job.imported.shift_s,
        "wall_volume_mm3": crate::import::wall_volume(&job.import.traces),
        "sized_reference_scale": job.sized_scale,
        "model_wall_volume_mm3": model.ventricle.reference().wall_volume(),
        "passive_beats": job.passive_beats(),
        "passive": fitted.iter().map(|(n, v)| json!({"name": n, "value": v})).collect::<Vec<_>>(),
        "pressure_offset_kpa": offset,
        "cycle": model_cycle(job, &model, offset),
        "stages": ["import", "passive", folder.as_str()],
    });
    result[folder.as_str()] = stage_result;
    Ok(Outcome { result, summary, files: Vec::new() })
}

/// The (first) fitted beat's cycle settings, as the beats' stage used them.
fn model_cycle(job: &SubjectJob, model: &lvcal_core::model::heart::HeartModel, offset: f64) -> Value {
    serde_json::to_value(job.beat_data(job.beats[0], model, offset).1).unwrap_or(Value::Null)
}
