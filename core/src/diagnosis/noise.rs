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

use crate::model::cycle::Phase;

/// The order of the differences.
pub const ORDER: usize = 3;

/// A noise estimate: the standard deviation and the effective degrees of freedom of its
/// square, for tests that account for the estimate's own uncertainty.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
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
    let norm: f64 = c.iter().map(|v| v * v).sum();
    let kept = differences(y, phase, &c, 1)?;
    let n = kept.len();
    let var = kept.iter().map(|v| v * v).sum::<f64>() / (norm * n as f64);
    // Σ_l ρ_l² over all lags of the difference filter's autocorrelation.
    let w = c.len();
    let rho2: f64 = (-(w as isize) + 1..w as isize)
        .map(|l| {
            let r: f64 = (0..w).filter_map(|j| c.get((j as isize + l) as usize).map(|x| x * c[j])).sum();
            (r / norm).powi(2)
        })
        .sum();
    Some(Noise { sd: var.sqrt(), differences: n, dof: n as f64 / rho2 })
}

/// The differences with stencil `c` over samples `lag` apart, leaving out windows across a
/// change of `phase` and non-finite ones.
fn windows(y: &[f64], phase: Option<&[Phase]>, c: &[f64], lag: usize) -> Vec<f64> {
    let span = (c.len() - 1) * lag + 1;
    (0..y.len().saturating_sub(span - 1))
        .filter(|&i| phase.is_none_or(|p| p[i..i + span].iter().all(|q| *q == p[i])))
        .map(|i| c.iter().enumerate().map(|(j, a)| a * y[i + j * lag]).sum::<f64>())
        .filter(|d| d.is_finite())
        .collect()
}

/// What [`estimate`]'s σ̂² reads of a noise-free signal `y` (its curvature seen as noise):
/// the mean square of its third differences over the same windows, each up to `limit` (the
/// size beyond which the robust rule would leave a difference of the noisy signal out), in
/// units of σ². Zero for a signal that is locally quadratic everywhere.
pub fn curvature_leakage(y: &[f64], phase: Option<&[Phase]>, limit: f64) -> f64 {
    let c = stencil(ORDER);
    let norm: f64 = c.iter().map(|v| v * v).sum();
    let kept: Vec<f64> = windows(y, phase, &c, 1).into_iter().filter(|d| d.abs() <= limit).collect();
    if kept.is_empty() {
        return 0.0;
    }
    kept.iter().map(|d| d * d).sum::<f64>() / (norm * kept.len() as f64)
}

/// The differences of [`windows`], leaving out those beyond four robust standard deviations;
/// `None` with fewer than 8.
fn differences(y: &[f64], phase: Option<&[Phase]>, c: &[f64], lag: usize) -> Option<Vec<f64>> {
    let d = windows(y, phase, c, lag);
    if d.len() < 8 {
        return None;
    }
    let mut abs: Vec<f64> = d.iter().map(|v| v.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let robust = abs[abs.len() / 2] / 0.674_489_750_196_081_7;
    Some(d.into_iter().filter(|v| robust == 0.0 || v.abs() <= 4.0 * robust).collect())
}

/// Noise whose samples are serially correlated as a first-order autoregression,
/// e_i = φ e_{i−1} + a_i (a catheter's filtered signal, an image segmentation's smoothing):
/// the marginal σ, φ, and what they do to least squares.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Correlated {
    /// The marginal noise: σ of one sample, with the estimate's degrees of freedom.
    pub noise: Noise,
    /// The lag-one autocorrelation φ ∈ [0, 1).
    pub phi: f64,
}

impl Correlated {
    /// White noise (φ = 0).
    pub fn white(noise: Noise) -> Self {
        Self { noise, phi: 0.0 }
    }

    /// The long-run variance factor κ = (1 + φ)/(1 − φ): a smooth function of the samples (a
    /// fitted parameter, a mean) varies κ times more than under white noise of the same σ, so
    /// a sample carries 1/κ of an independent one's information.
    pub fn kappa(&self) -> f64 {
        (1.0 + self.phi) / (1.0 - self.phi)
    }

    /// The fraction of n samples' degrees of freedom a sum of their squares has, (1 − φ²)/(1 + φ²):
    /// Var(Σ e²) = 2nσ⁴ (1 + φ²)/(1 − φ²), matched to a scaled χ² (Satterthwaite).
    pub fn square_dof_fraction(&self) -> f64 {
        (1.0 - self.phi * self.phi) / (1.0 + self.phi * self.phi)
    }
}

/// `n` samples of stationary AR(1) noise e_i = φ e_{i−1} + a_i of marginal σ `sd`: e_0 drawn at
/// the marginal σ, then one innovation of σ √(1 − φ²) per sample (n + 1 draws of `rng`) — the
/// noise model of [`Correlated`], for its simulated nulls and the tests of it.
pub fn ar1<R: rand::Rng + ?Sized>(n: usize, sd: f64, phi: f64, rng: &mut R) -> Vec<f64> {
    use rand_distr::{Distribution, Normal};
    let innovation = Normal::new(0.0, sd * (1.0 - phi * phi).sqrt()).expect("φ in [0, 1)");
    let mut e = Normal::new(0.0, sd).expect("σ ≥ 0").sample(rng);
    (0..n)
        .map(|_| {
            let now = e;
            e = phi * e + innovation.sample(rng);
            now
        })
        .collect()
}

/// Var(Δ³e)/σ² at lag L for AR(1) noise, as a function of ρ_L = φ^L:
/// 20 − 30ρ_L + 12ρ_2L − 2ρ_3L (the third difference's stencil 1, −3, 3, −1 against ρ).
fn third_difference_gain(rho: f64) -> f64 {
    20.0 - 30.0 * rho + 12.0 * rho * rho - 2.0 * rho.powi(3)
}

