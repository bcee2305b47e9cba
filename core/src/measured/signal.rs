//! Signal operations on sampled traces: interpolation, smoothed derivatives, robust levels,
//! R-peaks of an ECG, pressure upstrokes, and the shift that aligns a volume trace with them.

pub use crate::measured::recording::interpolate;

/// The slope of the least-squares line of y on x.
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let m = x.len() as f64;
    let (xm, ym) = (x.iter().sum::<f64>() / m, y.iter().sum::<f64>() / m);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - xm) * (b - ym);
        sxx += (a - xm) * (a - xm);
    }
    sxy / sxx
}

/// dy/dt at every sample: the [`slope`] of the least-squares line through the samples within
/// ±`half_width_s` (at least one on each side), which differentiates without amplifying the
/// sample-to-sample noise a central difference would.
///
/// Linear in the samples: the window's sums slide (one sample in, one out) about a reference
/// time renewed every window length, where they are summed afresh, so the sums never cancel
/// over a long trace.
pub fn derivative(t: &[f64], y: &[f64], half_width_s: f64) -> Vec<f64> {
    let n = t.len();
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    let h = ((half_width_s / dt).round() as usize).max(1).min(n);
    let mut sums = Sums::default();
    let (mut lo, mut hi) = (0, 0);
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(h), (k + h).min(n - 1));
            if k % (2 * h + 1) == 0 {
                sums = Sums::over(&t[a..=b], &y[a..=b], t[a]);
            } else {
                (lo..a).for_each(|j| sums.add(t[j], y[j], -1.0));
                (hi + 1..=b).for_each(|j| sums.add(t[j], y[j], 1.0));
            }
            (lo, hi) = (a, b);
            sums.slope()
        })
        .collect()
}

/// The sums of a least-squares line's window, times taken from a reference `origin`.
#[derive(Default)]
struct Sums {
    origin: f64,
    m: f64,
    x: f64,
    y: f64,
    xx: f64,
    xy: f64,
}

impl Sums {
    fn over(t: &[f64], y: &[f64], origin: f64) -> Self {
        let mut s = Sums { origin, ..Default::default() };
        t.iter().zip(y).for_each(|(&t, &y)| s.add(t, y, 1.0));
        s
    }

    /// Adds (sign 1) or removes (sign −1) the sample (t, y).
    fn add(&mut self, t: f64, y: f64, sign: f64) {
        let x = t - self.origin;
        self.m += sign;
        self.x += sign * x;
        self.y += sign * y;
        self.xx += sign * x * x;
        self.xy += sign * x * y;
    }

    fn slope(&self) -> f64 {
        (self.m * self.xy - self.x * self.y) / (self.m * self.xx - self.x * self.x)
    }
}

/// The q-quantile (0 ≤ q ≤ 1) of `values` (nearest rank).
pub fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)]
}

/// The median of `values` (the mean of the middle two for an even count).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    0.5 * (v[(n - 1) / 2] + v[n / 2])
}

/// The samples of the maxima of the runs where `y` exceeds `threshold`, runs closer than
/// `min_separation_s` merged (their larger maximum kept). A NaN — a sample, or a threshold
/// from a trace whose derivative overflowed — exceeds nothing.
fn peaks_above(t: &[f64], y: &[f64], threshold: f64, min_separation_s: f64) -> Vec<usize> {
    let above = |k: usize| y[k] > threshold;
    let mut peaks: Vec<usize> = Vec::new();
    let mut k = 0;
    while k < y.len() {
        if !above(k) {
            k += 1;
            continue;
        }
        let start = k;
        while k < y.len() && above(k) {
            k += 1;
        }
        let top = (start..k).max_by(|&a, &b| y[a].total_cmp(&y[b])).expect("a run is not empty");
        match peaks.last_mut() {
            Some(last) if t[top] - t[*last] < min_separation_s => {
                if y[top] > y[*last] {
                    *last = top;
                }
            }
            _ => peaks.push(top),
        }
    }
    peaks
}

