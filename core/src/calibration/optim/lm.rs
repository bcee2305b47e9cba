//! The projected Levenberg–Marquardt iteration (Kanzow, Yamashita & Fukushima 2004,
//! Algorithm 3.12; thesis 6.4), in scaled parameters θ̃_i = θ_i / s_i.
//!
//! Per iteration k:
//! 1. Jacobian (one batch), gradient g = J_rᵀ r, Moré damping D_k = max(D_{k−1}, diag H) (6.38),
//!    μ_k = ν_k μ₀ J(θ_k)/J(θ₀) (6.61 made scale free; ν_k ≡ 1 unless `adaptive_damping`). The
//!    thesis's μ₀ J(θ_k) carries the cost's units, so one μ₀ damps a fit in mm³ a million times
//!    harder than the same fit in ml, and a large start cost freezes the iteration.
//! 2. δ from min ‖J_r δ + r‖² + μ_k δᵀD_kδ (the LM equations (6.36), solved by QR of the
//!    stacked matrix for accuracy) over the free variables — those not held at a bound by a
//!    gradient pointing out of the box — and direction d = P(θ + δ) − θ (6.40–6.41). Without
//!    the reduction a bound that is active at the optimum keeps bending the direction away
//!    from descent, and the iteration crawls by projected-gradient steps.
//! 3. Accept θ + d if J drops by the factor γ² = 0.9999²; otherwise, if d is a descent
//!    direction (gᵀd ≤ −ρ‖d‖^p), search along d (Armijo (6.54–6.56) or cubic (6.46–6.52));
//!    otherwise — or if the search fails — projected gradient (6.59–6.60).
//! 4. Stop on (6.73–6.76), the projected-gradient test, or no progress. A small step, a small
//!    cost reduction or a failed search counts as convergence only where the point is optimal
//!    to the model's resolution — every free gradient component within √ε₂ J or its
//!    difference-Jacobian noise, residuals within 10³ of rounding, or a Gauss–Newton step
//!    below 10 ε₃ in every component; otherwise the run reports
//!    [`Termination::Stalled`] or [`Termination::NoProgress`], never success.

use super::jacobian::{jacobian, Counted, JacobianError};
use super::uncertainty::uncertainty;
use super::{Criterion, Evaluator, Iteration, Options, Problem, Report, StepKind, Termination};
use nalgebra::{DMatrix, DVector};

/// Kanzow's acceptance factor γ for the full projected step.
const GAMMA: f64 = 0.9999;
/// Descent test constants ρ and p of Kanzow et al. (gᵀd ≤ −ρ ‖d‖^p).
const DESCENT_RHO: f64 = 1e-8;
const DESCENT_P: f64 = 2.1;

pub(super) struct State {
    pub theta: Vec<f64>,
    pub model: Vec<f64>,
    pub cost: f64,
    /// Why the model could not be evaluated here (the cost is then infinite).
    pub failure: Option<String>,
}

/// The damping of the LM step: Moré's running maximum of diag(H) as D_k (6.38), and the
/// factor ν_k of μ_k = ν_k μ0 J(θ_k)/J(θ_0) (6.61), updated from the gain ratio of each full
/// step (Nielsen 1999): shrink smoothly after good agreement, grow geometrically after failures.
struct Damping {
    more_d: DVector<f64>,
    nu: f64,
    growth: f64,
}

impl Damping {
    fn new(n: usize) -> Self {
        Self { more_d: DVector::zeros(n), nu: 1.0, growth: 2.0 }
    }

    /// D_k = max(D_{k−1}, diag(H)); a parameter with no influence yet still gets some damping.
    fn scale_with(&mut self, h: &DMatrix<f64>) {
        for i in 0..self.more_d.len() {
            self.more_d[i] = f64::max(self.more_d[i], h[(i, i)]);
        }
        let floor = 1e-10 * self.more_d.amax().max(f64::MIN_POSITIVE);
        self.more_d.iter_mut().for_each(|d| *d = d.max(floor));
    }

    fn mu(&self, mu0: f64, cost: f64, initial: f64) -> f64 {
        self.nu * mu0 * cost / initial
    }

    /// After a full step with gain ratio ρ (actual over predicted reduction).
    fn update(&mut self, rho: f64) {
        if rho > 0.0 {
            self.nu = (self.nu * f64::max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0).powi(3))).max(1e-12);
            self.growth = 2.0;
        } else {
            self.nu = (self.nu * self.growth).min(1e12);
            self.growth *= 2.0;
        }
    }

    /// Plain LM (the thesis's): the same factor every iteration.
    fn reset(&mut self) {
        self.nu = 1.0;
        self.growth = 2.0;
    }
}

