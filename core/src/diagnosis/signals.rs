//! The signals a diagnosis compares (DESIGN §9.1): the LV pressure, the volume frames and,
//! where recorded, the aortic pressure — each at its own times, with its own phases and noise.
//! The data vector is their concatenation in the beat outputs' order
//! ([`crate::calibration::beat::BeatOutputs::of`]); each signal is weighted by its own noise, 1/(σ̂² κ)
//! with κ its serial correlation's long-run variance factor (1 for white noise, as a plain
//! recording's noise is estimated within the beat).

use super::noise::{self, Correlated, Noise};
use super::report::{NoiseLevels, Quantity, Rms};
use crate::calibration::beat::{RecordingNoise, SignalNoise};
use crate::error::Invalid;
use crate::measured::recording::{Recording, Signal};

/// One compared signal: its name (`pressure`, `volume`, `aortic`), samples and noise.
#[derive(Clone, Debug)]
pub struct Compared {
    pub name: &'static str,
    pub signal: Signal,
    pub noise: Correlated,
    /// True when the noise was estimated from this beat's own samples (not given from a whole
    /// recording): the lack-of-fit test's null then repeats the estimate on every draw.
    pub within_beat: bool,
}

/// A recording's compared signals, in the outputs' order.
#[derive(Clone, Debug)]
pub struct Signals {
    pub signals: Vec<Compared>,
}

impl Signals {
    /// The signals of `rec`, their noise `given` (estimated over a whole recording, say) or, if
    /// not, each estimated within the beat from its differences inside phases
    /// ([`noise::estimate`]: white). Err when the recording or a signal has no phases, or too
    /// few samples.
    pub fn of(rec: &Recording, given: Option<&RecordingNoise>) -> Result<Self, Invalid> {
        rec.phase.as_ref().ok_or(Invalid::new("phase", "the recording needs its `phase` column"))?;
        let signals = rec
            .signals()
            .into_iter()
            .map(|(name, signal)| {
                if signal.phase.is_none() {
                    return Err(Invalid::new(name, "the signal needs the phase at each of its times"));
                }
                let (noise, within_beat) = match given.and_then(|g| g.of(name)) {
                    Some(g) => (correlated(g), false),
                    None => {
                        let estimate = noise::estimate(&signal.values, signal.phase.as_deref());
                        let why = || Invalid::new(name, "too few samples within phases to estimate its noise");
                        (Correlated::white(estimate.ok_or_else(why)?), true)
                    }
                };
                Ok(Compared { name, signal, noise, within_beat })
            })
            .collect::<Result<_, Invalid>>()?;
        Ok(Self { signals })
    }

    /// The data vector.
    pub fn data(&self) -> Vec<f64> {
        self.signals.iter().flat_map(|s| s.signal.values.iter().copied()).collect()
    }

    /// One weight per datum: 1/(σ̂² κ).
    pub fn weights(&self) -> Vec<f64> {
        self.signals
            .iter()
            .flat_map(|s| {
                let w = 1.0 / (s.noise.noise.sd.powi(2) * s.noise.kappa()).max(f64::MIN_POSITIVE);
                std::iter::repeat_n(w, s.signal.values.len())
            })
            .collect()
    }

    /// True where any signal's noise is serially correlated (φ ≠ 0).
    fn correlated(&self) -> bool {
        self.signals.iter().any(|s| s.noise.phi != 0.0)
    }

    /// The data's effective number Σ n/κ where any signal is correlated; `None` for white noise.
    pub fn effective_size(&self) -> Option<f64> {
        self.correlated().then(|| self.signals.iter().map(|s| s.signal.values.len() as f64 / s.noise.kappa()).sum())
    }

