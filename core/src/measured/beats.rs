//! One measured beat, from one end-diastole to the next: its phases (from the pressures),
//! its indices (the beat table) and its samples as a [`Recording`]: the LV and aortic pressures
//! low-passed at the import's bandwidth and sampled at its Nyquist spacing, the volume at its
//! frames.
//!
//! Valve events (DESIGN §9.1): the aortic valve opens where the LV pressure reaches the aortic
//! (without an aortic trace, at dP/dt max) and closes at the incisura — the dicrotic notch, the
//! aortic pressure's first minimum after its systolic peak (without an aortic trace, at
//! dP/dt min); the mitral valve opens where the LV pressure falls to the next end-diastolic
//! pressure. Events are found on the pressures low-passed at [`EVENT_BANDWIDTH_HZ`], below the
//! catheter's ringing. The last LV-above-aortic crossing, used before, comes 50–90 ms before
//! the notch on the swine recording, while the volume still falls: the aortic pressure exceeds
//! the LV's in late ejection as the outflow decelerates.
//!
//! Relaxation (τ) by two stated methods on the LV pressure low-passed at
//! [`EVENT_BANDWIDTH_HZ`], from its dP/dt min to mitral opening: Weiss (ln P linear in t, on the
//! samples with P > 0) and the free asymptote (dP/dt = −(P − P∞)/τ, Raff & Glantz 1981).
//! The catheter's ringing — the LV pressure's oscillation after the fall, band-passed between
//! [`EVENT_BANDWIDTH_HZ`] and the import's bandwidth — is measured (frequency from its zero
//! crossings) and flagged where it stands above the same band in late diastole.

use super::instrument::{filter_sigma_s, low_pass};
use super::signal::{derivative, interpolate, median, slope};
use super::Traces;
use crate::measured::recording::{Recording, Signal};
use crate::model::cycle::Phase;
use serde::Serialize;

/// The bandwidth (Hz) of the pressures valve events and τ are found on: below the 35–40 Hz
/// ringing of a fluid-filled or tip catheter, above the ≈ 5 Hz content of a beat's pressure.
pub const EVENT_BANDWIDTH_HZ: f64 = 20.0;

/// How the import reads the instruments.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instruments {
    /// The bandwidth (Hz) the catheter pressures are low-passed to and compared at (sampled at
    /// its Nyquist spacing 1/(2B)); above the ringing, so a catheter's dynamics stay visible.
    pub bandwidth_hz: f64,
    /// Each volume frame's acquisition window (s).
    pub frame_window_s: f64,
    /// Where a frame's stamp lies in its window.
    pub stamp: super::instrument::Stamp,
}

impl Default for Instruments {
    fn default() -> Self {
        Self { bandwidth_hz: 50.0, frame_window_s: 0.0, stamp: super::instrument::Stamp::Centre }
    }
}

/// The traces' pressures low-passed: at the compared bandwidth and at the events'.
#[derive(Clone, Debug)]
pub struct Filtered {
    /// LV pressure at the import's bandwidth (kPa).
    pub lv: Vec<f64>,
    /// Aortic pressure at the import's bandwidth (kPa).
    pub aortic: Option<Vec<f64>>,
    /// LV pressure at [`EVENT_BANDWIDTH_HZ`] (kPa).
    pub lv_events: Vec<f64>,
    /// Aortic pressure at [`EVENT_BANDWIDTH_HZ`] (kPa).
    pub aortic_events: Option<Vec<f64>>,
    /// dP/dt of `lv_events` (kPa/s).
    pub dpdt_events: Vec<f64>,
    /// The samples between compared points: 1/(2B) in samples.
    pub decimation: usize,
    /// The sample spacing (s).
    pub dt: f64,
}

