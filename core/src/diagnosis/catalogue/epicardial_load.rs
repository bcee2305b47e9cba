//! Epicardial load: the right ventricle and the pericardium press on the epicardium with a
//! pressure that rises and falls with the LV's over the beat — the septum shares the LV's
//! contraction and the pericardial pressure follows the heart's filling — modelled as a follower
//! pressure κ P on the epicardium ([`crate::model::ventricle::PassiveVentricle`],
//! `epicardial_pressure_ratio`); κ = 0, a free epicardium, in the baseline. Unlike the
//! pericardium's spring (which acts where the wall moves outward, so mostly in filling) it loads
//! the wall in every phase in proportion to the cavity pressure: the transmural pressure the
//! wall carries falls by ≈ κ (R_o/R_i)² P, so the filled volume is smaller at the same EDP and
//! the same tension ejects against less, the wall's thick outer layers more. Sizes: the RV's
//! systolic pressure is ≈ 0.2 of the LV's and the pericardial pressure at end-diastole up to a
//! third of the EDP; the range stops below the epicardium carrying the cavity's whole pressure.

use super::{Cause, Extension, Neutral, Range};
use crate::model::ventricle::PassiveParameter;

pub fn cause() -> Cause {
    Cause {
        needs_aortic: false,
        name: "epicardial_load",
        meaning: "the right ventricle and the pericardium load the epicardium with a pressure that follows the LV's over the beat",
        parameters: vec![Extension {
            parameter: PassiveParameter::EpicardialLoad.into(),
            unit: "1",
            neutral: Neutral::Zero,
            range: Range::Absolute(0.0, 0.6),
            scale: 0.05,
        }],
    }
}
