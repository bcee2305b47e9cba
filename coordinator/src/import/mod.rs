//! Runs an `import` job: the measured traces to beats ([`lvcal_core::measured::import`]).
//! Writes `beats.csv` (the beat table, one row per beat; `beats.md`, the same for reading),
//! `beat-<k>.csv` (each beat's
//! recording in the calibration's format: the volume frames, the pressure at them, phases),
//! `pv-loops.svg` (every beat's loop, the volume interpolated between frames for the drawing
//! only) and `result.json` (the alignment, the wall volume, the table as JSON).

use crate::outcome::{Finding, Outcome};
use crate::plot::{lines, Series};
use job::ImportJob;
use lvcal_core::calibration::beat::{RecordingNoise, SignalNoise};
use lvcal_core::calibration::measurement::Measurement;
use lvcal_core::diagnosis::noise::{estimate, estimate_correlated, Correlated};
use lvcal_core::measured::beats::Instruments;
use lvcal_core::measured::beats::{BeatSummary, Flag};
use lvcal_core::measured::instrument::{filter_sigma_s, filtered_ar1};
use lvcal_core::measured::signal::{interpolate, median};
use lvcal_core::measured::{import_with, ImportError, Imported, Traces};
use lvcal_core::model::cycle::Phase;
use serde::Serialize;
use std::collections::BTreeMap;

pub mod job;

/// The beat table as Markdown, in the units a reader of PV loops expects (ml, kPa, ms).
fn markdown(beats: &[&BeatSummary]) -> String {
    let mut s = String::from(
        "| beat | HR (bpm) | EDV (ml) | ESV (ml) | SV (ml) | EF (%) | EDP (kPa) | ESP (kPa) | P max (kPa) | dP/dt max, min (kPa/s) | τ, Weiss (ms) | ringing (Hz) | flags |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for b in beats {
        let flags: Vec<String> = b.flags.iter().map(Flag::name).collect();
        s += &format!(
            "| {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.3} | {:.2} | {:.2} | {:.0}, {:.0} | {}, {} | {} | {} |\n",
            b.beat,
            b.hr_bpm,
            b.edv_mm3 / 1e3,
            b.esv_mm3 / 1e3,
            b.sv_mm3 / 1e3,
            100.0 * b.ef,
            b.edp_kpa,
            b.esp_kpa,
            b.p_max_kpa,
            b.dpdt_max_kpa_s,
            b.dpdt_min_kpa_s,
            b.tau_s.map_or("–".into(), |t| format!("{:.0}", t * 1e3)),
            b.tau_weiss_s.map_or("–".into(), |t| format!("{:.0}", t * 1e3)),
            b.ringing_hz.map_or("–".into(), |f| format!("{f:.1}")),
            flags.join(", ")
        );
    }
    s
}

/// An import that found no beat to give, as the job's field it is about and why: the pressure
/// file (too short, no end-diastoles), the shift's search range, or the shift that moved the
/// frames off every beat.
pub fn failure(job: &ImportJob, e: &ImportError) -> (String, String) {
    let [pressure, volume] = &job.files;
    match e {
        ImportError::TooShort(_) | ImportError::NoBeats(..) => ("pressure.file".into(), format!("{pressure}: {e}")),
        ImportError::NoOverlap(_) => ("max_shift_s".into(), format!("{e} (volume.file {volume})")),
        ImportError::NoCoveredBeat(..) => match job.alignment {
            lvcal_core::measured::Alignment::Given(_) => ("shift_s".into(), e.to_string()),
            lvcal_core::measured::Alignment::Estimate(_) => ("volume.file".into(), format!("{volume}: {e}")),
        },
    }
}

/// What an import found: the alignment (s), the wall volume (mm³), each signal's noise, the
/// instruments' settings and the beat table.
#[derive(Debug, Serialize)]
pub struct ImportReport {
    /// `"import"`.
    pub kind: &'static str,
    /// The pressure and volume files.
    pub files: [String; 2],
    pub shift_s: f64,
    pub shift_estimated: bool,
    pub end_diastole_from: &'static str,
    pub wall_volume_mm3: Option<f64>,
    pub noise: Option<NoiseOfRecording>,
    pub bandwidth_hz: f64,
    pub frame_window_s: f64,
    pub beats: Vec<BeatSummary>,
}

