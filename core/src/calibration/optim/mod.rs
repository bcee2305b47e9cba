//! Bounded weighted nonlinear least squares by the projected Levenberg–Marquardt method of
//! Kanzow, Yamashita & Fukushima (2004), as in thesis chapter 6, with its faults fixed.
//!
//! The optimiser never calls a model directly: it hands batches of parameter vectors to an
//! [`Evaluator`] (in-process, or a pool of remote workers) and receives model outputs in the
//! same order. A batch's size comes from the options, never from the evaluator, so the result
//! is the same however many workers answer it.
//!
//! Cost (6.13): J(θ) = ½ Σ_j w_j (d_j(θ) − d̂_j)², weights w = ω_k W_k folded per datum.
//!
//! Entry point: [`minimise`].
//!
//! ```
//! use lvcal_core::calibration::optim::{minimise, EvalFailure, Options, Problem};
//! // Fit y = a·exp(b·x) to exact data from a = 2, b = −0.5, with b held in [−1, 0].
//! let x = [0.0f64, 1.0, 2.0, 3.0];
//! let data: Vec<f64> = x.iter().map(|x| 2.0 * (-0.5 * x).exp()).collect();
//! let problem = Problem {
//!     names: vec!["a".into(), "b".into()],
//!     lower: vec![0.0, -1.0],
//!     upper: vec![10.0, 0.0],
//!     weights: Problem::relative_weights(&data),
//!     data,
//!     effective_size: None,
//! };
//! let mut model =
//!     |t: &[f64]| -> Result<Vec<f64>, EvalFailure> { Ok(x.iter().map(|x| t[0] * (t[1] * x).exp()).collect()) };
//! let report = minimise(&problem, &[1.0, -0.1], &Options::default(), &mut model);
//! assert!(report.termination.is_converged());
//! assert!((report.theta[0] - 2.0).abs() < 1e-4 && (report.theta[1] + 0.5).abs() < 1e-4, "{:?}", report.theta);
//! ```

mod jacobian;
mod lm;
mod search;
mod side_by_side;
mod uncertainty;

pub use lm::minimise;
pub use side_by_side::{minimise_side_by_side, Fit};
pub use uncertainty::{Combination, Uncertainty};

use crate::error::Invalid;
use serde::{Deserialize, Serialize};

/// Why one model evaluation produced no values.
///
/// Two kinds that must never be confused: a [`FailureKind::Model`] failure is a *result* —
/// the simulation failed for these parameters, the optimiser rejects the trial or retries the
/// Jacobian column, and a log may replay it; a [`FailureKind::Unavailable`] evaluation has no
/// result at all (no worker, a deadline, a transport error) — the optimiser stops, and nothing
/// of it is logged as an answer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct EvalFailure {
    /// Which kind.
    #[serde(default)]
    pub kind: FailureKind,
    /// Human-readable reason.
    pub reason: String,
}

/// The kind of an [`EvalFailure`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// The model failed for these parameters: a result.
    #[default]
    Model,
    /// The evaluation could not be carried out: not a result.
    Unavailable,
}

impl EvalFailure {
    /// The model failed for these parameters.
    pub fn model(reason: impl Into<String>) -> Self {
        Self { kind: FailureKind::Model, reason: reason.into() }
    }

    /// The evaluation could not be carried out.
    pub fn unavailable(reason: impl Into<String>) -> Self {
        Self { kind: FailureKind::Unavailable, reason: reason.into() }
    }

    /// True for a model failure (a result).
    pub fn is_model(&self) -> bool {
        self.kind == FailureKind::Model
    }
}

impl std::fmt::Display for EvalFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.kind {
            FailureKind::Model => write!(f, "{}", self.reason),
            FailureKind::Unavailable => write!(f, "unavailable: {}", self.reason),
        }
    }
}

/// Evaluates the model at a batch of parameter vectors.
pub trait Evaluator {
    /// One result per point, in the order given. Each output has the data's length.
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>>;

    /// Called after every accepted iteration (for checkpoints and progress); nothing by default.
    fn iteration_done(&mut self, _iteration: &Iteration) {}
}

/// Any `FnMut(&[f64]) -> Result<Vec<f64>, EvalFailure>` is a sequential evaluator.
impl<F: FnMut(&[f64]) -> Result<Vec<f64>, EvalFailure>> Evaluator for F {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        points.iter().map(|p| self(p)).collect()
    }
}