/// Minimises the problem from `start`, handing every model evaluation to `eval`.
pub fn minimise(problem: &Problem, start: &[f64], opts: &Options, eval: &mut dyn Evaluator) -> Report {
    let mut run = Run { p: problem, opts, eval: Counted::new(eval), history: Vec::new() };
    if let Err(e) = problem.validate(start).and_then(|_| opts.validate()) {
        let reason = e.to_string();
        return run.unrun(start, Termination::DidNotRun { reason });
    }
    run.go(start)
}

/// A search direction from the current point, in scaled variables z = θ/s: the projected LM
/// step d and the slope gᵀd of the cost along it.
pub(super) struct Direction<'a> {
    pub cur: &'a State,
    pub z: &'a DVector<f64>,
    pub d: &'a DVector<f64>,
    pub slope: f64,
    pub scale: &'a [f64],
}

pub(super) struct Run<'a> {
    pub p: &'a Problem,
    pub opts: &'a Options,
    pub eval: Counted<'a>,
    pub history: Vec<Iteration>,
}

impl Run<'_> {
    fn cost_of(&self, model: &[f64]) -> f64 {
        0.5 * model
            .iter()
            .zip(&self.p.data)
            .zip(&self.p.weights)
            .map(|((d, dh), w)| w * (d - dh) * (d - dh))
            .sum::<f64>()
    }

    /// Evaluates a batch; failures become cost +∞.
    pub(super) fn states(&mut self, points: Vec<Vec<f64>>) -> Vec<State> {
        let results = self.eval.evaluate(&points);
        points
            .into_iter()
            .zip(results)
            .map(|(theta, r)| match r {
                Ok(model) if model.len() == self.p.data.len() => {
                    let cost = self.cost_of(&model);
                    State { theta, model, cost, failure: None }
                }
                Ok(model) => State {
                    theta,
                    model: Vec::new(),
                    cost: f64::INFINITY,
                    failure: Some(format!("{} outputs for {} data", model.len(), self.p.data.len())),
                },
                Err(e) => State { theta, model: Vec::new(), cost: f64::INFINITY, failure: Some(e.reason) },
            })
            .collect()
    }

    /// √w (d − d̂).
    fn residual(&self, model: &[f64]) -> DVector<f64> {
        DVector::from_iterator(
            model.len(),
            (0..model.len()).map(|j| self.p.weights[j].sqrt() * (model[j] - self.p.data[j])),
        )
    }

    /// Weighted Jacobian ∂r/∂θ at a state.
    fn weighted_jacobian(&mut self, s: &State, scale: &[f64]) -> Result<DMatrix<f64>, JacobianError> {
        let mut jac = jacobian(&mut self.eval, self.p, &s.theta, &s.model, scale, self.opts)?;
        for (j, mut row) in jac.row_iter_mut().enumerate() {
            row *= self.p.weights[j].sqrt();
        }
        Ok(jac)
    }

    fn go(&mut self, start: &[f64]) -> Report {
        let n = start.len();
        let scale: Vec<f64> = (0..n).map(|i| parameter_scale(start[i], self.p.lower[i], self.p.upper[i])).collect();
        let mut cur = self.states(vec![start.to_vec()]).pop().expect("one state");
        if !cur.cost.is_finite() {
            let why = cur.failure.take().map_or(String::new(), |w| format!(": {w}"));
            let termination = self.unavailable().unwrap_or(Termination::EvaluationFailed {
                reason: format!("the model could not be evaluated at the start point{why}"),
            });
            return self.unrun(start, termination);
        }
        let initial = cur.cost;
        let floor = self.rounding_floor();
        let cost_tol = self.opts.eps_cost.max(floor);
        let mut damping = Damping::new(n);
        let mut last_jacobian: Option<(Vec<f64>, DMatrix<f64>)> = None;
        let mut pg = f64::NAN;
        let mut termination = Termination::MaxIterations;
        let mut k = 0;
        while k < self.opts.max_iterations {
            if cur.cost < cost_tol {
                termination = Termination::Converged { criterion: Criterion::Cost };
                break;
            }
            let jr = match self.weighted_jacobian(&cur, &scale) {
                Ok(j) => {
                    last_jacobian = Some((cur.theta.clone(), j.clone()));
                    j * DMatrix::from_diagonal(&DVector::from(scale.clone()))
                }
                Err(e) => {
                    termination = self.unavailable().unwrap_or(Termination::EvaluationFailed { reason: e.to_string() });
                    break;
                }
            };
            k += 1;
            let r = self.residual(&cur.model);
            let g = jr.transpose() * &r;
            let z: DVector<f64> = DVector::from_iterator(n, (0..n).map(|i| cur.theta[i] / scale[i]));
            pg = self.projected_gradient(&z, &g, &scale, cur.cost);
            if pg < self.opts.eps_gradient {
                termination = Termination::Converged { criterion: Criterion::Gradient };
                break;
            }
            let h = jr.transpose() * &jr;
            damping.scale_with(&h);
            let mu = damping.mu(self.opts.mu0, cur.cost, initial);
            let free = self.free_variables(&z, &g, &scale);
            let delta = lm_step(&jr, &r, &damping.more_d, mu, &free).unwrap_or_else(|| DVector::zeros(n));
            let trial_z = self.project_scaled(&(&z + &delta), &scale);
            let d = &trial_z - &z;
            let slope = g.dot(&d);
            let unscaled: Vec<f64> = (0..n).map(|i| trial_z[i] * scale[i]).collect();
            let full = self.states(vec![self.p.project(&unscaled)]).pop().expect("one state");
            let predicted = -(slope + 0.5 * (&jr * &d).norm_squared());
            let optimal = self.optimal(&jr, &r, &g, &z, &damping.more_d, &free, cur.cost, floor);
            damping.update((cur.cost - full.cost) / predicted.max(f64::MIN_POSITIVE));
            if let Some(t) = self.unavailable() {
                termination = t;
                break;
            }
            if optimal && full.cost >= cur.cost {
                // At the optimum to the model's resolution: no search could gain anything.
                termination = Termination::Converged { criterion: Criterion::NoFurtherDecrease };
                break;
            }
            let direction = Direction { cur: &cur, z: &z, d: &d, slope, scale: &scale };
            let next = self.next_point(&direction, full, (&g, &h));
            if !self.opts.adaptive_damping {
                damping.reset();
            }
            if let Some(t) = self.unavailable() {
                termination = t;
                break;
            }
            let Some((next, step)) = next else {
                termination = if optimal {
                    Termination::Converged { criterion: Criterion::NoFurtherDecrease }
                } else {
                    Termination::NoProgress
                };
                break;
            };
            let zn = DVector::from_iterator(n, (0..n).map(|i| next.theta[i] / scale[i]));
            let rel_step = (&zn - &z).norm() / z.norm().max(f64::MIN_POSITIVE);
            let reduction = (cur.cost - next.cost) / cur.cost;
            cur = next;
            self.history.push(Iteration {
                k,
                theta: cur.theta.clone(),
                cost: cur.cost,
                mu,
                step,
                evaluations: self.eval.evaluations,
            });
            self.eval.inner.iteration_done(self.history.last().expect("just pushed"));
            if let Some(t) = self.stop_rule(cur.cost, cost_tol, rel_step, reduction, optimal, pg) {
                termination = t;
                break;
            }
        }
        // The uncertainty needs ∂r/∂θ at the final point: reuse the last one if it was taken there.
        // If it cannot be formed there, the last one (one step back) still tells what the data
        // do and do not determine.
        let final_jacobian = match last_jacobian {
            Some((theta, j)) if theta == cur.theta => Some(j),
            last => self.weighted_jacobian(&cur, &scale).ok().or(last.map(|(_, j)| j)),
        };
        let unc = final_jacobian.as_ref().and_then(|jr| {
            let rcond = 1e3 * self.opts.evaluation_precision;
            uncertainty(&self.p.names, &cur.theta, jr, cur.cost, self.p.effective_size, rcond)
        });
        let step_left =
            final_jacobian.as_ref().zip(unc.as_ref()).and_then(|(jr, u)| self.step_left(&cur, jr, &u.std_errors));
        let theta = cur.theta.clone();
        self.report(theta, cur.cost, initial, pg, termination, k, unc, step_left)
    }

    /// The Gauss–Newton step from where the run stopped to the linearised optimum, each component
    /// in its parameter's standard error (a variable its bound holds takes none): what a stop
    /// short of the optimum leaves, in the units the estimate is read in — ≈ 0 at a solution, and
    /// the size of a stall. `None` where that step cannot be formed.
    fn step_left(&self, s: &State, jr: &DMatrix<f64>, se: &[f64]) -> Option<Vec<f64>> {
        let n = s.theta.len();
        let r = self.residual(&s.model);
        let g = jr.transpose() * &r;
        let free = self.free_variables(&DVector::from_column_slice(&s.theta), &g, &vec![1.0; n]);
        let marquardt = DVector::from_iterator(n, jr.column_iter().map(|c| c.norm_squared()));
        let step = lm_step(jr, &r, &marquardt, 1e-12, &free)?;
        Some((0..n).map(|i| if step[i] == 0.0 { 0.0 } else { step[i] / se[i] }).collect())
    }

    /// Cost of residuals at the data's rounding level: below it nothing is resolvable.
    fn rounding_floor(&self) -> f64 {
        let precision = self.opts.evaluation_precision;
        0.5 * self.p.data.iter().zip(&self.p.weights).map(|(d, w)| w * (1e3 * precision * d).powi(2)).sum::<f64>()
    }

    /// The stop once an evaluation could not be carried out: its results are not the model's,
    /// so no decision may rest on them.
    fn unavailable(&self) -> Option<Termination> {
        self.eval.unavailable.clone().map(|reason| Termination::Unavailable { reason })
    }

    /// Whether the current point is optimal to the model's resolution: first-order optimal per
    /// free variable to the resolution of a difference Jacobian (its column error ≈ √ε ‖J_r,i‖
    /// puts ≈ √ε ‖J_r,i‖ ‖r‖ into g_i), or at the rounding floor, or so near the Gauss–Newton
    /// optimum (barely regularised, componentwise relative) that the damping does not matter.
    #[allow(clippy::too_many_arguments)]
    fn optimal(
        &self,
        jr: &DMatrix<f64>,
        r: &DVector<f64>,
        g: &DVector<f64>,
        z: &DVector<f64>,
        more_d: &DVector<f64>,
        free: &[bool],
        cost: f64,
        floor: f64,
    ) -> bool {
        let n = z.len();
        let gn_small = lm_step(jr, r, more_d, 1e-12, free)
            .is_some_and(|gn| (0..n).all(|i| gn[i].abs() <= (10.0 * self.opts.eps_step).max(1e-10) * z[i].abs()));
        let resolution = 10.0 * self.opts.evaluation_precision.sqrt() * r.norm();
        let first_order = (0..n).all(|i| {
            !free[i] || g[i].abs() <= (self.opts.eps_gradient.sqrt() * cost).max(resolution * jr.column(i).norm())
        });
        first_order || cost <= floor || gn_small
    }

    /// The next point: the full projected LM step if it reduces the cost by Kanzow's factor,
    /// else a line search along it (when it is a descent direction), else the projected
    /// gradient; `None` when none of them reduced the cost.
    fn next_point(
        &mut self,
        dir: &Direction,
        full: State,
        (g, h): (&DVector<f64>, &DMatrix<f64>),
    ) -> Option<(State, StepKind)> {
        if full.cost <= GAMMA * GAMMA * dir.cur.cost {
            return Some((full, StepKind::Lm));
        }
        let descent = dir.slope <= -DESCENT_RHO * dir.d.norm().powf(DESCENT_P);
        let searched = if descent { self.line_search(dir, full) } else { None };
        searched.or_else(|| {
            let (s, alpha) = self.projected_gradient_search(dir.cur, dir.z, g, h, dir.scale)?;
            Some((s, StepKind::ProjectedGradient { alpha }))
        })
    }

    /// The stop rules after an accepted step (6.73–6.76): the cost below its tolerance, or a
    /// negligible step or reduction — convergence where the point is optimal, a stall where it
    /// is not.
    fn stop_rule(
        &self,
        cost: f64,
        cost_tol: f64,
        rel_step: f64,
        reduction: f64,
        optimal: bool,
        pg: f64,
    ) -> Option<Termination> {
        if cost < cost_tol {
            return Some(Termination::Converged { criterion: Criterion::Cost });
        }
        let criterion = if rel_step < self.opts.eps_step {
            Criterion::Step
        } else if reduction < self.opts.eps_reduction {
            Criterion::Reduction
        } else {
            return None;
        };
        Some(if optimal {
            Termination::Converged { criterion }
        } else {
            Termination::Stalled { criterion, projected_gradient: pg }
        })
    }

    /// Variables not held at a bound by the gradient (the others keep δ_i = 0).
    fn free_variables(&self, z: &DVector<f64>, g: &DVector<f64>, scale: &[f64]) -> Vec<bool> {
        (0..z.len())
            .map(|i| {
                let at_lower = z[i] <= self.p.lower[i] / scale[i] && g[i] > 0.0;
                let at_upper = z[i] >= self.p.upper[i] / scale[i] && g[i] < 0.0;
                !(at_lower || at_upper)
            })
            .collect()
    }

    /// max_i |z_i − P(z − g/J)_i|: the projected gradient, relative to the cost (scale free).
    fn projected_gradient(&self, z: &DVector<f64>, g: &DVector<f64>, scale: &[f64], cost: f64) -> f64 {
        let gz = g / cost.max(f64::MIN_POSITIVE);
        let moved = self.project_scaled(&(z - gz), scale);
        (z - moved).amax()
    }

    pub(super) fn project_scaled(&self, z: &DVector<f64>, scale: &[f64]) -> DVector<f64> {
        DVector::from_iterator(
            z.len(),
            (0..z.len()).map(|i| z[i].clamp(self.p.lower[i] / scale[i], self.p.upper[i] / scale[i])),
        )
    }

    /// The report of a run that stopped before its first evaluation counted: at the start, no
    /// cost, no iterations, no uncertainty.
    fn unrun(&mut self, start: &[f64], termination: Termination) -> Report {
        self.report(start.to_vec(), f64::NAN, f64::NAN, f64::NAN, termination, 0, None, None)
    }

    #[allow(clippy::too_many_arguments)]
    fn report(
        &mut self,
        theta: Vec<f64>,
        cost: f64,
        initial: f64,
        pg: f64,
        termination: Termination,
        iterations: usize,
        unc: Option<super::Uncertainty>,
        step_left_se: Option<Vec<f64>>,
    ) -> Report {
        let active_bounds = theta
            .iter()
            .enumerate()
            .filter_map(|(i, t)| {
                if *t <= self.p.lower.get(i).copied().unwrap_or(f64::NEG_INFINITY) {
                    Some((i, false))
                } else if *t >= self.p.upper.get(i).copied().unwrap_or(f64::INFINITY) {
                    Some((i, true))
                } else {
                    None
                }
            })
            .collect();
        Report {
            theta,
            cost,
            initial_cost: initial,
            projected_gradient: pg,
            termination,
            iterations,
            evaluations: self.eval.evaluations,
            failed_evaluations: self.eval.failures,
            history: std::mem::take(&mut self.history),
            active_bounds,
            uncertainty: unc,
            step_left_se,
        }
    }
}

