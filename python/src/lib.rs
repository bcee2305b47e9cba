//! `lvcal._native`: the Rust side of the Python package. Every function takes and returns JSON
//! text (or plain lists) in the job files' own forms and units (DESIGN §3), so the Python layer
//! (`python/lvcal/__init__.py`) is a thin typed wrapper and a job run from Python is the job the
//! coordinator runs: the same parser, validation and code path, the same bits.
//!
//! The GIL is released while anything is solved; a progress callback is called with it held,
//! from the `tracing` events of target `lvcal::progress` (`lvcal_coordinator::progress`).

use lvcal_coordinator::remote::Sources;
use lvcal_coordinator::Dispatch;
use lvcal_core::measured::recording::Recording;
use lvcal_core::model::heart::{Heart, HeartModel, HeartParameter};
use lvcal_core::model::parameters::Named;
use pyo3::create_exception;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};

create_exception!(
    lvcal,
    JobError,
    pyo3::exceptions::PyValueError,
    "A job, model or recording that cannot be run: the message names the field (its path in the job) and the reason."
);
create_exception!(
    lvcal,
    RunError,
    pyo3::exceptions::PyRuntimeError,
    "A valid job that failed while it ran (a simulation that did not converge, workers that went away)."
);

fn job_error(e: impl std::fmt::Display) -> PyErr {
    JobError::new_err(e.to_string())
}

fn run_error(e: impl std::fmt::Display) -> PyErr {
    RunError::new_err(e.to_string())
}

/// Runs the job `job` (JSON text, relative paths from `base_dir`) into `out_dir`, as
/// `coordinator --job` does: returns `result.json`'s text and the summary lines.
#[pyfunction]
#[pyo3(signature = (job, base_dir, out_dir, local = 0, workers = Vec::new(), threads = None, worker_program = None, resume = false, progress = None))]
#[allow(clippy::too_many_arguments)]
fn run_job(
    py: Python<'_>,
    job: &str,
    base_dir: &str,
    out_dir: &str,
    local: usize,
    workers: Vec<String>,
    threads: Option<usize>,
    worker_program: Option<PathBuf>,
    resume: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, Vec<String>)> {
    let parsed = lvcal_coordinator::job::parse_at(job, "job", Path::new(base_dir)).map_err(job_error)?;
    let threads = lvcal_coordinator::dispatch::threads(threads);
    let dispatch = Dispatch {
        local,
        sources: Sources { addresses: workers, ..Default::default() },
        resume,
        worker_program,
        ..Default::default()
    };
    let out = PathBuf::from(out_dir);
    let outcome = py
        .detach(|| -> anyhow::Result<_> {
            let pool = lvcal_coordinator::dispatch::thread_pool(threads)?;
            pool.install(|| with_progress(progress, || lvcal_coordinator::run(&parsed, &out, threads, &dispatch)))
        })
        .map_err(|e| run_error(format!("{e:#}")))?;
    let result = std::fs::read_to_string(out.join("result.json")).map_err(run_error)?;
    Ok((result, outcome.summary))
}

/// Runs `f` with the `lvcal::progress` events sent to `callback` (a Python callable taking a
/// dict), if there is one.
fn with_progress<T>(callback: Option<Py<PyAny>>, f: impl FnOnce() -> T) -> T {
    use tracing_subscriber::layer::SubscriberExt;
    match callback {
        None => f(),
        Some(callback) => {
            let subscriber = tracing_subscriber::registry().with(Callback(callback));
            tracing::subscriber::with_default(subscriber, f)
        }
    }
}

/// A `tracing` layer calling a Python callable with each progress event's fields.
struct Callback(Py<PyAny>);