/// Each signal's noise: raw (σ in its unit, AR(1) φ at the trace's own sampling) and as
/// compared (after the import's low-pass and decimation).
#[derive(Debug, Serialize)]
pub struct NoiseOfRecording {
    pub raw: BTreeMap<&'static str, RawNoise>,
    pub compared: RecordingNoise,
}

/// A trace's noise at its own sampling.
#[derive(Debug, Serialize)]
pub struct RawNoise {
    pub sd: f64,
    pub phi: f64,
}

/// Imports the recording.
pub fn run(job: &ImportJob) -> anyhow::Result<Outcome<ImportReport>> {
    let start = std::time::Instant::now();
    let imported = import_with(job.traces.clone(), job.alignment, job.instruments).map_err(|e| {
        let (field, why) = failure(job, &e);
        anyhow::anyhow!("field `{field}`: {why}")
    })?;
    let mut table = BeatSummary::COLUMNS.join(",") + "\n";
    let mut files = Vec::new();
    for b in &imported.beats {
        table.push_str(&(b.summary.row() + "\n"));
        files.push((format!("beat-{}.csv", b.summary.beat), b.recording.to_csv()));
    }
    files.push(("beats.csv".to_string(), table));
    let beats: Vec<&BeatSummary> = imported.beats.iter().map(|b| &b.summary).collect();
    files.push(("beats.md".to_string(), markdown(&beats)));
    files.push(("pv-loops.svg".to_string(), loops(&job.traces, imported.shift_s, &imported.beats)?));
    let wall = wall_volume(&job.traces);
    let flagged: Vec<String> = imported
        .beats
        .iter()
        .filter(|b| !b.summary.flags.is_empty())
        .map(|b| format!("{} ({})", b.summary.beat, serde_json::to_string(&b.summary.flags).unwrap_or_default()))
        .collect();
    let noise = recording_noise(&imported, &job.traces).map(|(compared, raw)| NoiseOfRecording {
        raw: raw.iter().map(|(name, c)| (*name, RawNoise { sd: c.noise.sd, phi: c.phi })).collect(),
        compared,
    });
    let result = ImportReport {
        kind: "import",
        files: job.files.clone(),
        shift_s: imported.shift_s,
        shift_estimated: imported.shift_estimated,
        end_diastole_from: imported.end_diastole_from,
        wall_volume_mm3: wall,
        noise,
        bandwidth_hz: job.instruments.bandwidth_hz,
        frame_window_s: job.instruments.frame_window_s,
        beats: beats.iter().map(|b| (*b).clone()).collect(),
    };
    let (first, last) = (&imported.beats[0].summary, &imported.beats[imported.beats.len() - 1].summary);
    let mut summary = vec![
        format!(
            "import: {} beats (end-diastole from {}), volume shifted by {:+.4} s ({}), {:.2} s",
            beats.len(),
            imported.end_diastole_from,
            imported.shift_s,
            if imported.shift_estimated { "estimated" } else { "given" },
            start.elapsed().as_secs_f64()
        ),
        format!(
            "  EDV {:.1} → {:.1} ml, EDP {:.3} → {:.3} kPa, heart rate {:.1} bpm",
            first.edv_mm3 / 1e3,
            last.edv_mm3 / 1e3,
            first.edp_kpa,
            last.edp_kpa,
            first.hr_bpm
        ),
    ];
    if let Some(w) = wall {
        summary.push(format!("  wall volume {:.1} ml (median of the frames' epicardial − cavity volume)", w / 1e3));
    }
    if !flagged.is_empty() {
        summary.push(format!("  flagged: {}", flagged.join(", ")));
    }
    summary.push("  wrote beats.csv, beats.md, beat-<k>.csv, pv-loops.svg".into());
    Ok(Outcome { result, summary, files })
}

