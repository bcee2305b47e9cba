//! Runs the cantilever job: load-stepped tip deflections at the job's resolution and at any
//! refinements, beside the thesis's values and Timoshenko's small-load deflection.

use crate::job::{BeamSpec, CantileverJob};
use crate::Outcome;
use faer::Par;
use lvcal_core::benchmarks::cantilever::{Cantilever, TipResult};
use lvcal_core::mechanics::material::StVenantKirchhoff;
use lvcal_core::numerics::discretisation::Settings;
use serde_json::{json, Value};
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

fn steps_json(job: &CantileverJob, steps: &[TipResult]) -> Value {
    Value::Array(
        steps
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let mut v = json!({
                    "traction_pa": s.traction,
                    "tip_displacement_m": s.tip_displacement,
                    "newton_iterations": s.iterations,
                });
                if let Some(r) = job.reference_tip_deflection_m.get(k) {
                    v["reference_vertical_m"] = json!(r);
                }
                v
            })
            .collect(),
    )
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
        runs.push(json!({
            "particles": n,
            "particle_count": disc.particles.len(),
            "dofs": disc.dofs(),
            "elapsed_s": elapsed,
            "steps": steps_json(job, &steps),
        }));
    }
    if !job.reference_tip_deflection_m.is_empty() {
        let r: Vec<String> = job.reference_tip_deflection_m.iter().map(|&v| metres(v)).collect();
        summary.push(format!("reference (thesis)        : tip deflection [m] {}", r.join(", ")));
    }
    let first = runs.remove(0);
    let result = json!({
        "kind": "cantilever",
        "units": {"length": "m", "stress": "Pa"},
        "particles": first["particles"],
        "particle_count": first["particle_count"],
        "dofs": first["dofs"],
        "steps": first["steps"],
        "refinements": runs,
        "timoshenko_small_load_compliance_m_per_pa": beam(spec, spec.discretisation.particles).timoshenko_deflection(1.0),
    });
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
