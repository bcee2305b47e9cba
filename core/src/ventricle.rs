//! The passive left ventricle (chapters 3–4, 7.3.1): the truncated ellipsoidal wall, Usyk
//! material in the local fibre frame, endocardial follower pressure, the base conditions of
//! 7.3.1.2 (endocardial base ring fixed in x, y, z; base plane fixed in z) and the cavity volume
//! with its exact derivative. [`LeftVentricle::filling`] inflates it: the diastolic P–V curve.

use crate::active::{Activation, ActiveLaw};
use crate::cycle::CycleSettings;
use crate::discretisation::{Discretisation, DiscretisationError, Point, PointKind, Settings};
use crate::fibres::FibreField;
use crate::geometry::TruncatedEllipsoid;
use crate::kinematics::{cofactor, cofactor_derivative_dot};
use crate::material::{PointMaterials, Usyk, UsykParams};
use crate::solver::{NewtonSettings, SolveError, Solver};
use crate::statics::{field_at, Constraint, Load, Problem};
use crate::windkessel::Windkessel;
use faer::Par;
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A passive LV model (lengths mm, stresses kPa).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeftVentricle {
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
    /// Active law (Guccione: Table 7.11 with T_max = 90 kPa by default).
    #[serde(default)]
    pub active: ActiveLaw,
    /// Local activation time (synchronous at t = 0 by default).
    #[serde(default)]
    pub activation: Activation,
    /// Sarcomere rest length l_R (µm) at the endocardium and epicardium, linear across the wall
    /// (DESIGN §5: 1.78 and 1.91).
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
    [1.78, 1.91]
}

fn default_penalty() -> f64 {
    1000.0
}

