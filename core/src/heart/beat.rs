//! The beat of a [`HeartModel`] in time (chapters 3.5–3.6, 5.3–5.4; DESIGN §5–§6).
//!
//! Every step solves displacement and pressure together ([`Solver::solve_bordered`]): at fixed
//! volume in IVC and IVR, with the implicitly discretised afterload P = a + bV during ejection,
//! at prescribed pressure in filling and refilling. Steps adapt to an error estimate — the
//! distance between the converged (P, V) and their extrapolation from the last steps (the
//! trace's curvature) — or follow a fixed geometric schedule, and shrink when Newton fails;
//! events (valve opening and closing, mitral opening) are located inside the step by regula
//! falsi on the step length.

use super::{FillingKey, HeartModel};
use crate::active::{Contracting, FibreSite};
use crate::cavity::{cavity_volume, PvPoint};
use crate::cycle::{peak, Beat, BeatFailure, Landmark, Phase, Sample, StepControl};
use crate::discretisation::Discretisation;
use crate::solver::{NewtonSettings, SideCondition, Solver};
use crate::statics::Problem;
use crate::ventricle::VentricleError;
use crate::windkessel::History;
use faer::Par;
use std::sync::Arc;

/// A heart model prepared for beats: discretisation, passive laws, fibre sites, pattern and symbolic
/// factorisation, all reused by every beat (and every parameter set with the same geometry).
#[derive(Debug)]
pub struct Heart {
    lv: HeartModel,
    disc: Arc<Discretisation>,
    passive: Problem,
    sites: Arc<Vec<Option<FibreSite>>>,
    solver: Solver,
    /// The last end-diastolic state, under the key of what it depends on.
    filled: Option<(FillingKey, Vec<PvPoint>, State)>,
}

/// What a step of a phase depends on besides the state.
struct PhaseContext {
    phase: Phase,
    /// Windkessel histories of V and P_c.
    volume: History,
    capacitor: History,
    /// The volume held in IVC and IVR (mm³).
    fixed_volume: f64,
    /// Start and end of refilling (s).
    refill: (f64, f64),
}

/// A converged state of the beat.
#[derive(Clone, Debug)]
struct State {
    t: f64,
    u: Vec<f64>,
    p: f64,
    v: f64,
    flow: f64,
    capacitor: f64,
}

impl Heart {
    /// Prepares `lv` on the discretisation `disc` (from [`HeartModel::discretise`]).
    pub fn new(lv: HeartModel, disc: Arc<Discretisation>, par: Par) -> Result<Self, VentricleError> {
        lv.validate()?;
        let wall = &lv.ventricle;
        let passive = wall.problem(disc.clone());
        let mut solver = Solver::new(&passive, wall.newton.clone(), par)?;
        solver.settings.rtol = lv.cycle.newton_rtol;
        let sites = fibre_sites(&lv, &disc);
        Ok(Self { lv, disc, passive, sites, solver, filled: None })
    }

    /// The same heart with other model parameters (same geometry and discretisation): reuses
    /// the discretisation, pattern and symbolic factorisation.
    pub fn with_model(&mut self, lv: HeartModel) -> Result<(), VentricleError> {
        lv.validate()?;
        self.passive = lv.ventricle.problem(self.disc.clone());
        self.solver.settings = NewtonSettings { rtol: lv.cycle.newton_rtol, ..lv.ventricle.newton.clone() };
        let (old, new) = (&self.lv, &lv);
        let same_sites = old.ventricle.fibres == new.ventricle.fibres
            && (old.contraction.activation, old.contraction.rest_sarcomere_um)
                == (new.contraction.activation, new.contraction.rest_sarcomere_um);
        if !same_sites {
            self.sites = fibre_sites(&lv, &self.disc);
        }
        self.lv = lv;
        Ok(())
    }

    /// The model.
    pub fn model(&self) -> &HeartModel {
        &self.lv
    }

    /// The discretisation.
    pub fn discretisation(&self) -> &Arc<Discretisation> {
        &self.disc
    }

