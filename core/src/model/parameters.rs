//! Fittable parameters, owned by the part of the model they name, as typed handles.
//!
//! Each part of a heart model (the passive ventricle, the contraction, the afterload) declares
//! its parameters once, in a table ([`parameter_table!`]): a handle per parameter, its job-file
//! name and unit, and the field it sets. A name is resolved to its handle once, where a job file
//! is read ([`Named::from_name`]); below that, calibration, diagnosis and the parts match
//! handles, never strings. A new part, or a cause of the diagnosis catalogue, brings its table
//! with it instead of growing a central list.
//!
//! ```
//! use lvcal_core::model::parameters::{Named, Parameters};
//! use lvcal_core::model::windkessel::{Windkessel, WindkesselParameter};
//! let mut wk = Windkessel::default();
//! let c = WindkesselParameter::from_name("compliance_mm3_per_kpa").unwrap();
//! wk.set(&[(c, 3000.0)]).unwrap();
//! assert_eq!(wk.value(c).unwrap(), 3000.0);
//! assert!(WindkesselParameter::from_name("t_max_kpa").is_none());
//! ```

pub use crate::error::ParameterError;

/// A handle with a job-file name: the parameters of one part, or of several composed.
pub trait Named: Copy + Sized + 'static {
    /// Every handle, in the table's order.
    fn all() -> Vec<Self>;

    /// Its job-file name.
    fn name(self) -> &'static str;

    /// The handle a job-file name stands for (the one place a name is matched).
    fn from_name(name: &str) -> Option<Self> {
        Self::all().into_iter().find(|p| p.name() == name)
    }

    /// Every job-file name, in the table's order.
    fn names() -> Vec<&'static str> {
        Self::all().into_iter().map(Self::name).collect()
    }

    /// The handle for `name`, or [`ParameterError::Unknown`] listing the known names.
    fn parse(name: &str) -> Result<Self, ParameterError> {
        Self::from_name(name).ok_or_else(|| ParameterError::Unknown { name: name.to_string(), known: Self::names() })
    }
}

/// A part of a model that owns fittable parameters (in the job's units).
pub trait Parameters {
    /// The part's handles.
    type Id: Named;

    /// The field that holds `id`; a part whose parameters are not plain fields (a change of
    /// variables) overrides [`Self::value`] and [`Self::set`] instead.
    fn slot(&mut self, id: Self::Id) -> Result<&mut f64, ParameterError>;

    /// The current value of `id`.
    fn value(&self, id: Self::Id) -> Result<f64, ParameterError>
    where
        Self: Clone,
    {
        Ok(*self.clone().slot(id)?)
    }

    /// Sets every `(id, value)` pair in one go (a part whose parameters are a change of
    /// variables, such as the Usyk invariant coefficients, converts once for the whole set).
    fn set(&mut self, values: &[(Self::Id, f64)]) -> Result<(), ParameterError> {
        for &(id, v) in values {
            *self.slot(id)? = v;
        }
        Ok(())
    }
}

/// One part's table of parameters: an enum of handles with their job-file names, [`Named`],
/// and serde as the name (so job files, objectives and their hashes keep their strings).
macro_rules! parameter_table {
    ($(#[$meta:meta])* $vis:vis enum $table:ident { $($(#[$vmeta:meta])* $variant:ident = $name:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        $vis enum $table {
            $($(#[$vmeta])* $variant),+
        }

        impl $crate::model::parameters::Named for $table {
            fn all() -> Vec<Self> {
                vec![$($table::$variant),+]
            }

            fn name(self) -> &'static str {
                match self {
                    $($table::$variant => $name),+
                }
            }
        }

        $crate::model::parameters::named_serde!($table);
    };
}
pub(crate) use parameter_table;

/// Serde, JSON Schema (a string, one of the names) and `Display` of a [`Named`] handle as its
/// job-file name.
macro_rules! named_serde {
    ($t:ty) => {
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::model::parameters::Named::name(*self))
            }
        }

        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str($crate::model::parameters::Named::name(*self))
            }
        }

        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let name = <std::borrow::Cow<'de, str> as serde::Deserialize>::deserialize(d)?;
                <$t as $crate::model::parameters::Named>::parse(&name).map_err(|_| {
                    let known = <$t as $crate::model::parameters::Named>::names();
                    serde::de::Error::custom(format!("unknown parameter `{name}`; one of {known:?}"))
                })
            }
        }

        impl schemars::JsonSchema for $t {
            fn schema_name() -> std::borrow::Cow<'static, str> {
                stringify!($t).into()
            }

            fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
                let names = <$t as $crate::model::parameters::Named>::names();
                schemars::json_schema!({ "type": "string", "enum": names })
            }
        }
    };
}
pub(crate) use named_serde;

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
