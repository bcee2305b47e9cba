//! Relaxation duration of its own: a share ζ of the Guccione law's length dependence of the
//! relaxation duration removed ([`crate::model::active`]: t_r(l) = t_r(l0) + (1 − ζ) m (l − l0));
//! ζ = 0 in the baseline. The law's t_r = m l + b grows with the fibres' length at the slope m the
//! systolic fit sets, and t_r(l0) > 0 bounds b, so at working lengths the fastest fall it allows
//! is t_r(l0) plus several hundred ms; tension-kinetics models (Niederer et al. 2006, Land et
//! al. 2017) relax with the calcium reuptake's and the cross-bridges' time constants, nearly
//! independent of length. It shows as a model pressure that falls too slowly through late
//! ejection and isovolumic relaxation, and an ejection that ends late — where `relaxation_rate`
//! adds a first-order decay from the peak and `relaxation_onset` holds the peak.

use super::{Cause, Extension, Neutral, Range};
use crate::model::contraction::ContractionParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "relaxation_duration",
        meaning:
            "the active tension relaxes over a duration that grows less with the fibres' length than the model's law",
        parameters: vec![Extension {
            parameter: ContractionParameter::RelaxationLengthIndependence.into(),
            unit: "1",
            neutral: Neutral::Zero,
            range: Range::Absolute(0.0, 1.0),
            scale: 0.1,
        }],
    }
}
