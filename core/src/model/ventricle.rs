//! The passive left ventricle (chapters 3–4, 7.3.1): the truncated ellipsoidal wall, Usyk
//! material in the local fibre frame, endocardial follower pressure and the base conditions of
//! 7.3.1.2 (endocardial base ring fixed in x, y, z; base plane fixed in z) — everything the
//! end-diastolic state depends on. [`PassiveVentricle::filling`] inflates it: the diastolic
//! P–V curve. The beat's other parts compose with it in [`crate::model::heart::HeartModel`].

use crate::error::Invalid;
use crate::mechanics::cavity::{cavity_volume, PvPoint};
use crate::mechanics::material::{PointMaterials, Usyk, UsykParams};
use crate::mechanics::solver::{NewtonSettings, SolveError, Solver};
use crate::mechanics::statics::{default_penalty, field_at, Constraint, Load, Problem, Spring};
use crate::model::fibres::FibreField;
use crate::model::geometry::TruncatedEllipsoid;
use crate::model::parameters::{parameter_table, Named, ParameterError, Parameters};
use crate::numerics::discretisation::{Discretisation, DiscretisationError, PointKind, Settings, Support};
use faer::Par;
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The passive LV (lengths mm, stresses kPa).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PassiveVentricle {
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
    /// Dimensionless penalty γ of the base conditions.
    #[serde(default = "default_penalty")]
    pub penalty: f64,
    /// Newton settings.
    #[serde(default)]
    pub newton: NewtonSettings,
    /// Pericardial restraint k (kPa/mm): a linear spring normal to the epicardium, traction
    /// −k (u·N) N ([`crate::mechanics::statics::Spring`]); 0 (none, the thesis's model) by default.
    #[serde(default, skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub pericardial_stiffness_kpa_per_mm: f64,
    /// Scale s (dimensionless) of the unloaded reference geometry: the wall the model is built
    /// on is `geometry` with every length × s ([`TruncatedEllipsoid::scaled`]); 1 by default.
    #[serde(
        default = "crate::model::parameters::neutral::one",
        skip_serializing_if = "crate::model::parameters::neutral::is_one"
    )]
    pub reference_scale: f64,
    /// Viscosity η (kPa·s) of a Kelvin–Voigt dashpot in parallel with the passive law, S += η Ė
    /// ([`crate::mechanics::material::dashpot`]); it acts in the beat's time steps, not in the
    /// quasi-static filling. 0 (an elastic wall, the thesis's model) by default.
    #[serde(default, skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub wall_viscosity_kpa_s: f64,
    /// Epicardial pressure as a fraction κ (dimensionless, 0 ≤ κ < 1) of the cavity pressure: a
    /// follower pressure κ P on the epicardium, the load of the right ventricle and the
    /// pericardium, whose pressures rise and fall with the LV's over the beat; 0 (a free
    /// epicardium, the thesis's model) by default.
    #[serde(default, skip_serializing_if = "crate::model::parameters::neutral::is_zero")]
    pub epicardial_pressure_ratio: f64,
}

