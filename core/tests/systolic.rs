//! The beat as a calibration model: fixed-length outputs that vary smoothly with θ.

use faer::Par;
use lvcal_core::calibration::beat::{BeatModel, BeatOutputs, Comparison};
use lvcal_core::calibration::optim::Evaluator;
use lvcal_core::calibration::parameter::Param;
use lvcal_core::model::active::{ActiveLaw, Guccione};
use lvcal_core::model::cycle::StepControl;
use lvcal_core::model::heart::HeartModel;
use lvcal_core::model::parameters::Named;
use lvcal_core::model::windkessel::Windkessel;

/// The coarse model with the thesis's active and Windkessel values (Tables 7.11–7.12).
fn model() -> HeartModel {
    let mut lv = HeartModel::thesis([2, 6, 4]);
    lv.contraction.law = ActiveLaw::Guccione(Guccione::TABLE_7_11);
    lv.afterload = lvcal_core::model::afterload::Afterload::Windkessel(Windkessel::TABLE_7_12);
    lv.cycle.step_control = StepControl::Geometric { growth: 1.25 };
    lv.cycle.initial_step_s = 1e-3;
    lv.cycle.max_step_s = 0.01;
    lv
}

/// Samples every 5 ms to 1 s, past the end of the beat (≈ 0.65 s).
fn outputs() -> BeatOutputs {
    BeatOutputs {
        comparison: Comparison::Both,
        ..BeatOutputs::series((0..=200).map(|k| k as f64 * 0.005).collect(), Default::default())
    }
}

fn beat_model(names: &[&str]) -> BeatModel {
    BeatModel::new(model(), names.iter().map(|n| Param::parse(n).unwrap()).collect(), outputs(), Par::Seq).unwrap()
}

#[test]
fn outputs_keep_their_length_and_hold_the_end_state_past_the_beat() {
    let mut m = beat_model(&["resistance_kpa_s_per_mm3"]);
    let beat = m.beat(&[8.13e-5]).unwrap();
    let y = outputs().of(&beat, &model().afterload).unwrap();
    assert_eq!(y.len(), 2 * 201 + 6);
    let end = beat.landmarks.end_ivr.unwrap();
    assert!(end.time_s < 0.9, "the beat ends at {}", end.time_s);
    // The last samples (t ≥ 0.9 s) hold the end-IVR pressure and volume.
    assert_eq!((y[200], y[401]), (end.pressure_kpa, end.volume_mm3));
    // The landmark part: P at end-IVC, peak, end-ejection, then V at the same.
    let l = beat.landmarks;
    assert_eq!(
        y[402..405],
        [l.end_ivc.unwrap().pressure_kpa, l.peak_pressure.unwrap().pressure_kpa, l.end_ejection.unwrap().pressure_kpa]
    );
    // A shorter beat (lower resistance: faster ejection) gives a vector of the same length.
    let shorter = m.evaluate(&[vec![4e-5]]).pop().unwrap().unwrap();
    assert_eq!(shorter.len(), y.len());
}

#[test]
fn difference_quotients_agree_across_step_sizes() {
    // Smooth outputs: central differences at h = 1e-3 and 1e-4 (relative) agree; a jump
    // anywhere in between would make them disagree by its size over h (a jump of 1e-6 of an
    // output: by ≈ 1e-3 of it over 1e-3). What remains are kinks — a sample time crossing a
    // step of the trace, the beat's end moving past a sample — measured ≤ 1.1e-3 here.
    for (name, value) in [("resistance_kpa_s_per_mm3", 8.13e-5), ("m_s_per_um", 2.047), ("t_max_kpa", 136.9)] {
        let mut m = beat_model(&[name]);
        let mut slope = |h: f64| -> Vec<f64> {
            let out = m.evaluate(&[vec![value * (1.0 + h)], vec![value * (1.0 - h)]]);
            let (a, b) = (out[0].as_ref().unwrap(), out[1].as_ref().unwrap());
            a.iter().zip(b).map(|(a, b)| (a - b) / (2.0 * h)).collect()
        };
        let (d1, d2) = (slope(1e-3), slope(1e-4));
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let diff: Vec<f64> = d1.iter().zip(&d2).map(|(a, b)| a - b).collect();
        let disagreement = norm(&diff) / norm(&d2);
        assert!(disagreement < 1e-2, "{name}: {disagreement:.2e}");
    }
}

#[test]
fn a_calibration_refuses_adaptive_steps_and_unknown_parameters() {
    let mut lv = model();
    lv.cycle.step_control = StepControl::Adaptive;
    let e =
        BeatModel::new(lv, vec![Param::parse("t_max_kpa").unwrap()], outputs(), Par::Seq).err().unwrap().to_string();
    assert!(e.contains("cycle.step_control"), "{e}");
    let e = Param::parse("heart_rate").unwrap_err().to_string();
    assert!(e.contains("heart_rate") && e.contains("t_max_kpa"), "{e}");
    let beam = vec![Param::parse("poisson_ratio").unwrap()];
    let e = BeatModel::new(model(), beam, outputs(), Par::Seq).err().unwrap().to_string();
    assert!(e.contains("poisson_ratio"), "{e}");
}

