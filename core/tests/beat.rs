//! One heartbeat on a coarse LV (3 × (8 × 6 + 1) particles, to keep the tests fast): the
//! phase equations hold at every step, the landmarks converge as the step tolerance tightens,
//! the loop closes with refilling, and impossible parameters end with a typed reason.

use lvcal_core::model::active::ActiveLaw;
use lvcal_core::model::cycle::{Beat, BeatFailure, Phase};
use lvcal_core::model::heart::Heart;
use lvcal_core::model::heart::HeartModel;
use lvcal_core::model::windkessel::bdf_weights;

fn coarse() -> HeartModel {
    HeartModel::thesis([3, 8, 6])
}

fn beat(lv: HeartModel) -> Beat {
    let disc = lv.discretise().unwrap();
    Heart::new(lv, disc, faer::Par::Seq).unwrap().beat()
}

/// The phase equations at every step of the beat of `lv`: the volume held in IVC and IVR, and
/// in ejection I = −V′ and C P_c′ = I − P_c/R with P_c = P − R0 I − K I|I| (the outflow's loss,
/// which Newton meets exactly, not as its linearisation), both by the step's BDF, within `tol`
/// kPa at the pressure P. Returns the largest loss K I|I| over ejection (kPa).
fn phases_hold(lv: HeartModel, tol: &dyn Fn(f64) -> f64) -> f64 {
    let b = beat(lv.clone());
    assert!(b.failure.is_none(), "{:?}", b.failure);
    let l = b.landmarks;
    let (ed, ivc, ej) = (l.end_diastole.unwrap(), l.end_ivc.unwrap(), l.end_ejection.unwrap());
    assert!((ivc.pressure_kpa - 10.0).abs() < 1e-5, "valve opens at P_open: {ivc:?}");
    let ivr = l.end_ivr.unwrap();
    assert!((ivr.pressure_kpa - 1.0).abs() < 1e-5, "IVR ends at the mitral opening, 1 kPa: {ivr:?}");
    for s in &b.trace {
        let held = match s.phase {
            Phase::Ivc => ed.volume_mm3,
            Phase::Ivr => ej.volume_mm3,
            _ => continue,
        };
        assert!(((s.volume_mm3 - held) / held).abs() < 1e-6, "{s:?}");
    }
    let wk = *lv.afterload.windkessel().unwrap();
    let ejection: Vec<_> = b.trace.iter().filter(|s| s.phase == Phase::Ejection).collect();
    let opening = b.trace.iter().rposition(|s| s.phase == Phase::Ivc).unwrap();
    let series: Vec<_> = std::iter::once(&b.trace[opening]).chain(ejection.iter().copied()).collect();
    assert!(series.len() > 5);
    let pc = |k: usize| {
        series[k].pressure_kpa
            - if k == 0 {
                0.0
            } else {
                wk.characteristic_resistance_kpa_s_per_mm3 * series[k].flow_mm3_per_s
                    + wk.outflow_loss(series[k].flow_mm3_per_s)
            }
    };
    for k in 1..series.len() {
        let h = series[k].time_s - series[k - 1].time_s;
        let c = bdf_weights(h, (k >= 2).then(|| series[k - 1].time_s - series[k - 2].time_s));
        let d =
            |f: &dyn Fn(usize) -> f64| (c[0] * f(k) + c[1] * f(k - 1) + if k >= 2 { c[2] * f(k - 2) } else { 0.0 }) / h;
        let flow = series[k].flow_mm3_per_s;
        let dv = d(&|j| series[j].volume_mm3);
        assert!(
            (flow + dv).abs() <= 1e-6 * series.iter().map(|s| s.flow_mm3_per_s.abs()).fold(0.0, f64::max),
            "I = −V′ at {k}"
        );
        // The residual as a pressure error over the step (kPa).
        let res = wk.compliance_mm3_per_kpa * d(&pc) - (flow - pc(k) / wk.resistance_kpa_s_per_mm3);
        let as_pressure = res * h / wk.compliance_mm3_per_kpa;
        let tol = tol(series[k].pressure_kpa);
        assert!(as_pressure.abs() <= tol, "Windkessel residual {as_pressure:e} kPa at step {k}");
    }
    assert!(
        ejection.last().unwrap().flow_mm3_per_s.abs()
            < 1e-3 * ejection.iter().map(|s| s.flow_mm3_per_s).fold(0.0, f64::max)
    );
    ejection.iter().map(|s| wk.outflow_loss(s.flow_mm3_per_s)).fold(0.0, f64::max)
}

