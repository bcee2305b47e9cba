//! The thesis's verification beam (section 7.2): a block clamped at x = 0 with a dead
//! traction on its end face x = L, St Venant–Kirchhoff material.

use crate::mechanics::material::StVenantKirchhoff;
use crate::mechanics::solver::{NewtonSettings, SolveError, Solver};
use crate::mechanics::statics::{field_at, Constraint, Load, Problem};
use crate::numerics::discretisation::{Discretisation, DiscretisationError, Settings};
use crate::numerics::domain::Block;
use faer::Par;
use std::sync::Arc;

/// A cantilever problem. Units are whatever the caller uses consistently (the thesis: m, N/m²).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Cantilever {
    /// Edge lengths [L, W, H].
    pub size: [f64; 3],
    /// Material.
    pub material: StVenantKirchhoff,
    /// Discretisation settings.
    pub discretisation: Settings,
    /// Dimensionless penalty γ of the clamp (see [`crate::mechanics::statics`]).
    pub penalty: f64,
    /// Newton settings.
    pub newton: NewtonSettings,
}

/// Tip displacement per load step.
#[derive(Clone, Debug)]
pub struct TipResult {
    /// Traction (downward, −z) on the end face.
    pub traction: f64,
    /// Displacement of the end face's centre point.
    pub tip_displacement: [f64; 3],
    /// Newton iterations for the step.
    pub iterations: usize,
}

/// Failure to set up or solve the cantilever.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CantileverError {
    /// Bad discretisation.
    #[error(transparent)]
    Discretisation(#[from] DiscretisationError),
    /// Bad material parameter.
    #[error("material.{0}")]
    Material(#[from] crate::error::ParameterError),
    /// The solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

impl Cantilever {
    /// The thesis's beam: 10 × 1 × 1 m, 21 × 3 × 3 particles, E = 2100 N/m², ν = 0.3.
    pub fn thesis() -> Self {
        Self {
            size: [10.0, 1.0, 1.0],
            material: StVenantKirchhoff { youngs_modulus: 2100.0, poisson_ratio: 0.3 },
            discretisation: Settings { particles: [21, 3, 3], ..Settings::default() },
            penalty: crate::mechanics::statics::default_penalty(),
            newton: NewtonSettings::default(),
        }
    }

    /// Discretisation of the beam (reusable across solves with other materials or loads).
    pub fn discretise(&self) -> Result<Arc<Discretisation>, CantileverError> {
        let domain = Arc::new(Block { origin: [0.0; 3], size: self.size });
        Ok(Arc::new(Discretisation::new(domain, self.discretisation.clone())?))
    }

    /// The boundary-value problem for a unit downward traction on the end face.
    pub fn problem(&self, disc: Arc<Discretisation>) -> Result<Problem, CantileverError> {
        self.material.validate()?;
        let clamp = disc.face("x0").expect("block has face x0");
        let tip = disc.face("x1").expect("block has face x1");
        Ok(Problem {
            disc,
            material: Arc::new(self.material),
            constraints: vec![Constraint::fixed(clamp, [true; 3], self.penalty)],
            loads: vec![Load::Traction { face: tip, traction: [0.0, 0.0, -1.0] }],
            springs: Vec::new(),
        })
    }

    /// Centre of the end face.
    pub fn tip_point(&self) -> [f64; 3] {
        [self.size[0], 0.5 * self.size[1], 0.5 * self.size[2]]
    }

    /// Solves for each traction (ascending) and reports the tip displacement.
    pub fn solve(
        &self,
        disc: Arc<Discretisation>,
        tractions: &[f64],
        par: Par,
    ) -> Result<Vec<TipResult>, CantileverError> {
        let problem = self.problem(disc.clone())?;
        let mut solver = Solver::new(&problem, self.newton.clone(), par)?;
        let steps = solver.solve(&problem, tractions)?;
        let probe = disc.probe(self.tip_point())?;
        Ok(steps
            .into_iter()
            .map(|s| TipResult {
                traction: s.load_factor,
                tip_displacement: field_at(&probe, &s.u).0,
                iterations: s.iterations,
            })
            .collect())
    }

    /// Timoshenko beam tip deflection for end load P = t·W·H (small loads):
    /// δ = P L³/(3EI) + P L/(κ G A), κ = 10(1+ν)/(12+11ν) for a rectangle.
    pub fn timoshenko_deflection(&self, traction: f64) -> f64 {
        let [l, w, h] = self.size;
        let (e, nu) = (self.material.youngs_modulus, self.material.poisson_ratio);
        let area = w * h;
        let p = traction * area;
        let inertia = w * h * h * h / 12.0;
        let g = e / (2.0 * (1.0 + nu));
        let kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
        p * l * l * l / (3.0 * e * inertia) + p * l / (kappa * g * area)
    }
}
