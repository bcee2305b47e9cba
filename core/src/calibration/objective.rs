//! What one evaluation of a calibration computes: a model, the names of the parameters θ sets,
//! and the fixed inputs (tractions, pressures), mapping θ to the model's predictions of the
//! data — a fixed-length vector (DESIGN §7). An [`Objective`] is plain data (serde), so the
//! coordinator can send it to workers once and refer to it by its content hash
//! ([`Objective::hash`]); every evaluation is a pure function of (objective, θ), which is what
//! lets the coordinator retry, move or duplicate jobs freely (DESIGN §8).

use crate::benchmarks::cantilever::{Cantilever, CantileverError};
use crate::calibration::beat::{BeatCase, BeatFamily, BeatModel, BeatOutputs};
use crate::calibration::filling::FillingModel;
use crate::calibration::optim::{EvalFailure, Evaluator};
use crate::calibration::parameter::Param;
use crate::calibration::tip_deflection::{BeamParameter, TipDeflectionModel};
use crate::error::Invalid;
use crate::model::heart::HeartModel;
use crate::model::parameters::Named;
use crate::model::ventricle::VentricleError;
use faer::Par;
use serde::{Deserialize, Serialize};

/// Version of the objective schema; workers refuse objectives of another version.
pub const SCHEMA: u32 = 1;

/// A calibration's forward model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Objective {
    /// Tip deflections (model units, downward) of the cantilever at `tractions`; θ sets the
    /// parameters `names` (the beam's, [`BeamParameter`]), the others keep the beam's values.
    TipDeflection { beam: Cantilever, names: Vec<Param>, tractions: Vec<f64> },
    /// Cavity volumes (mm³) of the LV at `pressures_kpa`; θ sets `names` (the passive
    /// ventricle's parameters and the recorded pressure's offset, [`Param::in_filling`]). The
    /// model's other parts play no part in a filling.
    Filling { ventricle: Box<HeartModel>, names: Vec<Param>, pressures_kpa: Vec<f64> },
    /// A whole beat of the LV compared with a recording ([`BeatOutputs`]); θ sets `names` (the
    /// heart's and the measurement's, [`Param::in_beat`]).
    Beat { ventricle: Box<HeartModel>, names: Vec<Param>, outputs: BeatOutputs },
    /// Several beats of the LV, each at its own cycle (an occlusion's preloads), θ shared:
    /// their outputs in order ([`BeatFamily`]).
    Beats { ventricle: Box<HeartModel>, names: Vec<Param>, beats: Vec<BeatCase> },
}

impl Objective {
    /// Checks the model and the parameter names, naming the bad field.
    pub fn validate(&self) -> Result<(), Invalid> {
        let (names, allowed): (&[Param], fn(Param) -> bool) = match self {
            Objective::TipDeflection { beam, names, .. } => {
                beam.material.validate().map_err(|e| Invalid::from(e).within("beam.material"))?;
                let discretisation = beam.discretisation.validate();
                discretisation.map_err(|e| Invalid::new("beam.discretisation", e.to_string()))?;
                beam.newton.validate().map_err(|e| e.within("beam.newton"))?;
                (names, |p| p.beam().is_some())
            }
            Objective::Filling { ventricle, names, .. } => {
                ventricle.validate().map_err(|e| ventricle_invalid(&e))?;
                (names, Param::in_filling)
            }
            Objective::Beat { ventricle, names, outputs } => {
                ventricle.validate().map_err(|e| ventricle_invalid(&e))?;
                outputs.validate().map_err(|e| e.within("outputs"))?;
                (names, Param::in_beat)
            }
            Objective::Beats { ventricle, names, beats: cases } => {
                ventricle.validate().map_err(|e| ventricle_invalid(&e))?;
                if cases.is_empty() {
                    return Err(Invalid::new("beats", "at least one beat"));
                }
                for (k, c) in cases.iter().enumerate() {
                    c.cycle.validate().map_err(|e| e.within(&format!("beats[{k}]")))?;
                    c.outputs.validate().map_err(|e| e.within(&format!("beats[{k}].outputs")))?;
                }
                (names, Param::in_beat)
            }
        };
        match names.iter().find(|p| !allowed(**p)) {
            Some(bad) => {
                let known: Vec<&str> = Param::all().into_iter().filter(|p| allowed(*p)).map(Param::name).collect();
                Err(Invalid::new("names", format!("`{bad}` is not a parameter of this objective; one of {known:?}")))
            }
            None => Ok(()),
        }
    }

