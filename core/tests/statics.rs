//! Verification of the statics core: tangent consistency, patch test, Nitsche convergence,
//! Timoshenko beam, the thesis's cantilever and determinism across thread counts.

use faer::Par;
use lvcal_core::benchmarks::cantilever::Cantilever;
use lvcal_core::mechanics::material::dashpot::Dashpot;
use lvcal_core::mechanics::material::{NeoHookean, StVenantKirchhoff};
use lvcal_core::mechanics::side::SideCondition;
use lvcal_core::mechanics::solver::{NewtonSettings, Solver};
use lvcal_core::mechanics::statics::{field_at, Affine, Constraint, Load, Problem, Spring};
use lvcal_core::numerics::discretisation::{Discretisation, Settings};
use lvcal_core::numerics::domain::Block;
use std::sync::Arc;

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
}

fn block(particles: [usize; 3], order: usize, vci: bool) -> Arc<Discretisation> {
    let domain = Arc::new(Block { origin: [0.0; 3], size: [2.0, 1.0, 1.0] });
    Arc::new(Discretisation::new(domain, Settings { particles, order, vci, ..Settings::default() }).unwrap())
}

fn svk() -> Arc<StVenantKirchhoff> {
    Arc::new(StVenantKirchhoff { youngs_modulus: 100.0, poisson_ratio: 0.3 })
}

/// K v against central differences of R along v, at a random large deformation, for a problem
/// with every term: volume stress (with a viscous wall's dashpot over a step from another
/// deformation), Nitsche clamp, dead traction, follower pressure and an elastic foundation.
#[test]
fn tangent_matches_finite_differences_of_the_residual() {
    let disc = block([5, 4, 4], 2, true);
    let mut seed = 3;
    let start: Vec<f64> = (0..disc.dofs()).map(|_| 0.2 * lcg(&mut seed)).collect();
    let problem = Problem {
        disc: disc.clone(),
        material: Arc::new(Dashpot::over_step(svk(), 2.0, 0.05, &disc, &start)),
        constraints: vec![Constraint {
            face: disc.face("x0").unwrap(),
            components: [true, false, true],
            displacement: Affine { gradient: [[0.01, 0.0, 0.0]; 3], offset: [0.0, 0.0, 0.02] },
            penalty: 50.0,
            edge: None,
        }],
        loads: vec![
            Load::Traction { face: disc.face("x1").unwrap(), traction: [0.3, -1.0, 2.0] },
            Load::Pressure { face: disc.face("z1").unwrap(), pressure: 4.0 },
            Load::Pressure { face: disc.face("y0").unwrap(), pressure: -2.0 },
        ],
        springs: vec![Spring { face: disc.face("y1").unwrap(), stiffness: 60.0 }],
    };
    let mut solver = Solver::new(&problem, NewtonSettings::default(), Par::Seq).unwrap();
    let mut seed = 7;
    let u: Vec<f64> = (0..disc.dofs()).map(|_| 0.3 * lcg(&mut seed)).collect();
    let v: Vec<f64> = (0..disc.dofs()).map(|_| lcg(&mut seed)).collect();
    let k = solver.tangent(&problem, &u, 1.0).to_vec();
    let kv = solver.pattern().csc.mul(&k, &v);
    // The matrix-free product from the point tangents is the assembled one.
    let free = solver.pattern().apply(&disc, &problem.point_terms(&u, 1.0, true), &v);
    let diff = free.iter().zip(&kv).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    assert!(diff <= 1e-12 * kv.iter().map(|a| a * a).sum::<f64>().sqrt(), "matrix-free K v: {diff:e}");
    for (name, only_pressure) in [("full", false), ("pressure", true)] {
        let p = if only_pressure {
            Problem { constraints: vec![], loads: problem.loads[1..].to_vec(), ..problem.clone() }
        } else {
            problem.clone()
        };
        let kp = solver.tangent(&p, &u, 1.0).to_vec();
        let kv_p = if only_pressure {
            // Subtract the material part so only the follower-pressure tangent is checked.
            let mat = Problem { loads: vec![], ..p.clone() };
            let km = solver.tangent(&mat, &u, 1.0).to_vec();
            let a = solver.pattern().csc.mul(&kp, &v);
            let b = solver.pattern().csc.mul(&km, &v);
            a.iter().zip(&b).map(|(x, y)| x - y).collect()
        } else {
            kv.clone()
        };
        let h = 1e-6;
        let up: Vec<f64> = u.iter().zip(&v).map(|(a, b)| a + h * b).collect();
        let um: Vec<f64> = u.iter().zip(&v).map(|(a, b)| a - h * b).collect();
        let (rp, rm) = if only_pressure {
            let mat = Problem { loads: vec![], ..p.clone() };
            let d = |x: &[f64]| -> Vec<f64> {
                let a = solver.residual(&p, x, 1.0);
                let b = solver.residual(&mat, x, 1.0);
                a.iter().zip(&b).map(|(x, y)| x - y).collect()
            };
            (d(&up), d(&um))
        } else {
            (solver.residual(&p, &up, 1.0), solver.residual(&p, &um, 1.0))
        };
        let fd: Vec<f64> = rp.iter().zip(&rm).map(|(a, b)| (a - b) / (2.0 * h)).collect();
        let err = fd.iter().zip(&kv_p).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        let scale = fd.iter().map(|a| a * a).sum::<f64>().sqrt();
        assert!(err <= 1e-6 * scale, "{name}: |Kv − FD| / |FD| = {:.2e}", err / scale);
    }
}

