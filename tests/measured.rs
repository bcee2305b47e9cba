//! The `import` job on the measured swine recording (`examples/measured-import.json`, reading
//! `../shared/data/pv-measured/…`; skipped, saying so, where that folder is absent): the files a
//! user gets, each beat's recording readable by a calibration, and bad traces named.

use lvcal::{measured_import, read_json, scratch};
use lvcal_coordinator::job::{self, Job};
use lvcal_core::measured::recording::Recording;
use lvcal_core::model::cycle::Phase;
use serde_json::json;

/// `job` written to `dir`.
fn write(dir: &std::path::Path, job: serde_json::Value) -> std::path::PathBuf {
    let path = dir.join("import.json");
    std::fs::write(&path, job.to_string()).unwrap();
    path
}

#[test]
fn the_shipped_import_writes_the_table_the_beats_and_the_loops() {
    let Some(example) = measured_import() else { return };
    let out = scratch("measured-import");
    let job = job::load(&write(&out, example)).unwrap();
    lvcal_coordinator::run(&job, &out, 1, &Default::default()).unwrap();
    let table = std::fs::read_to_string(out.join("beats.csv")).unwrap();
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for column in ["beat", "t_ed_s", "edv_mm3", "esv_mm3", "edp_kPa", "p_max_kPa", "tau_s", "hr_bpm", "flags"] {
        assert!(header.contains(&column), "{column} missing from {header:?}");
    }
    assert_eq!(lines.count(), 20);
    // The same table to read: a header, a rule, one row per beat; beat 17's artefact flagged.
    let md = std::fs::read_to_string(out.join("beats.md")).unwrap();
    assert_eq!(md.lines().count(), 22);
    assert!(md.lines().any(|l| l.starts_with("| 17 |") && l.contains("pressure_artefact")), "{md}");
    let result = read_json(&out.join("result.json"));
    let volume_sd = result["noise"]["compared"]["volume"]["sd"].as_f64().unwrap();
    let window = result["frame_window_s"].as_f64().unwrap();
    let summaries = result["beats"].as_array().unwrap();
    let mut checked = 0;
    for k in 1..=20 {
        let rec = Recording::from_csv(&std::fs::read_to_string(out.join(format!("beat-{k}.csv"))).unwrap()).unwrap();
        // The frames of one beat (≈ 15 at 13 frames/s and 52 beats/min); the pressures at the
        // 50 Hz bandwidth's 10 ms, the aortic beside the LV's, every phase among them.
        assert!((13..=17).contains(&rec.len()), "beat {k}: {} frames", rec.len());
        let lv = rec.lv_pressure.as_ref().expect("the LV pressure at its own rate");
        assert!((100..=130).contains(&lv.time_s.len()), "beat {k}: {} pressure samples", lv.time_s.len());
        assert_eq!(rec.aortic_pressure.as_ref().unwrap().time_s, lv.time_s);
        let pressure_phases = lv.phase.as_ref().unwrap();
        for p in [Phase::Ivc, Phase::Ejection, Phase::Ivr, Phase::Refilling] {
            assert!(pressure_phases.contains(&p), "beat {k}: no {p:?} pressure sample");
        }
        for p in [Phase::Ejection, Phase::Refilling] {
            assert!(rec.phase.as_ref().unwrap().contains(&p), "beat {k}: no {p:?} frame");
        }
        // Phases checked against the volume: a frame labelled isovolumic moves from the beat's
        // end-diastolic (IVC) or smallest (IVR) volume by no more than three noise σ plus what
        // its window reaches outside the phase at the beat's fastest frame-to-frame rate.
        let s = &summaries[k - 1];
        // Beats the import does not trust (an off-peak or outlying volume: 16–19) have no
        // reliable end-diastolic or end-systolic reference to check against.
        if s["flags"].as_array().unwrap().iter().any(|f| f != "ringing") {
            continue;
        }
        let [opening, closure, mitral] =
            ["ejection_start_s", "t_es_s", "filling_start_s"].map(|f| s[f].as_f64().unwrap());
        let rate = rec
            .time_s
            .windows(2)
            .zip(rec.volume_mm3.windows(2))
            .fold(0.0f64, |m, (t, v)| m.max(((v[1] - v[0]) / (t[1] - t[0])).abs()));
        let phases = rec.phase.as_ref().unwrap();
        for (i, p) in phases.iter().enumerate() {
            let (from, to) = (rec.time_s[i] - 0.5 * window, rec.time_s[i] + 0.5 * window);
            let (reference, inside) = match p {
                Phase::Ivc => (s["edv_mm3"].as_f64().unwrap(), (0.0f64.max(from), opening.min(to))),
                Phase::Ivr => (s["esv_mm3"].as_f64().unwrap(), (closure.max(from), mitral.min(to))),
                _ => continue,
            };
            let reach = (window - (inside.1 - inside.0).max(0.0)) * rate;
            let moved = (rec.volume_mm3[i] - reference).abs();
            checked += 1;
            assert!(moved <= 3.0 * volume_sd + reach, "beat {k} frame {i} ({p:?}): moved {moved} mm³, reach {reach}");
        }
    }
    // The check is not empty: trusted beats have isovolumic frames (at 13 frames/s, IVC's ≈ 80 ms
    // holds a frame in most beats).
    assert!(checked >= 5, "{checked} isovolumic frames checked");
    assert_eq!(result["shift_estimated"], json!(true));
    // The repository's alignment is −44 ms; the median over beats agrees to a few ms.
    let shift = result["shift_s"].as_f64().unwrap();
    assert!((shift + 0.044).abs() < 0.01, "{shift}");
    // Epicardial − cavity volume: a pig's LV wall, ≈ 90 ml.
    let wall = result["wall_volume_mm3"].as_f64().unwrap();
    assert!((60e3..120e3).contains(&wall), "{wall}");
    assert!(std::fs::read_to_string(out.join("pv-loops.svg")).unwrap().starts_with("<svg"));
}

