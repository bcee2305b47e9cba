//! What each instrument of a measured beat makes of the simulated beat (DESIGN §9.1): the
//! measurement operators the model's outputs pass through before they meet the data, so the
//! comparison is made on what was measured, never on data resampled onto the model's grid.
//!
//! * **Volume frames** ([`volume_means`]): an imaging frame is acquired over a window, not at
//!   an instant; its volume is the mean of the cavity volume over that window — the exact
//!   integral of the trace's piecewise-linear volume. A window of zero is the point sample.
//! * **Catheter pressures** ([`low_pass`]): the recorded LV and aortic pressures are fitted
//!   low-passed at a stated bandwidth; the model's pressure passes through the same Gaussian
//!   filter, so data and model are compared through one operator.
//! * **Aortic pressure** ([`aortic_pressure`]): the afterload's proximal pressure — the
//!   Windkessel's input node, where a catheter in the ascending aorta sits — which is the LV
//!   pressure less the outflow's loss K I|I| and inertial drop L_o dI/dt while the aortic valve
//!   is open (the LV pressure itself in the baseline, which has neither) and, with the valve
//!   closed, the arterial compliance discharging through the peripheral resistance.

use crate::measured::recording::sample;
use crate::model::afterload::Afterload;
use crate::model::cycle::{Beat, Phase, Sample};
use crate::model::windkessel::bdf_weights;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// Where in its acquisition window a frame's time stamp lies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Stamp {
    /// At the window's start: the frame averages [t, t + W].
    Start,
    /// At its centre: [t − W/2, t + W/2].
    #[default]
    Centre,
}

impl Stamp {
    /// The window [a, b] (s) of a frame stamped `t` with acquisition window `w` (s).
    pub fn window(self, t: f64, w: f64) -> (f64, f64) {
        match self {
            Stamp::Start => (t, t + w),
            Stamp::Centre => (t - 0.5 * w, t + 0.5 * w),
        }
    }
}

/// The mean volume (mm³) over [a, b] (s) of the trace's piecewise-linear volume, held at its
/// first and last samples outside it: the exact integral, piece by piece (trapezoids are exact
/// on linear pieces). `b ≤ a` gives the point value at `a`.
pub fn volume_mean(trace: &[Sample], a: f64, b: f64) -> f64 {
    if trace.is_empty() {
        return f64::NAN;
    }
    if b <= a {
        return sample(trace, &[a]).1[0];
    }
    let mut knots = vec![a];
    knots.extend(trace.iter().map(|s| s.time_s).filter(|&t| t > a && t < b));
    knots.push(b);
    let v = sample(trace, &knots).1;
    let integral: f64 = knots.windows(2).zip(v.windows(2)).map(|(t, v)| 0.5 * (t[1] - t[0]) * (v[0] + v[1])).sum();
    integral / (b - a)
}

/// The frames' volumes: each frame stamped at `times` (s) the mean over its window `window_s`
/// placed by `stamp`.
pub fn volume_means(trace: &[Sample], times: &[f64], window_s: f64, stamp: Stamp) -> Vec<f64> {
    times
        .iter()
        .map(|&t| {
            let (a, b) = stamp.window(t, window_s);
            volume_mean(trace, a, b)
        })
        .collect()
}

/// The Gaussian low-pass of standard deviation `sigma_s` (s) whose response falls to 1/√2 at
/// `bandwidth_hz`: |H(f)| = exp(−(2π f σ)²/2), so σ = √(ln 2)/(2π B).
pub fn filter_sigma_s(bandwidth_hz: f64) -> f64 {
    std::f64::consts::LN_2.sqrt() / (2.0 * std::f64::consts::PI * bandwidth_hz)
}

/// The most taps [`low_pass`] convolves with: a 50 Hz filter's at ≈ 12 kHz. A trace sampled
/// faster (a 1 MHz export, times in the wrong unit) is averaged in blocks first, so the work stays
/// linear in its samples.
pub const MAX_TAPS: usize = 129;

