//! Runs a Land et al. (2015) benchmark job: the reported points for every bulk penalty, so
//! that the convergence in A_comp is visible.

use crate::cantilever::parallelism;
use crate::form::{typed, JobError};
use crate::outcome::{Finding, Outcome};
use lvcal_core::numerics::discretisation::Settings;
use serde::{Deserialize, Serialize};

/// A Land et al. (2015) benchmark without active tension: 1 (beam under pressure) or 2
/// (ellipsoid inflation).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Land2015Job {
    /// 1 or 2.
    pub problem: u8,
    /// Particles, supports and quadrature; set `bulk_order` (1) against locking.
    pub discretisation: Settings,
    /// Bulk penalties A_comp (kPa), ascending: each is solved, the last is reported.
    pub bulk_kpa: Vec<f64>,
    /// Load steps to the full pressure.
    #[serde(default = "default_load_steps")]
    pub load_steps: usize,
}

fn default_load_steps() -> usize {
    10
}

/// Parses and validates a `land2015` job's body (the `kind` removed).
pub fn parse(value: serde_json::Value, origin: &str) -> Result<Land2015Job, JobError> {
    let job: Land2015Job = typed(value, origin)?;
    validate(&job).map_err(|(field, reason)| JobError::invalid(origin, &field, reason))?;
    Ok(job)
}

fn validate(l: &Land2015Job) -> Result<(), (String, String)> {
    if !(1..=3).contains(&l.problem) {
        return Err((
            "problem".into(),
            format!("{}: 1 (beam), 2 (ellipsoid inflation) or 3 (inflation and contraction)", l.problem),
        ));
    }
    l.discretisation.validate().map_err(|e| ("discretisation".into(), e.to_string()))?;
    if l.bulk_kpa.is_empty() || l.bulk_kpa.iter().any(|k| !(k.is_finite() && *k > 0.0)) {
        return Err(("bulk_kpa".into(), "needs positive values".into()));
    }
    if l.bulk_kpa.windows(2).any(|w| w[1] <= w[0]) {
        return Err(("bulk_kpa".into(), format!("{:?}: the bulk moduli must increase", l.bulk_kpa)));
    }
    if l.load_steps == 0 {
        return Err(("load_steps".into(), "at least one step".into()));
    }
    Ok(())
}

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
pub fn run(job: &Land2015Job, threads: usize) -> anyhow::Result<Outcome<Solved>> {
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
    Ok(Outcome { result, summary, files: Vec::new() })
}

impl Finding for Solved {}