#[test]
fn phases_hold_volume_and_windkessel_at_every_step() {
    // Within the Newton tolerance (cycle.newton_rtol) relative to the pressure.
    let rtol = coarse().cycle.newton_rtol;
    assert_eq!(phases_hold(coarse(), &|p| 10.0 * rtol * p.abs().max(1.0)), 0.0);
}

/// With an outflow loss (K = 10⁻¹¹ kPa·s²/mm⁶: an effective orifice of 2.3 cm²) the ejection
/// meets P = P_c + R0 I + K I|I| at every step to Newton's tolerance of the side condition,
/// rtol × the sum of its terms' sizes (up to 5·10³ kPa on this beat's shortest steps, where
/// R0 I's slope in V is large) — a loss lagged a step would miss it by K (ΔI)² ≈ 10⁻² kPa —
/// and the loss is large enough to matter.
#[test]
fn an_outflow_loss_holds_at_every_step_of_ejection() {
    let mut lv = coarse();
    let lvcal_core::model::afterload::Afterload::Windkessel(wk) = &mut lv.afterload;
    wk.outflow_loss_kpa_s2_per_mm6 = 1e-11;
    let rtol = lv.cycle.newton_rtol;
    let largest = phases_hold(lv, &|_| rtol * 5e3);
    eprintln!("largest outflow loss {largest} kPa");
    assert!(largest > 0.2, "{largest} kPa");
}

/// Landmarks against a reference at a tight tolerance: the error falls as the tolerance does.
#[test]
fn landmarks_converge_as_the_step_tolerance_tightens() {
    let run = |tol: f64| {
        let mut lv = coarse();
        lv.cycle.tolerance = tol;
        let b = beat(lv);
        assert!(b.failure.is_none(), "{:?}", b.failure);
        let l = b.landmarks;
        let d = b.durations_s();
        (
            b.trace.len(),
            [
                l.peak_pressure.unwrap().pressure_kpa,
                l.end_ejection.unwrap().volume_mm3 / 1e3,
                d[1].unwrap(),
                d[2].unwrap(),
            ],
        )
    };
    let (_, reference) = run(1e-5);
    eprintln!("reference {reference:?}");
    let errors: Vec<(usize, f64)> = [1e-2, 1e-3, 1e-4]
        .iter()
        .map(|&tol| {
            let (steps, v) = run(tol);
            let each: Vec<f64> = v.iter().zip(&reference).map(|(a, b)| ((a - b) / b).abs()).collect();
            eprintln!("  errors {each:?}");
            let e = each.iter().copied().fold(0.0, f64::max);
            eprintln!("tolerance {tol:e}: {steps} steps, landmarks {v:?}, max relative error {e:.3e}");
            (steps, e)
        })
        .collect();
    for w in errors.windows(2) {
        eprintln!(
            "observed order per step count: {:.2}",
            (w[0].1 / w[1].1).ln() / (w[1].0 as f64 / w[0].0 as f64).ln()
        );
    }
    assert!(errors.windows(2).all(|w| w[1].1 < w[0].1), "{errors:?}");
    assert!(errors[2].1 < 5e-3, "{errors:?}");
}

