//! A recorded beat: cavity pressure and volume over time from end-diastole (t = 0), measured or
//! generated, and the simulated trace sampled at the recording's own time points — the fixed-
//! length data vector a systolic calibration compares (DESIGN §7; the thesis's vector changed
//! length with the phase durations, 7.3.2.2).
//!
//! CSV form: a header naming the columns with their units — `time_s`, `pressure_kPa` (or
//! `pressure_mmHg`), `volume_mm3` (or `volume_ml`), optionally `aortic_pressure_kPa` (or
//! `aortic_pressure_mmHg`) and `phase` (ivc, ejection, ivr, refilling) — then one row per time
//! point, times strictly increasing from t ≥ 0. Each signal keeps its own rate: a row may leave
//! the pressure, aortic pressure or volume cell empty (a catheter's 1 kHz rows between imaging
//! frames), and the rows with a volume are the frames. A recording whose every row holds both
//! pressure and volume (and no aortic pressure) is the plain form, one time base for both.

use crate::error::Invalid;
use crate::model::cycle::{Landmark, Phase, Sample};
use serde::{Deserialize, Serialize};

/// kPa per mmHg.
pub const KPA_PER_MMHG: f64 = 0.133_322_387_415;

/// Pressure and volume at increasing times since end-diastole.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Recording {
    /// Time since end-diastole (s) of the volume frames, strictly increasing, ≥ 0.
    pub time_s: Vec<f64>,
    /// Cavity pressure at the frames (kPa): recorded there, or interpolated from the pressure's
    /// own samples ([`Recording::lv_pressure`]).
    #[serde(rename = "pressure_kPa")]
    pub pressure_kpa: Vec<f64>,
    /// Cavity volume (mm³), positive.
    pub volume_mm3: Vec<f64>,
    /// The phase of each point, where the recording names it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<Vec<Phase>>,
    /// The LV pressure at its own times, where they are not the frames'.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lv_pressure: Option<Signal>,
    /// The aortic pressure at its own times, where recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aortic_pressure: Option<Signal>,
}

/// One signal at its own times since end-diastole.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Signal {
    /// Times (s), strictly increasing, ≥ 0.
    pub time_s: Vec<f64>,
    /// Values in lvcal's unit (kPa for pressures).
    pub values: Vec<f64>,
    /// The phase at each time, where the recording names it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<Vec<Phase>>,
}

/// A recording that cannot be used: the line (1-based, the header is line 1), the column where
/// one is at fault, and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("line {line}{}: {reason}", column.as_ref().map(|c| format!(", column `{c}`")).unwrap_or_default())]
pub struct RecordingError {
    pub line: usize,
    pub column: Option<String>,
    pub reason: String,
}

/// The columns a recording's header may name: (name, quantity, factor to the internal unit).
const COLUMNS: [(&str, Quantity, f64); 8] = [
    ("time_s", Quantity::Time, 1.0),
    ("pressure_kPa", Quantity::Pressure, 1.0),
    ("pressure_mmHg", Quantity::Pressure, KPA_PER_MMHG),
    ("aortic_pressure_kPa", Quantity::Aortic, 1.0),
    ("aortic_pressure_mmHg", Quantity::Aortic, KPA_PER_MMHG),
    ("volume_mm3", Quantity::Volume, 1.0),
    ("volume_ml", Quantity::Volume, 1000.0),
    ("phase", Quantity::Phase, 1.0),
];

#[derive(Clone, Copy, Debug, PartialEq)]
enum Quantity {
    Time,
    Pressure,
    Aortic,
    Volume,
    Phase,
}

/// One row as read: its time and the cells present.
#[derive(Default)]
struct Row {
    time: f64,
    pressure: Option<f64>,
    aortic: Option<f64>,
    volume: Option<f64>,
    phase: Option<Phase>,
}

