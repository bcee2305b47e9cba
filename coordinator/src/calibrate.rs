//! Runs a calibration job: the projected LM optimiser of `lvcal_core::calibration::optim` driving the
//! job's objective — in-process (`--local 0`) or on gRPC workers ([`crate::remote`]) — with
//! every evaluation logged ([`crate::checkpoint`]), then the fitted parameters with their
//! uncertainty.

use crate::cantilever::{beam, parallelism};
use crate::checkpoint::Logged;
use crate::job::{CalibrateJob, CalibrationModel};
use crate::{Dispatch, Outcome};
use lvcal_core::calibration::beat::Comparison;
use lvcal_core::calibration::objective::Objective;
use lvcal_core::calibration::optim::{minimise, Evaluator, Problem, Report, Termination};
use serde_json::{json, Value};
use std::path::Path;

/// A number for JSON: non-finite values (an undetermined standard error) become null.
fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// The `parameters`, `cost`, `stop_reason`, ... part of `result.json`, shared by calibrations.
pub fn report_json(problem: &Problem, report: &Report) -> Value {
    let unc = report.uncertainty.as_ref();
    let parameters: Vec<Value> = (0..report.theta.len())
        .map(|i| {
            json!({
                "name": problem.names[i],
                "value": report.theta[i],
                "std_error": unc.map_or(Value::Null, |u| num(u.std_errors[i])),
                "ci95": unc.map_or(Value::Null, |u| json!([num(u.ci95[i].0), num(u.ci95[i].1)])),
                "lower": problem.lower[i],
                "upper": problem.upper[i],
                "at_bound": report.active_bounds.iter().any(|(k, _)| *k == i),
            })
        })
        .collect();
    json!({
        "parameters": parameters,
        "cost": report.cost,
        "initial_cost": report.initial_cost,
        "stop_reason": report.termination.brief(),
        "converged": report.termination.is_converged(),
        "iterations": report.iterations,
        "evaluations": report.evaluations,
        "failed_evaluations": report.failed_evaluations,
        "correlation": unc.map(|u| u.correlation.iter().map(|r| r.iter().map(|v| num(*v)).collect::<Vec<_>>()).collect::<Vec<_>>()),
        "unidentifiable": unc.map(|u| &u.unidentifiable),
        "poorly_determined": unc.map(|u| &u.poorly_determined),
        "history": report.history.iter().map(|h| json!({
            "iteration": h.k, "theta": h.theta, "cost": h.cost, "mu": h.mu, "step": h.step, "evaluations": h.evaluations,
        })).collect::<Vec<_>>(),
    })
}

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
pub fn objective(job: &CalibrateJob, names: &[String]) -> (Objective, Vec<f64>, Vec<f64>, Option<f64>) {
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
            return crate::recorded::family_objective(lv, names, rec, &job.family, &job.data);
        }
        CalibrationModel::Ventricle(lv) if job.recording.is_some() => {
            let rec = job.recording.as_ref().expect("checked by the guard");
            let compare = job.data.compare.unwrap_or(Comparison::Series);
            return crate::recorded::objective(lv, names, rec, compare, &job.data);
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
pub fn run(job: &CalibrateJob, out_dir: &Path, threads: usize, dispatch: &Dispatch) -> anyhow::Result<Outcome> {
    let names: Vec<String> = job.parameters.iter().map(|p| p.name.clone()).collect();
    let start: Vec<f64> = job.parameters.iter().map(|p| p.start).collect();
    let (objective, data, weights, effective_size) = objective(job, &names);
    let problem = Problem {
        names: names.clone(),
        lower: job.parameters.iter().map(|p| p.lower).collect(),
        upper: job.parameters.iter().map(|p| p.upper).collect(),
        weights,
        data,
        effective_size,
    };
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
    let mut result = report_json(&problem, &report);
    result["kind"] = json!("calibrate");
    if let Termination::DidNotRun { .. } | Termination::EvaluationFailed { .. } = report.termination {
        result["failed"] = json!(format!("the calibration {}", report.termination.brief()));
    }
    result["evaluations_from_log"] = json!(reused);
    if let Some(rec) = &job.recording {
        let compare = job.data.compare.unwrap_or(Comparison::Series);
        let (fit, mut files) = if job.family.is_empty() {
            crate::recorded::fit_files(rec, compare, fitted.as_deref())?
        } else {
            family_fit_files(rec, &job.family, fitted.as_deref())?
        };
        result["model"] = json!(if job.family.is_empty() { "beat" } else { "beats" });
        result["fit"] = fit;
        files.push(("history.svg".into(), history_svg(&problem, &report)?));
        return Ok(Outcome { result, summary: summary_lines(&problem, &report), files });
    }
    let (inputs, unit, model) = match &objective {
        Objective::TipDeflection { tractions, .. } => {
            (tractions.clone(), ("traction_pa", "data_m", "model_m"), "cantilever")
        }
        Objective::Filling { pressures_kpa, .. } => {
            (pressures_kpa.clone(), ("pressure_kPa", "data_mm3", "model_mm3"), "ventricle")
        }
        Objective::Beat { .. } | Objective::Beats { .. } => unreachable!("a beat calibration has a recording"),
    };
    let fit: Vec<Value> = inputs
        .iter()
        .enumerate()
        .map(|(k, x)| json!({unit.0: x, unit.1: problem.data[k], unit.2: fitted.as_ref().map(|f| f[k])}))
        .collect();
    result["model"] = json!(model);
    result["fit"] = json!(fit);
    let mut csv = format!("{},{},{}\n", unit.0, unit.1, unit.2);
    for f in &fit {
        let cell = |k: &str| f[k].as_f64().map_or(String::new(), |v| v.to_string());
        csv.push_str(&format!("{},{},{}\n", cell(unit.0), cell(unit.1), cell(unit.2)));
    }
    let files = vec![
        ("fit.csv".into(), csv),
        ("fit.svg".into(), fit_svg(&fit, unit)?),
        ("history.svg".into(), history_svg(&problem, &report)?),
    ];
    Ok(Outcome { result, summary: summary_lines(&problem, &report), files })
}

/// Each beat's fit of a family (`fit` a list, one per beat in order; files `beat<i>-fit.csv`,
/// `beat<i>-fit-pv.svg`, … with i from 1).
fn family_fit_files(
    first: &lvcal_core::measured::recording::Recording,
    family: &[(lvcal_core::measured::recording::Recording, lvcal_core::model::cycle::CycleSettings)],
    fitted: Option<&[f64]>,
) -> anyhow::Result<(Value, Vec<(String, String)>)> {
    let (mut fits, mut files, mut offset) = (Vec::new(), Vec::new(), 0);
    for (i, rec) in std::iter::once(first).chain(family.iter().map(|(r, _)| r)).enumerate() {
        let n = rec.series_len();
        let own = fitted.map(|f| &f[offset..offset + n]);
        let (fit, beat_files) = crate::recorded::fit_files(rec, Comparison::Series, own)?;
        fits.push(fit);
        files.extend(beat_files.into_iter().map(|(name, text)| (format!("beat{}-{name}", i + 1), text)));
        offset += n;
    }
    Ok((json!(fits), files))
}

/// Data and fitted model against the fixed inputs.
fn fit_svg(fit: &[Value], unit: (&str, &str, &str)) -> anyhow::Result<String> {
    use crate::plot::{lines, Series};
    let curve = |k: &str| fit.iter().filter_map(|f| Some((f[unit.0].as_f64()?, f[k].as_f64()?))).collect();
    lines(
        "Fit",
        unit.0,
        "prediction",
        &[Series { label: "data", points: curve(unit.1) }, Series { label: "model", points: curve(unit.2) }],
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