impl Filtered {
    /// The low-passes of `traces` for `instruments`.
    pub fn new(traces: &Traces, instruments: &Instruments) -> Self {
        let t = &traces.time_s;
        let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1).max(1) as f64;
        let (wide, narrow) = (filter_sigma_s(instruments.bandwidth_hz), filter_sigma_s(EVENT_BANDWIDTH_HZ));
        let lv_events = low_pass(&traces.lv_pressure_kpa, dt, narrow);
        Filtered {
            lv: low_pass(&traces.lv_pressure_kpa, dt, wide),
            aortic: traces.aortic_pressure_kpa.as_ref().map(|a| low_pass(a, dt, wide)),
            dpdt_events: derivative(t, &lv_events, DERIVATIVE_HALF_WIDTH_S),
            lv_events,
            aortic_events: traces.aortic_pressure_kpa.as_ref().map(|a| low_pass(a, dt, narrow)),
            decimation: ((0.5 / instruments.bandwidth_hz / dt).round() as usize).max(1),
            dt,
        }
    }
}

/// Half-width of the window the pressure's derivative is fitted over (s): ±3 ms smooths the
/// catheter's sample noise and keeps the upstroke (≈ 50 ms) sharp.
pub const DERIVATIVE_HALF_WIDTH_S: f64 = 3e-3;

/// What the import cannot trust in a beat.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Flag {
    /// dP/dt max or min more than 1.5× from its neighbours' median (a catheter artefact).
    PressureArtefact,
    /// The volume's largest frame near end-diastole is more than a frame from it (a flat or
    /// mis-segmented volume: EDV is the largest frame within a frame of end-diastole).
    EdVolumeOffPeak,
    /// Stroke volume under half its neighbours' median (segmentation noise, not physiology).
    StrokeVolumeOutlier,
    /// Fewer than 8 volume frames in the beat.
    FewFrames,
    /// RR interval more than 1.5× from its neighbours' median (a pressure dropout or a missed
    /// end-diastole: two beats, or none, read as one).
    RrOutlier,
    /// The LV pressure rings after its fall (the catheter's resonance): its band-passed RMS
    /// more than three times the same band's in late diastole.
    Ringing,
}

impl Flag {
    /// True when the flag says the beat's data cannot be trusted (not [`Flag::Ringing`], a
    /// property of the catheter the measurement model can carry).
    pub fn distrusts(&self) -> bool {
        *self != Flag::Ringing
    }

    /// The flag's name as the tables write it (`pressure_artefact`, …).
    pub fn name(&self) -> String {
        serde_json::to_value(self).expect("a name").as_str().unwrap_or_default().to_string()
    }
}

/// A beat's times (s, on the traces' clock) and indices, in lvcal's units.
#[derive(Clone, Debug, Default, Serialize)]
pub struct BeatSummary {
    /// 1-based beat number.
    pub beat: usize,
    /// End-diastole (s).
    pub t_ed_s: f64,
    /// The next end-diastole (s).
    pub t_next_ed_s: f64,
    /// RR interval (s).
    pub rr_s: f64,
    /// Heart rate (beats/min).
    pub hr_bpm: f64,
    /// End-diastolic volume (mm³): the largest frame within a frame interval of end-diastole.
    pub edv_mm3: f64,
    /// The beat's smallest volume frame (mm³).
    pub esv_mm3: f64,
    /// Stroke volume EDV − ESV (mm³).
    pub sv_mm3: f64,
    /// Ejection fraction SV / EDV (1).
    pub ef: f64,
    /// Pressure at end-diastole (kPa).
    #[serde(rename = "edp_kPa")]
    pub edp_kpa: f64,
    /// End-systole, the aortic valve's closure at the incisura (s since end-diastole).
    pub t_es_s: f64,
    /// Pressure at end-systole (kPa).
    #[serde(rename = "esp_kPa")]
    pub esp_kpa: f64,
    /// Largest pressure (kPa).
    #[serde(rename = "p_max_kPa")]
    pub p_max_kpa: f64,
    /// Smallest pressure (kPa).
    #[serde(rename = "p_min_kPa")]
    pub p_min_kpa: f64,
    /// Largest dP/dt (kPa/s).
    #[serde(rename = "dpdt_max_kPa_s")]
    pub dpdt_max_kpa_s: f64,
    /// Smallest dP/dt (kPa/s).
    #[serde(rename = "dpdt_min_kPa_s")]
    pub dpdt_min_kpa_s: f64,
    /// Time constant of isovolumic relaxation (s), from dP/dt = −(P − P∞)/τ fitted between
    /// dP/dt min and mitral opening (free asymptote P∞: the pressure has no zero reference).
    pub tau_s: Option<f64>,
    /// τ by Weiss's method (s): ln P linear in t on the same window, where P > 0.
    pub tau_weiss_s: Option<f64>,
    /// The ringing's frequency after the pressure's fall (Hz), where it stands out.
    pub ringing_hz: Option<f64>,
    /// Ejection starts (s since end-diastole): LV pressure reaches the aortic, or dP/dt max.
    pub ejection_start_s: f64,
    /// LV pressure as ejection starts (kPa): the aortic valve's opening pressure.
    #[serde(rename = "p_ejection_start_kPa")]
    pub p_ejection_start_kpa: f64,
    /// Relaxation ends (s since end-diastole): the pressure falls to the next end-diastolic.
    pub filling_start_s: f64,
    /// LV pressure as filling starts (kPa): the mitral valve's opening pressure.
    #[serde(rename = "p_filling_start_kPa")]
    pub p_filling_start_kpa: f64,
    /// Volume frames in the beat.
    pub frames: usize,
    /// What the import cannot trust.
    pub flags: Vec<Flag>,
}