    /// The problem at time `t` (s since end-diastole).
    fn problem_at(&self, t: f64) -> Problem {
        let material = Contracting {
            passive: self.passive.material.clone(),
            sites: self.sites.clone(),
            law: self.lv.contraction.law,
            time_s: t,
        };
        Problem { material: Arc::new(material), ..self.passive.clone() }
    }

    fn volume(&self, u: &[f64]) -> f64 {
        cavity_volume(&self.disc, u, self.lv.ventricle.geometry.base_height_mm).0
    }

    /// Simulates one beat; a beat that cannot complete carries its [`BeatFailure`].
    pub fn beat(&mut self) -> Beat {
        let mut beat = Beat::default();
        // A beat is a pure function of the model: nothing carries over from an earlier beat.
        self.solver.stats = Default::default();
        self.solver.forget_factorisation();
        let outcome = self.run(&mut beat);
        beat.failure = outcome.err();
        beat.stats.solver = self.solver.stats;
        if let Some(peak) = peak(&beat.trace) {
            beat.landmarks.peak_pressure = Some(peak);
        }
        beat
    }

    fn run(&mut self, beat: &mut Beat) -> Result<(), BeatFailure> {
        let key = self.lv.filling_key();
        let mut state = match &self.filled {
            Some((k, curve, state)) if *k == key => {
                beat.filling = curve.clone();
                state.clone()
            }
            _ => {
                let state = self.fill(beat)?;
                self.filled = Some((key, beat.filling.clone(), state.clone()));
                state
            }
        };
        // The systole starts from a fresh factorisation whether or not the filling was just
        // computed, so a beat does not depend on what the heart simulated before.
        self.solver.forget_factorisation();
        let mark = |beat: &mut Beat, name: &str, s: &State| {
            beat.states.push((name.to_string(), s.u.clone()));
            Landmark { time_s: s.t, pressure_kpa: s.p, volume_mm3: s.v }
        };
        beat.landmarks.end_diastole = Some(mark(beat, "end_diastole", &state));
        beat.trace.push(sample(&state, Phase::Ivc));
        for phase in [Phase::Ivc, Phase::Ejection, Phase::Ivr] {
            state = self.phase(beat, phase, state)?;
            let l = Some(mark(beat, phase_end(phase), &state));
            match phase {
                Phase::Ivc => beat.landmarks.end_ivc = l,
                Phase::Ejection => beat.landmarks.end_ejection = l,
                _ => beat.landmarks.end_ivr = l,
            }
        }
        if self.lv.cycle.refill_s.is_some() {
            self.phase(beat, Phase::Refilling, state)?;
        }
        Ok(())
    }

    /// Quasi-static filling to the end-diastolic pressure.
    fn fill(&mut self, beat: &mut Beat) -> Result<State, BeatFailure> {
        let c = &self.lv.cycle;
        let (edp, n) = (c.end_diastolic_pressure_kpa, c.filling_steps);
        let mut u = vec![0.0; self.disc.dofs()];
        let mut p = 0.0;
        beat.filling.push(PvPoint { pressure_kpa: 0.0, volume_mm3: self.volume(&u) });
        let (disc, h) = (self.disc.clone(), self.lv.ventricle.geometry.base_height_mm);
        let volume = |u: &[f64]| cavity_volume(&disc, u, h);
        let problem = self.problem_at(0.0);
        // Pressure steps edp/n, halved (up to the Newton settings' max_cuts times) where Newton
        // fails; a secant predictor from the last two converged steps.
        let mut previous: Option<(f64, Vec<f64>)> = None;
        let (mut increment, mut cuts) = (edp / n as f64, 0);
        while p < edp {
            let target = (p + increment).min(edp);
            let mut trial: Vec<f64> = match &previous {
                Some((p0, u0)) => {
                    let w = (target - p) / (p - p0);
                    u.iter().zip(u0).map(|(a, b)| a + w * (a - b)).collect()
                }
                None => u.clone(),
            };
            let mut pt = target;
            match self.solver.solve_bordered(&problem, &mut trial, &mut pt, SideCondition::load(target), &volume) {
                Ok(_) => {
                    previous = Some((p, std::mem::replace(&mut u, trial)));
                    p = target;
                    let on_grid = (p * n as f64 / edp - (p * n as f64 / edp).round()).abs() < 1e-9;
                    if on_grid {
                        beat.filling.push(PvPoint { pressure_kpa: p, volume_mm3: self.volume(&u) });
                    }
                    beat.stats.steps += 1;
                }
                Err(e) => {
                    cuts += 1;
                    beat.stats.rejected_steps += 1;
                    if cuts > self.lv.ventricle.newton.max_cuts {
                        return Err(BeatFailure::Filling { message: e.to_string() });
                    }
                    increment *= 0.5;
                }
            }
        }
        let v = self.volume(&u);
        Ok(State { t: 0.0, u, p, v, flow: 0.0, capacitor: p })
    }

