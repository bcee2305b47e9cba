//! The beat of a [`HeartModel`] in time (chapters 3.5–3.6, 5.3–5.4; DESIGN §5–§6).
//!
//! Every step solves displacement and pressure together ([`Solver::solve_bordered`]): at fixed
//! volume in IVC and IVR, with the implicitly discretised afterload P = a + bV during ejection,
//! at prescribed pressure in filling and refilling (through a mitral resistance, where the
//! cycle has one: P = P_a − R_mv V′ by backward Euler). Steps adapt to an error estimate — the
//! distance between the converged (P, V) and their extrapolation from the last steps (the
//! trace's curvature) — or follow a fixed geometric schedule, and shrink when Newton fails;
//! events (valve opening and closing, mitral opening) are located inside the step by regula
//! falsi on the step length.

use super::steps::{error_estimate, extrapolation_weights, Scales, Schedule, State};
use super::{FillingKey, HeartModel};
use crate::mechanics::cavity::{cavity_volume, PvPoint};
use crate::mechanics::material::dashpot::Dashpot;
use crate::mechanics::material::MaterialField;
use crate::mechanics::solver::{load_steps, norm, NewtonSettings, SideCondition, Solver};
use crate::mechanics::statics::Problem;
use crate::model::active::{ActiveLaw, Contracting, FibreSite};
use crate::model::cycle::{peak, Beat, BeatFailure, Landmark, LandmarkKind, Phase, Sample};
use crate::model::ventricle::VentricleError;
use crate::model::windkessel::History;
use crate::numerics::discretisation::Discretisation;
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
    par: Par,
    /// The last end-diastolic state, under the key of what it depends on.
    filled: Option<(FillingKey, Vec<PvPoint>, State)>,
}

