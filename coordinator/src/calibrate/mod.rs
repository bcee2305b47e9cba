//! Runs a calibration job: the projected LM optimiser of `lvcal_core::calibration::optim` driving the
//! job's objective — in-process (`--local 0`) or on gRPC workers ([`crate::remote`]) — with
//! every evaluation logged ([`crate::checkpoint`]), then the fitted parameters with their
//! uncertainty.

use crate::cantilever::{beam, parallelism};
use crate::checkpoint::Logged;
use crate::dispatch::Dispatch;
use crate::outcome::{Files, Outcome};
use job::{CalibrateJob, CalibrationModel};
use lvcal_core::calibration::beat::Comparison;
use lvcal_core::calibration::objective::Objective;
use lvcal_core::calibration::optim::{minimise, Evaluator, Problem, Report, Termination};
use lvcal_core::calibration::parameter::{Param, Parameter};
use std::path::Path;

pub mod found;
pub mod job;
pub mod recorded;

use found::{BeatFit, Calibration, Curve, Fit};

/// Human summary lines of a calibration.
pub fn summary_lines(problem: &Problem, report: &Report) -> Vec<String> {
    let mut out = vec![format!(
        "calibration: {} after {} iterations, {} evaluations ({} failed); cost {:.4e} (start {:.4e})",
        report.termination.brief(),
        report.iterations,
        report.evaluations,
        report.failed_evaluations,
        report.cost,
        report.initial_cost
    )];
    for (i, name) in problem.names.iter().enumerate() {
        let se = report.uncertainty.as_ref().map_or(f64::NAN, |u| u.std_errors[i]);
        let bound = if report.active_bounds.iter().any(|(k, _)| *k == i) { "  (at bound)" } else { "" };
        out.push(format!("  {name:<20} = {:.6e} ± {se:.2e}{bound}", report.theta[i]));
    }
    let largest = report.step_left_se.iter().flatten().zip(&problem.names).filter(|(v, _)| v.is_finite());
    if let Some((v, name)) = largest.max_by(|a, b| a.0.abs().total_cmp(&b.0.abs())) {
        out.push(format!("  Gauss–Newton step left: {:.2} standard errors at most ({name})", v.abs()));
    }
    if let Some(u) = &report.uncertainty {
        for c in &u.unidentifiable {
            let terms: Vec<String> = c.terms.iter().map(|(n, v)| format!("{v:+.2}·{n}")).collect();
            out.push(format!("  not identifiable from these data: {}", terms.join(" ")));
        }
        for c in &u.poorly_determined {
            let terms: Vec<String> = c.terms.iter().map(|(n, v)| format!("{v:+.2}·{n}")).collect();
            out.push(format!(
                "  poorly determined (±{:.0} % relative): {}",
                100.0 * c.relative_eigenvalue,
                terms.join(" ")
            ));
        }
    }
    out
}

/// The job's objective, data and weights.
pub fn objective(job: &CalibrateJob, names: &[Param]) -> (Objective, Vec<f64>, Vec<f64>, Option<f64>) {
    let (objective, data) = match &job.model {
        CalibrationModel::Beam(spec) => (
            Objective::TipDeflection {
                beam: beam(spec, spec.discretisation.particles),
                names: names.to_vec(),
                tractions: spec.tractions_pa.clone(),
            },
            job.data.tip_deflection_m.clone().unwrap_or_default(),
        ),
        CalibrationModel::Ventricle(lv) if job.recording.is_some() && !job.family.is_empty() => {
            let rec = job.recording.as_ref().expect("checked by the guard");
            return recorded::family_objective(lv, names, rec, &job.family, &job.data);
        }
        CalibrationModel::Ventricle(lv) if job.recording.is_some() => {
            let rec = job.recording.as_ref().expect("checked by the guard");
            let compare = job.data.compare.unwrap_or(Comparison::Series);
            return recorded::objective(lv, names, rec, compare, &job.data);
        }
        CalibrationModel::Ventricle(lv) => {
            let curve = job.data.filling.clone().unwrap_or_default();
            (
                Objective::Filling {
                    ventricle: lv.clone(),
                    names: names.to_vec(),
                    pressures_kpa: curve.iter().map(|p| p.pressure_kpa).collect(),
                },
                curve.iter().map(|p| p.volume_mm3).collect(),
            )
        }
    };
    let weights = Problem::relative_weights(&data);
    (objective, data, weights, None)
}

