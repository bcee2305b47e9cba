//! Asynchronous activation: the wall does not activate at once (the thesis assumes it does).
//! Activation is delayed linearly endo → epi and apex → base (`activation.linear`); the delays
//! are zero in the baseline.

use super::{Cause, Extension, Neutral, Range};

pub fn cause() -> Cause {
    let delay = |name| Extension { name, unit: "s", neutral: Neutral::Zero, range: Range::Absolute(-0.05, 0.05), scale: 0.01 };
    Cause {
        name: "asynchronous_activation",
        meaning: "the wall activates with a delay from endocardium to epicardium and from apex to base",
        parameters: vec![delay("activation_transmural_s"), delay("activation_longitudinal_s")],
    }
}
