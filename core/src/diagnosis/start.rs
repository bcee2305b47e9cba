//! Where an extended fit starts. From the baseline's solution (θ̂, ψ₀) the extension's optimum
//! can lie far along a narrow valley — a 25 ms activation delay moves T_max and the compliance
//! by a quarter each — and LM from there may meet its stop rule first. The sensitivity columns
//! of the score batch already give the Gauss–Newton step of the extended model,
//! δ = [A B]⁺ e (the one-step estimator), so its points at a few fractions of δ, clamped to the
//! bounds, are evaluated in one batch beside the baseline and the fit starts at the best.

use nalgebra::{DMatrix, DVector};

/// The fractions of the Gauss–Newton step tried.
pub const FRACTIONS: [f64; 2] = [1.0, 0.5];

/// The one-step points of the extended model whose parameters are the columns `cols` of the
/// weighted Jacobian `jac` (rows already scaled by √w), from `centre` with weighted residual
/// `e`: `centre + f δ` in `cols`, clamped to `[lower, upper]`, for each of [`FRACTIONS`].
pub fn one_step_points(
    jac: &DMatrix<f64>,
    cols: &[usize],
    e: &DVector<f64>,
    centre: &[f64],
    lower: &[f64],
    upper: &[f64],
) -> Vec<Vec<f64>> {
    let m = jac.select_columns(cols);
    // Column scaling makes the rank decision independent of the parameters' units.
    let norms: Vec<f64> = m.column_iter().map(|c| c.norm().max(f64::MIN_POSITIVE)).collect();
    let scaled = DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] / norms[j]);
    let svd = scaled.svd(true, true);
    let tol = 1e-10 * svd.singular_values.max();
    let Ok(step) = svd.solve(e, tol) else {
        return Vec::new();
    };
    FRACTIONS
        .iter()
        .map(|f| {
            let mut x = centre.to_vec();
            for (j, &c) in cols.iter().enumerate() {
                x[c] = (centre[c] + f * step[j] / norms[j]).clamp(lower[c], upper[c]);
            }
            x
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a linear model the one-step point is the least-squares solution, and a bound clamps it.
    #[test]
    fn on_a_linear_model_the_full_step_is_the_least_squares_solution() {
        let n = 20;
        let t: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        // Columns in very different units: y = θ₀ + 1e-6 θ₁ t + 1e3 ψ t².
        let jac = DMatrix::from_fn(n, 3, |i, j| [1.0, 1e-6 * t[i], 1e3 * t[i] * t[i]][j]);
        let truth = [2.0, 3e6, 4e-3];
        let centre = [1.0, 1e6, 0.0];
        let e = DVector::from_fn(n, |i, _| (0..3).map(|j| jac[(i, j)] * (truth[j] - centre[j])).sum::<f64>());
        let wide = ([-1e9; 3], [1e9; 3]);
        let points = one_step_points(&jac, &[0, 1, 2], &e, &centre, &wide.0, &wide.1);
        for j in 0..3 {
            assert!((points[0][j] - truth[j]).abs() < 1e-8 * truth[j].abs(), "{:?}", points[0]);
            assert!((points[1][j] - 0.5 * (truth[j] + centre[j])).abs() < 1e-8 * truth[j].abs());
        }
        let capped = one_step_points(&jac, &[0, 2], &e, &centre, &[0.0, 0.0, 0.0], &[1e9, 1e9, 1e-3]);
        assert_eq!(capped[0][2], 1e-3);
        assert_eq!(capped[0][1], centre[1], "a column not in the model stays at the centre");
    }
}
