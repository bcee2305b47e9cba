//! The Land et al. (2015) benchmarks under refinement: each problem's reported points on a
//! sequence of lattices at A_comp = 5000 kPa, with supports of 2 lattice spacings and of 2
//! across the wall, 1.5 along it (the LV's), the change from the previous lattice, the time
//! each solve takes on one thread and the solver's counts (`docs/performance.md`, "Land et al.
//! 2015 at converged resolution"). An example job's lattice is converged when the next lattice
//! moves its points by less than 0.1 mm.
//! Run: `cargo bench -p lvcal-core --bench land2015 [-- 1|2|3 …] [--fine]` (problems 2 and 3 by
//! default; `--fine` adds the finest lattice of each and the supports of 2 past
//! 4 × (16 × 16 + 1)).

use lvcal_core::benchmarks::land2015::{problem1, problem2, problem3, Answer};
use lvcal_core::numerics::discretisation::{Settings, Support};

#[allow(dead_code)] // one thread only: `for_threads` is not used here
mod common;
use common::time;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let fine = args.iter().any(|a| a == "--fine");
    let mut problems: Vec<u8> = args.iter().filter_map(|a| a.parse().ok()).collect();
    if problems.is_empty() {
        problems = vec![2, 3];
    }
    println!("| problem | lattice | particles | support | solve (s) | Newton its | factorisations | Krylov steps | points (s) | assembly (s) | LU (s) | solves (s) | reported points (mm) | moved from the previous lattice (mm) |");
    println!("|---:|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|");
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a thread pool");
    pool.install(|| {
        for problem in problems {
            let (mut lattices, supports, bulk_kpa) = match problem {
                1 => (vec![[21, 3, 3], [31, 5, 5], [41, 7, 7]], vec![Support::Uniform(2.0)], 5000.0),
                _ => (
                    vec![[3, 12, 12], [4, 16, 16], [5, 20, 20]],
                    vec![Support::Uniform(2.0), Support::PerDirection([2.0, 1.5, 1.5])],
                    5000.0,
                ),
            };
            if fine {
                lattices.push(if problem == 1 { [61, 9, 9] } else { [6, 24, 24] });
            }
            let mut previous: Vec<Option<Vec<[f64; 3]>>> = vec![None; supports.len()];
            for &lattice in &lattices {
                for (support, previous) in supports.iter().copied().zip(previous.iter_mut()) {
                    // Supports of 2 past 4 × (16 × 16 + 1) are dear (625 s at 2005 particles with plain Newton): `--fine` only.
                    if support == Support::Uniform(2.0) && problem != 1 && lattice[0] > 4 && !fine {
                        continue;
                    }
                    let settings = Settings { particles: lattice, support, bulk_order: Some(1), ..Settings::default() };
                    // The ellipsoid's lattice closes in one particle per layer at the apex.
                    let particles =
                        if problem == 1 { lattice.iter().product() } else { lattice[0] * (lattice[1] * lattice[2] + 1) };
                    let (answer, secs) = time(|| solve(problem, settings, bulk_kpa));
                    let (points, s) = match answer {
                        Ok(Answer { points, stats }) => (points, stats),
                        Err(e) => {
                            println!("| {problem} | {lattice:?} | {particles} | {support} | {secs:.1} | | | | | | | | {e} | – |");
                            *previous = None;
                            continue;
                        }
                    };
                    let moved = previous.as_ref().map_or("–".to_string(), |p| format!("{:.3}", distance(p, &points)));
                    let shown: Vec<String> =
                        points.iter().map(|x| format!("({:.3}, {:.3}, {:.3})", x[0], x[1], x[2])).collect();
                    println!(
                        "| {problem} | {lattice:?} | {particles} | {support} | {secs:.1} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {moved} |",
                        s.newton_iterations,
                        s.factorisations,
                        s.krylov_steps,
                        s.points_s,
                        s.assembly_s,
                        s.factorisation_s,
                        s.solves_s,
                        shown.join(" ")
                    );
                    *previous = Some(points);
                }
            }
        }
    });
}

/// The problem's reported points (the beam's tip, or the endocardial and epicardial apex) and
/// the solver's work.
fn solve(problem: u8, settings: Settings, bulk_kpa: f64) -> Result<Answer<Vec<[f64; 3]>>, String> {
    let par = faer::Par::Seq;
    let both = |a: Answer<([f64; 3], [f64; 3])>| Answer { points: vec![a.points.0, a.points.1], stats: a.stats };
    let out = match problem {
        1 => problem1(settings, bulk_kpa, 5, par).map(|a| Answer { points: vec![a.points], stats: a.stats }),
        2 => problem2(settings, bulk_kpa, 10, par).map(both),
        _ => problem3(settings, bulk_kpa, 10, par).map(both),
    };
    out.map_err(|e| e.to_string())
}

/// The largest distance between corresponding points (mm).
fn distance(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>().sqrt()).fold(0.0, f64::max)
}
