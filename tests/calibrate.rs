//! End to end: the shipped cantilever calibration job fits the thesis's tip deflections
//! (0.455, 0.907, 1.350, 1.779 m) and reports parameters with uncertainty in `result.json`.

use lvcal::{root, scratch};
use lvcal_coordinator::job;

#[test]
fn thesis_cantilever_data_are_fitted_and_reported() {
    let job = job::load(&root().join("examples/cantilever-calibrate.json")).unwrap();
    let out = scratch("calibrate");
    let outcome = lvcal_coordinator::run(&job, &out, 2, &Default::default()).unwrap();
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(r["parameters"][0]["value"], outcome.result.to_json()["parameters"][0]["value"]);
    let params = r["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 2);
    for p in params {
        for field in ["name", "value", "std_error", "lower", "upper", "at_bound"] {
            assert!(p.get(field).is_some(), "parameter lacks {field}: {p}");
        }
        let (v, lo, hi) = (p["value"].as_f64().unwrap(), p["lower"].as_f64().unwrap(), p["upper"].as_f64().unwrap());
        assert!(lo <= v && v <= hi);
    }
    assert!(r["converged"].as_bool().unwrap(), "{}", r["stop_reason"]);
    for (file, start) in [("fit.csv", "traction_pa,data_m,model_m"), ("fit.svg", "<svg"), ("history.svg", "<svg")] {
        let text = std::fs::read_to_string(out.join(file)).unwrap();
        assert!(text.starts_with(start), "{file}");
    }
    let log = std::fs::read_to_string(out.join("evaluations.jsonl")).unwrap();
    // The first line names the objective; one line per distinct evaluation follows.
    assert!(log.starts_with("{\"objective_hash\":"), "{log}");
    let logged = log.lines().count() as u64 - 1;
    assert!(logged > 0 && logged <= r["evaluations"].as_u64().unwrap(), "each distinct evaluation is logged once");
    assert!(r["iterations"].as_u64().unwrap() > 0 && r["evaluations"].as_u64().unwrap() > 0);
    assert!(r["cost"].as_f64().unwrap() < 0.01 * r["initial_cost"].as_f64().unwrap());
    // The fitted beam reproduces the thesis's deflections to within 1 %.
    for f in r["fit"].as_array().unwrap() {
        let (d, m) = (f["data_m"].as_f64().unwrap(), f["model_m"].as_f64().unwrap());
        assert!(((m - d) / d).abs() < 0.01, "{f}");
    }
    // Our converged beam is more flexible than the thesis's, so the fit stiffens it: E rises
    // above 2100 Pa and ν, which barely moves the tip, goes to its bound and is reported so.
    assert!(params[0]["value"].as_f64().unwrap() > 2100.0);
    assert!(params[1]["at_bound"].as_bool().unwrap());
}

/// A calibration that cannot run — data whose relative weights are infinite (a deflection of
/// 1e-300 m) or all underflow to zero (volumes of 1e300 mm³), or a model that fails at the
/// start — writes its `result.json` with `failed` (and why) and is an error (the coordinator
/// exits non-zero), not a converged fit of cost 0.
#[test]
fn a_calibration_that_cannot_run_is_an_error_with_its_result_written() {
    let dir = scratch("calibrate-cannot-run");
    let mut beam = lvcal::read_json(&root().join("examples/cantilever-calibrate.json"));
    beam["data"]["tip_deflection_m"][0] = serde_json::json!(1e-300);
    let mut passive = lvcal::read_json(&lvcal::passive_job(&dir));
    for p in passive["data"]["filling"].as_array_mut().unwrap() {
        p["volume_mm3"] = serde_json::json!(1e300);
    }
    // A model that fails at the start says why (here: Newton allowed one iteration).
    let mut newton = lvcal::read_json(&lvcal::passive_job(&dir));
    newton["ventricle"]["newton"] = serde_json::json!({"max_iterations": 1});
    let cases = [
        ("beam", beam, "weights[0] = inf"),
        ("passive", passive, "every weight is 0"),
        ("newton", newton, "start point: Newton did not converge"),
    ];
    for (name, mut j, why) in cases {
        if name == "beam" {
            j["beam"]["discretisation"]["particles"] = serde_json::json!([11, 3, 3]);
        }
        let path = dir.join(format!("{name}.json"));
        std::fs::write(&path, j.to_string()).unwrap();
        let out = dir.join(name);
        let err = lvcal_coordinator::run(&job::load(&path).unwrap(), &out, 1, &Default::default()).unwrap_err();
        let ran = if name == "newton" { "evaluation failed" } else { "did not run" };
        assert!(err.to_string().contains(ran) && err.to_string().contains(why), "{name}: {err}");
        let r = lvcal::read_json(&out.join("result.json"));
        assert!(r["failed"].as_str().unwrap().contains(why), "{r}");
    }
}

/// `coordinator … | head`: a reader that has gone away when the summary is printed is not a
/// failure (the results are written); the coordinator used to panic on the broken pipe.
#[test]
fn a_closed_stdout_after_the_results_are_written_is_not_a_failure() {
    let dir = scratch("calibrate-closed-stdout");
    let mut beam = lvcal::read_json(&root().join("examples/cantilever-calibrate.json"));
    beam["beam"]["discretisation"]["particles"] = serde_json::json!([11, 3, 3]);
    let job = dir.join("beam.json");
    std::fs::write(&job, beam.to_string()).unwrap();
    let coordinator = std::env::current_exe().unwrap().parent().unwrap().parent().unwrap().join("coordinator");
    let out = dir.join("out");
    let mut child = std::process::Command::new(coordinator)
        .args(["--job", job.to_str().unwrap(), "--out", out.to_str().unwrap(), "--local", "0"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert!(done.status.success() && !stderr.contains("panicked"), "{:?}: {stderr}", done.status);
    assert!(out.join("result.json").exists());
}
