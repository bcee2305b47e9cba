//! Systolic calibration against generated recordings (issue 7), through the job files a user
//! writes: a `synthesize` job makes the recording from documented true parameters (plus noise),
//! a `calibrate` job fits θ = [T_max, B, m, C, R, R0] (7.16) to it. A coarse 50-particle LV
//! keeps each beat near 0.3 s.

use lvcal_coordinator::job;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// True parameters: the thesis's final values (Tables 7.8 / 7.11–7.12).
const TRUTH: [(&str, f64); 6] = [
    ("t_max_kpa", 136.9),
    ("b_per_um", 2.48),
    ("m_s_per_um", 2.047),
    ("compliance_mm3_per_kpa", 4476.2),
    ("resistance_kpa_s_per_mm3", 8.13e-5),
    ("characteristic_resistance_kpa_s_per_mm3", 6.43e-6),
];

/// Bounds (7.25–7.26), in our units; m's lower bound raised from 1.0 to 1.95 s/µm so that
/// t_r = m l + b stays positive down to l0 with the default b = −3 s (DESIGN §5).
const BOUNDS: [(f64, f64); 6] =
    [(100.0, 200.0), (1.0, 4.75), (1.95, 3.0), (1000.0, 4500.0), (1e-5, 1e-4), (1e-6, 9e-6)];

/// Table 7.7's start (m = 1.5 s/µm lies below the raised bound: 2.2 instead).
const TABLE_7_7: [f64; 6] = [135.7, 2.8, 2.2, 3000.0, 3.0e-5, 1.5e-6];

fn cycle() -> Value {
    json!({"step_control": {"geometric": {"growth": 1.25}}, "initial_step_s": 0.001, "max_step_s": 0.01})
}

/// Writes the coarse model and a recording of its beat at the truth; returns the CSV path.
fn recording(dir: &Path, noise: (f64, f64, u64), duration_s: Option<f64>) -> PathBuf {
    let lv = lvcal_core::model::heart::HeartModel::thesis([2, 6, 4]);
    std::fs::write(dir.join("lv.json"), serde_json::to_string(&lv).unwrap()).unwrap();
    let truth: serde_json::Map<String, Value> = TRUTH.iter().map(|(n, v)| (n.to_string(), json!(v))).collect();
    let mut syn = json!({
        "kind": "synthesize", "model": "lv.json", "cycle": cycle(), "truth": truth, "interval_s": 0.005,
        "noise": {"pressure_kPa": noise.0, "volume_mm3": noise.1, "seed": noise.2},
    });
    if let Some(d) = duration_s {
        syn["duration_s"] = json!(d);
    }
    let path = dir.join("synthesize.json");
    std::fs::write(&path, syn.to_string()).unwrap();
    let out = dir.join("data");
    lvcal_coordinator::run(&job::load(&path).unwrap(), &out, 1, &Default::default()).unwrap();
    out.join("recording.csv")
}

/// Volume noise larger than the volume would write negative volumes the recording reader
/// refuses: the synthesis is an error naming `noise.volume_mm3`, and writes no recording.
#[test]
fn noise_that_makes_a_volume_negative_is_refused() {
    let dir = lvcal::scratch("synthesize-negative");
    recording(&dir, (0.0, 0.0, 1), Some(0.05));
    let path = dir.join("synthesize.json");
    let mut syn = lvcal::read_json(&path);
    syn["noise"]["volume_mm3"] = json!(1e7);
    std::fs::write(&path, syn.to_string()).unwrap();
    let job = job::load(&path).unwrap();
    let out = dir.join("noisy");
    let e = lvcal_coordinator::run(&job, &out, 1, &Default::default()).unwrap_err().to_string();
    assert!(e.contains("noise.volume_mm3") && e.contains("> 0"), "{e}");
    assert!(!out.join("recording.csv").exists());
}

/// Calibrates from `start`, comparing `compare`; returns result.json and the summary.
fn calibrate(dir: &Path, name: &str, rec: &Path, start: [f64; 6], compare: &str) -> (Value, Vec<String>) {
    let parameters: Vec<Value> = (0..6)
        .map(|i| json!({"name": TRUTH[i].0, "start": start[i], "lower": BOUNDS[i].0, "upper": BOUNDS[i].1}))
        .collect();
    let cal = json!({
        "kind": "calibrate", "ventricle": "lv.json", "cycle": cycle(), "parameters": parameters,
        "data": {"recording": rec.to_str().unwrap(), "compare": compare},
        "optimiser": {"evaluation_precision": 1e-8},
    });
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, cal.to_string()).unwrap();
    let out = lvcal_coordinator::run(&job::load(&path).unwrap(), &dir.join(name), 1, &Default::default()).unwrap();
    (out.result.to_json(), out.summary)
}

/// Every parameter 30 % above (or below) the truth, projected onto the box.
fn off(factor: f64) -> [f64; 6] {
    std::array::from_fn(|i| (TRUTH[i].1 * factor).clamp(BOUNDS[i].0, BOUNDS[i].1))
}