impl Recording {
    /// Parses and validates CSV text (module docs), converting to kPa and mm³.
    pub fn from_csv(text: &str) -> Result<Self, RecordingError> {
        let err = |line: usize, column: Option<&str>, reason: String| RecordingError {
            line,
            column: column.map(str::to_string),
            reason,
        };
        let mut reader =
            csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(text.as_bytes());
        let header = reader.headers().map_err(|e| err(1, None, e.to_string()))?.clone();
        let mut slots: Vec<(String, Quantity, f64)> = Vec::new();
        for name in header.iter() {
            let Some(&(_, q, f)) = COLUMNS.iter().find(|(n, ..)| n.eq_ignore_ascii_case(name)) else {
                let known: Vec<&str> = COLUMNS.iter().map(|c| c.0).collect();
                return Err(err(1, Some(name), format!("unknown column; the columns are {known:?}")));
            };
            if let Some((other, ..)) = slots.iter().find(|(_, q2, _)| *q2 == q) {
                return Err(err(1, Some(name), format!("gives the same quantity as column `{other}`")));
            }
            slots.push((name.to_string(), q, f));
        }
        for (q, name) in
            [(Quantity::Time, "time_s"), (Quantity::Pressure, "pressure_kPa"), (Quantity::Volume, "volume_mm3")]
        {
            if !slots.iter().any(|s| s.1 == q) {
                return Err(err(1, Some(name), "missing (the header names time, pressure and volume)".into()));
            }
        }
        let has_phase = slots.iter().any(|s| s.1 == Quantity::Phase);
        let has_aortic = slots.iter().any(|s| s.1 == Quantity::Aortic);
        let mut rows: Vec<Row> = Vec::new();
        for row in reader.records() {
            let row = row.map_err(|e| err(e.position().map_or(0, |p| p.line() as usize), None, e.to_string()))?;
            let line = row.position().map_or(0, |p| line_of(text, p));
            let mut r = Row::default();
            for ((name, q, factor), cell) in slots.iter().zip(row.iter()) {
                let column = Some(name.as_str());
                if *q == Quantity::Phase {
                    let phase = serde_json::from_value(serde_json::Value::String(cell.to_ascii_lowercase()))
                        .map_err(|_| err(line, column, format!("`{cell}`: one of ivc, ejection, ivr, refilling")))?;
                    r.phase = Some(phase);
                    continue;
                }
                if cell.is_empty() && *q != Quantity::Time {
                    continue;
                }
                let v: f64 = cell.parse().map_err(|_| err(line, column, format!("`{cell}` is not a number")))?;
                // Finite in the file's unit and in ours (1e306 ml is infinite in mm³).
                let v = v * factor;
                if !v.is_finite() {
                    return Err(err(line, column, format!("`{cell}` is not finite (in lvcal's units)")));
                }
                match q {
                    Quantity::Time => {
                        if v < 0.0 {
                            return Err(err(line, column, format!("{v} s: t = 0 is end-diastole; times are ≥ 0")));
                        }
                        if rows.last().is_some_and(|p| v <= p.time) {
                            return Err(err(line, column, format!("{v} s: times must increase strictly")));
                        }
                        r.time = v;
                    }
                    Quantity::Pressure => r.pressure = Some(v),
                    Quantity::Aortic => r.aortic = Some(v),
                    Quantity::Volume => {
                        if let Some(why) = volume_refusal(v) {
                            return Err(err(line, column, format!("`{cell}`: {why}")));
                        }
                        r.volume = Some(v);
                    }
                    Quantity::Phase => unreachable!("handled above"),
                }
            }
            if r.pressure.is_none() && r.aortic.is_none() && r.volume.is_none() {
                return Err(err(line, None, "the row holds no pressure, aortic pressure or volume".into()));
            }
            rows.push(r);
        }
        Self::from_rows(&rows, has_phase, has_aortic)
    }

    /// The recording of rows read: the frames are the rows with a volume; the pressure keeps its
    /// own rows where they are not the frames'.
    fn from_rows(rows: &[Row], has_phase: bool, has_aortic: bool) -> Result<Self, RecordingError> {
        let whole = |line: usize, reason: String| RecordingError { line, column: None, reason };
        let signal = |pick: fn(&Row) -> Option<f64>| {
            let kept: Vec<&Row> = rows.iter().filter(|r| pick(r).is_some()).collect();
            Signal {
                time_s: kept.iter().map(|r| r.time).collect(),
                values: kept.iter().filter_map(|r| pick(r)).collect(),
                phase: has_phase.then(|| kept.iter().filter_map(|r| r.phase).collect()),
            }
        };
        let frames: Vec<&Row> = rows.iter().filter(|r| r.volume.is_some()).collect();
        if frames.len() < 2 {
            return Err(whole(1, format!("{} rows with a volume; at least 2 are needed", frames.len())));
        }
        let pressure = signal(|r| r.pressure);
        if pressure.time_s.len() < 2 {
            return Err(whole(1, format!("{} rows with a pressure; at least 2 are needed", pressure.time_s.len())));
        }
        let plain = rows.iter().all(|r| r.pressure.is_some() && r.volume.is_some());
        let time_s: Vec<f64> = frames.iter().map(|r| r.time).collect();
        let pressure_kpa = if plain {
            frames.iter().filter_map(|r| r.pressure).collect()
        } else {
            time_s.iter().map(|&t| interpolate(&pressure.time_s, &pressure.values, t)).collect()
        };
        let aortic = signal(|r| r.aortic);
        if has_aortic && aortic.time_s.len() < 2 {
            let n = aortic.time_s.len();
            return Err(whole(1, format!("{n} rows with an aortic pressure; at least 2 are needed")));
        }
        Ok(Recording {
            time_s,
            pressure_kpa,
            volume_mm3: frames.iter().filter_map(|r| r.volume).collect(),
            phase: has_phase.then(|| frames.iter().filter_map(|r| r.phase).collect()),
            lv_pressure: (!plain).then_some(pressure),
            aortic_pressure: has_aortic.then_some(aortic),
        })
    }

