//! Runs the cantilever job: load-stepped tip deflections at the job's resolution and at any
//! refinements, beside the thesis's values and Timoshenko's small-load deflection.

use crate::form::{typed, JobError};
use crate::outcome::{Finding, Outcome};
use faer::Par;
use lvcal_core::benchmarks::cantilever::Cantilever;
use lvcal_core::mechanics::material::StVenantKirchhoff;
use lvcal_core::mechanics::solver::NewtonSettings;
use lvcal_core::numerics::discretisation::Settings;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The thesis's cantilever beam (section 7.2). Specified in SI units as in the thesis
/// (m, N/m² = Pa); the solver is unit-consistent, and every field names its unit.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BeamSpec {
    /// Beam edge lengths [L, W, H] (m).
    pub size_m: [f64; 3],
    /// Young's modulus E (Pa).
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio ν (dimensionless).
    pub poisson_ratio: f64,
    /// Downward (−z) dead tractions on the end face x = L, one load step each, ascending (Pa).
    pub tractions_pa: Vec<f64>,
    /// Particles, supports and quadrature.
    #[serde(default = "default_beam_discretisation")]
    pub discretisation: Settings,
    /// Dimensionless clamp penalty γ (β = γ E / h).
    #[serde(default = "lvcal_core::mechanics::statics::default_penalty")]
    pub penalty: f64,
    /// Newton settings.
    #[serde(default)]
    pub newton: NewtonSettings,
}

/// The cantilever job: solve the beam and report its tip displacement per load step.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CantileverJob {
    /// The beam.
    pub beam: BeamSpec,
    /// Further particle lattices to solve the same loads on, to show convergence.
    #[serde(default)]
    pub refinements: Vec<[usize; 3]>,
    /// Reference vertical tip deflections to report beside ours, one per traction (m).
    #[serde(default)]
    pub reference_tip_deflection_m: Vec<f64>,
}

fn default_beam_discretisation() -> Settings {
    Settings { particles: [21, 3, 3], ..Settings::default() }
}

/// Parses and validates a `cantilever` job's body (the `kind` removed).
pub fn parse(value: serde_json::Value, origin: &str) -> Result<CantileverJob, JobError> {
    let job: CantileverJob = typed(value, origin)?;
    validate(&job).map_err(|(field, reason)| JobError::invalid(origin, &field, reason))?;
    Ok(job)
}

fn validate(c: &CantileverJob) -> Result<(), (String, String)> {
    validate_beam(&c.beam, "beam")?;
    for (k, r) in c.refinements.iter().enumerate() {
        if r.iter().any(|&n| n < 2) {
            return Err((format!("refinements[{k}]"), format!("{r:?}: need at least 2 particles per direction")));
        }
    }
    if !c.reference_tip_deflection_m.is_empty() && c.reference_tip_deflection_m.len() != c.beam.tractions_pa.len() {
        return Err(("reference_tip_deflection_m".into(), "needs one value per traction".into()));
    }
    Ok(())
}

pub(crate) fn validate_beam(b: &BeamSpec, at: &str) -> Result<(), (String, String)> {
    let field = |f: &str| format!("{at}.{f}");
    if b.size_m.iter().any(|&s| !(s.is_finite() && s > 0.0)) {
        return Err((field("size_m"), format!("{:?}: every edge must be positive", b.size_m)));
    }
    let m = lvcal_core::mechanics::material::StVenantKirchhoff {
        youngs_modulus: b.youngs_modulus_pa,
        poisson_ratio: b.poisson_ratio,
    };
    m.validate().map_err(|e| {
        (field(if e.name() == "youngs_modulus" { "youngs_modulus_pa" } else { "poisson_ratio" }), e.to_string())
    })?;
    if b.tractions_pa.is_empty() {
        return Err((field("tractions_pa"), "at least one load step is needed".into()));
    }
    if b.tractions_pa.iter().any(|t| !t.is_finite()) || b.tractions_pa.windows(2).any(|w| w[1] <= w[0]) {
        return Err((field("tractions_pa"), format!("{:?}: must be finite and strictly ascending", b.tractions_pa)));
    }
    b.discretisation.validate().map_err(|e| (field("discretisation"), e.to_string()))?;
    b.newton.validate().map_err(|e| (field("newton"), e.to_string()))?;
    if !(b.penalty.is_finite() && b.penalty > 0.0) {
        return Err((field("penalty"), format!("{}: must be positive", b.penalty)));
    }
    Ok(())
}

