//! The import against the measured swine recording in `../shared/data/pv-measured/` (never
//! copied into the repository; `LVCAL_MEASURED_DATA` may point elsewhere): the beats, their
//! volumes and pressures against the independent per-beat table shipped with the data.

use lvcal_core::measured::{import, Alignment, PressureColumns, Traces, VolumeColumns};
use std::path::PathBuf;

fn data_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("LVCAL_MEASURED_DATA").map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/pv-measured/nhlbi-dynamic-pv-loops-example")
    });
    if dir.join("pressure_raw.csv").is_file() {
        Some(dir)
    } else {
        eprintln!("SKIPPED: the measured swine data are absent ({}); set LVCAL_MEASURED_DATA", dir.display());
        None
    }
}

fn traces(dir: &std::path::Path, volume_time: &str) -> Traces {
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    let pc = PressureColumns {
        time: "time_sync_s".into(),
        lv_pressure: "lv_pressure_kPa".into(),
        aortic_pressure: Some("ao_pressure_kPa".into()),
        ecg: Some("ecg_la_counts".into()),
    };
    let vc = VolumeColumns {
        time: volume_time.into(),
        lv_volume: "lv_volume_mm3".into(),
        epicardial_volume: Some("lv_epi_volume_mm3".into()),
    };
    Traces::from_csv(&read("pressure_raw.csv"), &pc, &read("volume_raw.csv"), &vc).unwrap()
}

/// The 20 beats of the table, EDV and ESV (the beat's smallest volume) within 2 ml, EDP within
/// 0.1 kPa, end-diastole within 5 ms; beat 17's artefact flagged. The table was made by
/// another program (Python, following the authors' MATLAB) from the same raw files.
#[test]
fn beats_match_the_independent_table() {
    let Some(dir) = data_dir() else { return };
    let table = std::fs::read_to_string(dir.join("beats.csv")).unwrap();
    let mut rows = csv::Reader::from_reader(table.as_bytes());
    let header = rows.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<Vec<f64>> =
        rows.records().map(|r| r.unwrap().iter().map(|c| c.parse().unwrap_or(f64::NAN)).collect()).collect();
    let imported = import(traces(&dir, "time_sync_s"), Alignment::Given(0.0)).unwrap();
    assert_eq!(imported.end_diastole_from, "ecg");
    assert_eq!(imported.beats.len(), rows.len());
    for (b, row) in imported.beats.iter().zip(&rows) {
        let s = &b.summary;
        let k = s.beat;
        assert!((s.t_ed_s - row[col("t_ed_s")]).abs() < 5e-3, "beat {k}: ED {} vs {}", s.t_ed_s, row[col("t_ed_s")]);
        assert!(
            (s.edv_mm3 - row[col("edv_mm3")]).abs() < 2000.0,
            "beat {k}: EDV {} vs {}",
            s.edv_mm3,
            row[col("edv_mm3")]
        );
        assert!(
            (s.esv_mm3 - row[col("v_min_mm3")]).abs() < 2000.0,
            "beat {k}: ESV {} vs {}",
            s.esv_mm3,
            row[col("v_min_mm3")]
        );
        assert!(
            (s.edp_kpa - row[col("edp_kPa")]).abs() < 0.1,
            "beat {k}: EDP {} vs {}",
            s.edp_kpa,
            row[col("edp_kPa")]
        );
        assert!(
            (s.p_max_kpa - row[col("p_max_kPa")]).abs() < 0.1,
            "beat {k}: Pmax {} vs {}",
            s.p_max_kpa,
            row[col("p_max_kPa")]
        );
        assert!((s.hr_bpm - row[col("hr_bpm")]).abs() < 0.5, "beat {k}");
        eprintln!("{}", s.row());
    }
    let artefact: Vec<usize> = imported
        .beats
        .iter()
        .filter(|b| b.summary.flags.contains(&lvcal_core::measured::beats::Flag::PressureArtefact))
        .map(|b| b.summary.beat)
        .collect();
    assert_eq!(artefact, [17]);
}

/// The estimated alignment: on the raw frame times it is the synchronised one's minus the
/// repository's 44 ms (the estimate is translation-equivariant), and on the synchronised times
/// it stays within a quarter frame (20 ms) of the repository's single-beat rule.
#[test]
fn the_volume_shift_is_estimated() {
    let Some(dir) = data_dir() else { return };
    let synced = import(traces(&dir, "time_sync_s"), Alignment::Estimate(0.3)).unwrap();
    let raw = import(traces(&dir, "time_s"), Alignment::Estimate(0.3)).unwrap();
    eprintln!("shift on the synchronised frames {:.4} s, on the raw ones {:.4} s", synced.shift_s, raw.shift_s);
    assert!(synced.shift_estimated && synced.shift_s.abs() < 0.02, "{}", synced.shift_s);
    assert!((raw.shift_s - (synced.shift_s - 0.044)).abs() < 1e-9, "{} vs {}", raw.shift_s, synced.shift_s);
    assert_eq!(raw.beats.len(), synced.beats.len());
}

/// Without the ECG, end-diastole comes from the pressure upstrokes: the same beats, each
/// starting between the R-peak and 80 ms after it (the electromechanical delay), the same RR —
/// but where the pressure has an artefact (beat 17), which the ECG does not see.
#[test]
fn without_an_ecg_the_upstrokes_give_the_beats() {
    let Some(dir) = data_dir() else { return };
    let ecg = import(traces(&dir, "time_sync_s"), Alignment::Given(0.0)).unwrap();
    let pressure = import(Traces { ecg: None, ..traces(&dir, "time_sync_s") }, Alignment::Given(0.0)).unwrap();
    assert_eq!(pressure.end_diastole_from, "pressure_upstroke");
    let artefact = lvcal_core::measured::beats::Flag::PressureArtefact;
    let mut paired = 0;
    for e in ecg.beats.iter().filter(|e| !e.summary.flags.contains(&artefact)) {
        let ed = e.summary.t_ed_s;
        let Some(p) = pressure.beats.iter().find(|p| (ed - 0.2..ed + 0.2).contains(&p.summary.t_ed_s)) else {
            continue;
        };
        if p.summary.flags.contains(&artefact) {
            continue;
        }
        paired += 1;
        let delay = p.summary.t_ed_s - ed;
        assert!((0.0..0.08).contains(&delay), "beat {}: {delay}", e.summary.beat);
        assert!((p.summary.rr_s - e.summary.rr_s).abs() < 0.02, "beat {}", e.summary.beat);
    }
    assert!(paired + 3 >= ecg.beats.len(), "{paired} of {}", ecg.beats.len());
}