impl BeatSummary {
    /// The columns of the beat table, in order.
    pub const COLUMNS: [&'static str; 25] = [
        "beat",
        "t_ed_s",
        "t_next_ed_s",
        "rr_s",
        "hr_bpm",
        "edv_mm3",
        "esv_mm3",
        "sv_mm3",
        "ef",
        "edp_kPa",
        "t_es_s",
        "esp_kPa",
        "p_max_kPa",
        "p_min_kPa",
        "dpdt_max_kPa_s",
        "dpdt_min_kPa_s",
        "tau_s",
        "tau_weiss_s",
        "ringing_hz",
        "ejection_start_s",
        "p_ejection_start_kPa",
        "filling_start_s",
        "p_filling_start_kPa",
        "frames",
        "flags",
    ];

    /// One row of the beat table (CSV cells in [`BeatSummary::COLUMNS`] order).
    pub fn row(&self) -> String {
        let flags: Vec<String> = self.flags.iter().map(Flag::name).collect();
        format!(
            "{},{:.4},{:.4},{:.4},{:.2},{:.0},{:.0},{:.0},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.2},{:.2},{},{},{},{:.4},{:.4},{:.4},{:.4},{},{}",
            self.beat,
            self.t_ed_s,
            self.t_next_ed_s,
            self.rr_s,
            self.hr_bpm,
            self.edv_mm3,
            self.esv_mm3,
            self.sv_mm3,
            self.ef,
            self.edp_kpa,
            self.t_es_s,
            self.esp_kpa,
            self.p_max_kpa,
            self.p_min_kpa,
            self.dpdt_max_kpa_s,
            self.dpdt_min_kpa_s,
            self.tau_s.map_or(String::new(), |t| format!("{t:.4}")),
            self.tau_weiss_s.map_or(String::new(), |t| format!("{t:.4}")),
            self.ringing_hz.map_or(String::new(), |f| format!("{f:.1}")),
            self.ejection_start_s,
            self.p_ejection_start_kpa,
            self.filling_start_s,
            self.p_filling_start_kpa,
            self.frames,
            flags.join(";")
        )
    }
}

impl BeatSummary {
    /// The phase at `t` (s, on the traces' clock) within this beat: IVC before ejection starts,
    /// ejection to the incisura (inclusive), IVR until mitral opening, refilling after.
    pub fn phase_at(&self, t: f64) -> Phase {
        if t < self.t_ed_s + self.ejection_start_s {
            Phase::Ivc
        } else if t <= self.t_ed_s + self.t_es_s {
            Phase::Ejection
        } else if t < self.t_ed_s + self.filling_start_s {
            Phase::Ivr
        } else {
            Phase::Refilling
        }
    }
}

/// A measured beat: its summary and its samples.
#[derive(Clone, Debug)]
pub struct MeasuredBeat {
    pub summary: BeatSummary,
    /// The beat as the calibration compares it, times since end-diastole, phases from the
    /// pressures: the volume frames, and the LV and aortic pressures at their own times.
    pub recording: Recording,
}

