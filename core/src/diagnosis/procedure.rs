//! The diagnosis, step by step (module docs of [`super`]).

use super::catalogue::Cause;
use super::confounding::{confounded, Projected};
use super::lack_of_fit::lack_of_fit;
use super::report::{
    in_words, structure, Baseline, Bound, Candidate, Diagnosis, Estimate, NoiseLevels, Prediction, Refit, ScoreReport,
    Test, Verdict,
};
use super::score::{score, Score, Side};
use super::sensitivity::columns;
use super::signals::Signals;
use super::start::one_step_points;
use super::statistics::{f_sf, holm};
use super::verdict::{decide, Decided, Grounds};
use crate::calibration::beat::{BeatOutputs, Comparison, RecordingNoise};
use crate::calibration::measurement::Measurement;
use crate::calibration::objective::{Objective, ObjectiveError};
use crate::calibration::optim::{minimise, EvalFailure, Evaluator, Options, Problem, Report};
use crate::calibration::parameter::{Param, Parameter};
use crate::error::Invalid;
use crate::measured::recording::Recording;
use crate::model::cycle::{CycleSettings, Phase};
use crate::model::heart::HeartModel;
use crate::model::parameters::Named;
use nalgebra::{DMatrix, DVector};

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

/// A fit's report and its outputs at the fitted θ (`report.theta`).
struct Fitted {
    report: Report,
    model: Vec<f64>,
}

/// The most times the baseline is refitted from an extended fit's θ̂.
const MAX_REFITS: usize = 2;

/// Runs the diagnosis; `progress` hears each step. The baseline must be as good as it can be
/// before anything is blamed on the model: when an extended fit's θ̂, with ψ at its neutral
/// value, fits better than the baseline did (by more than a tenth of the baseline's residual
/// variance s², which would move an F statistic by less than 0.1), the baseline was not at
/// its optimum; it is refitted from that θ̂ and the diagnosis made again, up to
/// [`MAX_REFITS`] times, each refit recorded. A baseline still beaten after those is
/// reported unsettled, and its verdict names no cause.
pub fn diagnose(
    setup: &Setup,
    ev: &mut dyn Evaluators,
    progress: &mut dyn FnMut(&str),
) -> Result<Diagnosis, DiagnosisError> {
    let mut setup = setup.clone();
    let (mut refits, mut simulations) = (Vec::new(), 0);
    loop {
        let (mut d, better) = attempt(&setup, ev, progress)?;
        simulations += d.simulations;
        match better {
            Some(Better { mut refit, theta }) if refits.len() < MAX_REFITS => {
                (refit.verdict_before, refit.cause_before) = (d.verdict, d.cause.clone());
                progress(&format!(
                    "baseline refit: `{}`'s θ̂ at ψ₀ gives RSS {:.6e} against the baseline's {:.6e}",
                    refit.from, refit.rss_at_neutral, refit.rss_baseline
                ));
                for (p, t) in setup.parameters.iter_mut().zip(theta) {
                    p.start = t.clamp(p.lower, p.upper);
                }
                refits.push(refit);
            }
            unsettled => {
                // Refits used up with the baseline still beaten: no cause is named for what
                // θ alone would give.
                if unsettled.is_some() {
                    d.baseline_unsettled = true;
                    if d.verdict == Verdict::Explained {
                        d.verdict = Verdict::Unexplained;
                        d.closest = d.cause.take();
                        d.alternatives.clear();
                    }
                }
                d.simulations = simulations;
                d.baseline_refits = refits;
                return Ok(d);
            }
        }
    }
}

/// A refit an attempt calls for: its note, and the θ̂ (of the baseline's parameters) to refit
/// the baseline from.
struct Better {
    refit: Refit,
    theta: Vec<f64>,
}

