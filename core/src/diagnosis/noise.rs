//! Noise from the data, not from the fit (DESIGN §9): a difference-based estimator of each
//! signal's noise from consecutive samples. The k-th differences Δᵏy_i = Σ_j (−1)ʲ C(k, j)
//! y_{i+j} of white noise have variance C(2k, k) σ², and they cancel a polynomial signal of
//! degree below k, so σ̂² = mean (Δᵏy)² / C(2k, k) sees the noise and not the beat's smooth
//! curvature. The order is 3: on beats sampled every 8 ms second differences still read 10–35 %
//! of curvature as noise, third ones are within the estimate's own error, higher ones lose
//! degrees of freedom for nothing (measured on the coarse LV of `tests/diagnosis.rs`).
//! Where the signal bends sharply — the corners at valve events — no order cancels it, so
//! windows that straddle a phase change are left out, and so are differences beyond four
//! robust standard deviations (the median absolute difference's scale), which catches corners
//! a recording does not label. Equal spacing is assumed (the recordings' own).

use crate::cycle::Phase;

/// The order of the differences.
pub const ORDER: usize = 3;

/// A noise estimate: the standard deviation and the effective degrees of freedom of its
/// square, for tests that account for the estimate's own uncertainty.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Noise {
    /// σ̂ in the signal's unit.
    pub sd: f64,
    /// Differences used.
    pub differences: usize,
    /// Effective degrees of freedom of σ̂²: differences of white noise are correlated, so
    /// Var(σ̂²)/σ⁴ ≈ 2 Σ_l ρ_l² / n with ρ_l their autocorrelation at lag l: ν = n / Σ_l ρ_l².
    pub dof: f64,
}

/// Binomial coefficients of the k-th difference, with alternating signs.
fn stencil(k: usize) -> Vec<f64> {
    let mut c = vec![1.0];
    for _ in 0..k {
        let mut next = vec![0.0; c.len() + 1];
        for (j, v) in c.iter().enumerate() {
            next[j] += v;
            next[j + 1] -= v;
        }
        c = next;
    }
    c
}

/// The noise of `y` (samples at equal times) by differences of order [`ORDER`], leaving out
/// windows across a change of `phase`.
pub fn estimate(y: &[f64], phase: Option<&[Phase]>) -> Option<Noise> {
    estimate_with(y, phase, ORDER)
}

/// As [`estimate`], with differences of order `k` ≥ 1.
pub fn estimate_with(y: &[f64], phase: Option<&[Phase]>, k: usize) -> Option<Noise> {
    let c = stencil(k);
    let w = c.len();
    let d: Vec<f64> = (0..y.len().saturating_sub(w - 1))
        .filter(|&i| phase.is_none_or(|p| p[i..i + w].iter().all(|q| *q == p[i])))
        .map(|i| c.iter().zip(&y[i..i + w]).map(|(a, b)| a * b).sum::<f64>())
        .filter(|d| d.is_finite())
        .collect();
    if d.len() < 8 {
        return None;
    }
    let norm: f64 = c.iter().map(|v| v * v).sum();
    let mut abs: Vec<f64> = d.iter().map(|v| v.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let robust = abs[abs.len() / 2] / 0.674_489_750_196_081_7;
    let kept: Vec<f64> = d.iter().copied().filter(|v| robust == 0.0 || v.abs() <= 4.0 * robust).collect();
    let n = kept.len();
    let var = kept.iter().map(|v| v * v).sum::<f64>() / (norm * n as f64);
    // Σ_l ρ_l² over all lags of the difference filter's autocorrelation.
    let rho2: f64 = (-(w as isize) + 1..w as isize)
        .map(|l| {
            let r: f64 = (0..w).filter_map(|j| c.get((j as isize + l) as usize).map(|x| x * c[j])).sum();
            (r / norm).powi(2)
        })
        .sum();
    Some(Noise { sd: var.sqrt(), differences: n, dof: n as f64 / rho2 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// On a beat-like signal — a smooth wave with a sharp corner, as at a valve event — plus
    /// white noise, the estimate is within three of its own standard errors of the truth for
    /// every seed, where the plain estimator over all triplets is biased high by the corner.
    #[test]
    fn recovers_the_noise_of_a_curved_signal_with_a_corner() {
        let n = 200;
        let clean: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64;
                10.0 * (3.0 * t).sin() + if t > 0.4 { 800.0 * (t - 0.4) } else { 0.0 }
            })
            .collect();
        for seed in 0..20 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let noise = Normal::new(0.0, 0.1).unwrap();
            let y: Vec<f64> = clean.iter().map(|c| c + noise.sample(&mut rng)).collect();
            let est = estimate(&y, None).unwrap();
            let tolerance = 3.0 * (2.0 / est.dof).sqrt() / 2.0;
            assert!((est.sd / 0.1 - 1.0).abs() < tolerance, "seed {seed}: {est:?}");
            let plain = (1..n - 1).map(|i| (y[i + 1] - 2.0 * y[i] + y[i - 1]).powi(2)).sum::<f64>();
            assert!((plain / (6.0 * (n - 2) as f64)).sqrt() > 1.1 * 0.1, "seed {seed}: the corner biases it");
        }
    }

    #[test]
    fn phase_changes_are_left_out_and_short_signals_give_none() {
        let y: Vec<f64> = (0..15).map(|i| if i < 3 { 0.0 } else { (i - 2) as f64 }).collect();
        let p: Vec<Phase> = (0..y.len()).map(|i| if i < 3 { Phase::Ivc } else { Phase::Ejection }).collect();
        // Within the ejection the line is exact: zero noise; across the corner it is not.
        assert_eq!(estimate_with(&y, Some(&p), 2).unwrap().sd, 0.0);
        assert!(estimate(&y[..5], None).is_none());
        // The autocorrelation sum of second differences: 1 + 2(4/9 + 1/36) = 1.944….
        let white: Vec<f64> = (0..40).map(|i| ((i * 7919) % 13) as f64).collect();
        let e = estimate_with(&white, None, 2).unwrap();
        assert!((e.differences as f64 / e.dof - 1.944_444).abs() < 1e-5, "{e:?}");
    }
}