/// The beat from `ed` to `next` (s), numbered `number`; `None` when the volume frames do not
/// cover it or fewer than two lie in it.
pub fn analyse(traces: &Traces, f: &Filtered, dpdt: &[f64], number: usize, ed: f64, next: f64) -> Option<MeasuredBeat> {
    let (ft, fv) = (&traces.frame_time_s, &traces.volume_mm3);
    if ed < ft[0] || next > ft[ft.len() - 1] {
        return None;
    }
    let t = &traces.time_s;
    let p = &traces.lv_pressure_kpa;
    let (a, b) = (t.partition_point(|&s| s < ed), t.partition_point(|&s| s < next));
    if b < a + 8 {
        return None;
    }
    let span = a..b;
    let arg = |range: std::ops::Range<usize>, y: &[f64], largest: bool| {
        range.max_by(|&i, &j| if largest { y[i].total_cmp(&y[j]) } else { y[j].total_cmp(&y[i]) })
    };
    let rr = next - ed;
    let within = |frac: f64| a..t.partition_point(|&s| s < ed + frac * rr).max(a + 1);
    let k_dpmax = arg(within(0.5), dpdt, true)?;
    let k_pmax = arg(k_dpmax..b, p, true)?;
    let k_dpmin = arg(k_pmax..within(0.75).end.max(k_pmax + 1), dpdt, false)?;
    let aortic = traces.aortic_pressure_kpa.as_deref();
    let ejection_start = aortic.and_then(|ao| (a..=k_pmax).find(|&k| p[k] >= ao[k])).map_or(t[k_dpmax], |k| t[k]);
    let k_open = t.partition_point(|&s| s < ejection_start);
    // The notch is searched from 60 ms before dP/dt min: the aortic plateau has shallow minima
    // of its own (beats 5, 6 and 12 of the swine recording).
    let from = k_open.max(t.partition_point(|&s| s < t[k_dpmin] - 0.06));
    let k_close = f
        .aortic_events
        .as_deref()
        .and_then(|ao| incisura(ao, from, k_dpmin, t.partition_point(|&s| s < t[k_dpmin] + 0.1).min(b - 1)))
        .unwrap_or(k_dpmin);
    let ejection_end = t[k_close];
    let p_next = interpolate(t, p, next);
    let k_mvo = (k_close.max(k_dpmin)..b).find(|&k| p[k] <= p_next).or_else(|| arg(k_dpmin..b, p, false))?;
    let (pe, de) = (&f.lv_events, &f.dpdt_events);
    let k_fall = arg(k_pmax..k_mvo.max(k_pmax + 1), de, false).unwrap_or(k_dpmin);
    // The fall's window: from its dP/dt min to the filtered pressure's minimum after it (the
    // asymptote reached), at least to mitral opening.
    let k_bottom = arg(k_fall..within(0.75).end.max(k_fall + 1), pe, false).unwrap_or(k_mvo).max(k_mvo);
    let tau = relaxation_time(&pe[k_fall..=k_bottom], &de[k_fall..=k_bottom]);
    let tau_weiss = weiss_time(&t[k_fall..=k_mvo.max(k_fall)], &pe[k_fall..=k_mvo.max(k_fall)]);
    let ringing = ringing_frequency(&traces.lv_pressure_kpa, k_fall, b, f.dt);

    let (fa, fb) = (ft.partition_point(|&s| s < ed), ft.partition_point(|&s| s < next));
    if fb < fa + 2 {
        return None;
    }
    let interval = (ft[ft.len() - 1] - ft[0]) / (ft.len() - 1) as f64;
    let near_ed = ft.partition_point(|&s| s < ed - interval)..ft.partition_point(|&s| s <= ed + interval);
    let edv = arg(near_ed.clone(), fv, true).map_or_else(|| interpolate(ft, fv, ed), |k| fv[k]);
    let esv = fv[fa..fb].iter().copied().fold(f64::INFINITY, f64::min);
    let wide = ft.partition_point(|&s| s < ed - rr / 3.0)..ft.partition_point(|&s| s <= ed + rr / 3.0);
    let peak = arg(wide, fv, true).map(|k| ft[k]);
    let mut flags = Vec::new();
    if peak.is_some_and(|tp| (tp - ed).abs() > interval) {
        flags.push(Flag::EdVolumeOffPeak);
    }
    if fb - fa < 8 {
        flags.push(Flag::FewFrames);
    }
    if ringing.is_some() {
        flags.push(Flag::Ringing);
    }
    let summary = BeatSummary {
        beat: number,
        t_ed_s: ed,
        t_next_ed_s: next,
        rr_s: rr,
        hr_bpm: 60.0 / rr,
        edv_mm3: edv,
        esv_mm3: esv,
        sv_mm3: edv - esv,
        ef: (edv - esv) / edv,
        edp_kpa: interpolate(t, p, ed),
        t_es_s: ejection_end - ed,
        esp_kpa: p[k_close],
        p_max_kpa: p[k_pmax],
        p_min_kpa: p[span.clone()].iter().copied().fold(f64::INFINITY, f64::min),
        dpdt_max_kpa_s: dpdt[k_dpmax],
        dpdt_min_kpa_s: dpdt[k_dpmin],
        tau_s: tau,
        tau_weiss_s: tau_weiss,
        ringing_hz: ringing,
        ejection_start_s: ejection_start - ed,
        p_ejection_start_kpa: interpolate(t, p, ejection_start),
        filling_start_s: t[k_mvo] - ed,
        p_filling_start_kpa: p[k_mvo],
        frames: fb - fa,
        flags,
    };
    let compared: Vec<usize> = span.step_by(f.decimation).collect();
    let signal = |y: &[f64]| Signal {
        time_s: compared.iter().map(|&k| t[k] - ed).collect(),
        values: compared.iter().map(|&k| y[k]).collect(),
        phase: Some(compared.iter().map(|&k| summary.phase_at(t[k])).collect()),
    };
    let lv = signal(&f.lv);
    let frames: Vec<f64> = ft[fa..fb].iter().map(|s| s - ed).collect();
    let recording = Recording {
        pressure_kpa: frames.iter().map(|&s| interpolate(&lv.time_s, &lv.values, s)).collect(),
        volume_mm3: fv[fa..fb].to_vec(),
        phase: Some(ft[fa..fb].iter().map(|&s| summary.phase_at(s)).collect()),
        time_s: frames,
        aortic_pressure: f.aortic.as_deref().map(signal),
        lv_pressure: Some(lv),
    };
    Some(MeasuredBeat { summary, recording })
}

