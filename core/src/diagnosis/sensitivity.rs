//! The sensitivity columns of the score tests (DESIGN §9): forward differences of every
//! parameter, baseline θ and candidate ψ, at the baseline fit, in one batch.
//!
//! A beat near the edge of what it can do (an ejection that barely ends, a valve that barely
//! opens) can fail a step away for one parameter. Such a column is retried with the opposite
//! step, in a second batch, then at a tenth of the first step (the swine beat's `m` failed
//! Newton in ejection both ways at √ε·m); one that fails all three is reported with its reasons, for the
//! diagnosis to decide — without the baseline's columns there is no test, a candidate's makes
//! that candidate untestable, not the diagnosis impossible.

use super::DiagnosisError;
use crate::calibration::optim::{EvalFailure, Evaluator};
use nalgebra::DMatrix;

/// Columns at a centre and the outputs there.
pub(super) struct Columns {
    /// ∂outputs/∂parameter, one column per parameter (zero where it failed).
    pub jac: DMatrix<f64>,
    /// The outputs at the centre.
    pub centre: Vec<f64>,
    /// Why a column could not be formed (both steps failed); `None` where it was.
    pub failed: Vec<Option<String>>,
}

/// The columns at `centre`, stepping √precision × `scale` away (towards the inside of `upper`
/// and then, for a failed step, the other way, then a tenth of the first step the first way).
pub(super) fn columns(
    e: &mut dyn Evaluator,
    centre: &[f64],
    upper: &[f64],
    scale: &[f64],
    precision: f64,
) -> Result<Columns, DiagnosisError> {
    let k = centre.len();
    let mut steps: Vec<f64> = (0..k)
        .map(|i| {
            let h = precision.sqrt() * scale[i];
            if centre[i] + h > upper[i] {
                -h
            } else {
                h
            }
        })
        .collect();
    let stepped = |i: usize, h: f64| {
        let mut t = centre.to_vec();
        t[i] += h;
        t
    };
    let mut points = vec![centre.to_vec()];
    points.extend((0..k).map(|i| stepped(i, steps[i])));
    let mut results = e.evaluate(&points).into_iter();
    let base = results.next().expect("the centre").map_err(DiagnosisError::AtBaseline)?;
    let mut outputs: Vec<Result<Vec<f64>, EvalFailure>> = results.collect();
    // A failed column is retried the other way, then at a tenth of its first step (the
    // optimiser's own retries, `calibration::optim::jacobian`).
    for (retry, how) in [(-1.0, "stepping the other way"), (-0.1, "at a tenth of the step")] {
        let failed: Vec<usize> = (0..k).filter(|&i| outputs[i].is_err()).collect();
        if failed.is_empty() {
            break;
        }
        let again = e.evaluate(&failed.iter().map(|&i| stepped(i, retry * steps[i])).collect::<Vec<_>>());
        for (&i, r) in failed.iter().zip(again) {
            steps[i] *= retry;
            let before =
                std::mem::replace(&mut outputs[i], Ok(Vec::new())).err().map(|f| f.to_string()).unwrap_or_default();
            outputs[i] = r.map_err(|now| EvalFailure { kind: now.kind, reason: format!("{before}; {how}: {now}") });
        }
    }
    let mut jac = DMatrix::zeros(base.len(), k);
    let mut failed = vec![None; k];
    for (i, y) in outputs.into_iter().enumerate() {
        match y {
            Ok(y) => y.iter().zip(&base).enumerate().for_each(|(row, (a, b))| jac[(row, i)] = (a - b) / steps[i]),
            Err(why) => failed[i] = Some(why.to_string()),
        }
    }
    Ok(Columns { jac, centre: base, failed })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y = (x₀², x₀ x₁) on x₁ ≤ 1.0000005 (a beat that fails beyond), and nowhere for x₀ ≠ 1
    /// beyond 1e-3 from it.
    fn model(x: &[f64]) -> Result<Vec<f64>, EvalFailure> {
        let fail = |why: &str| Err(EvalFailure { kind: Default::default(), reason: why.into() });
        if x[1] > 1.000_000_5 {
            return fail("ejection had not ended");
        }
        if (x[0] - 1.0).abs() > 1e-3 {
            return fail("valve never opens");
        }
        Ok(vec![x[0] * x[0], x[0] * x[1]])
    }

    #[test]
    fn a_failed_step_is_retried_the_other_way() {
        let mut e = model;
        let c = columns(&mut e, &[1.0, 1.0], &[10.0, 10.0], &[1.0, 1.0], 1e-12).unwrap();
        assert!(c.failed.iter().all(Option::is_none), "{:?}", c.failed);
        // Backward difference of x₀ x₁ in x₁: x₀ = 1, to the step's order.
        assert!((c.jac[(1, 1)] - 1.0).abs() < 1e-6 && (c.jac[(0, 0)] - 2.0).abs() < 1e-5, "{}", c.jac);
    }

    /// x₁ fails a step of 1e-6 either way (beyond 1.0000005 above, below 0.9999995 — as a
    /// Newton that fails near a kink of the beat), not a tenth of it.
    #[test]
    fn a_column_failing_both_ways_is_retried_at_a_tenth_of_the_step() {
        let mut runs = 0;
        let mut e = |x: &[f64]| {
            runs += 1;
            if (x[1] - 1.0).abs() > 5e-7 {
                return Err(EvalFailure { kind: Default::default(), reason: "Newton did not converge".into() });
            }
            Ok(vec![x[0] * x[1], 3.0 * x[1]])
        };
        let c = columns(&mut e, &[1.0, 1.0], &[10.0, 10.0], &[1.0, 1.0], 1e-12).unwrap();
        assert!(c.failed.iter().all(Option::is_none), "{:?}", c.failed);
        assert!((c.jac[(1, 1)] - 3.0).abs() < 1e-6, "{}", c.jac);
        // The centre and two columns, then x₁ the other way and at a tenth: five simulations.
        assert_eq!(runs, 5);
    }

    #[test]
    fn a_column_failing_both_ways_is_reported_not_fatal() {
        let mut e = model;
        // A step of 0.1, and its tenth, leave x₀'s admissible band on either side.
        let c = columns(&mut e, &[1.0, 1.0], &[10.0, 10.0], &[1e5, 1.0], 1e-12).unwrap();
        let why = c.failed[0].as_deref().unwrap();
        assert!(why.contains("valve never opens") && why.contains("the other way") && why.contains("a tenth"), "{why}");
        assert!(c.failed[1].is_none() && c.jac.column(0).iter().all(|&v| v == 0.0));
        assert_eq!(c.centre, vec![1.0, 1.0]);
    }
}