/// Refilling long enough for the tension to relax (t_r = m l + b grows as the fibres lengthen)
/// brings the state back to end-diastole.
#[test]
fn refilling_closes_the_loop() {
    let mut lv = coarse();
    lv.cycle.refill_s = Some(1.0);
    lv.cycle.max_time_s = 3.0;
    let b = beat(lv);
    assert!(b.failure.is_none(), "{:?}", b.failure);
    let (ed, end) = (b.landmarks.end_diastole.unwrap(), b.trace.last().unwrap());
    assert_eq!(end.phase, Phase::Refilling);
    assert!((end.pressure_kpa - ed.pressure_kpa).abs() < 1e-9);
    assert!(((end.volume_mm3 - ed.volume_mm3) / ed.volume_mm3).abs() < 0.01, "{end:?} vs {ed:?}");
}

/// Refilling through a mitral resistance (R_mv = 5·10⁻⁶ kPa·s/mm³, a stenosed valve) meets
/// P = P_a − R_mv (V − V_n)/h at every step to Newton's tolerance of the side condition — the
/// atrium's pressure the ramp's, here a constant 1 kPa (the mitral valve opens at the
/// end-diastolic pressure) — the drop is large enough to matter, and the loop still closes.
#[test]
fn a_mitral_resistance_holds_at_every_step_of_refilling() {
    let mut lv = coarse();
    lv.cycle.refill_s = Some(1.0);
    lv.cycle.max_time_s = 3.0;
    let r = 5e-6;
    lv.cycle.mitral_resistance_kpa_s_per_mm3 = r;
    let rtol = lv.cycle.newton_rtol;
    let b = beat(lv);
    assert!(b.failure.is_none(), "{:?}", b.failure);
    let start = b.trace.iter().position(|s| s.phase == Phase::Refilling).unwrap();
    let mut largest: f64 = 0.0;
    for k in start..b.trace.len() {
        let (s, before) = (&b.trace[k], &b.trace[k - 1]);
        let drop = r * (s.volume_mm3 - before.volume_mm3) / (s.time_s - before.time_s);
        // The side condition's scale: the sum of its terms' sizes.
        let scale = 2.0 * drop.abs() + 2.0 * r * s.volume_mm3 / (s.time_s - before.time_s) + 2.0;
        assert!((s.pressure_kpa - (1.0 - drop)).abs() <= 10.0 * rtol * scale, "step {k}: {s:?}");
        largest = largest.max(drop);
    }
    eprintln!("largest mitral drop {largest} kPa");
    assert!(largest > 0.1, "{largest} kPa");
    let (ed, end) = (b.landmarks.end_diastole.unwrap(), b.trace.last().unwrap());
    assert!(((end.volume_mm3 - ed.volume_mm3) / ed.volume_mm3).abs() < 0.01, "{end:?} vs {ed:?}");
}

/// The default model closes its loop without refilling (thesis 7.3.4.5): on the 363 preset
/// the ejection ends at a physiological pressure just below the unloaded volume, and IVR ends
/// at the mitral opening (the atrial pressure, 1 kPa) near the start of filling.
#[test]
fn the_default_363_beat_ends_near_the_start_of_filling() {
    let lv = HeartModel::preset_363();
    let mitral = lv.cycle.mitral_opening_kpa;
    let b = beat(lv);
    let unloaded = b.filling[0].volume_mm3;
    assert!(b.failure.is_none(), "{:?}", b.failure);
    let (es, end) = (b.landmarks.end_ejection.unwrap(), b.landmarks.end_ivr.unwrap());
    assert!((end.pressure_kpa - mitral).abs() < 1e-6, "{end:?}");
    let gap = (unloaded - end.volume_mm3) / unloaded;
    assert!((0.0..0.05).contains(&gap), "end-IVR {end:?}, unloaded {unloaded} mm³");
    // End-systolic pressure 80–120 mmHg.
    assert!((10.7..16.0).contains(&es.pressure_kpa), "{es:?}");
}

