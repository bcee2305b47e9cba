//! Diagnosis (DESIGN §9): given a recorded beat, what the calibrated model gets wrong, which
//! cause of a catalogue of nested extensions explains it, and what fitting that cause gains.
//!
//! 1. **Baseline fit** of θ by the projected LM method, weighted by the noise, continued past
//!    the job's reduction criterion where that stopped it short of an optimum; each θ it ends
//!    on a bound tested for whether the data pull it past, and refitted with those bounds moved
//!    where they do ([`bounds`]).
//! 2. **Noise from the data** ([`noise`]): each signal's σ̂ from its third differences, so
//!    "the fit is at the noise" is a test ([`lack_of_fit`]): the ratio RSS_q/σ̂_q²/(n_q − p_q)
//!    of each signal against its null distribution simulated for the fit's own design.
//! 3. **Where** ([`report`]): per quantity and phase, the mean misfit, a timing shift and a
//!    runs test of the residual signs, the largest in words.
//! 4. **Ranking** by the score test ([`score`]) of every candidate at the baseline fit, from
//!    one batch of sensitivity columns (θ's and every ψ's), Holm-corrected for the number of
//!    candidates.
//! 5. **Extended fits** of the best candidates, each from the best of the baseline's solution,
//!    its Gauss–Newton one-step points and a coarse profile over ψ at the job's θ₀ ([`start`]),
//!    all in one batch; the fits side by side, every fit's batch of an iteration in one
//!    dispatch ([`crate::calibration::optim::minimise_side_by_side`]); the F form of the
//!    likelihood-ratio test (the extended fit's residual variance, the χ² mixture at a bound),
//!    ΔAIC and ΔBIC (n ln(RSS₁/RSS₀) + k·{2, ln n}), RMS before and after, here and on held-out
//!    beats.
//! 6. **Verdict**: `explained` — the best candidate by BIC is significant, preferred by BIC,
//!    leaves no lack of fit and fits better than the baseline θ̂ does on the next finer lattice
//!    ([`refinement`]: no cause is named for what the discretisation gives) and than the
//!    baseline with its bounds moved ([`bounds`]); `no_misfit` — no lack of fit and no significant candidate;
//!    `unexplained` otherwise. Candidates within 2 of the best BIC that are significant too are
//!    named as alternatives.
//!
//! Every simulation goes through an [`Evaluators`]' evaluator in batches, so the diagnosis
//! runs in-process or on workers with the same result, and each point is simulated once
//! ([`remembered`]): a point asked again is answered from memory.
//!
//! The top layer: imports [`crate::calibration`], [`crate::measured`], [`crate::model`] and
//! the layers below them.

pub mod bounds;
pub mod catalogue;
pub mod confounding;
mod extension;
pub mod forward;
pub mod lack_of_fit;
mod linear;
pub mod noise;
mod procedure;
mod ranking;
pub mod refinement;
mod remembered;
pub mod report;
pub mod score;
mod sensitivity;
mod setup;
pub mod signals;
mod space;
mod start;
pub mod statistics;
pub mod verdict;

pub use procedure::diagnose;
pub use report::Diagnosis;
pub use setup::{DiagnosisError, Evaluators, Heldout, Setup};