/// A bounded weighted least-squares problem.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Problem {
    /// Parameter names (for reports).
    pub names: Vec<String>,
    /// Lower bounds (−∞ allowed).
    pub lower: Vec<f64>,
    /// Upper bounds (+∞ allowed).
    pub upper: Vec<f64>,
    /// Measured data d̂.
    pub data: Vec<f64>,
    /// Weights w_j ≥ 0 (default 1/d̂², (6.13)).
    pub weights: Vec<f64>,
    /// The number of independent data the vector carries, where its samples are serially
    /// correlated (an AR(1) noise of coefficient φ: n (1 − φ)/(1 + φ)); `None`: every datum is
    /// independent. The uncertainty's residual degrees of freedom count these, not the samples,
    /// so s² and the standard errors keep their size on correlated noise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effective_size: Option<f64>,
}

impl Problem {
    /// An unbounded problem with unit weights.
    pub fn unbounded(names: Vec<String>, data: Vec<f64>) -> Self {
        let n = names.len();
        let m = data.len();
        Self {
            names,
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            data,
            weights: vec![1.0; m],
            effective_size: None,
        }
    }

    /// Relative weights 1/d̂² (6.13); data equal to zero get weight 1.
    pub fn relative_weights(data: &[f64]) -> Vec<f64> {
        data.iter().map(|d| if *d != 0.0 { 1.0 / (d * d) } else { 1.0 }).collect()
    }

    /// Checks dimensions, bounds and the start point, naming what is wrong.
    pub fn validate(&self, start: &[f64]) -> Result<(), Invalid> {
        let n = self.names.len();
        if start.len() != n || self.lower.len() != n || self.upper.len() != n {
            return Err(Invalid::new(
                "start",
                format!(
                    "{} names, {} start values, {} lower, {} upper bounds: must agree",
                    n,
                    start.len(),
                    self.lower.len(),
                    self.upper.len()
                ),
            ));
        }
        if self.weights.len() != self.data.len() {
            return Err(Invalid::new(
                "weights",
                format!("{} weights for {} data", self.weights.len(), self.data.len()),
            ));
        }
        if let Some(j) = self.weights.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(Invalid::new(
                format!("weights[{j}]"),
                format!("= {}: must be finite and non-negative", self.weights[j]),
            ));
        }
        if let Some(j) = self.data.iter().position(|d| !d.is_finite()) {
            return Err(Invalid::new(format!("data[{j}]"), "not finite"));
        }
        if !self.weights.is_empty() && self.weights.iter().all(|w| *w == 0.0) {
            return Err(Invalid::new(
                "weights",
                "every weight is 0 (relative weights 1/d̂² of data beyond ≈ 1e154 underflow): \
                 the cost would be 0 whatever the parameters",
            ));
        }
        for i in 0..n {
            check_bounds(start[i], self.lower[i], self.upper[i], false).map_err(|e| e.within(&self.names[i]))?;
        }
        Ok(())
    }

    /// Projection onto the box (6.40).
    pub fn project(&self, theta: &[f64]) -> Vec<f64> {
        theta.iter().enumerate().map(|(i, t)| t.clamp(self.lower[i], self.upper[i])).collect()
    }
}

/// The one check of a parameter's box and start: lower < upper (both finite where `finite`,
/// else ±∞ allowed) and a finite start inside. The error names `lower` or `start`.
pub fn check_bounds(start: f64, lower: f64, upper: f64, finite: bool) -> Result<(), Invalid> {
    let finite_ok = !finite || (lower.is_finite() && upper.is_finite());
    if !(finite_ok && lower < upper) {
        let need = if finite { "finite with lower < upper" } else { "lower < upper" };
        return Err(Invalid::new("lower", format!("bounds [{lower}, {upper}] must be {need}")));
    }
    if !(start.is_finite() && start >= lower && start <= upper) {
        return Err(Invalid::new("start", format!("{start} lies outside [{lower}, {upper}]")));
    }
    Ok(())
}

/// The line search used when the projected LM step is not accepted outright.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LineSearch {
    /// Armijo backtracking α = α₀ δᵗ (6.54–6.56).
    Armijo,
    /// Cubic interpolation of J along the step (6.46–6.52).
    Cubic,
}

