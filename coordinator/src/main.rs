//! `coordinator --job FILE [--out DIR]`: runs a job file and writes `DIR/result.json`.

use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// Runs an lvcal job file (JSON) and writes its results.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// The job file (JSON), e.g. examples/cantilever.json.
    #[arg(long)]
    job: PathBuf,
    /// Output directory (default: `out/<job file stem>`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Threads for assembly and factorisation [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let job = match lvcal_coordinator::job::load(&args.job) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let out = args.out.unwrap_or_else(|| {
        let stem = args.job.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "job".into());
        PathBuf::from("out").join(stem)
    });
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = match rayon_pool(threads) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    match pool.install(|| lvcal_coordinator::run(&job, &out, threads)) {
        Ok(outcome) => {
            for line in outcome.summary {
                println!("{line}");
            }
            println!("wrote {}", out.join("result.json").display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn rayon_pool(threads: usize) -> Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> {
    rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build()
}