    /// The parameters θ sets.
    pub fn names(&self) -> &[Param] {
        match self {
            Objective::TipDeflection { names, .. }
            | Objective::Filling { names, .. }
            | Objective::Beat { names, .. }
            | Objective::Beats { names, .. } => names,
        }
    }

    /// The length of one evaluation's output vector.
    pub fn outputs_len(&self) -> usize {
        match self {
            Objective::TipDeflection { tractions, .. } => tractions.len(),
            Objective::Filling { pressures_kpa, .. } => pressures_kpa.len(),
            Objective::Beat { outputs, .. } => outputs.len(),
            Objective::Beats { beats, .. } => beats.iter().map(|b| b.outputs.len()).sum(),
        }
    }

    /// Particles of the model's discretisation (for workers' work limits).
    pub fn particles(&self) -> usize {
        let p = match self {
            Objective::TipDeflection { beam, .. } => beam.discretisation.particles,
            Objective::Filling { ventricle, .. }
            | Objective::Beat { ventricle, .. }
            | Objective::Beats { ventricle, .. } => ventricle.ventricle.discretisation.particles,
        };
        p.iter().try_fold(1usize, |a, &n| a.checked_mul(n)).unwrap_or(usize::MAX)
    }

    /// Memory one evaluation's discretisation takes (bytes, estimated; for workers' limits).
    pub fn memory_bytes(&self) -> u64 {
        let settings = match self {
            Objective::TipDeflection { beam, .. } => &beam.discretisation,
            Objective::Filling { ventricle, .. }
            | Objective::Beat { ventricle, .. }
            | Objective::Beats { ventricle, .. } => &ventricle.ventricle.discretisation,
        };
        // A family holds one prepared heart per beat.
        let copies = if let Objective::Beats { beats, .. } = self { beats.len() as u64 } else { 1 };
        settings.memory_bytes().and_then(|b| b.checked_mul(copies)).unwrap_or(u64::MAX)
    }

    /// Load or pressure steps of one evaluation (for workers' work limits).
    pub fn steps(&self) -> usize {
        match self {
            Objective::TipDeflection { tractions, .. } => tractions.len(),
            Objective::Filling { pressures_kpa, .. } => pressures_kpa.len(),
            // The fewest steps a beat lasting max_time_s can take.
            Objective::Beat { ventricle, .. } => beat_steps(&ventricle.cycle),
            Objective::Beats { beats, .. } => beats.iter().map(|b| beat_steps(&b.cycle)).sum(),
        }
    }

