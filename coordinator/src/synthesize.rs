//! Runs a `synthesize` job: one beat of an LV model at documented true parameters, sampled at
//! equal intervals from end-diastole, with documented Gaussian noise (ChaCha8 from a seed, so
//! the file regenerates bit for bit) — the recording a calibration test or example fits. Any
//! effect of the diagnosis catalogue can be switched on: heart parameters change the beat,
//! measurement parameters (offsets, the pressure's lag) the sampled signals, before the noise.
//! Writes `recording.csv` (with the phase column), `truth.json` ({name: value}) and
//! `result.json`.

use crate::cantilever::parallelism;
use crate::job::SynthesizeJob;
use crate::{JobResult, Outcome};
use lvcal_core::measured::recording::{phases, Recording};
use lvcal_core::model::cycle::Landmarks;
use lvcal_core::model::parameters::Named;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;
use std::collections::BTreeMap;

/// The recording made: the truth and effects {name: value, each its unit}, its sampling and
/// noise, and the simulated beat's landmarks and phase durations (s).
#[derive(Debug, Serialize)]
pub struct Synthesized {
    /// `"synthesize"`.
    pub kind: &'static str,
    pub truth: BTreeMap<&'static str, f64>,
    pub effects: BTreeMap<&'static str, f64>,
    pub points: usize,
    pub interval_s: f64,
    pub noise: NoiseReport,
    pub landmarks: Landmarks,
    pub durations_s: [Option<f64>; 3],
}

/// The noise added: standard deviations (kPa, mm³) and the generator's seed.
#[derive(Debug, Serialize)]
pub struct NoiseReport {
    #[serde(rename = "pressure_kPa")]
    pub pressure_kpa: f64,
    pub volume_mm3: f64,
    pub seed: u64,
}

/// Simulates, samples and adds the noise.
pub fn run(job: &SynthesizeJob, threads: usize) -> anyhow::Result<Outcome> {
    use lvcal_core::calibration::beat::BeatOutputs;
    use lvcal_core::calibration::measurement::Measurement;
    use lvcal_core::model::parameters::Parameters;
    let effects = job.effects.iter().filter_map(|(p, v)| Some((p.heart()?, *v)));
    let (ids, values): (Vec<_>, Vec<f64>) = job.truth.iter().copied().chain(effects).unzip();
    let lv = job.model.with_parameters(&ids, &values)?;
    let mut measurement = Measurement::default();
    let measured: Vec<_> = job.effects.iter().filter_map(|(p, v)| Some((p.measurement()?, *v))).collect();
    measurement.set(&measured)?;
    let mut heart = lvcal_core::model::heart::Heart::new(lv.clone(), lv.discretise()?, parallelism(threads))?;
    let beat = heart.beat();
    if let Some(f) = &beat.failure {
        anyhow::bail!("the beat at the true parameters failed: {f}");
    }
    let end = job.duration_s.unwrap_or_else(|| beat.trace.last().map_or(0.0, |s| s.time_s));
    let times: Vec<f64> = (0..).map(|k| k as f64 * job.interval_s).take_while(|t| *t <= end + 1e-12).collect();
    let outputs = BeatOutputs::series(times.clone(), measurement);
    let series = outputs.of(&beat, &lv.afterload).map_err(anyhow::Error::msg)?;
    let (mut p, mut v) = (series[..times.len()].to_vec(), series[times.len()..].to_vec());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(job.noise.seed);
    let noise = |sd: f64| Normal::new(0.0, sd).map_err(|e| anyhow::anyhow!("noise: {e}"));
    let (np, nv) = (noise(job.noise.pressure_kpa)?, noise(job.noise.volume_mm3)?);
    for k in 0..times.len() {
        p[k] += np.sample(&mut rng);
        v[k] += nv.sample(&mut rng);
    }
    // A recording lvcal's own reader would refuse is not written.
    if let Some(k) = v.iter().position(|v| *v <= 0.0) {
        anyhow::bail!(
            "noise.volume_mm3: {} mm³ of noise makes the volume {:.1} mm³ at t = {:.4} s; a recording needs volumes > 0",
            job.noise.volume_mm3,
            v[k],
            times[k]
        );
    }
    let recording = Recording {
        phase: Some(phases(&beat.trace, &times)),
        time_s: times,
        pressure_kpa: p,
        volume_mm3: v,
        ..Recording::default()
    };
    let l = &beat.landmarks;
    let result = Synthesized {
        kind: "synthesize",
        truth: by_name(&job.truth),
        effects: by_name(&job.effects),
        points: recording.len(),
        interval_s: job.interval_s,
        noise: NoiseReport {
            pressure_kpa: job.noise.pressure_kpa,
            volume_mm3: job.noise.volume_mm3,
            seed: job.noise.seed,
        },
        landmarks: *l,
        durations_s: beat.durations_s(),
    };
    let summary = vec![format!(
        "synthesized {} points every {} s to t = {:.3} s (noise sd {} kPa, {} mm³, seed {}): recording.csv, truth.json",
        recording.len(),
        job.interval_s,
        end,
        job.noise.pressure_kpa,
        job.noise.volume_mm3,
        job.noise.seed
    )];
    let files = vec![
        ("recording.csv".to_string(), recording.to_csv()),
        ("truth.json".to_string(), serde_json::to_string_pretty(&by_name(&job.truth))? + "\n"),
        ("effects.json".to_string(), serde_json::to_string_pretty(&by_name(&job.effects))? + "\n"),
    ];
    Ok(Outcome { result: JobResult::Synthesize(result), summary, files })
}

/// {name: value} of parameter values, as the job file gave them.
fn by_name<P: Named>(values: &[(P, f64)]) -> BTreeMap<&'static str, f64> {
    values.iter().map(|(p, v)| (p.name(), *v)).collect()
}
