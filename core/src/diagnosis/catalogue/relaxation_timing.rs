//! Relaxation timing: the active tension peaks and decays on another schedule than the
//! baseline's — the time to peak t0 and the intercept b of the relaxation time t_r = m l + b
//! freed (the thesis never fitted IVR).

use super::{Cause, Extension, Neutral, Range};
use crate::model::contraction::ContractionParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "relaxation_timing",
        meaning: "the active tension peaks or relaxes at other times than the model's",
        parameters: vec![
            Extension {
                parameter: ContractionParameter::T0.into(),
                unit: "s",
                neutral: Neutral::Model,
                range: Range::Relative(0.5, 2.0),
                scale: 0.1,
            },
            Extension {
                parameter: ContractionParameter::Bs.into(),
                unit: "s",
                neutral: Neutral::Model,
                range: Range::Around(0.5),
                scale: 1.0,
            },
        ],
    }
}
