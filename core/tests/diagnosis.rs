//! The diagnosis on recordings with a hidden effect (DESIGN §9): for every cause of the
//! catalogue a recording is generated with that effect at a size drawn from a seeded RNG, and
//! the diagnosis, run with the baseline model, must name it first and estimate it within two
//! standard errors; without an effect it must stay silent over many noise seeds; an effect
//! outside the catalogue must come out `unexplained`. A coarse LV keeps it fast.

use faer::Par;
use lvcal_core::calibration::beat::{BeatModel, BeatOutputs, RecordingNoise, SignalNoise};
use lvcal_core::calibration::measurement::Measurement;
use lvcal_core::calibration::objective::Objective;
use lvcal_core::calibration::optim::{EvalFailure, Evaluator, Options};
use lvcal_core::calibration::parameter::{Param, Parameter};
use lvcal_core::diagnosis::noise::estimate_correlated;
use lvcal_core::diagnosis::refinement::next_lattice;
use lvcal_core::diagnosis::report::Verdict;
use lvcal_core::diagnosis::{catalogue, diagnose, Diagnosis, DiagnosisError, Evaluators, Setup};
use lvcal_core::measured::recording::{phases, Recording};
use lvcal_core::model::cycle::StepControl;
use lvcal_core::model::heart::{HeartModel, HeartParameter};
use lvcal_core::model::parameters::Named;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use std::collections::{HashMap, HashSet};

/// Every evaluator in-process, each point it simulates recorded by objective: `again` counts
/// the simulations of a point already simulated, which a diagnosis answers from memory.
#[derive(Default)]
struct InProcess {
    seen: HashMap<String, HashSet<Vec<u64>>>,
    again: usize,
}

impl Evaluators for InProcess {
    fn evaluator(&mut self, objective: &Objective) -> Result<Box<dyn Evaluator + '_>, DiagnosisError> {
        let inner = objective.evaluator(Par::Seq)?;
        Ok(Box::new(Seen { inner, seen: self.seen.entry(objective.hash()).or_default(), again: &mut self.again }))
    }
}

/// An evaluator counting the points it is asked again.
struct Seen<'a> {
    inner: Box<dyn Evaluator + 'a>,
    seen: &'a mut HashSet<Vec<u64>>,
    again: &'a mut usize,
}

impl Evaluator for Seen<'_> {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        for p in points {
            if !self.seen.insert(p.iter().map(|x| x.to_bits()).collect()) {
                *self.again += 1;
            }
        }
        self.inner.evaluate(points)
    }
}

/// The diagnosis of `s` in-process: every batch it dispatched is counted among its
/// simulations, and within a round (a refit of the baseline starts afresh) none is of a point
/// already simulated.
fn diagnosed(s: &Setup) -> Diagnosis {
    let mut ev = InProcess::default();
    let d = diagnose(s, &mut ev, &mut |_| {}).unwrap();
    assert_eq!(d.dispatches.iter().sum::<usize>(), d.simulations, "{:?}", d.simulations_by_step);
    assert!(ev.again == 0 || !d.baseline_refits.is_empty(), "{} points simulated twice", ev.again);
    d
}

/// The coarse LV with the thesis's active, Windkessel and valve values (Tables 7.11–7.12, and
/// 7.2's P_end = 0 kPa, which this wall reaches: with those values it ejects far below its
/// unloaded volume): with them its beat ends (the defaults are chosen for the 363-particle
/// wall). With four particles
/// around, it keeps supports of two spacings along the wall, for cost: with the default
/// [2, 1.5, 1.5] the hidden inertance (seed 107) is named first and sized as well,
/// 9.913 ± 0.118 ·10⁻⁸ for 9.848 (z = +0.55), but in 531 simulations for 226. (It came out
/// 4.7 standard errors off there while the beat's outputs jumped with the parameters.) With
/// the default mitral opening (1 kPa) its IVR ends earlier and the ringing below falls short
/// of significance (p = 0.012).
fn model() -> HeartModel {
    let mut lv = HeartModel::thesis([2, 6, 4]);
    lv.ventricle.discretisation.support = lvcal_core::numerics::discretisation::Support::Uniform(2.0);
    lv.cycle.mitral_opening_kpa = 0.0;
    lv.contraction.law =
        lvcal_core::model::active::ActiveLaw::Guccione(lvcal_core::model::active::Guccione::TABLE_7_11);
    lv.afterload =
        lvcal_core::model::afterload::Afterload::Windkessel(lvcal_core::model::windkessel::Windkessel::TABLE_7_12);
    lv.cycle.step_control = StepControl::Geometric { growth: 1.25 };
    lv.cycle.initial_step_s = 1e-3;
    lv.cycle.max_step_s = 0.01;
    lv
}

/// The baseline θ: peak tension and the Windkessel's compliance and resistance.
const BASELINE: [&str; 3] = ["t_max_kpa", "compliance_mm3_per_kpa", "resistance_kpa_s_per_mm3"];

/// Noise of the generated recordings (kPa, mm³).
const NOISE: (f64, f64) = (0.05, 150.0);

/// A recording of the model's beat with `effect` ({name: value}, heart or measurement
/// parameters) switched on, sampled every 8 ms to the end of IVR, with Gaussian noise
/// (seeded). The phases are the simulated beat's.
/// A disturbance of the recorded pressure at time t, outside the model.
type Disturbance<'a> = &'a dyn Fn(f64, &mut f64);

fn recording(effect: &[(&str, f64)], outside: Option<Disturbance>, seed: u64) -> Recording {
    recording_on(model(), effect, outside, seed)
}

/// [`recording`] of the model `m`.
fn recording_on(m: HeartModel, effect: &[(&str, f64)], outside: Option<Disturbance>, seed: u64) -> Recording {
    recording_with(m, effect, outside, seed, Some(0.0))
}