/// One diagnosis from the setup's start, and the refit it calls for: the candidate whose θ̂
/// at ψ₀ beats the baseline most, with that θ̂.
fn attempt(
    setup: &Setup,
    ev: &mut dyn Evaluators,
    progress: &mut dyn FnMut(&str),
) -> Result<(Diagnosis, Option<Better>), DiagnosisError> {
    let rec = &setup.recording;
    let signals = Signals::of(rec, setup.noise.as_ref())?;
    let data = signals.data();
    let weights = signals.weights();
    let outputs = BeatOutputs::of_recording(rec, Comparison::Series, setup.measurement);
    let mut simulations = 0;

    progress("baseline fit");
    let objective = |ids: &[Param], model: &HeartModel, outputs: &BeatOutputs| Objective::Beat {
        ventricle: Box::new(model.clone()),
        names: ids.to_vec(),
        outputs: outputs.clone(),
    };
    let theta_ids = Parameter::ids(&setup.parameters);
    let problem =
        Problem { effective_size: signals.effective_size(), ..Parameter::problem(&setup.parameters, data, weights) };
    let start = Parameter::starts(&setup.parameters);
    let base = fit(ev, &objective(&theta_ids, &setup.model, &outputs), &problem, &start, &setup.optimiser)?;
    simulations += base.report.evaluations + 1;
    let (n, p) = (problem.data.len(), setup.parameters.len());

    // Every ψ of every candidate, after θ, in one objective: one batch gives all the columns.
    let psi = PsiTable::of(setup)?;
    progress(&format!("score tests: {} sensitivity columns in one batch", p + psi.rows.len()));
    let all_ids: Vec<Param> = theta_ids.iter().copied().chain(psi.rows.iter().map(|x| x.parameter)).collect();
    let centre: Vec<f64> = base.report.theta.iter().copied().chain(psi.rows.iter().map(|x| x.neutral)).collect();
    let upper: Vec<f64> = problem.upper.iter().copied().chain(psi.rows.iter().map(|x| x.bounds.1)).collect();
    let scale: Vec<f64> =
        (0..p).map(|i| base.report.theta[i].abs().max(1e-300)).chain(psi.rows.iter().map(|x| x.scale)).collect();
    let sensitivity = {
        let full = objective(&all_ids, &setup.model, &outputs);
        let mut e = ev.evaluator(&full)?;
        columns(e.as_mut(), &centre, &upper, &scale, setup.optimiser.evaluation_precision)?
    };
    if let Some((id, why)) = all_ids.iter().zip(&sensitivity.failed).take(p).find_map(|(n, f)| Some((n, f.as_ref()?))) {
        return Err(DiagnosisError::Sensitivity { name: id.name().into(), why: why.clone() });
    }
    let (jac, centre_model) = (sensitivity.jac, sensitivity.centre);
    // A candidate whose sensitivity could not be formed is untestable (and not fitted).
    let untestable: Vec<Option<String>> = setup
        .causes
        .iter()
        .map(|c| {
            c.parameters.iter().find_map(|x| {
                let why = sensitivity.failed[p + psi.index(x.parameter)].as_ref()?;
                Some(format!("`{}`'s sensitivity: {why}", x.parameter))
            })
        })
        .collect();
    simulations += all_ids.len() + 1;
    let sw: Vec<f64> = problem.weights.iter().map(|w| w.sqrt()).collect();
    let resid: Vec<f64> = problem.data.iter().zip(&centre_model).map(|(d, m)| d - m).collect();
    let e = DVector::from_iterator(n, resid.iter().zip(&sw).map(|(r, s)| r * s));
    let weighted = |cols: &[usize]| DMatrix::from_fn(n, cols.len(), |i, j| sw[i] * jac[(i, cols[j])]);
    // θ on a bound is held there by the constraint, not by the data: its column is no direction
    // refitting θ could take, so neither the score test nor the lack of fit counts it.
    let free: Vec<usize> = (0..p).filter(|i| !base.report.active_bounds.iter().any(|(k, _)| k == i)).collect();
    let a = weighted(&free);
    let rss0 = e.norm_squared();
    let s0 = rss0 / (n - free.len()).max(1) as f64;

    let rms = |model: &[f64]| signals.rms(model);
    let q = signals.quantities(&centre_model);
    let baseline_lof = lack_of_fit(&signals, &centre_model, &a);
    let mut phases_misfit = Vec::new();
    for (q, s) in q.iter().zip(&signals.signals) {
        phases_misfit.extend(structure(q, &s.signal.time_s, s.signal.phase.as_deref().expect("phases checked")));
    }
    let times = |k: usize| signals.signals[k].signal.time_s.as_slice();
    let words = in_words(&phases_misfit, (&q[0], times(0)), (&q[1], times(1)), 4);

    // Each datum's signal and phase, for what would separate two candidates.
    let labels: Vec<(&str, Phase)> = signals
        .signals
        .iter()
        .flat_map(|s| s.signal.phase.as_deref().expect("phases checked").iter().map(move |ph| (s.name, *ph)))
        .collect();

    // Score tests of every candidate.
    let mut scores = Vec::new();
    let mut projected = Vec::new();
    for (c, untestable) in setup.causes.iter().zip(&untestable) {
        let cols: Vec<usize> = c.parameters.iter().map(|x| p + psi.index(x.parameter)).collect();
        let b = weighted(&cols);
        let side = match c.parameters.as_slice() {
            [x] => {
                let row = &psi.rows[psi.index(x.parameter)];
                Side::of(row.neutral, row.bounds)
            }
            _ => Side::Inside,
        };
        scores.push(match untestable {
            Some(_) => Score { statistic: 0.0, dof: 0, p_value: 1.0 },
            None => score(&a, &b, &e, s0, side),
        });
        projected.push(Projected::of(&a, &b));
    }
    let adjusted = holm(&scores.iter().map(|s| s.p_value).collect::<Vec<_>>());
    let alpha = setup.significance;
    let mut order: Vec<usize> = (0..setup.causes.len()).collect();
    order.sort_by(|&x, &y| scores[x].p_value.total_cmp(&scores[y].p_value));
    let misfit = baseline_lof.p_value <= alpha;
    let any_significant = adjusted.iter().any(|q| *q <= alpha);
    let to_fit: Vec<usize> = if misfit || any_significant {
        order
            .iter()
            .copied()
            .filter(|&k| untestable[k].is_none() && (misfit || adjusted[k] <= alpha))
            .take(setup.fit_best)
            .collect()
    } else {
        Vec::new()
    };

    // Held-out beats at the baseline.
    let heldout_objectives: Vec<(Objective, Recording)> = setup
        .heldout
        .iter()
        .map(|h| {
            let mut m = setup.model.clone();
            m.cycle = h.cycle.clone();
            let out = BeatOutputs::of_recording(&h.recording, Comparison::Series, setup.measurement);
            (objective(&all_ids, &m, &out), h.recording.clone())
        })
        .collect();
    let heldout_rms = |ev: &mut dyn Evaluators, point: &[f64]| -> Result<Vec<Prediction>, DiagnosisError> {
        heldout_objectives
            .iter()
            .map(|(o, rec)| {
                let y = match ev.evaluator(o)?.evaluate(&[point.to_vec()]).pop().expect("one") {
                    Ok(y) => y,
                    Err(f) => return Ok(Prediction::Failed { failed: f.to_string() }),
                };
                Ok(Prediction::Rms(super::signals::recording_rms(rec, &y)))
            })
            .collect()
    };
    let baseline_heldout = heldout_rms(ev, &centre)?;
    simulations += heldout_objectives.len();

    // Extended fits, each from the best of the baseline and its one-step points (one batch).
    let lower: Vec<f64> = problem.lower.iter().copied().chain(psi.rows.iter().map(|x| x.bounds.0)).collect();
    let every = weighted(&(0..all_ids.len()).collect::<Vec<_>>());
    let mut starts = std::collections::BTreeMap::new();
    let mut tries = Vec::new();
    for &k in &to_fit {
        let cols: Vec<usize> =
            (0..p).chain(setup.causes[k].parameters.iter().map(|x| p + psi.index(x.parameter))).collect();
        for point in one_step_points(&every, &cols, &e, &centre, &lower, &upper) {
            tries.push((k, point));
        }
    }
    if !tries.is_empty() {
        progress(&format!("one-step starts: {} points in one batch", tries.len()));
        let full = objective(&all_ids, &setup.model, &outputs);
        let points: Vec<Vec<f64>> = tries.iter().map(|t| t.1.clone()).collect();
        let results = ev.evaluator(&full)?.evaluate(&points);
        simulations += points.len();
        for ((k, point), r) in tries.into_iter().zip(results) {
            let Ok(y) = r else { continue };
            let cost = weighted_rss(&problem, &y);
            let best = starts.get(&k).map_or(rss0, |s: &(f64, Vec<f64>)| s.0);
            if cost < best {
                starts.insert(k, (cost, point));
            }
        }
    }
    let (mut candidates, mut at_neutral) = (Vec::new(), Vec::new());
    for (k, c) in setup.causes.iter().enumerate() {
        let psi_idx: Vec<usize> = c.parameters.iter().map(|x| psi.index(x.parameter)).collect();
        let neutral: Vec<f64> = psi_idx.iter().map(|&j| psi.rows[j].neutral).collect();
        let mut cand = Candidate {
            cause: c.name.to_string(),
            meaning: c.meaning.to_string(),
            parameters: c
                .parameters
                .iter()
                .zip(&neutral)
                .map(|(x, v)| Estimate {
                    name: x.parameter.name().into(),
                    value: *v,
                    std_error: None,
                    ci95: None,
                    neutral: Some(*v),
                    at_bound: None,
                })
                .collect(),
            score: ScoreReport {
                statistic: scores[k].statistic,
                dof: scores[k].dof,
                p_value: scores[k].p_value,
                p_adjusted: adjusted[k],
            },
            fitted: false,
            lr: None,
            delta_aic: None,
            delta_bic: None,
            rms: None,
            lack_of_fit: None,
            heldout_rms: Vec::new(),
            model: None,
            confounded_with: (0..setup.causes.len())
                .filter(|&j| j != k && untestable[j].is_none() && untestable[k].is_none())
                .filter_map(|j| {
                    confounded((&projected[k], &projected[j]), setup.causes[j].name, &e, s0, alpha, &labels)
                })
                .collect(),
            heldout_worse: false,
            untestable: untestable[k].clone(),
            stop_reason: None,
            rss_at_neutral: None,
        };
        if to_fit.contains(&k) {
            progress(&format!(
                "fitting `{}` ({} of {})",
                c.name,
                candidates.iter().filter(|c: &&Candidate| c.fitted).count() + 1,
                to_fit.len()
            ));
            let ids: Vec<Param> = theta_ids.iter().copied().chain(c.parameters.iter().map(|x| x.parameter)).collect();
            let from = starts.get(&k).map_or(&centre, |s| &s.1);
            let start: Vec<f64> = from[..p].iter().chain(psi_idx.iter().map(|&j| &from[p + j])).copied().collect();
            let ext = Problem {
                names: ids.iter().map(|x| x.name().to_string()).collect(),
                lower: problem.lower.iter().copied().chain(psi_idx.iter().map(|&j| psi.rows[j].bounds.0)).collect(),
                upper: problem.upper.iter().copied().chain(psi_idx.iter().map(|&j| psi.rows[j].bounds.1)).collect(),
                ..problem.clone()
            };
            let f = fit(ev, &objective(&ids, &setup.model, &outputs), &ext, &start, &setup.optimiser)?;
            simulations += f.report.evaluations + 1;
            let kk = c.parameters.len();
            let rss1 = weighted_rss(&problem, &f.model);
            let dof1 = (n - p - kk).max(1) as f64;
            let fstat = ((rss0 - rss1) / kk as f64) / (rss1 / dof1);
            // ψ₀ on a bound (an inertance of zero): the null lies on the boundary of the
            // range, and the statistic's law is the mixture ½χ²₀ + ½χ²₁.
            let (lo, hi) = psi.rows[psi_idx[0]].bounds;
            let mut p_lr = f_sf(fstat, kk as f64, dof1);
            if kk == 1 && (neutral[0] == lo || neutral[0] == hi) {
                p_lr *= 0.5;
            }
            let unc = f.report.uncertainty.as_ref();
            for (j, est) in cand.parameters.iter_mut().enumerate() {
                est.value = f.report.theta[p + j];
                est.at_bound = at_bound(&f.report, p + j);
                est.std_error = unc.map(|u| u.std_errors[p + j]).filter(|s| s.is_finite());
                est.ci95 = unc.map(|u| [u.ci95[p + j].0, u.ci95[p + j].1]).filter(|c| c[0].is_finite());
            }
            // A fit no better than the baseline has no gain to test (p = 1, at a bound or not).
            if fstat <= 0.0 {
                p_lr = 1.0;
            }
            let ln = (rss1 / rss0).ln() * n as f64;
            cand.fitted = true;
            cand.stop_reason = Some(f.report.termination.brief());
            cand.lr = Some(Test { statistic: (rss0 - rss1) / (rss1 / dof1), p_value: p_lr });
            cand.delta_aic = Some(ln + 2.0 * kk as f64);
            cand.delta_bic = Some(ln + kk as f64 * (n as f64).ln());
            cand.rms = Some(rms(&f.model));
            let design: Vec<usize> = (0..p)
                .chain(psi_idx.iter().map(|&j| p + j))
                .enumerate()
                .filter(|(i, _)| !f.report.active_bounds.iter().any(|(k, _)| k == i))
                .map(|(_, col)| col)
                .collect();
            cand.lack_of_fit = Some(lack_of_fit(&signals, &f.model, &weighted(&design)));
            let point: Vec<f64> = all_ids
                .iter()
                .enumerate()
                .map(|(i, id)| match ids.iter().position(|x| x == id) {
                    Some(j) => f.report.theta[j],
                    None => centre[i],
                })
                .collect();
            cand.heldout_rms = heldout_rms(ev, &point)?;
            cand.model = Some(f.model);
            simulations += heldout_objectives.len();
            at_neutral.push((candidates.len(), f.report.theta[..p].to_vec()));
        }
        candidates.push(cand);
    }

    // Each extended fit's θ̂ with ψ at ψ₀ (one batch): what its θ alone gives.
    let mut better: Option<Better> = None;
    if !at_neutral.is_empty() {
        progress(&format!("extended fits' θ̂ at ψ₀: {} points in one batch", at_neutral.len()));
        let full = objective(&all_ids, &setup.model, &outputs);
        let points: Vec<Vec<f64>> = at_neutral
            .iter()
            .map(|(_, t)| t.iter().copied().chain(psi.rows.iter().map(|x| x.neutral)).collect())
            .collect();
        let results = ev.evaluator(&full)?.evaluate(&points);
        simulations += points.len();
        for ((k, theta), r) in at_neutral.into_iter().zip(results) {
            let Ok(y) = r else { continue };
            let rss = weighted_rss(&problem, &y);
            candidates[k].rss_at_neutral = Some(rss);
            if rss < rss0 - 0.1 * s0 && better.as_ref().is_none_or(|b| rss < b.refit.rss_at_neutral) {
                let refit = Refit {
                    from: candidates[k].cause.clone(),
                    rss_baseline: rss0,
                    rss_at_neutral: rss,
                    verdict_before: Verdict::Unexplained,
                    cause_before: None,
                };
                better = Some(Better { refit, theta });
            }
        }
    }

    let noise = NoiseLevels {
        pressure_kpa: signals.signals[0].noise.noise.sd,
        volume_mm3: signals.signals[1].noise.noise.sd,
        aortic_kpa: signals.signals.get(2).map(|s| s.noise.noise.sd),
        dof: signals.signals.iter().map(|s| s.noise.noise.dof).collect(),
        phi: signals.effective_size().map(|_| signals.signals.iter().map(|s| s.noise.phi).collect()),
    };
    let grounds = Grounds {
        tried: setup.causes.len(),
        alpha,
        misfit,
        any_significant,
        baseline_heldout: &baseline_heldout,
        noise: &noise,
    };
    let Decided { verdict, cause, alternatives, closest } = decide(&mut candidates, &grounds);
    let diagnosis = Diagnosis {
        verdict,
        cause,
        alternatives,
        closest,
        noise,
        baseline: Baseline {
            parameters: estimates(&theta_ids, &base),
            lack_of_fit: baseline_lof,
            rms: rms(&centre_model),
            structure: phases_misfit,
            misfits: words,
            stop_reason: base.report.termination.brief(),
            rss: rss0,
            heldout_rms: baseline_heldout,
            model: centre_model,
        },
        candidates,
        significance: alpha,
        simulations,
        baseline_refits: Vec::new(),
        baseline_unsettled: false,
    };
    Ok((diagnosis, better))
}

