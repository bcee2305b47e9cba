//! Newton's method with load stepping and step cutting for a [`Problem`].
//!
//! The [`Solver`] owns what is reused across solves on one discretisation: the block pattern
//! and the symbolic LU. Every Newton iteration assembles R and K (5.19–5.21), refactorises
//! values only and solves K Δu = −R. A step that does not converge is halved (up to
//! `max_cuts` times) from the last converged state; if that fails the solve returns
//! [`SolveError::NotConverged`] — never a panic.

use crate::assembly::Pattern;
use crate::linear::{LinearError, SparseLu};
use crate::statics::Problem;
use faer::Par;
use serde::{Deserialize, Serialize};

/// Newton and load-stepping settings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NewtonSettings {
    /// Iterations allowed per load step.
    pub max_iterations: usize,
    /// Converged when ‖R‖ ≤ rtol · max(‖R₀‖, ‖f_ext‖) (‖R₀‖: first residual of the step).
    pub rtol: f64,
    /// Also converged when the Newton update is this small: ‖Δu‖ ≤ xtol · ‖u‖ (the residual
    /// can stall at its rounding floor, ≈ machine ε × the internal-force scale).
    pub xtol: f64,
    /// Halvings of a failing load increment before giving up.
    pub max_cuts: usize,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self { max_iterations: 30, rtol: 1e-10, xtol: 1e-11, max_cuts: 10 }
    }
}

/// Why a solve stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// Newton did not converge even with the smallest allowed increment.
    #[error("Newton did not converge at load factor {load_factor:.6} (last converged {last_converged:.6}, residual {residual:.3e} after {iterations} iterations)")]
    NotConverged { load_factor: f64, last_converged: f64, residual: f64, iterations: usize },
    /// The linear solver failed.
    #[error(transparent)]
    Linear(#[from] LinearError),
}

/// Converged state at one requested load factor.
#[derive(Clone, Debug)]
pub struct LoadStep {
    /// Load factor λ.
    pub load_factor: f64,
    /// Displacement coefficients (3 per particle).
    pub u: Vec<f64>,
    /// Newton iterations spent reaching it from the previous requested step.
    pub iterations: usize,
    /// Final residual norm.
    pub residual: f64,
}

/// Reusable solver state for one discretisation.
#[derive(Debug)]
pub struct Solver {
    pattern: Pattern,
    lu: SparseLu,
    values: Vec<f64>,
    /// Settings.
    pub settings: NewtonSettings,
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl Solver {
    /// Pattern and symbolic factorisation for the problem's discretisation.
    pub fn new(problem: &Problem, settings: NewtonSettings, par: Par) -> Result<Self, SolveError> {
        let pattern = Pattern::new(&problem.disc);
        let lu = SparseLu::new(pattern.csc.clone(), par)?;
        Ok(Self { pattern, lu, values: Vec::new(), settings })
    }

    /// The assembly pattern.
    pub fn pattern(&self) -> &Pattern {
        &self.pattern
    }

    /// Residual at (u, λ).
    pub fn residual(&self, problem: &Problem, u: &[f64], lambda: f64) -> Vec<f64> {
        self.pattern.residual(&problem.disc, &problem.point_terms(u, lambda, false))
    }

    /// Tangent values (on `self.pattern().csc`) at (u, λ).
    pub fn tangent(&mut self, problem: &Problem, u: &[f64], lambda: f64) -> &[f64] {
        let terms = problem.point_terms(u, lambda, true);
        self.pattern.tangent(&problem.disc, &terms, &mut self.values);
        &self.values
    }

    /// Solves from u = 0 through the requested load factors (ascending), returning the
    /// converged state at each.
    pub fn solve(&mut self, problem: &Problem, load_factors: &[f64]) -> Result<Vec<LoadStep>, SolveError> {
        let mut u = vec![0.0; problem.disc.dofs()];
        let mut lambda = 0.0;
        // Last converged (λ, u) before the current one, for the secant predictor.
        let mut previous: Option<(f64, Vec<f64>)> = None;
        let mut out = Vec::with_capacity(load_factors.len());
        for &target in load_factors {
            let mut iterations = 0;
            let mut increment = target - lambda;
            let mut cuts = 0;
            let residual = loop {
                let trial = if (target - lambda).abs() <= increment.abs() { target } else { lambda + increment };
                // Secant predictor: extrapolate the last two converged states to λ_trial.
                let mut v = match &previous {
                    Some((l0, u0)) if lambda != *l0 => {
                        let s = (trial - lambda) / (lambda - l0);
                        u.iter().zip(u0).map(|(a, b)| a + s * (a - b)).collect()
                    }
                    _ => u.clone(),
                };
                match self.newton(problem, &mut v, trial) {
                    Ok((its, res)) => {
                        iterations += its;
                        previous = Some((lambda, std::mem::replace(&mut u, v)));
                        lambda = trial;
                        if trial == target {
                            break res;
                        }
                    }
                    Err((its, res)) => {
                        iterations += its;
                        cuts += 1;
                        if cuts > self.settings.max_cuts {
                            return Err(SolveError::NotConverged {
                                load_factor: trial,
                                last_converged: lambda,
                                residual: res,
                                iterations,
                            });
                        }
                        increment *= 0.5;
                    }
                }
            };
            out.push(LoadStep { load_factor: target, u: u.clone(), iterations, residual });
        }
        Ok(out)
    }

    /// Newton iterations at fixed λ; Ok((iterations, ‖R‖)) or Err((iterations, ‖R‖)).
    fn newton(&mut self, problem: &Problem, u: &mut [f64], lambda: f64) -> Result<(usize, f64), (usize, f64)> {
        let external = norm(&self.residual(problem, &vec![0.0; u.len()], lambda));
        let mut reference = external;
        for it in 0..=self.settings.max_iterations {
            // One pass over the points gives both R and the per-point tangents.
            let terms = problem.point_terms(u, lambda, true);
            let r = self.pattern.residual(&problem.disc, &terms);
            let rn = norm(&r);
            if it == 0 {
                reference = reference.max(rn);
            }
            if !rn.is_finite() {
                return Err((it, rn));
            }
            if rn <= self.settings.rtol * reference || rn == 0.0 {
                return Ok((it, rn));
            }
            if it == self.settings.max_iterations {
                return Err((it, rn));
            }
            self.pattern.tangent(&problem.disc, &terms, &mut self.values);
            let mut du: Vec<f64> = r.iter().map(|x| -x).collect();
            if self.lu.factor(&self.values).and_then(|_| self.lu.solve(&mut du)).is_err() {
                return Err((it, rn));
            }
            for (ui, d) in u.iter_mut().zip(&du) {
                *ui += d;
            }
            if norm(&du) <= self.settings.xtol * norm(u) {
                return Ok((it + 1, rn));
            }
        }
        unreachable!("the loop returns at max_iterations")
    }
}
