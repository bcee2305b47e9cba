//! The tests of the diagnosis: tail probabilities of χ² and F, the Wald–Wolfowitz runs test on
//! residual signs, Holm's step-down correction for a family of tests, and the χ² mixture of a
//! parameter tested at its bound (DESIGN §9). Nothing here is exotic; it is collected so every
//! test of the diagnosis reads its p-value the same way.

use statrs::distribution::{ChiSquared, ContinuousCDF, FisherSnedecor, Normal};

/// P(χ²_k > x).
pub fn chi2_sf(x: f64, k: f64) -> f64 {
    if !(x.is_finite() && k > 0.0) {
        return if x == f64::INFINITY { 0.0 } else { f64::NAN };
    }
    ChiSquared::new(k).map_or(f64::NAN, |d| d.sf(x.max(0.0)))
}

/// P(F_{d1,d2} > x).
pub fn f_sf(x: f64, d1: f64, d2: f64) -> f64 {
    if !(x.is_finite() && d1 > 0.0 && d2 > 0.0) {
        return if x == f64::INFINITY { 0.0 } else { f64::NAN };
    }
    FisherSnedecor::new(d1, d2).map_or(f64::NAN, |d| d.sf(x.max(0.0)))
}

/// P(|Z| > |z|) for a standard normal Z.
pub fn normal_two_sided(z: f64) -> f64 {
    2.0 * Normal::new(0.0, 1.0).map_or(f64::NAN, |d| d.sf(z.abs()))
}

/// The runs test of a residual sequence's signs (zeros dropped): the number of runs, the
/// number expected of a random order, and the two-sided p-value of the normal approximation.
/// Too few runs — long stretches of one sign — is the mark of a missing mechanism.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Runs {
    pub runs: usize,
    pub expected: f64,
    /// (runs − expected) / sd: negative when residuals cluster.
    pub z: f64,
    pub p_value: f64,
}

/// Wald–Wolfowitz runs test of the signs of `r`; `None` with fewer than two of either sign.
pub fn runs_test(r: &[f64]) -> Option<Runs> {
    let signs: Vec<bool> = r.iter().filter(|v| **v != 0.0 && v.is_finite()).map(|v| *v > 0.0).collect();
    let pos = signs.iter().filter(|s| **s).count() as f64;
    let neg = signs.len() as f64 - pos;
    if pos < 2.0 || neg < 2.0 {
        return None;
    }
    let runs = 1 + signs.windows(2).filter(|w| w[0] != w[1]).count();
    let n = pos + neg;
    let expected = 2.0 * pos * neg / n + 1.0;
    let var = 2.0 * pos * neg * (2.0 * pos * neg - n) / (n * n * (n - 1.0));
    let z = (runs as f64 - expected) / var.sqrt();
    Some(Runs { runs, expected, z, p_value: normal_two_sided(z) })
}

/// Holm's step-down adjusted p-values: reject the k-th smallest at family-wise α when its
/// adjusted value is ≤ α. Same order as `p`.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![0.0; m];
    let mut running = 0.0f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

/// The p-value of a likelihood-ratio statistic for one parameter tested at a bound of its
/// range: the null distribution is ½χ²₀ + ½χ²₁ (Self & Liang 1987), so the χ²₁ tail halves.
pub fn chi2_at_bound_sf(x: f64) -> f64 {
    if x <= 0.0 {
        1.0
    } else {
        0.5 * chi2_sf(x, 1.0)
    }
}

/// The gain of a nested fit with `k` more parameters over a reference fit: the likelihood-ratio
/// test in its F form, F = ((RSS₀ − RSS₁)/k)/s₁², s₁² the extended fit's residual variance on its
/// degrees of freedom, reported as k·F with the F p-value (halved for one parameter whose
/// neutral value is a bound, the mixture ½χ²₀ + ½χ²₁; p = 1 where the fit is no better), and
/// ΔAIC, ΔBIC = n ln(RSS₁/RSS₀) + k·{2, ln n}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gain {
    pub statistic: f64,
    pub p_value: f64,
    pub delta_aic: f64,
    pub delta_bic: f64,
}

/// What a gain is measured against: the number of data n (the effective number with
/// correlated noise), the residual variance s₁² that scales RSS differences and its degrees of
/// freedom. For white noise: n, RSS₁/(n − p − k) and n − p − k ([`Sample::white`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub n: f64,
    pub variance: f64,
    pub dof: f64,
}

impl Sample {
    /// `n` independent data, the extended fit's `rss` with `p + k` parameters.
    pub fn white(rss: f64, n: usize, parameters: usize) -> Self {
        let dof = (n - parameters).max(1) as f64;
        Sample { n: n as f64, variance: rss / dof, dof }
    }
}

impl Gain {
    /// The gain of RSS₁ (`rss`) over RSS₀ (`reference`) against `sample`.
    pub fn of(reference: f64, rss: f64, sample: Sample, k: usize, at_bound: bool) -> Self {
        let f = ((reference - rss) / k as f64) / sample.variance;
        let mut p_value = f_sf(f, k as f64, sample.dof);
        if k == 1 && at_bound {
            p_value *= 0.5;
        }
        if f <= 0.0 {
            p_value = 1.0;
        }
        let ln = (rss / reference).ln() * sample.n;
        Gain {
            statistic: (reference - rss) / sample.variance,
            p_value,
            delta_aic: ln + 2.0 * k as f64,
            delta_bic: ln + k as f64 * sample.n.ln(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tails_match_tabulated_values() {
        // χ²₁ at 3.841 and χ²₁₀ at 23.209: 5 % and 1 %; F(5, 20) at 2.711: 5 %.
        assert!((chi2_sf(3.841_458_8, 1.0) - 0.05).abs() < 1e-6);
        assert!((chi2_sf(23.209_251, 10.0) - 0.01).abs() < 1e-6);
        assert!((f_sf(2.710_9, 5.0, 20.0) - 0.05).abs() < 1e-4);
        assert!((normal_two_sided(1.959_964) - 0.05).abs() < 1e-6);
        assert_eq!(chi2_at_bound_sf(3.841_458_8), 0.5 * chi2_sf(3.841_458_8, 1.0));
    }

    #[test]
    fn runs_see_clustering_and_holm_steps_down() {
        let alternating: Vec<f64> = (0..40).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let blocks: Vec<f64> = (0..40).map(|i| if (i / 10) % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let a = runs_test(&alternating).unwrap();
        let b = runs_test(&blocks).unwrap();
        assert_eq!((a.runs, b.runs), (40, 4));
        assert!(a.z > 0.0 && b.z < -4.0 && b.p_value < 1e-4, "{a:?} {b:?}");
        assert!(runs_test(&[1.0, 1.0, -1.0]).is_none());
        // Holm: 0.01, 0.04, 0.03 → 0.03, 0.06, 0.06.
        let h = holm(&[0.01, 0.04, 0.03]);
        for (x, y) in h.iter().zip([0.03, 0.06, 0.06]) {
            assert!((x - y).abs() < 1e-12, "{h:?}");
        }
    }
}