/// The incisura: the first minimum of the (low-passed) aortic pressure `ao` after its systolic
/// peak — the peak searched from the valve's opening `open` to LV dP/dt min `fall`, the minimum
/// up to `last`; `None` without one (a notch the catheter did not resolve).
fn incisura(ao: &[f64], open: usize, fall: usize, last: usize) -> Option<usize> {
    let peak = (open..=fall.max(open)).max_by(|&i, &j| ao[i].total_cmp(&ao[j]))?;
    (peak + 1..last).find(|&k| ao[k] <= ao[k - 1] && ao[k] < ao[k + 1])
}

/// τ of dP/dt = −(P − P∞)/τ (Raff & Glantz 1981): the [`decay_time`] of dP/dt on P.
fn relaxation_time(p: &[f64], dpdt: &[f64]) -> Option<f64> {
    decay_time(p, dpdt)
}

/// Minus the reciprocal of the least-squares slope of y on x — a time constant where y decays
/// with x; `None` with under 4 samples or a slope that is not negative.
fn decay_time(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() < 4 {
        return None;
    }
    let slope = slope(x, y);
    (slope < 0.0).then(|| -1.0 / slope)
}

/// τ of P = P₀ e^(−t/τ) (Weiss 1976): the [`decay_time`] of ln P on t, over the samples with
/// P > 0.
fn weiss_time(t: &[f64], p: &[f64]) -> Option<f64> {
    let (tt, lp): (Vec<f64>, Vec<f64>) = t.iter().zip(p).filter(|(_, p)| **p > 0.0).map(|(t, p)| (*t, p.ln())).unzip();
    decay_time(&tt, &lp)
}

