//! A catheter's pressure transducer as a second-order system. A fluid-filled catheter (and,
//! less so, a tip sensor in its sheath) is a mass–spring–damper between the blood and the
//! sensor: the reading y of the true pressure p obeys
//!
//! a₂ y″ + a₁ y′ + y = p,  a₂ = 1/ω_n², a₁ = 2ζ/ω_n
//!
//! (natural frequency f_n = ω_n/2π, damping ratio ζ; Gardner 1981). An under-damped one rings
//! at ≈ f_n after every sharp change of dP/dt — the valve events — and lags the pressure by
//! ≈ a₁. a₁ = a₂ = 0 is the ideal transducer, y = p.
//!
//! The response is computed exactly for a pressure linear between the points of a uniform
//! grid (a first-order hold): on each interval y − (p₀ + m s − a₁ m) solves the homogeneous
//! equation, carried over the interval by the transition matrix exp(A h) of its state
//! (e, e′) — exact, and stable for any a₁, a₂ ≥ 0, the stiff ones of a difference step
//! near the ideal included.

use crate::measured::recording::sample;
use crate::model::cycle::Sample;
use nalgebra::{Matrix2, Vector2};
use std::borrow::Cow;

/// The grid the trace is read on before the transducer acts (s): 0.1 ms, a fortieth of a
/// 250 Hz period.
pub const GRID_S: f64 = 1e-4;

/// A second-order transducer, a₂ y″ + a₁ y′ + y = p.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transducer {
    /// a₁ = 2ζ/ω_n (s).
    pub damping_s: f64,
    /// a₂ = 1/ω_n² (s²).
    pub inertia_s2: f64,
}

impl Transducer {
    /// The transducer of natural frequency `f_n_hz` and damping ratio `zeta`.
    pub fn of(f_n_hz: f64, zeta: f64) -> Self {
        let w = 2.0 * std::f64::consts::PI * f_n_hz;
        Self { damping_s: 2.0 * zeta / w, inertia_s2: 1.0 / (w * w) }
    }

    /// True for y = p.
    pub fn is_ideal(&self) -> bool {
        self.damping_s == 0.0 && self.inertia_s2 == 0.0
    }

    /// The reading of `p` sampled every `h` (s), linear between samples, from rest at p[0]
    /// (y = p₀, y′ = 0).
    pub fn respond(&self, p: &[f64], h: f64) -> Vec<f64> {
        let (a1, a2) = (self.damping_s, self.inertia_s2);
        if self.is_ideal() || p.is_empty() {
            return p.to_vec();
        }
        // The homogeneous state (e, e′) over one interval.
        let phi = if a2 > 0.0 {
            (Matrix2::new(0.0, 1.0, -1.0 / a2, -a1 / a2) * h).exp()
        } else {
            // First order: a₁ e′ + e = 0.
            let d = (-h / a1).exp();
            Matrix2::new(d, 0.0, -d / a1, 0.0)
        };
        let mut out = Vec::with_capacity(p.len());
        let (mut y, mut dy) = (p[0], 0.0);
        out.push(y);
        for w in p.windows(2) {
            let m = (w[1] - w[0]) / h;
            // The particular solution p₀ + m s − a₁ m, and what is left of the state.
            let e = phi * Vector2::new(y - w[0] + a1 * m, dy - m);
            y = w[1] - a1 * m + e[0];
            dy = m + e[1];
            out.push(y);
        }
        out
    }
}

