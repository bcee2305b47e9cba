//! Asynchronous activation: the wall does not activate at once (the thesis assumes it does).
//! Activation is delayed linearly from apex to base (`activation.linear`,
//! `per_longitudinal_s`); the delay is zero in the baseline.
//!
//! The endocardium → epicardium delay (`activation_transmural_s`) is a model parameter too but
//! not part of this cause: from the cavity's pressure and volume alone it is confounded with
//! the apex → base delay (on the coarse LV of `tests/diagnosis.rs` a fit of both to a beat with
//! a 22 ms apex → base delay returned 12 ms of each with standard errors of 0.005–0.03 ms —
//! the two directions trade off along a valley the linearised errors do not see).

use super::{Cause, Extension, Neutral, Range};
use crate::model::contraction::ContractionParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "asynchronous_activation",
        meaning: "the wall activates later towards the base than at the apex",
        parameters: vec![Extension {
            parameter: ContractionParameter::LongitudinalDelay.into(),
            unit: "s",
            neutral: Neutral::Zero,
            range: Range::Absolute(-0.05, 0.05),
            scale: 0.01,
        }],
    }
}
