//! A heart model composed of its parts, as fenicsx-pulse composes
//! `CardiacModel(material, active, compressibility)`: the passive ventricle (wall,
//! discretisation, material, fibres, base conditions), the contraction (active law and
//! activation), the afterload and the cycle settings. [`Heart`] prepares it for beats.
//!
//! Each part owns its fittable parameters ([`Parameters`]); the model's list is theirs in
//! order: contraction, afterload, passive ventricle. The end-diastolic state is keyed on the
//! values it depends on ([`FillingKey`]): the whole passive part, the contraction only where it
//! acts at t = 0, and the filling settings — so a field added to a part is in the key.
//!
//! In job files the model keeps the flat shape it always had (`geometry`, …, `active`,
//! `activation`, `rest_sarcomere_um`, `windkessel`, `cycle`), converted by [`ModelFile`], so
//! every job file and every objective hash stays what it was.
//!
//! ```
//! use lvcal_core::model::heart::HeartModel;
//! // The thesis's model on a coarse lattice; a calibration sets parameters by name, each in the
//! // part that owns it.
//! let model = HeartModel::thesis([2, 6, 4]);
//! use lvcal_core::model::parameters::Named;
//! use lvcal_core::model::heart::HeartParameter;
//! let ids = [HeartParameter::parse("t_max_kpa").unwrap(), HeartParameter::parse("resistance_kpa_s_per_mm3").unwrap()];
//! let stiffer = model.with_parameters(&ids, &[100.0, 2e-4]).unwrap();
//! assert_eq!(stiffer.parameter(ids[0]).unwrap(), 100.0);
//! // A systolic parameter leaves the end-diastolic state alone.
//! assert_eq!(stiffer.filling_key(), model.filling_key());
//! // Job files keep their flat shape.
//! let json = serde_json::to_value(&model).unwrap();
//! assert!(json.get("windkessel").is_some() && json.get("cycle").is_some());
//! ```

mod beat;
mod steps;

pub use beat::Heart;

use crate::mechanics::material::UsykParams;
use crate::mechanics::solver::NewtonSettings;
use crate::mechanics::statics::default_penalty;
use crate::model::active::{Activation, ActiveLaw};
use crate::model::afterload::Afterload;
use crate::model::contraction::{Contraction, ContractionParameter};
use crate::model::cycle::{CycleParameter, CycleSettings};
use crate::model::fibres::FibreField;
use crate::model::geometry::TruncatedEllipsoid;
use crate::model::parameters::{named_serde, Named, ParameterError, Parameters};
use crate::model::ventricle::{PassiveParameter, PassiveVentricle, VentricleError};
use crate::model::windkessel::{Windkessel, WindkesselParameter};
use crate::numerics::discretisation::{Discretisation, Settings};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A left-ventricle model for beats (lengths mm, pressures kPa, times s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(from = "ModelFile", into = "ModelFile")]
pub struct HeartModel {
    /// Wall, discretisation, passive law, fibres, base conditions.
    pub ventricle: PassiveVentricle,
    /// Active law, activation, sarcomere rest lengths.
    pub contraction: Contraction,
    /// What the ventricle ejects into.
    pub afterload: Afterload,
    /// Valve pressures, filling, time stepping of the beat.
    pub cycle: CycleSettings,
}

impl HeartModel {
    /// The thesis's model on `particles` = [transmural, rings, around], with the defaults of
    /// every part.
    pub fn thesis(particles: [usize; 3]) -> Self {
        Self {
            ventricle: PassiveVentricle::thesis(particles),
            contraction: Contraction::default(),
            afterload: Afterload::default(),
            cycle: CycleSettings::default(),
        }
    }

    /// The 363-particle preset: 3 × (15 × 8 + 1).
    pub fn preset_363() -> Self {
        Self::thesis([3, 15, 8])
    }

    /// The 2884-particle preset: 4 × (30 × 24 + 1).
    pub fn preset_2884() -> Self {
        Self::thesis([4, 30, 24])
    }

    /// Checks every part, naming the field.
    pub fn validate(&self) -> Result<(), VentricleError> {
        self.ventricle.validate()?;
        self.contraction.validate()?;
        self.afterload.validate()?;
        self.cycle.validate()?;
        Ok(())
    }

    /// Particles, shape functions and quadrature of the wall (reusable across beats).
    pub fn discretise(&self) -> Result<Arc<Discretisation>, VentricleError> {
        self.validate()?;
        self.ventricle.discretise()
    }

