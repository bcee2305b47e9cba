//! Frame window: each volume frame averages the cavity volume over an acquisition window other
//! than the one the job assumes ([`crate::measured::instrument::volume_means`]) — a real-time
//! MRI frame is acquired over tens of milliseconds, longer than either isovolumic phase, so a
//! point-sample comparison reads the window's smoothing of the volume's corners as a timing or
//! volume error. The window (`volume_window_s`, s) freed at the job's value: zero (a point
//! sample, on its lower bound) for a recording the job takes as sampled at instants.

use super::{Cause, Extension, Neutral, Range};
use crate::calibration::measurement::MeasurementParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "frame_window",
        meaning: "each volume frame averages the volume over a longer (or shorter) window than assumed",
        parameters: vec![Extension {
            parameter: MeasurementParameter::VolumeWindow.into(),
            unit: "s",
            neutral: Neutral::Model,
            range: Range::Absolute(0.0, 0.2),
            scale: 0.02,
        }],
    }
}
