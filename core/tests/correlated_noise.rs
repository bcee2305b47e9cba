//! Least squares on serially correlated noise (DESIGN §9.1): with AR(1) noise of known φ, the
//! noise estimated from the data alone ([`estimate_correlated`]) and used as the recording's
//! weights and effective size, the standard errors cover at their stated rate and the
//! lack-of-fit test rejects at its stated size; with the white treatment they do neither.
//!
//! The design mirrors a subject fit: the noise is estimated over a long recording (4000
//! samples), one segment of it (400 samples) is fitted. Seeds, sizes and bounds were fixed
//! before the first run: 500 seeds, φ = 0.7, σ = 0.1; bounds are the binomial 99.9 % ranges.

use lvcal_core::calibration::optim::{minimise, EvalFailure, Options, Problem};
use lvcal_core::diagnosis::noise::{ar1, estimate_correlated, lack_of_fit};
use rand::SeedableRng;

const SEEDS: u64 = 500;
const PHI: f64 = 0.7;
const SD: f64 = 0.1;
const RECORD: usize = 4000;
const SEGMENT: usize = 400;
const TRUTH: [f64; 3] = [1.0, 2.0, 0.5];

fn signal(theta: &[f64], t: f64) -> f64 {
    theta[0] + theta[1] * t + theta[2] * (2.0 * std::f64::consts::PI * t).sin()
}

/// One seed: (z of each parameter, lack-of-fit p-value), with the correlated treatment or the
/// white one.
fn run(seed: u64, correlated: bool) -> ([f64; 3], f64) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let times: Vec<f64> = (0..RECORD).map(|i| i as f64 / SEGMENT as f64).collect();
    let y: Vec<f64> = times.iter().zip(ar1(RECORD, SD, PHI, &mut rng)).map(|(&t, e)| signal(&TRUTH, t) + e).collect();
    let mut noise = estimate_correlated(&y, None).unwrap();
    if !correlated {
        noise.phi = 0.0;
        noise.noise = lvcal_core::diagnosis::noise::estimate(&y, None).unwrap();
    }
    let (kappa, var) = (noise.kappa(), noise.noise.sd.powi(2));
    let data = y[..SEGMENT].to_vec();
    let problem = Problem {
        names: vec!["a".into(), "b".into(), "c".into()],
        lower: vec![-10.0; 3],
        upper: vec![10.0; 3],
        weights: vec![1.0 / (var * kappa); SEGMENT],
        data: data.clone(),
        effective_size: Some(SEGMENT as f64 / kappa),
    };
    let mut model =
        |th: &[f64]| -> Result<Vec<f64>, EvalFailure> { Ok(times[..SEGMENT].iter().map(|&t| signal(th, t)).collect()) };
    let r = minimise(&problem, &[0.5, 1.0, 0.2], &Options::default(), &mut model);
    let se = r.uncertainty.expect("an uncertainty").std_errors;
    let z = [0, 1, 2].map(|i| (r.theta[i] - TRUTH[i]) / se[i]);
    let fitted = model(&r.theta).unwrap();
    let sum_sq = data.iter().zip(&fitted).map(|(d, m)| (d - m).powi(2)).sum::<f64>() / var;
    (z, lack_of_fit(sum_sq, (SEGMENT - 3) as f64, &noise)[1])
}

struct Rates {
    coverage: f64,
    reject_05: f64,
    reject_01: f64,
}

fn rates(correlated: bool) -> Rates {
    let runs: Vec<([f64; 3], f64)> = (0..SEEDS).map(|s| run(7000 + s, correlated)).collect();
    let n = (3 * SEEDS) as f64;
    let covered = runs.iter().flat_map(|r| r.0).filter(|z| z.abs() <= 1.959_964).count() as f64;
    let share = |alpha: f64| runs.iter().filter(|r| r.1 <= alpha).count() as f64 / SEEDS as f64;
    Rates { coverage: covered / n, reject_05: share(0.05), reject_01: share(0.01) }
}

#[test]
fn standard_errors_and_lack_of_fit_keep_their_size_on_ar1_noise() {
    let r = rates(true);
    // 1500 intervals at 95 %: 99.9 % binomial range ± 3.29 √(0.95·0.05/1500) = ± 0.019.
    assert!((r.coverage - 0.95).abs() < 0.019, "coverage {}", r.coverage);
    // 500 tests: ± 3.29 √(α(1 − α)/500).
    assert!((r.reject_05 - 0.05).abs() < 0.033, "size at 0.05: {}", r.reject_05);
    assert!(r.reject_01 < 0.01 + 0.015, "size at 0.01: {}", r.reject_01);
    // The white treatment of the same data: intervals far too narrow, the fit "misses" often.
    eprintln!("correlated: coverage {:.3}, size at 0.05 {:.3}, at 0.01 {:.3}", r.coverage, r.reject_05, r.reject_01);
    let w = rates(false);
    eprintln!("white: coverage {:.3}, size at 0.05 {:.3}, at 0.01 {:.3}", w.coverage, w.reject_05, w.reject_01);
    assert!(w.coverage < 0.7, "white coverage {}", w.coverage);
    assert!(w.reject_05 > 0.3, "white size at 0.05: {}", w.reject_05);
}