/// A wall that ejects less than down to its unloaded volume holds a positive pressure once
/// relaxed: with Table 7.2's P_end = 0 kPa its IVR never ends (the 2884 preset's `no_end`); the
/// default mitral opening at the atrial pressure (1 kPa) ends it, once the tension has relaxed
/// enough, at the end-systolic volume.
#[test]
fn ivr_ends_at_the_atrial_pressure_where_the_relaxed_wall_holds_a_positive_one() {
    let mut weak = coarse();
    weak.contraction.law =
        ActiveLaw::Guccione(lvcal_core::model::active::Guccione { t_max_kpa: 45.0, ..Default::default() });
    let b = beat(weak.clone());
    assert!(b.failure.is_none(), "{:?}", b.failure);
    let (es, end) = (b.landmarks.end_ejection.unwrap(), b.landmarks.end_ivr.unwrap());
    assert!(es.volume_mm3 > b.filling[0].volume_mm3, "ejected below the unloaded volume: {es:?}");
    assert!((end.volume_mm3 - es.volume_mm3).abs() < 1e-6 * es.volume_mm3, "{end:?} vs {es:?}");
    assert!((end.pressure_kpa - 1.0).abs() < 1e-6, "{end:?}");
    weak.cycle.mitral_opening_kpa = 0.0;
    // The failure says where the pressure stopped: the relaxed wall's, above the valve's 0 kPa.
    let failure = beat(weak).failure;
    let Some(BeatFailure::NoEnd { phase: Phase::Ivr, pressure_kpa, ends_at_kpa: Some(0.0), .. }) = failure else {
        panic!("{failure:?}")
    };
    assert!(pressure_kpa > 0.0, "{failure:?}");
    let message = failure.unwrap().to_string();
    assert!(message.contains(&format!("LV pressure {pressure_kpa:.3} kPa, the valve opens at 0.000 kPa")), "{message}");
}

#[test]
fn impossible_beats_end_with_a_typed_reason() {
    let mut weak = coarse();
    weak.contraction.law =
        ActiveLaw::Guccione(lvcal_core::model::active::Guccione { t_max_kpa: 5.0, ..Default::default() });
    assert!(matches!(beat(weak).failure, Some(BeatFailure::ValveNeverOpens { .. })));
    let mut short = coarse();
    short.cycle.max_time_s = 0.1;
    assert!(matches!(beat(short).failure, Some(BeatFailure::NoEnd { phase: Phase::Ejection, .. })));
    let mut never = coarse();
    never.cycle.mitral_opening_kpa = -50.0;
    assert!(matches!(beat(never).failure, Some(BeatFailure::NoEnd { phase: Phase::Ivr, .. })));
}

/// A beat does not depend on what the heart simulated before (a calibration's evaluations
/// must be pure functions of θ): the same model twice on one heart, with other beats in
/// between, gives bit-identical traces; and a heart switched to a model with another
/// activation beats as one prepared for that model from the start.
#[test]
fn a_beat_is_independent_of_earlier_beats() {
    let lv = coarse();
    let disc = lv.discretise().unwrap();
    let mut heart = Heart::new(lv.clone(), disc.clone(), faer::Par::Seq).unwrap();
    let first = heart.beat();
    let other = lv
        .with_parameters(&[lvcal_core::model::windkessel::WindkesselParameter::Resistance.into()], &[1.8e-4])
        .unwrap();
    heart.with_model(other).unwrap();
    heart.beat();
    let mut late = lv.clone();
    late.contraction.activation =
        lvcal_core::model::active::Activation::Linear { time_s: 0.0, per_transmural_s: 0.01, per_longitudinal_s: 0.02 };
    heart.with_model(late.clone()).unwrap();
    let switched = heart.beat();
    assert_ne!(switched.trace, first.trace);
    assert_eq!(switched.trace, Heart::new(late, disc, faer::Par::Seq).unwrap().beat().trace);
    heart.with_model(lv).unwrap();
    assert_eq!(heart.beat().trace, first.trace);
}