    /// Displacement, fibre strain, sarcomere length and fibre stress at every particle for the
    /// displacement coefficients `u` (the passive wall's fields, read against this model's
    /// sarcomere rest lengths).
    pub fn particle_fields(
        &self,
        disc: &Discretisation,
        u: &[f64],
    ) -> Result<Vec<crate::model::ventricle::ParticleField>, VentricleError> {
        self.ventricle.particle_fields(disc, u, |xi0| self.contraction.sarcomere_rest_length(xi0))
    }

    /// The current value of the parameter `id`.
    pub fn parameter(&self, id: HeartParameter) -> Result<f64, ParameterError> {
        match id {
            HeartParameter::Contraction(p) => self.contraction.value(p),
            HeartParameter::Afterload(p) => self.afterload.value(p),
            HeartParameter::Passive(p) => self.ventricle.value(p),
            HeartParameter::Cycle(p) => self.cycle.value(p),
        }
    }

    /// The model with the parameters `ids` set to θ, each by the part that owns it, validated.
    pub fn with_parameters(&self, ids: &[HeartParameter], theta: &[f64]) -> Result<HeartModel, VentricleError> {
        use HeartParameter as H;
        let mut model = self.clone();
        let contraction = owned(ids, theta, |id| if let H::Contraction(p) = id { Some(p) } else { None });
        let afterload = owned(ids, theta, |id| if let H::Afterload(p) = id { Some(p) } else { None });
        let passive = owned(ids, theta, |id| if let H::Passive(p) = id { Some(p) } else { None });
        let cycle = owned(ids, theta, |id| if let H::Cycle(p) = id { Some(p) } else { None });
        model.contraction.set(&contraction)?;
        model.afterload.set(&afterload)?;
        model.ventricle.set(&passive)?;
        model.cycle.set(&cycle)?;
        model.validate()?;
        Ok(model)
    }

    /// What the end-diastolic state depends on, as values.
    pub fn filling_key(&self) -> FillingKey {
        let c = &self.cycle;
        FillingKey {
            // The filling is quasi-static: the wall's viscosity does not act on it.
            ventricle: PassiveVentricle { wall_viscosity_kpa_s: 0.0, ..self.ventricle.clone() },
            contraction: self.contraction.acts_at_end_diastole().then_some(self.contraction),
            end_diastolic_pressure_kpa: c.end_diastolic_pressure_kpa,
            filling_steps: c.filling_steps,
            newton_rtol: c.newton_rtol,
        }
    }
}

/// A parameter of the heart model: the handle of the part that owns it. The model's list is
/// its parts' in order: contraction, afterload, passive ventricle, cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum HeartParameter {
    /// The active law's or the activation's.
    Contraction(ContractionParameter),
    /// The afterload's.
    Afterload(WindkesselParameter),
    /// The passive wall's.
    Passive(PassiveParameter),
    /// The cycle's (its valves).
    Cycle(CycleParameter),
}

impl Named for HeartParameter {
    fn all() -> Vec<Self> {
        let contraction = ContractionParameter::all().into_iter().map(HeartParameter::Contraction);
        let afterload = WindkesselParameter::all().into_iter().map(HeartParameter::Afterload);
        let passive = PassiveParameter::all().into_iter().map(HeartParameter::Passive);
        contraction
            .chain(afterload)
            .chain(passive)
            .chain(CycleParameter::all().into_iter().map(HeartParameter::Cycle))
            .collect()
    }

    fn name(self) -> &'static str {
        match self {
            HeartParameter::Contraction(p) => p.name(),
            HeartParameter::Afterload(p) => p.name(),
            HeartParameter::Passive(p) => p.name(),
            HeartParameter::Cycle(p) => p.name(),
        }
    }
}

named_serde!(HeartParameter);

impl From<ContractionParameter> for HeartParameter {
    fn from(p: ContractionParameter) -> Self {
        HeartParameter::Contraction(p)
    }
}

impl From<WindkesselParameter> for HeartParameter {
    fn from(p: WindkesselParameter) -> Self {
        HeartParameter::Afterload(p)
    }
}

impl From<PassiveParameter> for HeartParameter {
    fn from(p: PassiveParameter) -> Self {
        HeartParameter::Passive(p)
    }
}

impl From<CycleParameter> for HeartParameter {
    fn from(p: CycleParameter) -> Self {
        HeartParameter::Cycle(p)
    }
}