/// Runs the calibration, logging into `out_dir`, and builds `result.json` and the summary.
pub fn run(
    job: &CalibrateJob,
    out_dir: &Path,
    threads: usize,
    dispatch: &Dispatch,
) -> anyhow::Result<Outcome<Calibration>> {
    let start = Parameter::starts(&job.parameters);
    let (objective, data, weights, effective_size) = objective(job, &Parameter::ids(&job.parameters));
    let problem = Problem { effective_size, ..Parameter::problem(&job.parameters, data, weights) };
    let (mut in_process, mut pool, mut local) = (None, None, None);
    if dispatch.in_process() {
        in_process = Some(objective.evaluator(parallelism(threads)).map_err(anyhow::Error::msg)?);
    } else {
        let (p, workers) = dispatch.pool(&objective, threads)?;
        (pool, local) = (Some(p), workers);
    }
    let progress = crate::progress::Progress::new(job.optimiser.max_iterations);
    if let Some(p) = pool.as_mut() {
        p.progress = Some(progress.clone());
    }
    let inner: &mut dyn Evaluator = match (in_process.as_mut(), pool.as_mut()) {
        (Some(e), _) => e.as_mut(),
        (None, Some(p)) => p,
        (None, None) => unreachable!("one evaluator is built"),
    };
    let mut logged = Logged::new(inner, out_dir, &objective, dispatch.resume)?;
    logged.progress = Some(progress.clone());
    let report = minimise(&problem, &start, &job.optimiser, &mut logged);
    let fitted = logged.evaluate(std::slice::from_ref(&report.theta)).pop().and_then(Result::ok);
    let reused = logged.reused();
    drop(logged);
    progress.finish();
    if let Some(why) = pool.as_ref().and_then(|p| p.fatal.clone()) {
        anyhow::bail!("the calibration stopped: {why}; `--resume` continues from the evaluation log");
    }
    if let Termination::Unavailable { reason } = &report.termination {
        anyhow::bail!("the calibration stopped: {reason}; `--resume` continues from the evaluation log");
    }
    drop(local);
    let ids = Parameter::ids(&job.parameters);
    let summary = summary_lines(&problem, &report);
    let (model, fit, mut files) = match (&job.recording, &objective) {
        (Some(rec), _) if job.family.is_empty() => {
            let compare = job.data.compare.unwrap_or(Comparison::Series);
            let (fit, files) = recorded::fit_files(rec, compare, fitted.as_deref())?;
            ("beat", Fit::Beat(fit), files)
        }
        (Some(rec), _) => {
            let (fits, files) = family_fit_files(rec, &job.family, fitted.as_deref())?;
            ("beats", Fit::Beats(fits), files)
        }
        (None, Objective::TipDeflection { tractions, .. }) => curve_files(
            tractions,
            ["traction_pa", "data_m", "model_m"],
            &problem.data,
            fitted.as_deref(),
            "cantilever",
        )?,
        (None, Objective::Filling { pressures_kpa, .. }) => curve_files(
            pressures_kpa,
            ["pressure_kPa", "data_mm3", "model_mm3"],
            &problem.data,
            fitted.as_deref(),
            "ventricle",
        )?,
        (None, Objective::Beat { .. } | Objective::Beats { .. }) => unreachable!("a beat calibration has a recording"),
    };
    files.push(("history.svg".into(), history_svg(&problem, &report)?));
    let mut result = Calibration::new(&ids, &problem, &report, model, fit);
    if let Termination::DidNotRun { .. } | Termination::EvaluationFailed { .. } = report.termination {
        result.failed = Some(format!("the calibration {}", report.termination.brief()));
    }
    result.evaluations_from_log = reused;
    Ok(Outcome { result, summary, files })
}

/// A curve's fit (`fit.csv`, `fit.svg`): the data and the model against the fixed inputs.
fn curve_files(
    inputs: &[f64],
    columns: [&'static str; 3],
    data: &[f64],
    fitted: Option<&[f64]>,
    model: &'static str,
) -> anyhow::Result<(&'static str, Fit, Files)> {
    let rows = inputs.iter().enumerate().map(|(k, x)| (*x, data[k], fitted.map(|f| f[k]))).collect();
    let curve = Curve { columns, rows };
    let files = vec![("fit.csv".into(), curve.csv()), ("fit.svg".into(), fit_svg(&curve)?)];
    Ok((model, Fit::Curve(curve), files))
}

/// Each beat's fit of a family (`fit` a list, one per beat in order; files `beat<i>-fit.csv`,
/// `beat<i>-fit-pv.svg`, … with i from 1).
fn family_fit_files(
    first: &lvcal_core::measured::recording::Recording,
    family: &[(lvcal_core::measured::recording::Recording, lvcal_core::model::cycle::CycleSettings)],
    fitted: Option<&[f64]>,
) -> anyhow::Result<(Vec<BeatFit>, Files)> {
    let (mut fits, mut files, mut offset) = (Vec::new(), Vec::new(), 0);
    for (i, rec) in std::iter::once(first).chain(family.iter().map(|(r, _)| r)).enumerate() {
        let n = rec.series_len();
        let own = fitted.map(|f| &f[offset..offset + n]);
        let (fit, beat_files) = recorded::fit_files(rec, Comparison::Series, own)?;
        fits.push(fit);
        files.extend(beat_files.into_iter().map(|(name, text)| (format!("beat{}-{name}", i + 1), text)));
        offset += n;
    }
    Ok((fits, files))
}

/// Data and fitted model against the fixed inputs.
fn fit_svg(curve: &Curve) -> anyhow::Result<String> {
    use crate::plot::{lines, Series};
    let data = curve.rows.iter().map(|r| (r.0, r.1)).filter(|p| p.1.is_finite()).collect();
    let model = curve.rows.iter().filter_map(|r| Some((r.0, r.2?))).filter(|p| p.1.is_finite()).collect();
    lines(
        "Fit",
        curve.columns[0],
        "prediction",
        &[Series { label: "data", points: data }, Series { label: "model", points: model }],
    )
}

/// Cost (log10 of J/J₀) and each parameter divided by its value after the first iteration,
/// over the iterations: one dimensionless axis for parameters of every scale.
fn history_svg(problem: &Problem, report: &Report) -> anyhow::Result<String> {
    use crate::plot::{lines, Series};
    let mut series = vec![Series {
        label: "log10 cost / initial",
        points: report.history.iter().map(|h| (h.k as f64, (h.cost / report.initial_cost).log10())).collect(),
    }];
    let start = |i: usize| report.history.first().map_or(1.0, |h| h.theta[i]);
    for (i, name) in problem.names.iter().enumerate() {
        series.push(Series {
            label: name,
            points: report.history.iter().map(|h| (h.k as f64, h.theta[i] / start(i))).collect(),
        });
    }
    lines(
        "Iterations",
        "iteration",
        "log10(cost / initial cost); parameter / its first-iteration value (both dimensionless)",
        &series,
    )
}
