//! Runs a `simulate` job on an LV model: diastolic filling to the end-diastolic pressure,
//! `result.json` with the P–V curve, `filling.csv`, and VTU snapshots of chosen steps.

use crate::cantilever::parallelism;
use crate::job::SimulateJob;
use crate::{vtu, Outcome};
use serde_json::json;
use std::fmt::Write;
use std::time::Instant;

/// Simulates and builds `result.json`, the CSV and the VTU files.
pub fn run(job: &SimulateJob, threads: usize) -> anyhow::Result<Outcome> {
    let lv = &job.model;
    let start = Instant::now();
    let disc = lv.discretise()?;
    let pressures = job.filling.pressures();
    let lvcal_core::ventricle::Filling { curve, states } =
        lv.filling(disc.clone(), &pressures, parallelism(threads))?;
    let elapsed = start.elapsed().as_secs_f64();
    let mut csv = String::from("pressure_kPa,volume_mm3\n");
    for p in &curve {
        let _ = writeln!(csv, "{},{}", p.pressure_kpa, p.volume_mm3);
    }
    let mut files = vec![("filling.csv".to_string(), csv)];
    for &k in &job.vtu_steps {
        files.push((format!("filling_step{k}.vtu"), vtu::particles(&lv.particle_fields(&disc, &states[k])?)));
    }
    let (v0, ved) = (curve[0].volume_mm3, curve.last().expect("at least one step").volume_mm3);
    let summary = vec![format!(
        "LV filling: {} particles, {} DOFs: V = {:.2} ml unloaded → {:.2} ml at {} kPa ({elapsed:.2} s)",
        disc.particles.len(),
        disc.dofs(),
        v0 / 1e3,
        ved / 1e3,
        job.filling.end_diastolic_pressure_kpa
    )];
    let result = json!({
        "kind": "simulate",
        "particles": disc.particles.len(),
        "dofs": disc.dofs(),
        "filling": curve,
        "unloaded_volume_mm3": v0,
        "end_diastolic_volume_mm3": ved,
        "elapsed_s": elapsed,
    });
    Ok(Outcome { result, summary, files })
}
