//! More than one cause (DESIGN §9): a forward step from the cause the single-cause verdict
//! named (or came closest with a significant gain). At its extended fit, every other testable
//! candidate is score-tested against the fit's own columns and residual (the baseline's
//! sensitivity columns, linearised), Holm over them; the best significant one is fitted on top
//! — from the best of the fit and its one-step points — and added while its gain over the
//! fit before it is significant (Bonferroni over the candidates left), ΔBIC < 0, and the
//! held-out beats get no worse, signal by signal ([`heldout_worse`]). At most [`MOST`]
//! causes; a step that adds nothing costs no simulation.

use super::extension::{extend, Extended};
use super::linear::Linear;
use super::ranking::Tests;
use super::report::{Candidate, Step, Verdict};
use super::score::score;
use super::setup::{DiagnosisError, Evaluators};
use super::space::Space;
use super::start::one_step_points;
use super::statistics::{holm, Gain};
use super::verdict::{decide, heldout_worse, Decided, Grounds};

/// The most causes a verdict names.
pub const MOST: usize = 3;

/// The forward steps from the single-cause verdict `first`; the verdict they lead to and the
/// steps tried.
#[allow(clippy::too_many_arguments)]
pub(super) fn forward(
    space: &mut Space,
    ev: &mut dyn Evaluators,
    lin: &Linear,
    tests: &Tests,
    fits: &[(usize, Extended)],
    candidates: &mut [Candidate],
    first: Decided,
    g: &Grounds,
    progress: &mut dyn FnMut(&str),
) -> Result<(Decided, Vec<Step>), DiagnosisError> {
    let causes = &space.setup.causes;
    let named = first.cause.clone().or_else(|| first.closest.clone());
    let Some(c1) = named.and_then(|n| candidates.iter().find(|c| c.fitted && c.cause == n)) else {
        return Ok((first, Vec::new()));
    };
    let significant =
        c1.lr.is_some_and(|t| t.p_value * g.tried as f64 <= g.alpha) && c1.delta_bic.is_some_and(|d| d < 0.0);
    let Some((k1, fit1)) = fits.iter().find(|(k, _)| causes[*k].name == c1.cause).filter(|_| significant) else {
        return Ok((first, Vec::new()));
    };
    let (mut named, mut at, mut last) = (vec![*k1], fit1.clone(), c1.clone());
    let mut steps = Vec::new();
    while named.len() < MOST {
        let model = last.model.as_ref().expect("fitted");
        let e = Linear::residual(&space.problem.data, &space.problem.weights, model);
        let n = e.len();
        let a = lin.weighted(&at.columns);
        let s2 = at.rss / (n - at.columns.len()).max(1) as f64;
        let shares = |j: usize| causes[j].parameters.iter().any(|x| at.columns.contains(&space.column(x.parameter)));
        let left: Vec<usize> = (0..causes.len()).filter(|&j| tests.untestable[j].is_none() && !shares(j)).collect();
        if left.is_empty() {
            break;
        }
        let scores: Vec<_> = left
            .iter()
            .map(|&j| {
                let cols: Vec<usize> = causes[j].parameters.iter().map(|x| space.column(x.parameter)).collect();
                score(&a, &lin.weighted(&cols), &e, s2, space.side(&cols))
            })
            .collect();
        let adjusted = holm(&scores.iter().map(|s| s.p_value).collect::<Vec<_>>());
        let Some(best) = (0..left.len())
            .filter(|&i| adjusted[i] <= g.alpha)
            .min_by(|&x, &y| scores[x].p_value.total_cmp(&scores[y].p_value))
        else {
            break;
        };
        let k2 = left[best];
        let to: Vec<String> = named.iter().map(|&k| causes[k].name.to_string()).collect();
        progress(&format!("forward step: `{}` on top of {to:?}", causes[k2].name));
        let mut cand = tests.candidate(space, lin, k2);
        cand.score = super::report::ScoreReport {
            statistic: scores[best].statistic,
            dof: scores[best].dof,
            p_value: scores[best].p_value,
            p_adjusted: adjusted[best],
        };
        let psi: Vec<usize> = causes[k2].parameters.iter().map(|x| space.column(x.parameter)).collect();
        let cols: Vec<usize> = at.columns.iter().copied().chain(psi).collect();
        let tries = one_step_points(&lin.every, &cols, &e, &at.point, &space.lower, &space.upper);
        let results = space.evaluate(ev, &tries)?;
        let mut from = (at.rss, at.point.clone());
        for (point, r) in tries.into_iter().zip(results) {
            if let Ok(y) = r {
                let cost = space.rss(&y);
                if cost < from.0 {
                    from = (cost, point);
                }
            }
        }
        let f = extend(space, ev, lin, (&at.point, &at.columns, at.rss), &causes[k2], &from.1, &mut cand)?;
        cand.heldout_worse = heldout_worse(&last.heldout_rms, &cand.heldout_rms, g.noise);
        let kept = cand.lr.is_some_and(|t| t.p_value * left.len() as f64 <= g.alpha)
            && cand.delta_bic.is_some_and(|d| d < 0.0)
            && !cand.heldout_worse;
        steps.push(Step { to, added: cand.clone(), parameters: f.psi.clone(), kept });
        if !kept {
            break;
        }
        named.push(k2);
        (at, last) = (f, cand);
    }
    if named.len() == 1 {
        return Ok((first, steps));
    }
    if let Some(alone) = backward(space, ev, lin, tests, fits, (&named, &at), candidates, g, progress)? {
        return Ok((alone, steps));
    }
    let names: Vec<String> = named.iter().map(|&k| causes[k].name.to_string()).collect();
    let at_noise = last.lack_of_fit.is_some_and(|l| l.p_value > g.alpha);
    let decided = if at_noise {
        Decided { verdict: Verdict::Explained, cause: Some(names[0].clone()), also: names[1..].to_vec(), ..first }
    } else {
        Decided {
            verdict: Verdict::Unexplained,
            cause: None,
            also: Vec::new(),
            alternatives: Vec::new(),
            closest: Some(names.join(" + ")),
        }
    };
    Ok((decided, steps))
}