/// The catheter's ringing after the pressure's fall: the LV pressure `p` less its 8 Hz
/// low-pass over the 200 ms from 50 ms before the fall `fall`, against the same over the beat's
/// last 200 ms (late diastole). Where its RMS is over three times the quiet one's, the
/// frequency (Hz) of its largest Hann-windowed Fourier amplitude in 20–100 Hz (0.25 Hz grid),
/// if that is a peak inside the band; `None` otherwise.
fn ringing_frequency(p: &[f64], fall: usize, end: usize, dt: f64) -> Option<f64> {
    let n = (0.2 / dt).round() as usize;
    let start = fall.checked_sub((0.05 / dt).round() as usize)?;
    if start + n >= end {
        return None;
    }
    let smooth = low_pass(p, dt, filter_sigma_s(8.0));
    let band = |from: usize| (from..from + n).map(|k| p[k] - smooth[k]).collect::<Vec<f64>>();
    let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    let (after, quiet) = (band(start), band(end - n));
    if rms(&after) <= 3.0 * rms(&quiet) {
        return None;
    }
    let hann = |k: usize| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (n - 1) as f64).cos();
    let amplitude = |f: f64| {
        let w = 2.0 * std::f64::consts::PI * f * dt;
        let (re, im) = after.iter().enumerate().fold((0.0, 0.0), |(re, im), (k, x)| {
            let (sin, cos) = (w * k as f64).sin_cos();
            (re + hann(k) * x * cos, im - hann(k) * x * sin)
        });
        re * re + im * im
    };
    // A ringing is a spectral peak; a fall's own spectrum only decreases, its maximum at 20 Hz.
    (80..=400).map(|q| q as f64 * 0.25).max_by(|a, b| amplitude(*a).total_cmp(&amplitude(*b))).filter(|f| *f > 20.0)
}

/// Beats on either side a beat is compared with: a preload reduction changes dP/dt and stroke
/// volume by half over an occlusion, so the reference is local, not the whole recording's.
pub const NEIGHBOURS: usize = 2;

/// Flags what stands out against the median of the beat and its [`NEIGHBOURS`] on each side:
/// dP/dt extremes more than 1.5× from it (either way), a stroke volume under half of it.
pub fn flag_outliers(beats: &mut [MeasuredBeat]) {
    let summaries: Vec<BeatSummary> = beats.iter().map(|b| b.summary.clone()).collect();
    for (k, b) in beats.iter_mut().enumerate() {
        let near = &summaries[k.saturating_sub(NEIGHBOURS)..(k + NEIGHBOURS + 1).min(summaries.len())];
        let local = |f: fn(&BeatSummary) -> f64| median(&near.iter().map(f).collect::<Vec<_>>());
        let off = |v: f64, m: f64| v * m <= 0.0 || !(m.abs() / 1.5..=m.abs() * 1.5).contains(&v.abs());
        let s = &mut b.summary;
        if off(s.dpdt_max_kpa_s, local(|s| s.dpdt_max_kpa_s)) || off(s.dpdt_min_kpa_s, local(|s| s.dpdt_min_kpa_s)) {
            s.flags.push(Flag::PressureArtefact);
        }
        if s.sv_mm3 < 0.5 * local(|s| s.sv_mm3) {
            s.flags.push(Flag::StrokeVolumeOutlier);
        }
        if off(s.rr_s, local(|s| s.rr_s)) {
            s.flags.push(Flag::RrOutlier);
        }
    }
}

