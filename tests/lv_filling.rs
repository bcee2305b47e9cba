//! End to end: the shipped LV filling job (363-particle preset, thesis parameters, 1 kPa)
//! writes the P–V curve, its CSV and VTU snapshots; impossible models are rejected by name.

use lvcal::{root, scratch};
use lvcal_coordinator::job::{self, Job};

#[test]
fn shipped_filling_job_writes_curve_csv_and_vtu() {
    let job = job::load(&root().join("examples/lv-filling.json")).unwrap();
    let out = scratch("lv-filling");
    lvcal_coordinator::run(&job, &out, 2, &Default::default()).unwrap();
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    let curve = r["filling"].as_array().unwrap();
    assert_eq!(curve.len(), 11);
    let volumes: Vec<f64> = curve.iter().map(|p| p["volume_mm3"].as_f64().unwrap()).collect();
    assert_eq!(curve[10]["pressure_kPa"].as_f64().unwrap(), 1.0);
    assert!(volumes.windows(2).all(|w| w[1] > w[0]), "volume grows with pressure: {volumes:?}");
    // Unloaded: the closed-form cavity (Table 4.1) to 0.5 %.
    assert!((volumes[0] / 44_144.14 - 1.0).abs() < 0.005);
    // The thesis reports ≈ 81 ml at 1 kPa for its 363-particle model and ≈ 92 ml for its
    // 2884-particle one: ours (supports of 1.5 spacings along the wall) is less stiff than its 363 model and
    // within 5 % of its refined one.
    let edv = volumes[10];
    assert!(edv > 81_000.0 && (edv / 92_000.0 - 1.0).abs() < 0.05, "EDV {} ml", edv / 1e3);
    let csv = std::fs::read_to_string(out.join("filling.csv")).unwrap();
    assert_eq!(csv.lines().count(), 12);
    let vtu = std::fs::read_to_string(out.join("filling_step10.vtu")).unwrap();
    assert!(
        vtu.contains(r#"NumberOfPoints="363""#)
            && vtu.contains("sarcomere_length_um")
            && vtu.contains("fibre_stress_kPa")
    );
}

#[test]
fn impossible_models_are_rejected_naming_the_field() {
    let model = std::fs::read_to_string(root().join("examples/lv-coarse.json")).unwrap();
    let with = |from: &str, to: &str| {
        assert!(model.contains(from), "{from}");
        format!(r#"{{"kind": "simulate", "model": {}}}"#, model.replace(from, to))
    };
    for (text, field) in [
        (with(r#""eta_endo": 0.37"#, r#""eta_endo": 0.7"#), "eta_endo"),
        (with(r#""base_height_mm": 24.8"#, r#""base_height_mm": -60"#), "base_height_mm"),
        (with(r#""a": 0.301"#, r#""a": -0.301"#), "material"),
        (with("\"particles\": [\n      3,", "\"particles\": [\n      1,"), "particles"),
    ] {
        let err = job::parse(&text, "job.json").map(|j| matches!(j, Job::Simulate(_))).unwrap_err().to_string();
        assert!(err.contains(field), "expected `{field}` in: {err}");
    }
}