    /// True when the signals keep times of their own (the plain form has one time base).
    pub fn is_multirate(&self) -> bool {
        self.lv_pressure.is_some() || self.aortic_pressure.is_some()
    }

    /// The LV pressure as compared: its own samples, or the frames'.
    pub fn pressure_signal(&self) -> Signal {
        self.lv_pressure.clone().unwrap_or_else(|| Signal {
            time_s: self.time_s.clone(),
            values: self.pressure_kpa.clone(),
            phase: self.phase.clone(),
        })
    }

    /// Every signal compared, named as the diagnosis names them, in the beat outputs' order:
    /// `pressure`, `volume`, and `aortic` where recorded.
    pub fn signals(&self) -> Vec<(&'static str, Signal)> {
        let mut all = vec![("pressure", self.pressure_signal()), ("volume", self.volume_signal())];
        all.extend(self.aortic_pressure.clone().map(|a| ("aortic", a)));
        all
    }

    /// The number of compared values: every signal's samples.
    pub fn series_len(&self) -> usize {
        self.signals().iter().map(|(_, s)| s.values.len()).sum()
    }

    /// The volume frames as a signal.
    pub fn volume_signal(&self) -> Signal {
        Signal { time_s: self.time_s.clone(), values: self.volume_mm3.clone(), phase: self.phase.clone() }
    }

    /// The CSV form (kPa, mm³), which [`Recording::from_csv`] reads back exactly.
    pub fn to_csv(&self) -> String {
        if !self.is_multirate() {
            let mut out = String::from("time_s,pressure_kPa,volume_mm3");
            out.push_str(if self.phase.is_some() { ",phase\n" } else { "\n" });
            for k in 0..self.time_s.len() {
                out.push_str(&format!("{:?},{:?},{:?}", self.time_s[k], self.pressure_kpa[k], self.volume_mm3[k]));
                match &self.phase {
                    Some(p) => out.push_str(&format!(",{}\n", p[k].name())),
                    None => out.push('\n'),
                }
            }
            return out;
        }
        // Every time of every signal, each row with the cells it has.
        let pressure = self.pressure_signal();
        let volume = self.volume_signal();
        let aortic = self.aortic_pressure.as_ref();
        let mut times: Vec<f64> = pressure.time_s.iter().chain(&volume.time_s).copied().collect();
        times.extend(aortic.iter().flat_map(|a| a.time_s.iter().copied()));
        times.sort_by(f64::total_cmp);
        times.dedup();
        let find = |s: &Signal, t: f64| s.time_s.binary_search_by(|x| x.total_cmp(&t)).ok();
        let cell = |s: &Signal, t: f64| find(s, t).map_or(String::new(), |k| format!("{:?}", s.values[k]));
        let mut out = String::from("time_s,pressure_kPa");
        out.push_str(if aortic.is_some() { ",aortic_pressure_kPa,volume_mm3" } else { ",volume_mm3" });
        out.push_str(if self.phase.is_some() { ",phase\n" } else { "\n" });
        for t in times {
            out.push_str(&format!("{t:?},{}", cell(&pressure, t)));
            if let Some(a) = aortic {
                out.push_str(&format!(",{}", cell(a, t)));
            }
            out.push_str(&format!(",{}", cell(&volume, t)));
            if self.phase.is_some() {
                let phase = [&pressure, &volume]
                    .into_iter()
                    .chain(aortic)
                    .find_map(|s| Some(s.phase.as_ref()?[find(s, t)?]))
                    .map_or("", Phase::name);
                out.push_str(&format!(",{phase}"));
            }
            out.push('\n');
        }
        out
    }

