//! What a diagnosis reports (`diagnosis.json`), and the description of a misfit: per quantity
//! and phase the mean misfit, the timing shift that best explains it and the runs test of the
//! residual signs; the largest of them, and the landmark differences, in words.

use super::bounds::{HeldBound, Relaxed};
use super::confounding::Confounding;
use super::statistics::{runs_test, Runs};
use crate::model::cycle::Phase;
use serde::Serialize;

/// The diagnosis of one recorded beat.
#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    pub verdict: Verdict,
    /// The cause named, with `explained`.
    pub cause: Option<String>,
    /// Causes named beside it: the forward steps kept (`forward`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub also: Vec<String>,
    /// Causes that fit as well as the one named (ΔBIC < 2), which these data cannot separate.
    pub alternatives: Vec<String>,
    /// With `unexplained`: the candidate that came closest.
    pub closest: Option<String>,
    /// The noise estimated from the data.
    pub noise: NoiseLevels,
    pub baseline: Baseline,
    /// Every candidate, best first (by BIC among the fitted, then by score p-value).
    pub candidates: Vec<Candidate>,
    /// The forward steps tried from the cause named: each candidate fitted on top of it.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub forward: Vec<Step>,
    /// Family-wise α.
    pub significance: f64,
    /// Simulations run: each point once (a point asked again is answered from memory,
    /// `diagnosis::remembered`).
    pub simulations: usize,
    /// The points asked again and answered from memory: the diagnosis asked for
    /// `simulations` + `remembered`.
    pub remembered: usize,
    /// Where they went: each step of each round (a refit's round thrown away included).
    pub simulations_by_step: Vec<StepCount>,
    /// The size of every batch handed to the evaluators, in order: the diagnosis's critical
    /// path on W workers is Σ ⌈b / W⌉ simulations' time plus one dispatch each (issue 30's
    /// scaling model, `bench/diagnosis-scaling.sh`).
    pub dispatches: Vec<usize>,
    /// The baseline's refits: each time an extended fit's θ̂ with ψ at its neutral value fitted
    /// better than the baseline did, the baseline was refitted from there and the diagnosis
    /// made again (the last is the one reported).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub baseline_refits: Vec<Refit>,
    /// True when the refits were used up and an extended fit's θ̂ still beat the baseline: the
    /// verdict then names no cause (`unexplained` at most).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub baseline_unsettled: bool,
}

impl Diagnosis {
    /// The model a report draws beside the baseline, with its label: the joint fit of the
    /// causes the forward step kept together (`a + b`, as [`Diagnosis::closest`] names them),
    /// else the cause named or closest, else the best fitted candidate.
    pub fn drawn(&self) -> Option<(String, &[f64])> {
        let joint = self.forward.iter().rev().find(|s| s.kept).and_then(|s| {
            let names: Vec<&str> = s.to.iter().map(String::as_str).chain([s.added.cause.as_str()]).collect();
            Some((names.join(" + "), s.added.model.as_deref()?))
        });
        joint.or_else(|| {
            let named = self.cause.as_ref().or(self.closest.as_ref());
            let fitted = || self.candidates.iter().filter(|c| c.fitted);
            let best = fitted().find(|c| Some(&c.cause) == named).or_else(|| fitted().next())?;
            Some((best.cause.clone(), best.model.as_deref()?))
        })
    }
}

/// The simulations one step of a diagnosis ran — points no earlier step had simulated;
/// answered by a worker, or by the evaluation log on a resume: where a diagnosis's cost goes
/// (issue 30).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepCount {
    /// The round: 0, then one more for each refit of the baseline.
    pub round: usize,
    pub step: String,
    pub simulations: usize,
}

/// The baseline on the next lattice.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Refined {
    /// The lattice evaluated.
    pub particles: [usize; 3],
    /// The weighted RSS there at the baseline θ̂ (the baseline's weights), `None` where the
    /// beat failed.
    pub rss: Option<f64>,
    /// Why it failed, if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed: Option<String>,
    /// The share of the baseline's excess misfit — its RSS above the n − p the noise alone
    /// would leave — that the refinement removes: 0 where it removes none (or makes it worse),
    /// 1 where it leaves the noise.
    pub removed: f64,
}

impl Refined {
    /// Whether the refined lattice at θ̂ fits as well as an extended fit of weighted RSS
    /// `fitted`: then what the cause gains, the discretisation gives too.
    pub fn rivals(&self, fitted: f64) -> bool {
        self.rss.is_some_and(|r| r <= fitted)
    }
}

