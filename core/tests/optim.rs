//! The projected LM optimiser: every branch of the algorithm, bounds with independently
//! checked constrained optima, parameter scaling, batching invariance and failure handling.

use lvcal_core::calibration::optim::{
    minimise, Criterion, Differences, EvalFailure, LineSearch, Options, Problem, Report, StepKind, Termination,
};

fn names(n: usize) -> Vec<String> {
    (0..n).map(|i| format!("p{i}")).collect()
}

/// A residual function as a model with zero data and unit weights: J = ½‖r‖².
fn residual_problem(n: usize, m: usize, lower: Vec<f64>, upper: Vec<f64>) -> Problem {
    Problem { names: names(n), lower, upper, data: vec![0.0; m], weights: vec![1.0; m], effective_size: None }
}

fn rosenbrock(t: &[f64]) -> Result<Vec<f64>, EvalFailure> {
    Ok(vec![10.0 * (t[1] - t[0] * t[0]), 1.0 - t[0]])
}

fn has_step(r: &Report, pred: impl Fn(&StepKind) -> bool) -> bool {
    r.history.iter().any(|h| pred(&h.step))
}

fn tight() -> Options {
    Options { eps_cost: 0.0, eps_gradient: 1e-12, eps_step: 1e-12, max_iterations: 200, ..Options::default() }
}

#[test]
fn unbounded_rosenbrock_uses_lm_and_armijo_steps_and_converges() {
    let p = residual_problem(2, 2, vec![f64::NEG_INFINITY; 2], vec![f64::INFINITY; 2]);
    let opts = Options { adaptive_damping: false, mu0: 1e-9, ..tight() };
    let r = minimise(&p, &[-1.2, 1.0], &opts, &mut rosenbrock);
    assert!(r.termination.is_converged(), "{:?}", r.termination);
    assert!((r.theta[0] - 1.0).abs() < 1e-8 && (r.theta[1] - 1.0).abs() < 1e-8, "{:?}", r.theta);
    assert!(has_step(&r, |s| matches!(s, StepKind::Lm)));
    assert!(has_step(&r, |s| matches!(s, StepKind::Armijo { alpha } if *alpha < 1.0)), "{:?}", r.history);
}

#[test]
fn cubic_line_search_branch_converges() {
    let p = residual_problem(2, 2, vec![f64::NEG_INFINITY; 2], vec![f64::INFINITY; 2]);
    let opts = Options { adaptive_damping: false, mu0: 1e-9, line_search: LineSearch::Cubic, ..tight() };
    let r = minimise(&p, &[-1.2, 1.0], &opts, &mut rosenbrock);
    assert!(r.termination.is_converged(), "{:?}", r.termination);
    assert!((r.theta[0] - 1.0).abs() < 1e-8);
    assert!(has_step(&r, |s| matches!(s, StepKind::Cubic { alpha } if *alpha < 1.0)), "{:?}", r.history);
}

#[test]
fn bounded_rosenbrock_reaches_the_constrained_optimum_and_reports_the_active_bound() {
    // x ≤ 0.5: the optimum is (0.5, 0.25), J = ½ (0.5)², with x at its upper bound.
    let p = residual_problem(2, 2, vec![-1.5, -1.0], vec![0.5, 2.0]);
    let r = minimise(&p, &[-1.2, 1.0], &tight(), &mut rosenbrock);
    assert!(r.termination.is_converged(), "{:?}", r.termination);
    assert!((r.theta[0] - 0.5).abs() < 1e-12 && (r.theta[1] - 0.25).abs() < 1e-8, "{:?}", r.theta);
    assert!((r.cost - 0.125).abs() < 1e-10);
    assert_eq!(r.active_bounds, vec![(0, true)]);
    // The bound holds x: no step is left in it (y's has no standard error: two residuals).
    let left = r.step_left_se.expect("a Jacobian at the end");
    assert!(left[0] == 0.0 && left[1].is_nan(), "{left:?}");
}

