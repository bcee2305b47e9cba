//! Noise from the data, not from the fit (DESIGN §9): the difference-based estimator
//! σ̂² = Σ (y_{i+1} − 2y_i + y_{i−1})² / (6 (n − 2)) of consecutive samples. Second differences
//! cancel a locally linear signal; where the signal bends sharply — the corners at valve
//! events — they do not, so triplets that straddle a phase change are left out, and so are
//! triplets whose difference lies beyond four robust standard deviations (the median absolute
//! difference's scale), which catches corners a recording does not label. Equal spacing is
//! assumed (the recordings' own).

use crate::cycle::Phase;

/// A noise estimate: the standard deviation and the effective degrees of freedom of its
/// square, for tests that account for the estimate's own uncertainty.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Noise {
    /// σ̂ in the signal's unit.
    pub sd: f64,
    /// Second differences used.
    pub differences: usize,
    /// Effective degrees of freedom of σ̂²: second differences of white noise are correlated
    /// (lag 1: −2/3, lag 2: 1/6), so Var(σ̂²)/σ⁴ ≈ 2 · (1 + 2(4/9 + 1/36)) / n = 2 / (n / 1.944).
    pub dof: f64,
}

/// The noise of `y` (samples at equal times), leaving out triplets across a change of `phase`.
pub fn estimate(y: &[f64], phase: Option<&[Phase]>) -> Option<Noise> {
    let d: Vec<f64> = (1..y.len().saturating_sub(1))
        .filter(|&i| phase.is_none_or(|p| p[i - 1] == p[i] && p[i] == p[i + 1]))
        .map(|i| y[i + 1] - 2.0 * y[i] + y[i - 1])
        .filter(|d| d.is_finite())
        .collect();
    if d.len() < 8 {
        return None;
    }
    let mut abs: Vec<f64> = d.iter().map(|v| v.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let robust = abs[abs.len() / 2] / 0.674_489_750_196_081_7;
    let kept: Vec<f64> = d.iter().copied().filter(|v| robust == 0.0 || v.abs() <= 4.0 * robust).collect();
    let n = kept.len();
    let var = kept.iter().map(|v| v * v).sum::<f64>() / (6.0 * n as f64);
    Some(Noise { sd: var.sqrt(), differences: n, dof: n as f64 / 1.944 })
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
                10.0 * (3.0 * t).sin() + if t > 0.4 { 400.0 * (t - 0.4) } else { 0.0 }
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
        let y = [0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0];
        let p: Vec<Phase> = (0..y.len()).map(|i| if i < 3 { Phase::Ivc } else { Phase::Ejection }).collect();
        assert!(estimate(&y, Some(&p)).is_none(), "only 8 triplets within a phase, all exact");
        assert!(estimate(&y[..5], None).is_none());
    }
}