    /// Steps one phase from `start` until its event; returns the state at the event.
    fn phase(&mut self, beat: &mut Beat, phase: Phase, start: State) -> Result<State, BeatFailure> {
        let c = self.lv.cycle.clone();
        let p_scale = c.aortic_opening_kpa.abs().max(1.0);
        let v_scale = start.v.abs().max(1.0);
        let mut ctx = PhaseContext {
            phase,
            volume: History::start(start.v),
            capacitor: History::start(start.capacitor),
            fixed_volume: start.v,
            refill: (start.t, start.t + c.refill_s.unwrap_or(0.0)),
        };
        let t_end_refill = ctx.refill.1;
        let mut now = start;
        // Up to two accepted states before `now` in this phase, oldest first.
        let mut past: Vec<State> = Vec::new();
        let mut h = c.initial_step_s;
        // The geometric schedule: the next scheduled time and step; a Newton failure cuts the
        // step towards it, and the schedule resumes once the cut step converges.
        let (mut scheduled_h, mut scheduled_t) = (c.initial_step_s, now.t + c.initial_step_s);
        let mut peak_kpa = now.p;
        // Flow scale: the largest flow so far, at least EDV per 0.25 s.
        let mut flow_scale = v_scale / 0.25;
        let event = |s: &State| match phase {
            Phase::Ivc => (s.p - c.aortic_opening_kpa) / p_scale,
            Phase::Ejection => -s.flow / v_scale,
            Phase::Ivr => (c.mitral_opening_kpa - s.p) / p_scale,
            _ => s.t - t_end_refill,
        };
        loop {
            if now.t >= c.max_time_s {
                return Err(BeatFailure::NoEnd { phase, time_s: now.t });
            }
            if let StepControl::Geometric { .. } = c.step_control {
                h = h.min(scheduled_t - now.t);
            }
            h = h.min(c.max_step_s).min(c.max_time_s - now.t + c.min_step_s);
            if phase == Phase::Refilling {
                h = h.min(t_end_refill - now.t);
            }
            let trial = match self.step(&ctx, &now, &past, h) {
                Ok(s) => s,
                Err(()) => {
                    beat.stats.rejected_steps += 1;
                    h *= 0.5;
                    if h < c.min_step_s {
                        return Err(BeatFailure::NotConverged { phase, time_s: now.t });
                    }
                    continue;
                }
            };
            if trial.v <= 0.0 {
                return Err(BeatFailure::NegativeVolume { phase, time_s: trial.t });
            }
            // Local error from the distance to the extrapolation through the last steps (Milne's
            // device): ≈ 0.2 × it for the quadratic (BDF2's error constant 2/9 against the
            // extrapolation's 1), h/(h + h₁) × it for the linear one.
            let (err, order) = match past.len() {
                0 => (0.0, 1),
                n => {
                    let w = extrapolation_weights(&past, &now, trial.t);
                    let at = |f: &dyn Fn(&State) -> f64| {
                        past.iter().chain([&now]).zip(&w).map(|(s, w)| w * f(s)).sum::<f64>()
                    };
                    let mut d =
                        ((trial.p - at(&|s| s.p)) / p_scale).abs().max(((trial.v - at(&|s| s.v)) / v_scale).abs());
                    if phase == Phase::Ejection {
                        // The end of ejection is where the flow vanishes: resolve the flow too.
                        d = d.max(((trial.flow - at(&|s| s.flow)) / flow_scale).abs());
                    }
                    if n == 1 {
                        (d * h / (trial.t - past[0].t), 2)
                    } else {
                        (0.2 * d, 3)
                    }
                }
            };
            let factor = |err: f64| 0.9 * (c.tolerance / err).powf(1.0 / order as f64);
            let adaptive = c.step_control == StepControl::Adaptive;
            if adaptive && err > c.tolerance && h > 2.0 * c.min_step_s {
                beat.stats.rejected_steps += 1;
                h *= factor(err).clamp(0.2, 0.9);
                continue;
            }
            let done = event(&trial) >= 0.0;
            let accepted = if done && phase != Phase::Refilling {
                self.locate(beat, &ctx, &now, &past, (h, c.event_tolerance), &event)?
            } else {
                trial
            };
            if phase == Phase::Ivc {
                if accepted.p < now.p && accepted.t > self.lv.cycle.initial_step_s && !done {
                    return Err(BeatFailure::ValveNeverOpens { time_s: now.t, peak_kpa });
                }
                peak_kpa = peak_kpa.max(accepted.p);
            }
            let hh = accepted.t - now.t;
            ctx.volume = ctx.volume.advance(accepted.v, hh);
            ctx.capacitor = ctx.capacitor.advance(accepted.capacitor, hh);
            beat.trace.push(sample(&accepted, phase));
            beat.stats.steps += 1;
            flow_scale = flow_scale.max(accepted.flow.abs());
            past.push(std::mem::replace(&mut now, accepted));
            if past.len() > 2 {
                past.remove(0);
            }
            if done {
                return Ok(now);
            }
            match c.step_control {
                StepControl::Adaptive => h *= if err > 0.0 { factor(err) } else { 2.0 }.clamp(0.5, 2.0),
                StepControl::Geometric { growth } => {
                    if now.t >= scheduled_t - c.min_step_s {
                        scheduled_h = (scheduled_h * growth).min(c.max_step_s);
                        scheduled_t += scheduled_h;
                    }
                    h = scheduled_t - now.t;
                }
            }
        }
    }