/// The trace as `transducer` reads its pressure: resampled on [`GRID_S`] from its start to its
/// end (volume linear between its samples, flow and phase the preceding sample's), the
/// pressure through the transducer — the trace itself for an ideal one.
pub fn transduced<'a>(trace: &'a [Sample], transducer: &Transducer) -> Cow<'a, [Sample]> {
    let (Some(first), Some(last)) = (trace.first(), trace.last()) else { return Cow::Borrowed(trace) };
    if transducer.is_ideal() {
        return Cow::Borrowed(trace);
    }
    let n = ((last.time_s - first.time_s) / GRID_S).ceil() as usize + 1;
    let times: Vec<f64> = (0..n).map(|k| first.time_s + k as f64 * GRID_S).collect();
    let (p, v) = sample(trace, &times);
    let y = transducer.respond(&p, GRID_S);
    let mut k = 0;
    let grid = times.iter().zip(y.iter().zip(&v)).map(|(&t, (&y, &v))| {
        while k + 1 < trace.len() && trace[k + 1].time_s <= t {
            k += 1;
        }
        Sample { time_s: t, pressure_kpa: y, volume_mm3: v, ..trace[k] }
    });
    Cow::Owned(grid.collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The steady response to p = sin ωt is the textbook |H| = 1/√((1 − r²)² + (2ζr)²),
    /// r = ω/ω_n, with phase lag atan2(2ζr, 1 − r²): below, at and above resonance (where
    /// |H| = 1/2ζ), read off the last 0.5 s of 2 s by least squares on sin and cos; the grid's
    /// linear interpolation of the sine converges at second order.
    #[test]
    fn the_response_to_a_sine_is_the_closed_form() {
        let (f_n, zeta) = (35.0, 0.2);
        let t = Transducer::of(f_n, zeta);
        let reading = |f: f64, h: f64| {
            let w = 2.0 * std::f64::consts::PI * f;
            let n = (2.0 / h) as usize;
            let p: Vec<f64> = (0..=n).map(|k| (w * k as f64 * h).sin()).collect();
            let y = t.respond(&p, h);
            // y ≈ A sin ωt + B cos ωt over the last quarter: the normal equations.
            let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for (k, y) in y.iter().enumerate().skip(3 * n / 4) {
                let (s, c) = (w * k as f64 * h).sin_cos();
                (ss, sc, cc, ys, yc) = (ss + s * s, sc + s * c, cc + c * c, ys + y * s, yc + y * c);
            }
            let det = ss * cc - sc * sc;
            let (a, b) = ((ys * cc - yc * sc) / det, (yc * ss - ys * sc) / det);
            ((a * a + b * b).sqrt(), (-b).atan2(a))
        };
        for f in [10.0, 35.0, 60.0] {
            let r = f / f_n;
            let gain = 1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt();
            let lag = (2.0 * zeta * r).atan2(1.0 - r * r);
            let (g, l) = reading(f, 1e-4);
            assert!((g - gain).abs() < 1e-3 * gain && (l - lag).abs() < 1e-3, "{f} Hz: {g} {l} vs {gain} {lag}");
            let errors = [4e-4, 2e-4, 1e-4].map(|h| (reading(f, h).0 - gain).abs());
            let order = (errors[0] / errors[2]).log2() / 2.0;
            assert!(order > 1.8 || errors[0] < 1e-9, "{f} Hz: order {order}, errors {errors:?}");
        }
        assert!((reading(35.0, 1e-4).0 - 1.0 / (2.0 * zeta)).abs() < 1e-2, "resonance");
    }

    /// A first-order transducer (a₂ = 0) follows a ramp m t at m (t − a₁) once its transient
    /// m a₁ e^(−t/a₁) has gone, exactly at the grid points; the ideal one returns the input.
    #[test]
    fn a_first_order_transducer_lags_a_ramp_by_its_time_constant() {
        let t = Transducer { damping_s: 0.01, inertia_s2: 0.0 };
        let h = 1e-3;
        let p: Vec<f64> = (0..200).map(|k| 5.0 * k as f64 * h).collect();
        let y = t.respond(&p, h);
        for (k, y) in y.iter().enumerate() {
            let s = k as f64 * h;
            let exact = 5.0 * (s - 0.01) + 5.0 * 0.01 * (-s / 0.01).exp();
            assert!((y - exact).abs() < 1e-12, "{k}: {y} vs {exact}");
        }
        let ideal = Transducer { damping_s: 0.0, inertia_s2: 0.0 };
        assert_eq!(ideal.respond(&p, h), p);
    }
}
