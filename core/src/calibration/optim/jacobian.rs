//! Forward- or central-difference Jacobians of the model outputs, one batch per Jacobian.
//!
//! The step of parameter i is h_i = ε^{1/2} s_i (forward) or ε^{1/3} s_i (central), with ε the
//! relative accuracy of one evaluation and s_i the parameter's own scale — not one step from
//! the smallest parameter for all, the thesis's (6.66), which perturbs a parameter of size 1e2
//! by 1e−10 when another is 1e−6. A step that would leave the box is taken on the other side.
//! A failed evaluation is retried on the other side, then with a step ten times smaller.

use super::{Differences, EvalFailure, Evaluator, Options, Problem};
use nalgebra::DMatrix;

/// Counts evaluations and failures around an evaluator, and keeps the first reason an
/// evaluation was unavailable (the optimiser stops on it).
pub(crate) struct Counted<'a> {
    pub inner: &'a mut dyn Evaluator,
    pub evaluations: usize,
    pub failures: usize,
    pub unavailable: Option<String>,
}

impl<'a> Counted<'a> {
    pub fn new(inner: &'a mut dyn Evaluator) -> Self {
        Self { inner, evaluations: 0, failures: 0, unavailable: None }
    }

    pub fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        self.evaluations += points.len();
        let mut out = self.inner.evaluate(points);
        assert_eq!(out.len(), points.len(), "an evaluator must answer every point of a batch");
        for r in &mut out {
            if let Ok(v) = r {
                if v.iter().any(|x| !x.is_finite()) {
                    *r = Err(EvalFailure::model("non-finite model output"));
                }
            }
        }
        self.failures += out.iter().filter(|r| r.is_err()).count();
        if self.unavailable.is_none() {
            self.unavailable =
                out.iter().find_map(|r| r.as_ref().err().filter(|f| !f.is_model()).map(|f| f.reason.clone()));
        }
        out
    }
}

/// Step size for parameter i at θ_i, scale s_i.
fn step(theta: f64, scale: f64, opts: &Options) -> f64 {
    let root = match opts.differences {
        Differences::Forward => opts.evaluation_precision.sqrt(),
        Differences::Central => opts.evaluation_precision.cbrt(),
    };
    root * theta.abs().max(scale)
}

/// A planned difference for one column: offsets (as multiples of h) and their weights / h.
struct Stencil {
    h: f64,
    offsets: Vec<f64>,
}

fn stencil(p: &Problem, theta: &[f64], i: usize, h: f64, opts: &Options, flip: bool) -> Stencil {
    let fits = |x: f64| x >= p.lower[i] && x <= p.upper[i];
    let mut h = h;
    match opts.differences {
        Differences::Central if fits(theta[i] + h) && fits(theta[i] - h) && !flip => {
            Stencil { h, offsets: vec![1.0, -1.0] }
        }
        _ => {
            let forward = fits(theta[i] + h);
            if (forward && flip) || (!forward && !flip) {
                h = -h;
            }
            if !fits(theta[i] + h) {
                h = -h;
            }
            Stencil { h, offsets: vec![1.0] }
        }
    }
}

/// Why a difference Jacobian could not be formed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub(crate) enum JacobianError {
    /// The evaluator cannot answer at all (workers gone); the optimiser stops on it.
    #[error("{0}")]
    Unavailable(String),
    /// A column failed on both sides and at a ten times smaller step.
    #[error("Jacobian column of {0} could not be evaluated after retries")]
    Column(String),
}

/// ∂d/∂θ (m × n) at θ with model output `base` there.
pub(crate) fn jacobian(
    eval: &mut Counted,
    p: &Problem,
    theta: &[f64],
    base: &[f64],
    scale: &[f64],
    opts: &Options,
) -> Result<DMatrix<f64>, JacobianError> {
    let n = theta.len();
    let m = base.len();
    let mut jac = DMatrix::zeros(m, n);
    let mut pending: Vec<(usize, f64, bool)> = (0..n).map(|i| (i, step(theta[i], scale[i], opts), false)).collect();
    for attempt in 0..3 {
        if pending.is_empty() {
            break;
        }
        let plans: Vec<(usize, Stencil)> =
            pending.iter().map(|&(i, h, flip)| (i, stencil(p, theta, i, h, opts, flip))).collect();
        let mut points = Vec::new();
        for (i, s) in &plans {
            for o in &s.offsets {
                let mut t = theta.to_vec();
                t[*i] += o * s.h;
                points.push(t);
            }
        }
        let results = eval.evaluate(&points);
        if let Some(reason) = &eval.unavailable {
            // No result to retry around: the optimiser stops on it.
            return Err(JacobianError::Unavailable(reason.clone()));
        }
        let mut next = Vec::new();
        let mut k = 0;
        for (idx, (i, s)) in plans.iter().enumerate() {
            let outs: Vec<_> = results[k..k + s.offsets.len()].iter().collect();
            k += s.offsets.len();
            if outs.iter().any(|r| r.is_err()) {
                let (_, h, _) = pending[idx];
                // Retry: first the other side, then a ten times smaller step.
                next.push(if attempt == 0 { (*i, h, true) } else { (*i, h / 10.0, false) });
                continue;
            }
            for r in 0..m {
                let d = if s.offsets.len() == 2 {
                    (outs[0].as_ref().unwrap()[r] - outs[1].as_ref().unwrap()[r]) / (2.0 * s.h)
                } else {
                    (outs[0].as_ref().unwrap()[r] - base[r]) / s.h
                };
                jac[(r, *i)] = d;
            }
        }
        pending = next;
    }
    match pending.first() {
        None => Ok(jac),
        Some(&(i, _, _)) => Err(JacobianError::Column(p.names[i].clone())),
    }
}
