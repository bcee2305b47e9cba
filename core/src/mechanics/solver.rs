//! Newton's method with load stepping and step cutting for a [`Problem`].
//!
//! The [`Solver`] owns what is reused across solves on one discretisation: the block pattern
//! and the symbolic LU. Every Newton iteration assembles R and K (5.19–5.21), refactorises
//! values only and solves K Δu = −R. A step that does not converge is halved (up to
//! `max_cuts` times) from the last converged state; if that fails the solve returns
//! [`SolveError::NotConverged`] — never a panic.

use crate::error::Invalid;
pub use crate::mechanics::side::{FlowLoss, SideCondition};
use crate::mechanics::statics::Problem;
use crate::numerics::assembly::Pattern;
use crate::numerics::krylov;
use crate::numerics::linear::{LinearError, SparseLu};
use faer::Par;
use serde::{Deserialize, Serialize};

/// Newton and load-stepping settings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct NewtonSettings {
    /// Iterations allowed per load step.
    pub max_iterations: usize,
    /// Converged when ‖R‖ ≤ rtol · max(‖R₀‖, ‖f_ext‖) (‖R₀‖: first residual of the step).
    pub rtol: f64,
    /// Also converged when an exact Newton update is this small: ‖Δu‖ ≤ xtol · ‖u‖ (the residual
    /// can stall at its rounding floor, ≈ machine ε × the internal-force scale; see also
    /// [`ROUNDING_STEP`]).
    pub xtol: f64,
    /// Halvings of a failing load increment before giving up.
    pub max_cuts: usize,
    /// Bordered solves (the beat) keep a factorisation across iterations and steps while it
    /// still contracts the residual 4× per iteration (modified Newton); `false`: full Newton.
    pub reuse_factorisation: bool,
    /// With a reused factorisation, solve each Newton system by GMRES on the current tangent
    /// (applied matrix-free) preconditioned by it, refactorising only when that fails.
    pub krylov: bool,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self { max_iterations: 30, rtol: 1e-10, xtol: 1e-11, max_cuts: 10, reuse_factorisation: true, krylov: true }
    }
}

impl NewtonSettings {
    /// Checks the tolerances and counts, naming the field (`rtol = -1: …`).
    pub fn validate(&self) -> Result<(), Invalid> {
        if !(self.rtol.is_finite() && self.rtol > 0.0 && self.rtol < 1.0) {
            return Err(Invalid::new("rtol", format!("= {}: a relative residual tolerance in (0, 1)", self.rtol)));
        }
        if !(self.xtol.is_finite() && (0.0..1.0).contains(&self.xtol)) {
            return Err(Invalid::new("xtol", format!("= {}: a relative step tolerance in [0, 1)", self.xtol)));
        }
        if self.max_iterations == 0 {
            return Err(Invalid::new("max_iterations", "= 0: at least one iteration"));
        }
        Ok(())
    }
}

/// Why a solve stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// Newton did not converge even with the smallest allowed increment (`iterations`: all of
    /// the solve).
    #[error("Newton did not converge at load factor {load_factor:.6e} (last converged {last_converged:.6e}, residual {residual:.3e} after {iterations} iterations)")]
    NotConverged { load_factor: f64, last_converged: f64, residual: f64, iterations: usize },
    /// The linear solver failed.
    #[error(transparent)]
    Linear(#[from] LinearError),
}

/// Converged state at one requested load factor.
#[derive(Clone, Debug)]
pub struct LoadStep {
    /// Load factor λ.
    pub load_factor: f64,
    /// Displacement coefficients (3 per particle).
    pub u: Vec<f64>,
    /// Newton iterations spent reaching it from the previous requested step.
    pub iterations: usize,
    /// Final residual norm.
    pub residual: f64,
}

/// A load stepping that could not reach its next load.
#[derive(Clone, Debug)]
pub struct Stuck<E> {
    /// The last failure.
    pub error: E,
    /// The load it failed at.
    pub load: f64,
    /// The last load reached.
    pub last_converged: f64,
}

