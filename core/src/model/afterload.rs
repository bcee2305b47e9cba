//! The afterload the ventricle ejects into: the three-element Windkessel today (3.35,
//! [`crate::model::windkessel`]), behind one type so another arterial model is another variant. Each
//! step of ejection the afterload gives the LV pressure as an affine function of the cavity
//! volume at the step's end, which the beat solves together with the mechanics.

use crate::error::Invalid;
use crate::mechanics::side::SideCondition;
use crate::model::parameters::{ParameterError, Parameters};
use crate::model::windkessel::{History, StepRelation, Windkessel, WindkesselParameter};
use serde::{Deserialize, Serialize};

/// An arterial model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Afterload {
    /// The three-element Windkessel (Table 7.12 with R = 1.2e-4 kPa·s/mm³ by default).
    Windkessel(Windkessel),
}

impl Default for Afterload {
    fn default() -> Self {
        Afterload::Windkessel(Windkessel::default())
    }
}

impl Afterload {
    /// Checks every field; the message names it as in the job file (`windkessel.…`).
    pub fn validate(&self) -> Result<(), Invalid> {
        match self {
            Afterload::Windkessel(w) => w.validate().map_err(|e| Invalid::from(e).within("windkessel")),
        }
    }

    /// The step relation for a step `h` (s) from the histories of V (mm³), P_c (kPa) and the
    /// outflow I (mm³/s).
    pub fn step(&self, h: f64, volume: &History, capacitor: &History, flow: &History) -> StepRelation {
        match self {
            Afterload::Windkessel(w) => w.step(h, volume, capacitor, flow),
        }
    }

    /// The step's side condition on P_lv and V at its end for the step relation `relation`:
    /// P_lv = a + b V, plus the outflow's loss where there is one.
    pub fn side(&self, relation: &StepRelation) -> SideCondition {
        match self {
            Afterload::Windkessel(w) => relation.side(w),
        }
    }

    /// Whether the pressure differs between the ventricle and the aortic catheter (K ≠ 0 or
    /// L_o ≠ 0).
    pub fn loses_pressure(&self) -> bool {
        match self {
            Afterload::Windkessel(w) => {
                w.outflow_loss_kpa_s2_per_mm6 != 0.0 || w.outflow_inertance_kpa_s2_per_mm3 != 0.0
            }
        }
    }

    /// The outflow inertance L_o between the ventricle and the aortic catheter (kPa·s²/mm³).
    pub fn outflow_inertance(&self) -> f64 {
        match self {
            Afterload::Windkessel(w) => w.outflow_inertance_kpa_s2_per_mm3,
        }
    }

    /// P_lv − P_ao (kPa) at the outflow I (mm³/s): the pressure lost between the ventricle and
    /// the aortic catheter.
    pub fn outflow_loss(&self, flow: f64) -> f64 {
        match self {
            Afterload::Windkessel(w) => w.outflow_loss(flow),
        }
    }

    /// The proximal pressure (kPa) `elapsed_s` after a valve event at which it was `at_event_kpa`,
    /// the valve closed: no flow passes the characteristic resistance or the inertance, so the
    /// compliance discharges through the peripheral resistance, P = P_event exp(−elapsed/RC)
    /// (3.35 with I = 0). A negative `elapsed_s` runs it back in time (the diastole before an
    /// opening).
    pub fn closed_valve_pressure(&self, at_event_kpa: f64, elapsed_s: f64) -> f64 {
        match self {
            Afterload::Windkessel(w) => {
                at_event_kpa * (-elapsed_s / (w.resistance_kpa_s_per_mm3 * w.compliance_mm3_per_kpa)).exp()
            }
        }
    }

    /// The Windkessel, if that is the model.
    pub fn windkessel(&self) -> Option<&Windkessel> {
        match self {
            Afterload::Windkessel(w) => Some(w),
        }
    }
}

impl Parameters for Afterload {
    type Id = WindkesselParameter;

    fn slot(&mut self, id: WindkesselParameter) -> Result<&mut f64, ParameterError> {
        match self {
            Afterload::Windkessel(w) => w.slot(id),
        }
    }
}
