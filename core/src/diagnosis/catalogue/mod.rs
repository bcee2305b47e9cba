//! The catalogue of candidate causes: nested extensions of the baseline model, one file per
//! cause. Each names the parameters ψ it adds (the heart model's or the measurement's,
//! [`crate::calibration::parameter::Param::in_beat`]), the value ψ₀ at which the
//! extended model gives back the baseline exactly, and the range a fit may move ψ in. Adding a
//! cause is adding a file and a line in [`all`].

mod arterial_inertance;
mod asynchronous_activation;
mod atrial_filling;
mod catheter_dynamics;
mod epicardial_load;
mod frame_window;
mod outflow_inertance;
mod outflow_loss;
mod passive_stiffness;
mod pericardial_restraint;
mod pressure_offset;
mod reference_geometry;
mod relaxation_duration;
mod relaxation_onset;
mod relaxation_rate;
mod relaxation_timing;
mod time_lag;
mod volume_offset;
mod wall_viscosity;

use crate::calibration::measurement::Measurement;
use crate::calibration::parameter::Param;
use crate::error::{Invalid, ParameterError};
use crate::model::heart::HeartModel;
use crate::model::parameters::{Named, Parameters};

/// A candidate cause of misfit.
#[derive(Clone, Debug, PartialEq)]
pub struct Cause {
    /// Its name in job files and reports.
    pub name: &'static str,
    /// What it means, for the report.
    pub meaning: &'static str,
    /// The parameters it adds.
    pub parameters: Vec<Extension>,
    /// Whether only the aortic trace tells it from another cause (on the LV alone the outflow's
    /// inertance is the Windkessel's): left out of a diagnosis of a recording without one.
    pub needs_aortic: bool,
}

/// One parameter a cause adds.
#[derive(Clone, Debug, PartialEq)]
pub struct Extension {
    /// The parameter.
    pub parameter: Param,
    /// Unit, for reports.
    pub unit: &'static str,
    /// Where the baseline has it.
    pub neutral: Neutral,
    /// The range a fit may move it in.
    pub range: Range,
    /// A typical size (the unit's), for difference steps when ψ₀ = 0.
    pub scale: f64,
}

/// The neutral value ψ₀ of an extension.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Neutral {
    /// ψ₀ = 0: an effect the baseline does not have (an offset, a delay).
    Zero,
    /// ψ₀ = the baseline's own value — the heart model's, or the measurement's (a frame window
    /// the job sets): a parameter the baseline keeps fixed, freed.
    Model,
}

/// The bounds of an extension.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// [lower, upper] in the parameter's unit.
    Absolute(f64, f64),
    /// [lower × ψ₀, upper × ψ₀] (ψ₀ > 0).
    Relative(f64, f64),
    /// ψ₀ ± width.
    Around(f64),
}

impl Extension {
    /// ψ₀ for `model` measured by `measurement`.
    pub fn neutral_value(&self, model: &HeartModel, measurement: &Measurement) -> Result<f64, ParameterError> {
        match self.neutral {
            Neutral::Zero => Ok(0.0),
            Neutral::Model => match (self.parameter.heart(), self.parameter.measurement()) {
                (Some(p), _) => model.parameter(p),
                (None, Some(m)) => measurement.value(m),
                (None, None) => Err(ParameterError::Inapplicable {
                    name: self.parameter.name().into(),
                    why: "not a parameter of the beat or its measurement".into(),
                }),
            },
        }
    }

    /// (lower, upper) around ψ₀.
    pub fn bounds(&self, neutral: f64) -> (f64, f64) {
        match self.range {
            Range::Absolute(lo, hi) => (lo, hi),
            Range::Relative(lo, hi) => (lo * neutral, hi * neutral),
            Range::Around(w) => (neutral - w, neutral + w),
        }
    }

    /// The size that sets its difference step.
    pub fn step_scale(&self, neutral: f64) -> f64 {
        if neutral != 0.0 {
            neutral.abs()
        } else {
            self.scale
        }
    }
}

/// Every cause, in the order reports list them.
pub fn all() -> Vec<Cause> {
    vec![
        asynchronous_activation::cause(),
        arterial_inertance::cause(),
        outflow_loss::cause(),
        outflow_inertance::cause(),
        relaxation_timing::cause(),
        relaxation_rate::cause(),
        relaxation_onset::cause(),
        relaxation_duration::cause(),
        passive_stiffness::cause(),
        pericardial_restraint::cause(),
        epicardial_load::cause(),
        atrial_filling::cause(),
        wall_viscosity::cause(),
        reference_geometry::cause(),
        volume_offset::cause(),
        frame_window::cause(),
        pressure_offset::cause(),
        time_lag::cause(),
        catheter_dynamics::cause(),
    ]
}

/// The causes named, in the order given; an error names an unknown one.
pub fn named(names: &[String]) -> Result<Vec<Cause>, Invalid> {
    let every = all();
    names
        .iter()
        .map(|n| {
            every.iter().find(|c| c.name == n).cloned().ok_or_else(|| {
                let known: Vec<&str> = every.iter().map(|c| c.name).collect();
                Invalid::new("catalogue", format!("unknown cause `{n}`; the catalogue: {known:?}"))
            })
        })
        .collect()
}