/// A baseline fit's first stop, where it was continued ([`Baseline::continued`]).
#[derive(Clone, Debug, Serialize)]
pub struct Continued {
    pub stop_reason: String,
    /// Its weighted RSS.
    pub rss: f64,
    pub iterations: usize,
}

/// One refit of the baseline: the candidate whose θ̂ (at ψ₀) beat the baseline, the weighted
/// RSS of the baseline fit and at that point, and the verdict the unrefitted baseline gave.
#[derive(Clone, Debug, Serialize)]
pub struct Refit {
    pub from: String,
    pub rss_baseline: f64,
    pub rss_at_neutral: f64,
    /// What the diagnosis from the unrefitted baseline said (and its cause, if it named one):
    /// its single-cause verdict, a round that is refitted taking no forward step.
    pub verdict_before: Verdict,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cause_before: Option<String>,
}

/// The three verdicts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Explained,
    NoMisfit,
    Unexplained,
}

/// σ̂ of each signal.
#[derive(Clone, Debug, Serialize)]
pub struct NoiseLevels {
    #[serde(rename = "pressure_kPa")]
    pub pressure_kpa: f64,
    pub volume_mm3: f64,
    /// The aortic pressure's, where compared.
    #[serde(rename = "aortic_kPa", skip_serializing_if = "Option::is_none")]
    pub aortic_kpa: Option<f64>,
    /// Effective degrees of freedom of σ̂² (pressure, volume, aortic).
    pub dof: Vec<f64>,
    /// Each signal's serial correlation φ, where any is correlated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phi: Option<Vec<f64>>,
}

/// A fitted parameter in the job's units.
#[derive(Clone, Debug, Serialize)]
pub struct Estimate {
    pub name: String,
    pub value: f64,
    pub std_error: Option<f64>,
    pub ci95: Option<[f64; 2]>,
    /// ψ₀, for an extension.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub neutral: Option<f64>,
    /// The bound the fit ended on, if any: the value is the constraint's, not the data's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub at_bound: Option<Bound>,
    /// The Gauss–Newton step the fit left in this parameter, in its standard errors (≈ 0 at a
    /// solution; a stall's size otherwise; 0 where a bound holds it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_left_se: Option<f64>,
}

/// A bound of a parameter's range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bound {
    Lower,
    Upper,
}

/// RMS misfit per quantity.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Rms {
    #[serde(rename = "pressure_kPa")]
    pub pressure_kpa: f64,
    pub volume_mm3: f64,
    /// The aortic pressure's, where compared.
    #[serde(rename = "aortic_kPa", skip_serializing_if = "Option::is_none")]
    pub aortic_kpa: Option<f64>,
}

/// A held-out beat predicted: its RMS misfit, or why it could not be simulated (a beat that
/// fails at some parameters is a result, not the end of the diagnosis).
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum Prediction {
    /// The beat ran: its misfit.
    Rms(Rms),
    /// The beat failed: why.
    Failed { failed: String },
}

/// A lack-of-fit test against the data's noise.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct LackOfFit {
    /// RSS / (n − p), weighted by 1/σ̂² (≈ 1 at the noise).
    pub statistic: f64,
    /// Bonferroni over the quantities.
    pub p_value: f64,
    /// (ratio, p-value) of the pressure and of the volume.
    pub pressure: [f64; 2],
    pub volume: [f64; 2],
    /// Of the aortic pressure, where compared.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub aortic: Option<[f64; 2]>,
}

/// The baseline fit.
#[derive(Clone, Debug, Serialize)]
pub struct Baseline {
    pub parameters: Vec<Estimate>,
    pub lack_of_fit: LackOfFit,
    pub rms: Rms,
    /// Per quantity and phase.
    pub structure: Vec<PhaseMisfit>,
    /// The largest systematic misfits, in words.
    pub misfits: Vec<String>,
    /// The optimiser's stop.
    pub stop_reason: String,
    /// Where the job's reduction criterion had stopped the fit short of its optimum, and it
    /// was continued without it: that first stop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub continued: Option<Continued>,
    /// The parameters the fit ended on a bound, and whether the data pull them past it.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub held_bounds: Vec<HeldBound>,
    /// The fit with the bounds that matter moved outward, where any does.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relaxed: Option<Relaxed>,
    /// θ̂ on the next finer lattice, where the baseline misfits: how much of its misfit the
    /// model's discretisation makes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refined: Option<Refined>,
    /// The weighted RSS of the fit (its own weights): the reference of every candidate's gain.
    pub rss: f64,
    /// RMS on each held-out beat.
    pub heldout_rms: Vec<Prediction>,
    /// The fitted outputs (pressures, then volumes, at the recording's times), for plots.
    #[serde(skip)]
    pub model: Vec<f64>,
}