/// The time of the vertex of the parabola through samples k − 1, k, k + 1 of a maximum at k
/// (sub-sample); t[k] at an end or where y is not concave there.
fn vertex(t: &[f64], y: &[f64], k: usize) -> f64 {
    if k == 0 || k + 1 == t.len() {
        return t[k];
    }
    let (d1, d2) = (t[k] - t[k - 1], t[k + 1] - t[k]);
    let (s1, s2) = ((y[k] - y[k - 1]) / d1, (y[k + 1] - y[k]) / d2);
    let curvature = (s2 - s1) / (0.5 * (d1 + d2));
    if curvature >= 0.0 {
        return t[k];
    }
    let slope_at_k = (s1 * d2 + s2 * d1) / (d1 + d2);
    t[k] - (slope_at_k / curvature).clamp(-d1, d2)
}

/// R-peaks of an ECG: the signal about its median, turned so that its larger tail (the
/// 0.2 % / 99.8 % quantiles) is positive, peaks above half that tail's level at least
/// `min_separation_s` apart. The quantile rather than the maximum makes the level immune to a
/// few artefact spikes (MRI gradient switching).
pub fn r_peaks(t: &[f64], ecg: &[f64], min_separation_s: f64) -> Vec<f64> {
    let median = quantile(ecg, 0.5);
    let (low, high) = (median - quantile(ecg, 0.002), quantile(ecg, 0.998) - median);
    let sign = if low > high { -1.0 } else { 1.0 };
    let centred: Vec<f64> = ecg.iter().map(|v| sign * (v - median)).collect();
    peaks_above(t, &centred, 0.5 * low.max(high), min_separation_s)
        .into_iter()
        .map(|k| vertex(t, &centred, k))
        .collect()
}

/// End-diastole from the pressure alone: for each upstroke (dP/dt above half its 99.5 %
/// level), the last sample before its dP/dt maximum where dP/dt is below a tenth of that
/// maximum — the onset of contraction.
pub fn upstrokes(t: &[f64], dpdt: &[f64], min_separation_s: f64) -> Vec<f64> {
    let level = quantile(dpdt, 0.995);
    peaks_above(t, dpdt, 0.5 * level, min_separation_s)
        .into_iter()
        .map(|k| t[(0..=k).rev().find(|&j| dpdt[j] < 0.1 * dpdt[k]).unwrap_or(0)])
        .collect()
}

/// The time of the largest of `y` at samples `t` within [from, to], refined by the parabola
/// through it and its neighbours (sub-sample; the sample's own time at an end).
pub fn refined_maximum(t: &[f64], y: &[f64], from: f64, to: f64) -> Option<f64> {
    let (a, b) = (t.partition_point(|&s| s < from), t.partition_point(|&s| s <= to));
    (a..b).max_by(|&i, &j| y[i].total_cmp(&y[j])).map(|k| vertex(t, y, k))
}

