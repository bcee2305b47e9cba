//! Measured pressure–volume data: from continuous traces at their own rates (catheter pressure
//! and ECG at ≈ 1 kHz, cavity volume from imaging frames at ≈ 13 /s) to beats a calibration
//! can fit — the traces put on one clock, beats found, their phases labelled, each beat's
//! indices tabulated and what cannot be trusted flagged.
//!
//! Choices, each a standard one:
//! * end-diastole at the ECG's R-peaks; without an ECG, at the onset of each pressure upstroke;
//! * the volume aligned by a given shift, or by the shift that puts its (sub-frame) maximum on
//!   end-diastole, the median over beats;
//! * phases from the pressures ([`beats`]): ejection from LV pressure reaching the aortic
//!   (without an aortic trace, dP/dt max) to the incisura (without, dP/dt min); relaxation until
//!   the pressure falls to the next end-diastolic pressure (mitral opening);
//! * a beat's recording holds every signal at its own rate: the LV and aortic pressures
//!   low-passed to the import's bandwidth ([`beats::Instruments`], 50 Hz by default) at its
//!   Nyquist spacing, the volume at its frames — compared at what was measured, through each
//!   instrument's model ([`instrument`]), not at interpolated samples.
//!
//! Imports [`crate::model`] (the beat's phases and landmarks, the afterload an aortic
//! catheter sees) and the layers below it.

pub mod beats;
pub mod columns;
pub mod instrument;
pub mod recording;
pub mod signal;
pub mod transducer;

use crate::measured::recording::RecordingError;
use beats::{analyse, flag_outliers, pressure_derivative, Filtered, Instruments, MeasuredBeat};
use columns::Dimension;
use serde::{Deserialize, Serialize};

/// The columns of a pressure trace file: names as in its header, each ending in its unit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PressureColumns {
    /// Sample time (`_s` or `_ms`).
    pub time: String,
    /// LV cavity pressure (`_kPa` or `_mmHg`).
    pub lv_pressure: String,
    /// Aortic pressure (`_kPa` or `_mmHg`), if recorded: it times the valves.
    #[serde(default)]
    pub aortic_pressure: Option<String>,
    /// ECG (any unit), if recorded: its R-peaks are end-diastole.
    #[serde(default)]
    pub ecg: Option<String>,
}

/// The columns of a volume trace file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VolumeColumns {
    /// Frame time (`_s` or `_ms`).
    pub time: String,
    /// LV cavity volume (`_mm3` or `_ml`).
    pub lv_volume: String,
    /// Volume inside the epicardium (`_mm3` or `_ml`), if segmented: it sizes the wall.
    #[serde(default)]
    pub epicardial_volume: Option<String>,
}

/// The continuous traces of one recording on one clock (s).
#[derive(Clone, Debug, Default)]
pub struct Traces {
    /// Pressure sample times (s), strictly increasing.
    pub time_s: Vec<f64>,
    /// LV cavity pressure (kPa).
    pub lv_pressure_kpa: Vec<f64>,
    /// Aortic pressure at the same times (kPa).
    pub aortic_pressure_kpa: Option<Vec<f64>>,
    /// ECG at the same times (its own unit).
    pub ecg: Option<Vec<f64>>,
    /// Volume frame times (s) on the pressure's clock, the shift applied.
    pub frame_time_s: Vec<f64>,
    /// LV cavity volume at the frames (mm³).
    pub volume_mm3: Vec<f64>,
    /// Volume inside the epicardium at the frames (mm³): wall volume = this − cavity volume.
    pub epicardial_volume_mm3: Option<Vec<f64>>,
}

impl Traces {
    /// How long the pressure trace lasts (s; 0 for fewer than two samples).
    pub fn duration_s(&self) -> f64 {
        self.time_s.last().zip(self.time_s.first()).map_or(0.0, |(b, a)| b - a)
    }