/// The residuals of one quantity in one phase.
#[derive(Clone, Debug, Serialize)]
pub struct PhaseMisfit {
    pub quantity: &'static str,
    pub phase: Phase,
    pub points: usize,
    /// Mean of data − model (kPa or mm³) and its z against the noise.
    pub mean: f64,
    pub mean_z: f64,
    /// The shift δ (s) with data(t) ≈ model(t − δ), and its z — where the model moves enough in
    /// the phase (a range of 10 σ̂) for a shift to be measured, and δ is within a quarter of
    /// the phase's duration (the linearisation's reach).
    pub shift_s: Option<f64>,
    pub shift_z: Option<f64>,
    pub runs: Option<Runs>,
}

/// A candidate cause.
#[derive(Clone, Debug, Serialize)]
pub struct Candidate {
    pub cause: String,
    pub meaning: String,
    /// ψ: fitted values where fitted, else the neutral ones.
    pub parameters: Vec<Estimate>,
    /// θ̂ of the extended fit, each with its standard error (empty until fitted): where the
    /// cause moved the baseline's parameters, and the point at which to probe its columns.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub theta: Vec<Estimate>,
    pub score: ScoreReport,
    pub fitted: bool,
    pub lr: Option<Test>,
    pub delta_aic: Option<f64>,
    pub delta_bic: Option<f64>,
    pub rms: Option<Rms>,
    pub lack_of_fit: Option<LackOfFit>,
    /// Per held-out beat.
    pub heldout_rms: Vec<Prediction>,
    /// The fitted outputs, for plots.
    #[serde(skip)]
    pub model: Option<Vec<f64>>,
    /// The candidates these data cannot tell from this one ([`super::confounding`]), with what
    /// would separate them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub confounded_with: Vec<Confounding>,
    /// The extended fit predicts the held-out beats worse than the baseline: not a cause to name.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub heldout_worse: bool,
    /// Why the candidate could not be tested (its sensitivity column failed both ways).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub untestable: Option<String>,
    /// The extended fit's stop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_reason: Option<String>,
    /// The weighted RSS at the extended fit's θ̂ with ψ at its neutral value: the part of the
    /// fit's gain that θ alone gives (above the baseline's RSS, or the baseline was not at its
    /// optimum and is refitted).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rss_at_neutral: Option<f64>,
    /// The extended fit's weighted RSS (the baseline's weights).
    pub rss_fitted: Option<f64>,
}

/// One forward step: the candidate added (its score at the fit before, its fit on top of it)
/// to the causes named so far, and whether it was kept.
#[derive(Clone, Debug, Serialize)]
pub struct Step {
    /// The causes before this step.
    pub to: Vec<String>,
    pub added: Candidate,
    /// Every ψ of the fit with it: the earlier causes' refitted beside the added one's.
    pub parameters: Vec<Estimate>,
    pub kept: bool,
}

/// The score test of a candidate, with its Holm-adjusted p-value.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ScoreReport {
    pub statistic: f64,
    pub dof: usize,
    pub p_value: f64,
    pub p_adjusted: f64,
}

/// A test statistic and its p-value.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Test {
    pub statistic: f64,
    pub p_value: f64,
}

/// One recorded quantity: its name, data, model and noise.
pub struct Quantity<'a> {
    pub name: &'static str,
    pub data: &'a [f64],
    pub model: &'a [f64],
    pub sd: f64,
}

impl Quantity<'_> {
    /// RMS of data − model.
    pub fn rms(&self) -> f64 {
        let n = self.data.len().max(1) as f64;
        (self.data.iter().zip(self.model).map(|(d, m)| (d - m).powi(2)).sum::<f64>() / n).sqrt()
    }

    /// Σ ((data − model)/σ̂)².
    pub fn sum_of_squares(&self) -> f64 {
        self.data.iter().zip(self.model).map(|(d, m)| ((d - m) / self.sd).powi(2)).sum()
    }
}

