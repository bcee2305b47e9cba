//! Passive stiffness: the wall's stiffness scale A of the Usyk law freed in the beat, so the
//! end-diastolic state (and every filling) depends on θ.

use super::{Cause, Extension, Neutral, Range};
use crate::model::ventricle::PassiveParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "passive_stiffness",
        meaning: "the wall is stiffer or softer than the model's, which moves the whole loop along the volume axis",
        parameters: vec![Extension {
            parameter: PassiveParameter::A.into(),
            unit: "kPa",
            neutral: Neutral::Model,
            range: Range::Relative(0.25, 4.0),
            scale: 0.3,
        }],
    }
}
