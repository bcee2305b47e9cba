//! One measured beat, from one end-diastole to the next: its phases (from the pressures),
//! its indices (the beat table) and its samples as a [`Recording`] at the volume frames.

use super::signal::{derivative, interpolate, median, slope};
use super::Traces;
use crate::cycle::Phase;
use crate::recording::Recording;
use serde::Serialize;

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
}

impl Flag {
    /// The flag's name as the tables write it (`pressure_artefact`, …).
    pub fn name(&self) -> String {
        serde_json::to_value(self).expect("a name").as_str().unwrap_or_default().to_string()
    }
}

/// A beat's times (s, on the traces' clock) and indices, in lvcal's units.
#[derive(Clone, Debug, Serialize)]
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
    /// End-systole, the end of ejection (s since end-diastole).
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
    pub const COLUMNS: [&'static str; 23] = [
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
            "{},{:.4},{:.4},{:.4},{:.2},{:.0},{:.0},{:.0},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.2},{:.2},{},{:.4},{:.4},{:.4},{:.4},{},{}",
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
            self.ejection_start_s,
            self.p_ejection_start_kpa,
            self.filling_start_s,
            self.p_filling_start_kpa,
            self.frames,
            flags.join(";")
        )
    }
}

/// A measured beat: its summary and its samples.
#[derive(Clone, Debug)]
pub struct MeasuredBeat {
    pub summary: BeatSummary,
    /// Pressure and volume at the beat's volume frames, times since end-diastole, phases from
    /// the pressures: the calibration's recording of this beat.
    pub recording: Recording,
}

/// The beat from `ed` to `next` (s), numbered `number`; `None` when the volume frames do not
/// cover it or fewer than two lie in it.
pub fn analyse(traces: &Traces, dpdt: &[f64], number: usize, ed: f64, next: f64) -> Option<MeasuredBeat> {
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
    let es_fallback = (t[k_dpmin] - 0.04).max(t[k_pmax]);
    let ejection_end =
        aortic.and_then(|ao| (k_pmax..=k_dpmin).rev().find(|&k| p[k] >= ao[k])).map_or(es_fallback, |k| t[k]);
    let k_es = t.partition_point(|&s| s < ejection_end).min(b - 1);
    let p_next = interpolate(t, p, next);
    let k_mvo = (k_dpmin..b).find(|&k| p[k] <= p_next).or_else(|| arg(k_dpmin..b, p, false))?;
    let tau = relaxation_time(&p[k_dpmin..=k_mvo], &dpdt[k_dpmin..=k_mvo]);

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
    let phase_at = |s: f64| {
        if s < ejection_start {
            Phase::Ivc
        } else if s <= ejection_end {
            Phase::Ejection
        } else if s < t[k_mvo] {
            Phase::Ivr
        } else {
            Phase::Refilling
        }
    };
    let recording = Recording {
        time_s: ft[fa..fb].iter().map(|s| s - ed).collect(),
        pressure_kpa: ft[fa..fb].iter().map(|&s| interpolate(t, p, s)).collect(),
        volume_mm3: fv[fa..fb].to_vec(),
        phase: Some(ft[fa..fb].iter().map(|&s| phase_at(s)).collect()),
        ..Recording::default()
    };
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
        esp_kpa: p[k_es],
        p_max_kpa: p[k_pmax],
        p_min_kpa: p[span.clone()].iter().copied().fold(f64::INFINITY, f64::min),
        dpdt_max_kpa_s: dpdt[k_dpmax],
        dpdt_min_kpa_s: dpdt[k_dpmin],
        tau_s: tau,
        ejection_start_s: ejection_start - ed,
        p_ejection_start_kpa: interpolate(t, p, ejection_start),
        filling_start_s: t[k_mvo] - ed,
        p_filling_start_kpa: p[k_mvo],
        frames: fb - fa,
        flags,
    };
    Some(MeasuredBeat { summary, recording })
}

/// τ of dP/dt = −(P − P∞)/τ: minus the reciprocal of the least-squares slope of dP/dt on P
/// (Raff & Glantz 1981); `None` with under 4 samples or a slope that is not negative.
fn relaxation_time(p: &[f64], dpdt: &[f64]) -> Option<f64> {
    if p.len() < 4 {
        return None;
    }
    let slope = slope(p, dpdt);
    (slope < 0.0).then(|| -1.0 / slope)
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
    }
}

/// dP/dt of the traces' LV pressure (kPa/s).
pub fn pressure_derivative(traces: &Traces) -> Vec<f64> {
    derivative(&traces.time_s, &traces.lv_pressure_kpa, DERIVATIVE_HALF_WIDTH_S)
}