/// Per phase of `phase`: mean misfit, timing shift and runs of one quantity at `times`.
pub fn structure(q: &Quantity, times: &[f64], phase: &[Phase]) -> Vec<PhaseMisfit> {
    let n = times.len();
    // The model's time derivative by central differences on the recording's times.
    let slope: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            if b > a {
                (q.model[b] - q.model[a]) / (times[b] - times[a])
            } else {
                0.0
            }
        })
        .collect();
    let mut out = Vec::new();
    for ph in [Phase::Ivc, Phase::Ejection, Phase::Ivr, Phase::Refilling] {
        let idx: Vec<usize> = (0..n).filter(|&i| phase[i] == ph).collect();
        if idx.len() < 3 {
            continue;
        }
        let r: Vec<f64> = idx.iter().map(|&i| q.data[i] - q.model[i]).collect();
        let m = idx.len() as f64;
        let mean = r.iter().sum::<f64>() / m;
        let s2: f64 = idx.iter().map(|&i| slope[i] * slope[i]).sum();
        let (lo, hi) = idx.iter().fold((f64::MAX, f64::MIN), |(a, b), &i| (a.min(q.model[i]), b.max(q.model[i])));
        let duration = times[idx[idx.len() - 1]] - times[idx[0]];
        let shift = (s2 > 0.0 && hi - lo > 10.0 * q.sd)
            .then(|| -idx.iter().zip(&r).map(|(&i, r)| r * slope[i]).sum::<f64>() / s2)
            .filter(|d| d.abs() < 0.25 * duration);
        out.push(PhaseMisfit {
            quantity: q.name,
            phase: ph,
            points: idx.len(),
            mean,
            mean_z: mean / (q.sd / m.sqrt()),
            shift_s: shift,
            shift_z: shift.map(|d| d * s2.sqrt() / q.sd),
            runs: runs_test(&r),
        });
    }
    out
}

/// The largest systematic misfits in words (|z| > 3, at most `most`), then the landmark
/// differences: end-diastolic and end-systolic (smallest) volume, peak pressure.
/// `p` and `v` are the pressure and the volume, each with its times.
pub fn in_words(structure: &[PhaseMisfit], p: (&Quantity, &[f64]), v: (&Quantity, &[f64]), most: usize) -> Vec<String> {
    let mut items: Vec<(f64, String)> = Vec::new();
    for s in structure {
        let unit = if s.quantity == "volume" { "ml" } else { "kPa" };
        let scale = if s.quantity == "volume" { 1e-3 } else { 1.0 };
        let phase = s.phase.name().to_uppercase();
        if s.mean_z.abs() > 3.0 {
            let side = if s.mean > 0.0 { "low" } else { "high" };
            items.push((
                s.mean_z.abs(),
                format!(
                    "model {} {:.3} {unit} {side} in {phase} (z = {:.1})",
                    s.quantity,
                    (s.mean * scale).abs(),
                    s.mean_z
                ),
            ));
        }
        if let (Some(d), Some(z)) = (s.shift_s, s.shift_z) {
            if z.abs() > 3.0 {
                let when = if d > 0.0 { "ahead of" } else { "behind" };
                items.push((
                    z.abs(),
                    format!(
                        "model {} runs {:.1} ms {when} the recording in {phase} (z = {z:.1})",
                        s.quantity,
                        (d * 1e3).abs()
                    ),
                ));
            }
        }
    }
    items.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut words: Vec<String> = items.into_iter().take(most).map(|(_, w)| w).collect();
    let ((p, p_times), (v, v_times)) = (p, v);
    let argmin = |y: &[f64]| (0..y.len()).min_by(|&a, &b| y[a].total_cmp(&y[b])).unwrap_or(0);
    let argmax = |y: &[f64]| (0..y.len()).max_by(|&a, &b| y[a].total_cmp(&y[b])).unwrap_or(0);
    if !v.data.is_empty() {
        let (dv, mv) = (argmin(v.data), argmin(v.model));
        words.push(format!(
            "end-diastolic volume {:+.2} ml, end-systolic (smallest) volume {:+.2} ml (model − data; data {:.1} ml at {:.0} ms, model at {:.0} ms)",
            (v.model[0] - v.data[0]) / 1e3,
            (v.model[mv] - v.data[dv]) / 1e3,
            v.data[dv] / 1e3,
            v_times[dv] * 1e3,
            v_times[mv] * 1e3
        ));
    }
    if !p.data.is_empty() {
        let (dp, mp) = (argmax(p.data), argmax(p.model));
        words.push(format!(
            "peak pressure {:+.2} kPa (model − data; data {:.2} kPa at {:.0} ms, model at {:.0} ms)",
            p.model[mp] - p.data[dp],
            p.data[dp],
            p_times[dp] * 1e3,
            p_times[mp] * 1e3
        ));
    }
    words
}