/// dP/dt of the traces' LV pressure (kPa/s).
pub fn pressure_derivative(traces: &Traces) -> Vec<f64> {
    derivative(&traces.time_s, &traces.lv_pressure_kpa, DERIVATIVE_HALF_WIDTH_S)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both τ methods recover the time constant of an exponential fall in closed form: Weiss on
    /// P = 8 e^(−t/0.04), the free asymptote on P = −1 + 8 e^(−t/0.04) (Weiss is biased there:
    /// ln P needs the zero the offset moved).
    #[test]
    fn relaxation_times_of_an_exponential_fall() {
        let t: Vec<f64> = (0..120).map(|k| k as f64 * 1e-3).collect();
        let p: Vec<f64> = t.iter().map(|t| 8.0 * (-t / 0.04).exp()).collect();
        assert!((weiss_time(&t, &p).unwrap() - 0.04).abs() < 1e-9);
        let shifted: Vec<f64> = p.iter().map(|p| p - 1.0).collect();
        let dpdt: Vec<f64> = shifted.iter().map(|p| -(p + 1.0) / 0.04).collect();
        assert!((relaxation_time(&shifted, &dpdt).unwrap() - 0.04).abs() < 1e-9);
        assert!((weiss_time(&t, &shifted).unwrap() - 0.04).abs() > 5e-3);
    }

    /// A 3 s pressure dropout among 1 s beats is one beat as long as three: flagged (and so not
    /// trusted), its neighbours not.
    #[test]
    fn a_beat_with_an_rr_far_from_its_neighbours_is_flagged() {
        let beat = |k: usize, rr_s: f64| MeasuredBeat {
            summary: BeatSummary {
                beat: k,
                rr_s,
                sv_mm3: 30_000.0,
                dpdt_max_kpa_s: 100.0,
                dpdt_min_kpa_s: -100.0,
                ..Default::default()
            },
            recording: Recording::default(),
        };
        let mut beats: Vec<MeasuredBeat> =
            [1.0, 1.02, 3.1, 0.98, 1.0].iter().enumerate().map(|(k, &rr)| beat(k + 1, rr)).collect();
        flag_outliers(&mut beats);
        let flags: Vec<&[Flag]> = beats.iter().map(|b| b.summary.flags.as_slice()).collect();
        assert_eq!(flags, [&[][..], &[], &[Flag::RrOutlier], &[], &[]]);
        assert!(Flag::RrOutlier.distrusts());
    }

    /// The incisura is the first minimum after the aortic peak, not a shallow dip before it.
    #[test]
    fn the_incisura_follows_the_aortic_peak() {
        // A dip at 20, the peak at 40, the notch at 60, the dicrotic wave after.
        let ao: Vec<f64> = (0..100)
            .map(|k| {
                let k = k as f64;
                6.0 + 0.05 * (k - 20.0).abs().min(3.0)
                    + if k < 40.0 { k / 40.0 } else { 1.0 - (k - 40.0) / 20.0 }
                    + if k > 60.0 { 0.08 * (k - 60.0) } else { 0.0 }
            })
            .collect();
        assert_eq!(incisura(&ao, 25, 50, 99), Some(60));
        assert_eq!(incisura(&ao, 25, 50, 55), None);
    }

    /// A damped 37 Hz ringing after a 40 ms exponential fall is found within 2.5 Hz (it reads
    /// 35.3 Hz: the fall's own spectrum, left above the 8 Hz low-pass, pulls the Hann-windowed
    /// peak low — the method's stated accuracy); without the ringing, nothing.
    #[test]
    fn ringing_is_found_at_its_frequency() {
        let dt = 1e-3;
        let fall = 400;
        let base = |k: usize| if k < fall { 6.0 } else { 6.0 * (-((k - fall) as f64) * dt / 0.04).exp() };
        let ring = |k: usize| {
            let s = (k as f64 - fall as f64) * dt;
            if s > 0.0 {
                0.3 * (-s / 0.08).exp() * (2.0 * std::f64::consts::PI * 37.0 * s).sin()
            } else {
                0.0
            }
        };
        let quiet: Vec<f64> = (0..1100).map(base).collect();
        let ringing: Vec<f64> = (0..1100).map(|k| base(k) + ring(k) + 1e-3 * ((k * 7919 % 13) as f64 - 6.0)).collect();
        let f = ringing_frequency(&ringing, fall, 1100, dt).unwrap();
        assert!((f - 37.0).abs() < 2.5, "{f}");
        let with_noise: Vec<f64> =
            quiet.iter().enumerate().map(|(k, p)| p + 1e-3 * ((k * 7919 % 13) as f64 - 6.0)).collect();
        assert_eq!(ringing_frequency(&with_noise, fall, 1100, dt), None);
    }
}