/// `y` sampled every `dt` (s), low-passed by a Gaussian of standard deviation `sigma_s`,
/// truncated at four σ and renormalised where it reaches past the ends (a zero-phase filter:
/// it moves no event in time). `sigma_s = 0` returns `y` unchanged. Where the kernel would
/// exceed [`MAX_TAPS`], `y` is averaged over blocks of m samples (a box of variance (m dt)²/12),
/// the block means filtered with the Gaussian less that variance, and the result interpolated
/// linearly back to every sample — the same response to ≈ (m dt / σ)² ≤ 0.4 %.
pub fn low_pass(y: &[f64], dt: f64, sigma_s: f64) -> Vec<f64> {
    if sigma_s <= 0.0 || y.is_empty() {
        return y.to_vec();
    }
    let m = blocks(dt, sigma_s);
    if m == 1 {
        return gaussian(y, dt, sigma_s);
    }
    let means: Vec<f64> = y.chunks(m).map(|c| c.iter().sum::<f64>() / c.len() as f64).collect();
    if means.len() < 2 {
        return vec![means[0]; y.len()];
    }
    let h = m as f64 * dt;
    let coarse = gaussian(&means, h, (sigma_s * sigma_s - h * h / 12.0).sqrt());
    let last = (coarse.len() - 1) as f64;
    (0..y.len())
        .map(|i| {
            // Block k's mean sits at sample k m + (m − 1)/2.
            let x = ((i as f64 - 0.5 * (m - 1) as f64) / m as f64).clamp(0.0, last);
            let k = (x.floor() as usize).min(coarse.len() - 2);
            coarse[k] + (x - k as f64) * (coarse[k + 1] - coarse[k])
        })
        .collect()
}

/// The block length [`low_pass`] averages over before its kernel: 1 where four σ each side
/// fit in [`MAX_TAPS`].
fn blocks(dt: f64, sigma_s: f64) -> usize {
    let half = (4.0 * sigma_s / dt).ceil();
    let most = ((MAX_TAPS - 1) / 2) as f64;
    if half <= most {
        1
    } else {
        (half / most).ceil() as usize
    }
}

/// The truncated, renormalised Gaussian convolution of [`low_pass`], tap by tap.
fn gaussian(y: &[f64], dt: f64, sigma_s: f64) -> Vec<f64> {
    let kernel = kernel(dt, sigma_s);
    let half = (kernel.len() / 2) as isize;
    let n = y.len() as isize;
    (0..n)
        .map(|i| {
            let (mut sum, mut weight) = (0.0, 0.0);
            for (j, w) in kernel.iter().enumerate() {
                let k = i + j as isize - half;
                if (0..n).contains(&k) {
                    sum += w * y[k as usize];
                    weight += w;
                }
            }
            sum / weight
        })
        .collect()
}

/// The Gaussian's unnormalised weights at the samples within four σ each side (2 ⌈4σ/dt⌉ + 1).
fn kernel(dt: f64, sigma_s: f64) -> Vec<f64> {
    let half = (4.0 * sigma_s / dt).ceil() as isize;
    (-half..=half).map(|k| (-0.5 * (k as f64 * dt / sigma_s).powi(2)).exp()).collect()
}

/// AR(1) noise of marginal `sd` and coefficient `phi`, sampled every `dt` (s), after the
/// Gaussian low-pass `sigma_s` (as [`low_pass`]) and kept every `decimation`-th sample: the
/// marginal σ and the lag-one correlation of what is kept, from the filter's weights h,
/// Var = σ² Σ_jk h_j h_k φ^|j−k| and Cov(lag D) = σ² Σ_jk h_j h_k φ^|j−k+D| — the noise the
/// compared samples carry, as (σ, φ) of the AR(1) that matches those two moments.
pub fn filtered_ar1(sd: f64, phi: f64, dt: f64, sigma_s: f64, decimation: usize) -> (f64, f64) {
    let raw = if sigma_s > 0.0 { kernel(dt, sigma_s) } else { vec![1.0] };
    let total: f64 = raw.iter().sum();
    let h: Vec<f64> = raw.iter().map(|w| w / total).collect();
    let moment = |lag: isize| -> f64 {
        let mut sum = 0.0;
        for (j, a) in h.iter().enumerate() {
            for (k, b) in h.iter().enumerate() {
                sum += a * b * phi.powi((j as isize - k as isize + lag).unsigned_abs() as i32);
            }
        }
        sum
    };
    let var = moment(0);
    ((sd * sd * var).sqrt(), (moment(decimation as isize) / var).clamp(0.0, 0.999))
}