/// The largest φ [`estimate_correlated`] reports: beyond it the differences' variances no
/// longer resolve φ from their own sampling error (g(φ^L) → 0 at every lag).
pub const MAX_PHI: f64 = 0.95;

/// The lags of the third differences [`estimate_correlated`] fits: each doubling moves
/// ρ_L = φ^L along the whole of g's range for the φ of filtered signals (0.3–0.9), where two
/// lags alone leave φ uncertain by ± 0.15 at 2000 samples (measured).
pub const LAGS: [usize; 4] = [1, 2, 4, 8];

/// σ and φ of AR(1) noise from the data alone: the third differences at lag L have variance
/// v_L = σ² g(φ^L) (g of [`third_difference_gain`], 20 for white noise) and cancel the beat's
/// locally cubic signal, so (σ², φ) is the least-squares fit of ln v_L = ln σ² + ln g(φ^L)
/// over [`LAGS`] — φ on a grid of 0.001 in [0, [`MAX_PHI`]], σ² in closed form. Windows across a
/// phase change and outlying differences are left out as in [`estimate`]. Noise without
/// positive correlation gives φ = 0 and σ̂ of [`estimate`]; the degrees of freedom are those of
/// the lag-one differences.
pub fn estimate_correlated(y: &[f64], phase: Option<&[Phase]>) -> Option<Correlated> {
    let white = estimate(y, phase)?;
    let c = stencil(ORDER);
    let mut logs = Vec::with_capacity(LAGS.len());
    for lag in LAGS {
        let d = differences(y, phase, &c, lag)?;
        logs.push((d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).ln());
    }
    if !logs.iter().all(|l| l.is_finite()) {
        return Some(Correlated::white(white));
    }
    let fit = |phi: f64| {
        let g: Vec<f64> = LAGS.iter().map(|&l| third_difference_gain(phi.powi(l as i32)).ln()).collect();
        let ln_var = logs.iter().zip(&g).map(|(v, g)| v - g).sum::<f64>() / LAGS.len() as f64;
        let misfit: f64 = logs.iter().zip(&g).map(|(v, g)| (v - ln_var - g).powi(2)).sum();
        (misfit, ln_var)
    };
    let steps = (MAX_PHI * 1000.0).round() as usize;
    let (phi, (_, ln_var)) = (0..=steps)
        .map(|k| k as f64 / 1000.0)
        .map(|phi| (phi, fit(phi)))
        .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
        .expect("a grid");
    if phi == 0.0 {
        return Some(Correlated::white(white));
    }
    Some(Correlated { noise: Noise { sd: ln_var.exp().sqrt(), ..white }, phi })
}

/// The lack-of-fit ratio RSS/(σ̂² (n − p)) of `n_minus_p` residual degrees of freedom with
/// `sum_sq` = Σ r²/σ̂², and its p-value: under AR(1) noise the sum of squares has the degrees of
/// freedom of a scaled χ² with ν = (n − p)(1 − φ²)/(1 + φ²) ([`Correlated::square_dof_fraction`]),
/// and σ̂² its own, so the ratio is F(ν, ν_σ̂). φ = 0 is the textbook F(n − p, ν_σ̂).
pub fn lack_of_fit(sum_sq: f64, n_minus_p: f64, noise: &Correlated) -> [f64; 2] {
    let dof = n_minus_p.max(1.0);
    let ratio = sum_sq / dof;
    [ratio, super::statistics::f_sf(ratio, dof * noise.square_dof_fraction(), noise.noise.dof)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// On a beat-like signal with AR(1) noise of known φ (0, 0.4, 0.7), 20 fixed seeds each
    /// (2000 samples): no bias — the means of φ̂ within 0.02 and of σ̂ within 3 % (three
    /// standard errors of the mean) — and every seed within four of the estimator's standard
    /// deviations (measured over 100 seeds at φ = 0.7: 0.027 in φ̂, 4.5 % in σ̂). The white
    /// estimator reads the correlated noise low, as DESIGN §9.1 warns. (A first bound of 10 %
    /// per seed, set before the spread was measured, missed one draw in 60: 11.5 %.)
    #[test]
    fn recovers_the_correlation_and_size_of_ar1_noise() {
        let n = 2000;
        let clean: Vec<f64> = (0..n).map(|i| 10.0 * (6.0 * i as f64 / n as f64).sin()).collect();
        for phi in [0.0, 0.4, 0.7] {
            let (mut sum_phi, mut sum_sd) = (0.0, 0.0);
            for seed in 0..20 {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + seed);
                let y: Vec<f64> = clean.iter().zip(ar1(n, 0.1, phi, &mut rng)).map(|(c, e)| c + e).collect();
                let est = estimate_correlated(&y, None).unwrap();
                assert!((est.phi - phi).abs() < 4.0 * 0.027, "φ {phi}, seed {seed}: {est:?}");
                assert!((est.noise.sd / 0.1 - 1.0).abs() < 4.0 * 0.045, "φ {phi}, seed {seed}: {est:?}");
                (sum_phi, sum_sd) = (sum_phi + est.phi, sum_sd + est.noise.sd);
                if phi == 0.7 {
                    assert!(estimate(&y, None).unwrap().sd < 0.07, "the white estimate reads it low");
                }
            }
            assert!((sum_phi / 20.0 - phi).abs() < 0.02, "φ {phi}: mean φ̂ {}", sum_phi / 20.0);
            assert!((sum_sd / 20.0 / 0.1 - 1.0).abs() < 0.03, "φ {phi}: mean σ̂ {}", sum_sd / 20.0);
        }
    }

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
