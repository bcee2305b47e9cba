//! Arterial inertance: the blood in the proximal aorta has mass, so the pressure the ventricle
//! ejects against includes L dI/dt — a four-element Windkessel with the inertance in series
//! with the characteristic resistance ([`crate::model::windkessel`]); L = 0 in the baseline. It
//! shows where the flow accelerates and decelerates: early and late ejection. Sizes: the
//! coarse LV's outflow accelerates at ≈ 10⁷ mm³/s², so L = 10⁻⁷ kPa·s²/mm³ adds ≈ 1 kPa
//! early in ejection.

use super::{Cause, Extension, Neutral, Range};
use crate::model::windkessel::WindkesselParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "arterial_inertance",
        meaning: "the arterial load has inertia (a four-element Windkessel), which the three-element model lacks",
        parameters: vec![Extension {
            parameter: WindkesselParameter::Inertance.into(),
            unit: "kPa·s²/mm³",
            neutral: Neutral::Zero,
            range: Range::Absolute(0.0, 2e-6),
            scale: 5e-8,
        }],
    }
}
