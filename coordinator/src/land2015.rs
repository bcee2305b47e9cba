//! Runs a Land et al. (2015) benchmark job: the reported points for every bulk penalty, so
//! that the convergence in A_comp is visible.

use crate::cantilever::parallelism;
use crate::job::Land2015Job;
use crate::Outcome;
use serde_json::{json, Value};

/// Solves the problem for each bulk penalty and builds `result.json` and the summary.
pub fn run(job: &Land2015Job, threads: usize) -> anyhow::Result<Outcome> {
    let par = parallelism(threads);
    let mut runs = Vec::new();
    let mut summary = Vec::new();
    for &k in &job.bulk_kpa {
        let settings = job.discretisation.clone();
        let points: Value = if job.problem == 1 {
            let tip = lvcal_core::benchmarks::land2015::problem1(settings, k, job.load_steps, par)?.points;
            summary.push(format!("Land 2015 problem 1, A_comp = {k} kPa: (10, 0.5, 1) → {tip:.4?} mm"));
            json!({ "(10, 0.5, 1)": tip })
        } else {
            let solve = if job.problem == 2 {
                lvcal_core::benchmarks::land2015::problem2
            } else {
                lvcal_core::benchmarks::land2015::problem3
            };
            let (endo, epi) = solve(settings, k, job.load_steps, par)?.points;
            summary.push(format!(
                "Land 2015 problem {}, A_comp = {k} kPa: endo apex {endo:.4?}, epi apex {epi:.4?} mm",
                job.problem
            ));
            json!({ "endocardial apex": endo, "epicardial apex": epi })
        };
        runs.push(json!({ "bulk_kPa": k, "points_mm": points }));
    }
    let last = runs.last().map(|r| r["points_mm"].clone()).unwrap_or(Value::Null);
    let result = json!({ "kind": "land2015", "problem": job.problem, "points_mm": last, "bulk_convergence": runs });
    Ok(Outcome { result, summary, files: Vec::new() })
}