/// `n` samples of noise of marginal σ `sd`: white (φ = 0) or the stationary AR(1)
/// e_i = φ e_{i−1} + a_i of a filtered catheter or a smoothed segmentation. White noise takes
/// n draws (the AR(1) generator takes n + 1), so the white recordings keep the draws — and the
/// sizes — they had before AR(1) noise was added.
fn noise(n: usize, sd: f64, phi: f64, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<f64> {
    if phi == 0.0 {
        let white = Normal::new(0.0, sd).unwrap();
        return (0..n).map(|_| white.sample(rng)).collect();
    }
    lvcal_core::diagnosis::noise::ar1(n, sd, phi, rng)
}

/// [`recording_on`] with noise of lag-one correlation `phi` in both signals, or none (`None`).
fn recording_with(
    m: HeartModel,
    effect: &[(&str, f64)],
    outside: Option<Disturbance>,
    seed: u64,
    phi: Option<f64>,
) -> Recording {
    let names: Vec<Param> = effect.iter().map(|(n, _)| id(n)).collect();
    let values: Vec<f64> = effect.iter().map(|(_, v)| *v).collect();
    let probe = BeatOutputs::series(vec![0.0], Default::default());
    let mut bm = BeatModel::new(m.clone(), names.clone(), probe, Par::Seq).unwrap();
    let beat = bm.beat(&values).unwrap();
    assert!(beat.failure.is_none(), "{effect:?}: {:?}", beat.failure);
    // The beat's end: end-IVR, or the end of refilling where the model refills.
    let end = beat.trace.last().unwrap().time_s;
    let times: Vec<f64> = (0..).map(|k| k as f64 * 0.008).take_while(|t| *t <= end).collect();
    let outputs = BeatOutputs::series(times.clone(), Default::default());
    let mut bm = BeatModel::new(m, names, outputs, Par::Seq).unwrap();
    let y = bm.outputs(&values).unwrap();
    let n = times.len();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut pressure: Vec<f64> = y[..n].to_vec();
    if let Some(f) = outside {
        for (t, p) in times.iter().zip(&mut pressure) {
            f(*t, p);
        }
    }
    let (np, nv) = match phi {
        Some(phi) => (noise(n, NOISE.0, phi, &mut rng), noise(n, NOISE.1, phi, &mut rng)),
        None => (vec![0.0; n], vec![0.0; n]),
    };
    Recording {
        phase: Some(phases(&beat.trace, &times)),
        pressure_kpa: pressure.iter().zip(np).map(|(p, e)| p + e).collect(),
        volume_mm3: y[n..].iter().zip(nv).map(|(v, e)| v + e).collect(),
        time_s: times,
        ..Recording::default()
    }
}

/// Adds the aortic catheter's trace to `rec`: the model's aortic pressure at the recording's
/// times ([`BeatOutputs`]' aortic series), with white noise of the LV catheter's σ drawn from its
/// own stream of `seed` (so the LV's and the volume's draws are the recording's), or none.
fn with_aortic(rec: &mut Recording, m: &HeartModel, effect: &[(&str, f64)], seed: u64, noisy: bool) {
    let names: Vec<Param> = effect.iter().map(|(n, _)| id(n)).collect();
    let values: Vec<f64> = effect.iter().map(|(_, v)| *v).collect();
    let times = rec.time_s.clone();
    let outputs =
        BeatOutputs { aortic_times_s: Some(times.clone()), ..BeatOutputs::series(times.clone(), Default::default()) };
    let y = BeatModel::new(m.clone(), names, outputs, Par::Seq).unwrap().outputs(&values).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1);
    let e = if noisy { noise(times.len(), NOISE.0, 0.0, &mut rng) } else { vec![0.0; times.len()] };
    let values = y[2 * times.len()..].iter().zip(e).map(|(p, e)| p + e).collect();
    let phase = rec.phase.clone();
    rec.aortic_pressure = Some(lvcal_core::measured::recording::Signal { time_s: times, values, phase });
}

/// The handle a name stands for.
fn id(name: &str) -> Param {
    Param::parse(name).unwrap()
}

/// The heart model's value of `name`.
fn value(m: &HeartModel, name: &str) -> f64 {
    m.parameter(HeartParameter::parse(name).unwrap()).unwrap()
}

/// The diagnosis of `rec` ([`diagnosed`]).
fn run(rec: Recording) -> Diagnosis {
    diagnosed(&setup(rec))
}

/// The diagnosis's setup for `rec`: the baseline θ, the whole catalogue, α = 0.01.
fn setup(rec: Recording) -> Setup {
    setup_on(model(), rec)
}

/// [`setup`] with the model `m`.
fn setup_on(m: HeartModel, rec: Recording) -> Setup {
    Setup {
        noise: None,
        measurement: Default::default(),
        // Bounds at half and twice the truth; a start a little off it, as a calibration would have.
        parameters: BASELINE
            .iter()
            .map(|n| {
                let v = value(&m, n);
                Parameter { name: id(n), start: 1.03 * v, lower: 0.5 * v, upper: 2.0 * v }
            })
            .collect(),
        model: m,
        recording: rec,
        optimiser: Options { evaluation_precision: 1e-8, eps_reduction: 1e-6, trial_batch: 2, ..Options::default() },
        causes: catalogue::all(),
        heldout: Vec::new(),
        significance: 0.01,
        fit_best: 3,
    }
}

fn summary(d: &Diagnosis) -> String {
    let c: Vec<String> = d
        .candidates
        .iter()
        .map(|c| {
            format!(
                "{} score p {:.2e} (adj {:.2e}) lr {:?} dBIC {:?} lof {:?} {:?}{}{}",
                c.cause,
                c.score.p_value,
                c.score.p_adjusted,
                c.lr.map(|t| t.p_value),
                c.delta_bic,
                c.lack_of_fit.map(|l| (l.statistic, l.p_value)),
                c.parameters.iter().map(|p| (p.value, p.std_error, p.step_left_se)).collect::<Vec<_>>(),
                c.stop_reason.as_ref().map_or(String::new(), |r| format!(" ({r})")),
                if c.theta.is_empty() {
                    String::new()
                } else {
                    format!(" theta {:?}", c.theta.iter().map(|t| (t.value, t.std_error)).collect::<Vec<_>>())
                }
            )
        })
        .collect();
    let steps: Vec<String> =
        d.forward.iter().map(|s| format!("{} on {:?} kept {}", s.added.cause, s.to, s.kept)).collect();
    let held: Vec<String> = d.baseline.held_bounds.iter().map(|h| format!("{} p {:.1e}", h.name, h.adjusted)).collect();
    let by_step: Vec<String> = d.simulations_by_step.iter().map(|s| format!("{} {}", s.step, s.simulations)).collect();
    format!(
        "{:?} cause {:?} also {:?} (forward steps {steps:?}) alt {:?}; lack of fit {:?}; noise {:?}; held {held:?}; \
         continued {}; simulations {by_step:?}\n  {}\n  {}",
        d.verdict,
        d.cause,
        d.also,
        d.alternatives,
        d.baseline.lack_of_fit,
        d.noise,
        d.baseline.continued.is_some(),
        d.baseline.misfits.join("\n  "),
        c.join("\n  ")
    )
}

/// The model `cause`'s recording is made and diagnosed with: the tests' wall, refilling for
/// 0.3 s (the pressure from the mitral opening to the end-diastolic over it) where the cause
/// acts in refilling only.
fn model_of(cause: &str) -> HeartModel {
    let mut m = model();
    if cause == "atrial_filling" {
        m.cycle.refill_s = Some(0.3);
    }
    m
}