/// Patch test: an affine displacement prescribed on the whole boundary is reproduced inside,
/// in the geometrically nonlinear regime, to rounding (VCI) — and not without VCI.
#[test]
fn patch_test_reproduces_affine_field() {
    let g =
        Affine { gradient: [[0.05, 0.02, -0.01], [0.01, -0.03, 0.02], [0.0, 0.04, 0.02]], offset: [0.01, -0.02, 0.03] };
    let error = |vci: bool| {
        let disc = block([6, 4, 4], 2, vci);
        let constraints = (0..disc.faces.len())
            .map(|face| Constraint { face, components: [true; 3], displacement: g, penalty: 100.0, edge: None })
            .collect();
        let problem = Problem { disc: disc.clone(), material: svk(), constraints, loads: vec![], springs: vec![] };
        let mut solver = Solver::new(&problem, NewtonSettings { rtol: 1e-13, ..Default::default() }, Par::Seq).unwrap();
        let u = &solver.solve(&problem, &[1.0]).unwrap()[0].u;
        let mut worst: f64 = 0.0;
        for x in [[0.3, 0.2, 0.7], [1.0, 0.5, 0.5], [1.77, 0.91, 0.13], [0.5, 0.5, 0.05]] {
            let (uh, h) = field_at(&disc.probe(x).unwrap(), u);
            let ue = g.at(&x);
            for i in 0..3 {
                worst = worst.max((uh[i] - ue[i]).abs() / 0.05);
                for j in 0..3 {
                    worst = worst.max((h[(i, j)] - g.gradient[i][j]).abs() / 0.05);
                }
            }
        }
        worst
    };
    let (with, without) = (error(true), error(false));
    assert!(with <= 1e-8, "VCI patch-test error {with:.2e}");
    assert!(without > 1e-6, "plain Gauss should fail the patch test: {without:.2e}");
}

/// The clamp converges in its penalty: successive decades of γ change the tip deflection by
/// ten times less each time (the O(1/γ) error of a penalty), with no locking as γ grows.
#[test]
fn clamp_converges_in_the_penalty_parameter() {
    let mut beam = Cantilever::thesis();
    beam.discretisation.particles = [11, 3, 3];
    let disc = beam.discretise().unwrap();
    let tip = |gamma: f64| {
        let b = Cantilever { penalty: gamma, ..beam.clone() };
        b.solve(disc.clone(), &[0.01], Par::Seq).unwrap()[0].tip_displacement[2]
    };
    let d: Vec<f64> = [10.0, 100.0, 1000.0, 1e4].into_iter().map(tip).collect();
    let steps: Vec<f64> = d.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    for pair in steps.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!((5.0..20.0).contains(&ratio), "expected ~10x per decade, got {ratio} ({d:?})");
    }
    let default = tip(Cantilever::thesis().penalty);
    assert!(((default - d[3]) / d[3]).abs() < 1e-4, "default γ is converged: {default} vs {}", d[3]);
}