impl<S: tracing::Subscriber> tracing_subscriber::Layer<S> for Callback {
    fn on_event(&self, event: &tracing::Event<'_>, _: tracing_subscriber::layer::Context<'_, S>) {
        if event.metadata().target() != "lvcal::progress" {
            return;
        }
        let mut fields = Fields(serde_json::Map::new());
        event.record(&mut fields);
        Python::attach(|py| {
            let dict = PyDict::new(py);
            for (k, v) in &fields.0 {
                let set = match v {
                    serde_json::Value::String(s) => dict.set_item(k, s),
                    v if v.is_u64() => dict.set_item(k, v.as_u64()),
                    v => dict.set_item(k, v.as_f64()),
                };
                if let Err(e) = set {
                    e.print(py);
                }
            }
            // A callback that raises is reported, not allowed to stop the job half-written.
            if let Err(e) = self.0.call1(py, (dict,)) {
                e.print(py);
            }
        });
    }
}

/// An event's fields as JSON values.
struct Fields(serde_json::Map<String, serde_json::Value>);

impl tracing::field::Visit for Fields {
    fn record_f64(&mut self, field: &tracing::field::Field, value: f64) {
        self.0.insert(field.name().into(), value.into());
    }
    fn record_u64(&mut self, field: &tracing::field::Field, value: u64) {
        self.0.insert(field.name().into(), value.into());
    }
    fn record_i64(&mut self, field: &tracing::field::Field, value: i64) {
        self.0.insert(field.name().into(), value.into());
    }
    fn record_str(&mut self, field: &tracing::field::Field, value: &str) {
        self.0.insert(field.name().into(), value.into());
    }
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        self.0.insert(field.name().into(), format!("{value:?}").into());
    }
}

/// The model `source` (JSON: a model file's path relative to `base_dir`, or the model inline),
/// read and checked as a job's `ventricle` is.
fn model(source: &str, base_dir: &str) -> PyResult<HeartModel> {
    let value: serde_json::Value = serde_json::from_str(source).map_err(job_error)?;
    let lv: HeartModel = match value {
        serde_json::Value::String(_) => lvcal_coordinator::form::ventricle(value, "model", Path::new(base_dir)),
        inline => lvcal_coordinator::form::typed(inline, "model"),
    }
    .map_err(job_error)?;
    lv.validate().map_err(|e| job_error(format!("model: {e}")))?;
    Ok(lv)
}

/// A model, read and checked (see [`model`]), as the model file's JSON.
#[pyfunction]
fn read_model(source: &str, base_dir: &str) -> PyResult<String> {
    serde_json::to_string(&model(source, base_dir)?).map_err(run_error)
}

/// The model (JSON) with the parameters `values` ({name: value}, each in its own unit, the
/// names of a calibration's `parameters`) set.
#[pyfunction]
fn model_with_parameters(model_json: &str, values: std::collections::BTreeMap<String, f64>) -> PyResult<String> {
    let lv = model(model_json, ".")?;
    let mut ids = Vec::new();
    for name in values.keys() {
        ids.push(HeartParameter::parse(name).map_err(|e| job_error(format!("{name}: {e}")))?);
    }
    let theta: Vec<f64> = values.values().copied().collect();
    let lv = lv.with_parameters(&ids, &theta).map_err(job_error)?;
    serde_json::to_string(&lv).map_err(run_error)
}

/// One beat of the model (JSON) on `threads` threads: the trace's columns, the filling curve,
/// the landmarks, the failure (if the beat stopped early) and its cost, as JSON.
#[pyfunction]
#[pyo3(signature = (model_json, threads = None))]
fn beat(py: Python<'_>, model_json: &str, threads: Option<usize>) -> PyResult<String> {
    let lv = model(model_json, ".")?;
    let par = lvcal_coordinator::cantilever::parallelism(lvcal_coordinator::dispatch::threads(threads));
    let b = py
        .detach(|| -> Result<_, lvcal_core::model::ventricle::VentricleError> {
            let disc = lv.discretise()?;
            Ok(Heart::new(lv.clone(), disc, par)?.beat())
        })
        .map_err(run_error)?;
    let column = |f: &dyn Fn(&lvcal_core::model::cycle::Sample) -> serde_json::Value| -> Vec<serde_json::Value> {
        b.trace.iter().map(f).collect()
    };
    let out = serde_json::json!({
        "time_s": column(&|s| s.time_s.into()),
        "pressure_kPa": column(&|s| s.pressure_kpa.into()),
        "volume_mm3": column(&|s| s.volume_mm3.into()),
        "flow_mm3_per_s": column(&|s| s.flow_mm3_per_s.into()),
        "phase": column(&|s| s.phase.name().into()),
        "filling": b.filling,
        "landmarks": b.landmarks,
        "failure": b.failure,
        "stats": b.stats,
    });
    Ok(out.to_string())
}

