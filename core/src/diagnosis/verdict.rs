//! The verdict (DESIGN §9): `explained` — the best candidate by BIC has a significant LR test
//! (Holm over every candidate tried), ΔBIC < 0, no lack of fit left and, where beats were held
//! out, predicts them no worse than the baseline; `no_misfit` — no lack of fit and no
//! significant candidate; `unexplained` otherwise, with the candidate that came closest (the
//! best by BIC of the significant ones that predict the held-out beats no worse, else the
//! best).
//! Alternatives to a named cause: candidates as significant within 2 of its BIC, and those the
//! data cannot tell from it ([`super::confounding`]).

use super::bounds::Relaxed;
use super::report::{Candidate, NoiseLevels, Prediction, Refined, Verdict};

/// What the verdict rests on besides the candidates.
pub struct Grounds<'a> {
    /// Candidates tried (the Holm family's size).
    pub tried: usize,
    pub alpha: f64,
    /// The baseline misfits (lack of fit at α).
    pub misfit: bool,
    /// A candidate's score test is significant.
    pub any_significant: bool,
    /// The baseline's predictions of the held-out beats, and the noise that scales them.
    pub baseline_heldout: &'a [Prediction],
    pub noise: &'a NoiseLevels,
    /// The baseline θ̂ on the next finer lattice, where it was evaluated.
    pub refined: Option<&'a Refined>,
    /// The baseline refitted with the bounds that hold it moved, where any matters.
    pub relaxed: Option<&'a Relaxed>,
}

/// The verdict with its cause, alternatives, or the closest candidate.
#[derive(Clone, Debug, PartialEq)]
pub struct Decided {
    pub verdict: Verdict,
    pub cause: Option<String>,
    /// Causes named beside `cause` ([`super::forward`]).
    pub also: Vec<String>,
    pub alternatives: Vec<String>,
    pub closest: Option<String>,
}

/// The held-out beats' misfit of each signal (pressure, volume, aortic where compared),
/// Σ_beats (RMS/σ̂)², σ̂ the fitted beat's noise; ∞ where a beat failed; `None` without
/// held-out beats.
fn heldout_misfits(predictions: &[Prediction], noise: &NoiseLevels) -> Option<Vec<f64>> {
    if predictions.is_empty() {
        return None;
    }
    let mut sums = vec![0.0; 2 + usize::from(noise.aortic_kpa.is_some())];
    for p in predictions {
        let Prediction::Rms(r) = p else { return Some(vec![f64::INFINITY; sums.len()]) };
        sums[0] += (r.pressure_kpa / noise.pressure_kpa).powi(2);
        sums[1] += (r.volume_mm3 / noise.volume_mm3).powi(2);
        if let (Some(a), Some(s)) = (r.aortic_kpa, noise.aortic_kpa) {
            sums[2] += (a / s).powi(2);
        }
    }
    Some(sums)
}

/// Whether `after` predicts the held-out beats worse than `before`: their misfit summed over
/// the signals grows, or one signal's grows by more than its noise variance per beat — a
/// signal is not outvoted by another with more samples or less noise (the swine beat's 232
/// pressure samples at σ̂ 0.007 kPa against its 15 volume frames at 0.68 ml), and a change
/// smaller than the noise is not read as worse. A failed prediction is worse; without
/// held-out beats nothing is.
pub fn heldout_worse(before: &[Prediction], after: &[Prediction], noise: &NoiseLevels) -> bool {
    let (Some(b), Some(a)) = (heldout_misfits(before, noise), heldout_misfits(after, noise)) else {
        return false;
    };
    let beats = after.len() as f64;
    a.iter().sum::<f64>() > b.iter().sum::<f64>() || a.iter().zip(&b).any(|(a, b)| a - b > beats)
}

