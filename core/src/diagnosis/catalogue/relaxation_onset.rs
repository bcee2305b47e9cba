//! Relaxation onset: the active tension holds its peak for a delay t_h before it relaxes
//! ([`crate::model::active`]: ω = π for t0 ≤ τ < t0 + t_h, Guccione's relaxation and any decay
//! at k_r after it); t_h = 0 in the baseline. Guccione's law relaxes from its peak over
//! t_r(l) = t_r(l0) + m (l − l0), which grows with the fibres' length, so a heart that keeps
//! its pressure up through a long ejection and then relaxes quickly cannot be followed by
//! moving t0 (that moves the rise) or b (bounded by t_r(l0) > 0). It shows as a model pressure
//! that falls early in ejection and late in relaxation against the recording — where
//! `relaxation_timing` moves the peak and `relaxation_rate` speeds the fall from it.

use super::{Cause, Extension, Neutral, Range};
use crate::model::contraction::ContractionParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "relaxation_onset",
        meaning: "the active tension holds its peak longer before it relaxes than the model's law",
        parameters: vec![Extension {
            parameter: ContractionParameter::RelaxationDelay.into(),
            unit: "s",
            neutral: Neutral::Zero,
            range: Range::Absolute(0.0, 0.4),
            scale: 0.02,
        }],
    }
}
