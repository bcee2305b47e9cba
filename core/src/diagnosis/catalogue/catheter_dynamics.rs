//! Catheter dynamics: the pressure transducer is not ideal but a second-order system
//! ([`crate::measured::transducer`]: a₂ y″ + a₁ y′ + y = p, a₂ = 1/ω_n², a₁ = 2ζ/ω_n) — a
//! fluid-filled line or a sheathed tip rings at its natural frequency after the valve events
//! and lags the pressure. Both coefficients zero in the baseline (an ideal transducer); the
//! range reaches f_n ≥ 10 Hz (a₂ ≤ 2.5·10⁻⁴ s²) and a₁ ≤ 20 ms. A fit reports a₁, a₂; f_n =
//! 1/(2π√a₂), ζ = a₁/(2√a₂). It explains ringing after sharp changes of dP/dt, which no
//! cause of the heart can; its a₁ alone is a first-order lag, which `time_lag` resembles.

use super::{Cause, Extension, Neutral, Range};
use crate::calibration::measurement::MeasurementParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "catheter_dynamics",
        meaning: "the pressure transducer rings and lags as a second-order system, not an ideal one",
        parameters: vec![
            Extension {
                parameter: MeasurementParameter::CatheterInertia.into(),
                unit: "s²",
                neutral: Neutral::Zero,
                range: Range::Absolute(0.0, 2.5e-4),
                scale: 2e-5,
            },
            Extension {
                parameter: MeasurementParameter::CatheterDamping.into(),
                unit: "s",
                neutral: Neutral::Zero,
                range: Range::Absolute(0.0, 0.02),
                scale: 2e-3,
            },
        ],
    }
}