/// (value, standard error) of each fitted parameter.
fn fitted(result: &Value) -> Vec<(f64, f64)> {
    let p = result["parameters"].as_array().unwrap();
    p.iter().map(|q| (q["value"].as_f64().unwrap(), q["std_error"].as_f64().unwrap_or(f64::NAN))).collect()
}

/// Largest relative error against the truth.
fn worst_error(result: &Value) -> f64 {
    fitted(result).iter().zip(TRUTH).map(|((v, _), (_, t))| ((v - t) / t).abs()).fold(0.0, f64::max)
}

fn recovers_without_noise(name: &str, start: [f64; 6]) {
    let dir = lvcal::scratch(name);
    let rec = recording(&dir, (0.0, 0.0, 1), None);
    let (result, summary) = calibrate(&dir, "fit", &rec, start, "series");
    let worst = worst_error(&result);
    assert!(worst < 0.01, "worst relative error {worst:.2e}\n{}", summary.join("\n"));
    assert!(result["converged"].as_bool().unwrap(), "{}", result["stop_reason"]);
}

#[test]
fn the_series_recovers_the_truth_from_table_7_7() {
    recovers_without_noise("systolic-table77", TABLE_7_7);
}

#[test]
fn the_series_recovers_the_truth_from_30_percent_above() {
    recovers_without_noise("systolic-above", off(1.3));
}

#[test]
fn the_series_recovers_the_truth_from_30_percent_below() {
    recovers_without_noise("systolic-below", off(0.7));
}

#[test]
fn with_noise_the_truth_lies_within_two_standard_errors() {
    let dir = lvcal::scratch("systolic-noise");
    // Noise about 0.4 % of each quantity's range, so the pooled residual variance fits both.
    let rec = recording(&dir, (0.1, 400.0, 7), None);
    let (result, summary) = calibrate(&dir, "fit", &rec, TABLE_7_7, "series");
    let text = summary.join("\n");
    for ((v, se), (name, t)) in fitted(&result).into_iter().zip(TRUTH) {
        assert!(se.is_finite() && se > 0.0, "{name}: standard error {se}\n{text}");
        assert!((v - t).abs() <= 2.0 * se, "{name}: {v} vs truth {t}, more than 2 × {se}\n{text}");
    }
    assert!(text.contains("±"), "{text}");
    assert!(Path::new(&dir.join("fit/fit-pv.svg")).exists() && dir.join("fit/fit.csv").exists());
}

/// The landmark objective (7.18–7.19) from `starts`: each fit ends with a stop reason, three
/// landmarks and no standard errors (six data, six parameters); the starts that fail to recover
/// the truth to 1 % are counted (the thesis's fragility: a finding, not an assertion).
fn landmark_fits(dir_name: &str, starts: &[(&str, [f64; 6])]) {
    let dir = lvcal::scratch(dir_name);
    let rec = recording(&dir, (0.0, 0.0, 1), None);
    let mut failed = Vec::new();
    for (name, start) in starts {
        let (result, summary) = calibrate(&dir, name, &rec, *start, "landmarks");
        assert!(result["stop_reason"].is_string(), "{name}: {}", summary.join("\n"));
        assert_eq!(result["fit"]["landmarks"].as_array().map(Vec::len), Some(3), "{name}");
        // Six data, six parameters: no residual degrees of freedom, so no standard errors.
        assert!(fitted(&result).iter().all(|(_, se)| se.is_nan()), "{name}");
        let worst = worst_error(&result);
        println!("landmarks from {name}: worst relative error {worst:.3e}, {}", result["stop_reason"]);
        if worst >= 0.01 {
            failed.push(name);
        }
    }
    println!(
        "landmark objective: {} of {} starts failed to recover the truth to 1 %: {failed:?}",
        failed.len(),
        starts.len()
    );
}

/// CI's: Table 7.7's start.
#[test]
fn the_landmark_objective_is_run_and_its_fit_has_no_standard_errors() {
    landmark_fits("systolic-landmarks", &[("table77", TABLE_7_7)]);
}

#[test]
#[ignore = "bench: cargo test --release --test systolic -- --ignored (docs/verification.md)"]
fn the_landmark_objective_is_run_from_the_same_starts_and_its_failures_counted() {
    landmark_fits("systolic-landmarks-all", &[("table77", TABLE_7_7), ("above", off(1.3)), ("below", off(0.7))]);
}

#[test]
fn data_that_end_before_relaxation_leave_m_undetermined() {
    let dir = lvcal::scratch("systolic-identifiability");
    // Samples to 60 ms: until t0 = 100 ms the relaxation time t_r = m l + b plays no part (the
    // step after the last sample, which the sampling interpolates towards, ends before t0).
    // With data through ejection m is determined (the relaxation starts at t0, mid-ejection).
    let rec = recording(&dir, (0.1, 400.0, 7), Some(0.06));
    let (result, summary) = calibrate(&dir, "fit", &rec, TABLE_7_7, "series");
    let unidentifiable = result["unidentifiable"].to_string();
    assert!(unidentifiable.contains("m_s_per_um"), "{unidentifiable}\n{}", summary.join("\n"));
    let line = summary.iter().find(|l| l.contains("not identifiable")).expect("a not-identifiable line");
    assert!(line.contains("m_s_per_um"), "{line}");
}