    /// Finds the step length at which the event function crosses zero (Illinois regula falsi
    /// on the step length; every trial is a full solve from `now`).
    fn locate(
        &mut self,
        beat: &mut Beat,
        ctx: &PhaseContext,
        now: &State,
        past: &[State],
        (h_hi, tol): (f64, f64),
        event: &dyn Fn(&State) -> f64,
    ) -> Result<State, BeatFailure> {
        let failed = |_| BeatFailure::NotConverged { phase: ctx.phase, time_s: now.t };
        let (mut lo, mut g_lo) = (0.0, event(now));
        let mut hi = h_hi;
        let mut best = self.step(ctx, now, past, hi).map_err(failed)?;
        let mut g_hi = event(&best);
        let mut side = 0;
        for _ in 0..60 {
            if g_hi.abs() <= tol || hi - lo <= 1e-12 {
                break;
            }
            let h = lo + (hi - lo) * g_lo / (g_lo - g_hi);
            let h = if h.is_finite() && h > lo && h < hi { h } else { 0.5 * (lo + hi) };
            beat.stats.event_solves += 1;
            let s = self.step(ctx, now, past, h).map_err(failed)?;
            let g = event(&s);
            if g >= 0.0 {
                (hi, g_hi, best) = (h, g, s);
                if side == 1 {
                    g_lo *= 0.5;
                }
                side = 1;
            } else {
                (lo, g_lo) = (h, g);
                if side == -1 {
                    g_hi *= 0.5;
                }
                side = -1;
                if g.abs() <= tol {
                    best = s;
                    break;
                }
            }
        }
        Ok(best)
    }

