//! What a calibration fits: a [`Param`] handle for every parameter any objective can set — the
//! heart model's ([`HeartParameter`]), the measurement's ([`MeasurementParameter`]) and the
//! beam's ([`BeamParameter`]) — and a fitted parameter as one value, [`Parameter`] (its handle,
//! start and bounds). Job files name parameters by their strings; those are resolved here once,
//! when the file is read, and every layer below matches handles.

use crate::calibration::measurement::MeasurementParameter;
use crate::calibration::optim::Problem;
use crate::calibration::tip_deflection::BeamParameter;
use crate::model::contraction::ContractionParameter;
use crate::model::cycle::CycleParameter;
use crate::model::heart::HeartParameter;
use crate::model::parameters::{named_serde, Named};
use crate::model::ventricle::PassiveParameter;
use crate::model::windkessel::WindkesselParameter;
use serde::{Deserialize, Serialize};

/// A parameter any calibration objective may set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Param {
    /// One of the heart model's parts.
    Heart(HeartParameter),
    /// How the recording measured the beat.
    Measurement(MeasurementParameter),
    /// The verification beam's material.
    Beam(BeamParameter),
}

impl Named for Param {
    fn all() -> Vec<Self> {
        let heart = HeartParameter::all().into_iter().map(Param::Heart);
        let measurement = MeasurementParameter::all().into_iter().map(Param::Measurement);
        heart.chain(measurement).chain(BeamParameter::all().into_iter().map(Param::Beam)).collect()
    }

    fn name(self) -> &'static str {
        match self {
            Param::Heart(p) => p.name(),
            Param::Measurement(p) => p.name(),
            Param::Beam(p) => p.name(),
        }
    }
}

named_serde!(Param);

/// A part's handle as a [`Param`] (and a heart part's as a [`HeartParameter`]).
macro_rules! into_param {
    ($($leaf:ty => $make:expr),+ $(,)?) => {
        $(impl From<$leaf> for Param {
            fn from(p: $leaf) -> Self {
                $make(p)
            }
        })+
    };
}

into_param! {
    HeartParameter => Param::Heart,
    MeasurementParameter => Param::Measurement,
    BeamParameter => Param::Beam,
    ContractionParameter => |p| Param::Heart(HeartParameter::Contraction(p)),
    WindkesselParameter => |p| Param::Heart(HeartParameter::Afterload(p)),
    PassiveParameter => |p| Param::Heart(HeartParameter::Passive(p)),
    CycleParameter => |p| Param::Heart(HeartParameter::Cycle(p)),
}

/// The recorded pressure's offset δ (kPa): a measurement parameter of a beat, and the one
/// parameter of a filling curve that is not the ventricle's.
pub const PRESSURE_OFFSET: Param = Param::Measurement(MeasurementParameter::PressureOffset);

impl Param {
    /// The heart model's handle, if it is one.
    pub fn heart(self) -> Option<HeartParameter> {
        if let Param::Heart(p) = self {
            Some(p)
        } else {
            None
        }
    }

    /// The measurement's handle, if it is one.
    pub fn measurement(self) -> Option<MeasurementParameter> {
        if let Param::Measurement(p) = self {
            Some(p)
        } else {
            None
        }
    }

    /// The beam's handle, if it is one.
    pub fn beam(self) -> Option<BeamParameter> {
        if let Param::Beam(p) = self {
            Some(p)
        } else {
            None
        }
    }

    /// The passive wall's handle, if it is one.
    pub fn passive(self) -> Option<PassiveParameter> {
        if let Param::Heart(HeartParameter::Passive(p)) = self {
            Some(p)
        } else {
            None
        }
    }

    /// Whether a beat objective sets it (the heart's and the measurement's).
    pub fn in_beat(self) -> bool {
        !matches!(self, Param::Beam(_))
    }

    /// Whether a filling objective sets it (the passive wall's, but its viscosity, which a
    /// quasi-static filling never sees, and the pressure offset).
    pub fn in_filling(self) -> bool {
        self.passive().is_some_and(|p| p != PassiveParameter::Viscosity) || self == PRESSURE_OFFSET
    }
}

/// One fitted parameter: its handle (`name` in job files), start value and bounds, each in the
/// parameter's own unit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    /// The parameter (its job-file name).
    pub name: Param,
    /// Start value.
    pub start: f64,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
}

impl Parameter {
    /// The handles of `params`, in order.
    pub fn ids(params: &[Parameter]) -> Vec<Param> {
        params.iter().map(|p| p.name).collect()
    }

    /// The start values of `params`, in order.
    pub fn starts(params: &[Parameter]) -> Vec<f64> {
        params.iter().map(|p| p.start).collect()
    }

    /// The bounded problem of fitting `params` to `data` with `weights`.
    pub fn problem(params: &[Parameter], data: Vec<f64>, weights: Vec<f64>) -> Problem {
        Problem {
            names: params.iter().map(|p| p.name.name().to_string()).collect(),
            lower: params.iter().map(|p| p.lower).collect(),
            upper: params.iter().map(|p| p.upper).collect(),
            data,
            weights,
            effective_size: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_is_one_parameter_and_reads_back() {
        let all = Param::all();
        let mut names = Param::names();
        for p in &all {
            assert_eq!(Param::from_name(p.name()), Some(*p), "{p}");
            let json = serde_json::to_string(p).unwrap();
            assert_eq!(json, format!("\"{}\"", p.name()));
            assert_eq!(serde_json::from_str::<Param>(&json).unwrap(), *p);
        }
        names.sort();
        names.dedup();
        assert_eq!(names.len(), all.len(), "a name stands for two parameters");
        let e = serde_json::from_str::<Param>("\"density\"").unwrap_err().to_string();
        assert!(e.contains("density") && e.contains("t_max_kpa"), "{e}");
    }

    #[test]
    fn each_objective_sets_its_own() {
        let beam = Param::parse("poisson_ratio").unwrap();
        assert!(!beam.in_beat() && !beam.in_filling() && beam.beam().is_some());
        assert!(PRESSURE_OFFSET.in_beat() && PRESSURE_OFFSET.in_filling());
        let t = Param::parse("t_max_kpa").unwrap();
        assert!(t.in_beat() && !t.in_filling() && t.heart().is_some());
        assert!(Param::parse("a").unwrap().in_filling());
    }
}