/// Failure to set up or solve the LV.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VentricleError {
    /// A bad field (names it and says why).
    #[error(transparent)]
    Invalid(#[from] Invalid),
    /// Bad discretisation.
    #[error(transparent)]
    Discretisation(#[from] DiscretisationError),
    /// The solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A calibration names a parameter the model does not have, or one that does not apply.
    #[error(transparent)]
    Parameter(#[from] ParameterError),
}

/// The LV's supports, in lattice spacings [transmural, longitudinal, circumferential]: 2 across
/// the wall (few layers), 1.5 along it — chosen by accuracy per cost (`cargo bench -p
/// lvcal-core --bench convergence`, `docs/performance.md`): against the finest lattice run
/// (6405 particles), the 363 model's EDV is 5.5 % low (13.7 % with supports of 2 everywhere) and
/// its beat 3× cheaper; the 2884 model's 0.9 % low at a third of the cost.
pub const LV_SUPPORT: Support = Support::PerDirection([2.0, 1.5, 1.5]);

impl PassiveVentricle {
    /// The thesis's wall (Tables 4.1, 4.3, 7.4) on `particles` = [transmural, rings, around].
    pub fn thesis(particles: [usize; 3]) -> Self {
        Self {
            geometry: TruncatedEllipsoid::table_4_1(),
            discretisation: Settings { particles, support: LV_SUPPORT, ..Settings::default() },
            material: UsykParams::default(),
            fibres: FibreField::default(),
            penalty: default_penalty(),
            newton: NewtonSettings::default(),
            pericardial_stiffness_kpa_per_mm: 0.0,
            reference_scale: 1.0,
            wall_viscosity_kpa_s: 0.0,
            epicardial_pressure_ratio: 0.0,
        }
    }

    /// The unloaded wall the model is built on: `geometry` scaled by `reference_scale`.
    pub fn reference(&self) -> TruncatedEllipsoid {
        self.geometry.scaled(self.reference_scale)
    }

    /// Checks the wall, naming the field.
    pub fn validate(&self) -> Result<(), VentricleError> {
        self.geometry.validate().map_err(|e| e.within("geometry"))?;
        let k = self.pericardial_stiffness_kpa_per_mm;
        if !(k.is_finite() && k >= 0.0) {
            let why = format!("= {k}: must be finite and ≥ 0 (kPa/mm)");
            return Err(Invalid::new("pericardial_stiffness_kpa_per_mm", why).into());
        }
        let eta = self.wall_viscosity_kpa_s;
        if !(eta.is_finite() && eta >= 0.0) {
            return Err(Invalid::new("wall_viscosity_kpa_s", format!("= {eta}: must be finite and ≥ 0 (kPa·s)")).into());
        }
        let kappa = self.epicardial_pressure_ratio;
        if !(0.0..1.0).contains(&kappa) {
            let why = format!("= {kappa}: must be in [0, 1) (a fraction of the cavity pressure)");
            return Err(Invalid::new("epicardial_pressure_ratio", why).into());
        }
        let s = self.reference_scale;
        if !(s.is_finite() && s > 0.0) {
            return Err(Invalid::new("reference_scale", format!("= {s}: must be finite and > 0")).into());
        }
        self.material.validate().map_err(|e| Invalid::from(e).within("material"))?;
        self.fibres.validate().map_err(|e| e.within("fibres"))?;
        self.newton.validate().map_err(|e| e.within("newton"))?;
        self.discretisation.validate()?;
        Ok(())
    }

    /// Particles, shape functions and quadrature (reusable across solves).
    pub fn discretise(&self) -> Result<Arc<Discretisation>, VentricleError> {
        self.validate()?;
        Ok(Arc::new(Discretisation::new(Arc::new(self.reference()), self.discretisation.clone())?))
    }

    /// The Usyk law with the local fibre frame at every point; with a reduced bulk rule the
    /// volume points carry the fibrous part and the bulk points the volumetric part.
    pub fn materials(&self, disc: &Discretisation) -> PointMaterials<Usyk> {
        let split = disc.settings.bulk_order.is_some();
        let wall = self.reference();
        PointMaterials::new(
            disc.points
                .iter()
                .map(|p| {
                    // The apex particle's own node has no circumferential direction; its frame
                    // is never used by a stress (nodes carry penalties only).
                    let xi = [p.xi[0], p.xi[1].max(1e-9), p.xi[2]];
                    let frame = self.fibres.frame(&wall, xi);
                    let frame = if frame.iter().all(|v| v.is_finite()) { frame } else { Matrix3::identity() };
                    Usyk { params: self.material.part(split, p.kind == PointKind::Bulk), frame }
                })
                .collect(),
        )
    }

    /// The boundary-value problem for an endocardial pressure of 1 kPa × load factor (and an
    /// epicardial one of κ kPa × load factor, where κ > 0).
    pub fn problem(&self, disc: Arc<Discretisation>) -> Problem {
        let face = |n: &str| disc.face(n).expect("ellipsoid faces");
        let (endo, epi, base) = (face("endo"), face("epi"), face("base"));
        let k = self.pericardial_stiffness_kpa_per_mm;
        let ring = Constraint { edge: Some((0, 0.0)), ..Constraint::fixed(base, [true; 3], self.penalty) };
        let plane = Constraint::fixed(base, [false, false, true], self.penalty);
        let kappa = self.epicardial_pressure_ratio;
        let mut loads = vec![Load::Pressure { face: endo, pressure: 1.0 }];
        if kappa > 0.0 {
            loads.push(Load::Pressure { face: epi, pressure: kappa });
        }
        Problem {
            material: Arc::new(self.materials(&disc)),
            constraints: vec![ring, plane],
            loads,
            springs: if k > 0.0 { vec![Spring { face: epi, stiffness: k }] } else { Vec::new() },
            disc,
        }
    }

    /// Inflates the LV through the given pressures (kPa, ascending): the filling P–V curve
    /// and the displacement states, both starting with the unloaded state at 0 kPa.
    pub fn filling(&self, disc: Arc<Discretisation>, pressures: &[f64], par: Par) -> Result<Filling, VentricleError> {
        let problem = self.problem(disc.clone());
        let mut solver = Solver::new(&problem, self.newton.clone(), par)?;
        let steps = solver.solve(&problem, pressures)?;
        let states: Vec<Vec<f64>> =
            std::iter::once(vec![0.0; disc.dofs()]).chain(steps.into_iter().map(|s| s.u)).collect();
        let h = self.reference().base_height_mm;
        let curve = std::iter::once(0.0)
            .chain(pressures.iter().copied())
            .zip(&states)
            .map(|(p, u)| PvPoint { pressure_kpa: p, volume_mm3: cavity_volume(&disc, u, h).0 })
            .collect();
        Ok(Filling { curve, states })
    }
}

/// A filling simulation's results.
#[derive(Clone, Debug)]
pub struct Filling {
    /// P–V points, unloaded first.
    pub curve: Vec<PvPoint>,
    /// Displacement coefficients per point of the curve.
    pub states: Vec<Vec<f64>>,
}

/// Fields at one particle, for output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleField {
    /// Reference position (mm).
    pub x: [f64; 3],
    /// Displacement (mm).
    pub u: [f64; 3],
    /// Reference fibre direction e_f.
    pub fibre: [f64; 3],
    /// Fibre strain E_ff = e_fᵀ E e_f.
    pub fibre_strain: f64,
    /// Sarcomere length l = l_R √(2E_ff + 1) (µm).
    pub sarcomere_length_um: f64,
    /// Cauchy stress along the current fibre (kPa).
    pub fibre_stress_kpa: f64,
}

impl PassiveVentricle {
    /// Displacement, fibre direction, fibre strain, sarcomere length and fibre stress at every
    /// particle for the displacement coefficients `u`; `rest_length` gives l_R (µm) at a
    /// transmural coordinate ([`crate::model::contraction::Contraction::sarcomere_rest_length`]).
    pub fn particle_fields(
        &self,
        disc: &Discretisation,
        u: &[f64],
        rest_length: impl Fn(f64) -> f64,
    ) -> Result<Vec<ParticleField>, VentricleError> {
        use crate::mechanics::material::Material;
        let wall = self.reference();
        disc.particles
            .xi
            .iter()
            .map(|&xi| {
                let probe = disc.probe_xi(xi)?;
                let (up, h) = field_at(&probe, u);
                let f = crate::mechanics::kinematics::deformation_gradient(&h);
                let frame = self.fibres.frame(&wall, [xi[0], xi[1].max(1e-9), xi[2]]);
                let ef = frame.column(0).into_owned();
                let e = crate::mechanics::kinematics::green_lagrange(&h);
                let eff = ef.dot(&(e * ef));
                let s = Usyk { params: self.material, frame }.stress_tangent(&e).stress;
                let sigma = f * s * f.transpose() / f.determinant();
                let a = (f * ef).normalize();
                Ok(ParticleField {
                    x: probe.x,
                    u: up,
                    fibre: ef.into(),
                    fibre_strain: eff,
                    sarcomere_length_um: rest_length(xi[0]) * (2.0 * eff + 1.0).max(0.0).sqrt(),
                    fibre_stress_kpa: a.dot(&(sigma * a)),
                })
            })
            .collect()
    }
}

parameter_table! {
    /// The passive wall's parameters: A, A_comp and the invariant coefficients a1…a6 of the
    /// Usyk law (3.7), the pericardial stiffness, the reference geometry's scale, the wall's
    /// viscosity and the epicardial pressure's ratio.
    pub enum PassiveParameter {
        /// A (kPa).
        A = "a",
        /// A_comp (kPa).
        AComp = "a_comp",
        /// a1 (dimensionless; with a2…a6 through the law's b's).
        A1 = "a1",
        A2 = "a2",
        A3 = "a3",
        A4 = "a4",
        A5 = "a5",
        A6 = "a6",
        /// The pericardium's spring stiffness (kPa/mm).
        Pericardium = "pericardial_stiffness_kpa_per_mm",
        /// The reference geometry's scale (dimensionless).
        ReferenceScale = "reference_scale",
        /// The wall's viscosity (kPa·s).
        Viscosity = "wall_viscosity_kpa_s",
        /// The epicardial pressure as a fraction of the cavity's (dimensionless).
        EpicardialLoad = "epicardial_pressure_ratio",
    }
}

impl PassiveParameter {
    /// 0…5 for `a1`…`a6`: an invariant coefficient of the Usyk law.
    fn invariant_index(self) -> Option<usize> {
        use PassiveParameter as P;
        [P::A1, P::A2, P::A3, P::A4, P::A5, P::A6].iter().position(|&p| p == self)
    }
}

impl Parameters for PassiveVentricle {
    type Id = PassiveParameter;

    fn slot(&mut self, id: PassiveParameter) -> Result<&mut f64, ParameterError> {
        use PassiveParameter as P;
        match id {
            P::A => Ok(&mut self.material.a),
            P::AComp => Ok(&mut self.material.a_comp),
            P::Pericardium => Ok(&mut self.pericardial_stiffness_kpa_per_mm),
            P::ReferenceScale => Ok(&mut self.reference_scale),
            P::Viscosity => Ok(&mut self.wall_viscosity_kpa_s),
            P::EpicardialLoad => Ok(&mut self.epicardial_pressure_ratio),
            P::A1 | P::A2 | P::A3 | P::A4 | P::A5 | P::A6 => Err(ParameterError::Inapplicable {
                name: id.name().into(),
                why: "an invariant coefficient is set through the Usyk b's (`set`)".into(),
            }),
        }
    }

    /// The invariant coefficients through the law's b's; every other parameter is its field.
    fn value(&self, id: PassiveParameter) -> Result<f64, ParameterError> {
        match id.invariant_index() {
            Some(k) => Ok(self.material.invariant()[k]),
            None => Ok(*self.clone().slot(id)?),
        }
    }

    /// The invariant coefficients are converted to the law's b's once, after all are set.
    fn set(&mut self, values: &[(PassiveParameter, f64)]) -> Result<(), ParameterError> {
        let mut inv = self.material.invariant();
        let mut invariants = false;
        for &(id, v) in values {
            match id.invariant_index() {
                Some(k) => {
                    inv[k] = v;
                    invariants = true;
                }
                None => *self.slot(id)? = v,
            }
        }
        if invariants {
            self.material = UsykParams::from_invariant(self.material.a, self.material.a_comp, inv);
        }
        Ok(())
    }
}
