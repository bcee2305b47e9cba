//! Runs the cantilever job: load-stepped tip deflections at the job's resolution and at any
//! refinements, beside the thesis's values and Timoshenko's small-load deflection.

use crate::job::{BeamSpec, CantileverJob};
use crate::{JobResult, Outcome};
use faer::Par;
use lvcal_core::benchmarks::cantilever::Cantilever;
use lvcal_core::mechanics::material::StVenantKirchhoff;
use lvcal_core::numerics::discretisation::Settings;
use serde::Serialize;
use std::time::Instant;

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
pub fn run(job: &CantileverJob, threads: usize) -> anyhow::Result<Outcome> {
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
    Ok(Outcome { result: JobResult::Cantilever(result), summary, files: Vec::new() })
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
