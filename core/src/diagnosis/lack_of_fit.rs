//! The lack-of-fit test at its stated size (DESIGN §9). Each signal's ratio
//! R_q = Σ_{i∈q} (r_i/σ̂_q)² / (n_q − p_q) — at the noise ≈ 1 — is compared with its null
//! distribution for the fit at hand, simulated rather than read from a table: linearised at the
//! fit, the weighted residual under the model is (I − H) ε_w, H the hat matrix of the fit's
//! weighted sensitivity columns, and σ̂_q is the estimator of [`super::noise`] applied to the
//! fitted outputs plus the same noise draw. The textbook F(n_q − p_q, ν_σ̂) treats numerator and
//! denominator as independent, and they are not (both read the same noise); σ̂² also reads
//! some of the beat's curvature at the data's sampling. Together they made F far more
//! conservative than stated (size ≈ 0.0004 at a nominal 0.01 on the coarse LV's design).
//!
//! The draws are linear in the noise, [`DRAWS`] of them cost milliseconds, and they are seeded:
//! the same fit gives the same p-values. The p-value is that of the scaled χ² with the null's
//! mean μ and variance v, R ≈ μ χ²_d/d with d = 2μ²/v, so a p-value far below 1/[`DRAWS`]
//! is still resolved.

use super::noise::{self, Correlated};
use super::report::LackOfFit;
use super::score::project_off;
use super::signals::{Compared, Signals};
use super::statistics::chi2_sf;
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_distr::{ChiSquared, Distribution};

/// Noise draws of the null distribution.
pub const DRAWS: usize = 1000;

/// The draws' seed: fixed, so a diagnosis is reproducible to the bit.
const SEED: u64 = 0x6c61_636b_6f66_6669;

/// The lack of fit of `model` (the fitted outputs, in the signals' order) to `signals`, the
/// fit's weighted sensitivity columns `design` (one row per datum, one column per fitted
/// parameter): per signal (ratio, p-value), Bonferroni over the signals.
pub fn lack_of_fit(signals: &Signals, model: &[f64], design: &DMatrix<f64>) -> LackOfFit {
    let q = signals.quantities(model);
    let spans = spans(signals);
    let (n, p) = (model.len() as f64, design.ncols() as f64);
    let dofs: Vec<f64> = q.iter().map(|x| (x.data.len() as f64 * (1.0 - p / n)).max(1.0)).collect();
    let leaks: Vec<f64> =
        signals.signals.iter().zip(&spans).map(|(s, &(at, len))| leak(s, &model[at..at + len])).collect();
    let ratios: Vec<f64> = q
        .iter()
        .zip(&dofs)
        .zip(&leaks)
        .map(|((x, d), l)| x.sum_of_squares() * x.sd * x.sd / corrected(x.sd * x.sd, *l) / d)
        .collect();
    let null = null_ratios(signals, model, design, (&dofs, &leaks));
    let each: Vec<[f64; 2]> = ratios.iter().zip(&null).map(|(r, draws)| [*r, scaled_chi2_sf(*r, draws)]).collect();
    let total = ratios.iter().zip(&dofs).map(|(r, d)| r * d).sum::<f64>() / dofs.iter().sum::<f64>();
    let smallest = each.iter().fold(f64::INFINITY, |m, l| m.min(l[1]));
    let of = |name: &str| q.iter().position(|x| x.name == name).map(|k| each[k]);
    LackOfFit {
        statistic: total,
        p_value: (q.len() as f64 * smallest).min(1.0),
        pressure: of("pressure").unwrap_or([f64::NAN; 2]),
        volume: of("volume").unwrap_or([f64::NAN; 2]),
        aortic: of("aortic"),
    }
}

/// What the noise estimator read of the fitted outputs' own curvature, in variance: for a noise
/// estimated within the beat, [`noise::curvature_leakage`] up to the robust rule's reach
/// (4σ̂√20); 0 for a given one.
fn leak(s: &Compared, model: &[f64]) -> f64 {
    let sd = s.noise.noise.sd;
    if s.within_beat {
        noise::curvature_leakage(model, s.signal.phase.as_deref(), 4.0 * sd * 20f64.sqrt())
    } else {
        0.0
    }
}

/// The noise variance less its curvature leak, at least a quarter of it: the leak is a
/// linearised guess, not a second estimate. The ratio's denominator: without the leak its null
/// distribution would depend on the unknown σ²/leak, with it the ratio is close to pivotal.
fn corrected(var: f64, leak: f64) -> f64 {
    (var - leak).max(0.25 * var)
}

