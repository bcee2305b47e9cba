//! `coordinator --job FILE [--out DIR] [--local N | --workers A,B | --hostfile F] [--resume]`:
//! runs a job file and writes `DIR/result.json`; a calibration's simulations run on gRPC
//! workers (two local ones by default) or, with `--local 0`, in this process.

use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// Runs an lvcal job file (JSON) and writes its results.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// The job file (JSON), e.g. examples/cantilever.json.
    #[arg(long, required_unless_present = "schema")]
    job: Option<PathBuf>,
    /// Print the JSON Schema of a job kind (cantilever, calibrate, simulate, land2015,
    /// synthesize, diagnose, import, subject) or of a model file (`model`) and exit.
    #[arg(long, value_name = "KIND", conflicts_with = "job")]
    schema: Option<String>,
    /// Output directory (default: `out/<job file stem>`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Threads for assembly and factorisation [default: all cores]; shared among local
    /// workers.
    #[arg(long)]
    threads: Option<usize>,
    /// Local workers to spawn on loopback for a calibration; 0 evaluates in this process.
    /// Default: 2, or 0 when --workers or --hostfile is given.
    #[arg(long)]
    local: Option<usize>,
    /// Worker addresses host:port, comma separated.
    #[arg(long, value_delimiter = ',')]
    workers: Vec<String>,
    /// File of worker addresses, one host:port per line, re-read before every batch (workers
    /// that join mid-run are used). Inside Slurm: see deploy/README.md.
    #[arg(long)]
    hostfile: Option<PathBuf>,
    /// Bearer token file for workers started with --token-file.
    #[arg(long)]
    token_file: Option<PathBuf>,
    /// Talk TLS to the workers, trusting this CA certificate (PEM).
    #[arg(long)]
    tls_ca: Option<PathBuf>,
    /// Name the workers' certificates must carry (default: each address's host).
    #[arg(long, requires = "tls_ca")]
    tls_domain: Option<String>,
    /// Seconds a job may run on a worker before it is moved to another.
    #[arg(long, default_value_t = 600.0)]
    job_timeout: f64,
    /// Seconds to wait for a worker when none is alive before failing.
    #[arg(long, default_value_t = 60.0)]
    wait_for_workers: f64,
    /// Continue a killed calibration from the evaluation log in the output directory.
    #[arg(long)]
    resume: bool,
    /// host:port names resolved before every batch; every address one resolves to is a worker
    /// (a Kubernetes headless Service: deploy/k8s/).
    #[arg(long, value_delimiter = ',')]
    workers_dns: Vec<String>,
    /// Rendezvous directory (shared file system) where workers publish their addresses
    /// (`worker --publish DIR`); re-read before every batch.
    #[arg(long)]
    rendezvous: Option<PathBuf>,
    /// Wait (up to --wait-for-workers) for this many workers in the rendezvous directory
    /// before the first batch.
    #[arg(long)]
    expect_workers: Option<usize>,
    /// Ask the rendezvous directory's workers to stop when the job ends.
    #[arg(long)]
    stop_workers: bool,
    /// Inside a Slurm job: rendezvous in $LVCAL_RENDEZVOUS or
    /// $SLURM_SUBMIT_DIR/.lvcal-rendezvous/$SLURM_JOB_ID, expect $LVCAL_EXPECT_WORKERS (else
    /// $SLURM_NTASKS) workers, stop them at the end (deploy/slurm/).
    #[arg(long)]
    slurm: bool,
    /// MPI-style launch of this one binary on K ranks (`srun -n K`, `mpirun -np K`): rank 0
    /// runs the job, every other rank becomes a worker publishing in the rendezvous directory
    /// (--rendezvous, or the Slurm job's).
    #[arg(long)]
    mpi: bool,
    /// Address the worker ranks of --mpi listen on (port picked by the system); 0.0.0.0 to be
    /// reachable from other nodes.
    #[arg(long, default_value = "127.0.0.1")]
    worker_bind: std::net::IpAddr,
}

