//! Reference geometry: the unloaded ventricle is larger or smaller than the model's — every
//! length of the reference wall × s ([`crate::model::geometry::TruncatedEllipsoid::scaled`]), the cavity
//! volume × s³; s = 1 in the baseline. Each value of s is a new wall, discretised anew. It moves
//! the whole loop along the volume axis, end-diastole more than end-systole, unlike an additive
//! volume offset which moves both alike.

use super::{Cause, Extension, Neutral, Range};
use crate::model::ventricle::PassiveParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "reference_geometry",
        meaning: "the unloaded cavity is larger or smaller than the model's reference geometry",
        parameters: vec![Extension {
            parameter: PassiveParameter::ReferenceScale.into(),
            unit: "",
            neutral: Neutral::Model,
            range: Range::Relative(0.8, 1.25),
            scale: 1.0,
        }],
    }
}
