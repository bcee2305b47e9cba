//! Runs a `diagnose` job ([`lvcal_core::diagnosis`]): every simulation on the job's evaluators
//! — in-process, local workers spawned once for the whole diagnosis, or any workers the
//! dispatch names — then `diagnosis.json`, `report.md`, the plots and `result.json`.
//! Progress goes to stderr as plain lines, so a log file under Slurm shows each step. Every
//! simulation is logged per objective (`evaluations/`), so `--resume` redoes none.

use crate::calibrate::job::CalibrationModel;
use crate::cantilever::parallelism;
use crate::checkpoint::{Log, Shape};
use crate::dispatch::Dispatch;
use crate::outcome::{Finding, Outcome};
use job::DiagnoseJob;
use lvcal_core::calibration::objective::Objective;
use lvcal_core::calibration::optim::{EvalFailure, Evaluator};
use lvcal_core::diagnosis::report::{Diagnosis, Rms, Verdict};
use lvcal_core::diagnosis::{diagnose, DiagnosisError, Evaluators, Setup};
use serde::Serialize;
use std::collections::HashSet;
use std::path::{Path, PathBuf};

pub mod job;
pub mod report;

/// Evaluators for every objective of a diagnosis, each logging to
/// `evaluations/<objective hash>.jsonl` under the output directory: the diagnosis is
/// deterministic, so `--resume` runs it again answering every simulation already done from
/// the logs, and a stopped diagnosis loses nothing.
struct Dispatched {
    dispatch: Dispatch,
    threads: usize,
    logs: PathBuf,
    /// Objectives whose log this run has opened (a later evaluator of the same objective
    /// appends to it).
    opened: HashSet<String>,
}

impl Evaluators for Dispatched {
    fn evaluator(&mut self, objective: &Objective) -> Result<Box<dyn Evaluator + '_>, DiagnosisError> {
        let hash = objective.hash();
        let path = self.logs.join(format!("{hash}.jsonl"));
        let resume = (self.dispatch.resume && path.exists()) || self.opened.contains(&hash);
        let log = Log::open(&path, &hash, Shape::of(objective), resume)
            .map_err(|e| DiagnosisError::NoEvaluator(e.to_string()))?;
        self.opened.insert(hash);
        let inner: Box<dyn Evaluator> = if self.dispatch.in_process() {
            objective.evaluator(parallelism(self.threads))?
        } else {
            let pool = self.dispatch.pool(objective, self.threads);
            Box::new(pool.map_err(|e| DiagnosisError::NoEvaluator(e.to_string()))?.0)
        };
        Ok(Box::new(Recorded { inner, log }))
    }
}

/// An evaluator answering from, and writing to, its objective's log.
struct Recorded<'a> {
    inner: Box<dyn Evaluator + 'a>,
    log: Log,
}

impl Evaluator for Recorded<'_> {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        self.log.evaluate(self.inner.as_mut(), points)
    }

    fn iteration_done(&mut self, it: &lvcal_core::calibration::optim::Iteration) {
        self.inner.iteration_done(it);
    }
}

/// The diagnosis in brief (the whole of it is `diagnosis.json`): the verdict and its cause,
/// the simulations it took, its time (s) and the baseline's RMS misfit.
#[derive(Debug, Serialize)]
pub struct Diagnosed {
    /// `"diagnose"`.
    pub kind: &'static str,
    pub verdict: Verdict,
    pub cause: Option<String>,
    pub alternatives: Vec<String>,
    pub closest: Option<String>,
    pub simulations: usize,
    pub elapsed_s: f64,
    pub baseline_rms: Rms,
}

/// Runs the diagnosis.
pub fn run(
    job: &DiagnoseJob,
    out_dir: &Path,
    threads: usize,
    dispatch: &Dispatch,
) -> anyhow::Result<Outcome<Diagnosed>> {
    let c = &job.calibrate;
    let CalibrationModel::Ventricle(model) = &c.model else { anyhow::bail!("a diagnosis needs a ventricle") };
    let recording = c.recording.clone().expect("validated with the job");
    let setup = Setup {
        model: (**model).clone(),
        parameters: c.parameters.clone(),
        recording,
        noise: c.data.noise,
        measurement: c.data.measurement.unwrap_or_default(),
        optimiser: c.optimiser.clone(),
        causes: job.causes.clone(),
        heldout: job.heldout.clone(),
        significance: job.significance,
        fit_best: job.fit_best,
    };
    // Local workers are spawned once and every objective's pool connects to them.
    let mut dispatch = dispatch.clone();
    let local = if dispatch.local > 0 {
        let w = dispatch.local_workers(threads)?;
        dispatch.sources.addresses.extend(w.addresses.iter().cloned());
        dispatch.local = 0;
        Some(w)
    } else {
        None
    };
    let start = std::time::Instant::now();
    let mut evaluators = Dispatched { dispatch, threads, logs: out_dir.join("evaluations"), opened: HashSet::new() };
    let d = diagnose(&setup, &mut evaluators, &mut |step| {
        crate::progress::stage(&format!("diagnose [{:>6.1} s] {step}", start.elapsed().as_secs_f64()));
    })
    .map_err(anyhow::Error::msg)?;
    drop(local);
    let result = Diagnosed {
        kind: "diagnose",
        verdict: d.verdict,
        cause: d.cause.clone(),
        alternatives: d.alternatives.clone(),
        closest: d.closest.clone(),
        simulations: d.simulations,
        elapsed_s: start.elapsed().as_secs_f64(),
        baseline_rms: d.baseline.rms,
    };
    let mut files = vec![
        ("diagnosis.json".to_string(), serde_json::to_string_pretty(&d)? + "\n"),
        ("report.md".to_string(), report::markdown(&d, &setup.heldout)),
    ];
    files.extend(report::plots(&d, &setup.recording)?);
    Ok(Outcome { result, summary: summary(&d), files })
}

/// The terminal summary.
fn summary(d: &Diagnosis) -> Vec<String> {
    let mut out = vec![match d.verdict {
        Verdict::Explained => format!(
            "diagnosis: explained by `{}`{}",
            d.cause.as_deref().unwrap_or("?"),
            if d.alternatives.is_empty() {
                String::new()
            } else {
                format!(" (equally well: {})", d.alternatives.join(", "))
            }
        ),
        Verdict::NoMisfit => "diagnosis: no misfit — the baseline fits at the noise".into(),
        Verdict::Unexplained => format!(
            "diagnosis: unexplained misfit{}",
            d.closest.as_ref().map_or(String::new(), |c| format!("; closest: `{c}`"))
        ),
    }];
    out.push(format!(
        "  baseline lack of fit {:.2} (p = {:.2e}); noise {:.3} kPa, {:.0} mm³; {} simulations",
        d.baseline.lack_of_fit.statistic,
        d.baseline.lack_of_fit.p_value,
        d.noise.pressure_kpa,
        d.noise.volume_mm3,
        d.simulations
    ));
    for m in &d.baseline.misfits {
        out.push(format!("  {m}"));
    }
    for c in d.candidates.iter().take(3) {
        let params: Vec<String> = c
            .parameters
            .iter()
            .map(|p| match p.std_error {
                Some(se) => format!("{} = {:.4e} ± {:.1e}", p.name, p.value, se),
                None => format!("{} = {:.4e}", p.name, p.value),
            })
            .collect();
        out.push(format!(
            "  {:<24} score p {:.1e}{}  {}",
            c.cause,
            c.score.p_value,
            c.delta_bic.map_or(String::new(), |b| format!(", ΔBIC {b:.1}")),
            params.join(", ")
        ));
    }
    out
}

impl Finding for Diagnosed {}