    /// The traces of a pressure file and a volume file (CSV text), their columns named by
    /// `pc` and `vc`; errors name the file (`pressure` or `volume`), line and column.
    pub fn from_csv(
        pressure: &str,
        pc: &PressureColumns,
        volume: &str,
        vc: &VolumeColumns,
    ) -> Result<Self, (&'static str, RecordingError)> {
        let mut wanted = vec![(pc.time.as_str(), Dimension::Time), (pc.lv_pressure.as_str(), Dimension::Pressure)];
        wanted.extend(pc.aortic_pressure.as_deref().map(|c| (c, Dimension::Pressure)));
        wanted.extend(pc.ecg.as_deref().map(|c| (c, Dimension::Signal)));
        let mut p = columns::read(pressure, &wanted).map_err(|e| ("pressure", e))?.into_iter();
        let mut wanted = vec![(vc.time.as_str(), Dimension::Time), (vc.lv_volume.as_str(), Dimension::Volume)];
        wanted.extend(vc.epicardial_volume.as_deref().map(|c| (c, Dimension::Volume)));
        let (v, frame_lines) = columns::read_with_lines(volume, &wanted).map_err(|e| ("volume", e))?;
        let mut v = v.into_iter();
        let next = |it: &mut std::vec::IntoIter<Vec<f64>>| it.next().expect("a column asked for");
        let traces = Traces {
            time_s: next(&mut p),
            lv_pressure_kpa: next(&mut p),
            aortic_pressure_kpa: pc.aortic_pressure.as_ref().map(|_| next(&mut p)),
            ecg: pc.ecg.as_ref().map(|_| next(&mut p)),
            frame_time_s: next(&mut v),
            volume_mm3: next(&mut v),
            epicardial_volume_mm3: vc.epicardial_volume.as_ref().map(|_| next(&mut v)),
        };
        // The wall volume sizes the model: an epicardium inside the cavity has none.
        if let (Some(epi), Some(name)) = (&traces.epicardial_volume_mm3, &vc.epicardial_volume) {
            if let Some(k) = epi.iter().zip(&traces.volume_mm3).position(|(e, c)| e <= c) {
                let reason = format!(
                    "{} mm³ is not above the cavity's {} mm³: the wall volume must be positive",
                    epi[k], traces.volume_mm3[k]
                );
                return Err(("volume", RecordingError { line: frame_lines[k], column: Some(name.clone()), reason }));
            }
        }
        Ok(traces)
    }
}

/// How the volume is put on the pressure's clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Alignment {
    /// Add this shift (s) to the frame times.
    Given(f64),
    /// Estimate the shift within ± this (s) ([`signal::volume_shift`]).
    Estimate(f64),
}

/// The imported recording.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The shift added to the frame times (s).
    pub shift_s: f64,
    /// True when the shift was estimated.
    pub shift_estimated: bool,
    /// How end-diastole was found: `"ecg"` or `"pressure_upstroke"`.
    pub end_diastole_from: &'static str,
    /// The beats the volume covers, in order.
    pub beats: Vec<MeasuredBeat>,
    /// How the instruments were read.
    pub instruments: Instruments,
    /// The pressures as filtered for the comparison.
    pub filtered: Filtered,
}

/// Errors of an import.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ImportError {
    /// The pressure trace is shorter than the shortest beat accepted ([`MIN_RR_S`]).
    #[error("the pressure trace lasts {0} s, shorter than one beat (at least {MIN_RR_S} s)")]
    TooShort(f64),
    /// Fewer than two end-diastoles were found in the pressure trace.
    #[error("found {0} end-diastoles ({1}); at least two are needed for a beat")]
    NoBeats(usize, &'static str),
    /// No end-diastole lies within the volume frames with room for the shift search.
    #[error("no end-diastole lies within the volume frames (±{0} s): cannot estimate the shift; give `shift_s`")]
    NoOverlap(f64),
    /// The shifted volume frames cover no complete beat.
    #[error("the volume frames ({0:.3}–{1:.3} s after the shift) cover no complete beat")]
    NoCoveredBeat(f64, f64),
}

/// The shortest RR interval accepted (s): 150 ms, 400 beats/min.
pub const MIN_RR_S: f64 = 0.15;

