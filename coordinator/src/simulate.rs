//! Runs a `simulate` job on an LV model: diastolic filling to the end-diastolic pressure,
//! `result.json` with the P–V curve, `filling.csv`, and VTU snapshots of chosen steps; or,
//! with `"beat": true`, the whole beat: landmarks, durations, stroke volume, `trace.csv`, SVG
//! plots of the PV loop and of P(t), V(t), and VTU snapshots at the landmarks.

use crate::cantilever::parallelism;
use crate::form::{resolve, typed, ventricle, JobError};
use crate::outcome::{Finding, Outcome};
use crate::vtu;
use lvcal_core::mechanics::cavity::PvPoint;
use lvcal_core::model::cycle::CycleSettings;
use lvcal_core::model::cycle::{BeatFailure, BeatStats, Landmarks};
use lvcal_core::model::heart::{HeartModel, HeartParameter};
use lvcal_core::model::parameters::Named;
use serde::{Deserialize, Serialize};
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

/// The job-file form of a `simulate` job; `model` is an inline model or a model file's path
/// (relative to the job file); `parameters` {name: value} (names and units as in a
/// calibration's `parameters`) replace the model's values.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct SimulateFile {
    /// The model: a model file's path (relative to the job file) or the model inline.
    #[schemars(with = "crate::form::ModelRef")]
    model: serde_json::Value,
    /// The filling phase.
    #[serde(default)]
    filling: FillingSpec,
    /// Filling steps (0 = unloaded, k = k-th pressure) to write as VTU files; for a beat,
    /// any non-empty list writes VTU snapshots at the landmarks.
    #[serde(default)]
    vtu_steps: Vec<usize>,
    /// Simulate the whole beat instead of the filling alone.
    #[serde(default)]
    beat: bool,
    /// {name: value} replacing the model's values (names and units as in a calibration's
    /// `parameters`).
    #[serde(default)]
    parameters: std::collections::BTreeMap<String, f64>,
}

/// A simulation of an LV model.
#[derive(Debug, Clone)]
pub struct SimulateJob {
    /// The model.
    pub model: HeartModel,
    /// The filling phase.
    pub filling: FillingSpec,
    /// Filling steps (0 = unloaded, k = k-th pressure) to write as VTU files; for a beat,
    /// any non-empty list writes VTU snapshots at the landmarks.
    pub vtu_steps: Vec<usize>,
    /// Simulate the whole beat (model fields `active`, `activation`, `windkessel`, `cycle`)
    /// instead of the filling alone.
    pub beat: bool,
}

/// Diastolic filling: pressure from 0 to the end-diastolic pressure in equal steps.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct FillingSpec {
    /// End-diastolic pressure (kPa).
    pub end_diastolic_pressure_kpa: f64,
    /// Number of pressure steps.
    pub steps: usize,
}

/// The beat's filling defaults ([`CycleSettings`]): one end-diastolic pressure and one step
/// count whether a filling is simulated alone or as the start of a beat.
impl Default for FillingSpec {
    fn default() -> Self {
        let c = CycleSettings::default();
        Self { end_diastolic_pressure_kpa: c.end_diastolic_pressure_kpa, steps: c.filling_steps }
    }
}

impl FillingSpec {
    /// The pressures of the steps (kPa).
    pub fn pressures(&self) -> Vec<f64> {
        (1..=self.steps).map(|k| self.end_diastolic_pressure_kpa * k as f64 / self.steps as f64).collect()
    }
}

/// Parses and validates a `simulate` job's body (the `kind` removed), the model read and its
/// `parameters` set.
pub fn parse(value: serde_json::Value, origin: &str, dir: &Path) -> Result<SimulateJob, JobError> {
    let f: SimulateFile = typed(value, origin)?;
    let (ids, values): (Vec<_>, Vec<f64>) =
        resolve(&f.parameters, "parameters", origin, HeartParameter::parse)?.into_iter().unzip();
    let model = ventricle(f.model, origin, dir)?
        .with_parameters(&ids, &values)
        .map_err(|e| JobError::invalid(origin, "parameters", e.to_string()))?;
    let job = SimulateJob { model, filling: f.filling, vtu_steps: f.vtu_steps, beat: f.beat };
    validate(&job).map_err(|(field, reason)| JobError::invalid(origin, &field, reason))?;
    Ok(job)
}

fn validate(s: &SimulateJob) -> Result<(), (String, String)> {
    s.model.validate().map_err(|e| ("model".to_string(), e.to_string()))?;
    let [nt, nl, nc] = s.model.ventricle.discretisation.particles;
    if nt < 2 || nl < 2 || nc < 3 {
        return Err((
            "model.discretisation.particles".into(),
            format!("[{nt}, {nl}, {nc}]: need ≥ 2 transmural, ≥ 2 rings, ≥ 3 around"),
        ));
    }
    let f = &s.filling;
    if !(f.end_diastolic_pressure_kpa.is_finite() && f.end_diastolic_pressure_kpa > 0.0) {
        return Err((
            "filling.end_diastolic_pressure_kpa".into(),
            format!("{}: must be positive", f.end_diastolic_pressure_kpa),
        ));
    }
    if f.steps == 0 {
        return Err(("filling.steps".into(), "at least one step".into()));
    }
    if let Some(k) = s.vtu_steps.iter().find(|&&k| k > f.steps) {
        return Err(("vtu_steps".into(), format!("step {k} beyond the {} filling steps", f.steps)));
    }
    Ok(())
}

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
pub fn run(job: &SimulateJob, threads: usize) -> anyhow::Result<Outcome<Simulated>> {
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
    Ok(Outcome { result, summary, files })
}

/// One beat of the model.
fn beat(job: &SimulateJob, threads: usize) -> anyhow::Result<Outcome<Simulated>> {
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
    Ok(Outcome { result, summary, files })
}

impl Finding for Simulated {}