/// Small load: the tip deflection approaches Timoshenko's as the particle spacing halves in
/// every direction; the observed order is reported and must be positive.
#[test]
fn small_load_cantilever_approaches_timoshenko() {
    let base = Cantilever::thesis();
    let t = 1e-4;
    let exact = base.timoshenko_deflection(t);
    let mut errors = vec![];
    for n in [[11, 3, 3], [21, 5, 5], [41, 9, 9]] {
        let mut b = base.clone();
        b.discretisation.particles = n;
        let d = b.solve(b.discretise().unwrap(), &[t], Par::rayon(0)).unwrap()[0].tip_displacement[2];
        errors.push(((-d - exact) / exact).abs());
    }
    let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
    eprintln!("relative errors vs Timoshenko: {errors:?}, observed orders {orders:.2?}");
    assert!(orders.iter().all(|&p| p > 0.5), "{orders:?}");
    assert!(errors[2] < 0.02, "{errors:?}");
}

/// The residual and the matrix-free product K v are scattered point by point on one thread and
/// gathered per particle on more: the same sums in the same order, so the same bits — at a
/// random large deformation of a problem with volume, surface and constrained points.
#[test]
fn residual_and_product_are_the_same_bits_on_one_and_two_threads() {
    let beam = Cantilever::thesis();
    let disc = beam.discretise().unwrap();
    let problem = beam.problem(disc.clone()).unwrap();
    let mut seed = 11;
    let u: Vec<f64> = (0..disc.dofs()).map(|_| 0.2 * lcg(&mut seed)).collect();
    let v: Vec<f64> = (0..disc.dofs()).map(|_| lcg(&mut seed)).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let solver = Solver::new(&problem, NewtonSettings::default(), Par::rayon(threads)).unwrap();
            let terms = problem.point_terms(&u, 1.0, true);
            let pattern = solver.pattern();
            (pattern.residual(&disc, &terms), pattern.apply(&disc, &terms, &v))
        })
    };
    let ((r1, p1), (r2, p2)) = (run(1), run(2));
    let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
    assert!(r1.iter().any(|&x| x != 0.0) && p1.iter().any(|&x| x != 0.0), "nothing to compare");
    assert!(same(&r1, &r2), "residual: 1 vs 2 threads differ");
    assert!(same(&p1, &p2), "K v: 1 vs 2 threads differ");
}

/// Bit-identical results for one and two threads, and run to run.
#[test]
fn solve_is_deterministic_across_thread_counts() {
    let beam = Cantilever::thesis();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let disc = beam.discretise().unwrap();
            let problem = beam.problem(disc.clone()).unwrap();
            let mut s = Solver::new(&problem, NewtonSettings::default(), Par::rayon(threads)).unwrap();
            s.solve(&problem, &[0.5, 1.0]).unwrap().pop().unwrap().u
        })
    };
    let one = run(1);
    let two = run(2);
    assert!(one.iter().zip(&two).all(|(a, b)| a.to_bits() == b.to_bits()), "1 vs 2 threads differ");
    assert_eq!(two, run(2));
}

