//! The diagnosis, step by step (module docs of [`super`]).

use super::bounds::{held, relax};
use super::extension::{columns_and_start, complete, estimate, Extended};
use super::forward::forward;
use super::lack_of_fit::lack_of_fit;
use super::linear::Linear;
use super::ranking::Tests;
use super::refinement::refine;
use super::report::{
    in_words, structure, Baseline, Candidate, Continued, Diagnosis, LackOfFit, Prediction, Refit, StepCount, Verdict,
};
use super::setup::{DiagnosisError, Evaluators, Setup};
use super::space::{Fitted, Space};
use super::start::{one_step_points, profile_points};
use super::verdict::{decide, Decided, Grounds};
use crate::calibration::objective::Objective;
use crate::calibration::optim::{Criterion, EvalFailure, Evaluator, Iteration, Options, Termination};
use crate::calibration::parameter::{Param, Parameter};
use std::collections::BTreeMap;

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
    let mut dispatched = Dispatches { inner: ev, sizes: Vec::new() };
    let mut d = diagnose_from(setup, &mut dispatched, progress)?;
    d.dispatches = dispatched.sizes;
    Ok(d)
}

/// The evaluators of a diagnosis, every batch's size recorded ([`Diagnosis::dispatches`]).
struct Dispatches<'a> {
    inner: &'a mut dyn Evaluators,
    sizes: Vec<usize>,
}

impl Evaluators for Dispatches<'_> {
    fn evaluator(&mut self, objective: &Objective) -> Result<Box<dyn Evaluator + '_>, DiagnosisError> {
        let Dispatches { inner, sizes } = self;
        Ok(Box::new(BatchSizes { inner: inner.evaluator(objective)?, sizes }))
    }
}

/// An evaluator recording the size of each batch it is handed.
struct BatchSizes<'a> {
    inner: Box<dyn Evaluator + 'a>,
    sizes: &'a mut Vec<usize>,
}

impl Evaluator for BatchSizes<'_> {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        self.sizes.push(points.len());
        self.inner.evaluate(points)
    }

    fn iteration_done(&mut self, iteration: &Iteration) {
        self.inner.iteration_done(iteration);
    }
}