/// The pairs of `ids`/`theta` that one part owns (`part` gives its handle), in their order.
fn owned<P>(ids: &[HeartParameter], theta: &[f64], part: impl Fn(HeartParameter) -> Option<P>) -> Vec<(P, f64)> {
    ids.iter().zip(theta).filter_map(|(&id, &v)| Some((part(id)?, v))).collect()
}

/// What the end-diastolic state of a [`HeartModel`] depends on: equal keys mean bit-identical
/// fillings.
#[derive(Clone, Debug, PartialEq)]
pub struct FillingKey {
    /// The whole passive part.
    pub ventricle: PassiveVentricle,
    /// The contraction, where it can act at t = 0 ([`Contraction::acts_at_end_diastole`]).
    pub contraction: Option<Contraction>,
    /// The filling's target pressure (kPa), its pressure steps and Newton tolerance.
    pub end_diastolic_pressure_kpa: f64,
    pub filling_steps: usize,
    pub newton_rtol: f64,
}

/// The job-file shape of a [`HeartModel`]: one flat object, as it has always been.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// The wall.
    pub geometry: TruncatedEllipsoid,
    /// Particles `[transmural, rings, around]`, supports and quadrature.
    pub discretisation: Settings,
    /// Passive law (Table 7.4 by default).
    #[serde(default)]
    pub material: UsykParams,
    /// Fibre architecture (Table 4.3 by default).
    #[serde(default)]
    pub fibres: FibreField,
    /// Dimensionless penalty γ of the base conditions (1000 by default).
    #[serde(default = "default_penalty")]
    pub penalty: f64,
    /// Newton settings.
    #[serde(default)]
    pub newton: NewtonSettings,
    /// Pericardial restraint k (kPa/mm), a spring normal to the epicardium (0: none).
    #[serde(default, skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub pericardial_stiffness_kpa_per_mm: f64,
    /// Scale of the unloaded reference geometry (dimensionless, 1 by default).
    #[serde(
        default = "crate::model::parameters::neutral::one",
        skip_serializing_if = "crate::model::parameters::neutral::is_one"
    )]
    pub reference_scale: f64,
    /// Viscosity η of the wall (kPa·s), a dashpot in parallel with the passive law (0: none).
    #[serde(default, skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub wall_viscosity_kpa_s: f64,
    /// Epicardial pressure as a fraction of the cavity's (dimensionless, 0: a free epicardium).
    #[serde(default, skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub epicardial_pressure_ratio: f64,
    /// Active law (Guccione: Table 7.11 with T_max = 90 kPa by default).
    #[serde(default)]
    pub active: ActiveLaw,
    /// Local activation time (synchronous at t = 0 by default).
    #[serde(default)]
    pub activation: Activation,
    /// Sarcomere rest length l_R (µm) at the endocardium and epicardium (1.78, 1.91).
    #[serde(default = "default_rest_sarcomere")]
    pub rest_sarcomere_um: [f64; 2],
    /// Afterload (Table 7.12 with R = 1.2e-4 kPa·s/mm³ by default).
    #[serde(default)]
    pub windkessel: Windkessel,
    /// Valve pressures, filling, time stepping of the beat.
    #[serde(default)]
    pub cycle: CycleSettings,
}

fn default_rest_sarcomere() -> [f64; 2] {
    Contraction::default().rest_sarcomere_um
}

impl From<ModelFile> for HeartModel {
    fn from(f: ModelFile) -> Self {
        let ModelFile {
            geometry,
            discretisation,
            material,
            fibres,
            penalty,
            newton,
            pericardial_stiffness_kpa_per_mm,
            reference_scale,
            wall_viscosity_kpa_s,
            epicardial_pressure_ratio,
            ..
        } = f;
        Self {
            ventricle: PassiveVentricle {
                geometry,
                discretisation,
                material,
                fibres,
                penalty,
                newton,
                pericardial_stiffness_kpa_per_mm,
                reference_scale,
                wall_viscosity_kpa_s,
                epicardial_pressure_ratio,
            },
            contraction: Contraction {
                law: f.active,
                activation: f.activation,
                rest_sarcomere_um: f.rest_sarcomere_um,
            },
            afterload: Afterload::Windkessel(f.windkessel),
            cycle: f.cycle,
        }
    }
}