    /// Σ κ_i e_i² of the weighted squared residuals `squares` (the data's order), κ_i the long-run
    /// variance factor of datum i's signal, where any signal is correlated; `None` for white
    /// noise. Weighted by 1/(σ̂²κ), a residual at the noise has variance 1/κ per sample, while a
    /// smooth direction's least-squares gain — a score, a likelihood ratio — is χ² in units of the
    /// long-run variance κ · 1/κ = 1: the residual variance that scales such gains is
    /// Σ κ e²/(n − p), not Σ e²/(n − p) (which reads 1/κ at the noise and inflates them κ times).
    pub fn long_run(&self, squares: impl IntoIterator<Item = f64>) -> Option<f64> {
        if !self.correlated() {
            return None;
        }
        let kappa = self.signals.iter().flat_map(|s| std::iter::repeat_n(s.noise.kappa(), s.signal.values.len()));
        Some(squares.into_iter().zip(kappa).map(|(e2, k)| k * e2).sum())
    }

    /// The degrees of freedom of a residual sum of squares of all the data, Σ n (1 − φ²)/(1 + φ²)
    /// ([`Correlated::square_dof_fraction`]); the number of data for white noise.
    pub fn square_dof(&self) -> f64 {
        self.signals.iter().map(|s| s.signal.values.len() as f64 * s.noise.square_dof_fraction()).sum()
    }

    /// Each signal beside `model` (the outputs in the same order).
    pub fn quantities<'a>(&'a self, model: &'a [f64]) -> Vec<Quantity<'a>> {
        let mut offset = 0;
        self.signals
            .iter()
            .map(|s| {
                let n = s.signal.values.len();
                offset += n;
                Quantity {
                    name: s.name,
                    data: &s.signal.values,
                    model: &model[offset - n..offset],
                    sd: s.noise.noise.sd,
                }
            })
            .collect()
    }

    /// Each signal's σ̂, its degrees of freedom and, where any is correlated, φ.
    pub fn levels(&self) -> NoiseLevels {
        let s = &self.signals;
        NoiseLevels {
            pressure_kpa: s[0].noise.noise.sd,
            volume_mm3: s[1].noise.noise.sd,
            aortic_kpa: s.get(2).map(|s| s.noise.noise.sd),
            dof: s.iter().map(|s| s.noise.noise.dof).collect(),
            phi: self.effective_size().map(|_| s.iter().map(|s| s.noise.phi).collect()),
        }
    }

    /// The RMS misfit of each signal against `model`.
    pub fn rms(&self, model: &[f64]) -> Rms {
        rms_of(self.quantities(model).iter().map(|q| (q.name, q.rms())))
    }
}

/// The RMS misfit of each signal of `rec` against the outputs `y` in the same order (a held-out
/// beat: no noise is needed for an RMS).
pub fn recording_rms(rec: &Recording, y: &[f64]) -> Rms {
    let mut offset = 0;
    rms_of(rec.signals().into_iter().map(|(name, s)| {
        let model = &y[offset..offset + s.values.len()];
        offset += s.values.len();
        let sum: f64 = s.values.iter().zip(model).map(|(d, m)| (d - m).powi(2)).sum();
        (name, (sum / s.values.len().max(1) as f64).sqrt())
    }))
}

/// (signal name, RMS) pairs, named as [`Signals`] names them, as an [`Rms`].
fn rms_of<'a>(named: impl IntoIterator<Item = (&'a str, f64)>) -> Rms {
    let named: Vec<(&str, f64)> = named.into_iter().collect();
    let of = |name: &str| named.iter().find(|(n, _)| *n == name).map(|(_, r)| *r);
    Rms {
        pressure_kpa: of("pressure").unwrap_or(f64::NAN),
        volume_mm3: of("volume").unwrap_or(f64::NAN),
        aortic_kpa: of("aortic"),
    }
}

/// A given signal noise as the statistics use it: φ from κ = (1 + φ)/(1 − φ).
fn correlated(g: SignalNoise) -> Correlated {
    let phi = (g.kappa - 1.0) / (g.kappa + 1.0);
    Correlated { noise: Noise { sd: g.sd, differences: 0, dof: g.dof.unwrap_or(1e12) }, phi }
}