/// [`diagnose`] over evaluators that record their batches.
fn diagnose_from(
    setup: &Setup,
    ev: &mut dyn Evaluators,
    progress: &mut dyn FnMut(&str),
) -> Result<Diagnosis, DiagnosisError> {
    let mut setup = setup.clone();
    if setup.recording.aortic_pressure.is_none() {
        for c in setup.causes.iter().filter(|c| c.needs_aortic) {
            progress(&format!("`{}` left out: without an aortic trace it cannot be told from another cause", c.name));
        }
        setup.causes.retain(|c| !c.needs_aortic);
    }
    let (mut refits, mut simulations, mut remembered, mut steps) = (Vec::new(), 0, 0, Vec::new());
    loop {
        let may_refit = refits.len() < MAX_REFITS;
        let (mut d, better) = attempt(&setup, ev, progress, may_refit)?;
        simulations += d.simulations;
        remembered += d.remembered;
        let round = refits.len();
        steps.extend(d.simulations_by_step.drain(..).map(|s| StepCount { round, ..s }));
        match better {
            Some(Better { mut refit, theta }) if may_refit => {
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
                d.remembered = remembered;
                d.simulations_by_step = steps;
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
/// at ψ₀ beats the baseline most, with that θ̂. The steps of [`super`]'s module docs, in order
/// — but where a refit is called for and `may_refit`, no forward step: the round's verdict is
/// only recorded (`verdict_before`), and a forward step's simulations would be thrown away with it.
fn attempt(
    setup: &Setup,
    ev: &mut dyn Evaluators,
    progress: &mut dyn FnMut(&str),
    may_refit: bool,
) -> Result<(Diagnosis, Option<Better>), DiagnosisError> {
    let mut space = Space::of(setup)?;
    let p = space.p();
    progress("baseline fit");
    let start = Parameter::starts(&setup.parameters);
    let base = space.fit(ev, &(0..p).collect::<Vec<_>>(), &start)?;
    let (base, continued) = at_optimum(&mut space, ev, base)?;
    space.tally("baseline fit");
    progress(&format!("score tests: {} sensitivity columns in one batch", space.ids.len()));
    let lin = Linear::at(&mut space, ev, &base)?;
    space.tally("score batch");
    let alpha = setup.significance;
    let baseline_lof = lack_of_fit(&space.signals, &lin.model, &lin.weighted(&lin.free));
    let misfit = baseline_lof.p_value <= alpha;
    let refined = if misfit { Some(refine(&mut space, ev, &lin)?) } else { None };
    space.tally("baseline on the next lattice");
    let held = held(&space, &lin, &base);
    let relaxed = relax(&mut space, ev, &base, &held, alpha)?;
    space.tally("baseline with its bounds relaxed");
    let tests = Tests::of(&space, &lin);
    let any_significant = tests.adjusted.iter().any(|q| *q <= alpha);
    let to_fit = tests.to_fit(misfit, alpha, setup.fit_best);
    let starts = starts(&mut space, ev, &lin, &to_fit, progress)?;
    space.tally("starts");

    let mut candidates: Vec<Candidate> = (0..setup.causes.len()).map(|k| tests.candidate(&space, &lin, k)).collect();
    let fits = extended_fits(&mut space, ev, &lin, &to_fit, &starts, &mut candidates, progress)?;
    // The held-out beats at the baseline and at every extended fit: each beat's points in one batch.
    let at: Vec<Vec<f64>> =
        std::iter::once(lin.centre.clone()).chain(fits.iter().map(|(_, f)| f.point.clone())).collect();
    let mut predicted = space.predict(ev, &at)?.into_iter();
    let baseline_heldout = predicted.next().expect("the baseline's");
    for ((k, _), p) in fits.iter().zip(predicted) {
        candidates[*k].heldout_rms = p;
    }
    space.tally("held-out beats at the baseline and the fits");
    for (k, f) in &fits {
        candidates[*k].confounded_with = tests.confounding_after(&space, &lin, *k, f);
    }
    let better = neutral_check(&mut space, ev, &lin, &fits, &mut candidates, progress)?;
    space.tally("fits' θ̂ at ψ₀");

    let noise = space.signals.levels();
    let (decided, forward) = {
        let grounds = Grounds {
            tried: setup.causes.len(),
            alpha,
            misfit,
            any_significant,
            baseline_heldout: &baseline_heldout,
            noise: &noise,
            refined: refined.as_ref(),
            relaxed: relaxed.as_ref(),
        };
        let first = decide(&mut candidates, &grounds);
        if may_refit && better.is_some() {
            (first, Vec::new())
        } else {
            forward(&mut space, ev, &lin, &tests, &fits, &mut candidates, first, &grounds, progress)?
        }
    };
    space.tally("forward step");
    let Decided { verdict, cause, also, alternatives, closest } = decided;
    let baseline = Baseline {
        refined,
        continued,
        held_bounds: held,
        relaxed,
        ..baseline(&space, &base, baseline_lof, &lin, baseline_heldout)
    };
    let diagnosis = Diagnosis {
        verdict,
        cause,
        also,
        alternatives,
        closest,
        noise,
        baseline,
        candidates,
        forward,
        significance: alpha,
        simulations: space.simulations,
        remembered: space.remembered,
        simulations_by_step: space.steps.clone(),
        dispatches: Vec::new(),
        baseline_refits: Vec::new(),
        baseline_unsettled: false,
    };
    Ok((diagnosis, better))
}

/// The candidates `to_fit`, each fitted on top of the baseline from its start, side by side
/// (every fit's batch of an iteration in one dispatch, so a pool has the columns of all of
/// them at once); then each completed — gain, lack of fit — in the catalogue's order.
fn extended_fits(
    space: &mut Space,
    ev: &mut dyn Evaluators,
    lin: &Linear,
    to_fit: &[usize],
    starts: &BTreeMap<usize, Vec<f64>>,
    candidates: &mut [Candidate],
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<(usize, Extended)>, DiagnosisError> {
    let setup = space.setup;
    let theta: Vec<usize> = (0..space.p()).collect();
    let order: Vec<usize> = (0..setup.causes.len()).filter(|k| to_fit.contains(k)).collect();
    if order.is_empty() {
        return Ok(Vec::new());
    }
    let names: Vec<String> = order.iter().map(|&k| format!("`{}`", setup.causes[k].name)).collect();
    progress(&format!("fitting {} side by side", names.join(", ")));
    let asked: Vec<(Vec<usize>, Vec<f64>)> = order
        .iter()
        .map(|&k| columns_and_start(space, &theta, &setup.causes[k], starts.get(&k).unwrap_or(&lin.centre)))
        .collect();
    let fitted = space.fit_side_by_side(ev, &lin.centre, &asked)?;
    let reference = (lin.centre.as_slice(), theta.as_slice(), lin.rss);
    let mut fits = Vec::new();
    for ((&k, (columns, _)), f) in order.iter().zip(asked).zip(fitted) {
        fits.push((k, complete(space, lin, reference, &setup.causes[k], (columns, f), &mut candidates[k])));
    }
    space.tally(format!("extended fits, side by side: {}", names.join(", ")));
    Ok(fits)
}

/// The baseline fit `base` continued from where the job's reduction criterion stopped it short
/// of an optimum (`stalled`, the criterion met where the point is not optimal), without that
/// criterion: a baseline must be at its optimum before anything is blamed on the model, and the
/// criterion is a saving of time the extended fits may make, not the baseline. Where it did
/// not stop so, `base` as it is.
fn at_optimum(
    space: &mut Space,
    ev: &mut dyn Evaluators,
    base: Fitted,
) -> Result<(Fitted, Option<Continued>), DiagnosisError> {
    let options = &space.setup.optimiser;
    let short = matches!(base.report.termination, Termination::Stalled { criterion: Criterion::Reduction, .. });
    if !short || options.eps_reduction == 0.0 {
        return Ok((base, None));
    }
    let options = Options { eps_reduction: 0.0, ..options.clone() };
    let before = Continued {
        stop_reason: base.report.termination.brief(),
        rss: space.rss(&base.model),
        iterations: base.report.iterations,
    };
    let columns: Vec<usize> = (0..space.p()).collect();
    let problem = space.problem_of(&columns);
    let continued = space.fit_problem(ev, &columns, problem, &base.report.theta, &options)?;
    Ok((continued, Some(before)))
}

/// Each candidate to fit's best start: the baseline, or the best of its Gauss–Newton one-step
/// points from the score batch's columns and its profile over ψ at the job's θ₀
/// ([`super::start`]; all evaluated in one batch).
fn starts(
    space: &mut Space,
    ev: &mut dyn Evaluators,
    lin: &Linear,
    to_fit: &[usize],
    progress: &mut dyn FnMut(&str),
) -> Result<BTreeMap<usize, Vec<f64>>, DiagnosisError> {
    let p = space.p();
    // The profile's anchor: the job's θ₀ with ψ at ψ₀.
    let anchor: Vec<f64> =
        Parameter::starts(&space.setup.parameters).into_iter().chain(lin.centre[p..].to_vec()).collect();
    let mut tries = Vec::new();
    for &k in to_fit {
        let psi: Vec<Param> = space.setup.causes[k].parameters.iter().map(|x| x.parameter).collect();
        let cols = space.columns(&psi);
        let (lower, upper) = (&space.lower, &space.upper);
        let along = one_step_points(&lin.every, &cols, &lin.e, &lin.centre, lower, upper);
        let profile = profile_points(&lin.every, (&cols, psi.len()), &lin.e, &anchor, lower, upper);
        tries.extend(along.into_iter().chain(profile).map(|point| (k, point)));
    }
    let mut best: BTreeMap<usize, (f64, Vec<f64>)> = BTreeMap::new();
    if !tries.is_empty() {
        progress(&format!("starts (one-step points, profiles over ψ): {} points in one batch", tries.len()));
        let points: Vec<Vec<f64>> = tries.iter().map(|t| t.1.clone()).collect();
        let results = space.evaluate(ev, &points)?;
        for ((k, point), r) in tries.into_iter().zip(results) {
            let Ok(y) = r else { continue };
            let cost = space.rss(&y);
            if cost < best.get(&k).map_or(lin.rss, |s| s.0) {
                best.insert(k, (cost, point));
            }
        }
    }
    Ok(best.into_iter().map(|(k, (_, point))| (k, point)).collect())
}

/// Each extended fit's θ̂ with ψ at ψ₀ (one batch): what its θ alone gives, and the refit of
/// the baseline that the best of them calls for where it beats the baseline by more than s₀²/10.
fn neutral_check(
    space: &mut Space,
    ev: &mut dyn Evaluators,
    lin: &Linear,
    fits: &[(usize, Extended)],
    candidates: &mut [Candidate],
    progress: &mut dyn FnMut(&str),
) -> Result<Option<Better>, DiagnosisError> {
    if fits.is_empty() {
        return Ok(None);
    }
    progress(&format!("extended fits' θ̂ at ψ₀: {} points in one batch", fits.len()));
    let p = space.p();
    let points: Vec<Vec<f64>> =
        fits.iter().map(|(_, f)| f.point[..p].iter().chain(&lin.centre[p..]).copied().collect()).collect();
    let results = space.evaluate(ev, &points)?;
    let mut better: Option<Better> = None;
    for ((k, f), r) in fits.iter().zip(results) {
        let Ok(y) = r else { continue };
        let rss = space.rss(&y);
        candidates[*k].rss_at_neutral = Some(rss);
        if rss < lin.rss - 0.1 * lin.s2 && better.as_ref().is_none_or(|b| rss < b.refit.rss_at_neutral) {
            let refit = Refit {
                from: candidates[*k].cause.clone(),
                rss_baseline: lin.rss,
                rss_at_neutral: rss,
                verdict_before: Verdict::Unexplained,
                cause_before: None,
            };
            better = Some(Better { refit, theta: f.point[..p].to_vec() });
        }
    }
    Ok(better)
}

/// The baseline's part of the report: its parameters, lack of fit, misfit by phase and in
/// words, held-out predictions.
fn baseline(
    space: &Space,
    base: &Fitted,
    lack_of_fit: LackOfFit,
    lin: &Linear,
    heldout_rms: Vec<Prediction>,
) -> Baseline {
    let signals = &space.signals;
    let q = signals.quantities(&lin.model);
    let mut phases = Vec::new();
    for (q, s) in q.iter().zip(&signals.signals) {
        phases.extend(structure(q, &s.signal.time_s, s.signal.phase.as_deref().expect("phases checked")));
    }
    let times = |k: usize| signals.signals[k].signal.time_s.as_slice();
    let misfits = in_words(&phases, (&q[0], times(0)), (&q[1], times(1)), 4);
    let parameters =
        space.ids[..space.p()].iter().enumerate().map(|(i, n)| estimate(&base.report, i, *n, None)).collect();
    Baseline {
        parameters,
        lack_of_fit,
        rms: signals.rms(&lin.model),
        structure: phases,
        misfits,
        stop_reason: base.report.termination.brief(),
        refined: None,
        continued: None,
        held_bounds: Vec::new(),
        relaxed: None,
        rss: lin.rss,
        heldout_rms,
        model: lin.model.clone(),
    }
}
