//! The `coordinator` binary: a bad job file is a clear error naming the field, exit code 2.

use std::process::Command;

fn run_with(job: &str, name: &str) -> (i32, String) {
    let dir = std::env::temp_dir().join(format!("lvcal-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("job.json");
    std::fs::write(&path, job).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_coordinator"))
        .args(["--job", path.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()])
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout),
    )
}

#[test]
fn bad_field_is_named_and_exit_code_is_2() {
    let (code, text) = run_with(
        r#"{"kind": "cantilever", "beam": {"size_m": [10, -1, 1], "youngs_modulus_pa": 2100, "poisson_ratio": 0.3, "tractions_pa": [1]}}"#,
        "size",
    );
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("size_m") && text.contains("positive"), "{text}");
}

#[test]
fn missing_file_is_an_error_not_a_panic() {
    let out =
        Command::new(env!("CARGO_BIN_EXE_coordinator")).args(["--job", "/nonexistent/job.json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read job file"));
}

#[test]
fn small_job_writes_result_json() {
    let (code, text) = run_with(
        r#"{"kind": "cantilever", "beam": {"size_m": [4, 1, 1], "youngs_modulus_pa": 2100, "poisson_ratio": 0.3, "tractions_pa": [0.5, 1.0],
            "discretisation": {"particles": [9, 3, 3]}}}"#,
        "ok",
    );
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("wrote") && text.contains("result.json"), "{text}");
}

#[test]
fn every_shipped_example_job_parses() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
    let mut jobs = 0;
    for entry in std::fs::read_dir(&dir).unwrap().flatten() {
        let path = entry.path();
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        let value: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        // Job files have a top-level `kind`; model files (lv-coarse.json, …) do not.
        if path.extension().is_some_and(|e| e == "json") && value.get("kind").is_some() {
            match lvcal_coordinator::job::load(&path) {
                Ok(_) => jobs += 1,
                // The measured-data examples read ../shared, which a clone elsewhere lacks.
                Err(lvcal_coordinator::job::JobError::Read { what: "trace file", path: data, .. })
                    if !std::path::Path::new(&data).exists() =>
                {
                    eprintln!("SKIPPED {}: its measured data are absent ({data})", path.display())
                }
                Err(e) => panic!("{}: {e}", path.display()),
            }
        }
    }
    assert!(jobs >= 10, "{jobs} example jobs");
}

#[test]
fn shipped_schemas_are_the_generated_ones() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/schema");
    for kind in lvcal_coordinator::job::schema::SCHEMAS {
        let path = dir.join(format!("{kind}.schema.json"));
        let shipped = std::fs::read_to_string(&path).unwrap_or_default();
        let generated =
            serde_json::to_string_pretty(&lvcal_coordinator::job::schema::of(kind).unwrap()).unwrap() + "\n";
        assert!(
            shipped == generated,
            "{} differs from `coordinator --schema {kind}`: run bench/schemas.sh",
            path.display()
        );
    }
    let on_disk = std::fs::read_dir(&dir).unwrap().count();
    assert_eq!(on_disk, lvcal_coordinator::job::schema::SCHEMAS.len(), "a schema in docs/schema/ for no kind");
}

#[test]
fn schema_of_a_job_kind_is_printed_and_an_unknown_kind_named() {
    let run = |kind: &str| Command::new(env!("CARGO_BIN_EXE_coordinator")).args(["--schema", kind]).output().unwrap();
    let out = run("calibrate");
    assert_eq!(out.status.code(), Some(0));
    let schema: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(schema["properties"]["kind"]["const"], "calibrate");
    assert_eq!(schema["additionalProperties"], false, "unknown fields are refused, as the reader refuses them");
    let fields: Vec<&str> = schema["properties"].as_object().unwrap().keys().map(String::as_str).collect();
    for f in ["ventricle", "parameters", "data", "optimiser"] {
        assert!(fields.contains(&f), "{f} in {fields:?}");
    }
    let out = run("calibrat");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown kind"), "{out:?}");
}
