//! The diagnosis, step by step (module docs of [`super`]).

use super::catalogue::Cause;
use super::confounding::{confounded, Confounding, Projected};
use super::forward::forward;
use super::lack_of_fit::lack_of_fit;
use super::linear::Linear;
use super::report::{
    in_words, structure, Baseline, Bound, Candidate, Diagnosis, Estimate, LackOfFit, NoiseLevels, Prediction, Refit,
    ScoreReport, Test, Verdict,
};
use super::score::{project_off, score, Score, Side};
use super::space::{Fitted, Space};
use super::start::one_step_points;
use super::statistics::{holm, Gain};
use super::verdict::{decide, Decided, Grounds};
use crate::calibration::beat::RecordingNoise;
use crate::calibration::measurement::Measurement;
use crate::calibration::objective::{Objective, ObjectiveError};
use crate::calibration::optim::{EvalFailure, Evaluator, Options, Report};
use crate::calibration::parameter::{Param, Parameter};
use crate::error::Invalid;
use crate::measured::recording::Recording;
use crate::model::cycle::CycleSettings;
use crate::model::heart::HeartModel;
use crate::model::parameters::Named;
use nalgebra::DMatrix;
use std::collections::BTreeMap;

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
/// at ψ₀ beats the baseline most, with that θ̂. The steps of [`super`]'s module docs, in order.
fn attempt(
    setup: &Setup,
    ev: &mut dyn Evaluators,
    progress: &mut dyn FnMut(&str),
) -> Result<(Diagnosis, Option<Better>), DiagnosisError> {
    let mut space = Space::of(setup)?;
    let p = space.p();
    progress("baseline fit");
    let start = Parameter::starts(&setup.parameters);
    let base = space.fit(ev, &(0..p).collect::<Vec<_>>(), &start)?;
    progress(&format!("score tests: {} sensitivity columns in one batch", space.ids.len()));
    let lin = Linear::at(&mut space, ev, &base)?;
    let alpha = setup.significance;
    let baseline_lof = lack_of_fit(&space.signals, &lin.model, &lin.weighted(&lin.free));
    let misfit = baseline_lof.p_value <= alpha;
    let tests = Tests::of(&space, &lin);
    let any_significant = tests.adjusted.iter().any(|q| *q <= alpha);
    let to_fit = tests.to_fit(misfit, alpha, setup.fit_best);
    let baseline_heldout = space.predict(ev, &lin.centre)?;
    let starts = starts(&mut space, ev, &lin, &to_fit, progress)?;

    let mut candidates: Vec<Candidate> = (0..setup.causes.len()).map(|k| tests.candidate(&space, &lin, k)).collect();
    let mut fits = Vec::new();
    let theta: Vec<usize> = (0..p).collect();
    for k in (0..setup.causes.len()).filter(|k| to_fit.contains(k)) {
        progress(&format!("fitting `{}` ({} of {})", setup.causes[k].name, fits.len() + 1, to_fit.len()));
        let from = starts.get(&k).unwrap_or(&lin.centre);
        let reference = (lin.centre.as_slice(), theta.as_slice(), lin.rss);
        let f = extend(&mut space, ev, &lin, reference, &setup.causes[k], from, &mut candidates[k])?;
        fits.push((k, f));
    }
    for (k, f) in &fits {
        candidates[*k].confounded_with = tests.confounding_after(&space, &lin, *k, f);
    }
    let better = neutral_check(&mut space, ev, &lin, &fits, &mut candidates, progress)?;

    let noise = NoiseLevels::of(&space.signals);
    let (decided, forward) = {
        let grounds = Grounds {
            tried: setup.causes.len(),
            alpha,
            misfit,
            any_significant,
            baseline_heldout: &baseline_heldout,
            noise: &noise,
        };
        let first = decide(&mut candidates, &grounds);
        forward(&mut space, ev, &lin, &tests, &fits, &candidates, first, &grounds, progress)?
    };
    let Decided { verdict, cause, also, alternatives, closest } = decided;
    let baseline = baseline(&space, &base, baseline_lof, &lin, baseline_heldout);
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
        baseline_refits: Vec::new(),
        baseline_unsettled: false,
    };
    Ok((diagnosis, better))
}

/// The score test of every candidate at the baseline (one Jacobian), Holm-adjusted, with each
/// candidate's projected columns for the confounding.
pub(super) struct Tests {
    scores: Vec<Score>,
    adjusted: Vec<f64>,
    projected: Vec<Projected>,
    /// Why a candidate is untestable (its sensitivity failed), per candidate.
    pub untestable: Vec<Option<String>>,
}

