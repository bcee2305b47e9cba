//! Pericardial restraint: the pericardium and the surrounding tissue hold the epicardium back,
//! a linear spring normal to it, traction −k (u·N) N ([`crate::mechanics::statics::Spring`]); k = 0 in
//! the baseline. It acts wherever the wall moves outward — filling, and less so at end-systole —
//! so it stiffens the end-diastolic state and moves the loop's right edge. Sizes: on the coarse
//! LV the epicardium moves ≈ 2 mm in filling, so k = 0.1 kPa/mm carries a fifth of the
//! end-diastolic pressure.

use super::{Cause, Extension, Neutral, Range};
use crate::model::ventricle::PassiveParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "pericardial_restraint",
        meaning: "the pericardium restrains the epicardium (a normal spring), which the free-wall model lacks",
        parameters: vec![Extension {
            parameter: PassiveParameter::Pericardium.into(),
            unit: "kPa/mm",
            neutral: Neutral::Zero,
            range: Range::Absolute(0.0, 2.0),
            scale: 0.05,
        }],
    }
}