/// Load stepping, the one routine of every quasi-static loading (a solve through load
/// factors, the beat's diastolic filling): from λ = 0 and `u`, each of `targets` (ascending) is
/// reached from the last converged load in one increment, halved where `solve_at` fails — up to
/// `max_cuts` times per target — with a secant predictor through the last two converged
/// states. `solve_at(λ, u)` solves at load λ from the prediction `u` (left there on success).
/// Returns the state and the last output of `solve_at` at every target.
pub fn load_steps<T, E>(
    mut u: Vec<f64>,
    targets: &[f64],
    max_cuts: usize,
    mut solve_at: impl FnMut(f64, &mut Vec<f64>) -> Result<T, E>,
) -> Result<Vec<(Vec<f64>, T)>, Stuck<E>> {
    let mut lambda = 0.0;
    // Last converged (λ, u) before the current one, for the secant predictor.
    let mut previous: Option<(f64, Vec<f64>)> = None;
    let mut out = Vec::with_capacity(targets.len());
    for &target in targets {
        let mut increment = target - lambda;
        let mut cuts = 0;
        let last = loop {
            let trial = if (target - lambda).abs() <= increment.abs() { target } else { lambda + increment };
            let mut v = match &previous {
                Some((l0, u0)) if lambda != *l0 => {
                    let s = (trial - lambda) / (lambda - l0);
                    u.iter().zip(u0).map(|(a, b)| a + s * (a - b)).collect()
                }
                _ => u.clone(),
            };
            match solve_at(trial, &mut v) {
                Ok(t) => {
                    previous = Some((lambda, std::mem::replace(&mut u, v)));
                    lambda = trial;
                    if trial == target {
                        break t;
                    }
                }
                Err(error) => {
                    cuts += 1;
                    if cuts > max_cuts {
                        return Err(Stuck { error, load: trial, last_converged: lambda });
                    }
                    increment *= 0.5;
                }
            }
        };
        out.push((u.clone(), last));
    }
    Ok(out)
}

/// Work done by [`Solver::solve_bordered`] since the counters were last reset.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SolverStats {
    /// Newton iterations (each a point pass and two triangular solves).
    pub newton_iterations: usize,
    /// Numeric factorisations (iterations that refreshed the tangent).
    pub factorisations: usize,
    /// Seconds in point passes (stresses, tangents, load rates) and residual assembly.
    pub points_s: f64,
    /// Seconds scattering tangents into the sparse pattern.
    pub assembly_s: f64,
    /// Seconds in numeric LU factorisation.
    pub factorisation_s: f64,
    /// Seconds in triangular solves (and the Krylov iterations around them).
    pub solves_s: f64,
    /// Krylov steps (matrix-free products) taken on reused factorisations.
    pub krylov_steps: usize,
    /// The most Newton iterations one converged bordered solve took (the hardest step).
    #[serde(default)]
    pub hardest_solve: usize,
}

/// Reusable solver state for one discretisation.
#[derive(Debug)]
pub struct Solver {
    pattern: Pattern,
    lu: SparseLu,
    values: Vec<f64>,
    /// Settings.
    pub settings: NewtonSettings,
    /// Counters of the bordered solves.
    pub stats: SolverStats,
    /// Whether `lu` holds a factorisation (of some earlier tangent) to reuse.
    factored: bool,
    /// Krylov steps of the last Krylov solve (0 after a direct one).
    krylov_last: usize,
    /// K⁻¹(−∂R/∂λ) from the last direct bordered solve, reused by the Krylov preconditioner
    /// (an approximate inverse either way) to save a triangular solve per iteration.
    rate_solve: Vec<f64>,
    /// The point terms of the bordered Newton's passes, kept so their buffers are reused.
    terms: Vec<crate::numerics::assembly::PointTerms>,
}

/// A reused factorisation is kept while each iteration reduces the residual at least this much.
const STALE_CONTRACTION: f64 = 0.25;

/// Newton at its rounding floor: an exact update below √ε = 2⁻²⁶ of u after an iteration whose
/// residual did not halve. The iterate is then exact to rounding (a Newton step's error is
/// quadratic in the step), while the residual has stopped falling: near zero load (10⁶ load
/// steps, strains of 10⁻⁷) its floor — ε × the stress scale, where J − 1 and ln J cancel — lies
/// above rtol · ‖f_ext‖, and the update's own rounding (ε / strain of u) above xtol. Only a
/// residual that stalls meets it: a solve that converges as before takes the same iterations.
/// (At strains near ε nothing does: the bulk term's J and ln J carry no digits there.)
pub const ROUNDING_STEP: f64 = 1.0 / 67_108_864.0;

/// Whether an exact Newton update of norm `step` that took `u` where it is ends the solve: below
/// xtol ‖u‖, or at the rounding floor — below [`ROUNDING_STEP`] ‖u‖ with the residual `rn` not
/// halved from the one before, `last_rn`.
fn update_converged(xtol: f64, step: f64, u: &[f64], rn: f64, last_rn: f64) -> bool {
    let size = norm(u);
    step <= xtol * size || (rn > 0.5 * last_rn && step <= ROUNDING_STEP * size)
}