/// Every cause with the seed its hidden size is drawn from (fixed before each test's first run;
/// the volume offset's noisy test goes through the job files, `tests/diagnose.rs`).
const HIDDEN: [(&str, u64); 19] = [
    ("pressure_offset", 102),
    ("time_lag", 103),
    ("asynchronous_activation", 114),
    ("arterial_inertance", 107),
    ("outflow_loss", 111),
    ("relaxation_rate", 112),
    ("frame_window", 113),
    ("catheter_dynamics", 115),
    ("relaxation_timing", 105),
    ("passive_stiffness", 106),
    ("pericardial_restraint", 108),
    ("reference_geometry", 110),
    ("wall_viscosity", 116),
    ("relaxation_onset", 117),
    ("relaxation_duration", 118),
    ("volume_offset", 119),
    ("epicardial_load", 120),
    ("atrial_filling", 121),
    ("outflow_inertance", 122),
];

/// The seed of `cause`'s hidden-effect test.
fn seed_of(cause: &str) -> u64 {
    HIDDEN.iter().find(|(c, _)| *c == cause).expect("a hidden cause").1
}

/// The effect of `cause` at a size drawn from `seed` within a detectable band.
fn effect(cause: &str, seed: u64) -> Vec<(&'static str, f64)> {
    let m = model();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    match cause {
        "pressure_offset" => vec![("pressure_offset_kpa", rng.random_range(0.3..0.8))],
        "time_lag" => vec![("pressure_lag_s", rng.random_range(0.006..0.015))],
        "asynchronous_activation" => vec![("activation_longitudinal_s", rng.random_range(0.015..0.035))],
        "arterial_inertance" => vec![("inertance_kpa_s2_per_mm3", rng.random_range(5e-8..1.5e-7))],
        "outflow_loss" => vec![("outflow_loss_kpa_s2_per_mm6", rng.random_range(2e-12..5e-12))],
        "outflow_inertance" => vec![("outflow_inertance_kpa_s2_per_mm3", rng.random_range(5e-8..1.5e-7))],
        "relaxation_rate" => vec![("relaxation_rate_per_s", rng.random_range(5.0..15.0))],
        "frame_window" => vec![("volume_window_s", rng.random_range(0.05..0.08))],
        "catheter_dynamics" => {
            let t = lvcal_core::measured::transducer::Transducer::of(
                rng.random_range(25.0..40.0),
                rng.random_range(0.1..0.3),
            );
            vec![("catheter_inertia_s2", t.inertia_s2), ("catheter_damping_s", t.damping_s)]
        }
        "relaxation_timing" => vec![("t0_s", value(&m, "t0_s") * rng.random_range(1.1..1.3))],
        "passive_stiffness" => vec![("a", value(&m, "a") * rng.random_range(1.3..1.8))],
        "pericardial_restraint" => vec![("pericardial_stiffness_kpa_per_mm", rng.random_range(0.05..0.15))],
        "epicardial_load" => vec![("epicardial_pressure_ratio", rng.random_range(0.05..0.15))],
        "atrial_filling" => vec![("mitral_resistance_kpa_s_per_mm3", rng.random_range(2e-6..6e-6))],
        "reference_geometry" => vec![("reference_scale", rng.random_range(1.04..1.1))],
        "wall_viscosity" => vec![("wall_viscosity_kpa_s", rng.random_range(0.05..0.15))],
        "relaxation_onset" => vec![("relaxation_delay_s", rng.random_range(0.03..0.06))],
        "relaxation_duration" => vec![("relaxation_length_independence", rng.random_range(0.05..0.2))],
        "volume_offset" => vec![("volume_offset_mm3", rng.random_range(1500.0..4000.0))],
        _ => unreachable!("{cause}"),
    }
}

/// A diagnosed hidden effect: the diagnosis and the effect's parameters as (name, truth).
struct Hidden {
    diagnosis: Diagnosis,
    effect: Vec<(&'static str, f64)>,
}

impl Hidden {
    /// The diagnosis of `cause` hidden at the size drawn from `seed`, on a recording with the
    /// tests' noise (drawn from `seed` too) or none (`noisy` false: the noise then given at its
    /// size, so the weights and standard errors are those of the noisy recording).
    fn run(cause: &str, seed: u64, noisy: bool) -> Self {
        let effect = effect(cause, seed);
        let m = model_of(cause);
        let mut rec = recording_with(m.clone(), &effect, None, seed, noisy.then_some(0.0));
        let aortic = cause == "outflow_inertance";
        if aortic {
            with_aortic(&mut rec, &m, &effect, seed, noisy);
        }
        let mut s = setup_on(m, rec);
        if !noisy {
            let white = |sd| SignalNoise { sd, kappa: 1.0, dof: None };
            let ao = aortic.then(|| white(NOISE.0));
            s.noise = Some(RecordingNoise { pressure: white(NOISE.0), volume: white(NOISE.1), aortic: ao });
        }
        if cause == "frame_window" {
            // The job assumes a window of 30 ms (at a window of zero the centred mean differs
            // from the point sample by V''W²/24: no first-order signal for the score test).
            s.measurement.volume_window_s = 0.03;
        }
        let diagnosis = diagnosed(&s);
        eprintln!(
            "{cause} {effect:?} (seed {seed}, noisy {noisy}): {} simulations\n{}",
            diagnosis.simulations,
            summary(&diagnosis)
        );
        Self { diagnosis, effect }
    }

    /// Named first, alone or with alternatives it cannot be told from.
    fn named(&self, cause: &str) -> bool {
        self.diagnosis.verdict == Verdict::Explained && self.diagnosis.cause.as_deref() == Some(cause)
    }

    /// z = (fitted − truth)/se of each hidden parameter of `cause`'s own fit; empty where it
    /// was not fitted or has no standard error.
    fn z(&self, cause: &str) -> Vec<f64> {
        self.sizes(cause).unwrap_or_default().iter().map(|(_, truth, fitted, se)| (fitted - truth) / se).collect()
    }