impl From<HeartModel> for ModelFile {
    fn from(m: HeartModel) -> Self {
        let PassiveVentricle {
            geometry,
            discretisation,
            material,
            fibres,
            penalty,
            newton,
            pericardial_stiffness_kpa_per_mm,
            reference_scale,
            wall_viscosity_kpa_s,
            epicardial_pressure_ratio,
        } = m.ventricle;
        let Afterload::Windkessel(windkessel) = m.afterload;
        Self {
            geometry,
            discretisation,
            material,
            fibres,
            penalty,
            newton,
            pericardial_stiffness_kpa_per_mm,
            reference_scale,
            wall_viscosity_kpa_s,
            epicardial_pressure_ratio,
            active: m.contraction.law,
            activation: m.contraction.activation,
            rest_sarcomere_um: m.contraction.rest_sarcomere_um,
            windkessel,
            cycle: m.cycle,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_shape_round_trips_unchanged() {
        let json = r#"{"geometry":{"shape":{"kind":"confocal","focal_length_mm":43.0,"eta_endo":0.37,"eta_epi":0.68},"base_height_mm":24.8},
            "discretisation":{"particles":[2,6,4]},"windkessel":{"resistance_kpa_s_per_mm3":1e-4},
            "cycle":{"end_diastolic_pressure_kpa":0.8}}"#;
        let m: HeartModel = serde_json::from_str(json).unwrap();
        assert_eq!(m.afterload.windkessel().unwrap().resistance_kpa_s_per_mm3, 1e-4);
        assert_eq!(m.cycle.end_diastolic_pressure_kpa, 0.8);
        let back: HeartModel = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
        let e = serde_json::from_str::<HeartModel>(&json.replace("\"cycle\"", "\"cylce\"")).unwrap_err();
        assert!(e.to_string().contains("cylce"), "{e}");
    }

    #[test]
    fn each_parameter_goes_to_its_part() {
        let m = HeartModel::thesis([2, 6, 4]);
        let ids = ["t_max_kpa", "resistance_kpa_s_per_mm3", "a", "a3"].map(|n| HeartParameter::parse(n).unwrap());
        let theta = [100.0, 2e-4, 0.5, 7.0];
        let set = m.with_parameters(&ids, &theta).unwrap();
        for (id, v) in ids.iter().zip(theta) {
            assert!((set.parameter(*id).unwrap() - v).abs() < 1e-12 * v.abs(), "{id}");
        }
        assert_eq!(set.cycle, m.cycle);
        let e = HeartParameter::parse("stiffness").unwrap_err().to_string();
        assert!(e.contains("stiffness") && e.contains("t_max_kpa") && e.contains("a_comp"), "{e}");
        assert_eq!(HeartParameter::all().len(), 32);
        assert!(HeartParameter::all().iter().all(|&p| HeartParameter::from_name(p.name()) == Some(p)));
    }

    /// An epicardial pressure ratio outside [0, 1) is refused, naming the field.
    #[test]
    fn a_bad_epicardial_pressure_ratio_names_the_field() {
        for kappa in [-0.1, 1.0, f64::NAN] {
            let mut m = HeartModel::thesis([2, 6, 4]);
            m.ventricle.epicardial_pressure_ratio = kappa;
            let err = m.validate().unwrap_err().to_string();
            assert!(err.starts_with("epicardial_pressure_ratio"), "{err}");
        }
    }

    #[test]
    fn the_filling_key_follows_the_passive_part_and_nothing_systolic() {
        let m = HeartModel::thesis([2, 6, 4]);
        let ids = ["t_max_kpa", "compliance_mm3_per_kpa"].map(|n| HeartParameter::parse(n).unwrap());
        let systolic = m.with_parameters(&ids, &[70.0, 3000.0]);
        assert_eq!(systolic.unwrap().filling_key(), m.filling_key());
        // The wall's viscosity acts in the beat's steps only, not on the quasi-static filling.
        let viscous = m.with_parameters(&[HeartParameter::parse("wall_viscosity_kpa_s").unwrap()], &[1.0]);
        assert_eq!(viscous.unwrap().filling_key(), m.filling_key());
        let mut stiffer = m.clone();
        stiffer.ventricle.penalty *= 2.0;
        assert_ne!(stiffer.filling_key(), m.filling_key());
        let mut fuller = m.clone();
        fuller.cycle.end_diastolic_pressure_kpa = 1.5;
        assert_ne!(fuller.filling_key(), m.filling_key());
    }
}
