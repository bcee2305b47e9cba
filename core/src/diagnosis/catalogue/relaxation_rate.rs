//! Relaxation with its own time constant: after its peak the active tension decays at a rate
//! k_r = 1/τ_r of its own on top of the Guccione law's cosine
//! ([`crate::model::active`]: C_t · exp(−k_r (τ − t0))); k_r = 0 in the baseline. The law ties
//! its decay to the relaxation duration t_r = m l + b, whose slope the systolic fit sets from
//! ejection; tension-kinetics models (Niederer et al. 2006; Land et al. 2017) decay first-order
//! with the calcium transient's reuptake and the cross-bridges' detachment, at τ ≈ 30–100 ms
//! in large mammals. It shows as pressure that falls faster (or a longer isovolumic relaxation
//! that ends sooner) than the model's, with the peak unmoved — where `relaxation_timing`
//! moves the peak.

use super::{Cause, Extension, Neutral, Range};
use crate::model::contraction::ContractionParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "relaxation_rate",
        meaning: "the active tension decays after its peak faster than the model's law, at a time constant of its own",
        parameters: vec![Extension {
            parameter: ContractionParameter::RelaxationRate.into(),
            unit: "1/s",
            neutral: Neutral::Zero,
            range: Range::Absolute(0.0, 100.0),
            scale: 5.0,
        }],
    }
}
