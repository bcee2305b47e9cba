//! Time lag: the recorded pressure runs behind (or ahead of) the recorded volume — a fluid-
//! filled line's or a filter's delay, or two signals aligned by hand.

use super::{Cause, Extension, Neutral, Range};
use crate::calibration::measurement::MeasurementParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "time_lag",
        meaning: "the recorded pressure is delayed against the recorded volume",
        parameters: vec![Extension {
            parameter: MeasurementParameter::PressureLag.into(),
            unit: "s",
            neutral: Neutral::Zero,
            range: Range::Absolute(-0.04, 0.04),
            scale: 0.002,
        }],
    }
}