/// Full Newton, modified Newton on a reused factorisation and Newton–Krylov on it solve the same
/// bordered step to the same answer: from the state at 0.5 kPa (whose factorisation the reusing
/// solvers keep), a volume-controlled step to that volume + 1 ml.
#[test]
fn full_modified_and_krylov_newton_solve_the_same_bordered_step() {
    use lvcal_core::mechanics::cavity::cavity_volume;
    use lvcal_core::mechanics::solver::{NewtonSettings, SideCondition, Solver};
    let lv = coarse();
    let disc = lv.discretise().unwrap();
    let problem = lv.ventricle.problem(disc.clone());
    let h = lv.ventricle.geometry.base_height_mm;
    let volume = |u: &[f64]| cavity_volume(&disc, u, h);
    let variants = [(false, false), (true, false), (true, true)];
    let answers: Vec<(Vec<f64>, f64, usize)> = variants
        .iter()
        .map(|&(reuse, krylov)| {
            let settings =
                NewtonSettings { reuse_factorisation: reuse, krylov, rtol: 1e-10, ..lv.ventricle.newton.clone() };
            let mut solver = Solver::new(&problem, settings, faer::Par::Seq).unwrap();
            // To 0.5 kPa in two pressure steps, as the filling steps (one exact step from rest
            // overshoots into the exponential law).
            let (mut u, mut p) = (vec![0.0; disc.dofs()], 0.25);
            for target in [0.25, 0.5] {
                p = target;
                solver.solve_bordered(&problem, &mut u, &mut p, SideCondition::load(target), &volume).unwrap();
            }
            let target = volume(&u).0 + 1000.0;
            let factorisations = solver.stats.factorisations;
            solver.solve_bordered(&problem, &mut u, &mut p, SideCondition::volume(target), &volume).unwrap();
            assert!((volume(&u).0 - target).abs() < 1e-6 * target);
            (u, p, solver.stats.factorisations - factorisations)
        })
        .collect();
    let (u0, p0, full) = &answers[0];
    let scale = u0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for ((u, p, refactorised), variant) in answers.iter().zip(variants).skip(1) {
        let du = u.iter().zip(u0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(du < 1e-7 * scale, "{variant:?}: displacements differ by {du:e} (scale {scale})");
        assert!((p - p0).abs() < 1e-8 * p0.abs(), "{variant:?}: pressure {p} vs {p0}");
        eprintln!("{variant:?}: {refactorised} factorisations (full Newton: {full})");
        assert!(refactorised < full, "{variant:?} reused the factorisation: {refactorised} vs {full}");
    }
}

/// A soft wall (A = 0.041 kPa, the last release's swine fit) filled to 0.91 kPa: the exact Newton step from
/// rest overshoots by dozens of orders of magnitude (the tangent at rest does not see the
/// exponential stiffening) and is halved until it does not; before, every step cut failed.
#[test]
fn a_soft_wall_fills_at_prescribed_pressure() {
    // The 363-particle wall, at the swine fit's scale: the coarser walls happen not to overshoot.
    let mut lv = HeartModel::thesis([3, 15, 8]);
    lv.ventricle.material.a = 0.041;
    lv.ventricle.reference_scale = 0.924;
    lv.cycle.end_diastolic_pressure_kpa = 0.91;
    // The filling is what is tested: the beat after it is cut short.
    lv.cycle.max_time_s = 2e-3;
    let b = beat(lv);
    assert!(!matches!(b.failure, Some(BeatFailure::Filling { .. })), "{:?}", b.failure);
    let ed = b.filling.last().unwrap();
    assert_eq!(ed.pressure_kpa, 0.91);
    assert!(ed.volume_mm3 > 2.2 * b.filling[0].volume_mm3, "{:?}", b.filling);
}

/// Why early-IVC steps took ~20 Newton iterations: not the inexact-Newton forcing term and not
/// a nearly singular bordered system, but the exponential passive law (W = A/2 (e^Q − 1)). From
/// a guess that overshoots the strain (twice the converged displacement at 1 kPa), *exact*
/// Newton — direct solves on a fresh tangent every iteration, no Krylov — retreats by about one
/// unit of Q per iteration: the residual falls by ≈ 1/e each time, linearly, until it is near
/// the solution (a nearly singular system would not give a steady rate, and no forcing term is
/// involved). The residual after k iterations is read from the typed failure of a solve allowed
/// k iterations. The cure is not to overshoot: the beat's predictor falls back to a
/// lower-order extrapolation when the quadratic one's residual is out of scale.
#[test]
fn exact_newton_retreats_from_an_overshoot_at_the_rate_one_over_e() {
    use lvcal_core::mechanics::cavity::cavity_volume;
    use lvcal_core::mechanics::solver::{NewtonSettings, SideCondition, SolveError, Solver};
    // Supports of two spacings, where the slow steps were seen.
    let mut lv = coarse();
    lv.ventricle.discretisation.support = lvcal_core::numerics::discretisation::Support::Uniform(2.0);
    let disc = lv.discretise().unwrap();
    let problem = lv.ventricle.problem(disc.clone());
    let h = lv.ventricle.geometry.base_height_mm;
    let volume = |u: &[f64]| cavity_volume(&disc, u, h);
    let exact = NewtonSettings { reuse_factorisation: false, krylov: false, ..lv.ventricle.newton.clone() };
    let solve = |u0: &[f64], max_iterations: usize| {
        let settings = NewtonSettings { max_iterations, ..exact.clone() };
        let mut solver = Solver::new(&problem, settings, faer::Par::Seq).unwrap();
        let (mut u, mut p) = (u0.to_vec(), 1.0);
        match solver.solve_bordered(&problem, &mut u, &mut p, SideCondition::load(1.0), &volume) {
            Ok(iterations) => Err(iterations),
            Err(SolveError::NotConverged { residual, .. }) => Ok(residual),
            Err(e) => panic!("{e}"),
        }
    };
    let mut filled = vec![0.0; disc.dofs()];
    let mut solver = Solver::new(&problem, exact.clone(), faer::Par::Seq).unwrap();
    solver.solve_bordered(&problem, &mut filled, &mut 1.0, SideCondition::load(1.0), &volume).unwrap();
    let scaled = |s: f64| filled.iter().map(|x| s * x).collect::<Vec<f64>>();
    let over: Vec<f64> = (1..=8).map(|k| solve(&scaled(2.0), k).expect("still far after k iterations")).collect();
    let ratios: Vec<f64> = over.windows(2).map(|w| w[1] / w[0]).collect();
    eprintln!("overshoot: residuals {over:?}, ratios {ratios:.3?}");
    // After the first updates (which halve an overshooting step), four iterations in a row
    // contract by 1/e within 20 %.
    let e = std::f64::consts::E.recip();
    assert!(ratios[2..6].iter().all(|r| (0.8 * e..1.2 * e).contains(r)), "ratios {ratios:?} against 1/e");
}

/// The 363-particle beat with supports of two spacings: there the quadratic predictor
/// overshot the strain in early IVC, and one step took 24 Newton iterations retreating at 1/e
/// (above). The predictor now falls back to a lower order when its residual is out of scale:
/// no step takes more than 16 (14 here; the filling's first step from rest is the hardest).
#[test]
fn no_step_of_the_beat_retreats_from_an_overshooting_predictor() {
    let mut lv = HeartModel::thesis([3, 15, 8]);
    lv.ventricle.discretisation.support = lvcal_core::numerics::discretisation::Support::Uniform(2.0);
    let b = beat(lv);
    assert!(b.failure.is_none(), "{:?}", b.failure);
    let hardest = b.stats.solver.hardest_solve;
    assert!((1..=16).contains(&hardest), "the hardest step took {hardest} Newton iterations");
}

/// The atrium on the beat's clock (`cycle.atrial_pressure`): a wall that relaxes to a pressure
/// above the mitral opening's never ends IVR while the atrium waits at that pressure (the old
/// convention: `no_end`, naming both pressures); with the atrium's pressure rising past the
/// relaxed wall's, IVR ends where the two meet (to the event tolerance), every refilling step
/// is at the atrium's pressure of its time, and the refilling ends at the table's last time.
#[test]
fn a_relaxed_wall_above_the_opening_pressure_opens_when_the_atrium_rises_past_it() {
    let mut lv = coarse();
    lv.cycle.mitral_opening_kpa = -5.0;
    let waiting = beat(lv.clone());
    let Some(BeatFailure::NoEnd { phase: Phase::Ivr, pressure_kpa: relaxed, ends_at_kpa: Some(at), .. }) =
        waiting.failure
    else {
        panic!("{:?}", waiting.failure)
    };
    assert_eq!(at, -5.0);
    let closed = waiting.landmarks.end_ejection.unwrap().time_s;
    let (rise, top, end) = ((closed + 0.1, closed + 0.8), relaxed + 1.0, closed + 1.2);
    lv.cycle.atrial_pressure = Some(vec![[rise.0, -5.0], [rise.1, top], [end, top]]);
    let b = beat(lv.clone());
    assert!(b.failure.is_none(), "{:?}", b.failure);
    let opened = b.landmarks.end_ivr.unwrap();
    let tol = lv.cycle.event_tolerance * lv.cycle.aortic_opening_kpa;
    assert!((opened.pressure_kpa - lv.cycle.atrial_kpa(opened.time_s)).abs() <= tol, "{opened:?}");
    assert!(rise.0 < opened.time_s && opened.time_s < rise.1, "{opened:?} for a rise over {rise:?}");
    let refilling: Vec<_> = b.trace.iter().filter(|s| s.phase == Phase::Refilling).collect();
    assert!(refilling.len() > 5);
    for s in &refilling {
        assert!((s.pressure_kpa - lv.cycle.atrial_kpa(s.time_s)).abs() < 1e-9, "{s:?}");
    }
    assert!((refilling.last().unwrap().time_s - end).abs() < 1e-12);
}

/// An outflow inertance acts on the ventricle exactly as the Windkessel's does (their sum
/// enters each step: the beats agree bit for bit), and the catheter tells them apart: with it
/// upstream of the catheter, the ventricle runs above the catheter's pressure while the outflow
/// accelerates and below it while it decelerates, before the flow stops.
#[test]
fn an_outflow_inertance_moves_the_ventricle_as_the_arterial_one_and_the_catheter_sees_it() {
    use lvcal_core::measured::instrument::proximal_trace;
    use lvcal_core::model::afterload::Afterload;
    let l = 1e-7;
    let with = |arterial: f64, outflow: f64| {
        let mut lv = coarse();
        let Afterload::Windkessel(w) = &mut lv.afterload;
        (w.inertance_kpa_s2_per_mm3, w.outflow_inertance_kpa_s2_per_mm3) = (arterial, outflow);
        let afterload = lv.afterload;
        (beat(lv), afterload)
    };
    let ((arterial, a_load), (outflow, o_load)) = (with(l, 0.0), with(0.0, l));
    assert!(outflow.failure.is_none(), "{:?}", outflow.failure);
    assert_eq!(arterial.trace, outflow.trace);
    let ejection: Vec<usize> =
        (0..outflow.trace.len()).filter(|&k| outflow.trace[k].phase == Phase::Ejection).collect();
    let gap = |load: &Afterload, k: usize| {
        proximal_trace(&outflow.trace, load)[k].pressure_kpa - outflow.trace[k].pressure_kpa
    };
    let (first, last) = (ejection[1], *ejection.last().unwrap());
    assert!(gap(&o_load, first) < -0.1 && gap(&o_load, last) > 0.0, "{} {}", gap(&o_load, first), gap(&o_load, last));
    assert!(
        ejection.iter().all(|&k| gap(&a_load, k) == 0.0),
        "the Windkessel's inertance is downstream of the catheter"
    );
}