/// P(R > r) for the scaled χ² with the mean and variance of the null draws.
fn scaled_chi2_sf(r: f64, draws: &[f64]) -> f64 {
    let k = draws.len() as f64;
    let mean = draws.iter().sum::<f64>() / k;
    let var = draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (k - 1.0);
    if !(mean > 0.0 && var > 0.0) {
        return f64::NAN;
    }
    let d = 2.0 * mean * mean / var;
    chi2_sf(r * d / mean, d)
}

/// Each signal's ratio over [`DRAWS`] noise draws under the model, with the residual degrees of
/// freedom and the curvature leaks of the observed ratios. The draws' σ is the corrected σ̂ (the
/// given one as it is), their σ̂ the estimator's on the fitted outputs plus the draw, corrected
/// by the same leak.
fn null_ratios(
    signals: &Signals,
    model: &[f64],
    design: &DMatrix<f64>,
    (dofs, leaks): (&[f64], &[f64]),
) -> Vec<Vec<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(SEED);
    let weights = signals.weights();
    let spans = spans(signals);
    // The draws' noise in data units, signal by signal, then weighted and projected at once.
    let mut noise = DMatrix::zeros(model.len(), DRAWS);
    for ((s, &(at, len)), leak) in signals.signals.iter().zip(&spans).zip(leaks) {
        let sd = corrected(s.noise.noise.sd.powi(2), *leak).sqrt();
        for d in 0..DRAWS {
            let mut column = noise.column_mut(d);
            for (k, e) in noise::ar1(len, 1.0, s.noise.phi, &mut rng).into_iter().enumerate() {
                column[at + k] = sd * e;
            }
        }
    }
    let weighted = DMatrix::from_fn(model.len(), DRAWS, |i, d| weights[i].sqrt() * noise[(i, d)]);
    let residual = project_off(design, &weighted);
    signals
        .signals
        .iter()
        .zip(&spans)
        .zip(dofs.iter().zip(leaks))
        .map(|((s, &(at, len)), (dof, leak))| {
            let w = weights[at];
            let estimated = |d: usize, rng: &mut rand_chacha::ChaCha8Rng| -> Option<f64> {
                if s.within_beat {
                    let data: Vec<f64> = (0..len).map(|k| model[at + k] + noise[(at + k, d)]).collect();
                    noise::estimate(&data, s.signal.phase.as_deref()).map(|e| corrected(e.sd * e.sd, *leak))
                } else {
                    Some(s.noise.noise.sd.powi(2) * given_variance_factor(&s.noise, rng))
                }
            };
            (0..DRAWS)
                .filter_map(|d| {
                    let var = estimated(d, &mut rng).filter(|v| *v > 0.0)?;
                    let sum: f64 = (0..len).map(|k| residual[(at + k, d)].powi(2) / w).sum();
                    Some(sum / var / dof)
                })
                .collect()
        })
        .collect()
}

/// (first row, length) of each signal in the data vector.
fn spans(signals: &Signals) -> Vec<(usize, usize)> {
    let mut at = 0;
    signals
        .signals
        .iter()
        .map(|s| {
            let len = s.signal.values.len();
            at += len;
            (at - len, len)
        })
        .collect()
}