/// Finite-difference scheme of the Jacobian.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Differences {
    /// m evaluations, error O(h).
    Forward,
    /// 2m evaluations, error O(h²).
    Central,
}

/// Settings of the projected LM method; defaults are the thesis's (7.3) where it has them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Options {
    /// μ₀ of the damping μ_k = μ₀ J(θ_k) (6.61).
    pub mu0: f64,
    /// Scale μ_k by a factor that shrinks after good steps and grows after poor ones (gain
    /// ratio), so damping does not stall on problems whose optimal cost is not small.
    pub adaptive_damping: bool,
    /// Line search after a rejected LM step.
    pub line_search: LineSearch,
    /// Maximum line-search or projected-gradient trials per iteration (t_max).
    pub t_max: usize,
    /// Armijo α₀ and δ of (6.54), σ of (6.56)/(6.60).
    pub armijo_alpha0: f64,
    /// Backtracking factor δ ∈ (0, 1) of (6.54).
    pub armijo_delta: f64,
    /// Sufficient-decrease constant σ.
    pub armijo_sigma: f64,
    /// Smallest accepted line-search step α (smaller: fall back to projected gradient).
    pub min_step: f64,
    /// ε₁ of (6.73): stop when J(θ) < ε₁, or when J is below the cost of residuals at the
    /// rounding level, ½ Σ w (10³ ε max(|d̂|, |d(θ₀)|))² (ε = `evaluation_precision`).
    pub eps_cost: f64,
    /// ε₂ of (6.74), applied to the projected gradient in scaled parameters:
    /// stop when max_i |θ̃_i − P(θ̃ − ∇J̃)_i| < ε₂ (1 + J).
    pub eps_gradient: f64,
    /// ε₃ of (6.75): stop when ‖δθ̃‖ / ‖θ̃‖ < ε₃ (scaled parameters).
    pub eps_step: f64,
    /// Also stop when the relative cost reduction of an accepted step is below this.
    pub eps_reduction: f64,
    /// k_max of (6.76).
    pub max_iterations: usize,
    /// Jacobian scheme.
    pub differences: Differences,
    /// Relative accuracy of one model output (1e-15 for closed forms; the forward solver's
    /// tolerance for simulations). The difference step is √ε (forward) or ∛ε (central) times
    /// the parameter's scale, per parameter — not the thesis's ε·min|θ| for all (6.66).
    pub evaluation_precision: f64,
    /// Line-search trials handed to the evaluator at once (a job setting; ≥ 1).
    pub trial_batch: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            mu0: 1e-2,
            adaptive_damping: true,
            line_search: LineSearch::Armijo,
            t_max: 10,
            armijo_alpha0: 1.0,
            armijo_delta: 0.5,
            armijo_sigma: 1e-4,
            min_step: 1e-3,
            eps_cost: 1e-6,
            eps_gradient: 1e-6,
            eps_step: 1e-5,
            eps_reduction: 0.0,
            max_iterations: 50,
            differences: Differences::Forward,
            evaluation_precision: 1e-15,
            trial_batch: 1,
        }
    }
}

impl Options {
    /// Checks ranges, naming the field.
    pub fn validate(&self) -> Result<(), Invalid> {
        let check = |name: &str, v: f64, ok: bool, need: &str| {
            if ok {
                Ok(())
            } else {
                Err(Invalid::new(name, format!("= {v}: {need}")))
            }
        };
        let pos = |name: &str, v: f64| check(name, v, v.is_finite() && v > 0.0, "must be positive");
        let nonneg = |name: &str, v: f64| check(name, v, v.is_finite() && v >= 0.0, "must be non-negative");
        let unit = |name: &str, v: f64| check(name, v, v > 0.0 && v < 1.0, "must lie in (0, 1)");
        pos("mu0", self.mu0)?;
        pos("armijo_alpha0", self.armijo_alpha0)?;
        unit("armijo_delta", self.armijo_delta)?;
        unit("armijo_sigma", self.armijo_sigma)?;
        unit("min_step", self.min_step)?;
        nonneg("eps_cost", self.eps_cost)?;
        nonneg("eps_gradient", self.eps_gradient)?;
        nonneg("eps_step", self.eps_step)?;
        nonneg("eps_reduction", self.eps_reduction)?;
        unit("evaluation_precision", self.evaluation_precision)?;
        if self.t_max == 0 {
            return Err(Invalid::new("t_max", "= 0: must be at least 1"));
        }
        if self.trial_batch == 0 {
            return Err(Invalid::new("trial_batch", "= 0: must be at least 1"));
        }
        Ok(())
    }
}