/// The noise of each signal over the beats the import found (DESIGN §9.1), from differences
/// within phases, pooled over every beat (twenty beats' data, not one's):
/// * the catheter pressures from their raw samples ([`estimate_correlated`]: third differences at
///   1–8 samples, where a beat is locally cubic), then carried through the import's low-pass
///   and decimation ([`filtered_ar1`]) — the noise the compared samples carry;
/// * the volume from its frames' third differences within phases (white: at 13 frames/s the
///   frames are separate acquisitions, and a correlation between them cannot be told from the
///   beat's own curvature).
///
/// `traces` are the job's (frames unshifted). The estimates, each signal's (name, raw noise).
pub fn recording_noise(
    imported: &Imported,
    traces: &Traces,
) -> Option<(RecordingNoise, Vec<(&'static str, Correlated)>)> {
    let (first, last) = (imported.beats.first()?.summary.t_ed_s, imported.beats.last()?.summary.t_next_ed_s);
    let t = &traces.time_s;
    let f = &imported.filtered;
    let (a, b) = (t.partition_point(|&s| s < first), t.partition_point(|&s| s < last));
    let phase_at = |s: f64| {
        let beat = imported.beats.iter().find(|x| s >= x.summary.t_ed_s && s < x.summary.t_next_ed_s)?;
        Some(beat.summary.phase_at(s))
    };
    let phases: Vec<Phase> = t[a..b].iter().map(|&s| phase_at(s).unwrap_or(Phase::Refilling)).collect();
    let sigma = filter_sigma_s(imported.instruments.bandwidth_hz);
    let compared = |raw: &[f64]| {
        let c = estimate_correlated(&raw[a..b], Some(&phases))?;
        let (sd, phi) = filtered_ar1(c.noise.sd, c.phi, f.dt, sigma, f.decimation);
        Some((c, SignalNoise { sd, kappa: (1.0 + phi) / (1.0 - phi), dof: Some(c.noise.dof) }))
    };
    let (frame_t, frame_v): (Vec<f64>, Vec<f64>) = traces
        .frame_time_s
        .iter()
        .map(|s| s + imported.shift_s)
        .zip(traces.volume_mm3.iter().copied())
        .filter(|(s, _)| (first..last).contains(s))
        .unzip();
    let frame_phases: Vec<Phase> = frame_t.iter().map(|&s| phase_at(s).unwrap_or(Phase::Refilling)).collect();
    let volume = Correlated::white(estimate(&frame_v, Some(&frame_phases))?);
    let (lv, pressure) = compared(&traces.lv_pressure_kpa)?;
    let aortic = traces.aortic_pressure_kpa.as_deref().and_then(compared);
    let noise = RecordingNoise {
        pressure,
        volume: SignalNoise { sd: volume.noise.sd, kappa: 1.0, dof: Some(volume.noise.dof) },
        aortic: aortic.map(|a| a.1),
    };
    let mut found = vec![("pressure", lv), ("volume", volume)];
    found.extend(aortic.map(|a| ("aortic", a.0)));
    Some((noise, found))
}

/// The measurement operators an import's instruments imply: the frames' window and stamp, the
/// pressures' Gaussian low-pass.
pub fn measurement(instruments: &Instruments) -> Measurement {
    Measurement {
        volume_window_s: instruments.frame_window_s,
        volume_stamp: instruments.stamp,
        pressure_filter_s: filter_sigma_s(instruments.bandwidth_hz),
        ..Measurement::default()
    }
}

/// The wall's volume (mm³): the median over frames of epicardial − cavity volume (the wall is
/// nearly incompressible, so any frame measures it; the median resists segmentation misses).
pub fn wall_volume(traces: &Traces) -> Option<f64> {
    let epi = traces.epicardial_volume_mm3.as_ref()?;
    Some(median(&epi.iter().zip(&traces.volume_mm3).map(|(e, v)| e - v).collect::<Vec<_>>()))
}

/// Every beat's PV loop: the pressure every 4 ms or more, the volume interpolated between frames.
fn loops(traces: &Traces, shift_s: f64, beats: &[lvcal_core::measured::beats::MeasuredBeat]) -> anyhow::Result<String> {
    let frames: Vec<f64> = traces.frame_time_s.iter().map(|t| t + shift_s).collect();
    let labels: Vec<String> = beats.iter().map(|b| format!("beat {}", b.summary.beat)).collect();
    let series: Vec<Series> = beats
        .iter()
        .zip(&labels)
        .map(|(b, label)| {
            let (a, z) = (b.summary.t_ed_s, b.summary.t_next_ed_s);
            let mut last = f64::NEG_INFINITY;
            let points = traces
                .time_s
                .iter()
                .zip(&traces.lv_pressure_kpa)
                .filter(|(&t, _)| {
                    (a..z).contains(&t) && t >= last + 4e-3 && {
                        last = t;
                        true
                    }
                })
                .map(|(&t, &p)| (interpolate(&frames, &traces.volume_mm3, t) / 1e3, p))
                .collect();
            Series { label, points }
        })
        .collect();
    lines("Measured PV loops", "volume (ml)", "pressure (kPa)", &series)
}

impl Finding for ImportReport {}