    /// One step of length `h` from `now`; Err(()) when Newton fails.
    fn step(&mut self, ctx: &PhaseContext, now: &State, past: &[State], h: f64) -> Result<State, ()> {
        let t = now.t + h;
        let c = &self.lv.cycle;
        // Predictor: extrapolation through the last states.
        let w = extrapolation_weights(past, now, t);
        let states: Vec<&State> = past.iter().chain([now]).collect();
        let mut u = vec![0.0; now.u.len()];
        for (s, w) in states.iter().zip(&w) {
            for (a, b) in u.iter_mut().zip(&s.u) {
                *a += w * b;
            }
        }
        let mut p = states.iter().zip(&w).map(|(s, w)| w * s.p).sum();
        let afterload = self.lv.afterload;
        let relation = afterload.step(h, &ctx.volume, &ctx.capacitor);
        let side = match ctx.phase {
            Phase::Ivc | Phase::Ivr => SideCondition::volume(ctx.fixed_volume),
            Phase::Ejection => {
                let (a, b) = afterload.pressure(&relation);
                SideCondition::affine(a, b)
            }
            _ => {
                let (p0, p1, (t0, t1)) = (c.mitral_opening_kpa, c.end_diastolic_pressure_kpa, ctx.refill);
                SideCondition::load(p0 + (p1 - p0) * ((t - t0) / (t1 - t0)).min(1.0))
            }
        };
        let problem = self.problem_at(t);
        let (disc, height) = (self.disc.clone(), self.lv.ventricle.geometry.base_height_mm);
        self.solver
            .solve_bordered(&problem, &mut u, &mut p, side, &|u| cavity_volume(&disc, u, height))
            .map_err(|_| ())?;
        let v = self.volume(&u);
        let (flow, capacitor) = match ctx.phase {
            Phase::Ejection => (relation.flow.0 + relation.flow.1 * v, relation.capacitor.0 + relation.capacitor.1 * v),
            Phase::Refilling => (relation.flow.0 + relation.flow.1 * v, p),
            _ => (0.0, p),
        };
        Ok(State { t, u, p, v, flow, capacitor })
    }
}

/// The fibre, sarcomere rest length and activation time at every point that carries active
/// stress.
fn fibre_sites(lv: &HeartModel, disc: &Discretisation) -> Arc<Vec<Option<FibreSite>>> {
    let wall = &lv.ventricle;
    Arc::new(crate::active::sites(disc, |p| FibreSite {
        fibre: wall.fibres.frame(&wall.geometry, [p.xi[0], p.xi[1].max(1e-9), p.xi[2]]).column(0).into_owned(),
        rest_length_um: lv.contraction.sarcomere_rest_length(p.xi[0]),
        activation_s: lv.contraction.activation.at(p.xi[0], p.xi[1]),
    }))
}

/// Lagrange weights at time `t` over the states `past` then `now` (polynomial extrapolation).
fn extrapolation_weights(past: &[State], now: &State, t: f64) -> Vec<f64> {
    let times: Vec<f64> = past.iter().chain([now]).map(|s| s.t).collect();
    (0..times.len())
        .map(|j| (0..times.len()).filter(|&k| k != j).map(|k| (t - times[k]) / (times[j] - times[k])).product())
        .collect()
}

fn sample(s: &State, phase: Phase) -> Sample {
    Sample { time_s: s.t, pressure_kpa: s.p, volume_mm3: s.v, flow_mm3_per_s: s.flow, phase }
}

fn phase_end(phase: Phase) -> &'static str {
    match phase {
        Phase::Ivc => "end_ivc",
        Phase::Ejection => "end_ejection",
        Phase::Ivr => "end_ivr",
        _ => "end_refilling",
    }
}