fn main() -> ExitCode {
    let mut args = Args::parse();
    if let Some(kind) = &args.schema {
        return match lvcal_coordinator::job::schema::of(kind) {
            Some(schema) => {
                println!("{}", serde_json::to_string_pretty(&schema).expect("a schema serialises"));
                ExitCode::SUCCESS
            }
            None => {
                eprintln!("error: --schema {kind}: unknown kind; one of {:?}", lvcal_coordinator::job::schema::SCHEMAS);
                ExitCode::from(2)
            }
        };
    }
    let Some(job_path) = args.job.clone() else {
        eprintln!("error: --job is required");
        return ExitCode::from(2);
    };
    if let Err(e) = cluster_roles(&mut args) {
        eprintln!("error: {e:#}");
        return ExitCode::from(2);
    }
    let job = match lvcal_coordinator::job::load(&job_path) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let out = args.out.unwrap_or_else(|| {
        let stem = job_path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "job".into());
        PathBuf::from("out").join(stem)
    });
    let threads = lvcal_coordinator::dispatch::threads(args.threads);
    let pool = match lvcal_coordinator::dispatch::thread_pool(threads) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(std::time::Duration::from_secs_f64(v))
        } else {
            Err(format!("--{name} {v}: must be a positive number of seconds"))
        }
    };
    let (job_timeout, wait_for_workers) =
        match (positive("job-timeout", args.job_timeout), positive("wait-for-workers", args.wait_for_workers)) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(e), _) | (_, Err(e)) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        };
    let remote = !args.workers.is_empty()
        || args.hostfile.is_some()
        || args.rendezvous.is_some()
        || !args.workers_dns.is_empty();
    let tls_ca =
        match args.tls_ca.as_ref().map(|f| std::fs::read(f).map_err(|e| format!("--tls-ca {}: {e}", f.display()))) {
            Some(Err(e)) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
            Some(Ok(pem)) => Some(pem),
            None => None,
        };
    let dispatch = lvcal_coordinator::Dispatch {
        local: args.local.unwrap_or(if remote { 0 } else { 2 }),
        sources: lvcal_coordinator::remote::Sources {
            addresses: args.workers,
            hostfile: args.hostfile,
            rendezvous: args.rendezvous.clone(),
            dns: args.workers_dns,
        },
        token_file: args.token_file,
        settings: lvcal_coordinator::remote::PoolSettings {
            job_timeout,
            wait_for_workers,
            tls_ca,
            tls_domain: args.tls_domain,
            ..Default::default()
        },
        resume: args.resume,
        expect_workers: args.expect_workers,
        worker_program: None,
    };
    let outcome = pool.install(|| lvcal_coordinator::run(&job, &out, threads, &dispatch));
    if let (true, Some(dir)) = (args.stop_workers, &args.rendezvous) {
        if let Err(e) = lvcal_proto::rendezvous::request_stop(dir) {
            eprintln!("lvcal: could not ask the workers in {} to stop: {e}", dir.display());
        }
    }
    match outcome {
        Ok(outcome) => {
            // The results are written; a reader that went away (`| head`) is not an error.
            use std::io::Write;
            let mut stdout = std::io::stdout().lock();
            for line in outcome.summary {
                let _ = writeln!(stdout, "{line}");
            }
            let _ = writeln!(stdout, "wrote {}", out.join("result.json").display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Applies --slurm and --mpi: the rendezvous directory, the workers to expect, and — on a
/// worker rank of an MPI-style launch — replaces this process by a worker (never returns).
fn cluster_roles(args: &mut Args) -> anyhow::Result<()> {
    use lvcal_coordinator::cluster;
    if args.slurm {
        args.rendezvous.get_or_insert(cluster::slurm_rendezvous()?);
        if args.expect_workers.is_none() && !args.mpi {
            let var = |k: &str| std::env::var(k).ok().and_then(|v| v.parse().ok());
            args.expect_workers = var("LVCAL_EXPECT_WORKERS").or_else(|| var("SLURM_NTASKS"));
        }
        args.stop_workers = true;
    }
    if !args.mpi {
        return Ok(());
    }
    let (rank, size) = cluster::rank_and_size()?;
    if args.rendezvous.is_none() && std::env::var_os("SLURM_JOB_ID").is_some() {
        args.rendezvous = Some(cluster::slurm_rendezvous()?);
    }
    let dir = args
        .rendezvous
        .clone()
        .ok_or_else(|| anyhow::anyhow!("--mpi needs --rendezvous DIR on a shared file system"))?;
    if rank > 0 {
        use std::os::unix::process::CommandExt;
        let mut cmd = std::process::Command::new(lvcal_coordinator::local::worker_binary()?);
        cmd.arg("--listen").arg(std::net::SocketAddr::new(args.worker_bind, 0).to_string());
        cmd.arg("--publish").arg(&dir).args(["--slots", "1"]);
        if let Some(t) = args.threads {
            cmd.arg("--threads").arg(t.to_string());
        }
        if let Some(f) = &args.token_file {
            cmd.arg("--token-file").arg(f);
        }
        let err = cmd.exec();
        anyhow::bail!("rank {rank}: cannot start the worker: {err}");
    }
    args.expect_workers = Some(size - 1);
    args.stop_workers = true;
    args.local = Some(0);
    Ok(())
}