/// σ̂²/σ² of a given noise estimate, drawn: χ²_ν/ν with its degrees of freedom (1 where ν is
/// unknown or effectively infinite).
fn given_variance_factor(noise: &Correlated, rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    let nu = noise.noise.dof;
    match ChiSquared::new(nu) {
        Ok(chi) if nu < 1e9 => chi.sample(rng) / nu,
        _ => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::beat::{RecordingNoise, SignalNoise};
    use crate::diagnosis::statistics::f_sf;
    use crate::measured::recording::Recording;
    use crate::model::cycle::Phase;

    const REPLICATES: u64 = 400;

    /// A beat-like linear stand-in: pressure θ₀ + θ₁ g₁(t), volume θ₂ + θ₃ g₂(t), sampled every
    /// 8 ms over four phases, g₁ a sharp systolic bump (its curvature leaks into σ̂ at this
    /// sampling, as the beat's does). The columns of the unweighted design, per datum.
    fn design(times: &[f64]) -> DMatrix<f64> {
        let n = times.len();
        let g1 = |t: f64| 12.0 * (-((t - 0.16) / 0.045).powi(2)).exp();
        let g2 = |t: f64| 4.0e4 * (2.0 * std::f64::consts::PI * t / 0.96).cos();
        DMatrix::from_fn(2 * n, 4, |i, j| {
            let (t, volume) = (times[i % n], i >= n);
            match (j, volume) {
                (0, false) => 1.0,
                (1, false) => g1(t),
                (2, true) => 1.0,
                (3, true) => g2(t),
                _ => 0.0,
            }
        })
    }

    /// Per signal, how many of the null replicates the test rejects at 0.01 and 0.05 — and, for
    /// the record, how many the test this one replaced rejects: RSS/σ̂² over F(ν, ν_σ̂) with
    /// ν = (n − p)(1 − φ²)/(1 + φ²).
    fn rejections(phi: f64, given: bool) -> [[usize; 4]; 2] {
        let times: Vec<f64> = (0..61).map(|k| k as f64 * 0.008).collect();
        let phase: Vec<Phase> = times
            .iter()
            .map(|&t| match t {
                t if t < 0.05 => Phase::Ivc,
                t if t < 0.26 => Phase::Ejection,
                t if t < 0.33 => Phase::Ivr,
                _ => Phase::Refilling,
            })
            .collect();
        let x = design(&times);
        let truth = nalgebra::DVector::from_vec(vec![1.0, 1.0, 1.2e5, 1.0]);
        let clean = &x * truth;
        let sd = [0.05, 150.0];
        let n = times.len();
        let mut counts = [[0; 4]; 2];
        for r in 0..REPLICATES {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7_000 + r);
            let noisy: Vec<f64> = (0..2)
                .flat_map(|s| noise::ar1(n, 1.0, phi, &mut rng).into_iter().map(move |e| sd[s] * e))
                .zip(clean.iter())
                .map(|(e, c)| c + e)
                .collect();
            let rec = Recording {
                time_s: times.clone(),
                pressure_kpa: noisy[..n].to_vec(),
                volume_mm3: noisy[n..].to_vec(),
                phase: Some(phase.clone()),
                ..Recording::default()
            };
            let kappa = (1.0 + phi) / (1.0 - phi);
            let known = |sd: f64| SignalNoise { sd, kappa, dof: None };
            let noise = RecordingNoise { pressure: known(sd[0]), volume: known(sd[1]), aortic: None };
            let signals = Signals::of(&rec, given.then_some(&noise)).unwrap();
            let w: Vec<f64> = signals.weights().iter().map(|w| w.sqrt()).collect();
            let a = DMatrix::from_fn(2 * n, 4, |i, j| w[i] * x[(i, j)]);
            let b = nalgebra::DVector::from_fn(2 * n, |i, _| w[i] * noisy[i]);
            let theta = a.clone().svd(true, true).solve(&b, 1e-14).unwrap();
            let model: Vec<f64> = (&x * theta).iter().copied().collect();
            let lof = lack_of_fit(&signals, &model, &a);
            let q = signals.quantities(&model);
            for (s, [_, p]) in [lof.pressure, lof.volume].into_iter().enumerate() {
                let ratio = q[s].sum_of_squares() / (n as f64 - 2.0);
                let fraction = (1.0 - phi * phi) / (1.0 + phi * phi);
                let nu = if given { 1e12 } else { signals.signals[s].noise.noise.dof };
                let textbook = f_sf(ratio, (n as f64 - 2.0) * fraction, nu);
                for (k, (value, alpha)) in [(p, 0.01), (p, 0.05), (textbook, 0.01), (textbook, 0.05)].iter().enumerate()
                {
                    counts[s][k] += usize::from(value <= alpha);
                }
            }
        }
        counts
    }

    /// On null data — white noise estimated within the beat, and AR(1) noise (φ = 0.7) given
    /// from a whole recording — the rejection rate at 0.01 and at 0.05 lies within the binomial
    /// 99.9 % range of 400 replicates: [0, 12] and [6, 34]. Seeds, sizes and bounds fixed
    /// before the first run.
    #[test]
    fn the_lack_of_fit_test_has_its_stated_size() {
        for (phi, given) in [(0.0, false), (0.7, true)] {
            let counts = rejections(phi, given);
            eprintln!("φ {phi}: [p ≤ 0.01, p ≤ 0.05, textbook F ≤ 0.01, ≤ 0.05] per signal: {counts:?}");
            for c in counts {
                assert!(c[0] <= 12 && (6..=34).contains(&c[1]), "φ {phi}: {counts:?} of {REPLICATES}");
            }
        }
    }
}