    /// Points.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// True without points.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// The landmarks of (7.18–7.19) — end-IVC, peak pressure, end-ejection — from the phase
    /// column: the last IVC point, the pressure maximum, the last ejection point.
    pub fn landmarks(&self) -> Result<[Landmark; 3], Invalid> {
        let phase = self
            .phase
            .as_ref()
            .ok_or(Invalid::new("phase", "the landmark objective needs the recording's `phase` column"))?;
        let at = |k: usize| Landmark {
            time_s: self.time_s[k],
            pressure_kpa: self.pressure_kpa[k],
            volume_mm3: self.volume_mm3[k],
        };
        let last = |p: Phase| {
            phase.iter().rposition(|q| *q == p).map(at).ok_or(Invalid::new("phase", format!("no {} point", p.name())))
        };
        let samples: Vec<Sample> = (0..self.len())
            .map(|k| Sample {
                time_s: self.time_s[k],
                pressure_kpa: self.pressure_kpa[k],
                volume_mm3: self.volume_mm3[k],
                flow_mm3_per_s: 0.0,
                phase: phase[k],
            })
            .collect();
        let peak = crate::model::cycle::peak(&samples).ok_or(Invalid::new("time_s", "no points"))?;
        Ok([last(Phase::Ivc)?, peak, last(Phase::Ejection)?])
    }
}

/// The largest volume a reader takes, 10⁹ mm³ (a cubic metre, a thousand times any heart's):
/// beyond it the column holds another unit, and the model's sizing and every fit downstream
/// would take it as a cavity.
pub const MAX_VOLUME_MM3: f64 = 1e9;

/// Why a measured volume (mm³) is none a model can take, if it is not — the one rule of every
/// reader (recordings, the import's traces), which name the cell before it.
pub(crate) fn volume_refusal(v: f64) -> Option<String> {
    if v <= 0.0 {
        Some("a volume must be positive".into())
    } else if v > MAX_VOLUME_MM3 {
        Some(format!("{v:.3e} mm³ is above 10⁹ mm³ (a cubic metre): no heart's — another unit?"))
    } else {
        None
    }
}

/// The file's line (1-based) of the record the CSV reader started at `at`: the reader starts a
/// record where the comment lines before it begin, so those are counted past — only they are
/// scanned, so reading stays linear in the file.
pub(crate) fn line_of(text: &str, at: &csv::Position) -> usize {
    let (mut byte, mut line) = ((at.byte() as usize).min(text.len()), at.line() as usize);
    while text[byte..].starts_with('#') {
        match text[byte..].find('\n') {
            Some(n) => (byte, line) = (byte + n + 1, line + 1),
            None => break,
        }
    }
    line
}

/// y at `at` by linear interpolation of (t, y), t increasing; held at the ends.
pub fn interpolate(t: &[f64], y: &[f64], at: f64) -> f64 {
    let k = t.partition_point(|&s| s < at);
    if k == 0 {
        return y[0];
    }
    if k == t.len() {
        return y[t.len() - 1];
    }
    let w = (at - t[k - 1]) / (t[k] - t[k - 1]);
    y[k - 1] + w * (y[k] - y[k - 1])
}

/// Pressures and volumes of `trace` (accepted steps, times increasing) at `times`, linearly
/// interpolated between steps and held at the last step's values after it (a beat that ends
/// before the recording does keeps the length of the data vector). As the steps' times move
/// smoothly with the parameters, so do these values.
pub fn sample(trace: &[Sample], times: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut k = 0;
    times
        .iter()
        .map(|&t| {
            while k + 2 < trace.len() && trace[k + 1].time_s < t {
                k += 1;
            }
            match trace {
                [] => (f64::NAN, f64::NAN),
                [only] => (only.pressure_kpa, only.volume_mm3),
                _ => {
                    let (a, b) = (&trace[k], &trace[k + 1]);
                    let w = ((t - a.time_s) / (b.time_s - a.time_s)).clamp(0.0, 1.0);
                    if w == 1.0 {
                        return (b.pressure_kpa, b.volume_mm3);
                    }
                    (
                        a.pressure_kpa + w * (b.pressure_kpa - a.pressure_kpa),
                        a.volume_mm3 + w * (b.volume_mm3 - a.volume_mm3),
                    )
                }
            }
        })
        .unzip()
}