/// The backward look at a kept set `named` (its fit `at`): the forward step only adds, so a
/// first cause the score ranking chose wrongly stays in the set with the right one on top of it
/// (a large outflow inertance, misranked by the score's linearisation at ψ₀, ends third after
/// two wrong causes). Each member never fitted alone is fitted alone on the baseline, from the
/// set's θ̂ and its own ψ̂ (the other members' ψ at ψ₀), and the single-cause verdict is decided
/// again over every single fit: where it names one of those members and the set fits no better
/// than it (the F test of the set's other parameters, at α), that cause alone is the verdict —
/// the smaller model that explains as much. `None` otherwise.
#[allow(clippy::too_many_arguments)]
fn backward(
    space: &mut Space,
    ev: &mut dyn Evaluators,
    lin: &Linear,
    tests: &Tests,
    fits: &[(usize, Extended)],
    (named, at): (&[usize], &Extended),
    candidates: &mut [Candidate],
    g: &Grounds,
    progress: &mut dyn FnMut(&str),
) -> Result<Option<Decided>, DiagnosisError> {
    let causes = &space.setup.causes;
    let alone: Vec<usize> = named.iter().copied().filter(|k| !fits.iter().any(|(j, _)| j == k)).collect();
    if alone.is_empty() {
        return Ok(None);
    }
    let theta: Vec<usize> = (0..space.p()).collect();
    let mut singles = Vec::new();
    for &k in &alone {
        progress(&format!("backward look: `{}` alone", causes[k].name));
        let mut from = at.point.clone();
        for &j in named.iter().filter(|&&j| j != k) {
            for x in &causes[j].parameters {
                let c = space.column(x.parameter);
                from[c] = lin.centre[c];
            }
        }
        let slot = candidates.iter().position(|c| c.cause == causes[k].name).expect("every cause a candidate");
        let mut cand = candidates[slot].clone();
        let f = extend(space, ev, lin, (&lin.centre, &theta, lin.rss), &causes[k], &from, &mut cand)?;
        cand.confounded_with = tests.confounding_after(space, lin, k, &f);
        candidates[slot] = cand;
        singles.push((causes[k].name, f));
    }
    let again = decide(candidates, g);
    let Some((_, single)) = singles.iter().find(|(n, _)| again.cause.as_deref() == Some(*n)) else {
        return Ok(None);
    };
    let extra = at.columns.len() - single.columns.len();
    let set = Gain::of(single.rss, at.rss, space.sample(&at.model, at.columns.len()), extra, false);
    Ok((again.verdict == Verdict::Explained && set.p_value > g.alpha).then_some(again))
}
