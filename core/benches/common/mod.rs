//! Helpers shared by the benchmark tables.

use faer::Par;
use std::time::Instant;

/// Runs `f` and returns its value with the seconds it took.
pub fn time<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = Instant::now();
    let out = f();
    (out, t.elapsed().as_secs_f64())
}

/// Runs `f(threads, par)` inside a rayon pool of 1 and then 2 threads, with faer's matching
/// parallelism.
pub fn for_threads(mut f: impl FnMut(usize, Par) + Send) {
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
        let par = if threads == 1 { Par::Seq } else { Par::rayon(threads) };
        pool.install(|| f(threads, par));
    }
}