/// The phase of `trace` at each of `times`: that of the step containing it (the last phase
/// after the end).
pub fn phases(trace: &[Sample], times: &[f64]) -> Vec<Phase> {
    times
        .iter()
        .map(|&t| trace.iter().find(|s| s.time_s >= t).or(trace.last()).map_or(Phase::Ivc, |s| s.phase))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str =
        "time_s,pressure_kPa,volume_mm3,phase\n0,1,80000,ivc\n0.01,5,80000,ivc\n0.02,12,78000,ejection\n";

    #[test]
    fn reads_converts_and_round_trips() {
        let r = Recording::from_csv(GOOD).unwrap();
        assert_eq!(r.time_s, [0.0, 0.01, 0.02]);
        assert_eq!(r.phase.as_ref().unwrap()[2], Phase::Ejection);
        assert_eq!(Recording::from_csv(&r.to_csv()).unwrap(), r);
        let huge = Recording::from_csv("time_s,pressure_kPa,volume_ml\n0,1,1e306\n").unwrap_err().to_string();
        assert!(huge.contains("volume_ml") && huge.contains("not finite"), "{huge}");
        let mmhg = Recording::from_csv("time_s,pressure_mmHg,volume_ml\n0,7.5,80\n0.1,75,60\n").unwrap();
        assert!((mmhg.pressure_kpa[1] - 9.999_179).abs() < 1e-5 && mmhg.volume_mm3[1] == 60_000.0);
        assert!(mmhg.phase.is_none());
    }

    #[test]
    fn errors_name_the_line_and_column() {
        let e = Recording::from_csv(&GOOD.replace("0.01,5", "0.01,five")).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (3, Some("pressure_kPa")), "{e}");
        let e = Recording::from_csv(&GOOD.replace("0.02,12", "0.005,12")).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (4, Some("time_s")), "{e}");
        let e = Recording::from_csv(&GOOD.replace("78000,ejection", "78000,filling")).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (4, Some("phase")), "{e}");
        let e = Recording::from_csv(&GOOD.replace("volume_mm3", "volume_l")).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (1, Some("volume_l")), "{e}");
        let e = Recording::from_csv(&GOOD.replace("80000,ivc\n0.01", "-80000,ivc\n0.01")).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (2, Some("volume_mm3")), "{e}");
        // Beyond any heart (a unit error): refused by the same rule as the traces', in a short message.
        let e = Recording::from_csv(&GOOD.replace("80000,ivc\n0.01", "8e300,ivc\n0.01")).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (2, Some("volume_mm3")), "{e}");
        assert!(e.reason.contains("cubic metre") && e.to_string().len() < 200, "{e}");
        let e = Recording::from_csv("time_s,pressure_kPa\n0,1\n1,2\n").unwrap_err();
        assert!(e.to_string().contains("volume_mm3"), "{e}");
        let e = Recording::from_csv(&GOOD.replace(",ivc\n0.01", "\n0.01")).unwrap_err();
        assert_eq!(e.line, 2, "{e}");
    }

    #[test]
    fn sampling_interpolates_and_holds_past_the_end() {
        let s = |t: f64, p: f64, v: f64| Sample {
            time_s: t,
            pressure_kpa: p,
            volume_mm3: v,
            flow_mm3_per_s: 0.0,
            phase: Phase::Ivc,
        };
        let trace = [s(0.0, 1.0, 10.0), s(0.1, 3.0, 8.0), s(0.3, 2.0, 8.0)];
        let (p, v) = sample(&trace, &[0.0, 0.05, 0.2, 0.3, 0.5]);
        assert_eq!(p, [1.0, 2.0, 2.5, 2.0, 2.0]);
        assert_eq!(v, [10.0, 9.0, 8.0, 8.0, 8.0]);
        let trace = [trace[0], Sample { phase: Phase::Ejection, ..trace[1] }, Sample { phase: Phase::Ivr, ..trace[2] }];
        assert_eq!(
            phases(&trace, &[0.0, 0.05, 0.1, 0.2, 0.5]),
            [Phase::Ivc, Phase::Ejection, Phase::Ejection, Phase::Ivr, Phase::Ivr]
        );
    }

    #[test]
    fn landmarks_come_from_the_phase_column() {
        let r =
            Recording::from_csv(&format!("{GOOD}0.03,14,75000,ejection\n0.04,13,74000,ejection\n0.05,8,74000,ivr\n"))
                .unwrap();
        let [ivc, peak, ej] = r.landmarks().unwrap();
        assert_eq!((ivc.time_s, ej.time_s), (0.01, 0.04));
        assert!(peak.pressure_kpa >= 14.0 && peak.time_s > 0.02 && peak.time_s < 0.04);
        assert_eq!(Recording { phase: None, ..r }.landmarks().unwrap_err().field, "phase");
    }
}
