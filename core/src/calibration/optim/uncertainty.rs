//! Uncertainty at the solution from the weighted Jacobian J_r = √W ∂d/∂θ:
//! covariance s²(J_rᵀJ_r)⁻¹ with s² = 2J/(m − n) — m the data's effective number where their
//! noise is serially correlated ([`super::Problem::effective_size`]) — standard errors, Student-t 95 % intervals,
//! correlations, and the parameter combinations the data do not determine.
//!
//! Identifiability is judged on the correlation-scaled information matrix
//! Ĥ = S⁻¹ J_rᵀJ_r S⁻¹ (S = diag(√H_ii)), whose eigenvalues are scale free: an eigenvalue below
//! `rcond × λ_max` is a direction the data cannot resolve, reported by its eigenvector. The
//! optimiser sets rcond from the Jacobian's accuracy: a forward difference with relative
//! output accuracy ε has relative error ≈ √ε, which blurs eigenvalues below ≈ ε λ_max, so
//! rcond = 10³ ε. A parameter loading on such a direction by more than 0.1 has no standard
//! error (∞); one loading less takes the direction's least variance, 1/(rcond λ_max), into its
//! covariance — what the data leave unresolved is not dropped from the parameters it touches.
//! (Dropping it, the coverage bench's inertance at seed 2317 came out 4.9 standard errors off:
//! its loading 0.069 on the compliance–resistance direction, relative eigenvalue 8.5·10⁻⁶,
//! makes its standard error 3.7 times the one the other directions alone give.)
//!
//! Practical identifiability: in relative units (δθ_i/θ_i) the covariance s²(J_relᵀJ_rel)⁻¹
//! has principal directions; one whose standard deviation exceeds 1 (±100 %) is a
//! combination of parameters the data determine no better than its own size — reported as
//! poorly determined, with the combination.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// A linear combination of parameters (in correlation-scaled units) the data do not constrain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Combination {
    /// λ / λ_max of the direction.
    pub relative_eigenvalue: f64,
    /// (parameter name, coefficient) for coefficients above 0.1 in magnitude.
    pub terms: Vec<(String, f64)>,
}

/// Uncertainty summary at a solution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Uncertainty {
    /// Residual variance s² = 2J/(m − n) (NaN when m ≤ n).
    pub residual_variance: f64,
    /// Degrees of freedom m − n (0 when m ≤ n).
    pub dof: usize,
    /// Covariance matrix (row-major n × n).
    pub covariance: Vec<Vec<f64>>,
    /// Standard errors √Cov_ii (∞ for parameters in a non-identifiable direction).
    pub std_errors: Vec<f64>,
    /// 95 % confidence intervals θ ± t₀.₉₇₅(dof) se.
    pub ci95: Vec<(f64, f64)>,
    /// Correlation matrix.
    pub correlation: Vec<Vec<f64>>,
    /// Directions the data do not determine (structurally: no information).
    pub unidentifiable: Vec<Combination>,
    /// Relative-parameter combinations determined no better than ±100 % (with `relative_eigenvalue`
    /// holding that combination's relative standard deviation).
    pub poorly_determined: Vec<Combination>,
}

