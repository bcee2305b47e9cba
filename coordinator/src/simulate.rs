//! Runs a `simulate` job on an LV model: diastolic filling to the end-diastolic pressure,
//! `result.json` with the P–V curve, `filling.csv`, and VTU snapshots of chosen steps; or,
//! with `"beat": true`, the whole beat: landmarks, durations, stroke volume, `trace.csv`, SVG
//! plots of the PV loop and of P(t), V(t), and VTU snapshots at the landmarks.

use crate::cantilever::parallelism;
use crate::job::SimulateJob;
use crate::{vtu, JobResult, Outcome};
use lvcal_core::mechanics::cavity::PvPoint;
use lvcal_core::model::cycle::{BeatFailure, BeatStats, Landmarks};
use serde::Serialize;
use std::fmt::Write;
use std::time::Instant;

/// What a simulation found: the filling's P–V curve, or the whole beat (pressures kPa, volumes
/// mm³, times s).
#[derive(Debug, Serialize)]
#[serde(untagged)]
pub enum Simulated {
    Filling(Filled),
    Beat(Box<Beaten>),
}

/// A filling's P–V curve.
#[derive(Debug, Serialize)]
pub struct Filled {
    /// `"simulate"`.
    pub kind: &'static str,
    pub particles: usize,
    pub dofs: usize,
    pub filling: Vec<PvPoint>,
    pub unloaded_volume_mm3: f64,
    pub end_diastolic_volume_mm3: f64,
    pub elapsed_s: f64,
}

/// A whole beat.
#[derive(Debug, Serialize)]
pub struct Beaten {
    /// `"simulate"`.
    pub kind: &'static str,
    pub particles: usize,
    pub dofs: usize,
    pub filling: Vec<PvPoint>,
    pub landmarks: Landmarks,
    pub durations_s: Durations,
    pub stroke_volume_mm3: Option<f64>,
    pub ejection_fraction: Option<f64>,
    pub failure: Option<BeatFailure>,
    pub stats: BeatStats,
    pub elapsed_s: f64,
}

/// The phases' durations (s), where the beat reached them.
#[derive(Debug, Serialize)]
pub struct Durations {
    pub ivc: Option<f64>,
    pub ejection: Option<f64>,
    pub ivr: Option<f64>,
}

/// Simulates and builds `result.json`, the CSV and the VTU files.
pub fn run(job: &SimulateJob, threads: usize) -> anyhow::Result<Outcome> {
    if job.beat {
        return beat(job, threads);
    }
    let lv = &job.model;
    let start = Instant::now();
    let disc = lv.discretise()?;
    let pressures = job.filling.pressures();
    let lvcal_core::model::ventricle::Filling { curve, states } =
        lv.ventricle.filling(disc.clone(), &pressures, parallelism(threads))?;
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
    let result = Simulated::Filling(Filled {
        kind: "simulate",
        particles: disc.particles.len(),
        dofs: disc.dofs(),
        filling: curve,
        unloaded_volume_mm3: v0,
        end_diastolic_volume_mm3: ved,
        elapsed_s: elapsed,
    });
    Ok(Outcome { result: JobResult::Simulate(result), summary, files })
}

/// One beat of the model.
fn beat(job: &SimulateJob, threads: usize) -> anyhow::Result<Outcome> {
    use crate::plot::{lines, Series};
    let lv = &job.model;
    let start = Instant::now();
    let disc = lv.discretise()?;
    let mut heart = lvcal_core::model::heart::Heart::new(lv.clone(), disc.clone(), parallelism(threads))?;
    let b = heart.beat();
    let elapsed = start.elapsed().as_secs_f64();
    let mut csv = String::from("time_s,pressure_kPa,volume_mm3,flow_mm3_per_s,phase\n");
    for s in &b.trace {
        let _ =
            writeln!(csv, "{},{},{},{},{}", s.time_s, s.pressure_kpa, s.volume_mm3, s.flow_mm3_per_s, s.phase.name());
    }
    let loop_points: Vec<(f64, f64)> = b
        .filling
        .iter()
        .map(|p| (p.volume_mm3 / 1e3, p.pressure_kpa))
        .chain(b.trace.iter().map(|s| (s.volume_mm3 / 1e3, s.pressure_kpa)))
        .collect();
    let pv = lines("PV loop", "volume (ml)", "pressure (kPa)", &[Series { label: "LV", points: loop_points }])?;
    let over_time =
        |f: &dyn Fn(&lvcal_core::model::cycle::Sample) -> f64| b.trace.iter().map(|s| (s.time_s, f(s))).collect();
    let p_t = lines(
        "Pressure",
        "time (s)",
        "pressure (kPa)",
        &[Series { label: "P", points: over_time(&|s| s.pressure_kpa) }],
    )?;
    let v_t = lines(
        "Volume",
        "time (s)",
        "volume (ml)",
        &[Series { label: "V", points: over_time(&|s| s.volume_mm3 / 1e3) }],
    )?;
    let mut files = vec![
        ("trace.csv".to_string(), csv),
        ("pv_loop.svg".to_string(), pv),
        ("pressure_time.svg".to_string(), p_t),
        ("volume_time.svg".to_string(), v_t),
    ];
    if !job.vtu_steps.is_empty() {
        for (kind, u) in &b.states {
            files.push((format!("{}.vtu", kind.name()), vtu::particles(&lv.particle_fields(&disc, u)?)));
        }
    }
    let [ivc, ejection, ivr] = b.durations_s();
    let l = &b.landmarks;
    let mut summary = vec![format!(
        "LV beat: {} particles, {} DOFs, {} steps ({} rejected), {} Newton iterations, {} factorisations, {elapsed:.2} s",
        disc.particles.len(),
        disc.dofs(),
        b.stats.steps,
        b.stats.rejected_steps,
        b.stats.solver.newton_iterations,
        b.stats.solver.factorisations
    )];
    let show = |name: &str, m: Option<lvcal_core::model::cycle::Landmark>| {
        m.map(|m| {
            format!(
                "  {name}: t = {:.1} ms, P = {:.2} kPa, V = {:.2} ml",
                1e3 * m.time_s,
                m.pressure_kpa,
                m.volume_mm3 / 1e3
            )
        })
    };
    summary.extend(
        [
            show("end-diastole", l.end_diastole),
            show("end-IVC", l.end_ivc),
            show("peak pressure", l.peak_pressure),
            show("end-ejection", l.end_ejection),
            show("end-IVR", l.end_ivr),
        ]
        .into_iter()
        .flatten(),
    );
    if let (Some(sv), Some(ef)) = (b.stroke_volume_mm3(), b.ejection_fraction()) {
        summary.push(format!("  stroke volume {:.2} ml, ejection fraction {:.1} %", sv / 1e3, 100.0 * ef));
    }
    if let Some(f) = &b.failure {
        summary.push(format!("  the beat failed: {f}"));
    }
    let result = Simulated::Beat(Box::new(Beaten {
        kind: "simulate",
        particles: disc.particles.len(),
        dofs: disc.dofs(),
        stroke_volume_mm3: b.stroke_volume_mm3(),
        ejection_fraction: b.ejection_fraction(),
        filling: b.filling,
        landmarks: b.landmarks,
        durations_s: Durations { ivc, ejection, ivr },
        failure: b.failure,
        stats: b.stats,
        elapsed_s: elapsed,
    }));
    Ok(Outcome { result: JobResult::Simulate(result), summary, files })
}
