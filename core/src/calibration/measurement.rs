//! How a recording measured the simulated beat: the instruments' offsets, the pressures' lag,
//! and their operators (each volume frame's acquisition window, the catheters' low-pass) — the
//! measurement model a beat's outputs pass through before they are compared (DESIGN §9).

use crate::measured::instrument::Stamp;
use crate::measured::transducer::Transducer;
use crate::model::parameters::{parameter_table, ParameterError, Parameters};
use serde::{Deserialize, Serialize};

/// How a recording relates to the simulated beat: additive offsets of the recorded signals
/// (a pressure transducer's zero, a volume calibration's intercept), a delay of the
/// recorded pressures behind the volume (sensor or filter lag), and the instruments' own
/// operators ([`crate::measured::instrument`]): each volume frame the mean over its acquisition
/// window, the catheter pressures low-passed. All zero: the recording is the beat plus noise.
/// These are parameters of the objective, not of the heart: the diagnosis's measurement causes
/// fit them. The LV and aortic catheters share the offset, the lag and the transducer's
/// dynamics (one pressure system, zeroed together: at the aortic valve's opening the two read
/// alike).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Measurement {
    /// Added to every simulated pressure (kPa).
    pub pressure_offset_kpa: f64,
    /// Added to every simulated volume (mm³).
    pub volume_offset_mm3: f64,
    /// The recorded pressure at t is the beat's at t − lag (s); the volume is not delayed.
    pub pressure_lag_s: f64,
    /// Each volume frame's acquisition window W (s): the frame is the mean volume over it. 0:
    /// a point sample.
    #[serde(skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub volume_window_s: f64,
    /// Where a frame's stamp lies in its window (default: the centre).
    #[serde(skip_serializing_if = "is_centre")]
    pub volume_stamp: Stamp,
    /// The catheter pressures' low-pass: the standard deviation (s) of the Gaussian the data
    /// were filtered with ([`crate::measured::instrument::filter_sigma_s`]); the model's
    /// pressures pass through the same filter. 0: unfiltered.
    #[serde(skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub pressure_filter_s: f64,
    /// The catheters' transducer a₂ y″ + a₁ y′ + y = p ([`crate::measured::transducer`]): a₁ =
    /// 2ζ/ω_n (s). 0 with `catheter_inertia_s2`: an ideal transducer.
    #[serde(skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub catheter_damping_s: f64,
    /// a₂ = 1/ω_n² (s²).
    #[serde(skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub catheter_inertia_s2: f64,
}

fn is_centre(s: &Stamp) -> bool {
    *s == Stamp::Centre
}

impl Measurement {
    /// The catheters' transducer.
    pub fn transducer(&self) -> Transducer {
        Transducer { damping_s: self.catheter_damping_s, inertia_s2: self.catheter_inertia_s2 }
    }

    /// True when the recording is the beat itself.
    pub fn is_neutral(&self) -> bool {
        *self == Measurement::default()
    }
}

parameter_table! {
    /// The measurement's fittable parameters (its fields).
    pub enum MeasurementParameter {
        /// The pressures' offset (kPa).
        PressureOffset = "pressure_offset_kpa",
        /// The volume's offset (mm³).
        VolumeOffset = "volume_offset_mm3",
        /// The pressures' lag behind the volume (s).
        PressureLag = "pressure_lag_s",
        /// The volume frames' acquisition window (s).
        VolumeWindow = "volume_window_s",
        /// The catheters' a₁ = 2ζ/ω_n (s).
        CatheterDamping = "catheter_damping_s",
        /// The catheters' a₂ = 1/ω_n² (s²).
        CatheterInertia = "catheter_inertia_s2",
    }
}

impl Parameters for Measurement {
    type Id = MeasurementParameter;

    fn slot(&mut self, id: MeasurementParameter) -> Result<&mut f64, ParameterError> {
        use MeasurementParameter as P;
        Ok(match id {
            P::PressureOffset => &mut self.pressure_offset_kpa,
            P::VolumeOffset => &mut self.volume_offset_mm3,
            P::PressureLag => &mut self.pressure_lag_s,
            P::VolumeWindow => &mut self.volume_window_s,
            P::CatheterDamping => &mut self.catheter_damping_s,
            P::CatheterInertia => &mut self.catheter_inertia_s2,
        })
    }
}
