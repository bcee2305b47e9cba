//! The score (Rao, Lagrange-multiplier) test of a nested extension at the baseline fit
//! (DESIGN §9). With A = √W J_θ the baseline's weighted sensitivity columns, B = √W J_ψ the
//! extension's, and e = √W r the weighted residual, the extension's columns are first
//! projected off everything refitting θ could absorb, B̃ = (I − A A⁺) B, and then
//! S = (B̃ᵀ e)ᵀ (B̃ᵀ B̃)⁺ (B̃ᵀ e) / s² ≈ χ²(rank B̃) under the baseline. One Jacobian's extra
//! columns rank every candidate; no extended model is fitted.

use super::statistics::{chi2_at_bound_sf, chi2_sf};
use nalgebra::{DMatrix, DVector};

/// A score test's outcome.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Score {
    pub statistic: f64,
    /// Degrees of freedom: the rank of the projected columns.
    pub dof: usize,
    pub p_value: f64,
}

/// B projected off the column space of A (both weighted).
pub fn project_off(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    if a.ncols() == 0 {
        return b.clone();
    }
    let svd = a.clone().svd(true, false);
    let u = svd.u.expect("requested");
    let smax = svd.singular_values.max();
    let keep: Vec<usize> = (0..svd.singular_values.len()).filter(|&i| svd.singular_values[i] > 1e-12 * smax).collect();
    let u = u.select_columns(&keep);
    b - &u * (u.transpose() * b)
}

/// Where ψ₀ lies in ψ's range: inside, or on a bound — an inertance or a stiffness of zero,
/// which ψ can only leave upward.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Inside,
    AtLower,
    AtUpper,
}

impl Side {
    /// Where `neutral` lies in `(lower, upper)`.
    pub fn of(neutral: f64, (lower, upper): (f64, f64)) -> Self {
        if neutral <= lower {
            Side::AtLower
        } else if neutral >= upper {
            Side::AtUpper
        } else {
            Side::Inside
        }
    }
}

/// The score test of the (weighted) extension columns `b` against the baseline columns `a`,
/// weighted residual `e` and residual variance `s2`, for ψ₀ at `side`. One column at a bound is
/// tested one-sided, in the cone ψ can move in: a score that points out of the range (the
/// residual asks for a negative inertance) has statistic 0 and p = 1; one that points in has
/// the boundary law ½χ²₀ + ½χ²₁ (Self & Liang 1987). Several columns with one at a bound are
/// tested two-sided, which is conservative (no cause of the catalogue has them).
pub fn score(a: &DMatrix<f64>, b: &DMatrix<f64>, e: &DVector<f64>, s2: f64, side: Side) -> Score {
    let two_sided = score_two_sided(a, b, e, s2);
    if b.ncols() != 1 || side == Side::Inside || two_sided.dof == 0 {
        return two_sided;
    }
    // The least-squares step of ψ from ψ₀ has the sign of b̃ᵀe.
    let inward = project_off(a, b).column(0).dot(e);
    let inward = if side == Side::AtLower { inward > 0.0 } else { inward < 0.0 };
    let statistic = if inward { two_sided.statistic } else { 0.0 };
    Score { statistic, dof: 1, p_value: chi2_at_bound_sf(statistic) }
}