/// Golden-section minimum of a 1-D function on [a, b] (an independent check).
fn golden(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if f(c) < f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

#[test]
fn bounded_beale_matches_an_independent_reduced_solve() {
    // Beale (MGH 5): optimum (3, 0.5); with x ≤ 2.5 the constrained optimum has x = 2.5 and
    // y minimising the reduced 1-D problem, found here by golden-section search.
    let beale = |t: &[f64]| -> Vec<f64> {
        let (x, y) = (t[0], t[1]);
        vec![1.5 - x * (1.0 - y), 2.25 - x * (1.0 - y * y), 2.625 - x * (1.0 - y * y * y)]
    };
    let p = residual_problem(2, 3, vec![0.0, -1.0], vec![2.5, 1.0]);
    let r = minimise(&p, &[1.0, 1.0], &tight(), &mut |t: &[f64]| Ok(beale(t)));
    let y = golden(|y| beale(&[2.5, y]).iter().map(|v| v * v).sum(), -1.0, 1.0);
    assert!(r.termination.is_converged(), "{:?}", r.termination);
    assert_eq!(r.theta[0], 2.5, "{:?}", r.termination);
    assert!((r.theta[1] - y).abs() < 1e-7, "{} vs {y}", r.theta[1]);
    assert_eq!(r.active_bounds, vec![(0, true)]);
    // KKT: the cost would fall if x could exceed its bound.
    let cost = |x: f64| beale(&[x, r.theta[1]]).iter().map(|v| v * v).sum::<f64>();
    assert!(cost(2.5 + 1e-6) < cost(2.5));
}

#[test]
fn bounded_exponential_fit_with_lower_bound_active() {
    // y = b1 (1 − e^{−b2 x}) on exact data from b = (10, 0.3), with b1 ≥ 12 imposed.
    let x: Vec<f64> = (1..=12).map(f64::from).collect();
    let model = |b: &[f64]| -> Vec<f64> { x.iter().map(|x| b[0] * (1.0 - (-b[1] * x).exp())).collect() };
    let data = model(&[10.0, 0.3]);
    let p = Problem {
        names: names(2),
        lower: vec![12.0, 0.01],
        upper: vec![100.0, 5.0],
        data: data.clone(),
        weights: vec![1.0; 12],
        effective_size: None,
    };
    let r = minimise(&p, &[20.0, 1.0], &tight(), &mut |b: &[f64]| Ok(model(b)));
    let b2 = golden(|b2| model(&[12.0, b2]).iter().zip(&data).map(|(a, d)| (a - d).powi(2)).sum(), 0.01, 5.0);
    assert!(r.termination.is_converged(), "{:?}", r.termination);
    assert_eq!(r.theta[0], 12.0);
    assert!((r.theta[1] - b2).abs() < 1e-7 * b2, "{} vs {b2}", r.theta[1]);
    assert_eq!(r.active_bounds, vec![(0, false)]);
}

#[test]
fn non_descent_projected_direction_falls_back_to_projected_gradient() {
    // J = ½ (θ − c)ᵀ H (θ − c), H = [[1, .9], [.9, 1]], c = (−1, 1), box θ ≥ 0. From
    // (0.05, 0.5) the projected GN direction (−0.05, 0.5) has gᵀd > 0 (g = (0.6, 0.445)), so
    // only the projected gradient works.
    let l = [[1.0, 0.9], [0.0, (1.0f64 - 0.81).sqrt()]];
    let res = move |t: &[f64]| -> Result<Vec<f64>, EvalFailure> {
        let (a, b) = (t[0] + 1.0, t[1] - 1.0);
        Ok(vec![l[0][0] * a + l[0][1] * b, l[1][1] * b])
    };
    let p = residual_problem(2, 2, vec![0.0, 0.0], vec![10.0, 10.0]);
    let opts = Options { mu0: 1e-12, adaptive_damping: false, ..tight() };
    let r = minimise(&p, &[0.05, 0.5], &opts, &mut { res });
    assert!(matches!(r.history[0].step, StepKind::ProjectedGradient { .. }), "{:?}", r.history[0]);
    // Constrained optimum: θ₀ = 0 active, θ₁ = 1 − 0.9 = 0.1 (minimise over θ₁ with θ₀ = 0).
    assert!(r.termination.is_converged(), "{:?}", r.termination);
    assert!(r.theta[0] == 0.0 && (r.theta[1] - 0.1).abs() < 1e-8, "{:?} {:?}", r.theta, r.termination);
}

#[test]
fn parameters_eight_orders_apart_are_recovered() {
    // d = a x + b·1e8 x² with a ≈ 1e2 and b ≈ 1e−6 (like T_max and R0).
    let x: Vec<f64> = (0..20).map(|i| 0.05 * f64::from(i)).collect();
    let model =
        |t: &[f64]| -> Vec<f64> { x.iter().map(|x| t[0] * x + t[1] * 1e8 * x * x + (t[0] * t[1] * x).sin()).collect() };
    let truth = [136.9, 3.2e-6];
    let data = model(&truth);
    let p = Problem {
        names: names(2),
        lower: vec![1.0, 1e-8],
        upper: vec![1e3, 1e-4],
        data: data.clone(),
        weights: Problem::relative_weights(&data),
        effective_size: None,
    };
    for start in [[0.7 * truth[0], 1.3 * truth[1]], [1.3 * truth[0], 0.7 * truth[1]]] {
        let r = minimise(&p, &start, &tight(), &mut |t: &[f64]| Ok(model(t)));
        assert!(r.termination.is_converged(), "{:?}", r.termination);
        for i in 0..2 {
            assert!(((r.theta[i] - truth[i]) / truth[i]).abs() < 1e-8, "{:?}", r.theta);
        }
    }
}

#[test]
fn trial_batch_size_changes_evaluations_not_results() {
    let p = residual_problem(2, 2, vec![f64::NEG_INFINITY; 2], vec![f64::INFINITY; 2]);
    let run = |b: usize| {
        minimise(
            &p,
            &[-1.2, 1.0],
            &Options { adaptive_damping: false, mu0: 1e-9, trial_batch: b, ..tight() },
            &mut rosenbrock,
        )
    };
    let (one, four) = (run(1), run(4));
    assert_eq!(one.theta, four.theta);
    assert_eq!(one.history.len(), four.history.len());
    assert!(four.evaluations > one.evaluations);
}

#[test]
fn central_differences_converge_too() {
    let p = residual_problem(2, 2, vec![f64::NEG_INFINITY; 2], vec![f64::INFINITY; 2]);
    let r = minimise(&p, &[-1.2, 1.0], &Options { differences: Differences::Central, ..tight() }, &mut rosenbrock);
    assert!(r.termination.is_converged());
    assert!((r.theta[0] - 1.0).abs() < 1e-8);
}

#[test]
fn failed_trials_are_rejected_and_the_search_shortens() {
    // The model cannot be evaluated for x > 0.3 (a simulation that does not converge).
    let p = residual_problem(2, 2, vec![f64::NEG_INFINITY; 2], vec![f64::INFINITY; 2]);
    let mut eval = |t: &[f64]| if t[0] > 0.3 { Err(EvalFailure::model("diverged")) } else { rosenbrock(t) };
    let r = minimise(&p, &[-1.2, 1.0], &tight(), &mut eval);
    assert!(r.failed_evaluations > 0);
    assert!(r.theta[0] <= 0.3, "{:?}", r.theta);
    // Progress right up to the failure region (J = 0.245 is the best there), from J₀ = 12.1.
    assert!(r.cost < 0.26, "{} {:?} {:?}", r.cost, r.termination, r.theta);
}

/// An unavailable evaluation is not a result: the run stops at once with
/// [`Termination::Unavailable`], where a model failure in the same place is only a rejected
/// trial.
#[test]
fn an_unavailable_evaluation_stops_the_run_where_a_model_failure_does_not() {
    let p = residual_problem(2, 2, vec![f64::NEG_INFINITY; 2], vec![f64::INFINITY; 2]);
    for unavailable in [false, true] {
        let mut calls = 0;
        let mut eval = |t: &[f64]| {
            calls += 1;
            match (calls > 5, unavailable) {
                (true, true) => Err(EvalFailure::unavailable("no worker")),
                (true, false) if calls % 2 == 0 => Err(EvalFailure::model("diverged")),
                _ => rosenbrock(t),
            }
        };
        let r = minimise(&p, &[-1.2, 1.0], &tight(), &mut eval);
        if unavailable {
            assert_eq!(r.termination, Termination::Unavailable { reason: "no worker".into() });
            assert!(r.evaluations <= 8, "stopped without wasting evaluations: {}", r.evaluations);
        } else {
            assert!(!matches!(r.termination, Termination::Unavailable { .. }), "{:?}", r.termination);
            assert!(r.iterations > 1);
        }
    }
}

#[test]
fn failed_jacobian_points_are_retried_on_the_other_side_then_smaller() {
    // Evaluations fail in a thin band just above θ₀ = 0.5: the forward point fails, the
    // backward one (first retry) or a smaller step (second retry) succeeds.
    let above = |t: f64| t > 0.5 && t < 0.500_001;
    let near = |t: f64| (t - 0.5).abs() > 2e-9 && (t - 0.5).abs() < 1e-6;
    for band in [&above as &dyn Fn(f64) -> bool, &near] {
        let p = residual_problem(2, 2, vec![f64::NEG_INFINITY; 2], vec![f64::INFINITY; 2]);
        let mut eval = |t: &[f64]| -> Result<Vec<f64>, EvalFailure> {
            if band(t[0]) {
                Err(EvalFailure::model("band"))
            } else {
                Ok(vec![t[0] - 2.0, 3.0 * (t[1] - 1.0)])
            }
        };
        let r = minimise(&p, &[0.5, 0.0], &tight(), &mut eval);
        assert!(r.failed_evaluations >= 1, "the band was hit");
        assert!(r.termination.is_converged(), "{:?}", r.termination);
        assert!((r.theta[0] - 2.0).abs() < 1e-9);
    }
}

#[test]
fn stop_rules_and_failures_are_reported_as_such() {
    let free = residual_problem(2, 2, vec![f64::NEG_INFINITY; 2], vec![f64::INFINITY; 2]);
    // (6.73) cost
    let r = minimise(&free, &[-1.2, 1.0], &Options { eps_cost: 1e-6, ..Options::default() }, &mut rosenbrock);
    assert_eq!(r.termination, Termination::Converged { criterion: Criterion::Cost });
    // (6.75) step
    let r = minimise(
        &free,
        &[-1.2, 1.0],
        &Options { eps_cost: 0.0, eps_gradient: 0.0, eps_step: 1e-6, ..Options::default() },
        &mut rosenbrock,
    );
    assert!(
        matches!(r.termination, Termination::Converged { criterion: Criterion::Step | Criterion::Cost }),
        "{:?}",
        r.termination
    );
    // (6.74) gradient, on a non-zero-residual problem
    let three = residual_problem(2, 3, vec![f64::NEG_INFINITY; 2], vec![f64::INFINITY; 2]);
    let r = minimise(
        &three,
        &[-1.2, 1.0],
        &Options { eps_cost: 0.0, eps_gradient: 1e-6, eps_step: 0.0, ..Options::default() },
        &mut |t: &[f64]| Ok(vec![10.0 * (t[1] - t[0] * t[0]), 1.0 - t[0], 0.5]),
    );
    assert_eq!(r.termination, Termination::Converged { criterion: Criterion::Gradient });
    // relative cost reduction, on a problem whose optimum has a non-zero cost (valid as
    // convergence because the projected gradient is below √ε₂ there)
    let r = minimise(
        &three,
        &[-1.2, 1.0],
        &Options {
            eps_cost: 0.0,
            eps_gradient: 1e-6,
            eps_step: 0.0,
            eps_reduction: 1e-6,
            max_iterations: 500,
            ..Options::default()
        },
        &mut |t: &[f64]| Ok(vec![10.0 * (t[1] - t[0] * t[0]), 1.0 - t[0], 0.5]),
    );
    assert_eq!(r.termination, Termination::Converged { criterion: Criterion::Reduction });
    assert!((r.theta[0] - 1.0).abs() < 1e-3);
    // (6.76) iterations
    let r = minimise(&free, &[-1.2, 1.0], &Options { max_iterations: 2, ..tight() }, &mut rosenbrock);
    assert_eq!(r.termination, Termination::MaxIterations);
    assert!(!r.termination.is_converged());
    // A kink at the start: every trial increases the cost, the gradient is not small.
    let one = residual_problem(1, 1, vec![-1.0], vec![1.0]);
    let r = minimise(&one, &[0.0], &tight(), &mut |t: &[f64]| Ok(vec![1.0 + 10.0 * t[0].abs()]));
    assert_eq!(r.termination, Termination::NoProgress);
    // The start cannot be evaluated.
    let r = minimise(&free, &[0.0, 0.0], &tight(), &mut |_: &[f64]| Err(EvalFailure::model("no")));
    assert!(matches!(r.termination, Termination::EvaluationFailed { .. }));
    // Invalid input.
    let r = minimise(&one, &[2.0], &tight(), &mut |t: &[f64]| Ok(t.to_vec()));
    assert!(
        matches!(&r.termination, Termination::DidNotRun { reason } if reason.contains("outside")),
        "{:?}",
        r.termination
    );
}

#[test]
fn stalling_is_not_reported_as_convergence() {
    // A cost with a staircase: steps stay tiny while the gradient is large.
    let p = residual_problem(1, 1, vec![f64::NEG_INFINITY], vec![f64::INFINITY]);
    let opts = Options { eps_step: 1e-3, eps_cost: 0.0, eps_gradient: 1e-12, ..Options::default() };
    let r = minimise(&p, &[5.0], &opts, &mut |t: &[f64]| Ok(vec![t[0] + 0.02 * (1e3 * t[0]).sin()]));
    assert!(!r.termination.is_converged(), "{:?}", r.termination);
}

#[test]
fn the_step_left_is_the_distance_to_the_least_squares_solution_in_standard_errors() {
    // A linear model A t against data d: its solution and standard errors in closed form, so
    // the Gauss–Newton step a run leaves is known wherever it stops.
    use nalgebra::{DMatrix, DVector};
    let a = DMatrix::from_row_slice(5, 2, &[1.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0, 3.0, 1.0, 4.0]);
    let d = DVector::from_vec(vec![1.1, 2.9, 5.2, 6.8, 9.1]);
    let p = Problem { data: d.as_slice().to_vec(), ..residual_problem(2, 5, vec![-10.0; 2], vec![10.0; 2]) };
    let model = |t: &[f64]| Ok((&a * DVector::from_column_slice(t)).as_slice().to_vec());
    let ata_inv = (a.transpose() * &a).try_inverse().unwrap();
    let solution = &ata_inv * a.transpose() * &d;
    let cut_short = Options { max_iterations: 1, mu0: 1e3, ..tight() };
    for (opts, stopped_short) in [(cut_short, true), (tight(), false)] {
        let r = minimise(&p, &[0.0, 0.0], &opts, &mut |t: &[f64]| model(t));
        let theta = DVector::from_column_slice(&r.theta);
        let rss = (&a * &theta - &d).norm_squared();
        let left = r.step_left_se.expect("a Jacobian at the end");
        for i in 0..2 {
            let se = (rss / 3.0 * ata_inv[(i, i)]).sqrt();
            let expected = (solution[i] - theta[i]) / se;
            assert!((left[i] - expected).abs() <= 1e-5 * expected.abs().max(1.0), "{i}: {left:?} against {expected}");
        }
        assert_eq!(left.iter().any(|v| v.abs() > 0.1), stopped_short, "{left:?} ({:?})", r.termination);
    }
}