/// Failure to set up or solve the LV.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VentricleError {
    /// Bad geometry (names the field).
    #[error("geometry.{0}")]
    Geometry(String),
    /// Bad material parameter.
    #[error("material.{0}")]
    Material(#[from] crate::ParamError),
    /// Bad discretisation.
    #[error(transparent)]
    Discretisation(#[from] DiscretisationError),
    /// The solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// Another bad field (names it and says why).
    #[error("{0}")]
    Field(String),
    /// A calibration names a parameter the model does not have.
    #[error("`{0}` is not a {1} parameter; passive: {PASSIVE_PARAMETERS:?}, systolic: {SYSTOLIC_PARAMETERS:?}")]
    UnknownParameter(String, &'static str),
}

/// One point of the filling curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PvPoint {
    /// Cavity pressure (kPa).
    #[serde(rename = "pressure_kPa")]
    pub pressure_kpa: f64,
    /// Cavity volume (mm³).
    pub volume_mm3: f64,
}

impl LeftVentricle {
    /// The thesis's model on `particles` = [transmural, rings, around].
    pub fn thesis(particles: [usize; 3]) -> Self {
        Self {
            geometry: TruncatedEllipsoid::table_4_1(),
            discretisation: Settings { particles, ..Settings::default() },
            material: UsykParams::default(),
            fibres: FibreField::default(),
            penalty: default_penalty(),
            newton: NewtonSettings::default(),
            active: ActiveLaw::default(),
            activation: Activation::default(),
            rest_sarcomere_um: default_rest_sarcomere(),
            windkessel: Windkessel::default(),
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

    /// Checks the model, naming the field.
    pub fn validate(&self) -> Result<(), VentricleError> {
        self.geometry.validate().map_err(VentricleError::Geometry)?;
        self.material.validate()?;
        self.discretisation.validate()?;
        if let ActiveLaw::Guccione(g) = &self.active {
            g.validate().map_err(|e| VentricleError::Field(format!("active.guccione.{e}")))?;
        }
        for (name, l) in ["rest_sarcomere_um[0]", "rest_sarcomere_um[1]"].iter().zip(self.rest_sarcomere_um) {
            crate::ParamError::check(name, l, 0.0, f64::INFINITY).map_err(|e| VentricleError::Field(e.to_string()))?;
        }
        self.windkessel.validate().map_err(|e| VentricleError::Field(format!("windkessel.{e}")))?;
        self.cycle.validate().map_err(VentricleError::Field)?;
        Ok(())
    }

    /// Particles, shape functions and quadrature (reusable across solves).
    pub fn discretise(&self) -> Result<Arc<Discretisation>, VentricleError> {
        self.validate()?;
        Ok(Arc::new(Discretisation::new(Arc::new(self.geometry), self.discretisation.clone())?))
    }

    /// The Usyk law with the local fibre frame at every point; with a reduced bulk rule the
    /// volume points carry the fibrous part and the bulk points the volumetric part.
    pub fn materials(&self, disc: &Discretisation) -> PointMaterials<Usyk> {
        let split = disc.settings.bulk_order.is_some();
        PointMaterials::new(
            disc.points
                .iter()
                .map(|p| {
                    // The apex particle's own node has no circumferential direction; its frame
                    // is never used by a stress (nodes carry penalties only).
                    let xi = [p.xi[0], p.xi[1].max(1e-9), p.xi[2]];
                    let frame = self.fibres.frame(&self.geometry, xi);
                    let frame = if frame.iter().all(|v| v.is_finite()) { frame } else { Matrix3::identity() };
                    Usyk { params: self.material.part(split, p.kind == PointKind::Bulk), frame }
                })
                .collect(),
        )
    }

    /// The boundary-value problem for an endocardial pressure of 1 kPa × load factor.
    pub fn problem(&self, disc: Arc<Discretisation>) -> Problem {
        let face = |n: &str| disc.face(n).expect("ellipsoid faces");
        let (endo, base) = (face("endo"), face("base"));
        let ring = Constraint { edge: Some((0, 0.0)), ..Constraint::fixed(base, [true; 3], self.penalty) };
        let plane = Constraint::fixed(base, [false, false, true], self.penalty);
        Problem {
            material: Arc::new(self.materials(&disc)),
            constraints: vec![ring, plane],
            loads: vec![Load::Pressure { face: endo, pressure: 1.0 }],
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
        let h = self.geometry.base_height_mm;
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

/// Cavity volume V = −∫_endo (z − H) (cof F N)_z dA over the current endocardium (the base
/// plane z = H closes the cavity and adds nothing), and dV/du (length 3N).
pub fn cavity_volume(disc: &Discretisation, u: &[f64], base_height: f64) -> (f64, Vec<f64>) {
    let endo = disc.face("endo").expect("an endocardium");
    let mut v = 0.0;
    let mut grad = vec![0.0; u.len()];
    for p in disc.points.iter().filter(|p| p.kind == PointKind::Surface(endo)) {
        volume_point(p, u, base_height, &mut v, &mut grad);
    }
    (v, grad)
}

fn volume_point(p: &Point, u: &[f64], h: f64, v: &mut f64, grad: &mut [f64]) {
    let (up, f) = field_at(p, u);
    let n = nalgebra::Vector3::from(p.normal);
    let area_z = (cofactor(&f) * n)[2];
    let height = p.x[2] + up[2] - h;
    *v -= height * area_z * p.weight;
    let d = cofactor_derivative_dot(&f, &p.normal);
    for (m, &i) in p.shape.index.iter().enumerate() {
        let (phi, g) = (p.shape.phi[m], p.shape.grad[m]);
        for k in 0..3 {
            let mut dv = if k == 2 { phi * area_z } else { 0.0 };
            for (b, db) in d.iter().enumerate() {
                dv += height * db[(2, k)] * g[b];
            }
            grad[3 * i as usize + k] -= dv * p.weight;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volume_derivative_matches_finite_differences() {
        let lv = LeftVentricle::thesis([3, 8, 8]);
        let disc = lv.discretise().unwrap();
        let mut s = 3u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let u: Vec<f64> = (0..disc.dofs()).map(|_| 2.0 * rnd()).collect();
        let dir: Vec<f64> = (0..disc.dofs()).map(|_| rnd()).collect();
        let (_, g) = cavity_volume(&disc, &u, 24.8);
        let h = 1e-5;
        let at = |t: f64| cavity_volume(&disc, &u.iter().zip(&dir).map(|(a, b)| a + t * b).collect::<Vec<_>>(), 24.8).0;
        let fd = (at(h) - at(-h)) / (2.0 * h);
        let an: f64 = g.iter().zip(&dir).map(|(a, b)| a * b).sum();
        assert!((fd - an).abs() < 1e-7 * an.abs(), "{fd} vs {an}");
    }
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

impl LeftVentricle {
    /// Sarcomere rest length l_R (µm) at transmural coordinate ξ₀ (0 endo, 1 epi): linear between
    /// [`Self::rest_sarcomere_um`].
    pub fn sarcomere_rest_length(&self, xi0: f64) -> f64 {
        let [endo, epi] = self.rest_sarcomere_um;
        endo + xi0 * (epi - endo)
    }

    /// Displacement, fibre direction, fibre strain, sarcomere length and fibre stress at every
    /// particle for the displacement coefficients `u`.
    pub fn particle_fields(&self, disc: &Discretisation, u: &[f64]) -> Result<Vec<ParticleField>, VentricleError> {
        use crate::material::Material;
        disc.particles
            .xi
            .iter()
            .map(|&xi| {
                let probe = disc.probe_xi(xi)?;
                let (up, f) = field_at(&probe, u);
                let frame = self.fibres.frame(&self.geometry, [xi[0], xi[1].max(1e-9), xi[2]]);
                let ef = frame.column(0).into_owned();
                let e = crate::kinematics::green_lagrange(&f);
                let eff = ef.dot(&(e * ef));
                let s = Usyk { params: self.material, frame }.stress_tangent(&e).stress;
                let sigma = f * s * f.transpose() / f.determinant();
                let a = (f * ef).normalize();
                Ok(ParticleField {
                    x: probe.x,
                    u: up,
                    fibre: ef.into(),
                    fibre_strain: eff,
                    sarcomere_length_um: self.sarcomere_rest_length(xi[0]) * (2.0 * eff + 1.0).max(0.0).sqrt(),
                    fibre_stress_kpa: a.dot(&(sigma * a)),
                })
            })
            .collect()
    }
}

/// Passive parameters a calibration may fit: A, A_comp and the invariant coefficients a1…a6.
pub const PASSIVE_PARAMETERS: [&str; 8] = ["a", "a_comp", "a1", "a2", "a3", "a4", "a5", "a6"];

/// Active (Guccione) and Windkessel parameters a beat calibration may fit (field names of
/// [`crate::active::Guccione`] and [`Windkessel`]); the thesis's systolic θ (7.16) is
/// `t_max_kpa`, `b_per_um`, `m_s_per_um` and the three Windkessel values.
pub const SYSTOLIC_PARAMETERS: [&str; 11] = [
    "t_max_kpa",
    "ca0_um",
    "ca0_max_um",
    "b_per_um",
    "l0_um",
    "t0_s",
    "m_s_per_um",
    "b_s",
    "compliance_mm3_per_kpa",
    "resistance_kpa_s_per_mm3",
    "characteristic_resistance_kpa_s_per_mm3",
];

/// Every parameter a beat calibration may fit: [`SYSTOLIC_PARAMETERS`], then
/// [`PASSIVE_PARAMETERS`].
pub const BEAT_PARAMETERS: [&str; SYSTOLIC_PARAMETERS.len() + PASSIVE_PARAMETERS.len()] = {
    let (s, p) = (SYSTOLIC_PARAMETERS, PASSIVE_PARAMETERS);
    let mut all = [""; SYSTOLIC_PARAMETERS.len() + PASSIVE_PARAMETERS.len()];
    let mut k = 0;
    while k < all.len() {
        all[k] = if k < s.len() { s[k] } else { p[k - s.len()] };
        k += 1;
    }
    all
};

impl LeftVentricle {
    /// The model with the parameters `names` (of [`BEAT_PARAMETERS`]) set to θ, validated.
    pub fn with_parameters(&self, names: &[String], theta: &[f64]) -> Result<LeftVentricle, VentricleError> {
        let mut lv = self.clone();
        let mut inv = lv.material.invariant();
        for (name, &v) in names.iter().zip(theta) {
            let wk = &mut lv.windkessel;
            let slot = match (name.as_str(), &mut lv.active) {
                ("a", _) => &mut lv.material.a,
                ("a_comp", _) => &mut lv.material.a_comp,
                (n, _) if PASSIVE_PARAMETERS.contains(&n) => &mut inv[n[1..].parse::<usize>().expect("a1…a6") - 1],
                ("compliance_mm3_per_kpa", _) => &mut wk.compliance_mm3_per_kpa,
                ("resistance_kpa_s_per_mm3", _) => &mut wk.resistance_kpa_s_per_mm3,
                ("characteristic_resistance_kpa_s_per_mm3", _) => &mut wk.characteristic_resistance_kpa_s_per_mm3,
                (n, ActiveLaw::Guccione(g)) => match n {
                    "t_max_kpa" => &mut g.t_max_kpa,
                    "ca0_um" => &mut g.ca0_um,
                    "ca0_max_um" => &mut g.ca0_max_um,
                    "b_per_um" => &mut g.b_per_um,
                    "l0_um" => &mut g.l0_um,
                    "t0_s" => &mut g.t0_s,
                    "m_s_per_um" => &mut g.m_s_per_um,
                    "b_s" => &mut g.b_s,
                    _ => return Err(VentricleError::UnknownParameter(name.clone(), "model")),
                },
                (n, _) if SYSTOLIC_PARAMETERS.contains(&n) => {
                    return Err(VentricleError::Field(format!("{n}: needs the Guccione active law")))
                }
                _ => return Err(VentricleError::UnknownParameter(name.clone(), "model")),
            };
            *slot = v;
        }
        if names.iter().any(|n| n.starts_with('a') && n[1..].parse::<usize>().is_ok()) {
            lv.material = UsykParams::from_invariant(lv.material.a, lv.material.a_comp, inv);
        }
        lv.validate()?;
        Ok(lv)
    }
}

/// The passive LV as a calibration model: θ (named by [`PASSIVE_PARAMETERS`]) ↦ cavity volumes
/// at the data's pressures — a fixed-length vector. The discretisation, pattern and symbolic
/// factorisation are built once and reused by every evaluation.
#[derive(Debug)]
pub struct FillingModel {
    lv: LeftVentricle,
    disc: Arc<Discretisation>,
    solver: Solver,
    names: Vec<String>,
    pressures: Vec<f64>,
}

impl FillingModel {
    /// Prepares the LV for repeated fillings through `pressures` (kPa, ascending), fitting the
    /// parameters `names` (others keep the model's values).
    pub fn new(lv: LeftVentricle, names: Vec<String>, pressures: Vec<f64>, par: Par) -> Result<Self, VentricleError> {
        if let Some(bad) = names.iter().find(|n| !PASSIVE_PARAMETERS.contains(&n.as_str())) {
            return Err(VentricleError::UnknownParameter(bad.clone(), "passive"));
        }
        let disc = lv.discretise()?;
        let solver = Solver::new(&lv.problem(disc.clone()), lv.newton.clone(), par)?;
        Ok(Self { lv, disc, solver, names, pressures })
    }

    /// Cavity volumes (mm³) at the pressures for parameters θ.
    pub fn volumes(&mut self, theta: &[f64]) -> Result<Vec<f64>, VentricleError> {
        let lv = self.lv.with_parameters(&self.names, theta)?;
        let problem = lv.problem(self.disc.clone());
        let steps = self.solver.solve(&problem, &self.pressures)?;
        let h = lv.geometry.base_height_mm;
        Ok(steps.iter().map(|s| cavity_volume(&self.disc, &s.u, h).0).collect())
    }
}

impl crate::optim::Evaluator for FillingModel {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, crate::optim::EvalFailure>> {
        points
            .iter()
            .map(|t| self.volumes(t).map_err(|e| crate::optim::EvalFailure { reason: e.to_string() }))
            .collect()
    }
}
