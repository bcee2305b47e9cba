//! Job files: JSON, one object with a `kind` tag, each kind's form, validation and run in a
//! module of its own (`cantilever`, `calibrate`, `simulate`, `land2015`, `synthesize`,
//! `diagnose`, `import`, `subject`); this module dispatches on the tag. Unknown fields are
//! rejected, and every error names the field (`discretisation.order: ...`) and the reason.

pub mod schema;

use crate::calibrate::job::CalibrateJob;
use crate::cantilever::CantileverJob;
use crate::diagnose::job::DiagnoseJob;
use crate::dispatch::Dispatch;
use crate::form::strict;
use crate::import::job::ImportJob;
use crate::land2015::Land2015Job;
use crate::outcome::{create, Finding, Outcome};
use crate::simulate::SimulateJob;
use crate::subject::job::SubjectJob;
use crate::synthesize::SynthesizeJob;
use std::path::Path;

pub use crate::form::JobError;

/// A job, selected by the file's `kind` field.
#[derive(Debug, Clone)]
pub enum Job {
    /// `"kind": "cantilever"` — the thesis's cantilever (section 7.2): load-stepped tip deflections.
    Cantilever(CantileverJob),
    /// `"kind": "calibrate"` — fit model parameters to data with the projected LM optimiser.
    Calibrate(CalibrateJob),
    /// `"kind": "simulate"` — run an LV model: diastolic filling.
    Simulate(SimulateJob),
    /// `"kind": "land2015"` — Land et al. (2015) benchmark problems 1–3.
    Land2015(Land2015Job),
    /// `"kind": "synthesize"` — a recorded beat generated from true parameters plus noise.
    Synthesize(SynthesizeJob),
    /// `"kind": "diagnose"` — what the calibrated model gets wrong on a recorded beat, the
    /// cause, and the gain of fitting it ([`DiagnoseJob`]).
    Diagnose(DiagnoseJob),
    /// `"kind": "import"` — measured traces to beats: the beat table, one recording per beat,
    /// the loops ([`ImportJob`]).
    Import(ImportJob),
    /// `"kind": "subject"` — a measured recording to a fitted heart and its diagnosis
    /// ([`SubjectJob`]).
    Subject(Box<SubjectJob>),
}

/// The `kind` values a job file may have.
pub const KINDS: [&str; 8] =
    ["cantilever", "calibrate", "simulate", "land2015", "synthesize", "diagnose", "import", "subject"];

/// Reads, parses and validates a job file.
pub fn load(path: &Path) -> Result<Job, JobError> {
    let text = std::fs::read_to_string(path).map_err(|source| JobError::Read {
        what: "job file",
        path: path.display().to_string(),
        source,
    })?;
    parse_at(&text, &path.display().to_string(), path.parent().unwrap_or(Path::new(".")))
}

/// Parses and validates job text; `origin` names it in errors; model paths are relative to
/// the current directory.
pub fn parse(text: &str, origin: &str) -> Result<Job, JobError> {
    parse_at(text, origin, Path::new("."))
}

/// Parses and validates job text whose relative paths start at `dir`.
pub fn parse_at(text: &str, origin: &str, dir: &Path) -> Result<Job, JobError> {
    let schema =
        |field: &str, reason: String| JobError::Schema { path: origin.to_string(), field: field.to_string(), reason };
    let mut value = strict::parse(text).map_err(|e| schema("(top level)", e.to_string()))?;
    let object = value.as_object_mut().ok_or_else(|| schema("(top level)", "a job file is a JSON object".into()))?;
    let kind = match object.remove("kind") {
        Some(serde_json::Value::String(k)) => k,
        Some(other) => return Err(schema("kind", format!("expected a string, got {other}"))),
        None => return Err(schema("kind", format!("missing; one of {KINDS:?}"))),
    };
    Ok(match kind.as_str() {
        "cantilever" => Job::Cantilever(crate::cantilever::parse(value, origin)?),
        "calibrate" => Job::Calibrate(crate::calibrate::job::parse(value, origin, dir)?),
        "diagnose" => Job::Diagnose(crate::diagnose::job::parse(value, origin, dir)?),
        "import" => Job::Import(crate::import::job::parse(value, origin, dir)?),
        "subject" => Job::Subject(Box::new(crate::subject::job::parse(value, origin, dir)?)),
        "land2015" => Job::Land2015(crate::land2015::parse(value, origin)?),
        "synthesize" => Job::Synthesize(crate::synthesize::parse(value, origin, dir)?),
        "simulate" => Job::Simulate(crate::simulate::parse(value, origin, dir)?),
        other => return Err(schema("kind", format!("unknown kind `{other}`; one of {KINDS:?}"))),
    })
}