/// Uncertainty at θ from the weighted Jacobian (m × n), cost J, the data's effective number
/// (`None`: m) and the identifiability threshold `rcond`.
pub fn uncertainty(
    names: &[String],
    theta: &[f64],
    jr: &DMatrix<f64>,
    cost: f64,
    effective_size: Option<f64>,
    rcond: f64,
) -> Option<Uncertainty> {
    let (m, n) = jr.shape();
    if n == 0 || m == 0 {
        return None;
    }
    // With no more data than parameters the residual variance is undefined (NaN, so standard
    // errors are too), but which directions the data cannot resolve is still known.
    let m_eff = effective_size.map_or(m, |e| e.clamp(0.0, m as f64).floor() as usize);
    let dof = m_eff.saturating_sub(n);
    let s2 = if dof > 0 { 2.0 * cost / dof as f64 } else { f64::NAN };
    let h = jr.transpose() * jr;
    // A parameter the data do not see at all (a zero column) keeps scale 1, so its zero row and
    // column of Ĥ give a zero eigenvalue rather than 0/0.
    let scale = DVector::from_iterator(n, (0..n).map(|i| if h[(i, i)] > 0.0 { h[(i, i)].sqrt() } else { 1.0 }));
    let hs = DMatrix::from_fn(n, n, |i, j| h[(i, j)] / (scale[i] * scale[j]));
    let eig = hs.clone().symmetric_eigen();
    let lmax = eig.eigenvalues.max().max(f64::MIN_POSITIVE);
    let mut unidentifiable = Vec::new();
    let mut inv = DMatrix::zeros(n, n);
    let mut weak = vec![false; n];
    for k in 0..n {
        let l = eig.eigenvalues[k];
        let v = eig.eigenvectors.column(k);
        if l < rcond * lmax {
            let terms = (0..n).filter(|&i| v[i].abs() > 0.1).map(|i| (names[i].clone(), v[i])).collect();
            for i in 0..n {
                weak[i] |= v[i].abs() > 0.1;
            }
            unidentifiable.push(Combination { relative_eigenvalue: l / lmax, terms });
            // Its variance is at least 1/(rcond λ_max): a parameter that loads on it below the
            // 0.1 that makes it undetermined takes that share, not none.
            inv += (v * v.transpose()) / (rcond * lmax);
        } else {
            inv += (v * v.transpose()) / l;
        }
    }
    let cov = DMatrix::from_fn(n, n, |i, j| s2 * inv[(i, j)] / (scale[i] * scale[j]));
    // (NaN.max(0.0) is 0.0: an undefined variance must stay NaN, not become a zero error.)
    let se: Vec<f64> = (0..n)
        .map(|i| match cov[(i, i)] {
            _ if weak[i] => f64::INFINITY,
            c if c.is_nan() => f64::NAN,
            c => c.max(0.0).sqrt(),
        })
        .collect();
    let t = if dof > 0 {
        StudentsT::new(0.0, 1.0, dof as f64).map_or(f64::NAN, |d| d.inverse_cdf(0.975))
    } else {
        f64::NAN
    };
    let ci95 = (0..n).map(|i| (theta[i] - t * se[i], theta[i] + t * se[i])).collect();
    let correlation = (0..n)
        .map(|i| (0..n).map(|j| cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt().max(f64::MIN_POSITIVE)).collect())
        .collect();
    let covariance = (0..n).map(|i| (0..n).map(|j| cov[(i, j)]).collect()).collect();
    let rel = DMatrix::from_fn(n, n, |i, j| cov[(i, j)] / (theta[i] * theta[j]).abs().max(f64::MIN_POSITIVE));
    let rel_eig = rel.symmetric_eigen();
    let poorly_determined = (0..n)
        .filter(|&k| dof > 0 && rel_eig.eigenvalues[k] > 1.0 && !weak.iter().all(|w| *w))
        .map(|k| {
            let v = rel_eig.eigenvectors.column(k);
            let terms = (0..n).filter(|&i| v[i].abs() > 0.1).map(|i| (names[i].clone(), v[i])).collect();
            Combination { relative_eigenvalue: rel_eig.eigenvalues[k].sqrt(), terms }
        })
        .collect();
    Some(Uncertainty {
        residual_variance: s2,
        dof,
        covariance,
        std_errors: se,
        ci95,
        correlation,
        unidentifiable,
        poorly_determined,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_fit_matches_the_closed_form() {
        // y = a + b x on x = 0..4 with residuals ±0.1: cov = s² (XᵀX)⁻¹.
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let r = [0.1, -0.1, 0.0, -0.1, 0.1];
        let jr = DMatrix::from_fn(5, 2, |i, j| if j == 0 { 1.0 } else { x[i] });
        let cost = 0.5 * r.iter().map(|v| v * v).sum::<f64>();
        let u = uncertainty(&["a".into(), "b".into()], &[1.0, 2.0], &jr, cost, None, 1e-12).unwrap();
        let s2: f64 = 0.04 / 3.0;
        // (XᵀX)⁻¹ = [[30, −10], [−10, 5]] / 50
        assert!((u.std_errors[0] - (s2 * 30.0 / 50.0).sqrt()).abs() < 1e-14);
        assert!((u.std_errors[1] - (s2 * 5.0 / 50.0).sqrt()).abs() < 1e-14);
        assert!((u.correlation[0][1] + 10.0 / (30.0f64 * 5.0).sqrt()).abs() < 1e-12);
        // t_{0.975}(3) = 3.182446305...
        assert!(((u.ci95[1].1 - 2.0) / u.std_errors[1] - 3.182446305284263).abs() < 1e-9);
        assert!(u.unidentifiable.is_empty());
        assert!(u.poorly_determined.is_empty());
    }

    #[test]
    fn a_weakly_informed_parameter_is_poorly_determined() {
        // d = a x + 1e-3 b x²: b barely influences the data; relative se of b ≫ 1.
        let jr = DMatrix::from_fn(6, 2, |i, j| if j == 0 { i as f64 } else { 1e-3 * (i * i) as f64 });
        let u = uncertainty(&["a".into(), "b".into()], &[1.0, 1.0], &jr, 0.5, None, 1e-12).unwrap();
        assert!(u.unidentifiable.is_empty());
        assert_eq!(u.poorly_determined.len(), 1);
        assert!(u.poorly_determined[0].terms.iter().any(|(n, _)| n == "b"));
    }

    #[test]
    fn more_parameters_than_data_still_reports_the_unresolved_directions() {
        let jr = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 0.5, -1.0, 1.0, 3.0]);
        let u = uncertainty(&["a".into(), "b".into(), "c".into()], &[1.0; 3], &jr, 0.1, None, 1e-12).unwrap();
        assert_eq!(u.dof, 0);
        assert!(u.residual_variance.is_nan());
        assert_eq!(u.unidentifiable.len(), 1);
        assert!(u.std_errors.iter().all(|s| s.is_nan() || s.is_infinite()), "{:?}", u.std_errors);
    }

    #[test]
    fn a_parameter_the_data_do_not_see_is_unidentifiable() {
        let jr = DMatrix::from_fn(5, 2, |i, j| if j == 0 { i as f64 + 1.0 } else { 0.0 });
        let u = uncertainty(&["a".into(), "b".into()], &[1.0, 1.0], &jr, 0.1, None, 1e-12).unwrap();
        assert_eq!(u.unidentifiable.len(), 1);
        let terms = &u.unidentifiable[0].terms;
        assert!(terms.len() == 1 && terms[0].0 == "b" && (terms[0].1.abs() - 1.0).abs() < 1e-12, "{terms:?}");
        assert!(u.std_errors[0].is_finite() && u.std_errors[1].is_infinite(), "{:?}", u.std_errors);
    }

    /// A direction just below the resolution (relative eigenvalue rcond/1.2) that a parameter
    /// loads on below 0.1: its standard error takes that direction's share, so it lies between
    /// the full inverse's and 1/√1.2 of it — where dropping the direction gave less than half.
    #[test]
    fn a_small_loading_on_an_unresolved_direction_keeps_its_variance() {
        let m = 40;
        let t = |i: usize| i as f64 / (m - 1) as f64;
        let (f1, f2, f3) = (|x: f64| (3.0 * x).sin() + 1.0, |x: f64| x * x, |x: f64| (5.0 * x).cos());
        let jr = DMatrix::from_fn(m, 3, |i, j| match j {
            0 => f1(t(i)),
            1 => f2(t(i)),
            _ => f2(t(i)) + 2e-3 * f3(t(i)) + 0.02 * f1(t(i)),
        });
        let names: Vec<String> = ["a", "b", "c"].map(String::from).to_vec();
        let cost = 0.5 * (m - 3) as f64;
        let full = (jr.transpose() * &jr).try_inverse().unwrap();
        let at = |rcond: f64| uncertainty(&names, &[1.0; 3], &jr, cost, None, rcond).unwrap();
        let resolved = at(1e-12);
        assert!(resolved.unidentifiable.is_empty());
        assert!((resolved.std_errors[0] - full[(0, 0)].sqrt()).abs() < 1e-9 * full[(0, 0)].sqrt());
        // The relative eigenvalue of the weak direction, then an rcond just above it.
        let h = jr.transpose() * &jr;
        let s = DVector::from_iterator(3, (0..3).map(|i| h[(i, i)].sqrt()));
        let hs = DMatrix::from_fn(3, 3, |i, j| h[(i, j)] / (s[i] * s[j]));
        let e = hs.symmetric_eigen();
        let (k, lmin) = e.eigenvalues.argmin();
        let relative = lmin / e.eigenvalues.max();
        let loading = e.eigenvectors[(0, k)].abs();
        assert!((0.01..0.1).contains(&loading), "a's loading {loading}");
        let u = at(1.2 * relative);
        assert_eq!(u.unidentifiable.len(), 1);
        let se = u.std_errors[0];
        assert!(se.is_finite() && u.std_errors[1].is_infinite() && u.std_errors[2].is_infinite(), "{:?}", u.std_errors);
        let exact = full[(0, 0)].sqrt();
        assert!(se <= exact * (1.0 + 1e-9) && se >= exact / 1.2f64.sqrt(), "{se} against {exact}");
        // Without the share: the strong directions alone.
        let strong: f64 = (0..3).filter(|&j| j != k).map(|j| e.eigenvectors[(0, j)].powi(2) / e.eigenvalues[j]).sum();
        assert!(strong.sqrt() / s[0] < 0.5 * exact, "{} against {exact}", strong.sqrt() / s[0]);
    }

    #[test]
    fn a_sum_only_determined_pair_is_flagged_with_its_combination() {
        // d = (a + b) x: only a + b is determined; a − b is not.
        let jr = DMatrix::from_fn(4, 2, |i, _| (i + 1) as f64);
        let u = uncertainty(&["a".into(), "b".into()], &[1.0, 1.0], &jr, 0.1, None, 1e-12).unwrap();
        assert_eq!(u.unidentifiable.len(), 1);
        let terms = &u.unidentifiable[0].terms;
        assert_eq!(terms.len(), 2);
        assert!((terms[0].1 + terms[1].1).abs() < 1e-8, "a − b direction: {terms:?}");
        assert!(u.std_errors.iter().all(|s| s.is_infinite()));
    }
}
