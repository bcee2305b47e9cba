//! The `subject` job on the measured swine recording (skipped, saying so, where
//! `../shared/data/pv-measured/` is absent): the wall sized to the subject, the passive law and
//! the catheter's pressure offset fitted to the occlusion's end-diastolic pairs, and beat 1's
//! fit with its own preload, valve pressures and refill — on a coarse 2 × (6 × 4 + 1) wall with
//! budgets of six passive and two beat iterations, so the stages' plumbing and the passive fit
//! are what is tested.

use lvcal::{measured_import, read_json, root, scratch};
use lvcal_coordinator::job;
use serde_json::{json, Value};

/// The shipped subject job on a coarse wall, written into `dir` (paths made absolute), or
/// `None` (saying why) without the data.
fn coarse_job(dir: &std::path::Path) -> Option<std::path::PathBuf> {
    let import = measured_import()?;
    std::fs::write(dir.join("import.json"), import.to_string()).unwrap();
    let mut lv = read_json(&root().join("examples/lv-coarse.json"));
    lv["discretisation"]["particles"] = json!([2, 6, 4]);
    // Four particles around: supports of 1.5 spacings along the wall leave this coarse wall
    // unable to follow the occlusion's EDPVR (4.0 ml RMS); with 2 it fits within the 2 ml below.
    lv["discretisation"]["support"] = json!(2.0);
    let mut job = read_json(&root().join("examples/measured-diagnose.json"));
    job["import"] = json!("import.json");
    job["ventricle"] = lv;
    job.as_object_mut().unwrap().remove("diagnose");
    job.as_object_mut().unwrap().remove("heldout");
    job["optimiser"]["max_iterations"] = json!(2);
    job["passive"]["optimiser"] = json!({"max_iterations": 6});
    let path = dir.join("subject.json");
    std::fs::write(&path, job.to_string()).unwrap();
    Some(path)
}

#[test]
fn a_subject_is_sized_its_passive_law_fitted_and_its_beat_fitted() {
    let out = scratch("subject");
    let Some(path) = coarse_job(&out) else { return };
    let job = job::load(&path).unwrap();
    lvcal_coordinator::run(&job, &out, 2, &Default::default()).unwrap();
    let r = read_json(&out.join("result.json"));
    // Sized so the reference wall's volume is the measured one (87.8 ml): s³ V_wall = V_measured.
    let s = r["sized_reference_scale"].as_f64().unwrap();
    let model = lvcal_coordinator::job::load(&root().join("examples/lv-beat.json")).unwrap();
    let lvcal_coordinator::job::Job::Simulate(sim) = model else { panic!("a simulate job") };
    let v_model = sim.model.ventricle.geometry.wall_volume();
    let v_measured = r["wall_volume_mm3"].as_f64().unwrap();
    assert!((s.powi(3) * v_model / v_measured - 1.0).abs() < 1e-12, "s = {s}");
    // The end-diastolic pairs of the occlusion's 15 unflagged beats, fitted to within 2 ml RMS
    // with the offset below every recorded EDP (so every filling pressure is positive).
    let passive = read_json(&out.join("passive/result.json"));
    let points = passive["fit"].as_array().unwrap();
    let fitted = (points
        .iter()
        .map(|p| (p["model_mm3"].as_f64().unwrap() - p["data_mm3"].as_f64().unwrap()).powi(2))
        .sum::<f64>()
        / points.len() as f64)
        .sqrt();
    assert_eq!(r["passive_beats"], json!((1..=15).collect::<Vec<_>>()));
    assert!(fitted < 2000.0, "passive RMS {fitted} mm³");
    let offset = r["pressure_offset_kpa"].as_f64().unwrap();
    assert!(offset < -0.45, "{offset}");
    // Beat 1 on the true pressure scale: its preload and valve pressures shifted by −offset.
    let cycle = &r["cycle"];
    assert!((cycle["end_diastolic_pressure_kpa"].as_f64().unwrap() - (0.3528 - offset)).abs() < 1e-3, "{cycle}");
    // The atrium's pressure on the beat's clock: from the mitral opening (0.43 s) to the next
    // end-diastole (60/52 s), starting at the opening pressure.
    let atrium = cycle["atrial_pressure"].as_array().unwrap();
    let time = |k: usize| atrium[k][0].as_f64().unwrap();
    assert!((0.3..0.6).contains(&time(0)) && (time(atrium.len() - 1) - 1.154).abs() < 0.02, "{cycle}");
    assert!((atrium[0][1].as_f64().unwrap() - cycle["mitral_opening_kpa"].as_f64().unwrap()).abs() < 1e-12);
    assert!(cycle.get("refill_s").is_none_or(|r| r.is_null()), "{cycle}");
    let beat = read_json(&out.join("beat-1/result.json"));
    assert!(beat["parameters"].as_array().unwrap().len() == 6, "{beat}");
    assert!(out.join("beat-1/fit-pv.svg").is_file() && out.join("import/beats.csv").is_file());
}

