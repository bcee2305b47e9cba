//! Volume offset: the recorded volume is off by a constant (a volume calibration's intercept,
//! the conductance catheter's parallel conductance).

use super::{Cause, Extension, Neutral, Range};
use crate::calibration::measurement::MeasurementParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "volume_offset",
        meaning: "the recorded volume is off by a constant",
        parameters: vec![Extension {
            parameter: MeasurementParameter::VolumeOffset.into(),
            unit: "mm³",
            neutral: Neutral::Zero,
            range: Range::Absolute(-30_000.0, 30_000.0),
            scale: 1000.0,
        }],
    }
}