/// The shift s (s) to add to the volume's frame times so that the volume is largest at
/// end-diastole: minus the median, over the end-diastoles t_k, of the time from t_k to the
/// volume's (sub-frame) maximum within ±`max_shift_s` of it. The median keeps a few beats
/// whose volume peak is flat or misplaced from moving it. `None` when no end-diastole has
/// frames on both sides within the range.
pub fn volume_shift(end_diastoles: &[f64], frame_t: &[f64], volume: &[f64], max_shift_s: f64) -> Option<f64> {
    let (first, last) = (frame_t[0], frame_t[frame_t.len() - 1]);
    let offsets: Vec<f64> = end_diastoles
        .iter()
        .filter(|&&t| t - max_shift_s >= first && t + max_shift_s <= last)
        .filter_map(|&t| refined_maximum(frame_t, volume, t - max_shift_s, t + max_shift_s).map(|m| m - t))
        .collect();
    if offsets.is_empty() {
        return None;
    }
    Some(-median(&offsets))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|k| k as f64 * dt).collect()
    }

    /// A NaN exceeds nothing: a NaN sample ends a run, a NaN threshold finds no peak (a trace
    /// of 1e306 kPa, whose differences overflow, once panicked here: found by tests/fuzz.rs).
    #[test]
    fn peaks_above_passes_over_nan() {
        let t = grid(7, 0.1);
        let y = [0.0, 2.0, f64::NAN, 3.0, 0.0, 5.0, 0.0];
        assert_eq!(peaks_above(&t, &y, 1.0, 0.0), vec![1, 3, 5]);
        assert!(peaks_above(&t, &y, f64::NAN, 0.0).is_empty());
        // Its 99.5 % quantile (nearest rank, NaN sorted last) is the NaN: no upstroke.
        let overflowed = [0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 1e306];
        assert!(upstrokes(&grid(5, 0.1), &overflowed, 0.2).is_empty());
    }

    #[test]
    fn derivative_is_exact_on_a_line_and_close_on_a_sine() {
        let t = grid(200, 1e-3);
        let line: Vec<f64> = t.iter().map(|t| 3.0 - 2.0 * t).collect();
        assert!(derivative(&t, &line, 3e-3).iter().all(|d| (d + 2.0).abs() < 1e-9));
        // A line fitted to sin(ωt) at k dt, |k| ≤ 3, has slope ω cos(ωt) (1 − ω² dt² Σk⁴/(6 Σk²) + …),
        // Σk⁴/Σk² = 7: a relative bias of 1.17e-4 at ω = 10, dt = 1 ms.
        let sine: Vec<f64> = t.iter().map(|t| (10.0 * t).sin()).collect();
        let d = derivative(&t, &sine, 3e-3);
        let worst = (50..150).map(|k| (d[k] - 10.0 * (10.0 * t[k]).cos()).abs()).fold(0.0, f64::max);
        assert!(worst < 10.0 * (10.0 * 1e-3f64).powi(2) * 7.0 / 6.0 * 1.05, "{worst}");
    }

    /// The sliding sums give each window's least-squares slope as a fit of that window alone
    /// does, to rounding, on a long jittered trace far from t = 0 (2·10⁵ samples from t = 1000 s),
    /// where sums of t² over the whole trace would have cancelled.
    #[test]
    fn sliding_sums_match_each_windows_own_fit() {
        let n: usize = 200_000;
        let t: Vec<f64> = (0..n).map(|k| 1000.0 + k as f64 * 1e-3 + 2e-5 * ((k * 7919) % 13) as f64).collect();
        let y: Vec<f64> =
            t.iter().enumerate().map(|(k, t)| (3.0 * t).sin() + 0.01 * ((k * 104_729) % 17) as f64).collect();
        let d = derivative(&t, &y, 3e-3);
        let worst = (0..n)
            .step_by(97)
            .map(|k| {
                let (a, b) = (k.saturating_sub(3), (k + 3).min(n - 1));
                let direct = slope(&t[a..=b], &y[a..=b]);
                (d[k] - direct).abs() / direct.abs().max(1.0)
            })
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "{worst}");
    }

    /// A train of narrow Gaussian R-waves, inverted and with an artefact spike: the peaks come
    /// back to within half a sample, the spike's neighbour merged away.
    #[test]
    fn r_peaks_of_a_synthetic_ecg() {
        let t = grid(6000, 1e-3);
        let truth = [0.5004, 1.6517, 2.8031, 3.9544, 5.1058];
        let mut ecg: Vec<f64> = t
            .iter()
            .map(|&s| -truth.iter().map(|&r| 250.0 * (-((s - r) / 0.006).powi(2)).exp()).sum::<f64>())
            .collect();
        ecg[3000] -= 90.0;
        let found = r_peaks(&t, &ecg, 0.15);
        assert_eq!(found.len(), truth.len(), "{found:?}");
        assert!(found.iter().zip(truth).all(|(f, r)| (f - r).abs() < 5e-4), "{found:?}");
    }

    #[test]
    fn upstroke_onsets_and_the_volume_shift() {
        let t = grid(4000, 1e-3);
        // Pressure rising steeply from 0.2 s into each 1 s beat.
        let p: Vec<f64> = t.iter().map(|&s| 10.0 / (1.0 + (-(s % 1.0 - 0.25) / 0.01).exp())).collect();
        let onsets = upstrokes(&t, &derivative(&t, &p, 2e-3), 0.15);
        assert_eq!(onsets.len(), 4);
        assert!(onsets.iter().enumerate().all(|(k, o)| (o - k as f64 - 0.2).abs() < 0.02), "{onsets:?}");
        // Frames every 77 ms of a volume that peaks 40 ms after each end-diastole.
        let eds: Vec<f64> = (0..4).map(|k| 0.5 + k as f64).collect();
        let frames: Vec<f64> = (0..50).map(|k| k as f64 * 0.077).collect();
        let v: Vec<f64> =
            frames.iter().map(|&s| 80.0 + 20.0 * (2.0 * std::f64::consts::PI * (s - 0.54)).cos()).collect();
        let s = volume_shift(&eds, &frames, &v, 0.2).unwrap();
        assert!((s + 0.04).abs() < 3e-3, "{s}");
    }
}