/// One ψ of the candidates, each listed once (two causes may share one): its parameter, its
/// neutral value ψ₀, its bounds and the size that sets its difference step.
struct Psi {
    parameter: Param,
    neutral: f64,
    bounds: (f64, f64),
    scale: f64,
}

/// The ψ of every candidate, in the order they are first named: their columns follow θ's in
/// the sensitivity batch.
struct PsiTable {
    rows: Vec<Psi>,
}

impl PsiTable {
    /// The table of `setup`'s causes; an error names a ψ that is also a baseline parameter.
    fn of(setup: &Setup) -> Result<Self, DiagnosisError> {
        let mut rows: Vec<Psi> = Vec::new();
        for c in &setup.causes {
            for x in &c.parameters {
                if setup.parameters.iter().any(|b| b.name == x.parameter) {
                    let why = format!("`{}` of cause `{}` is a baseline parameter", x.parameter, c.name);
                    return Err(Invalid::new("catalogue", why).into());
                }
                if !rows.iter().any(|r| r.parameter == x.parameter) {
                    let v = x.neutral_value(&setup.model).map_err(|e| Invalid::from(e).within("catalogue"))?;
                    rows.push(Psi { parameter: x.parameter, neutral: v, bounds: x.bounds(v), scale: x.step_scale(v) });
                }
            }
        }
        Ok(Self { rows })
    }