/// The core beam for a spec, on the given particle lattice.
pub fn beam(spec: &BeamSpec, particles: [usize; 3]) -> Cantilever {
    Cantilever {
        size: spec.size_m,
        material: StVenantKirchhoff { youngs_modulus: spec.youngs_modulus_pa, poisson_ratio: spec.poisson_ratio },
        discretisation: Settings { particles, ..spec.discretisation.clone() },
        penalty: spec.penalty,
        newton: spec.newton.clone(),
    }
}

/// faer parallelism for a thread count.
pub fn parallelism(threads: usize) -> Par {
    if threads <= 1 {
        Par::Seq
    } else {
        Par::rayon(threads)
    }
}

/// The cantilever's tip deflections on its lattice and on each refinement (lengths m,
/// stresses Pa).
#[derive(Debug, Serialize)]
pub struct Solved {
    /// `"cantilever"`.
    pub kind: &'static str,
    pub units: Units,
    /// The job's lattice, flattened: its particles, particle count, DOFs and steps.
    #[serde(flatten)]
    pub lattice: Lattice,
    /// The refined lattices, in the job's order.
    pub refinements: Vec<Lattice>,
    /// Timoshenko's tip deflection per unit traction (m/Pa), the small-load limit.
    pub timoshenko_small_load_compliance_m_per_pa: f64,
}

/// The result's units.
#[derive(Debug, Serialize)]
pub struct Units {
    pub length: &'static str,
    pub stress: &'static str,
}

/// One lattice's solve.
#[derive(Debug, Serialize)]
pub struct Lattice {
    pub particles: [usize; 3],
    pub particle_count: usize,
    pub dofs: usize,
    /// Wall time of the solve (s); left out of the job's own lattice, as before.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elapsed_s: Option<f64>,
    pub steps: Vec<Step>,
}

/// One load step: the traction (Pa), the tip's displacement (m), Newton's iterations and the
/// reference vertical deflection (m) where the job gives one.
#[derive(Debug, Serialize)]
pub struct Step {
    pub traction_pa: f64,
    pub tip_displacement_m: [f64; 3],
    pub newton_iterations: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference_vertical_m: Option<f64>,
}

/// Solves the job and builds `result.json` and the summary.
pub fn run(job: &CantileverJob, threads: usize) -> anyhow::Result<Outcome<Solved>> {
    let par = parallelism(threads);
    let spec = &job.beam;
    let mut lattices = vec![spec.discretisation.particles];
    lattices.extend(job.refinements.iter().copied());
    let mut runs = Vec::new();
    let mut summary = Vec::new();
    for (k, &n) in lattices.iter().enumerate() {
        let b = beam(spec, n);
        let start = Instant::now();
        let disc = b.discretise()?;
        let steps = b.solve(disc.clone(), &spec.tractions_pa, par)?;
        let elapsed = start.elapsed().as_secs_f64();
        let deflections: Vec<String> = steps.iter().map(|s| metres(-s.tip_displacement[2])).collect();
        summary.push(format!(
            "{} {:>4} particles ({}×{}×{}): tip deflection [m] {} ({elapsed:.2} s)",
            if k == 0 { "cantilever" } else { "  refined " },
            disc.particles.len(),
            n[0],
            n[1],
            n[2],
            deflections.join(", ")
        ));
        let steps = steps
            .iter()
            .enumerate()
            .map(|(k, s)| Step {
                traction_pa: s.traction,
                tip_displacement_m: s.tip_displacement,
                newton_iterations: s.iterations,
                reference_vertical_m: job.reference_tip_deflection_m.get(k).copied(),
            })
            .collect();
        let (particle_count, dofs) = (disc.particles.len(), disc.dofs());
        runs.push(Lattice { particles: n, particle_count, dofs, elapsed_s: Some(elapsed), steps });
    }
    if !job.reference_tip_deflection_m.is_empty() {
        let r: Vec<String> = job.reference_tip_deflection_m.iter().map(|&v| metres(v)).collect();
        summary.push(format!("reference (thesis)        : tip deflection [m] {}", r.join(", ")));
    }
    let mut lattice = runs.remove(0);
    lattice.elapsed_s = None;
    let result = Solved {
        kind: "cantilever",
        units: Units { length: "m", stress: "Pa" },
        lattice,
        refinements: runs,
        timoshenko_small_load_compliance_m_per_pa: beam(spec, spec.discretisation.particles).timoshenko_deflection(1.0),
    };
    Ok(Outcome { result, summary, files: Vec::new() })
}

/// A deflection in metres to four places, or four significant digits when it is below a millimetre
/// (a tiny load's answer is tiny, not zero).
fn metres(v: f64) -> String {
    if v == 0.0 || v.abs() >= 1e-3 {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

impl Finding for Solved {}
