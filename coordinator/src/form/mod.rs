//! A job file's form: strict JSON (a key given twice is an error), typed bodies whose errors
//! name the field's path, the files a job names (model files, recordings) read relative to
//! it, and [`JobError`], the one error every kind's parser returns.

pub mod strict;

use lvcal_core::measured::recording::Recording;
use lvcal_core::model::heart::HeartModel;
use std::path::Path;

/// A job file that cannot be run, with the field and the reason.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// A file could not be read (`what`: the job file, a model file, a recording).
    #[error("cannot read {what} {path}: {source}")]
    Read { what: &'static str, path: String, source: std::io::Error },
    /// The JSON does not match the schema.
    #[error("{path}: field `{field}`: {reason}")]
    Schema { path: String, field: String, reason: String },
    /// A value is out of range.
    #[error("{path}: field `{field}`: {reason}")]
    Invalid { path: String, field: String, reason: String },
}

impl JobError {
    /// The error for `field` of the job file `origin`, with `reason`.
    pub fn invalid(origin: &str, field: &str, reason: impl Into<String>) -> Self {
        JobError::Invalid { path: origin.to_string(), field: field.to_string(), reason: reason.into() }
    }
}

/// The parameters of a {name: value} map, each resolved to its handle by `parse` (in the order
/// of their names); an unknown name is an error naming `field.name`.
pub fn resolve<P>(
    map: &std::collections::BTreeMap<String, f64>,
    field: &str,
    origin: &str,
    parse: fn(&str) -> Result<P, lvcal_core::error::ParameterError>,
) -> Result<Vec<(P, f64)>, JobError> {
    map.iter()
        .map(|(name, &v)| {
            let p = parse(name).map_err(|e| JobError::Invalid {
                path: origin.to_string(),
                field: format!("{field}.{name}"),
                reason: e.to_string(),
            })?;
            Ok((p, v))
        })
        .collect()
}

/// Reads and validates a recorded beat, naming the job field, the file, line and column.
pub fn recording(path: &Path, field: &str, origin: &str) -> Result<Recording, JobError> {
    let text = std::fs::read_to_string(path).map_err(|source| JobError::Read {
        what: "recording",
        path: path.display().to_string(),
        source,
    })?;
    Recording::from_csv(&text).map_err(|e| JobError::Invalid {
        path: origin.to_string(),
        field: field.to_string(),
        reason: format!("{}: {e}", path.display()),
    })
}

/// The JSON Schema of a job's model field: a model file's path (relative to the job file) or
/// the model inline. The field is read as a JSON value and resolved by [`ventricle`].
#[derive(schemars::JsonSchema)]
#[serde(untagged)]
pub enum ModelRef {
    /// A model file (`examples/lv-coarse.json`), relative to the job file.
    Path(String),
    /// The model itself.
    Inline(Box<HeartModel>),
}

/// An LV model given inline or as a model file's path (relative to `dir`).
pub fn ventricle(v: serde_json::Value, origin: &str, dir: &Path) -> Result<HeartModel, JobError> {
    match v {
        serde_json::Value::String(rel) => {
            let path = dir.join(&rel);
            let text = std::fs::read_to_string(&path).map_err(|source| JobError::Read {
                what: "model file",
                path: path.display().to_string(),
                source,
            })?;
            let value = strict::parse(&text).map_err(|e| JobError::Schema {
                path: path.display().to_string(),
                field: "(top level)".into(),
                reason: e.to_string(),
            })?;
            typed(value, &path.display().to_string())
        }
        inline => typed(inline, &format!("{origin}: model")),
    }
}

/// Deserialises one job body, reporting the path of a bad field (`discretisation.order`).
pub fn typed<T: serde::de::DeserializeOwned>(value: serde_json::Value, origin: &str) -> Result<T, JobError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let field = e.path().to_string();
        JobError::Schema {
            path: origin.to_string(),
            field: if field == "." { "(top level)".into() } else { field },
            reason: e.into_inner().to_string(),
        }
    })
}
