//! The two errors every layer shares: [`Invalid`], input lvcal rejects, naming the field as its
//! path in the job file and the reason; and [`ParameterError`], a model parameter that cannot
//! be set or lies outside its admissible range. Layers with failures of their own (a solve
//! that does not converge, a beat that does not end) add typed errors beside these.

/// Input lvcal rejects: the field, as its path in the job file (`cycle.max_step_s`,
/// `beats[2].outputs.volume_mm3`), and why. Shown as `field: reason`, or `field = value: why`
/// when the reason starts with the value (`= -1: must be positive`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct Invalid {
    /// The field's path, from the part that reported it.
    pub field: String,
    /// Why the value is rejected.
    pub reason: String,
}

impl std::fmt::Display for Invalid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.field.is_empty(), self.reason.starts_with('=')) {
            (true, _) => write!(f, "{}", self.reason),
            (false, true) => write!(f, "{} {}", self.field, self.reason),
            (false, false) => write!(f, "{}: {}", self.field, self.reason),
        }
    }
}

impl Invalid {
    /// The error for `field`, with `reason`.
    pub fn new(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self { field: field.into(), reason: reason.into() }
    }

    /// The same error seen from the part that holds the field: `part.field` (`part[k]` joins
    /// without a dot).
    pub fn within(mut self, part: &str) -> Self {
        self.field = match (part.is_empty(), self.field.is_empty(), self.field.starts_with('[')) {
            (true, ..) => self.field,
            (false, true, _) => part.to_string(),
            (false, false, true) => format!("{part}{}", self.field),
            (false, false, false) => format!("{part}.{}", self.field),
        };
        self
    }
}

/// Why a parameter cannot be set, or why its value is rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParameterError {
    /// No part of the model owns the name.
    #[error("`{name}` is not a parameter of this model; known: {known:?}")]
    Unknown { name: String, known: Vec<&'static str> },
    /// The part exists but the parameter does not apply to its current form (a Guccione
    /// parameter with a constant active law, say).
    #[error("`{name}`: {why}")]
    Inapplicable { name: String, why: String },
    /// The value lies outside the parameter's admissible range (exclusive bounds).
    #[error("{name} = {value} is outside its admissible range ({lower}, {upper})")]
    OutOfRange { name: String, value: f64, lower: f64, upper: f64 },
}

impl ParameterError {
    /// `Ok` when `lower < value < upper` (and finite), otherwise [`ParameterError::OutOfRange`]
    /// naming `name`.
    pub fn check(name: &str, value: f64, lower: f64, upper: f64) -> Result<(), ParameterError> {
        if value.is_finite() && value > lower && value < upper {
            Ok(())
        } else {
            Err(ParameterError::OutOfRange { name: name.to_string(), value, lower, upper })
        }
    }

    /// The parameter's name.
    pub fn name(&self) -> &str {
        match self {
            ParameterError::Unknown { name, .. }
            | ParameterError::Inapplicable { name, .. }
            | ParameterError::OutOfRange { name, .. } => name,
        }
    }
}

impl From<ParameterError> for Invalid {
    /// A rejected parameter as a rejected field: the parameter's name is the field.
    fn from(e: ParameterError) -> Self {
        let reason = match &e {
            ParameterError::Unknown { known, .. } => format!("not a parameter of this model; known: {known:?}"),
            ParameterError::Inapplicable { why, .. } => why.clone(),
            ParameterError::OutOfRange { value, lower, upper, .. } => {
                format!("= {value} is outside its admissible range ({lower}, {upper})")
            }
        };
        Invalid { field: e.name().to_string(), reason }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_field_is_named_from_the_part_that_holds_it() {
        let e = Invalid::new("max_step_s", "must be positive").within("cycle").within("beats[2]");
        assert_eq!(e.to_string(), "beats[2].cycle.max_step_s: must be positive");
        let k = Invalid::new("[1]", "must be positive").within("rest_sarcomere_um");
        assert_eq!(k.field, "rest_sarcomere_um[1]");
        assert_eq!(Invalid::new("", "empty").within("beats").to_string(), "beats: empty");
        assert_eq!(
            Invalid::new("rtol", "= 2: must lie in (0, 1)").within("newton").to_string(),
            "newton.rtol = 2: must lie in (0, 1)"
        );
    }

    #[test]
    fn a_range_check_names_the_parameter_and_its_bounds() {
        assert!(ParameterError::check("a", 1.0, 0.0, f64::INFINITY).is_ok());
        let e = ParameterError::check("a", f64::NAN, 0.0, f64::INFINITY).unwrap_err();
        assert_eq!(
            Invalid::from(e).within("material").to_string(),
            "material.a = NaN is outside its admissible range (0, inf)"
        );
    }
}
