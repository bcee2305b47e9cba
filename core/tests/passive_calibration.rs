//! Passive calibration (7.3.3.1): θ = [A, A_comp] from a filling curve, cost (7.14) with
//! weights 1/V̂², bounds (7.23–7.24), the four starts of Table 7.5 — on data generated at
//! (0.301, 98.8) kPa with a coarse LV (3 × (8 × 6 + 1) particles, to keep the test fast). Then with a1…a6 freed as well.

use faer::Par;
use lvcal_core::calibration::filling::FillingModel;
use lvcal_core::calibration::optim::{minimise, Options, Problem};
use lvcal_core::model::ventricle::PassiveVentricle;

fn coarse() -> PassiveVentricle {
    PassiveVentricle::thesis([3, 8, 6])
}

const PRESSURES: [f64; 5] = [0.2, 0.4, 0.6, 0.8, 1.0];

fn options() -> Options {
    Options { eps_cost: 1e-16, eps_gradient: 1e-10, eps_step: 1e-9, evaluation_precision: 1e-11, ..Options::default() }
}

/// The handles of `names`.
fn ids(names: &[String]) -> Vec<lvcal_core::calibration::parameter::Param> {
    names.iter().map(|n| lvcal_core::model::parameters::Named::parse(n).unwrap()).collect()
}

#[test]
fn recovers_a_and_a_comp_from_all_four_thesis_starts() {
    let names = vec!["a".to_string(), "a_comp".to_string()];
    let mut model = FillingModel::new(coarse(), ids(&names), PRESSURES.to_vec(), Par::Seq).unwrap();
    let truth = [0.301, 98.8];
    let data = model.volumes(&truth).unwrap();
    let problem = Problem {
        names,
        lower: vec![0.1, 50.0],
        upper: vec![1.0, 300.0],
        weights: Problem::relative_weights(&data),
        data,
        effective_size: None,
    };
    for start in [[0.1, 50.0], [1.0, 300.0], [0.5, 175.0], [0.1, 300.0]] {
        let r = minimise(&problem, &start, &options(), &mut model);
        assert!(r.termination.is_converged(), "start {start:?}: {}", r.termination.brief());
        for i in 0..2 {
            let rel = (r.theta[i] / truth[i] - 1.0).abs();
            assert!(rel < 1e-3, "start {start:?}: {} = {} ({rel:.1e})", problem.names[i], r.theta[i]);
        }
        eprintln!("start {start:?}: {:?} in {} iterations, {} evaluations", r.theta, r.iterations, r.evaluations);
    }
}

#[test]
fn freeing_a1_to_a6_ends_cleanly_and_names_what_the_filling_curve_cannot_identify() {
    let names: Vec<String> = ["a", "a_comp", "a1", "a2", "a3", "a4", "a5", "a6"].map(String::from).to_vec();
    let mut model = FillingModel::new(coarse(), ids(&names), PRESSURES.to_vec(), Par::Seq).unwrap();
    let truth = [0.301, 98.8, -6.21, -5.11, 9.07, 12.0, 12.0, -5.33];
    // Measured-like data: 0.5 % noise on the generated volumes.
    let noise = [0.004, -0.005, 0.003, -0.002, 0.005];
    let data: Vec<f64> = model.volumes(&truth).unwrap().iter().zip(noise).map(|(v, e)| v * (1.0 + e)).collect();
    let lower = vec![0.1, 50.0, -20.0, -20.0, -20.0, 0.0, 0.0, -20.0];
    let upper = vec![1.0, 300.0, 20.0, 20.0, 20.0, 30.0, 30.0, 20.0];
    let problem =
        Problem { names, lower, upper, weights: Problem::relative_weights(&data), data, effective_size: None };
    let start: Vec<f64> = truth.iter().map(|t| t * 1.1).collect();
    let r = minimise(&problem, &start, &Options { max_iterations: 4, ..options() }, &mut model);
    let u = r.uncertainty.as_ref().unwrap_or_else(|| panic!("no uncertainty report: {}", r.termination.brief()));
    let flagged: Vec<&str> = u
        .unidentifiable
        .iter()
        .chain(&u.poorly_determined)
        .flat_map(|c| c.terms.iter().map(|(n, _)| n.as_str()))
        .collect();
    eprintln!(
        "{}; unidentifiable {:?}; poorly determined {:?}",
        r.termination.brief(),
        u.unidentifiable,
        u.poorly_determined
    );
    assert!(!flagged.is_empty(), "five volumes cannot determine eight parameters");
    assert!(r.cost.is_finite() && r.cost <= r.initial_cost);
}

/// A recorded pressure's offset δ fills the model to p − δ: the volumes at (p, δ) are those at
/// (p − δ, 0) bit for bit, and an offset that leaves a pressure ≤ 0 is a typed error.
#[test]
fn the_pressure_offset_shifts_the_filling_pressures() {
    let names = vec!["a".to_string(), "pressure_offset_kpa".to_string()];
    let recorded = [-0.3, 0.0, 0.3];
    let mut offset = FillingModel::new(coarse(), ids(&names), recorded.to_vec(), Par::Seq).unwrap();
    let shifted: Vec<f64> = recorded.iter().map(|p| p + 0.5).collect();
    let mut plain = FillingModel::new(coarse(), ids(&["a".into()]), shifted, Par::Seq).unwrap();
    assert_eq!(offset.volumes(&[0.301, -0.5]).unwrap(), plain.volumes(&[0.301]).unwrap());
    let e = offset.volumes(&[0.301, -0.2]).unwrap_err().to_string();
    assert!(e.contains("pressure_offset_kpa") && e.contains("> 0"), "{e}");
}

/// θ with `reference_scale` rescales the wall the filling is solved on: the volumes equal those
/// of a model built at that scale (the discretisation was once built only for the start's).
#[test]
fn a_reference_scale_in_theta_rebuilds_the_wall() {
    let mut fitted =
        FillingModel::new(coarse(), ids(&["reference_scale".into()]), PRESSURES.to_vec(), Par::Seq).unwrap();
    let at_one = fitted.volumes(&[1.0]).unwrap();
    let scaled = PassiveVentricle { reference_scale: 0.9, ..coarse() };
    let mut direct = FillingModel::new(scaled, vec![], PRESSURES.to_vec(), Par::Seq).unwrap();
    let want = direct.volumes(&[]).unwrap();
    assert_eq!(fitted.volumes(&[0.9]).unwrap(), want);
    // Volumes scale roughly with s³ (the pressure–strain law is scale-free): a real change.
    assert!((want[0] / at_one[0] - 0.729).abs() < 0.02, "{} vs {}", want[0], at_one[0]);
}
