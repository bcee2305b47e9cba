//! The `diagnose` job through the job files a user writes: a `synthesize` job hides an effect
//! in a recording (and makes a held-out beat at another preload), the `diagnose` job names it —
//! bit-identically in-process and on two local workers — and bad input is a clear error naming
//! the field. A coarse 50-particle LV keeps each beat near 0.3 s.

use lvcal::{read_json, scratch};
use lvcal_coordinator::job;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn cycle() -> Value {
    json!({"step_control": {"geometric": {"growth": 1.25}}, "initial_step_s": 0.001, "max_step_s": 0.01})
}

/// The coarse LV with Tables 7.11–7.12 (its beat ends with them), written into `dir`.
fn model(dir: &Path) {
    let mut lv = lvcal_core::model::heart::HeartModel::thesis([2, 6, 4]);
    lv.contraction.law =
        lvcal_core::model::active::ActiveLaw::Guccione(lvcal_core::model::active::Guccione::TABLE_7_11);
    lv.afterload =
        lvcal_core::model::afterload::Afterload::Windkessel(lvcal_core::model::windkessel::Windkessel::TABLE_7_12);
    std::fs::write(dir.join("lv.json"), serde_json::to_string(&lv).unwrap()).unwrap();
}

/// A recording of the model's beat with `effects`, at end-diastolic pressure `edp`.
fn synthesize(dir: &Path, name: &str, effects: Value, edp: f64, seed: u64) -> PathBuf {
    let mut c = cycle();
    c["end_diastolic_pressure_kpa"] = json!(edp);
    let syn = json!({
        "kind": "synthesize", "model": "lv.json", "cycle": c, "truth": {}, "effects": effects, "interval_s": 0.008,
        "noise": {"pressure_kPa": 0.05, "volume_mm3": 150.0, "seed": seed},
    });
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, syn.to_string()).unwrap();
    let out = dir.join(name);
    lvcal_coordinator::run(&job::load(&path).unwrap(), &out, 1, &Default::default()).unwrap();
    out.join("recording.csv")
}

/// The diagnose job's JSON: T_max, C and R fitted from 3 % off the truth.
fn diagnose_job(rec: &Path, heldout: &Path) -> Value {
    let parameters: Vec<Value> =
        [("t_max_kpa", 136.9), ("compliance_mm3_per_kpa", 4476.2), ("resistance_kpa_s_per_mm3", 8.13e-5)]
            .iter()
            .map(|(n, v)| json!({"name": n, "start": 1.03 * v, "lower": 0.5 * v, "upper": 2.0 * v}))
            .collect();
    json!({
        "kind": "diagnose", "ventricle": "lv.json", "cycle": cycle(), "parameters": parameters,
        "data": {"recording": rec.to_str().unwrap()},
        "optimiser": {"evaluation_precision": 1e-8, "eps_reduction": 1e-6, "trial_batch": 2},
        "heldout": [
            {"recording": heldout.to_str().unwrap(), "cycle": {"end_diastolic_pressure_kpa": 0.8}},
            // A held-out beat whose valve never opens: a failed prediction, not a failed diagnosis.
            {"recording": heldout.to_str().unwrap(), "cycle": {"aortic_opening_kpa": 500.0}},
        ],
    })
}

fn run(dir: &Path, name: &str, job: &Value, dispatch: &lvcal_coordinator::Dispatch) -> Value {
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, job.to_string()).unwrap();
    let out = dir.join(name);
    lvcal_coordinator::run(&job::load(&path).unwrap(), &out, 1, dispatch).unwrap();
    for f in [
        "report.md",
        "residuals.svg",
        "fit-pressure.svg",
        "fit-volume.svg",
        "fit-pv.svg",
        "candidates.svg",
        "result.json",
    ] {
        assert!(out.join(f).exists(), "{f} written");
    }
    read_json(&out.join("diagnosis.json"))
}

