//! Atrial filling: the ventricle refills from the atrium through the mitral valve's resistance,
//! inflow (P_a − P)/R_mv, with the refilling's pressure — the measured diastolic pressure, or
//! the ramp — as the atrium's ([`crate::model::cycle::CycleSettings`],
//! `mitral_resistance_kpa_s_per_mm3`); R_mv = 0, the ventricle at that pressure, in the
//! baseline. It acts in refilling only: while the wall recoils and fills fast (the E wave) the
//! cavity's pressure falls below the atrium's by R_mv V′ and the volume lags it. Sizes: a
//! normal valve drops ≈ 0.1–0.3 kPa at an E-wave inflow of ≈ 300 ml/s (R_mv ≈ 10⁻⁶ kPa·s/mm³),
//! a stenosed one several times that; the range reaches a severe stenosis.

use super::{Cause, Extension, Neutral, Range};
use crate::model::cycle::CycleParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "atrial_filling",
        meaning:
            "the ventricle refills from the atrium through the mitral valve's resistance, not at the atrium's pressure",
        parameters: vec![Extension {
            parameter: CycleParameter::MitralResistance.into(),
            unit: "kPa·s/mm³",
            neutral: Neutral::Zero,
            range: Range::Absolute(0.0, 5e-5),
            scale: 1e-6,
        }],
    }
}
