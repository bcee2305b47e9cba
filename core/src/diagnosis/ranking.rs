//! Ranking (DESIGN §9, step 4): the score test of every candidate at the baseline fit from the
//! one batch of sensitivity columns, Holm-adjusted; which candidates get a full fit; each
//! candidate as tested, with what it is confounded with.

use super::confounding::{confounded, Confounding, Projected};
use super::extension::Extended;
use super::linear::Linear;
use super::report::{Candidate, Estimate, ScoreReport};
use super::score::{project_off, score, Score};
use super::space::Space;
use super::statistics::holm;
use crate::model::parameters::Named;
use nalgebra::DMatrix;

/// The score test of every candidate at the baseline (one Jacobian), Holm-adjusted, with each
/// candidate's projected columns for the confounding.
pub struct Tests {
    scores: Vec<Score>,
    /// Holm-adjusted p-values, per candidate.
    pub adjusted: Vec<f64>,
    projected: Vec<Projected>,
    /// Why a candidate is untestable (its sensitivity failed), per candidate.
    pub untestable: Vec<Option<String>>,
}

impl Tests {
    pub fn of(space: &Space, lin: &Linear) -> Self {
        let a = lin.weighted(&lin.free);
        let (mut scores, mut projected, mut untestable) = (Vec::new(), Vec::new(), Vec::new());
        for c in &space.setup.causes {
            let cols: Vec<usize> = c.parameters.iter().map(|x| space.column(x.parameter)).collect();
            let why = c.parameters.iter().zip(&cols).find_map(|(x, &col)| {
                let why = lin.failed[col].as_ref()?;
                Some(format!("`{}`'s sensitivity: {why}", x.parameter))
            });
            let b = lin.weighted(&cols);
            let side = space.side(&cols);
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
    pub fn to_fit(&self, misfit: bool, alpha: f64, fit_best: usize) -> Vec<usize> {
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
    pub fn confounding_after(&self, space: &Space, lin: &Linear, k: usize, fit: &Extended) -> Vec<Confounding> {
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
                        step_left_se: None,
                    }
                })
                .collect(),
            theta: Vec::new(),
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
            rss_fitted: None,
        }
    }
}