impl Tests {
    fn of(space: &Space, lin: &Linear) -> Self {
        let a = lin.weighted(&lin.free);
        let (mut scores, mut projected, mut untestable) = (Vec::new(), Vec::new(), Vec::new());
        for c in &space.setup.causes {
            let cols: Vec<usize> = c.parameters.iter().map(|x| space.column(x.parameter)).collect();
            let why = c.parameters.iter().zip(&cols).find_map(|(x, &col)| {
                let why = lin.failed[col].as_ref()?;
                Some(format!("`{}`'s sensitivity: {why}", x.parameter))
            });
            let b = lin.weighted(&cols);
            let side = match cols.as_slice() {
                [col] => {
                    let row = &space.psi[col - space.p()];
                    Side::of(row.neutral, row.bounds)
                }
                _ => Side::Inside,
            };
            scores.push(match why {
                Some(_) => Score { statistic: 0.0, dof: 0, p_value: 1.0 },
                None => score(&a, &b, &lin.e, lin.s2, side),
            });
            projected.push(Projected::of(&a, &b));
            untestable.push(why);
        }
        let adjusted = holm(&scores.iter().map(|s| s.p_value).collect::<Vec<_>>());
        Self { scores, adjusted, projected, untestable }
    }

    /// The candidates to fit: the `fit_best` best by score among the testable — those
    /// significant after Holm, or regardless where the baseline misfits.
    fn to_fit(&self, misfit: bool, alpha: f64, fit_best: usize) -> Vec<usize> {
        if !misfit && !self.adjusted.iter().any(|q| *q <= alpha) {
            return Vec::new();
        }
        let mut order: Vec<usize> = (0..self.scores.len()).collect();
        order.sort_by(|&x, &y| self.scores[x].p_value.total_cmp(&self.scores[y].p_value));
        order
            .into_iter()
            .filter(|&k| self.untestable[k].is_none() && (misfit || self.adjusted[k] <= alpha))
            .take(fit_best)
            .collect()
    }

    /// Candidate `k`'s confounding with the others once fitted (`fit`): its fit's change of the
    /// weighted outputs, off the baseline's columns, against each other candidate's columns.
    fn confounding_after(&self, space: &Space, lin: &Linear, k: usize, fit: &Extended) -> Vec<Confounding> {
        let (data, weights) = (&space.problem.data, &space.problem.weights);
        let change = &lin.e - Linear::residual(data, weights, &fit.model);
        let effect =
            project_off(&lin.weighted(&lin.free), &DMatrix::from_column_slice(change.len(), 1, change.as_slice()));
        let effect = effect.column(0).into_owned();
        (0..space.setup.causes.len())
            .filter(|&j| j != k && self.untestable[j].is_none())
            .filter_map(|j| {
                let other = space.setup.causes[j].name;
                let alpha = space.setup.significance;
                confounded(&effect, (&self.projected[k], &self.projected[j]), other, lin.s2, alpha, &lin.labels)
            })
            .collect()
    }

    /// Candidate `k` as tested, not yet fitted.
    pub fn candidate(&self, space: &Space, lin: &Linear, k: usize) -> Candidate {
        let c = &space.setup.causes[k];
        let alpha = space.setup.significance;
        Candidate {
            cause: c.name.to_string(),
            meaning: c.meaning.to_string(),
            parameters: c
                .parameters
                .iter()
                .map(|x| {
                    let v = space.psi[space.column(x.parameter) - space.p()].neutral;
                    Estimate {
                        name: x.parameter.name().into(),
                        value: v,
                        std_error: None,
                        ci95: None,
                        neutral: Some(v),
                        at_bound: None,
                    }
                })
                .collect(),
            score: ScoreReport {
                statistic: self.scores[k].statistic,
                dof: self.scores[k].dof,
                p_value: self.scores[k].p_value,
                p_adjusted: self.adjusted[k],
            },
            fitted: false,
            lr: None,
            delta_aic: None,
            delta_bic: None,
            rms: None,
            lack_of_fit: None,
            heldout_rms: Vec::new(),
            model: None,
            confounded_with: (0..space.setup.causes.len())
                .filter(|&j| j != k && self.untestable[j].is_none() && self.untestable[k].is_none())
                .filter_map(|j| {
                    let other = space.setup.causes[j].name;
                    let effect = self.projected[k].explained(&lin.e);
                    confounded(&effect, (&self.projected[k], &self.projected[j]), other, lin.s2, alpha, &lin.labels)
                })
                .collect(),
            heldout_worse: false,
            untestable: self.untestable[k].clone(),
            stop_reason: None,
            rss_at_neutral: None,
        }
    }
}