/// The stopping criterion that ended a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// J < ε₁ (6.73), or residuals at rounding level.
    Cost,
    /// Projected gradient below ε₂ (6.74).
    Gradient,
    /// Relative step below ε₃ (6.75).
    Step,
    /// Relative cost reduction below `eps_reduction`.
    Reduction,
    /// No trial reduced the cost and the projected gradient is small: optimal to rounding.
    NoFurtherDecrease,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Termination {
    /// A stopping criterion was met.
    Converged { criterion: Criterion },
    /// k_max iterations without convergence.
    MaxIterations,
    /// Neither the LM step, the line search nor the projected gradient reduced the cost.
    NoProgress,
    /// Steps became negligible while the projected gradient was still large: not a solution.
    Stalled { criterion: Criterion, projected_gradient: f64 },
    /// The model could not be evaluated where it had to be (start point, or every Jacobian
    /// retry of a column).
    EvaluationFailed { reason: String },
    /// An evaluation could not be carried out at all (no worker answered, say): the run
    /// stopped where it was; a resumed run continues from its log.
    Unavailable { reason: String },
    /// The problem or options are invalid.
    DidNotRun { reason: String },
}

impl Termination {
    /// True only when a convergence criterion was met.
    pub fn is_converged(&self) -> bool {
        matches!(self, Termination::Converged { .. })
    }

    /// Short name for reports.
    pub fn brief(&self) -> String {
        match self {
            Termination::Converged { criterion } => format!("converged ({criterion:?})").to_lowercase(),
            Termination::MaxIterations => "maximum iterations".into(),
            Termination::NoProgress => "no progress".into(),
            Termination::Stalled { criterion, projected_gradient } => {
                format!("stalled ({criterion:?} criterion met with projected gradient {projected_gradient:.1e})")
                    .to_lowercase()
            }
            Termination::EvaluationFailed { reason } => format!("evaluation failed: {reason}"),
            Termination::Unavailable { reason } => format!("evaluations unavailable: {reason}"),
            Termination::DidNotRun { reason } => format!("did not run: {reason}"),
        }
    }
}

/// How an iteration's new point was found.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum StepKind {
    /// The projected LM step, accepted outright.
    Lm,
    /// Armijo backtracking along the projected LM direction, step α.
    Armijo { alpha: f64 },
    /// Cubic line search along the projected LM direction, step α.
    Cubic { alpha: f64 },
    /// Projected gradient (6.59–6.60), step α.
    ProjectedGradient { alpha: f64 },
}

/// One iteration of the history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Iteration {
    /// Iteration number k (1-based).
    pub k: usize,
    /// Parameters after the iteration.
    pub theta: Vec<f64>,
    /// Cost after the iteration.
    pub cost: f64,
    /// Damping μ_k used.
    pub mu: f64,
    /// How the step was found.
    pub step: StepKind,
    /// Evaluations so far.
    pub evaluations: usize,
}

/// Everything a run reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Report {
    /// Final parameters.
    pub theta: Vec<f64>,
    /// Final cost J.
    pub cost: f64,
    /// Initial cost.
    pub initial_cost: f64,
    /// Final projected-gradient norm (max norm, scaled parameters).
    pub projected_gradient: f64,
    /// Why it stopped.
    pub termination: Termination,
    /// Iterations done.
    pub iterations: usize,
    /// Model evaluations requested (each Jacobian column counts).
    pub evaluations: usize,
    /// Evaluations that failed (rejected trials, retried Jacobian columns).
    pub failed_evaluations: usize,
    /// Per-iteration record.
    pub history: Vec<Iteration>,
    /// Parameters at a bound at the end: (index, true for the upper bound).
    pub active_bounds: Vec<(usize, bool)>,
    /// Uncertainty at the solution (absent if the Jacobian there could not be formed).
    pub uncertainty: Option<Uncertainty>,
    /// The Gauss–Newton step left at the end, per parameter in its standard error (0 for one a
    /// bound holds): ≈ 0 at a solution, the size of a stall otherwise (absent with no uncertainty).
    #[serde(default)]
    pub step_left_se: Option<Vec<f64>>,
}