/// The trace's pressure at `times` (s) through the Gaussian low-pass `sigma_s`: the trace is
/// sampled on a grid of σ/4 (linear between steps, held beyond its ends), filtered and
/// interpolated back. `sigma_s = 0` is the point sample of [`crate::measured::recording::sample`].
pub fn filtered_pressure(trace: &[Sample], times: &[f64], sigma_s: f64) -> Vec<f64> {
    if sigma_s <= 0.0 || times.is_empty() || trace.is_empty() {
        return sample(trace, times).0;
    }
    let dt = 0.25 * sigma_s;
    let reach = 4.0 * sigma_s;
    let (t0, t1) = (times[0] - reach, times[times.len() - 1] + reach);
    let n = ((t1 - t0) / dt).ceil() as usize + 1;
    // (`sample` holds the trace's first and last values beyond its ends.)
    let grid: Vec<f64> = (0..n).map(|k| t0 + k as f64 * dt).collect();
    let filtered = low_pass(&sample(trace, &grid).0, dt, sigma_s);
    times
        .iter()
        .map(|&t| {
            let x = ((t - t0) / dt).clamp(0.0, (n - 1) as f64);
            let k = (x.floor() as usize).min(n - 2);
            let w = x - k as f64;
            filtered[k] + w * (filtered[k + 1] - filtered[k])
        })
        .collect()
}

/// dI/dt (mm³/s²) at every sample of `trace`: in ejection by the beat's own difference formula
/// over the phase's accepted steps from the valve's opening ([`bdf_weights`]: backward Euler on
/// the first step, from I = 0 at the opening; variable-step BDF2 after) — the derivative each
/// step's L dI/dt was solved with — and 0 outside it.
pub fn flow_rates(trace: &[Sample]) -> Vec<f64> {
    let ejecting = |k: usize| trace[k].phase == Phase::Ejection;
    (0..trace.len())
        .map(|k| {
            if k == 0 || !ejecting(k) {
                return 0.0;
            }
            let (now, last) = (&trace[k], &trace[k - 1]);
            let h = now.time_s - last.time_s;
            let before = (k >= 2 && ejecting(k - 1)).then(|| &trace[k - 2]);
            let c = bdf_weights(h, before.map(|b| last.time_s - b.time_s));
            let older = before.map_or(0.0, |b| c[2] * b.flow_mm3_per_s);
            (c[0] * now.flow_mm3_per_s + c[1] * last.flow_mm3_per_s + older) / h
        })
        .collect()
}

/// The trace of the pressure downstream of the outflow: the LV pressure less K I|I| and
/// L_o dI/dt at every sample ([`flow_rates`]; the trace itself where the afterload has neither)
/// — what the aortic catheter reads while the valve is open, before its low-pass.
pub fn proximal_trace<'a>(trace: &'a [Sample], afterload: &Afterload) -> Cow<'a, [Sample]> {
    if !afterload.loses_pressure() {
        return Cow::Borrowed(trace);
    }
    let lo = afterload.outflow_inertance();
    let rates = if lo != 0.0 { flow_rates(trace) } else { vec![0.0; trace.len()] };
    let downstream = |(s, rate): (&Sample, &f64)| Sample {
        pressure_kpa: s.pressure_kpa - afterload.outflow_loss(s.flow_mm3_per_s) - lo * rate,
        ..*s
    };
    Cow::Owned(trace.iter().zip(&rates).map(downstream).collect())
}

