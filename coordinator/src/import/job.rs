//! The `import` job: continuous measured traces (a pressure file, a volume file) to beats a
//! calibration can fit ([`lvcal_core::measured`]). The files are read and checked here, so a
//! missing column or a bad cell is a job error naming the field, the file, line and column.

use crate::form::{typed, JobError};
use lvcal_core::measured::beats::Instruments;
use lvcal_core::measured::instrument::Stamp;
use lvcal_core::measured::{Alignment, PressureColumns, Traces, VolumeColumns};
use serde::Deserialize;
use std::path::Path;

/// A trace file: its path (relative to the job file) and the columns to read.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct TraceFile<C> {
    /// The CSV file (path relative to the job file).
    file: String,
    /// The columns to read.
    columns: C,
}

/// The volume file: a trace file with its frames' acquisition window.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct VolumeFile {
    /// The CSV file (path relative to the job file).
    file: String,
    /// The columns to read.
    columns: VolumeColumns,
    /// Each frame's acquisition window (s; default 0, a point sample).
    #[serde(default)]
    window_s: f64,
    /// Where a frame's time stamp lies in its window: `start` or `centre` (the default).
    #[serde(default)]
    stamp: Stamp,
}

#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
/// The job-file form of an `import` job: continuous pressure and volume traces.
pub(crate) struct ImportFile {
    /// The catheter's pressure trace(s).
    pressure: TraceFile<PressureColumns>,
    /// The volume frames.
    volume: VolumeFile,
    /// The catheter pressures' compared bandwidth (Hz; default 50).
    #[serde(default = "default_bandwidth")]
    bandwidth_hz: f64,
    /// Time (s) added to the volume's frame times; default: estimated within ±`max_shift_s`.
    #[serde(default)]
    shift_s: Option<f64>,
    /// The largest shift (s) the alignment searches (default 0.3).
    #[serde(default = "default_max_shift")]
    max_shift_s: f64,
}

fn default_max_shift() -> f64 {
    0.3
}

fn default_bandwidth() -> f64 {
    Instruments::default().bandwidth_hz
}

/// An import job.
#[derive(Debug, Clone)]
pub struct ImportJob {
    /// The traces as read (frame times not yet shifted).
    pub traces: Traces,
    /// `shift_s` (s, added to the volume's frame times) when given, else estimated within
    /// ±`max_shift_s` (s; default 0.3).
    pub alignment: Alignment,
    /// How the instruments are read: the pressures' bandwidth (Hz), the frames' window (s) and
    /// stamp.
    pub instruments: Instruments,
    /// The files read (pressure, volume), as the job names them.
    pub files: [String; 2],
}

/// Parses an `import` job and reads its traces.
pub fn parse(value: serde_json::Value, origin: &str, dir: &Path) -> Result<ImportJob, JobError> {
    let f: ImportFile = typed(value, origin)?;
    let invalid =
        |field: &str, reason: String| JobError::Invalid { path: origin.to_string(), field: field.into(), reason };
    let read = |rel: &str| {
        let path = dir.join(rel);
        std::fs::read_to_string(&path).map_err(|source| JobError::Read {
            what: "trace file",
            path: path.display().to_string(),
            source,
        })
    };
    let (pressure, volume) = (read(&f.pressure.file)?, read(&f.volume.file)?);
    let traces =
        Traces::from_csv(&pressure, &f.pressure.columns, &volume, &f.volume.columns).map_err(|(which, e)| {
            let file = if which == "pressure" { &f.pressure.file } else { &f.volume.file };
            invalid(&format!("{which}.file"), format!("{file}: {e}"))
        })?;
    // A shift beyond the pressure trace's duration puts no frame on it.
    let duration = traces.duration_s();
    let within = |s: f64| s.is_finite() && s.abs() <= duration;
    let alignment = match f.shift_s {
        Some(s) if within(s) => Alignment::Given(s),
        Some(s) => {
            let why = format!("{s:.4e} s: must be finite and within ± the pressure trace's {duration:.3} s");
            return Err(invalid("shift_s", why));
        }
        None if within(f.max_shift_s) && f.max_shift_s > 0.0 => Alignment::Estimate(f.max_shift_s),
        None => {
            let why = format!("{:.4e} s: must be > 0 and at most the pressure trace's {duration:.3} s", f.max_shift_s);
            return Err(invalid("max_shift_s", why));
        }
    };
    // The pressures' Nyquist spacing must hold samples; a frame window under a second.
    if !(f.bandwidth_hz.is_finite() && f.bandwidth_hz > 0.0 && f.bandwidth_hz <= 1e4) {
        return Err(invalid("bandwidth_hz", format!("{}: must lie in (0, 10000] Hz", f.bandwidth_hz)));
    }
    if !(f.volume.window_s.is_finite() && (0.0..1.0).contains(&f.volume.window_s)) {
        return Err(invalid("volume.window_s", format!("{}: must lie in [0, 1) s", f.volume.window_s)));
    }
    let instruments =
        Instruments { bandwidth_hz: f.bandwidth_hz, frame_window_s: f.volume.window_s, stamp: f.volume.stamp };
    Ok(ImportJob { traces, alignment, instruments, files: [f.pressure.file, f.volume.file] })
}