/// A volume offset hidden at a size drawn from a seeded generator (in [1.5, 4] ml) is named,
/// sized within two standard errors and gains on the held-out beat; the same diagnosis on two
/// local workers is bit-identical.
#[test]
fn a_hidden_offset_is_named_the_same_in_process_and_on_two_workers() {
    let dir = scratch("diagnose-job");
    model(&dir);
    let size = 1500.0
        + 2500.0
            * ((2026u64.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407) >> 11) as f64
                / (1u64 << 53) as f64);
    let rec = synthesize(&dir, "beat", json!({"volume_offset_mm3": size}), 1.0, 7);
    let heldout = synthesize(&dir, "heldout", json!({"volume_offset_mm3": size}), 0.8, 8);
    let job = diagnose_job(&rec, &heldout);
    let d = run(&dir, "in-process", &job, &Default::default());
    assert_eq!(d["verdict"], "explained", "{d:#}");
    // Every simulation is counted in its step, the baseline's first.
    let steps = d["simulations_by_step"].as_array().unwrap();
    assert_eq!(steps[0]["step"], "baseline fit");
    assert_eq!(
        steps.iter().map(|s| s["simulations"].as_u64().unwrap()).sum::<u64>(),
        d["simulations"].as_u64().unwrap()
    );
    assert_eq!(d["cause"], "volume_offset");
    let best = &d["candidates"][0];
    let psi = &best["parameters"][0];
    let (v, se) = (psi["value"].as_f64().unwrap(), psi["std_error"].as_f64().unwrap());
    eprintln!("SIZE volume_offset: truth {size:.1} fitted {v:.1} ± {se:.1}");
    assert!((v - size).abs() <= 2.0 * se, "{v} ± {se} vs {size}");
    // The named fit's θ̂ is recorded beside its ψ: with the offset freed, θ goes back to the
    // values the recording was made with (the diagnose job's truth), each within three of its
    // standard errors.
    let theta = best["theta"].as_array().unwrap();
    let names: Vec<&str> =
        d["baseline"]["parameters"].as_array().unwrap().iter().map(|p| p["name"].as_str().unwrap()).collect();
    assert_eq!(theta.iter().map(|t| t["name"].as_str().unwrap()).collect::<Vec<_>>(), names);
    for (t, truth) in theta.iter().zip([136.9, 4476.2, 8.13e-5]) {
        let (v, se) = (t["value"].as_f64().unwrap(), t["std_error"].as_f64().unwrap());
        eprintln!("THETA {}: truth {truth:.4e} fitted {v:.4e} ± {se:.1e}", t["name"]);
        assert!((v - truth).abs() <= 3.0 * se, "{}: {v} ± {se} vs {truth}", t["name"]);
    }
    // Out of sample: the fitted offset predicts the other preload's volumes better.
    let before = d["baseline"]["heldout_rms"][0]["volume_mm3"].as_f64().unwrap();
    let after = best["heldout_rms"][0]["volume_mm3"].as_f64().unwrap();
    assert!(after < 0.5 * before, "held-out volume RMS {before} → {after}");
    let failed = d["baseline"]["heldout_rms"][1]["failed"].as_str().unwrap_or_default();
    assert!(failed.contains("valve") || failed.contains("open"), "{:#}", d["baseline"]["heldout_rms"]);
    // The report names each held-out beat by its recording.
    let report = std::fs::read_to_string(dir.join("in-process/report.md")).unwrap();
    let label = format!("| {} | failed: ", heldout.display());
    assert!(report.contains(&label), "{report}");
    assert!(report.contains("θ̂ of each fit (± se)") && report.contains("| `volume_offset` |"), "{report}");
    let workers = run(&dir, "two-workers", &job, &lvcal_coordinator::Dispatch { local: 2, ..Default::default() });
    assert_eq!(workers, d, "bit-identical on two workers");
    resume_loses_nothing(&dir, &job, &d);
}

/// A diagnosis cut off (here: the longest evaluation log cut to half) and resumed gives the same
/// diagnosis, redoing only the simulations the log lost.
fn resume_loses_nothing(dir: &Path, job: &Value, d: &Value) {
    let logs = dir.join("in-process").join("evaluations");
    let lines = |p: &Path| std::fs::read_to_string(p).unwrap().lines().count();
    let mut files: Vec<(usize, PathBuf)> =
        std::fs::read_dir(&logs).unwrap().map(|e| e.unwrap().path()).map(|p| (lines(&p), p)).collect();
    files.sort();
    let (n, longest) = files.last().cloned().expect("logs written");
    assert!(files.len() >= 2 && n > 10, "one log per objective: {files:?}");
    let text = std::fs::read_to_string(&longest).unwrap();
    let half: Vec<&str> = text.lines().take(n / 2).collect();
    std::fs::write(&longest, half.join("\n") + "\n").unwrap();
    let resumed = run(dir, "in-process", job, &lvcal_coordinator::Dispatch { resume: true, ..Default::default() });
    assert_eq!(&resumed, d, "a resumed diagnosis is the uninterrupted one");
    for (count, path) in &files {
        assert_eq!(lines(path), *count, "{}: nothing done twice", path.display());
    }
}

/// Bad input names the field: an unknown cause, a catalogue parameter the baseline fits, a
/// held-out recording with the wrong columns, a recording without phases.
#[test]
fn bad_diagnose_jobs_name_the_field() {
    let dir = scratch("diagnose-bad");
    model(&dir);
    let rec = dir.join("rec.csv");
    std::fs::write(&rec, "time_s,pressure_kPa,volume_mm3,phase\n0,1,80000,ivc\n0.01,5,80000,ivc\n").unwrap();
    let good = diagnose_job(&rec, &rec);
    let error = |job: &Value| {
        let path = dir.join("bad.json");
        std::fs::write(&path, job.to_string()).unwrap();
        job::load(&path).unwrap_err().to_string()
    };
    let mut unknown = good.clone();
    unknown["catalogue"] = json!(["volume_offset", "bad_luck"]);
    let e = error(&unknown);
    assert!(e.contains("catalogue") && e.contains("bad_luck") && e.contains("time_lag"), "{e}");
    let mut collide = good.clone();
    collide["parameters"][0]["name"] = json!("t0_s");
    collide["parameters"][0]["start"] = json!(0.1);
    collide["parameters"][0]["lower"] = json!(0.05);
    collide["parameters"][0]["upper"] = json!(0.2);
    let e = error(&collide);
    assert!(e.contains("catalogue") && e.contains("t0_s") && e.contains("relaxation_timing"), "{e}");
    let wrong = dir.join("wrong.csv");
    std::fs::write(&wrong, "time_s,flow_ml_s\n0,1\n").unwrap();
    let mut bad_heldout = good.clone();
    bad_heldout["heldout"][0]["recording"] = json!(wrong.to_str().unwrap());
    let e = error(&bad_heldout);
    assert!(e.contains("heldout[0].recording") && e.contains("flow_ml_s"), "{e}");
    let bare = dir.join("bare.csv");
    std::fs::write(&bare, "time_s,pressure_kPa,volume_mm3\n0,1,80000\n0.01,5,80000\n").unwrap();
    let mut no_phase = good;
    no_phase["data"]["recording"] = json!(bare.to_str().unwrap());
    let e = error(&no_phase);
    assert!(e.contains("data.recording") && e.contains("phase"), "{e}");
}
