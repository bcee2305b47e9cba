//! Outflow inertance: the blood between the ventricle and the aortic catheter has mass, so the
//! ventricle's pressure exceeds the catheter's by L_o dI/dt besides any loss K I|I| — the
//! unsteady term of Bernoulli's equation across the outflow tract and the valve
//! ([`crate::model::windkessel`]: P_lv = P_ao + K I|I| + L_o dI/dt, L_o = ρ ℓ/A); L_o = 0 in the
//! baseline. While the flow accelerates the ventricle runs above the aorta; once it decelerates
//! it falls below while the blood still flows forward, which no loss can do. On the ventricle
//! it acts as `arterial_inertance` does — the Windkessel's inertance, downstream of the
//! catheter — so against an LV trace alone the two are one; the aortic trace tells them apart.
//! Sizes: 2 cm of a 3 cm² outflow tract gives ≈ 7·10⁻⁸ kPa·s²/mm³ (0.4 kPa at an acceleration
//! of 6·10⁶ mm³/s²); the range is `arterial_inertance`'s.

use super::{Cause, Extension, Neutral, Range};
use crate::model::windkessel::WindkesselParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: true,
        name: "outflow_inertance",
        meaning: "the blood between the ventricle and the aortic catheter has inertia: the ventricle runs above the \
                  aorta while the outflow accelerates and below it while it decelerates",
        parameters: vec![Extension {
            parameter: WindkesselParameter::OutflowInertance.into(),
            unit: "kPa·s²/mm³",
            neutral: Neutral::Zero,
            range: Range::Absolute(0.0, 2e-6),
            scale: 5e-8,
        }],
    }
}
