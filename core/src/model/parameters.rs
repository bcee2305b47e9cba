//! Fittable parameters, owned by the part of the model they name.
//!
//! Each part of a heart model (the passive ventricle, the contraction, the afterload) lists the
//! parameters a calibration may fit and knows how to read and set them; the model composes
//! the parts' lists ([`crate::model::heart::HeartModel::parameter_names`]). A new part, or a cause of
//! the diagnosis catalogue, brings its parameters with it instead of growing a central list.
//!
//! ```
//! use lvcal_core::model::parameters::Parameters;
//! use lvcal_core::model::windkessel::Windkessel;
//! let mut wk = Windkessel::default();
//! assert!(Windkessel::owns("compliance_mm3_per_kpa"));
//! wk.set(&[("compliance_mm3_per_kpa", 3000.0)]).unwrap();
//! assert_eq!(wk.value("compliance_mm3_per_kpa").unwrap(), 3000.0);
//! assert!(wk.value("t_max_kpa").is_err());
//! ```

pub use crate::error::ParameterError;

/// A part of a model that owns fittable parameters (job-file names, in the job's units).
pub trait Parameters {
    /// The names this part owns.
    const NAMES: &'static [&'static str];

    /// The field that holds `name`, one of [`Self::NAMES`]; a part whose parameters are not
    /// plain fields (a change of variables) overrides [`Self::value`] and [`Self::set`] instead.
    fn slot(&mut self, name: &str) -> Result<&mut f64, ParameterError>;

    /// The current value of `name`, one of [`Self::NAMES`].
    fn value(&self, name: &str) -> Result<f64, ParameterError>
    where
        Self: Clone,
    {
        Ok(*self.clone().slot(name)?)
    }

    /// Sets every `(name, value)` pair, all of [`Self::NAMES`], in one go (a part whose
    /// parameters are a change of variables, such as the Usyk invariant coefficients,
    /// converts once for the whole set).
    fn set(&mut self, values: &[(&str, f64)]) -> Result<(), ParameterError> {
        for &(name, v) in values {
            *self.slot(name)? = v;
        }
        Ok(())
    }

    /// True when this part owns `name`.
    fn owns(name: &str) -> bool {
        Self::NAMES.contains(&name)
    }
}

/// The pairs of `names`/`theta` that `P` owns, in their order.
pub fn owned_by<'a, P: Parameters>(names: &'a [String], theta: &[f64]) -> Vec<(&'a str, f64)> {
    names.iter().zip(theta).filter(|(n, _)| P::owns(n)).map(|(n, v)| (n.as_str(), *v)).collect()
}

/// The error for a name outside `P::NAMES`.
pub fn unknown<P: Parameters>(name: &str) -> ParameterError {
    ParameterError::Unknown { name: name.to_string(), known: P::NAMES.to_vec() }
}

/// Serde helpers for a parameter whose neutral value leaves the model as it was: it is left
/// out of the job file there, so files (and objective hashes) written before it existed stay
/// the same.
pub(crate) mod neutral {
    /// The neutral value 0 (an effect absent).
    pub fn is_zero(v: &f64) -> bool {
        *v == 0.0
    }

    /// The neutral factor 1.
    pub fn one() -> f64 {
        1.0
    }

    /// Whether a factor is the neutral 1.
    pub fn is_one(v: &f64) -> bool {
        *v == 1.0
    }
}