/// [`import_with`] the default instruments.
pub fn import(traces: Traces, alignment: Alignment) -> Result<Imported, ImportError> {
    import_with(traces, alignment, Instruments::default())
}

/// Finds the beats of `traces` (frame times not yet shifted), aligns the volume, and
/// analyses every beat the frames cover, reading the instruments as `instruments` says.
pub fn import_with(
    mut traces: Traces,
    alignment: Alignment,
    instruments: Instruments,
) -> Result<Imported, ImportError> {
    let span = traces.duration_s();
    if span < MIN_RR_S {
        return Err(ImportError::TooShort(span));
    }
    let dpdt = pressure_derivative(&traces);
    let (eds, from) = match &traces.ecg {
        Some(ecg) => (signal::r_peaks(&traces.time_s, ecg, MIN_RR_S), "ecg"),
        None => (signal::upstrokes(&traces.time_s, &dpdt, MIN_RR_S), "pressure_upstroke"),
    };
    if eds.len() < 2 {
        return Err(ImportError::NoBeats(eds.len(), from));
    }
    let (shift_s, shift_estimated) = match alignment {
        Alignment::Given(s) => (s, false),
        Alignment::Estimate(range) => (
            signal::volume_shift(&eds, &traces.frame_time_s, &traces.volume_mm3, range)
                .ok_or(ImportError::NoOverlap(range))?,
            true,
        ),
    };
    traces.frame_time_s.iter_mut().for_each(|t| *t += shift_s);
    let filtered = Filtered::new(&traces, &instruments);
    let mut beats: Vec<MeasuredBeat> = Vec::new();
    for w in eds.windows(2) {
        if let Some(b) = analyse(&traces, &filtered, &dpdt, beats.len() + 1, w[0], w[1]) {
            beats.push(b);
        }
    }
    if beats.is_empty() {
        let ft = &traces.frame_time_s;
        return Err(ImportError::NoCoveredBeat(ft[0], ft[ft.len() - 1]));
    }
    flag_outliers(&mut beats);
    Ok(Imported { shift_s, shift_estimated, end_diastole_from: from, beats, instruments, filtered })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An epicardial volume not above the cavity's leaves no wall to size the model by: refused
    /// naming the volume file, its line and column (it was taken as a negative wall volume).
    #[test]
    fn an_epicardium_inside_the_cavity_is_refused() {
        let pc = PressureColumns { time: "t_s".into(), lv_pressure: "p_kPa".into(), aortic_pressure: None, ecg: None };
        let vc =
            VolumeColumns { time: "t_s".into(), lv_volume: "v_ml".into(), epicardial_volume: Some("epi_ml".into()) };
        let pressure = "t_s,p_kPa\n0,1\n0.001,1.1\n";
        let good = "t_s,v_ml,epi_ml\n0,80,170\n0.1,70,160\n";
        assert!(Traces::from_csv(pressure, &pc, good, &vc).is_ok());
        let (file, e) = Traces::from_csv(pressure, &pc, &good.replace("160", "60"), &vc).unwrap_err();
        assert_eq!((file, e.line, e.column.as_deref()), ("volume", 3, Some("epi_ml")), "{e}");
        assert!(e.reason.contains("wall volume"), "{e}");
    }

    /// A pressure trace shorter than a beat is refused before any work on its samples: 10⁶
    /// samples at 10 MHz (0.1 s) took minutes of sliding fits before.
    #[test]
    fn a_trace_shorter_than_a_beat_is_refused_first() {
        let n = 1_000_000;
        let time_s: Vec<f64> = (0..n).map(|k| k as f64 * 1e-7).collect();
        let traces = Traces {
            lv_pressure_kpa: vec![1.0; n],
            time_s,
            frame_time_s: vec![0.0, 0.05],
            volume_mm3: vec![80_000.0, 70_000.0],
            ..Default::default()
        };
        let e = import(traces, Alignment::Given(0.0)).unwrap_err();
        assert!(matches!(e, ImportError::TooShort(s) if (s - 0.1).abs() < 1e-6), "{e}");
    }
}