/// What a step of a phase depends on besides the state.
struct PhaseContext {
    phase: Phase,
    /// Windkessel histories of V, P_c and the outflow I.
    volume: History,
    capacitor: History,
    flow: History,
    /// The volume held in IVC and IVR (mm³).
    fixed_volume: f64,
    /// Start and end of refilling (s).
    refill: (f64, f64),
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
        Ok(Self { lv, disc, passive, sites, solver, par, filled: None })
    }

    /// The same heart with other model parameters: reuses the discretisation, pattern and
    /// symbolic factorisation while the reference wall and its discretisation stay the same,
    /// and builds them anew when they do not (a fit of the reference geometry's scale).
    pub fn with_model(&mut self, lv: HeartModel) -> Result<(), VentricleError> {
        lv.validate()?;
        let (old, new) = (&self.lv.ventricle, &lv.ventricle);
        if (old.reference(), &old.discretisation) != (new.reference(), &new.discretisation) {
            let disc = lv.discretise()?;
            *self = Self::new(lv, disc, self.par)?;
            return Ok(());
        }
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
    /// Over a time step (`step`: the displacement it starts from and its length h, s) a
    /// viscous wall adds its dashpot, from that displacement's strains.
    fn problem_at(&self, t: f64, step: Option<(&[f64], f64)>) -> Problem {
        let material: Arc<dyn MaterialField> = Arc::new(Contracting {
            passive: self.passive.material.clone(),
            sites: self.sites.clone(),
            law: self.lv.contraction.law,
            time_s: t,
        });
        let eta = self.lv.ventricle.wall_viscosity_kpa_s;
        let material = match step {
            Some((u, h)) if eta > 0.0 => Arc::new(Dashpot::over_step(material, eta, h, &self.disc, u)),
            _ => material,
        };
        Problem { material, ..self.passive.clone() }
    }

    fn volume(&self, u: &[f64]) -> f64 {
        cavity_volume(&self.disc, u, self.lv.ventricle.reference().base_height_mm).0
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
        let mark = |beat: &mut Beat, kind: LandmarkKind, s: &State| {
            beat.states.push((kind, s.u.clone()));
            beat.landmarks.set(kind, Landmark { time_s: s.t, pressure_kpa: s.p, volume_mm3: s.v });
        };
        mark(beat, LandmarkKind::EndDiastole, &state);
        beat.trace.push(sample(&state, Phase::Ivc));
        let ends = [
            (Phase::Ivc, LandmarkKind::EndIvc),
            (Phase::Ejection, LandmarkKind::EndEjection),
            (Phase::Ivr, LandmarkKind::EndIvr),
        ];
        for (phase, end) in ends {
            state = self.phase(beat, phase, state)?;
            mark(beat, end, &state);
        }
        if self.lv.cycle.refill_end_s(state.t).is_some_and(|end| end > state.t) {
            self.phase(beat, Phase::Refilling, state)?;
        }
        Ok(())
    }

    /// Quasi-static filling to the end-diastolic pressure in `filling_steps` equal pressure
    /// steps ([`load_steps`]), each a bordered solve at prescribed pressure.
    fn fill(&mut self, beat: &mut Beat) -> Result<State, BeatFailure> {
        let c = &self.lv.cycle;
        let (edp, n) = (c.end_diastolic_pressure_kpa, c.filling_steps);
        let (increment, mut targets, mut p) = (edp / n as f64, Vec::with_capacity(n), 0.0);
        while p < edp {
            p = (p + increment).min(edp);
            targets.push(p);
        }
        let (disc, h) = (self.disc.clone(), self.lv.ventricle.reference().base_height_mm);
        let volume = |u: &[f64]| cavity_volume(&disc, u, h);
        let problem = self.problem_at(0.0, None);
        let stats = &mut beat.stats;
        let solver = &mut self.solver;
        let reached = load_steps(vec![0.0; disc.dofs()], &targets, self.lv.ventricle.newton.max_cuts, |p, u| {
            let mut pt = p;
            let out = solver.solve_bordered(&problem, u, &mut pt, SideCondition::load(p), &volume);
            match out {
                Ok(_) => stats.steps += 1,
                Err(_) => stats.rejected_steps += 1,
            }
            out
        })
        .map_err(|stuck| BeatFailure::Filling { message: stuck.error.to_string() })?;
        beat.filling.push(PvPoint { pressure_kpa: 0.0, volume_mm3: volume(&vec![0.0; disc.dofs()]).0 });
        for (p, (u, _)) in targets.iter().zip(&reached) {
            beat.filling.push(PvPoint { pressure_kpa: *p, volume_mm3: volume(u).0 });
        }
        let (u, _) = reached.into_iter().last().expect("at least one filling step");
        let v = volume(&u).0;
        Ok(State { t: 0.0, u, p: edp, v, flow: 0.0, capacitor: edp })
    }

    /// Steps one phase from `start` until its event; returns the state at the event.
    fn phase(&mut self, beat: &mut Beat, phase: Phase, start: State) -> Result<State, BeatFailure> {
        let c = self.lv.cycle.clone();
        let mut scales = Scales::new(&c, &start);
        let mut ctx = PhaseContext {
            phase,
            volume: History::start(start.v),
            capacitor: History::start(start.capacitor),
            flow: History::start(start.flow),
            fixed_volume: start.v,
            refill: (start.t, c.refill_end_s(start.t).unwrap_or(start.t)),
        };
        let t_end_refill = (phase == Phase::Refilling).then_some(ctx.refill.1);
        let mut schedule = Schedule::start(&c, start.t);
        let mut now = start;
        // Up to two accepted states before `now` in this phase, oldest first.
        let mut past: Vec<State> = Vec::new();
        let mut peak_kpa = now.p;
        let rising_until = self.twitch_rising_until();
        let event = |s: &State| match phase {
            Phase::Ivc => (s.p - c.aortic_opening_kpa) / scales.pressure,
            Phase::Ejection => -s.flow / scales.volume,
            Phase::Ivr => (c.atrial_kpa(s.t) - s.p) / scales.pressure,
            _ => s.t - ctx.refill.1,
        };
        loop {
            if now.t >= c.max_time_s {
                let ends_at_kpa = match phase {
                    Phase::Ivc => Some(c.aortic_opening_kpa),
                    Phase::Ivr => Some(c.atrial_kpa(now.t)),
                    _ => None,
                };
                return Err(BeatFailure::NoEnd { phase, time_s: now.t, pressure_kpa: now.p, ends_at_kpa });
            }
            let h = schedule.next(&c, now.t, t_end_refill);
            let Ok(trial) = self.step(&ctx, &now, &past, h) else {
                beat.stats.rejected_steps += 1;
                if !schedule.cut(&c) {
                    return Err(BeatFailure::NotConverged { phase, time_s: now.t });
                }
                continue;
            };
            if trial.v <= 0.0 {
                return Err(BeatFailure::NegativeVolume { phase, time_s: trial.t });
            }
            let estimate = error_estimate(&past, &now, &trial, h, phase, &scales);
            if schedule.rejects(&c, estimate) {
                beat.stats.rejected_steps += 1;
                continue;
            }
            let done = event(&trial) >= 0.0;
            let accepted = if done && phase != Phase::Refilling {
                self.locate(beat, &ctx, &now, &past, (h, c.event_tolerance), &event)?
            } else {
                trial
            };
            if phase == Phase::Ivc {
                if accepted.p < now.p && accepted.t > c.initial_step_s.max(rising_until) && !done {
                    return Err(BeatFailure::ValveNeverOpens { time_s: now.t, peak_kpa });
                }
                peak_kpa = peak_kpa.max(accepted.p);
            }
            let hh = accepted.t - now.t;
            ctx.volume = ctx.volume.advance(accepted.v, hh);
            ctx.capacitor = ctx.capacitor.advance(accepted.capacitor, hh);
            ctx.flow = ctx.flow.advance(accepted.flow, hh);
            beat.trace.push(sample(&accepted, phase));
            beat.stats.steps += 1;
            scales.flow = scales.flow.max(accepted.flow.abs());
            past.push(std::mem::replace(&mut now, accepted));
            if past.len() > 2 {
                past.remove(0);
            }
            if done {
                return Ok(now);
            }
            schedule.accepted(&c, now.t, estimate);
        }
    }

    /// The time until which every site's activation still rises (the earliest twitch peak,
    /// t_act + t0 of (3.23)): an IVC pressure that falls before it is the wall's equilibrium
    /// jumping at the same volume (the coarse wall under a stiff pericardium snaps at 8 ms), not
    /// a twitch that peaked below P_open. Zero for laws without a rise.
    fn twitch_rising_until(&self) -> f64 {
        let ActiveLaw::Guccione(g) = self.lv.contraction.law else { return 0.0 };
        self.sites.iter().flatten().map(|s| s.activation_s).min_by(f64::total_cmp).map_or(0.0, |t| t + g.t0_s)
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

    /// The predictor of a step to `t`: the polynomial extrapolation through the last states
    /// (quadratic once two are past) — unless its residual exceeds the force of the opening
    /// pressure, P_open ‖∂R/∂λ‖; then the lower-order extrapolation with the smallest residual.
    /// The passive law stiffens exponentially (W = A/2 (e^Q − 1), (3.20)): an extrapolation that
    /// overshoots the strain by ΔQ somewhere multiplies the residual by ≈ e^ΔQ, and Newton walks
    /// back about one unit of Q per iteration — the residual falls by 1/e per exact iteration —
    /// which cost ~20 iterations per step in early IVC, where the trace bends.
    fn predict(&self, problem: &Problem, now: &State, past: &[State], t: f64) -> (Vec<f64>, f64) {
        let extrapolate = |past: &[State]| {
            let w = extrapolation_weights(past, now, t);
            let mut u = vec![0.0; now.u.len()];
            for (s, w) in past.iter().chain([now]).zip(&w) {
                u.iter_mut().zip(&s.u).for_each(|(a, b)| *a += w * b);
            }
            let p: f64 = past.iter().chain([now]).zip(&w).map(|(s, w)| w * s.p).sum();
            (u, p)
        };
        let misfit = |(u, p): &(Vec<f64>, f64)| norm(&self.solver.residual(problem, u, *p));
        let first = extrapolate(past);
        if past.is_empty() {
            return first;
        }
        let pattern = self.solver.pattern();
        let force = self.lv.cycle.aortic_opening_kpa.abs().max(1.0)
            * norm(&pattern.residual_of(&problem.disc, &problem.load_rate_terms(&first.0)));
        let mut best = (misfit(&first), first);
        if best.0 <= force {
            return best.1;
        }
        for k in 1..=past.len() {
            let lower = extrapolate(&past[k..]);
            let m = misfit(&lower);
            if m < best.0 {
                best = (m, lower);
            }
        }
        best.1
    }

    /// One step of length `h` from `now`; Err(()) when Newton fails from the predictor and from
    /// the last state. The step keeps its length whichever start converges, so a geometric
    /// schedule's grid — and the outputs sampled from the trace — do not depend on which Newton
    /// path a step took; likewise a solution whose pressure left the predictor's by more than
    /// [`BRANCH_JUMP`] is solved again from the last state, and the one nearer the predictor
    /// kept. (On the coarse test wall an early-IVC step failed for some activation delays and
    /// not for others 2 µs away — its cut added a grid point, and the pressure sampled at 16 ms
    /// jumped by 0.34 σ — and at one delay Newton wandered to a second equilibrium of the same
    /// volume, 5.41 kPa for 1.68.)
    fn step(&mut self, ctx: &PhaseContext, now: &State, past: &[State], h: f64) -> Result<State, ()> {
        let problem = self.problem_at(now.t + h, Some((&now.u, h)));
        let predicted = self.predict(&problem, now, past, now.t + h);
        let p_predicted = predicted.1;
        let first = self.step_from(ctx, &problem, now, h, predicted);
        let off = |s: &State| (s.p - p_predicted).abs();
        let jumped = |s: &State| off(s) > BRANCH_JUMP.0 * (p_predicted - now.p).abs() + BRANCH_JUMP.1;
        // The first step's predictor is the last state already: nothing to solve again.
        if past.is_empty() || first.as_ref().is_ok_and(|s| !jumped(s)) {
            return first;
        }
        let again = self.step_from(ctx, &problem, now, h, (now.u.clone(), now.p));
        match (first, again) {
            (Ok(s), Ok(r)) => Ok(if off(&r) < off(&s) { r } else { s }),
            (Ok(s), Err(())) => Ok(s),
            (Err(()), again) => again,
        }
    }

    /// The step of length `h` from `now` to `problem`'s time, Newton starting at `(u, p)`.
    fn step_from(
        &mut self,
        ctx: &PhaseContext,
        problem: &Problem,
        now: &State,
        h: f64,
        (mut u, mut p): (Vec<f64>, f64),
    ) -> Result<State, ()> {
        let t = now.t + h;
        let c = &self.lv.cycle;
        let afterload = self.lv.afterload;
        let relation = afterload.step(h, &ctx.volume, &ctx.capacitor, &ctx.flow);
        let side = match ctx.phase {
            Phase::Ivc | Phase::Ivr => SideCondition::volume(ctx.fixed_volume),
            Phase::Ejection => afterload.side(&relation),
            _ => {
                let (p0, p1, (t0, t1)) = (c.mitral_opening_kpa, c.end_diastolic_pressure_kpa, ctx.refill);
                let source = match &c.atrial_pressure {
                    Some(_) => c.atrial_kpa(t),
                    None => p0 + (p1 - p0) * ((t - t0) / (t1 - t0)).min(1.0),
                };
                let r = c.mitral_resistance_kpa_s_per_mm3;
                if r == 0.0 {
                    SideCondition::load(source)
                } else {
                    // P = P_a − R_mv (V − V_n)/h: the inflow through the valve over the step.
                    SideCondition::affine(source + r * now.v / h, -r / h)
                }
            }
        };
        let (disc, height) = (self.disc.clone(), self.lv.ventricle.reference().base_height_mm);
        self.solver
            .solve_bordered(problem, &mut u, &mut p, side, &|u| cavity_volume(&disc, u, height))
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

/// A step's pressure has left its branch when it differs from the predictor's by more than
/// `.0` × the predicted change plus `.1` kPa: a second equilibrium of the same volume, not the
/// trace's curvature (which the step's error estimate sees at a fraction of the change).
const BRANCH_JUMP: (f64, f64) = (3.0, 0.1);

/// The fibre, sarcomere rest length and activation time at every point that carries active
/// stress.
fn fibre_sites(lv: &HeartModel, disc: &Discretisation) -> Arc<Vec<Option<FibreSite>>> {
    let (fibres, wall) = (&lv.ventricle.fibres, lv.ventricle.reference());
    Arc::new(crate::model::active::sites(disc, |p| FibreSite {
        fibre: fibres.frame(&wall, [p.xi[0], p.xi[1].max(1e-9), p.xi[2]]).column(0).into_owned(),
        rest_length_um: lv.contraction.sarcomere_rest_length(p.xi[0]),
        activation_s: lv.contraction.activation.at(p.xi[0], p.xi[1]),
    }))
}

fn sample(s: &State, phase: Phase) -> Sample {
    Sample { time_s: s.t, pressure_kpa: s.p, volume_mm3: s.v, flow_mm3_per_s: s.flow, phase }
}