/// Each candidate to fit's best start: the baseline, or the best of its Gauss–Newton one-step
/// points from the score batch's columns (all evaluated in one batch).
fn starts(
    space: &mut Space,
    ev: &mut dyn Evaluators,
    lin: &Linear,
    to_fit: &[usize],
    progress: &mut dyn FnMut(&str),
) -> Result<BTreeMap<usize, Vec<f64>>, DiagnosisError> {
    let mut tries = Vec::new();
    for &k in to_fit {
        let psi: Vec<Param> = space.setup.causes[k].parameters.iter().map(|x| x.parameter).collect();
        for point in one_step_points(&lin.every, &space.columns(&psi), &lin.e, &lin.centre, &space.lower, &space.upper)
        {
            tries.push((k, point));
        }
    }
    let mut best: BTreeMap<usize, (f64, Vec<f64>)> = BTreeMap::new();
    if !tries.is_empty() {
        progress(&format!("one-step starts: {} points in one batch", tries.len()));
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

/// Fits `cause` on top of a reference fit — its point (every column's value), the columns it
/// fitted and its weighted RSS — from `from` (every column's value), and fills `cand` with the
/// fit, its gain over the reference, its lack of fit and its held-out predictions.
pub(super) fn extend(
    space: &mut Space,
    ev: &mut dyn Evaluators,
    lin: &Linear,
    (at, fitted, reference): (&[f64], &[usize], f64),
    cause: &Cause,
    from: &[f64],
    cand: &mut Candidate,
) -> Result<Extended, DiagnosisError> {
    let psi: Vec<Param> = cause.parameters.iter().map(|x| x.parameter).collect();
    let columns: Vec<usize> = fitted.iter().copied().chain(psi.iter().map(|x| space.column(*x))).collect();
    let start: Vec<f64> = columns.iter().map(|&c| from[c]).collect();
    let f = space.fit(ev, &columns, &start)?;
    let k = psi.len();
    let n = space.problem.data.len();
    let first = &space.psi[space.column(psi[0]) - space.p()];
    let at_bound = first.neutral == first.bounds.0 || first.neutral == first.bounds.1;
    let gain = Gain::of(reference, space.rss(&f.model), n, fitted.len(), k, at_bound);
    let p = space.p();
    let estimated: Vec<Estimate> = columns
        .iter()
        .enumerate()
        .filter(|(_, &c)| c >= p)
        .map(|(i, &c)| estimate(&f.report, i, space.ids[c], Some(space.psi[c - p].neutral)))
        .collect();
    cand.parameters = estimated[estimated.len() - k..].to_vec();
    cand.fitted = true;
    cand.stop_reason = Some(f.report.termination.brief());
    cand.lr = Some(Test { statistic: gain.statistic, p_value: gain.p_value });
    cand.delta_aic = Some(gain.delta_aic);
    cand.delta_bic = Some(gain.delta_bic);
    cand.rms = Some(space.signals.rms(&f.model));
    let design: Vec<usize> = columns
        .iter()
        .enumerate()
        .filter(|(i, _)| !f.report.active_bounds.iter().any(|(k, _)| k == i))
        .map(|(_, &col)| col)
        .collect();
    cand.lack_of_fit = Some(lack_of_fit(&space.signals, &f.model, &lin.weighted(&design)));
    let point = space.point(at, &columns, &f.report.theta);
    cand.heldout_rms = space.predict(ev, &point)?;
    let rss = space.rss(&f.model);
    cand.model = Some(f.model.clone());
    Ok(Extended { point, columns, rss, psi: estimated, model: f.model })
}

/// An extended fit: every column's value at it, the columns it fitted, its weighted RSS and
/// the estimates of every ψ it fitted.
#[derive(Clone)]
pub(super) struct Extended {
    pub point: Vec<f64>,
    pub columns: Vec<usize>,
    pub rss: f64,
    pub psi: Vec<Estimate>,
    /// Its outputs.
    pub model: Vec<f64>,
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
        fits.iter().map(|(_, f)| space.point(&lin.centre, &(0..p).collect::<Vec<_>>(), &f.point[..p])).collect();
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

/// The fit's estimate of its parameter `i` (`id`, with ψ₀ `neutral` for an extension): value,
/// standard error, interval, and the bound it ended on, if any.
fn estimate(report: &Report, i: usize, id: Param, neutral: Option<f64>) -> Estimate {
    let unc = report.uncertainty.as_ref();
    let at_bound =
        report.active_bounds.iter().find(|(k, _)| *k == i).map(|b| if b.1 { Bound::Upper } else { Bound::Lower });
    Estimate {
        name: id.name().into(),
        value: report.theta[i],
        std_error: unc.map(|u| u.std_errors[i]).filter(|s| s.is_finite()),
        ci95: unc.map(|u| [u.ci95[i].0, u.ci95[i].1]).filter(|c| c[0].is_finite()),
        neutral,
        at_bound,
    }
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
        rss: lin.rss,
        heldout_rms,
        model: lin.model.clone(),
    }
}
