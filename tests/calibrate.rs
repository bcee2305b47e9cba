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
    assert_eq!(r["parameters"][0]["value"], outcome.result["parameters"][0]["value"]);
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