#[test]
fn a_subject_job_names_its_bad_fields() {
    let out = scratch("subject-bad");
    let Some(path) = coarse_job(&out) else { return };
    let base = read_json(&path);
    let cases = [
        ("/beats/0", json!(40), "beats[0]"),
        ("/beats", json!([1, 1]), "beats[1]"),
        ("/passive/parameters/2/upper", json!(0.5), "passive.parameters[2].upper"),
        ("/passive/parameters/1/upper", json!(0.5), "passive.parameters[1].lower"),
        ("/parameters/0/name", json!("t_max"), "parameters[0].name"),
    ];
    for (pointer, value, field) in cases {
        let mut j = base.clone();
        *j.pointer_mut(pointer).unwrap() = value;
        std::fs::write(&path, j.to_string()).unwrap();
        let e = job::load(&path).unwrap_err().to_string();
        assert!(e.contains(&format!("field `{field}`")), "{pointer}: {e}");
    }
    // Fields that take effect only together, or lists with a beat or cause twice.
    let with = |edits: &[(&str, Value)]| {
        let mut j = base.clone();
        for (key, v) in edits {
            j[*key] = v.clone();
        }
        std::fs::write(&path, j.to_string()).unwrap();
        job::load(&path).unwrap_err().to_string()
    };
    let cases = [
        (vec![("beats", json!([1, 3])), ("diagnose", json!({}))], "field `beats`", "one beat"),
        (vec![("heldout", json!([2]))], "field `heldout`", "give `diagnose`"),
        (vec![("heldout", json!([2, 2])), ("diagnose", json!({}))], "field `heldout[1]`", "twice"),
        (vec![("diagnose", json!({"catalogue": []}))], "catalogue", "at least one cause"),
        (vec![("diagnose", json!({"catalogue": ["time_lag", "time_lag"]}))], "catalogue[1]", "twice"),
    ];
    for (edits, field, why) in cases {
        let e = with(&edits);
        assert!(e.contains(field) && e.contains(why), "{edits:?}: {e}");
    }
    let mut passive = base["passive"].clone();
    passive["beats"] = json!([3, 3]);
    let e = with(&[("passive", passive.clone())]);
    assert!(e.contains("field `passive.beats[1]`") && e.contains("twice"), "{e}");
    passive["beats"] = json!([]);
    let e = with(&[("passive", passive)]);
    assert!(e.contains("field `passive.beats`") && e.contains("at least one"), "{e}");
}

/// Beats 1 and 5 fitted at once (θ shared, each at its own preload): one calibration whose
/// fit and plots are per beat, and whose two beats differ as their preloads do.
#[test]
fn an_occlusion_family_is_fitted_at_once() {
    let out = scratch("subject-family");
    let Some(path) = coarse_job(&out) else { return };
    let mut j = read_json(&path);
    j["beats"] = json!([1, 5]);
    j["heldout"] = json!([]);
    j["optimiser"]["max_iterations"] = json!(1);
    std::fs::write(&path, j.to_string()).unwrap();
    lvcal_coordinator::run(&job::load(&path).unwrap(), &out, 2, &Default::default()).unwrap();
    let fit = read_json(&out.join("beats-1-5/result.json"));
    assert_eq!(fit["model"], json!("beats"));
    let fits = fit["fit"].as_array().unwrap();
    assert_eq!(fits.len(), 2);
    for i in [1, 2] {
        assert!(out.join(format!("beats-1-5/beat{i}-fit-pv.svg")).is_file());
    }
    // The first volume frame's model value (fit.csv: signal, time, data, model).
    let edv = |i: usize| {
        let csv = std::fs::read_to_string(out.join(format!("beats-1-5/beat{i}-fit.csv"))).unwrap();
        let row = csv.lines().find(|l| l.starts_with("volume_mm3,")).unwrap();
        row.split(',').nth(3).unwrap().parse::<f64>().unwrap()
    };
    // Beat 5 is filled to a lower pressure than beat 1: its model volume is smaller.
    assert!(edv(2) < edv(1) - 1000.0, "{} vs {}", edv(2), edv(1));
}

