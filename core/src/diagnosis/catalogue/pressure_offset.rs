//! Pressure offset: the recorded pressure is off by a constant (a transducer zeroed at the
//! wrong height, a drifting zero).

use super::{Cause, Extension, Neutral, Range};
use crate::calibration::measurement::MeasurementParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "pressure_offset",
        meaning: "the recorded pressure is off by a constant",
        parameters: vec![Extension {
            parameter: MeasurementParameter::PressureOffset.into(),
            unit: "kPa",
            neutral: Neutral::Zero,
            range: Range::Absolute(-5.0, 5.0),
            scale: 0.1,
        }],
    }
}
