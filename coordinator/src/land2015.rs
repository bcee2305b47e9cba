//! Runs a Land et al. (2015) benchmark job: the reported points for every bulk penalty, so
//! that the convergence in A_comp is visible.

use crate::cantilever::parallelism;
use crate::job::Land2015Job;
use crate::{JobResult, Outcome};
use serde::Serialize;

/// The benchmark's reported points (mm) at the last bulk penalty, and at each.
#[derive(Debug, Serialize)]
pub struct Solved {
    /// `"land2015"`.
    pub kind: &'static str,
    pub problem: u8,
    /// The points at the last (largest) penalty; null without one.
    pub points_mm: Option<Points>,
    pub bulk_convergence: Vec<AtBulk>,
}

/// The points at one bulk penalty A_comp (kPa).
#[derive(Debug, Clone, Serialize)]
pub struct AtBulk {
    #[serde(rename = "bulk_kPa")]
    pub bulk_kpa: f64,
    pub points_mm: Points,
}

/// The points a problem reports (mm): the beam's tip (problem 1), or the endocardial and
/// epicardial apex (problems 2 and 3).
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum Points {
    Beam {
        #[serde(rename = "(10, 0.5, 1)")]
        tip: [f64; 3],
    },
    Ellipsoid {
        #[serde(rename = "endocardial apex")]
        endo: [f64; 3],
        #[serde(rename = "epicardial apex")]
        epi: [f64; 3],
    },
}

/// Solves the problem for each bulk penalty and builds `result.json` and the summary.
pub fn run(job: &Land2015Job, threads: usize) -> anyhow::Result<Outcome> {
    let par = parallelism(threads);
    let mut runs = Vec::new();
    let mut summary = Vec::new();
    for &k in &job.bulk_kpa {
        let settings = job.discretisation.clone();
        let points = if job.problem == 1 {
            let tip = lvcal_core::benchmarks::land2015::problem1(settings, k, job.load_steps, par)?.points;
            summary.push(format!("Land 2015 problem 1, A_comp = {k} kPa: (10, 0.5, 1) → {tip:.4?} mm"));
            Points::Beam { tip }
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
            Points::Ellipsoid { endo, epi }
        };
        runs.push(AtBulk { bulk_kpa: k, points_mm: points });
    }
    let points_mm = runs.last().map(|r| r.points_mm.clone());
    let result = Solved { kind: "land2015", problem: job.problem, points_mm, bulk_convergence: runs };
    Ok(Outcome { result: JobResult::Land2015(result), summary, files: Vec::new() })
}
