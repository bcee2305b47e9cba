//! Where an extended fit starts. From the baseline's solution (θ̂, ψ₀) the extension's optimum
//! can lie far along a narrow valley — a 25 ms activation delay moves T_max and the compliance
//! by a quarter each — and LM from there may meet its stop rule first. The sensitivity columns
//! of the score batch already give the Gauss–Newton step of the extended model,
//! δ = [A B]⁺ e (the one-step estimator), so its points at a few fractions of δ, clamped to the
//! bounds, are evaluated in one batch beside the baseline and the fit starts at the best.
//!
//! A baseline can also have absorbed the effect into θ — driven a parameter onto its bound, or
//! into a basin of its own that a ridge parts from the extension's optimum (a hidden relaxation
//! rate of 12.9 /s: the baseline's resistance on its lower bound and its compliance halved, the
//! extended fit from there stalled at 12.74 /s with a lack of fit of 5.7, where RSS along the
//! straight line to the truth rises threefold before it falls). So the same batch holds a
//! coarse profile over ψ at the job's own start θ₀ — the one point known not to have absorbed
//! anything: ψ₀ + f δ_ψ for each of [`PROFILE`], θ held at θ₀.

use nalgebra::{DMatrix, DVector};

/// The fractions of the Gauss–Newton step tried.
pub const FRACTIONS: [f64; 2] = [1.0, 0.5];

/// The fractions of the Gauss–Newton step's ψ part on the profile at θ₀.
pub const PROFILE: [f64; 4] = [0.5, 0.75, 1.0, 1.5];

/// The Gauss–Newton step δ = [A B]⁺ e of the model whose parameters are the columns `cols` of
/// the weighted Jacobian `jac` (rows already scaled by √W), in the parameters' units; `None`
/// where it cannot be formed.
fn gauss_newton_step(jac: &DMatrix<f64>, cols: &[usize], e: &DVector<f64>) -> Option<Vec<f64>> {
    let m = jac.select_columns(cols);
    // Column scaling makes the rank decision independent of the parameters' units.
    let norms: Vec<f64> = m.column_iter().map(|c| c.norm().max(f64::MIN_POSITIVE)).collect();
    let scaled = DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] / norms[j]);
    let svd = scaled.svd(true, true);
    let tol = 1e-10 * svd.singular_values.max();
    let step = svd.solve(e, tol).ok()?;
    Some(step.iter().zip(&norms).map(|(s, n)| s / n).collect())
}

/// `from` with each of `cols` moved by `f` times its part of `step`, clamped to the bounds.
fn moved(from: &[f64], cols: &[usize], step: &[f64], f: f64, (lower, upper): (&[f64], &[f64])) -> Vec<f64> {
    let mut x = from.to_vec();
    for (j, &c) in cols.iter().enumerate() {
        x[c] = (x[c] + f * step[j]).clamp(lower[c], upper[c]);
    }
    x
}

/// The one-step points of the extended model whose parameters are the columns `cols` of the
/// weighted Jacobian `jac`, from `centre` with weighted residual `e`: `centre + f δ` in
/// `cols`, clamped to `[lower, upper]`, for each of [`FRACTIONS`].
pub fn one_step_points(
    jac: &DMatrix<f64>,
    cols: &[usize],
    e: &DVector<f64>,
    centre: &[f64],
    lower: &[f64],
    upper: &[f64],
) -> Vec<Vec<f64>> {
    let Some(step) = gauss_newton_step(jac, cols, e) else {
        return Vec::new();
    };
    FRACTIONS.iter().map(|&f| moved(centre, cols, &step, f, (lower, upper))).collect()
}

/// The profile over ψ — the last `k` of `cols` — at `anchor`: `anchor` with ψ moved by
/// `f δ_ψ` of the same Gauss–Newton step, clamped to `[lower, upper]`, for each of [`PROFILE`].
pub fn profile_points(
    jac: &DMatrix<f64>,
    (cols, k): (&[usize], usize),
    e: &DVector<f64>,
    anchor: &[f64],
    lower: &[f64],
    upper: &[f64],
) -> Vec<Vec<f64>> {
    let Some(step) = gauss_newton_step(jac, cols, e) else {
        return Vec::new();
    };
    let psi = cols.len() - k;
    PROFILE.iter().map(|&f| moved(anchor, &cols[psi..], &step[psi..], f, (lower, upper))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a linear model the one-step point is the least-squares solution, the profile holds θ at
    /// the anchor and moves ψ by fractions of its part, and a bound clamps both.
    #[test]
    fn on_a_linear_model_the_full_step_is_the_least_squares_solution_and_the_profile_its_psi() {
        let n = 20;
        let t: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        // Columns in very different units: y = θ₀ + 1e-6 θ₁ t + 1e3 ψ t².
        let jac = DMatrix::from_fn(n, 3, |i, j| [1.0, 1e-6 * t[i], 1e3 * t[i] * t[i]][j]);
        let truth = [2.0, 3e6, 4e-3];
        let centre = [1.0, 1e6, 0.0];
        let e = DVector::from_fn(n, |i, _| (0..3).map(|j| jac[(i, j)] * (truth[j] - centre[j])).sum::<f64>());
        let wide = ([-1e9; 3], [1e9; 3]);
        let anchor = [1.5, 2e6, 0.0];
        let points = one_step_points(&jac, &[0, 1, 2], &e, &centre, &wide.0, &wide.1);
        let profile = profile_points(&jac, (&[0, 1, 2], 1), &e, &anchor, &wide.0, &wide.1);
        for j in 0..3 {
            assert!((points[0][j] - truth[j]).abs() < 1e-8 * truth[j].abs(), "{:?}", points[0]);
            assert!((points[1][j] - 0.5 * (truth[j] + centre[j])).abs() < 1e-8 * truth[j].abs());
        }
        // The profile: θ at the anchor, ψ at ψ₀ + f δ_ψ (δ_ψ = truth − ψ₀ on a linear model).
        assert_eq!(profile.len(), PROFILE.len());
        for (point, f) in profile.iter().zip(PROFILE) {
            assert_eq!(point[..2], anchor[..2]);
            assert!((point[2] - f * truth[2]).abs() < 1e-8 * truth[2], "{point:?}");
        }
        let bounds = ([0.0, 0.0, 0.0], [1e9, 1e9, 1e-3]);
        let capped = one_step_points(&jac, &[0, 2], &e, &centre, &bounds.0, &bounds.1);
        assert_eq!(capped[0][2], 1e-3);
        assert_eq!(capped[0][1], centre[1], "a column not in the model stays at the centre");
        let capped = profile_points(&jac, (&[0, 2], 1), &e, &anchor, &bounds.0, &bounds.1);
        assert!(capped.iter().all(|p| p[2] <= 1e-3 && p[1] == anchor[1]), "the profile is clamped too");
    }
}