/// The quasi-static filling of the model (JSON) through `pressures_kpa` (ascending): the
/// (pressure kPa, volume mm³) points, the unloaded state first, as JSON.
#[pyfunction]
#[pyo3(signature = (model_json, pressures_kpa, threads = None))]
fn filling(py: Python<'_>, model_json: &str, pressures_kpa: Vec<f64>, threads: Option<usize>) -> PyResult<String> {
    let lv = model(model_json, ".")?;
    if let Some((k, p)) =
        pressures_kpa.iter().enumerate().find(|(k, &p)| !p.is_finite() || (*k > 0 && p <= pressures_kpa[k - 1]))
    {
        return Err(job_error(format!("pressures_kpa[{k}]: {p} — finite and strictly ascending")));
    }
    let par = lvcal_coordinator::cantilever::parallelism(lvcal_coordinator::dispatch::threads(threads));
    let curve = py
        .detach(|| -> Result<_, lvcal_core::model::ventricle::VentricleError> {
            let disc = lv.discretise()?;
            Ok(lv.ventricle.filling(disc, &pressures_kpa, par)?.curve)
        })
        .map_err(run_error)?;
    serde_json::to_string(&curve).map_err(run_error)
}

/// A recorded beat read from CSV text (the job files' recording form, units in the header),
/// checked, as JSON; errors name `origin`, the line and the column.
#[pyfunction]
fn read_recording(csv: &str, origin: &str) -> PyResult<String> {
    let r = Recording::from_csv(csv).map_err(|e| job_error(format!("{origin}: {e}")))?;
    serde_json::to_string(&r).map_err(run_error)
}

/// A recording (JSON, as [`read_recording`] gives it) as CSV text.
#[pyfunction]
fn recording_csv(recording_json: &str) -> PyResult<String> {
    let r: Recording = serde_json::from_str(recording_json).map_err(job_error)?;
    Ok(r.to_csv())
}

/// The JSON Schema of a job kind (or of a model file: `model`), as JSON.
#[pyfunction]
fn schema(kind: &str) -> PyResult<String> {
    let s = lvcal_coordinator::job::schema::of(kind).ok_or_else(|| {
        job_error(format!("{kind}: unknown kind; one of {:?}", lvcal_coordinator::job::schema::SCHEMAS))
    })?;
    Ok(s.to_string())
}

/// Runs a worker with the command line `argv` (the `worker` binary's) until it is stopped.
#[pyfunction]
fn worker(py: Python<'_>, argv: Vec<String>) -> PyResult<()> {
    py.detach(|| lvcal_worker::main_from(argv)).map_err(|e| run_error(format!("{e:#}")))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("JobError", m.py().get_type::<JobError>())?;
    m.add("RunError", m.py().get_type::<RunError>())?;
    for f in [
        wrap_pyfunction!(run_job, m)?,
        wrap_pyfunction!(read_model, m)?,
        wrap_pyfunction!(model_with_parameters, m)?,
        wrap_pyfunction!(beat, m)?,
        wrap_pyfunction!(filling, m)?,
        wrap_pyfunction!(read_recording, m)?,
        wrap_pyfunction!(recording_csv, m)?,
        wrap_pyfunction!(schema, m)?,
        wrap_pyfunction!(worker, m)?,
    ] {
        m.add_function(f)?;
    }
    Ok(())
}