/// The aortic pressure (kPa) at the catheter at `times` (s): the afterload's proximal pressure.
/// While the valve is open (end of IVC to end of ejection) it is `pressures`, the proximal
/// trace's ([`proximal_trace`]) as the catheter sees it; before the
/// valve opens and after it closes no blood flows through the characteristic resistance (or the
/// inertance), so it is the compliance's pressure discharging through the peripheral resistance,
/// P(t) = P_valve exp(−(t − t_valve)/RC) from the pressure at the valve event — back in time
/// from the opening (the diastole before this beat), forward from the closure — there the
/// catheter's pressure, the LV's less the outflow inertance's L_o dI/dt of the closing step.
/// `pressures` are the proximal pressures at `times` as the catheter sees them. `None` when the
/// beat has no ejection.
pub fn aortic_pressure(beat: &Beat, afterload: &Afterload, times: &[f64], pressures: &[f64]) -> Option<Vec<f64>> {
    let (open, close) = (beat.landmarks.end_ivc?, beat.landmarks.end_ejection?);
    let lo = afterload.outflow_inertance();
    let closing = if lo != 0.0 {
        let last = beat.trace.iter().rposition(|s| s.phase == Phase::Ejection)?;
        close.pressure_kpa - lo * flow_rates(&beat.trace)[last]
    } else {
        close.pressure_kpa
    };
    Some(
        times
            .iter()
            .zip(pressures)
            .map(|(&t, &p)| {
                if t < open.time_s {
                    afterload.closed_valve_pressure(open.pressure_kpa, t - open.time_s)
                } else if t <= close.time_s {
                    p
                } else {
                    afterload.closed_valve_pressure(closing, t - close.time_s)
                }
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::cycle::{Landmark, Landmarks, Phase};
    use crate::model::windkessel::Windkessel;

    fn s(t: f64, p: f64, v: f64) -> Sample {
        Sample { time_s: t, pressure_kpa: p, volume_mm3: v, flow_mm3_per_s: 0.0, phase: Phase::Ejection }
    }

    /// The mean of a piecewise-linear volume over a window is its integral in closed form: on
    /// V = 100 − 200 t for t ∈ [0, 0.1], then 80 (held), the window [0.05, 0.15] averages
    /// (½(90 + 80)·0.05 + 80·0.05)/0.1 = 82.5; a window inside one piece gives the centre value;
    /// before the trace the volume is held.
    #[test]
    fn frame_means_are_the_exact_integral() {
        let trace = [s(0.0, 0.0, 100.0), s(0.1, 0.0, 80.0), s(0.3, 0.0, 80.0)];
        assert!((volume_mean(&trace, 0.05, 0.15) - 82.5).abs() < 1e-12);
        assert!((volume_mean(&trace, 0.02, 0.06) - 92.0).abs() < 1e-12);
        assert!((volume_mean(&trace, -0.1, 0.0) - 100.0).abs() < 1e-12);
        let centre = volume_means(&trace, &[0.1], 0.1, Stamp::Centre)[0];
        let start = volume_means(&trace, &[0.05], 0.1, Stamp::Start)[0];
        assert!((centre - 82.5).abs() < 1e-12 && (start - 82.5).abs() < 1e-12);
        assert_eq!(volume_means(&trace, &[0.05], 0.0, Stamp::Centre), [90.0]);
    }

    /// The Gaussian low-pass has the response it is sized by: a sine at the bandwidth comes out
    /// at 1/√2 of its amplitude, a slow one unchanged, and a line is kept exactly (the filter is
    /// symmetric and normalised).
    #[test]
    fn the_low_pass_has_its_stated_bandwidth() {
        let (dt, b) = (1e-3, 50.0);
        let sigma = filter_sigma_s(b);
        let wave =
            |f: f64| (0..4000).map(|k| (2.0 * std::f64::consts::PI * f * k as f64 * dt).sin()).collect::<Vec<_>>();
        let amplitude = |y: &[f64]| y[1000..3000].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((amplitude(&low_pass(&wave(b), dt, sigma)) - std::f64::consts::FRAC_1_SQRT_2).abs() < 5e-3);
        assert!((amplitude(&low_pass(&wave(2.0), dt, sigma)) - 1.0).abs() < 2e-3);
        let line: Vec<f64> = (0..200).map(|k| 3.0 + 0.5 * k as f64).collect();
        let out = low_pass(&line, dt, sigma);
        assert!(line[20..180].iter().zip(&out[20..180]).all(|(a, b)| (a - b).abs() < 1e-10));
    }

    /// A trace sampled far above its bandwidth (1 µs, a 50 Hz filter: 21 201 taps) is
    /// averaged in blocks to at most MAX_TAPS taps, with the same response: a sine at the
    /// bandwidth at 1/√2, a slow one and a line kept, and the tap-by-tap filter matched to 0.1 %
    /// of the signal (issue 32: 10⁶ samples at 1 MHz ran for minutes).
    #[test]
    fn a_trace_sampled_far_above_its_bandwidth_is_filtered_in_bounded_work() {
        let (dt, b) = (1e-6, 50.0);
        let sigma = filter_sigma_s(b);
        let m = blocks(dt, sigma);
        assert!(m > 1 && (4.0 * sigma / (m as f64 * dt)).ceil() as usize <= (MAX_TAPS - 1) / 2, "blocks of {m}");
        assert_eq!(blocks(1e-3, sigma), 1, "the swine's 1 kHz traces: tap by tap, as before");
        let n = 200_000;
        let wave = |f: f64| (0..n).map(|k| (2.0 * std::f64::consts::PI * f * k as f64 * dt).sin()).collect::<Vec<_>>();
        let amplitude = |y: &[f64]| y[n / 4..3 * n / 4].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((amplitude(&low_pass(&wave(b), dt, sigma)) - std::f64::consts::FRAC_1_SQRT_2).abs() < 5e-3);
        assert!((amplitude(&low_pass(&wave(2.0), dt, sigma)) - 1.0).abs() < 2e-3);
        let line: Vec<f64> = (0..n).map(|k| 3.0 + 0.5 * k as f64 * dt).collect();
        let out = low_pass(&line, dt, sigma);
        assert!(line[20_000..180_000].iter().zip(&out[20_000..180_000]).all(|(a, b)| (a - b).abs() < 1e-9));
        // (Away from the ends, four σ = 10 600 samples, where both renormalise their truncation.)
        let short: Vec<f64> = wave(b)[..40_000].iter().zip(wave(3.0 * b)).map(|(a, c)| a + 0.3 * c).collect();
        let (fast, exact) = (low_pass(&short, dt, sigma), gaussian(&short, dt, sigma));
        let inner = 11_000..29_000;
        let worst = fast[inner.clone()].iter().zip(&exact[inner]).fold(0.0f64, |w, (a, b)| w.max((a - b).abs()));
        assert!(worst < 1e-3, "{worst}");
    }

    /// White noise through the filter keeps σ² Σ h² and, a decimation wider than the kernel,
    /// no correlation; AR(1) noise through no filter is unchanged at lag one and φ^D at lag D.
    #[test]
    fn filtered_noise_has_the_filters_moments() {
        let (dt, sigma) = (1e-3, filter_sigma_s(50.0));
        let (sd, phi) = filtered_ar1(1.0, 0.0, dt, sigma, 30);
        let half = (4.0 * sigma / dt).ceil() as isize;
        let h: Vec<f64> = (-half..=half).map(|k| (-0.5 * (k as f64 * dt / sigma).powi(2)).exp()).collect();
        let total: f64 = h.iter().sum();
        let sum_sq: f64 = h.iter().map(|w| (w / total).powi(2)).sum();
        assert!((sd - sum_sq.sqrt()).abs() < 1e-12 && phi == 0.0, "{sd} {phi}");
        let (sd, phi) = filtered_ar1(2.0, 0.6, dt, 0.0, 3);
        assert!((sd - 2.0).abs() < 1e-12 && (phi - 0.216).abs() < 1e-12, "{sd} {phi}");
    }

    /// The aortic pressure: the LV's while the valve is open, the compliance's exponential
    /// discharge through R (time constant RC) before and after, continuous at both events.
    #[test]
    fn aortic_pressure_is_the_proximal_node() {
        let wk = Windkessel { compliance_mm3_per_kpa: 1000.0, resistance_kpa_s_per_mm3: 2e-4, ..Windkessel::default() };
        let rc = 0.2;
        let mark = |t: f64, p: f64| Some(Landmark { time_s: t, pressure_kpa: p, volume_mm3: 1.0 });
        let beat = Beat {
            landmarks: Landmarks { end_ivc: mark(0.05, 10.0), end_ejection: mark(0.3, 12.0), ..Default::default() },
            ..Default::default()
        };
        let times = [0.0, 0.05, 0.2, 0.3, 0.5];
        let lv = [1.0, 10.0, 15.0, 12.0, 2.0];
        let ao = aortic_pressure(&beat, &Afterload::Windkessel(wk), &times, &lv).unwrap();
        let want = [10.0 * (0.05f64 / rc).exp(), 10.0, 15.0, 12.0, 12.0 * (-0.2f64 / rc).exp()];
        assert!(ao.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12), "{ao:?}");
        assert!(aortic_pressure(&Beat::default(), &Afterload::default(), &times, &lv).is_none());
    }

    /// Downstream of an outflow loss the catheter reads P − K I|I| at every sample (K = 10⁻¹¹
    /// kPa·s²/mm⁶ and I = 3·10⁵ mm³/s lose 0.9 kPa; a backflow of 10⁵ gains 0.1); without a
    /// loss the trace itself, not a copy.
    #[test]
    fn the_catheter_reads_downstream_of_the_outflow_loss() {
        let trace =
            [Sample { flow_mm3_per_s: 3e5, ..s(0.1, 15.0, 1.0) }, Sample { flow_mm3_per_s: -1e5, ..s(0.2, 12.0, 1.0) }];
        let lossy = Afterload::Windkessel(Windkessel { outflow_loss_kpa_s2_per_mm6: 1e-11, ..Windkessel::default() });
        let p: Vec<f64> = proximal_trace(&trace, &lossy).iter().map(|s| s.pressure_kpa).collect();
        assert!((p[0] - 14.1).abs() < 1e-12 && (p[1] - 12.1).abs() < 1e-12, "{p:?}");
        assert!(matches!(proximal_trace(&trace, &Afterload::default()), Cow::Borrowed(_)));
    }

    /// The flow's rate of change as the beat's steps formed it: backward Euler from I = 0 at the
    /// opening on the first ejection step (off by b h₁ for I = a τ + b τ²), variable-step BDF2
    /// after — exact for a quadratic flow — and 0 outside ejection; downstream of an outflow
    /// inertance the catheter reads P − L_o dI/dt.
    #[test]
    fn the_catheter_reads_below_an_outflow_inertance_by_its_flow_rate() {
        let (t0, a, b) = (0.1, 4e6, -5e6);
        let flow = |t: f64| a * (t - t0) + b * (t - t0).powi(2);
        let mut times = vec![t0];
        for h in [0.002, 0.003, 0.005, 0.004] {
            times.push(times.last().unwrap() + h);
        }
        let mut trace: Vec<Sample> =
            times.iter().map(|&t| Sample { flow_mm3_per_s: flow(t), ..s(t, 10.0 + t, 1.0) }).collect();
        trace[0].phase = Phase::Ivc;
        trace.push(Sample { phase: Phase::Ivr, ..s(0.2, 3.0, 1.0) });
        let rates = flow_rates(&trace);
        assert!((rates[1] - (a + b * 0.002)).abs() < 1e-9 * a, "{rates:?}");
        for k in 2..5 {
            let exact = a + 2.0 * b * (times[k] - t0);
            assert!((rates[k] - exact).abs() < 1e-9 * a, "step {k}: {} for {exact}", rates[k]);
        }
        assert!(rates[0] == 0.0 && rates[5] == 0.0);
        let lo = 2e-7;
        let afterload =
            Afterload::Windkessel(Windkessel { outflow_inertance_kpa_s2_per_mm3: lo, ..Windkessel::default() });
        let p: Vec<f64> = proximal_trace(&trace, &afterload).iter().map(|s| s.pressure_kpa).collect();
        for k in 0..trace.len() {
            assert!((p[k] - (trace[k].pressure_kpa - lo * rates[k])).abs() < 1e-12, "{k}: {p:?}");
        }
    }
}