/// The data vector of a recording and the model outputs of a beat come in one order: a
/// recording made of a beat's own steps (its times, values and phases) is reproduced exactly
/// by that beat — series and landmarks — and every weight is finite and positive.
#[test]
fn a_recording_of_a_beat_is_that_beats_outputs_in_the_same_order() {
    use lvcal_core::calibration::beat::{BeatData, BeatWeights};
    use lvcal_core::measured::recording::Recording;
    let mut m = beat_model(&["t_max_kpa"]);
    let beat = m.beat(&[136.9]).unwrap();
    let rec = Recording {
        time_s: beat.trace.iter().map(|s| s.time_s).collect(),
        pressure_kpa: beat.trace.iter().map(|s| s.pressure_kpa).collect(),
        volume_mm3: beat.trace.iter().map(|s| s.volume_mm3).collect(),
        phase: Some(beat.trace.iter().map(|s| s.phase).collect()),
        ..Recording::default()
    };
    let afterload = model().afterload;
    let d = BeatData::new(&rec, Comparison::Both, BeatWeights::default()).unwrap();
    assert_eq!(d.data.len(), d.outputs.len());
    assert_eq!(d.outputs.of(&beat, &afterload).unwrap(), d.data);
    assert!(d.weights.iter().all(|w| w.is_finite() && *w > 0.0));
    // Without phases the landmarks cannot be found: a clear error, not a panic.
    let bare = Recording { phase: None, ..rec };
    assert!(BeatData::new(&bare, Comparison::Landmarks, BeatWeights::default()).unwrap_err().field.contains("phase"));
}

/// A recording whose signals keep their own times — the pressure at every step, the volume at
/// every other (the frames), the aortic pressure while the valve is open, where the catheter
/// reads the LV pressure — is that beat's outputs in the order LV pressure, volume, aortic,
/// read back from its CSV form exactly.
#[test]
fn a_multirate_recording_is_compared_signal_by_signal() {
    use lvcal_core::calibration::beat::{BeatData, BeatWeights};
    use lvcal_core::measured::recording::{Recording, Signal};
    use lvcal_core::model::cycle::Phase;
    let mut m = beat_model(&["t_max_kpa"]);
    let beat = m.beat(&[136.9]).unwrap();
    let steps = &beat.trace;
    let frames: Vec<_> = steps.iter().step_by(2).collect();
    let ejection: Vec<_> = steps.iter().filter(|s| s.phase == Phase::Ejection).collect();
    let signal = |s: &[&lvcal_core::model::cycle::Sample]| Signal {
        time_s: s.iter().map(|s| s.time_s).collect(),
        values: s.iter().map(|s| s.pressure_kpa).collect(),
        phase: Some(s.iter().map(|s| s.phase).collect()),
    };
    let all: Vec<_> = steps.iter().collect();
    let rec = Recording {
        time_s: frames.iter().map(|s| s.time_s).collect(),
        pressure_kpa: frames.iter().map(|s| s.pressure_kpa).collect(),
        volume_mm3: frames.iter().map(|s| s.volume_mm3).collect(),
        phase: Some(frames.iter().map(|s| s.phase).collect()),
        lv_pressure: Some(signal(&all)),
        aortic_pressure: Some(signal(&ejection)),
    };
    assert_eq!(Recording::from_csv(&rec.to_csv()).unwrap(), rec);
    let d = BeatData::new(&rec, Comparison::Series, BeatWeights::default()).unwrap();
    assert_eq!(d.data.len(), steps.len() + frames.len() + ejection.len());
    assert_eq!(d.outputs.of(&beat, &model().afterload).unwrap(), d.data);
}

/// A family of beats at their own preloads gives each beat's outputs, in order, bit for bit
/// as the beats alone do — and the preloads matter (the beats differ).
#[test]
fn a_family_is_its_beats_in_order() {
    use lvcal_core::calibration::beat::{BeatCase, BeatFamily};
    let names = vec![Param::parse("t_max_kpa").unwrap()];
    let series = BeatOutputs { comparison: Comparison::Series, ..outputs() };
    let cycles: Vec<_> = [1.0, 0.6]
        .iter()
        .map(|&edp| lvcal_core::model::cycle::CycleSettings { end_diastolic_pressure_kpa: edp, ..model().cycle })
        .collect();
    let cases: Vec<BeatCase> = cycles.iter().map(|c| BeatCase { cycle: c.clone(), outputs: series.clone() }).collect();
    let mut family = BeatFamily::new(&model(), &names, &cases, Par::Seq).unwrap();
    let together = family.evaluate(&[vec![120.0]]).pop().unwrap().unwrap();
    let alone: Vec<Vec<f64>> = cycles
        .iter()
        .map(|c| {
            let lv = HeartModel { cycle: c.clone(), ..model() };
            let mut m = BeatModel::new(lv, names.clone(), series.clone(), Par::Seq).unwrap();
            m.evaluate(&[vec![120.0]]).pop().unwrap().unwrap()
        })
        .collect();
    assert_eq!(together, alone.concat());
    assert!(alone[0][201] > alone[1][201] + 1000.0, "EDV {} vs {}", alone[0][201], alone[1][201]);
}
