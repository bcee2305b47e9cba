//! The searches of the projected LM method when its full step is not accepted outright:
//! Armijo backtracking (6.54–6.56) or a cubic line search (6.46–6.52) along the projected LM
//! direction, and the projected-gradient fallback (6.59–6.60). Trials go to the evaluator in
//! batches of `trial_batch`, so the search costs the same on any number of workers.

use super::lm::{Direction, Run, State};
use super::{LineSearch, StepKind};
use nalgebra::{DMatrix, DVector};

impl Run<'_> {
    /// Backtracking along d from the already evaluated full step; `trial_batch` steps at a time.
    pub(super) fn line_search(&mut self, dir: &Direction, full: State) -> Option<(State, StepKind)> {
        let Direction { cur, z, d, slope, scale } = *dir;
        let sigma = self.opts.armijo_sigma;
        let at = |alpha: f64| -> Vec<f64> {
            self.p.project(&(0..z.len()).map(|i| (z[i] + alpha * d[i]) * scale[i]).collect::<Vec<_>>())
        };
        let armijo = |s: &State, alpha: f64| s.cost <= cur.cost + sigma * alpha * slope;
        match self.opts.line_search {
            LineSearch::Armijo => {
                let alphas: Vec<f64> = (0..self.opts.t_max)
                    .map(|t| self.opts.armijo_alpha0 * self.opts.armijo_delta.powi(t as i32))
                    .collect();
                let mut known = if self.opts.armijo_alpha0 == 1.0 { Some(full) } else { None };
                for chunk in alphas.chunks(self.opts.trial_batch) {
                    let mut states = Vec::with_capacity(chunk.len());
                    let mut todo = Vec::new();
                    for &a in chunk {
                        if a == 1.0 {
                            if let Some(s) = known.take() {
                                states.push(Some(s));
                                continue;
                            }
                        }
                        todo.push(at(a));
                        states.push(None);
                    }
                    let mut fresh = self.states(todo).into_iter();
                    for (slot, &a) in states.iter_mut().zip(chunk) {
                        let s = slot.take().unwrap_or_else(|| fresh.next().expect("one state per trial"));
                        if a < self.opts.min_step {
                            return None;
                        }
                        if armijo(&s, a) {
                            return Some((s, StepKind::Armijo { alpha: a }));
                        }
                    }
                }
                None
            }
            LineSearch::Cubic => {
                // J(α) cubic through J(0), J'(0) = gᵀd, J(α₁), J'(α₁) (6.46–6.52); J'(α₁) by a
                // forward difference along d (the thesis's (6.50) scales θ instead, which is
                // not the derivative along the search direction).
                let eta = self.opts.evaluation_precision.sqrt().max(1e-7);
                let mut alpha = 1.0;
                let mut s_alpha = full;
                for _ in 0..self.opts.t_max {
                    if s_alpha.cost.is_finite() && armijo(&s_alpha, alpha) {
                        return Some((s_alpha, StepKind::Cubic { alpha }));
                    }
                    let next = if s_alpha.cost.is_finite() {
                        let probe = self.states(vec![at(alpha * (1.0 + eta))]).pop().expect("one state");
                        let d1 = (probe.cost - s_alpha.cost) / (alpha * eta);
                        cubic_minimiser(cur.cost, slope, alpha, s_alpha.cost, d1)
                    } else {
                        None
                    };
                    alpha = next.map_or(0.5 * alpha, |a| a.clamp(0.1 * alpha, 0.9 * alpha));
                    if alpha < self.opts.min_step {
                        return None;
                    }
                    s_alpha = self.states(vec![at(alpha)]).pop().expect("one state");
                }
                None
            }
        }
    }

    /// θ(α) = P(θ − α g) with α from the Cauchy step, backtracked (6.59–6.60).
    pub(super) fn projected_gradient_search(
        &mut self,
        cur: &State,
        z: &DVector<f64>,
        g: &DVector<f64>,
        h: &DMatrix<f64>,
        scale: &[f64],
    ) -> Option<(State, f64)> {
        let ghg = (h * g).dot(g);
        let alpha0 = if ghg > 0.0 { g.norm_squared() / ghg } else { 1.0 / g.amax().max(f64::MIN_POSITIVE) };
        let alphas: Vec<f64> = (0..self.opts.t_max).map(|t| alpha0 * self.opts.armijo_delta.powi(t as i32)).collect();
        for chunk in alphas.chunks(self.opts.trial_batch) {
            let pts: Vec<DVector<f64>> = chunk.iter().map(|a| self.project_scaled(&(z - g * *a), scale)).collect();
            let thetas = pts.iter().map(|p| (0..p.len()).map(|i| p[i] * scale[i]).collect()).collect();
            for ((s, p), &a) in self.states(thetas).into_iter().zip(&pts).zip(chunk) {
                if s.cost <= cur.cost + self.opts.armijo_sigma * g.dot(&(p - z)) && s.cost < cur.cost {
                    return Some((s, a));
                }
            }
        }
        None
    }
}

/// Minimiser in (0, α₁) of the cubic through (0, f0, d0) and (α₁, f1, d1), if it has one.
fn cubic_minimiser(f0: f64, d0: f64, a1: f64, f1: f64, d1: f64) -> Option<f64> {
    // J(α) = aα³ + bα² + cα + d with c = d0, d = f0 (6.51).
    let c = d0;
    let rhs1 = f1 - f0 - c * a1;
    let rhs2 = d1 - c;
    let a = (rhs2 * a1 - 2.0 * rhs1) / (a1 * a1 * a1);
    let b = (3.0 * rhs1 - rhs2 * a1) / (a1 * a1);
    if a.abs() < 1e-300 {
        return (b > 0.0).then(|| -c / (2.0 * b));
    }
    let disc = 4.0 * b * b - 12.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    // (6.52), choosing the root with a positive second derivative (6.48).
    [(-2.0 * b + disc.sqrt()) / (6.0 * a), (-2.0 * b - disc.sqrt()) / (6.0 * a)]
        .into_iter()
        .find(|&x| 6.0 * a * x + 2.0 * b > 0.0 && x > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_minimiser_finds_the_minimum_of_a_cubic() {
        // J(α) = (α − 0.3)² (α + 1) = α³ + 0.4α² − 0.51α + 0.09, minimum at 0.3.
        let f = |x: f64| (x - 0.3) * (x - 0.3) * (x + 1.0);
        let df = |x: f64| 2.0 * (x - 0.3) * (x + 1.0) + (x - 0.3) * (x - 0.3);
        let a = cubic_minimiser(f(0.0), df(0.0), 1.0, f(1.0), df(1.0)).unwrap();
        assert!((a - 0.3).abs() < 1e-12);
    }
}