    /// The row of `parameter` (one of the causes').
    fn index(&self, parameter: Param) -> usize {
        self.rows.iter().position(|r| r.parameter == parameter).expect("listed")
    }
}

fn weighted_rss(problem: &Problem, model: &[f64]) -> f64 {
    problem.data.iter().zip(model).zip(&problem.weights).map(|((d, m), w)| w * (d - m).powi(2)).sum()
}

/// Fits `problem` from `start` on an evaluator of `objective`, and evaluates the fit once more
/// for its outputs.
fn fit(
    ev: &mut dyn Evaluators,
    objective: &Objective,
    problem: &Problem,
    start: &[f64],
    opts: &Options,
) -> Result<Fitted, DiagnosisError> {
    let mut e = ev.evaluator(objective)?;
    let report = minimise(problem, start, opts, e.as_mut());
    if !report.cost.is_finite() {
        return Err(DiagnosisError::DidNotRun { names: problem.names.clone(), why: report.termination.brief() });
    }
    let model = e.evaluate(std::slice::from_ref(&report.theta)).pop().expect("one");
    let model = model.map_err(|failure| DiagnosisError::AtFit { names: problem.names.clone(), failure })?;
    Ok(Fitted { report, model })
}

/// The baseline's parameters with their uncertainty.
fn estimates(ids: &[Param], f: &Fitted) -> Vec<Estimate> {
    let unc = f.report.uncertainty.as_ref();
    ids.iter()
        .enumerate()
        .map(|(i, n)| Estimate {
            name: n.name().into(),
            value: f.report.theta[i],
            std_error: unc.map(|u| u.std_errors[i]).filter(|s| s.is_finite()),
            ci95: unc.map(|u| [u.ci95[i].0, u.ci95[i].1]).filter(|c| c[0].is_finite()),
            neutral: None,
            at_bound: at_bound(&f.report, i),
        })
        .collect()
}

/// The bound parameter `i` of a fit ended on, if any.
fn at_bound(report: &Report, i: usize) -> Option<Bound> {
    let upper = report.active_bounds.iter().find(|(k, _)| *k == i)?.1;
    Some(if upper { Bound::Upper } else { Bound::Lower })
}
