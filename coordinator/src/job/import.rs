//! The `import` job: continuous measured traces (a pressure file, a volume file) to beats a
//! calibration can fit ([`lvcal_core::measured`]). The files are read and checked here, so a
//! missing column or a bad cell is a job error naming the field, the file, line and column.

use super::{typed, JobError};
use lvcal_core::measured::{Alignment, PressureColumns, Traces, VolumeColumns};
use serde::Deserialize;
use std::path::Path;

/// A trace file: its path (relative to the job file) and the columns to read.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct TraceFile<C> {
    file: String,
    columns: C,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ImportFile {
    pressure: TraceFile<PressureColumns>,
    volume: TraceFile<VolumeColumns>,
    #[serde(default)]
    shift_s: Option<f64>,
    #[serde(default = "default_max_shift")]
    max_shift_s: f64,
}

fn default_max_shift() -> f64 {
    0.3
}

/// An import job.
#[derive(Debug, Clone)]
pub struct ImportJob {
    /// The traces as read (frame times not yet shifted).
    pub traces: Traces,
    /// `shift_s` (s, added to the volume's frame times) when given, else estimated within
    /// ±`max_shift_s` (s; default 0.3).
    pub alignment: Alignment,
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
    let alignment = match f.shift_s {
        Some(s) if s.is_finite() => Alignment::Given(s),
        Some(s) => return Err(invalid("shift_s", format!("{s}: must be finite"))),
        None if f.max_shift_s.is_finite() && f.max_shift_s > 0.0 => Alignment::Estimate(f.max_shift_s),
        None => return Err(invalid("max_shift_s", format!("{}: must be finite and > 0", f.max_shift_s))),
    };
    Ok(ImportJob { traces, alignment, files: [f.pressure.file, f.volume.file] })
}