/// The two-sided score test: χ²(rank B̃).
fn score_two_sided(a: &DMatrix<f64>, b: &DMatrix<f64>, e: &DVector<f64>, s2: f64) -> Score {
    let bt = project_off(a, b);
    let g = bt.transpose() * &bt;
    let q = bt.transpose() * e;
    let svd = g.svd(true, true);
    // Rank relative to the columns before projection: what refitting θ absorbs is gone.
    let before = b.column_iter().map(|c| c.norm_squared()).fold(0.0, f64::max);
    let tol = 1e-10 * before.max(f64::MIN_POSITIVE);
    let dof = svd.singular_values.iter().filter(|s| **s > tol).count();
    let statistic = match svd.pseudo_inverse(tol) {
        Ok(ginv) if dof > 0 => (q.transpose() * ginv * &q)[(0, 0)] / s2,
        _ => 0.0,
    };
    Score { statistic, dof, p_value: if dof > 0 { chi2_sf(statistic, dof as f64) } else { 1.0 } }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            // Sum of 12 uniforms − 6: near-normal, unit variance.
            (0..12)
                .map(|_| {
                    s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    (s >> 11) as f64 / (1u64 << 53) as f64
                })
                .sum::<f64>()
                - 6.0
        }
    }

    /// Linear model y = Aθ + Bψ + ε fitted with θ only: under ψ = 0 the statistic averages its
    /// degrees of freedom; a ψ of a few standard errors makes it large. For one column it is the
    /// closed form (b̃ᵀe)² / (b̃ᵀb̃ s²).
    #[test]
    fn the_score_is_chi_square_under_the_null_and_large_under_the_alternative() {
        let n = 80;
        let t: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        let a = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { t[i] });
        // Neither column lies in A's span: a parabola and a bump.
        let b = DMatrix::from_fn(n, 2, |i, j| if j == 0 { t[i] * t[i] } else { (-(t[i] - 0.7).powi(2) * 50.0).exp() });
        let fit = |y: &DVector<f64>| {
            let theta = a.clone().svd(true, true).solve(y, 1e-12).unwrap();
            y - &a * theta
        };
        let mut draw = lcg(11);
        let (mut sum, runs) = (0.0, 400);
        for _ in 0..runs {
            let y = DVector::from_fn(n, |i, _| 1.0 + 2.0 * t[i] + draw());
            sum += score(&a, &b, &fit(&y), 1.0, Side::Inside).statistic;
        }
        assert!((sum / runs as f64 - 2.0).abs() < 0.3, "mean {}", sum / runs as f64);
        let y = DVector::from_fn(n, |i, _| 1.0 + 2.0 * t[i] + 30.0 * t[i] * t[i] + draw());
        let s = score(&a, &b, &fit(&y), 1.0, Side::Inside);
        assert!(s.dof == 2 && s.p_value < 1e-6, "{s:?}");
        let one = b.columns(0, 1).into_owned();
        let e = fit(&y);
        let bt = project_off(&a, &one);
        let closed = bt.column(0).dot(&e).powi(2) / bt.column(0).norm_squared();
        assert!((score(&a, &one, &e, 1.0, Side::Inside).statistic - closed).abs() < 1e-9 * closed);
        // A column inside A's span has nothing left to test.
        assert_eq!(score(&a, &a.columns(1, 1).into_owned(), &e, 1.0, Side::Inside).dof, 0);
    }

    /// ψ₀ on its lower bound (y = Aθ + bψ + ε, ψ ≥ 0): under ψ = 0 about half the draws point
    /// out of the range and give p = 1, and the test rejects at its size (400 draws, the
    /// binomial 99.9 % range of 5 %: [6, 34]); an effect inside the range gets half the
    /// two-sided p-value, one outside it p = 1. Seed and sizes fixed before the first run.
    #[test]
    fn a_neutral_value_on_a_bound_is_tested_one_sided() {
        let n = 80;
        let t: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        let a = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { t[i] });
        let b = DMatrix::from_fn(n, 1, |i, _| t[i] * t[i]);
        let fit = |y: &DVector<f64>| y - &a * a.clone().svd(true, true).solve(y, 1e-12).unwrap();
        let mut draw = lcg(13);
        let (mut outward, mut rejected) = (0, 0);
        for _ in 0..400 {
            let y = DVector::from_fn(n, |i, _| 1.0 + 2.0 * t[i] + draw());
            let s = score(&a, &b, &fit(&y), 1.0, Side::AtLower);
            outward += usize::from(s.statistic == 0.0 && s.p_value == 1.0);
            rejected += usize::from(s.p_value <= 0.05);
        }
        assert!((160..=240).contains(&outward), "{outward} of 400 pointed out of the range");
        assert!((6..=34).contains(&rejected), "{rejected} of 400 rejected at 0.05");
        let noise: Vec<f64> = (0..n).map(|_| draw()).collect();
        for (effect, side) in [(4.0, Side::AtLower), (-4.0, Side::AtUpper)] {
            let y = DVector::from_fn(n, |i, _| 1.0 + 2.0 * t[i] + effect * t[i] * t[i] + noise[i]);
            let (one, two) = (score(&a, &b, &fit(&y), 1.0, side), score(&a, &b, &fit(&y), 1.0, Side::Inside));
            assert!((one.p_value - 0.5 * two.p_value).abs() < 1e-15 && two.p_value < 0.1, "{one:?} {two:?}");
            let away = if side == Side::AtLower { Side::AtUpper } else { Side::AtLower };
            assert_eq!(score(&a, &b, &fit(&y), 1.0, away).p_value, 1.0);
        }
    }
}