/// An effect hidden in the measured beat itself — on data no model made, so the model's own
/// misfit stays in: beat 1 of the swine recording on the coarse wall, with the subject's preload,
/// valve pressures, instruments and measured refilling (the passive law and the catheter's
/// offset from the subject's passive stage, run first), fitted with θ and one measurement
/// cause's ψ — once as recorded, once with `add` adding `size`. The two fits' ψ differ by the
/// effect within two of the modified fit's standard errors. (Sizes fixed before the first run.)
/// Each ψ: (name, the size added, [lower, upper]).
fn an_added_effect_is_found(scratch_name: &str, psis: &[(&str, f64, [f64; 2])], add: Effect) {
    use lvcal_coordinator::job::Job;
    use lvcal_core::calibration::parameter::{Param, Parameter, PRESSURE_OFFSET};
    use lvcal_core::model::parameters::Named;
    let out = scratch(scratch_name);
    let Some(path) = coarse_job(&out) else { return };
    let Job::Subject(subject) = job::load(&path).unwrap() else { panic!("a subject job") };
    // The passive stage, as the subject job runs it: its fitted law and offset.
    let passive_dir = out.join("passive");
    let passive = lvcal_coordinator::run(&Job::Calibrate(subject.passive_job()), &passive_dir, 2, &Default::default());
    let lvcal_coordinator::JobResult::Calibrate(passive) = passive.unwrap().result else { panic!("a calibration") };
    assert!(passive.value(PRESSURE_OFFSET).is_some(), "the passive stage fits the catheter's offset");
    let (model, offset) = subject.passive_fit(&passive).unwrap();
    let base = subject.beat_job(&model, offset);
    let fit = |modified: bool| {
        let mut job = base.clone();
        for &(psi, _, [lower, upper]) in psis {
            job.parameters.push(Parameter { name: Param::parse(psi).unwrap(), start: 0.0, lower, upper });
        }
        job.optimiser.max_iterations = 10;
        if modified {
            add(job.recording.as_mut().unwrap());
        }
        let dir = out.join(format!("{}-{modified}", psis[0].0));
        lvcal_coordinator::run(&Job::Calibrate(job), &dir, 2, &Default::default()).unwrap();
        let r = read_json(&dir.join("result.json"));
        let value = |psi: &str| {
            let p = r["parameters"].as_array().unwrap().iter().find(|p| p["name"] == psi).unwrap().clone();
            (p["value"].as_f64().unwrap(), p["std_error"].as_f64().unwrap_or(f64::INFINITY))
        };
        psis.iter().map(|(psi, ..)| value(psi)).collect::<Vec<_>>()
    };
    let (before, after) = (fit(false), fit(true));
    for (((psi, size, _), (before, _)), (after, se)) in psis.iter().zip(before).zip(after) {
        eprintln!("{psi}: {before} → {after} ± {se} for an added {size}");
        assert!(((after - before) - size).abs() <= 2.0 * se, "{psi}: {before} → {after} ± {se}, added {size}");
        // Found, not only not contradicted: a window of two standard errors wider than the effect
        // would hold a fit that did not move.
        assert!(2.0 * se < size.abs(), "{psi}: ± {se} cannot tell an added {size} from none");
    }
}

/// What a test adds to the recording (its size fixed in the closure).
type Effect = fn(&mut lvcal_core::measured::recording::Recording);

/// The recording's pressure at its frames read again from the LV catheter's signal, after a
/// test changed that signal.
fn frames_from_lv_signal(rec: &mut lvcal_core::measured::recording::Recording) {
    use lvcal_core::measured::signal::interpolate;
    let lv = rec.lv_pressure.clone().unwrap();
    rec.pressure_kpa = rec.time_s.iter().map(|&x| interpolate(&lv.time_s, &lv.values, x)).collect();
}