/// Near zero load the residual's rounding floor (ε × the stress scale: J − 1 and ln J of the
/// bulk term cancel) lies above rtol · ‖f_ext‖: Newton converges by its stalled update there
/// (`ROUNDING_STEP`), and the block is in its linear range — its end's displacement per unit load at
/// 10⁻⁶ kPa (strains of 10⁻⁷) is the one at 10⁻³ (issue 32: Land's Problem 1 in 10⁶ load steps
/// failed Newton at its first step, residual 1e-14; without the stall rule this test fails the
/// same way).
#[test]
fn a_load_near_zero_converges_at_the_rounding_floor() {
    let disc = block([6, 3, 3], 2, true);
    let face = |name: &str| disc.faces.iter().position(|f| f.name == name).unwrap();
    let problem = Problem {
        disc: disc.clone(),
        material: Arc::new(NeoHookean { shear_modulus: 10.0, bulk_modulus: 1000.0 }),
        constraints: vec![Constraint::fixed(face("x0"), [true; 3], 1000.0)],
        loads: vec![Load::Traction { face: face("x1"), traction: [0.0, 0.0, -1.0] }],
        springs: vec![],
    };
    let end = disc.probe([2.0, 0.5, 0.5]).unwrap();
    let per_load = |t: f64| {
        let mut solver = Solver::new(&problem, NewtonSettings::default(), Par::Seq).unwrap();
        field_at(&end, &solver.solve(&problem, &[t]).unwrap()[0].u).0[2] / t
    };
    let (tiny, small) = (per_load(1e-6), per_load(1e-3));
    assert!(((tiny - small) / small).abs() < 1e-6, "{tiny} vs {small} per unit load");
    // The beat's and Land's bordered Newton, λ held at the same load.
    let mut solver = Solver::new(&problem, NewtonSettings::default(), Par::Seq).unwrap();
    let (mut u, mut lambda) = (vec![0.0; disc.dofs()], 1e-6);
    let no_volume = |u: &[f64]| (0.0, vec![0.0; u.len()]);
    solver.solve_bordered(&problem, &mut u, &mut lambda, SideCondition::load(1e-6), &no_volume).unwrap();
    let bordered = field_at(&end, &u).0[2] / 1e-6;
    assert!(((bordered - small) / small).abs() < 1e-6, "{bordered} vs {small} per unit load");
}

/// A viscous wall's dashpot in time: a bar (ν = 0, so uniaxial stress is exact with the clamped
/// end) under a dead traction σ applied at t = 0 creeps as Kelvin–Voigt, ε(t) = (σ/E)(1 − e^{−t/τ}),
/// τ = η/E. Stepped by backward Euler (the beat's steps: one solve per step with the dashpot
/// from the step's start), the tip strain is the recurrence ε_{n+1} = (σ + (η/h) ε_n)/(E + η/h)
/// to the small-strain error, and its error against the closed form falls at order one in h.
#[test]
fn a_viscous_bar_creeps_as_kelvin_voigt() {
    let disc = block([5, 3, 3], 2, true);
    let (e_mod, eta, sigma, t_end) = (100.0, 10.0, 0.01, 0.1);
    let elastic = Arc::new(StVenantKirchhoff { youngs_modulus: e_mod, poisson_ratio: 0.0 });
    let clamp = Constraint {
        face: disc.face("x0").unwrap(),
        components: [true; 3],
        displacement: Affine { gradient: [[0.0; 3]; 3], offset: [0.0; 3] },
        penalty: 100.0,
        edge: None,
    };
    let loads = vec![Load::Traction { face: disc.face("x1").unwrap(), traction: [sigma, 0.0, 0.0] }];
    let tip_strain = |steps: usize| {
        let h = t_end / steps as f64;
        let mut u = vec![0.0; disc.dofs()];
        for _ in 0..steps {
            let material = Arc::new(Dashpot::over_step(elastic.clone(), eta, h, &disc, &u));
            let problem = Problem {
                disc: disc.clone(),
                material,
                constraints: vec![clamp.clone()],
                loads: loads.clone(),
                springs: vec![],
            };
            let mut solver =
                Solver::new(&problem, NewtonSettings { rtol: 1e-12, ..Default::default() }, Par::Seq).unwrap();
            u = solver.solve(&problem, &[1.0]).unwrap().pop().unwrap().u;
        }
        field_at(&disc.probe([2.0, 0.5, 0.5]).unwrap(), &u).0[0] / 2.0
    };
    let exact = sigma / e_mod * (1.0 - (-t_end * e_mod / eta).exp());
    let mut errors = vec![];
    for steps in [5, 10, 20] {
        let h = t_end / steps as f64;
        let recurrence = (0..steps).fold(0.0, |e: f64, _| (sigma + eta / h * e) / (e_mod + eta / h));
        let got = tip_strain(steps);
        assert!(
            (got - recurrence).abs() < 1e-3 * recurrence,
            "{steps} steps: {got:e} vs backward Euler {recurrence:e}"
        );
        errors.push((got - exact).abs() / exact);
    }
    let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
    eprintln!("Kelvin–Voigt creep: relative errors {errors:.3?}, observed orders {orders:.2?}");
    assert!(orders.iter().all(|p| (0.8..1.2).contains(p)), "{orders:?}");
}