    /// SHA-256 of the objective's JSON, hex: the name workers cache it under.
    pub fn hash(&self) -> String {
        use sha2::Digest;
        let json = serde_json::to_vec(self).expect("objectives serialise");
        sha2::Sha256::digest(&json).iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The evaluator: discretisation, pattern and symbolic factorisation built once, reused by
    /// every θ.
    pub fn evaluator(&self, par: Par) -> Result<Box<dyn Evaluator + Send>, ObjectiveError> {
        self.validate()?;
        Ok(match self {
            Objective::TipDeflection { beam, names, tractions } => {
                let model = TipDeflectionModel::new(beam.clone(), tractions.clone(), par)?;
                let fixed = [beam.material.youngs_modulus, beam.material.poisson_ratio];
                Box::new(Beam { model, names: names.clone(), fixed })
            }
            Objective::Filling { ventricle, names, pressures_kpa } => {
                Box::new(FillingModel::new(ventricle.ventricle.clone(), names.clone(), pressures_kpa.clone(), par)?)
            }
            Objective::Beat { ventricle, names, outputs } => {
                Box::new(BeatModel::new((**ventricle).clone(), names.clone(), outputs.clone(), par)?)
            }
            Objective::Beats { ventricle, names, beats } => Box::new(BeatFamily::new(ventricle, names, beats, par)?),
        })
    }
}

/// Why an objective gives no evaluator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObjectiveError {
    /// A field of the objective is rejected.
    #[error(transparent)]
    Invalid(#[from] Invalid),
    /// The beam cannot be prepared.
    #[error(transparent)]
    Cantilever(#[from] CantileverError),
    /// The ventricle cannot be prepared.
    #[error(transparent)]
    Ventricle(#[from] VentricleError),
}

/// A ventricle's error as the objective's field `ventricle`.
fn ventricle_invalid(e: &VentricleError) -> Invalid {
    match e {
        VentricleError::Invalid(i) => i.clone().within("ventricle"),
        other => Invalid::new("ventricle", other.to_string()),
    }
}

/// The fewest steps a beat lasting `max_time_s` can take.
fn beat_steps(c: &crate::model::cycle::CycleSettings) -> usize {
    c.filling_steps + (c.max_time_s / c.max_step_s).ceil() as usize
}

/// The cantilever with θ mapped onto (E, ν).
struct Beam {
    model: TipDeflectionModel,
    names: Vec<Param>,
    fixed: [f64; 2],
}

impl Evaluator for Beam {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        points
            .iter()
            .map(|theta| {
                let mut ev = self.fixed;
                for (p, v) in self.names.iter().zip(theta) {
                    match p.beam() {
                        Some(BeamParameter::YoungsModulus) => ev[0] = *v,
                        Some(BeamParameter::PoissonRatio) => ev[1] = *v,
                        None => unreachable!("validated: a beam's parameters"),
                    }
                }
                self.model.deflections(ev[0], ev[1]).map_err(|e| EvalFailure::model(e.to_string()))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn beam() -> Objective {
        Objective::TipDeflection {
            beam: Cantilever::thesis(),
            names: vec![Param::Beam(BeamParameter::YoungsModulus)],
            tractions: vec![0.25, 0.5],
        }
    }

    #[test]
    fn json_round_trip_keeps_the_hash() {
        let o = beam();
        let back: Objective = serde_json::from_str(&serde_json::to_string(&o).unwrap()).unwrap();
        assert_eq!(back, o);
        assert_eq!(back.hash(), o.hash());
        assert_eq!(o.hash().len(), 64);
        let Objective::TipDeflection { beam, names, .. } = o.clone() else { unreachable!() };
        let other = Objective::TipDeflection { beam, names, tractions: vec![0.25, 0.75] };
        assert_ne!(other.hash(), o.hash());
    }

    #[test]
    fn parameters_of_another_objective_are_named() {
        let Objective::TipDeflection { beam, tractions, .. } = beam() else { unreachable!() };
        let bad = Objective::TipDeflection { beam, names: vec![Param::parse("t_max_kpa").unwrap()], tractions };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("names") && e.contains("t_max_kpa") && e.contains("poisson_ratio"), "{e}");
        let json = serde_json::to_string(&bad).unwrap().replace("t_max_kpa", "density");
        assert!(serde_json::from_str::<Objective>(&json).unwrap_err().to_string().contains("density"));
    }

    #[test]
    fn evaluator_matches_the_model() {
        let mut e = beam().evaluator(Par::Seq).unwrap();
        let got = e.evaluate(&[vec![2100.0]]).pop().unwrap().unwrap();
        let mut m = TipDeflectionModel::new(Cantilever::thesis(), vec![0.25, 0.5], Par::Seq).unwrap();
        assert_eq!(got, m.deflections(2100.0, 0.3).unwrap());
    }
}