#[test]
fn bad_traces_are_named() {
    let Some(example) = measured_import() else { return };
    let dir = scratch("measured-import-bad");
    let mut job = example.clone();
    job["pressure"]["columns"]["lv_pressure"] = json!("in_scan_window");
    let e = job::load(&write(&dir, job)).unwrap_err().to_string();
    assert!(e.contains("pressure.file") && e.contains("in_scan_window") && e.contains("no unit"), "{e}");
    let mut job = example.clone();
    job["volume"]["columns"]["lv_volume"] = json!("lv_volume_ml_typo");
    let e = job::load(&write(&dir, job)).unwrap_err().to_string();
    assert!(e.contains("volume.file") && e.contains("not in the header"), "{e}");
    // A shift beyond the recording's duration (a 300-digit time before) is refused at load.
    for (field, value) in [("shift_s", 1e300), ("max_shift_s", 1e6), ("max_shift_s", 0.0)] {
        let mut job = example.clone();
        job[field] = json!(value);
        let e = job::load(&write(&dir, job)).unwrap_err().to_string();
        assert!(e.contains(&format!("field `{field}`")) && e.len() < 300, "{e}");
    }
    let mut job = example.clone();
    job["shift_s"] = json!(60.0);
    let job = job::load(&write(&dir, job)).unwrap();
    assert!(matches!(job, Job::Import(_)));
    let e = lvcal_coordinator::run(&job, &dir, 1, &Default::default()).unwrap_err().to_string();
    assert!(e.contains("field `shift_s`") && e.contains("cover no complete beat"), "{e}");
    // A flat pressure trace has no beat: said of the pressure file, by name.
    let flat = dir.join("flat.csv");
    let rows: String = (0..2000).map(|k| format!("{},1.0,0\n", k as f64 * 1e-3)).collect();
    std::fs::write(&flat, format!("time_s,lvp_kPa,ecg_mV\n{rows}")).unwrap();
    let mut job = example;
    job["pressure"]["file"] = json!(flat.display().to_string());
    job["pressure"]["columns"] = json!({"time": "time_s", "lv_pressure": "lvp_kPa"});
    let job = job::load(&write(&dir, job)).unwrap();
    let e = lvcal_coordinator::run(&job, &dir, 1, &Default::default()).unwrap_err().to_string();
    assert!(e.contains("field `pressure.file`") && e.contains("flat.csv") && e.contains("end-diastoles"), "{e}");
}