/// The scale s_i of parameter i: its start magnitude, or the bound width if that is zero.
fn parameter_scale(start: f64, lower: f64, upper: f64) -> f64 {
    if start != 0.0 {
        start.abs()
    } else if (upper - lower).is_finite() {
        0.5 * (upper - lower)
    } else {
        1.0
    }
}

/// δ minimising ‖J δ + r‖² + μ δᵀ D δ over the free variables (δ_i = 0 elsewhere), by
/// Householder QR of [J_F; √(μD_F)]; `None` when that matrix is rank deficient (μ = 0 and a
/// Jacobian without full column rank).
fn lm_step(j: &DMatrix<f64>, r: &DVector<f64>, d: &DVector<f64>, mu: f64, free: &[bool]) -> Option<DVector<f64>> {
    let (m, n) = j.shape();
    let cols: Vec<usize> = (0..n).filter(|&i| free[i]).collect();
    let nf = cols.len();
    let mut delta = DVector::zeros(n);
    if nf == 0 {
        return Some(delta);
    }
    let mut a = DMatrix::zeros(m + nf, nf);
    for (c, &i) in cols.iter().enumerate() {
        a.view_mut((0, c), (m, 1)).copy_from(&j.column(i));
        a[(m + c, c)] = (mu * d[i]).sqrt();
    }
    let mut b = DVector::zeros(m + nf);
    b.rows_mut(0, m).copy_from(&(-r));
    let qr = a.qr();
    let qtb = qr.q().transpose() * b;
    let rr = qr.r();
    let rmax = rr.diagonal().amax();
    if rr.diagonal().iter().any(|v| v.abs() <= 1e-14 * rmax) {
        return None;
    }
    let x = rr.solve_upper_triangular(&qtb.rows(0, nf).into_owned())?;
    for (c, &i) in cols.iter().enumerate() {
        delta[i] = x[c];
    }
    x.iter().all(|v| v.is_finite()).then_some(delta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lm_step_with_zero_damping_is_gauss_newton() {
        let j = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 2.0, 1.0, 1.0]);
        let r = DVector::from_vec(vec![1.0, -2.0, 0.5]);
        let step = lm_step(&j, &r, &DVector::from_vec(vec![1.0, 1.0]), 0.0, &[true, true]).unwrap();
        let normal = (j.transpose() * &j).lu().solve(&(-(j.transpose() * &r))).unwrap();
        assert!((step - normal).norm() < 1e-14);
    }
}
