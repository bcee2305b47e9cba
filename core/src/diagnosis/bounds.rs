//! Bounds before physiology (issue 28): a baseline parameter that ends on a bound of its range
//! takes the constraint's value, not the data's, and a misfit the bound makes must not be
//! blamed on a cause.
//!
//! For every θ the baseline holds on a bound, the score test of letting it past the bound:
//! its column (in the sensitivity batch already, so no simulation) projected off the free θ's
//! columns, one-sided — a residual that pulls θ back inside gives p = 1, one that pulls it out
//! the boundary law ½χ²₀ + ½χ²₁ ([`super::score::score`]) — Holm over the bounds held. Where any
//! is significant, the baseline is refitted from θ̂ with those bounds moved outward by the width
//! of their range (a value the model rejects is a failed evaluation the optimiser steps back
//! from; like the baseline, to its optimum, without the job's reduction criterion), and a cause
//! whose extended fit does no better than that fit is not named: what it gains, the bound gives
//! too.

use super::extension::estimate;
use super::linear::Linear;
use super::report::{Bound, Estimate};
use super::score::{score, Score, Side};
use super::setup::{DiagnosisError, Evaluators};
use super::space::{Fitted, Space};
use super::statistics::holm;
use crate::calibration::optim::Options;
use crate::model::parameters::Named;
use serde::Serialize;

/// A baseline parameter its bound holds, and whether the data pull it past the bound.
#[derive(Clone, Debug, Serialize)]
pub struct HeldBound {
    pub name: String,
    pub bound: Bound,
    /// The bound's value (the parameter's).
    pub value: f64,
    /// The one-sided score test of moving it past the bound.
    pub score: Score,
    /// Holm-adjusted over the bounds held.
    pub adjusted: f64,
}

/// The baseline refitted with the bounds that matter moved outward.
#[derive(Clone, Debug, Serialize)]
pub struct Relaxed {
    /// The bounds moved.
    pub moved: Vec<Moved>,
    pub parameters: Vec<Estimate>,
    /// Its weighted RSS (the baseline's weights).
    pub rss: f64,
    pub stop_reason: String,
}

/// A bound moved outward.
#[derive(Clone, Debug, Serialize)]
pub struct Moved {
    pub name: String,
    pub bound: Bound,
    pub from: f64,
    pub to: f64,
}

impl Relaxed {
    /// Whether the relaxed baseline fits as well as an extended fit of weighted RSS `fitted`:
    /// then what the cause gains, moving the bound gives too.
    pub fn rivals(&self, fitted: f64) -> bool {
        self.rss <= fitted
    }
}

/// The score test of each θ the baseline `base` ends on a bound (no simulation).
pub fn held(space: &Space, lin: &Linear, base: &Fitted) -> Vec<HeldBound> {
    let a = lin.weighted(&lin.free);
    let mut held: Vec<HeldBound> = base
        .report
        .active_bounds
        .iter()
        .map(|&(i, upper)| {
            let (bound, value, outward) = if upper {
                (Bound::Upper, space.upper[i], Side::AtLower)
            } else {
                (Bound::Lower, space.lower[i], Side::AtUpper)
            };
            let score = score(&a, &lin.weighted(&[i]), &lin.e, lin.s2, outward);
            HeldBound { name: space.ids[i].name().into(), bound, value, score, adjusted: 1.0 }
        })
        .collect();
    let adjusted = holm(&held.iter().map(|h| h.score.p_value).collect::<Vec<_>>());
    for (h, q) in held.iter_mut().zip(adjusted) {
        h.adjusted = q;
    }
    held
}

/// The baseline refitted from θ̂ with every bound `held` finds significant at `alpha` moved
/// outward by its range's width; `None` where none is.
pub fn relax(
    space: &mut Space,
    ev: &mut dyn Evaluators,
    base: &Fitted,
    held: &[HeldBound],
    alpha: f64,
) -> Result<Option<Relaxed>, DiagnosisError> {
    let p = space.p();
    let columns: Vec<usize> = (0..p).collect();
    let mut problem = space.problem_of(&columns);
    let mut moved = Vec::new();
    for h in held.iter().filter(|h| h.adjusted <= alpha) {
        let i = space.ids[..p].iter().position(|x| x.name() == h.name).expect("a baseline parameter");
        let width = problem.upper[i] - problem.lower[i];
        let to = match h.bound {
            Bound::Lower => problem.lower[i] - width,
            Bound::Upper => problem.upper[i] + width,
        };
        let slot = if h.bound == Bound::Lower { &mut problem.lower[i] } else { &mut problem.upper[i] };
        moved.push(Moved { name: h.name.clone(), bound: h.bound, from: *slot, to });
        *slot = to;
    }
    if moved.is_empty() {
        return Ok(None);
    }
    // A baseline, so at its optimum: without the job's reduction criterion (as a stalled
    // baseline is continued).
    let options = Options { eps_reduction: 0.0, ..space.setup.optimiser.clone() };
    let fit = space.fit_problem(ev, &columns, problem, &base.report.theta, &options)?;
    let parameters = columns.iter().map(|&i| estimate(&fit.report, i, space.ids[i], None)).collect();
    let stop_reason = fit.report.termination.brief();
    Ok(Some(Relaxed { moved, parameters, rss: space.rss(&fit.model), stop_reason }))
}