/// Orders the candidates (fitted by BIC, then the rest by score), marks those that predict the
/// held-out beats worse than the baseline, and decides.
pub fn decide(candidates: &mut [Candidate], g: &Grounds) -> Decided {
    candidates.sort_by(|a, b| match (a.delta_bic, b.delta_bic) {
        (Some(x), Some(y)) => x.total_cmp(&y),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => a.score.p_value.total_cmp(&b.score.p_value),
    });
    for c in candidates.iter_mut() {
        c.heldout_worse = c.fitted && heldout_worse(g.baseline_heldout, &c.heldout_rms, g.noise);
    }
    let decided =
        |verdict, cause, alternatives, closest| Decided { verdict, cause, also: Vec::new(), alternatives, closest };
    // The LR test of each fitted candidate, Holm-corrected over every candidate tried.
    let tried = g.tried;
    let significant =
        |c: &Candidate, rank: usize| c.lr.is_some_and(|t| t.p_value * (tried - rank.min(tried - 1)) as f64 <= g.alpha);
    let fitted: Vec<&Candidate> = candidates.iter().filter(|c| c.fitted).collect();
    let Some(best) = fitted.first() else {
        let verdict = if g.misfit || g.any_significant { Verdict::Unexplained } else { Verdict::NoMisfit };
        return decided(verdict, None, Vec::new(), None);
    };
    let best_ok = significant(best, 0)
        && best.delta_bic.is_some_and(|d| d < 0.0)
        && best.lack_of_fit.is_some_and(|l| l.p_value > g.alpha)
        && !best.heldout_worse
        && !g.refined.is_some_and(|r| best.rss_fitted.is_none_or(|f| r.rivals(f)))
        && !g.relaxed.is_some_and(|r| best.rss_fitted.is_none_or(|f| r.rivals(f)));
    if !best_ok {
        if !g.misfit && !fitted.iter().enumerate().any(|(r, c)| significant(c, r)) {
            return decided(Verdict::NoMisfit, None, Vec::new(), None);
        }
        // The closest: the best by BIC among the significant fits that gain on the held-out
        // beats too, else the best — a gain on the fitted beat alone can be flexibility.
        let closest = fitted
            .iter()
            .enumerate()
            .find(|(r, c)| significant(c, *r) && c.delta_bic.is_some_and(|d| d < 0.0) && !c.heldout_worse)
            .map_or(best, |(_, c)| c);
        return decided(Verdict::Unexplained, None, Vec::new(), Some(closest.cause.clone()));
    }
    let bic = best.delta_bic.expect("fitted");
    let mut alternatives: Vec<String> = fitted
        .iter()
        .enumerate()
        .skip(1)
        .filter(|(r, c)| significant(c, *r) && !c.heldout_worse && c.delta_bic.is_some_and(|d| d - bic < 2.0))
        .map(|(_, c)| c.cause.clone())
        .collect();
    for c in &best.confounded_with {
        if !alternatives.contains(&c.with) {
            alternatives.push(c.with.clone());
        }
    }
    decided(Verdict::Explained, Some(best.cause.clone()), alternatives, None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnosis::confounding::Confounding;
    use crate::diagnosis::report::{LackOfFit, Rms, ScoreReport, Test};

    static NOISE: NoiseLevels =
        NoiseLevels { pressure_kpa: 0.05, volume_mm3: 150.0, aortic_kpa: None, dof: Vec::new(), phi: None };

    fn rms(pressure_kpa: f64) -> Prediction {
        Prediction::Rms(Rms { pressure_kpa, volume_mm3: 150.0, aortic_kpa: None })
    }

    /// A fitted candidate with LR p-value `p`, ΔBIC `bic`, at the noise after, predicting the
    /// one held-out beat with a pressure RMS `heldout` (kPa).
    fn fitted(cause: &str, p: f64, bic: f64, heldout: f64) -> Candidate {
        Candidate {
            cause: cause.into(),
            meaning: String::new(),
            parameters: Vec::new(),
            theta: Vec::new(),
            score: ScoreReport { statistic: 30.0, dof: 1, p_value: 1e-8, p_adjusted: 1e-7 },
            fitted: true,
            lr: Some(Test { statistic: 30.0, p_value: p }),
            delta_aic: Some(bic),
            delta_bic: Some(bic),
            rms: None,
            lack_of_fit: Some(LackOfFit {
                statistic: 1.0,
                p_value: 0.5,
                pressure: [1.0, 0.5],
                volume: [1.0, 0.5],
                aortic: None,
            }),
            heldout_rms: vec![rms(heldout)],
            model: None,
            confounded_with: Vec::new(),
            heldout_worse: false,
            untestable: None,
            stop_reason: None,
            rss_at_neutral: None,
            rss_fitted: Some(50.0),
        }
    }

    fn grounds(baseline_heldout: &[Prediction]) -> Grounds<'_> {
        Grounds {
            tried: 9,
            alpha: 0.01,
            misfit: true,
            any_significant: true,
            baseline_heldout,
            noise: &NOISE,
            refined: None,
            relaxed: None,
        }
    }

    /// The held-out beats take part: the best fit by BIC that predicts them worse than the
    /// baseline is not named (`unexplained`; the significant fit that predicts them better
    /// comes closest, the best by BIC where none does); one that predicts them better is
    /// named, and a candidate confounded with it is its alternative.
    #[test]
    fn a_cause_that_predicts_the_held_out_beats_worse_is_not_named() {
        let baseline = [rms(0.40)];
        let mut worse = vec![fitted("a", 1e-20, -500.0, 0.55), fitted("b", 1e-10, -100.0, 0.20)];
        let d = decide(&mut worse, &grounds(&baseline));
        assert_eq!((d.verdict, d.closest.as_deref()), (Verdict::Unexplained, Some("b")), "{d:?}");
        assert!(worse[0].heldout_worse && !worse[1].heldout_worse);
        let mut both = vec![fitted("a", 1e-20, -500.0, 0.55), fitted("b", 1e-10, -100.0, 0.45)];
        let d = decide(&mut both, &grounds(&baseline));
        assert_eq!((d.verdict, d.closest.as_deref()), (Verdict::Unexplained, Some("a")), "{d:?}");

        let mut better = vec![fitted("a", 1e-20, -500.0, 0.30), fitted("b", 1e-10, -100.0, 0.20)];
        better[0].confounded_with.push(Confounding {
            with: "c".into(),
            cosine: 0.99,
            separation: 0.5,
            p_value: 0.5,
            differ_most: String::new(),
        });
        let d = decide(&mut better, &grounds(&baseline));
        assert_eq!((d.verdict, d.cause.as_deref()), (Verdict::Explained, Some("a")), "{d:?}");
        assert_eq!(d.alternatives, ["c"], "b is 400 worse in BIC, c is confounded");
        // Without held-out beats the same fit is named.
        let d = decide(&mut worse, &grounds(&[]));
        assert_eq!(d.cause.as_deref(), Some("a"));
    }

    /// Signal by signal: a fit that halves the held-out pressure misfit (0.40 → 0.20 kPa, 48
    /// noise variances fewer) while the volume's grows from 150 to 400 mm³ (6.1 more, summed
    /// 42 less) predicts the held-out beats worse; a volume change within its noise (150 →
    /// 200 mm³, 0.78 more) does not count.
    #[test]
    fn one_signal_worse_by_more_than_its_noise_is_worse() {
        let at =
            |pressure_kpa: f64, volume_mm3: f64| [Prediction::Rms(Rms { pressure_kpa, volume_mm3, aortic_kpa: None })];
        let before = at(0.40, 150.0);
        assert!(heldout_worse(&before, &at(0.20, 400.0), &NOISE));
        assert!(!heldout_worse(&before, &at(0.20, 200.0), &NOISE));
        assert!(heldout_worse(&before, &at(0.41, 150.0), &NOISE), "the sum grows");
        assert!(heldout_worse(&before, &[Prediction::Failed { failed: "diverged".into() }], &NOISE));
        assert!(!heldout_worse(&[], &[], &NOISE));
    }

    /// What the next lattice gives at the baseline θ̂ is not blamed on a cause: a best fit no
    /// better than it (weighted RSS 50 against 40) is not named; one better than it (50 against
    /// 60) is.
    #[test]
    fn a_cause_no_better_than_the_next_lattice_is_not_named() {
        let refined = |rss: f64| Refined { particles: [3, 8, 6], rss: Some(rss), failed: None, removed: 0.0 };
        let mut c = vec![fitted("a", 1e-20, -500.0, 0.30)];
        let rivals = refined(40.0);
        let d = decide(&mut c, &Grounds { refined: Some(&rivals), ..grounds(&[]) });
        assert_eq!((d.verdict, d.closest.as_deref()), (Verdict::Unexplained, Some("a")), "{d:?}");
        let worse = refined(60.0);
        let d = decide(&mut c, &Grounds { refined: Some(&worse), ..grounds(&[]) });
        assert_eq!((d.verdict, d.cause.as_deref()), (Verdict::Explained, Some("a")), "{d:?}");
    }

    /// Likewise what moving a bound gives: a best fit no better than the baseline refitted
    /// with its bounds moved (weighted RSS 50 against 40) is not named; one better (50 against
    /// 60) is.
    #[test]
    fn a_cause_no_better_than_the_relaxed_bounds_is_not_named() {
        let relaxed = |rss: f64| Relaxed { moved: Vec::new(), parameters: Vec::new(), rss, stop_reason: String::new() };
        let mut c = vec![fitted("a", 1e-20, -500.0, 0.30)];
        let rivals = relaxed(40.0);
        let d = decide(&mut c, &Grounds { relaxed: Some(&rivals), ..grounds(&[]) });
        assert_eq!((d.verdict, d.closest.as_deref()), (Verdict::Unexplained, Some("a")), "{d:?}");
        let worse = relaxed(60.0);
        let d = decide(&mut c, &Grounds { relaxed: Some(&worse), ..grounds(&[]) });
        assert_eq!((d.verdict, d.cause.as_deref()), (Verdict::Explained, Some("a")), "{d:?}");
    }
}