/// Relative tolerance of the Krylov solve of a Newton system (inexact Newton).
const KRYLOV_RTOL: f64 = 1e-4;

/// Krylov steps allowed before the factorisation is refreshed instead.
const KRYLOV_STEPS: usize = 12;

/// A solve that took more Krylov steps than this refreshes the factorisation at the next
/// iteration: one assembly and LU cost about as much as this many steps at LV sizes.
const KRYLOV_REFRESH: usize = 5;

/// Halvings of an exact Newton update that left the admissible set (a non-finite residual) or
/// overshot, before the step is given up to the caller's shorter step.
const MAX_HALVINGS: i32 = 8;

/// An exact Newton update overshot when the residual grew by more than this factor.
const OVERSHOOT: f64 = 1e8;

/// An exact (fresh-factorisation) Newton update of [`Solver::solve_bordered`], kept so that
/// an overshoot can be halved: the iterate it started from, the update, the residual there.
struct Damped {
    u: Vec<f64>,
    lambda: f64,
    du: Vec<f64>,
    dl: f64,
    residual: f64,
    halvings: i32,
}

/// V(u) and dV/du, for the side condition of [`Solver::solve_bordered`].
pub type VolumeFn<'a> = dyn Fn(&[f64]) -> (f64, Vec<f64>) + 'a;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The Euclidean norm.
pub(crate) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl Solver {
    /// Pattern and symbolic factorisation for the problem's discretisation.
    pub fn new(problem: &Problem, settings: NewtonSettings, par: Par) -> Result<Self, SolveError> {
        let pattern = Pattern::new(&problem.disc);
        let lu = SparseLu::new(pattern.csc.clone(), par)?;
        Ok(Self {
            pattern,
            lu,
            values: Vec::new(),
            settings,
            stats: SolverStats::default(),
            factored: false,
            krylov_last: 0,
            rate_solve: Vec::new(),
            terms: Vec::new(),
        })
    }

    /// Drops the factorisation kept for reuse, so that the next bordered solve starts with a
    /// fresh one: a sequence of solves then depends on nothing before it.
    pub fn forget_factorisation(&mut self) {
        self.factored = false;
        self.krylov_last = 0;
    }

    /// The assembly pattern.
    pub fn pattern(&self) -> &Pattern {
        &self.pattern
    }

    /// Residual at (u, λ).
    pub fn residual(&self, problem: &Problem, u: &[f64], lambda: f64) -> Vec<f64> {
        self.pattern.residual(&problem.disc, &problem.point_terms(u, lambda, false))
    }

    /// Tangent values (on `self.pattern().csc`) at (u, λ).
    pub fn tangent(&mut self, problem: &Problem, u: &[f64], lambda: f64) -> &[f64] {
        let terms = problem.point_terms(u, lambda, true);
        self.pattern.tangent(&problem.disc, &terms, &mut self.values);
        &self.values
    }

    /// Solves from u = 0 through the requested load factors (ascending), returning the
    /// converged state at each ([`load_steps`]).
    pub fn solve(&mut self, problem: &Problem, load_factors: &[f64]) -> Result<Vec<LoadStep>, SolveError> {
        let (mut iterations, max_cuts) = (0, self.settings.max_cuts);
        let reached = load_steps(vec![0.0; problem.disc.dofs()], load_factors, max_cuts, |lambda, v| {
            let out = self.newton(problem, v, lambda);
            iterations += match out {
                Ok((its, _)) | Err((its, _)) => its,
            };
            out.map(|(_, res)| (iterations, res)).map_err(|(_, res)| (iterations, res))
        });
        match reached {
            Ok(steps) => {
                let mut before = 0;
                Ok(load_factors
                    .iter()
                    .zip(steps)
                    .map(|(&load_factor, (u, (total, residual)))| {
                        let step = LoadStep { load_factor, u, iterations: total - before, residual };
                        before = total;
                        step
                    })
                    .collect())
            }
            Err(stuck) => Err(SolveError::NotConverged {
                load_factor: stuck.load,
                last_converged: stuck.last_converged,
                residual: stuck.error.1,
                iterations: stuck.error.0,
            }),
        }
    }

    /// Newton on (u, λ) together: R(u, λ) = 0 and the side condition κ_V V(u) + κ_λ λ = c, where
    /// `volume` gives V(u) and dV/du. Each iteration factorises K = ∂R/∂u once and solves it for
    /// −R and for −∂R/∂λ; the exact bordered update follows (the thesis's two right-hand sides
    /// (5.25–5.31), made exact). With κ_V = 0 this is pressure control; with κ_λ = 0, volume
    /// control (IVC, IVR); with both, the Windkessel's P = a + bV during ejection.
    /// Ok(iterations) on convergence; `u` and `lambda` then hold the solution. A failed solve
    /// leaves no factorisation behind: the retry (a shorter step) starts from a fresh tangent,
    /// not from one taken where Newton went astray.
    pub fn solve_bordered(
        &mut self,
        problem: &Problem,
        u: &mut [f64],
        lambda: &mut f64,
        side: SideCondition,
        volume: &VolumeFn,
    ) -> Result<usize, SolveError> {
        let mut terms = std::mem::take(&mut self.terms);
        let out = self.newton_bordered(problem, u, lambda, side, volume, &mut terms);
        self.terms = terms;
        match out {
            Ok(iterations) => self.stats.hardest_solve = self.stats.hardest_solve.max(iterations),
            Err(_) => self.forget_factorisation(),
        }
        out
    }

    fn newton_bordered(
        &mut self,
        problem: &Problem,
        u: &mut [f64],
        lambda: &mut f64,
        side: SideCondition,
        volume: &VolumeFn,
        terms: &mut Vec<crate::numerics::assembly::PointTerms>,
    ) -> Result<usize, SolveError> {
        let fail = |it: usize, res: f64, lambda: f64| SolveError::NotConverged {
            load_factor: lambda,
            last_converged: f64::NAN,
            residual: res,
            iterations: it,
        };
        let mut reference: f64 = 0.0;
        let clock = std::time::Instant::now;
        // Modified Newton: keep the last factorisation (from an earlier iteration, step or
        // solve) while it contracts the error fast enough; refactorise where it does not.
        let mut fresh = !self.factored || !self.settings.reuse_factorisation || self.krylov_last > KRYLOV_REFRESH;
        let mut last_merit = f64::INFINITY;
        // The residual before the last update (against which a stall is judged).
        let mut last_rn = f64::INFINITY;
        // The iterate before the last update, if that update used a reused factorisation.
        let mut saved: Option<(Vec<f64>, f64)> = None;
        // The last update, if it used a fresh factorisation, with the halvings taken of it.
        let mut damped: Option<Damped> = None;
        for it in 0..=self.settings.max_iterations {
            let start = clock();
            problem.point_terms_into(u, *lambda, fresh || self.settings.krylov, terms);
            let r = self.pattern.residual(&problem.disc, terms);
            let rate = self.pattern.residual_of(&problem.disc, &problem.load_rate_terms(u));
            let (v, dv) = volume(u);
            self.stats.points_s += start.elapsed().as_secs_f64();
            self.stats.newton_iterations += 1;
            let c_scale = side.scale(v, *lambda);
            // The condition's linearisation here (itself, when it is affine).
            let lin = side.at(v);
            let c = lin.volume * v + lin.lambda * *lambda - lin.value;
            let rn = norm(&r);
            let inadmissible = !rn.is_finite() || !c.is_finite();
            if inadmissible {
                if let Some((u0, l0)) = saved.take() {
                    // A reused factorisation threw the iterate out of the admissible set.
                    u.copy_from_slice(&u0);
                    *lambda = l0;
                    fresh = true;
                    continue;
                }
            }
            // An exact Newton step that overshot so far that the residual grew by orders of
            // magnitude (a soft wall's tangent at rest is nearly singular against its
            // exponential stiffening): take half of it, and half again. (One that left the
            // admissible set is the caller's to shorten.)
            if let Some(d) = damped.as_mut() {
                if !inadmissible && rn > OVERSHOOT * d.residual {
                    if d.halvings == MAX_HALVINGS {
                        return Err(fail(it, rn, *lambda));
                    }
                    d.halvings += 1;
                    let f = 0.5f64.powi(d.halvings);
                    u.iter_mut().zip(d.u.iter().zip(&d.du)).for_each(|(ui, (a, du))| *ui = a + f * du);
                    *lambda = d.lambda + f * d.dl;
                    fresh = true;
                    continue;
                }
            }
            if inadmissible {
                return Err(fail(it, rn, *lambda));
            }
            reference = reference.max(rn).max(lambda.abs() * norm(&rate));
            let side_met = c.abs() <= self.settings.rtol * c_scale;
            if (rn <= self.settings.rtol * reference || rn == 0.0) && side_met {
                return Ok(it);
            }
            if it == self.settings.max_iterations {
                return Err(fail(it, rn, *lambda));
            }
            let merit = (rn / reference.max(f64::MIN_POSITIVE)).max(c.abs() / c_scale);
            // (With Krylov steps the direction is Newton's whatever the factorisation's age: a
            // slow decrease is the problem's nonlinearity, which refactorising does not cure —
            // but an increase may be the inexact solve's, so it takes an exact step.)
            let limit = if self.settings.krylov { 1.0 } else { STALE_CONTRACTION };
            if !fresh && merit > limit * last_merit {
                // The reused factorisation does not contract (enough): refactorise — at the
                // previous iterate if its update made things worse.
                if merit > last_merit {
                    if let Some((u0, l0)) = saved.take() {
                        u.copy_from_slice(&u0);
                        *lambda = l0;
                    }
                }
                fresh = true;
                continue;
            }
            last_merit = merit;
            // Inexact Newton: the linear solve need only be as accurate as this iteration's
            // distance from the tolerance requires (forcing term η ∈ [KRYLOV_RTOL, 0.1]).
            let forcing = (0.3 * self.settings.rtol / merit).clamp(KRYLOV_RTOL, 0.1);
            let minus_r: Vec<f64> = r.iter().map(|x| -x).collect();
            let mut update = None;
            for krylov in [!fresh && self.settings.krylov, false] {
                if fresh {
                    let start = clock();
                    self.pattern.tangent(&problem.disc, terms, &mut self.values);
                    self.stats.assembly_s += start.elapsed().as_secs_f64();
                    let start = clock();
                    self.factored = false;
                    if self.lu.factor(&self.values).is_err() {
                        return Err(fail(it, rn, *lambda));
                    }
                    self.factored = true;
                    self.stats.factorisations += 1;
                    self.stats.factorisation_s += start.elapsed().as_secs_f64();
                }
                let rhs = (minus_r.as_slice(), -c);
                update = self.bordered_update(problem, terms, rhs, (&rate, &dv), lin, krylov.then_some(forcing));
                if update.is_some() || !krylov {
                    break;
                }
                // Krylov did not converge on the reused factorisation: refactorise here, with
                // the point terms at hand.
                fresh = true;
            }
            let Some((du, dl)) = update else { return Err(fail(it, rn, *lambda)) };
            // The iterate before the update, kept to undo a reused factorisation's update or to
            // halve a fresh one's.
            let before = u.to_vec();
            let l_before = *lambda;
            u.iter_mut().zip(&du).for_each(|(ui, d)| *ui += d);
            *lambda += dl;
            let step = norm(&du);
            // (A nonlinear condition met before the update need not be after it: checked again.)
            let still_met = || {
                let v = volume(u).0;
                side.residual(v, *lambda).abs() <= self.settings.rtol * side.scale(v, *lambda)
            };
            let small = update_converged(self.settings.xtol, step, u, rn, last_rn);
            last_rn = rn;
            if fresh && side_met && small && (side.loss.is_none() || still_met()) {
                return Ok(it + 1);
            }
            if fresh {
                (saved, damped) =
                    (None, Some(Damped { u: before, lambda: l_before, du, dl, residual: rn, halvings: 0 }));
            } else {
                (saved, damped) = (Some((before, l_before)), None);
            }
            // A factorisation that needs many Krylov steps costs more than a new one.
            fresh = !self.settings.reuse_factorisation || self.krylov_last > KRYLOV_REFRESH;
        }
        // The last iteration asked for a refactorisation (or undid a bad update) instead of
        // testing convergence: out of iterations all the same.
        Err(fail(self.settings.max_iterations, f64::NAN, *lambda))
    }

    /// One bordered Newton update (du, dλ) for the right-hand side (−R, −c) with the current
    /// factorisation: direct, or — with `krylov` = Some(η) — GMRES to relative residual η on the
    /// current tangent, preconditioned by the (possibly older) factorisation. None if the solve
    /// failed.
    fn bordered_update(
        &mut self,
        problem: &Problem,
        terms: &[crate::numerics::assembly::PointTerms],
        (minus_r, minus_c): (&[f64], f64),
        (rate, dv): (&[f64], &[f64]),
        side: SideCondition,
        krylov: Option<f64>,
    ) -> Option<(Vec<f64>, f64)> {
        let start = std::time::Instant::now();
        self.krylov_last = 0;
        if krylov.is_none() || self.rate_solve.len() != rate.len() {
            self.rate_solve.clear();
            let mut b: Vec<f64> = rate.iter().map(|x| -x).collect();
            self.lu.solve(&mut b).ok()?;
            self.rate_solve = b;
        }
        let b = &self.rate_solve;
        let den = side.volume * dot(dv, b) + side.lambda;
        if den == 0.0 || !den.is_finite() {
            return None;
        }
        // The bordered solve with the factorised K: (r_u, r_c) ↦ (x_u, x_λ).
        let lu = &mut self.lu;
        let mut bordered = |r_u: &[f64], r_c: f64| -> Option<(Vec<f64>, f64)> {
            let mut a = r_u.to_vec();
            lu.solve(&mut a).ok()?;
            let xl = (r_c - side.volume * dot(dv, &a)) / den;
            a.iter_mut().zip(b).for_each(|(x, bi)| *x += xl * bi);
            Some((a, xl))
        };
        let c = -minus_c;
        let update = match krylov {
            None => bordered(minus_r, minus_c),
            Some(forcing) => {
                // GMRES on the current bordered Jacobian (K applied from the point tangents),
                // preconditioned by the reused factorisation.
                let n = minus_r.len();
                let w = norm(rate) / (side.volume.abs() * norm(dv) + side.lambda.abs()).max(f64::MIN_POSITIVE);
                let w = if w > 0.0 && w.is_finite() { w } else { 1.0 };
                let mut rhs = minus_r.to_vec();
                rhs.push(-w * c);
                let (pattern, disc) = (&self.pattern, &problem.disc);
                let mut apply = |x: &[f64]| {
                    let mut out = pattern.apply(disc, terms, &x[..n]);
                    out.iter_mut().zip(rate).for_each(|(o, g)| *o += g * x[n]);
                    out.push(w * (side.volume * dot(dv, &x[..n]) + side.lambda * x[n]));
                    out
                };
                let mut precondition = |r: &[f64]| match bordered(&r[..n], r[n] / w) {
                    Some((mut x, xl)) => {
                        x.push(xl);
                        x
                    }
                    None => vec![f64::NAN; n + 1],
                };
                let solved = krylov::gmres(&rhs, &mut apply, &mut precondition, forcing, KRYLOV_STEPS);
                solved.map(|(mut x, k)| {
                    self.stats.krylov_steps += k;
                    self.krylov_last = k;
                    let xl = x.pop().expect("n + 1 entries");
                    (x, xl)
                })
            }
        };
        self.stats.solves_s += start.elapsed().as_secs_f64();
        update.filter(|(du, dl)| dl.is_finite() && du.iter().all(|x| x.is_finite()))
    }

    /// Newton iterations at fixed λ; Ok((iterations, ‖R‖)) or Err((iterations, ‖R‖)).
    fn newton(&mut self, problem: &Problem, u: &mut [f64], lambda: f64) -> Result<(usize, f64), (usize, f64)> {
        let external = norm(&self.residual(problem, &vec![0.0; u.len()], lambda));
        let (mut reference, mut last_rn) = (external, f64::INFINITY);
        for it in 0..=self.settings.max_iterations {
            // One pass over the points gives both R and the per-point tangents.
            let terms = problem.point_terms(u, lambda, true);
            let r = self.pattern.residual(&problem.disc, &terms);
            let rn = norm(&r);
            if it == 0 {
                reference = reference.max(rn);
            }
            if !rn.is_finite() {
                return Err((it, rn));
            }
            if rn <= self.settings.rtol * reference || rn == 0.0 {
                return Ok((it, rn));
            }
            if it == self.settings.max_iterations {
                return Err((it, rn));
            }
            self.pattern.tangent(&problem.disc, &terms, &mut self.values);
            let mut du: Vec<f64> = r.iter().map(|x| -x).collect();
            self.factored = self.lu.factor(&self.values).is_ok();
            if !self.factored || self.lu.solve(&mut du).is_err() {
                return Err((it, rn));
            }
            for (ui, d) in u.iter_mut().zip(&du) {
                *ui += d;
            }
            if update_converged(self.settings.xtol, norm(&du), u, rn, last_rn) {
                return Ok((it + 1, rn));
            }
            last_rn = rn;
        }
        unreachable!("the loop returns at max_iterations")
    }
}