/// A 5 ml volume offset. **A bench until the calibrator's end point stops depending on its
/// start** (issue 28). The offset is exact in the model — the modified recording's problem is
/// the original's with ψ shifted by 5 ml — so the two fits are one problem from two starts 5 ml
/// apart. With the atrium on the beat's clock both fits run to ψ's bound (19.38 ml, then
/// 20 ± 8.34 ml on the bound of 20): the check passes only because the bound holds the modified
/// fit, so it stays ignored. (With the atrium waiting for the model's valve, the previous
/// release: −3.30 ml and 6.84 ± 2.56 ml, 2.01 standard errors from the exact 5 ml.)
#[test]
#[ignore = "bench (both fits end on ψ's bound): cargo test --release --test subject -- --ignored"]
fn a_volume_offset_added_to_the_measured_beat_is_found_on_top_of_its_misfit() {
    let offset: Effect = |r| r.volume_mm3.iter_mut().for_each(|v| *v += 5000.0);
    an_added_effect_is_found("subject-hidden-offset", &[("volume_offset_mm3", 5000.0, [-20_000.0, 20_000.0])], offset);
}

/// A 10 ms lag of both catheters' pressures (the same test; linear between the 10 ms samples).
/// **A bench: the lag is not told from none.** With the atrium on the beat's clock: −0.29 ms as
/// recorded, 9.56 ± 9.85 ms with the lag — the difference within 0.2 ms of the lag, but at a
/// standard error as large as the effect, where a fit that had not moved would pass as well.
#[test]
#[ignore = "bench (± 9.9 ms for 10 ms): cargo test --release --test subject -- --ignored"]
fn a_pressure_lag_added_to_the_measured_beat_is_found_on_top_of_its_misfit() {
    use lvcal_core::measured::signal::interpolate;
    let lag: Effect = |rec| {
        for s in [&mut rec.lv_pressure, &mut rec.aortic_pressure].into_iter().flatten() {
            let (t, v) = (s.time_s.clone(), s.values.clone());
            s.values = t.iter().map(|&x| interpolate(&t, &v, x - 0.01)).collect();
        }
        frames_from_lv_signal(rec);
    };
    an_added_effect_is_found("subject-hidden-lag", &[("pressure_lag_s", 0.01, [-0.05, 0.05])], lag);
}

/// A second catheter on top of the pig's: both pressures through a 15 Hz transducer of damping
/// ratio 0.5 (a₂ = 1.13·10⁻⁴ s², a₁ = 1.06·10⁻² s), applied to the recording's low-passed
/// samples (linear between them; the model's transducer acts before the same low-pass, and the
/// two commute). Found as the catalogue's `catheter_dynamics` on top of the real misfit, the real
/// catheter's own 36 Hz ringing included — whose second-order terms add to the added one's only
/// through a₁ a₁′ (≈ 10⁻⁵ s² of the inertia). (Sizes fixed before the first run.) **A bench: not
/// found.** Both fits leave ψ at its neutral bound (a₂ 0 → 2.5·10⁻⁸ ± 3.0·10⁻⁴ s², a₁ 0 →
/// 1.1·10⁻⁴ ± 1.2·10⁻² s), the modified one stalled after 5 iterations at a cost above the
/// original's (0.0321 against 0.0301): where the misfit is 240 times the noise the standard
/// errors carry the misfit, and a 10 ms lag — which this transducer is, to first order — sits at
/// one of them (as in the lag's test).
#[test]
#[ignore = "bench (not found: ψ stays at its bound): cargo test --release --test subject -- --ignored a_second_catheter"]
fn a_second_catheter_added_to_the_measured_beat_is_found_on_top_of_its_misfit() {
    use lvcal_core::measured::transducer::Transducer;
    let second: Effect = |rec| {
        let t = Transducer::of(15.0, 0.5);
        for s in [&mut rec.lv_pressure, &mut rec.aortic_pressure].into_iter().flatten() {
            let h = s.time_s[1] - s.time_s[0];
            assert!(s.time_s.windows(2).all(|w| ((w[1] - w[0]) - h).abs() < 1e-9), "uniform samples");
            s.values = t.respond(&s.values, h);
        }
        frames_from_lv_signal(rec);
    };
    let t = Transducer::of(15.0, 0.5);
    let psis = [("catheter_inertia_s2", t.inertia_s2, [0.0, 2.5e-4]), ("catheter_damping_s", t.damping_s, [0.0, 0.02])];
    an_added_effect_is_found("subject-hidden-catheter", &psis, second);
}