/// What a job of any kind found, each kind's typed result (a `subject` job's stages read
/// theirs from the kinds' own runs); JSON only when `result.json` is written.
#[derive(Debug, serde::Serialize)]
#[serde(untagged)]
pub enum JobResult {
    Cantilever(crate::cantilever::Solved),
    Calibrate(Box<crate::calibrate::found::Calibration>),
    Simulate(crate::simulate::Simulated),
    Land2015(crate::land2015::Solved),
    Synthesize(crate::synthesize::Synthesized),
    Diagnose(Box<crate::diagnose::Diagnosed>),
    Import(Box<crate::import::ImportReport>),
    Subject(Box<crate::subject::Subject>),
}

impl Finding for JobResult {
    fn failed(&self) -> Option<&str> {
        match self {
            JobResult::Calibrate(c) => c.failed(),
            _ => None,
        }
    }
}

impl JobResult {
    /// The `result.json` value.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("results serialise")
    }
}

/// Runs a validated job and writes `out_dir/result.json` (created first: an unwritable
/// output is an error before any simulation runs). A job that ran but failed (a calibration
/// that could not start, say; `failed` in `result.json`) writes its files, then is an error.
pub fn run(job: &Job, out_dir: &Path, threads: usize, dispatch: &Dispatch) -> anyhow::Result<Outcome<JobResult>> {
    create(out_dir)?;
    let outcome = match job {
        Job::Cantilever(c) => crate::cantilever::run(c, threads)?.map(JobResult::Cantilever),
        Job::Calibrate(c) => {
            crate::calibrate::run(c, out_dir, threads, dispatch)?.map(|r| JobResult::Calibrate(Box::new(r)))
        }
        Job::Simulate(s) => crate::simulate::run(s, threads)?.map(JobResult::Simulate),
        Job::Land2015(l) => crate::land2015::run(l, threads)?.map(JobResult::Land2015),
        Job::Synthesize(s) => crate::synthesize::run(s, threads)?.map(JobResult::Synthesize),
        Job::Diagnose(d) => {
            crate::diagnose::run(d, out_dir, threads, dispatch)?.map(|r| JobResult::Diagnose(Box::new(r)))
        }
        Job::Import(i) => crate::import::run(i)?.map(|r| JobResult::Import(Box::new(r))),
        Job::Subject(s) => crate::subject::run(s, out_dir, threads, dispatch)?.map(|r| JobResult::Subject(Box::new(r))),
    };
    outcome.write(out_dir)?;
    Ok(outcome)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::job::CalibrationModel;

    const GOOD: &str = r#"{"kind": "cantilever", "beam": {"size_m": [10, 1, 1], "youngs_modulus_pa": 2100,
        "poisson_ratio": 0.3, "tractions_pa": [0.25, 0.5]}}"#;

    fn err(text: &str) -> String {
        parse(text, "job.json").unwrap_err().to_string()
    }

    #[test]
    fn accepts_a_minimal_cantilever() {
        let Job::Cantilever(c) = parse(GOOD, "job.json").unwrap() else { panic!("a cantilever job") };
        assert_eq!(c.beam.discretisation.particles, [21, 3, 3]);
    }

    #[test]
    fn errors_name_the_field_and_reason() {
        let e = err(&GOOD.replace("0.3", "0.7"));
        assert!(e.contains("beam.poisson_ratio") && e.contains("0.7"), "{e}");
        let e = err(&GOOD.replace("[0.25, 0.5]", "[0.5, 0.25]"));
        assert!(e.contains("tractions_pa") && e.contains("ascending"), "{e}");
        let e = err(&GOOD.replace("\"poisson_ratio\"", "\"poisson\""));
        assert!(e.contains("poisson"), "{e}");
        let e = err(&GOOD.replace("]}}", r#"], "discretisation": {"order": "two"}}}"#));
        assert!(e.contains("beam.discretisation.order"), "{e}");
        let e = err(&GOOD.replace("]}}", r#"], "discretisation": {"support": 0.5}}}"#));
        assert!(e.contains("discretisation") && e.contains("support"), "{e}");
        let e = err(&GOOD.replace("cantilever", "bridge"));
        assert!(e.contains("bridge"), "{e}");
    }

    #[test]
    fn calibration_errors_name_the_field() {
        let job = |params: &str, data: &str| {
            format!(
                r#"{{"kind": "calibrate", "beam": {{"size_m": [10, 1, 1], "youngs_modulus_pa": 2100,
                "poisson_ratio": 0.3, "tractions_pa": [0.25, 0.5]}}, "parameters": [{params}], "data": {{"tip_deflection_m": {data}}}}}"#
            )
        };
        let ok = r#"{"name": "poisson_ratio", "start": 0.2, "lower": 0.1, "upper": 0.4}"#;
        assert!(parse(&job(ok, "[0.4, 0.9]"), "j").is_ok());
        let e = err(&job(&ok.replace("poisson_ratio", "density"), "[0.4, 0.9]"));
        assert!(e.contains("parameters[0].name") && e.contains("density"), "{e}");
        let e = err(&job(&ok.replace("0.2", "0.5"), "[0.4, 0.9]"));
        assert!(e.contains("parameters[0].start"), "{e}");
        let e = err(&job(ok, "[0.4]"));
        assert!(e.contains("data.tip_deflection_m"), "{e}");
        let e = err(&job(ok, "[0.4, 0.9]").replace("}}", r#"}, "optimiser": {"mu0": -1}}"#));
        assert!(e.contains("optimiser") && e.contains("mu0"), "{e}");
    }

    #[test]
    fn ventricle_calibration_is_checked_against_its_own_parameters_and_data() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
        let text = std::fs::read_to_string(root.join("passive-calibrate.json")).unwrap();
        let Job::Calibrate(c) = parse_at(&text, "p.json", &root).unwrap() else { panic!("a calibration") };
        assert!(matches!(c.model, CalibrationModel::Ventricle(_)));
        let e = parse_at(&text.replace(r#""name": "a_comp""#, r#""name": "youngs_modulus_pa""#), "p.json", &root)
            .unwrap_err();
        assert!(e.to_string().contains("parameters[1].name"), "{e}");
        let e = parse_at(&text.replace(r#""filling""#, r#""tip_deflection_m""#), "p.json", &root).unwrap_err();
        assert!(e.to_string().contains("data"), "{e}");
        let e = parse_at(&text.replace("lv-coarse.json", "missing.json"), "p.json", &root).unwrap_err();
        assert!(e.to_string().contains("missing.json"), "{e}");
    }

    /// A bound the model refuses is named before any simulation: m's lower bound where Guccione's
    /// t_r = m l0 + b is not positive.
    #[test]
    fn a_bound_the_model_refuses_is_named() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
        let mut job: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(root.join("systolic.json")).unwrap()).unwrap();
        let k = job["parameters"].as_array().unwrap().iter().position(|p| p["name"] == "m_s_per_um").unwrap();
        job["parameters"][k]["lower"] = serde_json::json!(1.0);
        let e = parse_at(&job.to_string(), "s.json", &root).unwrap_err().to_string();
        assert!(e.contains(&format!("parameters[{k}].lower")) && e.contains("m > 1.8987"), "{e}");
    }

    /// Inputs a hostile or careless user gave (issue 18): a key given twice, a negative Newton
    /// tolerance, a fibre angle of 1e300°, descending bulk moduli — each an error naming it.
    #[test]
    fn duplicate_keys_and_out_of_range_settings_are_named() {
        let e = err(&GOOD.replace("\"poisson_ratio\": 0.3", "\"poisson_ratio\": 0.3, \"poisson_ratio\": 0.2"));
        assert!(e.contains("poisson_ratio") && e.contains("twice"), "{e}");
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
        let model: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(root.join("lv-coarse.json")).unwrap()).unwrap();
        let simulate = |edit: &dyn Fn(&mut serde_json::Value)| {
            let mut m = model.clone();
            edit(&mut m);
            let job =
                serde_json::json!({"kind": "simulate", "model": m, "filling": {"end_diastolic_pressure_kpa": 1.0}});
            err(&job.to_string())
        };
        let e = simulate(&|m| m["newton"] = serde_json::json!({"rtol": -1.0}));
        assert!(e.contains("newton.rtol") && e.contains("-1"), "{e}");
        let e =
            simulate(&|m| m["fibres"] = serde_json::json!({"kind": "linear_helix", "endo_deg": 1e300, "epi_deg": -60}));
        assert!(e.contains("fibres.endo_deg"), "{e}");
        let e = err(&GOOD.replace("]}}", r#"], "discretisation": {"particles": [1000, 1000, 1000]}}}"#));
        assert!(e.contains("discretisation") && e.contains("particles") && e.contains("more than"), "{e}");
        let e = err(&GOOD.replace("]}}", r#"], "newton": {"rtol": -1}}}"#));
        assert!(e.contains("beam.newton") && e.contains("rtol = -1"), "{e}");
        let synth = serde_json::json!({"kind": "synthesize", "model": model, "truth": {"t_max_kpa": 100.0},
            "interval_s": 1e-300, "noise": {"pressure_kPa": 0.1, "volume_mm3": 100.0, "seed": 1}});
        let e = err(&synth.to_string());
        assert!(e.contains("interval_s") && e.contains("samples"), "{e}");
        let land = r#"{"kind": "land2015", "problem": 1, "discretisation": {"particles": [5, 3, 3]}, "bulk_kpa": [1000, 100]}"#;
        let e = err(land);
        assert!(e.contains("bulk_kpa") && e.contains("increase"), "{e}");
    }

    #[test]
    fn simulate_parameters_replace_the_model_values_and_unknown_ones_are_named() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
        let text = std::fs::read_to_string(root.join("lv-beat-thesis.json")).unwrap();
        let Job::Simulate(s) = parse_at(&text, "t.json", &root).unwrap() else { panic!("a simulation") };
        assert_eq!(
            s.model.contraction.law,
            lvcal_core::model::active::ActiveLaw::Guccione(lvcal_core::model::active::Guccione::TABLE_7_11)
        );
        assert_eq!(
            s.model.afterload,
            lvcal_core::model::afterload::Afterload::Windkessel(lvcal_core::model::windkessel::Windkessel::TABLE_7_12)
        );
        let e = parse_at(&text.replace("t_max_kpa", "heart_rate"), "t.json", &root).unwrap_err().to_string();
        assert!(e.contains("parameters") && e.contains("heart_rate"), "{e}");
        let e = parse_at(&text.replace("136.9", "-1"), "t.json", &root).unwrap_err().to_string();
        assert!(e.contains("parameters") && e.contains("t_max_kpa"), "{e}");
    }
}
