//! Outflow pressure loss: the ventricle loses pressure to its outflow — a Bernoulli drop
//! K I|I| across the aortic valve, the outflow tract or a narrowing — so its pressure runs above
//! the aorta's while it ejects, the more the faster it ejects
//! ([`crate::model::windkessel`]: P_lv = P_ao + K I|I|, K = ρ/(2A²) for an effective orifice
//! area A); K = 0 in the baseline. Against an LV trace alone it shows as pressure that follows
//! the square of the outflow; with an aortic trace as the gap between the two. Sizes: a healthy
//! 3 cm² valve has K ≈ 6·10⁻¹² kPa·s²/mm⁶ (0.5 kPa at 300 ml/s); the range reaches a 0.2 cm²
//! stenosis.

use super::{Cause, Extension, Neutral, Range};
use crate::model::windkessel::WindkesselParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "outflow_loss",
        meaning:
            "the ventricle loses pressure to its outflow (valve or outflow tract), growing with the square of the flow",
        parameters: vec![Extension {
            parameter: WindkesselParameter::OutflowLoss.into(),
            unit: "kPa·s²/mm⁶",
            neutral: Neutral::Zero,
            range: Range::Absolute(0.0, 1e-9),
            scale: 5e-12,
        }],
    }
}
