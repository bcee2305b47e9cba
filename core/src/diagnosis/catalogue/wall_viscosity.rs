//! Wall viscosity: the myocardium resists the rate of its deformation — a Kelvin–Voigt dashpot
//! S += η Ė in parallel with the passive law ([`crate::mechanics::material::dashpot`]); η = 0 in
//! the baseline. It acts where the wall moves fast: it holds the volume back in rapid filling
//! (the within-beat filling compliance lower than the end-diastolic one, which a quasi-static
//! EDPVR cannot show) and opposes shortening in ejection. Sizes: on the coarse 2 × (6 × 4 + 1)
//! wall η = 0.5 kPa·s lowers the peak pressure by 1.7 kPa (of 23.7) and moves the volume by up to
//! 5.6 ml through ejection and IVR; the range's 5 kPa·s is far beyond what a beat tolerates.

use super::{Cause, Extension, Neutral, Range};
use crate::model::ventricle::PassiveParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "wall_viscosity",
        meaning: "the wall resists the rate of deformation (a viscous stress), which the elastic model lacks",
        parameters: vec![Extension {
            parameter: PassiveParameter::Viscosity.into(),
            unit: "kPa·s",
            neutral: Neutral::Zero,
            range: Range::Absolute(0.0, 5.0),
            scale: 0.1,
        }],
    }
}