    /// The hidden parameters as (name, truth, fitted, standard error) from `cause`'s extended
    /// fit; `None` where it was not fitted or has no standard error.
    fn sizes(&self, cause: &str) -> Option<Vec<(&'static str, f64, f64, f64)>> {
        let c = self.diagnosis.candidates.iter().find(|c| c.cause == cause && c.fitted)?;
        self.effect
            .iter()
            .map(|(name, truth)| {
                let est = c.parameters.iter().find(|p| p.name == *name)?;
                Some((*name, *truth, est.value, est.std_error?))
            })
            .collect()
    }
}

/// A cause hidden at a size drawn from a seeded RNG within a detectable band: the diagnosis
/// names it first, alone or with alternatives it cannot be told from, and sizes it within two
/// standard errors.
fn hidden(cause: &str) {
    let h = Hidden::run(cause, seed_of(cause), true);
    assert!(h.named(cause), "{cause}: {}", summary(&h.diagnosis));
    let simulations = h.diagnosis.simulations;
    for (name, truth, fitted, se) in h.sizes(cause).expect("the named cause is fitted") {
        eprintln!("SIZE {cause}: {name} truth {truth:.6e} fitted {fitted:.6e} ± {se:.2e}, {simulations} simulations");
        assert!((fitted - truth).abs() <= 2.0 * se, "{cause}: {name} {fitted} ± {se} vs {truth}");
    }
}

// Every cause hidden in its own recording (CI runs them all, ≈ 10 min on two cores;
// `bench/diagnosis-table.sh` prints their table and the joint check Σz² for
// docs/verification.md); the measurement's volume offset also through the job files, with a
// held-out beat and on two workers (`tests/diagnose.rs`).

#[test]
fn a_hidden_pressure_offset_is_found_and_sized() {
    hidden("pressure_offset");
}

#[test]
fn a_hidden_time_lag_is_found_and_sized() {
    hidden("time_lag");
}

#[test]
fn a_hidden_activation_delay_is_found_and_sized() {
    hidden("asynchronous_activation");
}

#[test]
fn a_hidden_arterial_inertance_is_found_and_sized() {
    hidden("arterial_inertance");
}

#[test]
fn a_hidden_outflow_loss_is_found_and_sized() {
    hidden("outflow_loss");
}

/// The only hidden recording with an aortic trace: without one the outflow's inertance is the
/// Windkessel's on the LV, and the diagnosis leaves it out.
#[test]
fn a_hidden_outflow_inertance_is_found_and_sized() {
    hidden("outflow_inertance");
}

/// The rate drawn (seed and band fixed before the first run), 12.91 /s, shortens IVR by ≈ 45 ms
/// and the end-systolic volume by 14 ml: the baseline absorbs it into θ — its resistance on its
/// lower bound, its compliance halved — and the extended fit from the baseline's side stalled
/// at 12.74 /s with a lack of fit of 5.7, a ridge away from the truth's basin (a finding of the
/// previous release). The profile over ψ at the job's θ₀ ([`lvcal_core::diagnosis`], step 5)
/// starts it in the right basin.
#[test]
fn a_hidden_relaxation_rate_is_found_and_sized() {
    hidden("relaxation_rate");
}

#[test]
fn a_hidden_frame_window_is_found_and_sized() {
    hidden("frame_window");
}

#[test]
fn a_hidden_catheter_dynamics_is_found_and_sized() {
    hidden("catheter_dynamics");
}

#[test]
fn a_hidden_relaxation_timing_is_found_and_sized() {
    hidden("relaxation_timing");
}

#[test]
fn a_hidden_passive_stiffness_is_found_and_sized() {
    hidden("passive_stiffness");
}

#[test]
fn a_hidden_pericardial_restraint_is_found_and_sized() {
    hidden("pericardial_restraint");
}

/// The band (fixed before the first run): an epicardial pressure of 5–15 % of the LV's, the
/// lower half of the RV's systolic share.
#[test]
fn a_hidden_epicardial_load_is_found_and_sized() {
    hidden("epicardial_load");
}

/// The band (fixed before the first run): a mitral resistance of 2–6·10⁻⁶ kPa·s/mm³ (at 5·10⁻⁶
/// the refilling of the 3 × (8 × 6 + 1) wall drops 0.34 kPa across the valve, `core/tests/beat.rs`);
/// the recording runs through 0.3 s of refilling ([`model_of`]).
#[test]
fn a_hidden_atrial_filling_is_found_and_sized() {
    hidden("atrial_filling");
}

#[test]
fn a_hidden_reference_geometry_is_found_and_sized() {
    hidden("reference_geometry");
}

/// The band (fixed before the first run) from the effect on this wall's beat: η = 0.5 kPa·s moves
/// the pressure by up to 1.9 kPa and the volume by 5.6 ml through ejection and IVR.
#[test]
fn a_hidden_wall_viscosity_is_found_and_sized() {
    hidden("wall_viscosity");
}

/// The band (fixed before the first run): a hold of 30–60 ms at the twitch's peak, an eighth to a
/// quarter of this wall's ejection.
#[test]
fn a_hidden_relaxation_onset_is_found_and_sized() {
    hidden("relaxation_onset");
}

/// The band (fixed before the first run): ζ of 0.05–0.2 shortens this wall's relaxation
/// duration at l = 1.9 µm (t_r 0.89 s) by 33–130 ms.
#[test]
fn a_hidden_relaxation_duration_is_found_and_sized() {
    hidden("relaxation_duration");
}

/// Every cause hidden at its drawn size in a recording without noise (the noise given at the
/// tests' size, so the weights are the noisy recording's): each is named, and recovered well
/// within the standard error of the same effect in the noisy recording of its seed (the CI
/// test's): |ψ̂ − ψ| ≤ 0.1 se — what is left of a miss in the noisy test is then the noise, not
/// where the optimiser stopped. (The noise-free fit's own standard error, from its residuals, is
/// near zero.) Bound fixed before the first run; `bench/diagnosis-table.sh` prints the table.
#[test]
#[ignore = "≈ 12 min on two cores: bench/diagnosis-table.sh"]
fn every_cause_is_recovered_from_a_noise_free_recording() {
    let both: Vec<Case> =
        HIDDEN.iter().flat_map(|&(cause, seed)| [(cause, seed, true), (cause, seed, false)]).collect();
    let runs = in_pairs(both);
    let mut misses = Vec::new();
    for pair in runs.chunks(2) {
        let [((cause, _, _), noisy), (_, free)] = pair else { unreachable!("pairs") };
        let sized = |h: &Option<Hidden>| h.as_ref().filter(|h| h.named(cause)).and_then(|h| h.sizes(cause));
        let (Some(noisy_sizes), Some(free_sizes)) = (sized(noisy), sized(free)) else {
            misses.push(format!("{cause}: not named and sized in both recordings"));
            continue;
        };
        let simulations = free.as_ref().map_or(0, |h| h.diagnosis.simulations);
        for ((name, truth, fitted, _), (_, _, _, se)) in free_sizes.into_iter().zip(noisy_sizes) {
            let z = (fitted - truth) / se;
            eprintln!(
                "EXACT {cause}: {name} truth {truth:.6e} fitted {fitted:.6e} ± {se:.2e} z {z:+.4}, {simulations} simulations"
            );
            if z.abs() > 0.1 {
                misses.push(format!("{cause}: {name} z = {z:+.3}"));
            }
        }
    }
    assert!(misses.is_empty(), "{misses:#?}");
}

/// One hidden-effect run: the cause, the seed, and whether the recording is noisy.
type Case = (&'static str, u64, bool);

/// [`Hidden::run`] of every case, two at a time, in order; a run that panicked is `None`. Each
/// prints a `RUN` line as it ends.
fn in_pairs(runs: Vec<Case>) -> Vec<(Case, Option<Hidden>)> {
    two_at_a_time(&runs, |&(cause, seed, noisy)| {
        let h = std::panic::catch_unwind(|| Hidden::run(cause, seed, noisy)).ok();
        let z: Vec<String> =
            h.as_ref().map(|h| h.z(cause)).unwrap_or_default().iter().map(|z| format!("{z:+.4}")).collect();
        let named = h.as_ref().is_some_and(|h| h.named(cause));
        eprintln!("RUN {cause} seed {seed} noisy {noisy} named {named} z {}", z.join(" "));
        ((cause, seed, noisy), h)
    })
}

/// `f` of every item on two threads (the machine's two cores), results in the items' order.
fn two_at_a_time<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync + Send) -> Vec<R> {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    pool.install(|| items.par_iter().map(f).collect())
}

/// Coverage over many seeds (issue 28): every cause hidden in twenty recordings, sizes and noise
/// from seeds 2000 + 100 i + k (cause i of [`HIDDEN`], k < 20), all fixed before the first run.
/// Each run prints a `RUN` line as it ends (named first or not, z = (fitted − truth)/se of each
/// hidden parameter of the cause's own fit); `bench/diagnosis-coverage.sh` sums them per cause —
/// the share named first, the share of z within ±2 (coverage: 95.4 % if the standard errors
/// are right), the mean z (bias), Σz² against χ²'s central 99 % range — so the logs of runs over
/// parts of the catalogue (`LVCAL_COVERAGE_CAUSES=a,b`) add up. It asserts only what a working
/// diagnosis cannot miss: at least 80 % named first and 85 % covered over what ran.
/// `LVCAL_COVERAGE_SEEDS=a,b` runs only those seeds of the causes chosen — any of a cause's
/// block 2000 + 100 i + k, k < 100, so a cause's coverage can be measured past its twenty.
#[test]
#[ignore = "≈ 2 h on two cores: bench/diagnosis-coverage.sh"]
fn coverage_over_twenty_seeds_per_cause() {
    let only = std::env::var("LVCAL_COVERAGE_CAUSES").ok();
    let seeds = std::env::var("LVCAL_COVERAGE_SEEDS").ok();
    let listed: Option<Vec<u64>> = seeds.map(|s| s.split(',').map(|x| x.trim().parse().expect("a seed")).collect());
    // Cause i's seeds: its twenty, or those listed in its block 2000 + 100 i + k, k < 100.
    let seeds_of = |i: u64| -> Vec<u64> {
        let block = 2000 + 100 * i;
        listed.as_ref().map_or((block..block + 20).collect(), |l| {
            l.iter().copied().filter(|s| (block..block + 100).contains(s)).collect()
        })
    };
    let runs: Vec<Case> = HIDDEN
        .iter()
        .enumerate()
        .filter(|(_, (cause, _))| only.as_deref().is_none_or(|o| o.split(',').any(|c| c == *cause)))
        .flat_map(|(i, &(cause, _))| seeds_of(i as u64).into_iter().map(move |seed| (cause, seed, true)))
        .collect();
    let verdicts: Vec<(bool, Vec<f64>)> = in_pairs(runs)
        .into_iter()
        .map(|((cause, _, _), h)| h.map_or((false, Vec::new()), |h| (h.named(cause), h.z(cause))))
        .collect();
    let named = verdicts.iter().filter(|(n, _)| *n).count();
    let z: Vec<f64> = verdicts.iter().flat_map(|(_, z)| z.iter().copied()).collect();
    let covered = z.iter().filter(|z| z.abs() <= 2.0).count();
    assert!(named as f64 >= 0.8 * verdicts.len() as f64, "named first {named}/{}", verdicts.len());
    assert!(covered as f64 >= 0.85 * z.len() as f64, "covered {covered}/{}", z.len());
}

/// Every cause is nested: its parameters at their neutral values give back the baseline's
/// outputs bit for bit — point-sampled frames, and frames over a 30 ms window (which the frame
/// window's neutral value reads), and a beat that refills (which the atrial filling acts on).
#[test]
fn every_cause_at_its_neutral_value_is_the_baseline() {
    let windowed = Measurement { volume_window_s: 0.03, ..Measurement::default() };
    let cases =
        [(model(), 40, Measurement::default()), (model(), 40, windowed), (model_of("atrial_filling"), 80, windowed)];
    for (m, samples, measurement) in cases {
        let times: Vec<f64> = (0..samples).map(|k| k as f64 * 0.008).collect();
        let outputs = BeatOutputs::series(times, measurement);
        let theta: Vec<f64> = BASELINE.iter().map(|n| value(&m, n)).collect();
        let names: Vec<Param> = BASELINE.map(id).to_vec();
        let base =
            BeatModel::new(m.clone(), names.clone(), outputs.clone(), Par::Seq).unwrap().outputs(&theta).unwrap();
        for cause in catalogue::all() {
            let mut n = names.clone();
            let mut t = theta.clone();
            for x in &cause.parameters {
                n.push(x.parameter);
                t.push(x.neutral_value(&m, &measurement).unwrap());
            }
            let y = BeatModel::new(m.clone(), n, outputs.clone(), Par::Seq).unwrap().outputs(&t).unwrap();
            assert!(y == base, "{}: the neutral extension differs from the baseline", cause.name);
        }
    }
}

/// What fitting candidates side by side rests on (`Space::fit_side_by_side` evaluates every
/// fit over the space of θ and every ψ): a cause away from its neutral value, every other ψ
/// given at its neutral value, is that cause alone, bit for bit.
#[test]
fn a_cause_with_every_other_at_its_neutral_value_is_that_cause_alone() {
    let m = model();
    let measurement = Measurement { volume_window_s: 0.03, ..Measurement::default() };
    let outputs = BeatOutputs::series((0..40).map(|k| k as f64 * 0.008).collect(), measurement);
    let theta: Vec<f64> = BASELINE.iter().map(|n| value(&m, n)).collect();
    let mut every: Vec<_> = Vec::new();
    for x in catalogue::all().into_iter().flat_map(|c| c.parameters) {
        if !every.iter().any(|(p, _, _)| *p == x.parameter) {
            every.push((x.parameter, x.neutral_value(&m, &measurement).unwrap(), x));
        }
    }
    let evaluate = |names: Vec<Param>, t: Vec<f64>| {
        BeatModel::new(m.clone(), names, outputs.clone(), Par::Seq).unwrap().outputs(&t)
    };
    for (i, (parameter, neutral, x)) in every.iter().enumerate() {
        let (lo, hi) = x.bounds(*neutral);
        let off =
            if neutral + 0.5 * x.scale <= hi { neutral + 0.5 * x.scale } else { (neutral - 0.5 * x.scale).max(lo) };
        let alone = evaluate(
            BASELINE.map(id).into_iter().chain([*parameter]).collect(),
            theta.iter().copied().chain([off]).collect(),
        );
        let names = BASELINE.map(id).into_iter().chain(every.iter().map(|e| e.0)).collect();
        let values = theta
            .iter()
            .copied()
            .chain(every.iter().enumerate().map(|(j, e)| if j == i { off } else { e.1 }))
            .collect();
        let all = evaluate(names, values);
        assert!(alone.as_ref().ok() == all.as_ref().ok() && alone.is_ok(), "{parameter:?} at {off}: {:?}", alone.err());
    }
}

/// No effect: over `seeds` noise seeds the diagnosis says `no_misfit` in all but at most α of
/// them (with α = 0.01 and at most ten seeds, none may fail).
fn silent_without_an_effect(seeds: std::ops::Range<u64>) {
    let alarms = false_alarms(seeds.clone(), 0.0);
    eprintln!("false alarms: {} of {}", alarms.len(), seeds.end - seeds.start);
    assert!(alarms.is_empty(), "{alarms:#?}");
}

/// The noise of a long record of the same process (4000 samples, as an import estimates it
/// over a whole recording): σ̂, κ from φ̂ and σ̂²'s degrees of freedom, per signal.
fn long_record_noise(phi: f64, seed: u64) -> RecordingNoise {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut of = |sd: f64| {
        let c = estimate_correlated(&noise(4000, sd, phi, &mut rng), None).unwrap();
        SignalNoise { sd: c.noise.sd, kappa: c.kappa(), dof: Some(c.noise.dof) }
    };
    RecordingNoise { pressure: of(NOISE.0), volume: of(NOISE.1), aortic: None }
}

/// The null recordings of `seeds` (noise seed 500 + seed, no effect) whose diagnosis is not
/// `no_misfit`, with their summaries, two at a time. White noise (`phi` = 0) is estimated within
/// the beat, as the other tests do; AR(1) noise is given from a long record of the same process
/// ([`long_record_noise`]) — a beat of 40 samples cannot tell φ from the signal.
fn false_alarms(seeds: std::ops::Range<u64>, phi: f64) -> Vec<(u64, String)> {
    let seeds: Vec<u64> = seeds.collect();
    let verdicts = two_at_a_time(&seeds, |&seed| {
        let mut s = setup(recording_with(model(), &[], None, 500 + seed, Some(phi)));
        if phi != 0.0 {
            s.noise = Some(long_record_noise(phi, 10_000 + seed));
        }
        let d = diagnosed(&s);
        eprintln!("null seed {seed} (φ = {phi}): {} simulations\n{}", d.simulations, summary(&d));
        (seed, d.verdict, summary(&d))
    });
    verdicts.into_iter().filter(|(_, v, _)| *v != Verdict::NoMisfit).map(|(s, _, d)| (s, d)).collect()
}

/// The exact (Clopper–Pearson) 95 % interval of a rate of `k` in `n`.
fn rate_interval(k: usize, n: usize) -> (f64, f64) {
    use statrs::distribution::{Beta, ContinuousCDF};
    let (k, n) = (k as f64, n as f64);
    let lo = if k == 0.0 { 0.0 } else { Beta::new(k, n - k + 1.0).unwrap().inverse_cdf(0.025) };
    let hi = if k == n { 1.0 } else { Beta::new(k + 1.0, n - k).unwrap().inverse_cdf(0.975) };
    (lo, hi)
}

/// Serially correlated noise (AR(1), φ = 0.7 at the 8 ms samples, the tests' marginal σ) and no
/// effect, its noise given from a long record: the diagnosis stays silent over five seeds
/// (fixed before the first run). Before the correlated-noise handling such a recording's noise
/// read at half its size and the verdict was a false alarm (issue 28).
#[test]
fn a_null_with_correlated_noise_stays_silent() {
    let alarms = false_alarms(700..705, 0.7);
    assert!(alarms.is_empty(), "{alarms:#?}");
}

/// The false-alarm rate over a hundred null seeds each of white and AR(1) noise (`bench/
/// diagnosis-table.sh` prints it; seeds and the bound fixed before the first run): a verdict
/// other than `no_misfit` needs the lack of fit or a Holm-corrected score at α = 0.01, so its
/// rate is at most 2α; at 2 % nine or more alarms in a hundred come with probability 2·10⁻⁴.
#[test]
#[ignore = "≈ 20 min on two cores: bench/diagnosis-table.sh"]
fn the_false_alarm_rate_over_a_hundred_null_seeds() {
    for phi in [0.0, 0.7] {
        let alarms = false_alarms(1000..1100, phi);
        let (lo, hi) = rate_interval(alarms.len(), 100);
        eprintln!("NULL φ = {phi}: {} false alarms in 100, 95 % interval [{lo:.3}, {hi:.3}]", alarms.len());
        for (seed, d) in &alarms {
            eprintln!("alarm at seed {seed}: {d}");
        }
        assert!(alarms.len() <= 8, "φ = {phi}: {} alarms in 100", alarms.len());
    }
}

/// Discretisation before physiology: a recording of the same wall on the next finer lattice
/// ([3, 8, 6]), no effect, diagnosed with the coarse one. The refined lattice at the baseline
/// θ̂ takes away part of the misfit, and no cause is named for what the discretisation makes.
/// (Seed fixed before the first run.)
#[test]
fn a_finer_lattice_is_not_read_as_physiology() {
    let mut fine = model();
    fine.ventricle.discretisation.particles = next_lattice(fine.ventricle.discretisation.particles);
    let d = run(recording_on(fine, &[], None, 900));
    eprintln!("finer lattice: {} simulations, refined {:?}\n{}", d.simulations, d.baseline.refined, summary(&d));
    let r = d.baseline.refined.as_ref().expect("the baseline misfits, so its refinement is evaluated");
    assert!(r.removed > 0.0, "{r:?}");
    assert_ne!(d.verdict, Verdict::Explained, "{}", summary(&d));
}

/// Ten null seeds (fixed before the first run).
#[test]
fn without_an_effect_the_diagnosis_stays_silent_over_ten_seeds() {
    silent_without_an_effect(0..10);
}

/// An effect outside the catalogue — a catheter's ringing, a damped 30 Hz oscillation on the
/// pressure after the valve opens — is a significant misfit no candidate removes.
#[test]
fn an_effect_outside_the_catalogue_is_unexplained() {
    let ringing = |t: f64, p: &mut f64| {
        if t > 0.05 {
            *p += 0.6 * (2.0 * std::f64::consts::PI * 30.0 * (t - 0.05)).sin() * (-(t - 0.05) / 0.15).exp();
        }
    };
    let d = run(recording(&[], Some(&ringing), 900));
    eprintln!("ringing: {}", summary(&d));
    assert_eq!(d.verdict, Verdict::Unexplained, "{}", summary(&d));
    assert!(d.closest.is_some(), "names the candidate that came closest");
}

/// `s` with the baseline started 50 %, 40 % and 50 % off the truth instead of 3 %.
fn far_off(mut s: Setup) -> Setup {
    for (p, f) in s.parameters.iter_mut().zip([1.5, 0.6, 1.5]) {
        p.start *= f / 1.03;
    }
    s
}

/// A baseline stopped short of its optimum (two iterations from a start 50 % off) on a
/// recording with no effect: the extended fits improve θ, not ψ, and that gain is not blamed
/// on a cause — the baseline is refitted from the better θ̂ (each refit recorded, each from a
/// point that beat it), and the verdict names no cause. (Seed and settings fixed before the
/// first run.)
#[test]
fn a_stalled_baseline_is_refitted_and_names_no_cause() {
    let mut s = far_off(setup(recording(&[], None, 900)));
    s.optimiser.max_iterations = 2;
    let d = diagnosed(&s);
    eprintln!("stalled baseline: {} simulations, refits {:?}\n{}", d.simulations, d.baseline_refits, summary(&d));
    assert!(!d.baseline_refits.is_empty(), "the stalled baseline was not refitted: {}", summary(&d));
    assert!(d.baseline_refits.iter().all(|r| r.rss_at_neutral < r.rss_baseline));
    for r in &d.baseline_refits {
        eprintln!("before the refit from `{}`: {:?} {:?}", r.from, r.verdict_before, r.cause_before);
    }
    assert_ne!(d.verdict, Verdict::Explained, "{}", summary(&d));
}

/// A baseline the job's reduction criterion stops short (issue 28): started far off (as the
/// refit test is) with a criterion that ends the fit at the first step gaining less than 20 %,
/// the baseline stops `stalled` and is continued from there without it, to its optimum; the
/// report keeps the first stop. (Seed 961 and the settings fixed before the first run.)
#[test]
fn a_baseline_stopped_short_by_the_reduction_criterion_is_continued() {
    let mut s = far_off(setup(recording(&[], None, 961)));
    s.optimiser.eps_reduction = 0.2;
    let d = diagnosed(&s);
    let b = &d.baseline;
    eprintln!("continued {:?} → {} ({})\n{}", b.continued, b.rss, b.stop_reason, summary(&d));
    let first = b.continued.as_ref().expect("the baseline was continued");
    assert!(first.stop_reason.starts_with("stalled (reduction"), "{first:?}");
    assert!(b.rss < first.rss, "{} after {first:?}", b.rss);
    assert!(b.stop_reason.starts_with("converged"), "{}", b.stop_reason);
    assert_eq!(d.verdict, Verdict::NoMisfit, "{}", summary(&d));
}

/// A baseline held by a bound the data would pass (issue 28): the recording has no effect, but
/// the job bounds the compliance at 0.8 of its truth. The baseline ends on that bound; its
/// one-sided score says the data pull the compliance past it; the fit with the bound moved out
/// by its range's width (to 1.1 of the truth) recovers the truth within two standard errors and
/// fits at the noise; and no cause is named for what moving the bound gives. (Seed 960 and the
/// bound fixed before the first run.)
#[test]
fn a_bound_that_holds_the_baseline_is_found_and_relaxed() {
    let mut s = setup(recording(&[], None, 960));
    let truth = value(&s.model, "compliance_mm3_per_kpa");
    let c = &mut s.parameters[1];
    (c.upper, c.start) = (0.8 * truth, 0.75 * truth);
    let d = diagnosed(&s);
    let b = &d.baseline;
    eprintln!("held {:?}\nrelaxed {:?}\n{}", b.held_bounds, b.relaxed, summary(&d));
    let held = b.held_bounds.iter().find(|h| h.name == "compliance_mm3_per_kpa").expect("the compliance is held");
    assert!(held.adjusted <= 0.01, "{held:?}");
    let relaxed = b.relaxed.as_ref().expect("a relaxed fit");
    let fitted = relaxed.parameters.iter().find(|p| p.name == "compliance_mm3_per_kpa").unwrap();
    let se = fitted.std_error.expect("a standard error");
    assert!((fitted.value - truth).abs() <= 2.0 * se, "{} ± {se} for {truth}", fitted.value);
    let n = s.recording.time_s.len() * 2;
    eprintln!("relaxed: weighted RSS {} for {n} data", relaxed.rss);
    assert!(relaxed.rss < 1.5 * n as f64, "relaxed RSS {} for {n} data", relaxed.rss);
    if d.verdict == Verdict::Explained {
        let named = d.candidates.iter().find(|c| Some(&c.cause) == d.cause.as_ref()).unwrap();
        assert!(named.rss_fitted.is_some_and(|f| f < relaxed.rss), "{}", summary(&d));
    }
}

/// Two causes hidden at once — an apex → base activation delay of 20 ms and a volume offset of
/// 600 mm³ (≈ 20 of its standard errors) — are both named: one by the single-cause verdict, the
/// other by the forward step on top of it. (Sizes and seed fixed before the first run; before
/// the forward step this recording's class ended `unexplained`, the offset left in the residual.)
#[test]
fn two_causes_hidden_at_once_are_both_named() {
    let effect = [("activation_longitudinal_s", 0.02), ("volume_offset_mm3", 600.0)];
    let d = run(recording(&effect, None, 950));
    let steps: Vec<String> = d
        .forward
        .iter()
        .map(|s| format!("{} on {:?}: kept {} lr {:?} {:?}", s.added.cause, s.to, s.kept, s.added.lr, s.parameters))
        .collect();
    eprintln!(
        "two causes: {} simulations, also {:?}\n{}\n  {}",
        d.simulations,
        d.also,
        summary(&d),
        steps.join("\n  ")
    );
    assert_eq!(d.verdict, Verdict::Explained, "{}", summary(&d));
    let mut named: Vec<&str> = d.cause.iter().chain(&d.also).map(|s| s.as_str()).collect();
    named.sort();
    assert_eq!(named, ["asynchronous_activation", "volume_offset"], "{}\n{}", summary(&d), steps.join("\n"));
    // The report draws the pair's joint fit, labelled with the causes the verdict names in
    // order, not the first cause's single fit.
    let (label, drawn) = d.drawn().expect("a fitted model to draw");
    let verdict_names: Vec<&str> = d.cause.iter().chain(&d.also).map(|s| s.as_str()).collect();
    assert_eq!(label, verdict_names.join(" + "));
    let last_added = d.forward.iter().find(|s| s.added.cause == *verdict_names[verdict_names.len() - 1]);
    assert_eq!(Some(drawn), last_added.and_then(|s| s.added.model.as_deref()), "the step that added the last cause");
    assert_ne!(Some(drawn), d.candidates[0].model.as_deref(), "the joint fit differs from the single one");
}

/// What a difference Jacobian rests on: the outputs are a smooth function of the parameters at
/// the scale of its steps (√ε·x ≈ 2 µs for an activation delay of 20 ms). Twelve delays 2 µs
/// apart around seed 2203's coverage recording (range fixed before the first run): the second
/// differences of every sampled output stay below a thousandth of the noise. Before the beat's
/// retries from the last state the early-IVC step at 15–20 ms failed for some delays and not
/// others — its cut step added a grid point, so the pressure sampled at 16 ms jumped by 0.34 σ —
/// and at one delay Newton wandered to a second equilibrium (5.41 kPa for 1.68): the coverage
/// run's fits at these seeds stopped 4–6 standard errors off, with standard errors read from
/// the jumps.
#[test]
fn the_outputs_are_smooth_in_a_parameter_at_a_difference_step() {
    let d0 = effect("asynchronous_activation", 2203)[0].1;
    let delays: Vec<f64> = (-14..=-3).map(|k| d0 + k as f64 * 2e-6).collect();
    let worst = largest_second_difference("asynchronous_activation", 2203, &[], &delays);
    eprintln!("largest second difference {:.2e} σ", worst.0);
    assert!(worst.0 <= 1e-3, "second difference {:.3} σ at delay {} of 12, output {}", worst.0, worst.1, worst.2);
}

/// The largest second difference, in noise units, of the outputs sampled at `cause`'s coverage
/// recording of `seed` (its one parameter at `values`; the first `theta.len()` of the baseline
/// θ at `theta`, the rest at the recording's), with the value's index and the output's; a beat
/// that fails panics with its reason.
fn largest_second_difference(cause: &str, seed: u64, theta: &[f64], values: &[f64]) -> (f64, usize, usize) {
    let hidden = effect(cause, seed);
    let rec = recording_with(model(), &hidden, None, seed, None);
    let n = rec.time_s.len();
    let outputs = BeatOutputs::series(rec.time_s, Default::default());
    let names: Vec<Param> = BASELINE.map(id).into_iter().take(theta.len()).chain([id(hidden[0].0)]).collect();
    let mut bm = BeatModel::new(model(), names, outputs, Par::Seq).unwrap();
    let y: Vec<Vec<f64>> = values
        .iter()
        .map(|&v| {
            let at: Vec<f64> = theta.iter().copied().chain([v]).collect();
            bm.outputs(&at).unwrap_or_else(|e| panic!("{} = {v:.7}: {}", hidden[0].0, e.reason))
        })
        .collect();
    let sigma = |i: usize| if i < n { NOISE.0 } else { NOISE.1 };
    (1..y.len() - 1)
        .flat_map(|k| (0..2 * n).map(move |i| (k, i)))
        .map(|(k, i)| ((y[k + 1][i] - 2.0 * y[k][i] + y[k - 1][i]).abs() / sigma(i), k, i))
        .fold((0.0, 0, 0), |a, b| if b.0 > a.0 { b } else { a })
}

/// The pericardium's columns. The coverage bench's seed 3000 fitted k = 0.0920 ± 1.5·10⁻⁸
/// kPa/mm (truth 0.0869, z = 3·10⁵). Twelve stiffnesses 10⁻⁷ apart from the fit's 0.0920, at
/// the recording's other parameters: before the mend seven beats failed — "the aortic valve
/// never opens: IVC pressure peaked at 1.690 kPa at t = 0.0083 s" — and five ran, the step
/// after 8.21 ms landing at 8.30, 8.97 or 9.73 ms. Near 8 ms into IVC the wall's equilibrium
/// jumps to a lower pressure at the same volume (the beats that ran passed 1.708 kPa at
/// 8.97 ms, below the line through their neighbours, and agreed again from 11.26 ms), and a
/// fall of the IVC pressure was read as a twitch that peaked below P_open; now a fall before
/// the earliest twitch peak is stepped through. Second differences below a thousandth of the
/// noise, as for the activation delay.
#[test]
fn a_stiff_pericardium_leaves_the_beat_smooth_at_a_difference_step() {
    let stiffnesses: Vec<f64> = (0..12).map(|j| 0.0920 + j as f64 * 1e-7).collect();
    let worst = largest_second_difference("pericardial_restraint", 3000, &[], &stiffnesses);
    eprintln!("largest second difference {:.2e} σ", worst.0);
    assert!(worst.0 <= 1e-3, "second difference {:.3} σ at stiffness {} of 12, output {}", worst.0, worst.1, worst.2);
}

/// The pericardium's columns at a fit's θ̂ (issue 28). **Fails, and is a bench until the passive
/// filling reaches one equilibrium.** The coverage bench's seed 3010 fits k = 0.0842276 ±
/// 1.9·10⁻⁸ kPa/mm for a truth of 0.0841330 (z = +5 031) at θ̂ = (136.790 kPa, 4 470.1 mm³/kPa,
/// 8.1130·10⁻⁵ kPa·s/mm³), where twelve stiffnesses 10⁻⁶ apart give one beat, the fifth,
/// filled to 87 043 mm³ where its neighbours fill to 85 004: from 0.4 kPa on its filling
/// (no Newton step failed) follows another equilibrium of the same pressure (57 833 mm³ for
/// 57 327) than the fillings whose steps were cut (2, 3 and 9 failures) — the coarse wall under
/// a stiff pericardium has two, and which one a load path reaches turns on whether a step's
/// Newton fails. A difference column across it reads the 2 ml as slope.
#[test]
#[ignore = "fails (the filling has two equilibria): cargo test --release -p lvcal-core --test diagnosis -- --ignored a_stiff_pericardium_at"]
fn a_stiff_pericardium_at_a_fits_theta_leaves_the_beat_smooth() {
    let theta = [136.78962891256438, 4470.111642119615, 8.113032694179223e-5];
    let stiffnesses: Vec<f64> = (0..12).map(|j| 0.08422755692943094 + j as f64 * 1e-6).collect();
    let worst = largest_second_difference("pericardial_restraint", 3010, &theta, &stiffnesses);
    eprintln!("largest second difference {:.2e} σ", worst.0);
    assert!(worst.0 <= 1e-3, "second difference {:.3} σ at stiffness {} of 12, output {}", worst.0, worst.1, worst.2);
}
