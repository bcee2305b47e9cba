//! `worker --listen ADDR [--slots N] [--threads T] [--token-file F] [--tls-cert F --tls-key F]
//! [--publish DIR]`: serves simulations to a coordinator over gRPC (DESIGN §8). Binds loopback
//! unless told otherwise; prints `listening on ADDR` once ready (port 0 picks a free port) and,
//! with `--publish`, writes that address into a rendezvous directory.
//!
//! The whole worker is this library's [`main_from`], so the `worker` binary and the Python
//! package's `lvcal-worker` command are one program.

pub mod service;

use clap::Parser;
use lvcal_proto::v1::worker_server::WorkerServer;
use service::{Faults, Handle, Limits, Service};
use std::net::SocketAddr;
use std::sync::Arc;
use tonic::{Request, Status};

/// An lvcal worker.
#[derive(Parser, Debug)]
#[command(name = "worker", version, about)]
struct Args {
    /// Address to listen on (host:port); port 0 picks a free one. Loopback by default.
    #[arg(long, default_value = "127.0.0.1:50051")]
    listen: SocketAddr,
    /// Simulations run at once, at least 1.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    slots: u32,
    /// Threads per simulation (default: the cores divided among the slots).
    #[arg(long)]
    threads: Option<usize>,
    /// File holding a bearer token; when given, every request must carry it.
    #[arg(long)]
    token_file: Option<std::path::PathBuf>,
    /// Largest model (particles) accepted, at least 1.
    #[arg(long, default_value_t = 100_000, value_parser = at_least_one())]
    max_particles: usize,
    /// Most memory (GiB) one objective's discretisation may take, estimated before it is built;
    /// a finite number > 0.
    #[arg(long, default_value_t = 8.0, value_parser = positive_gib)]
    max_memory_gib: f64,
    /// Most load or pressure steps per evaluation accepted, at least 1.
    #[arg(long, default_value_t = 10_000, value_parser = at_least_one())]
    max_steps: usize,
    /// Largest request accepted (bytes).
    #[arg(long, default_value_t = 16 << 20)]
    max_request_bytes: usize,
    /// TLS certificate chain (PEM); with --tls-key, the worker serves TLS only.
    #[arg(long, requires = "tls_key")]
    tls_cert: Option<std::path::PathBuf>,
    /// TLS private key (PEM) of --tls-cert.
    #[arg(long, requires = "tls_cert")]
    tls_key: Option<std::path::PathBuf>,
    /// Publish this worker's address in this rendezvous directory (shared file system) once
    /// it listens, and stop when a `stop` file appears there (coordinator `--rendezvous`).
    #[arg(long)]
    publish: Option<std::path::PathBuf>,
    /// Host name or IP to publish [default: the listen IP, or this machine's host name when
    /// listening on all interfaces].
    #[arg(long, requires = "publish")]
    advertise: Option<String>,
    /// Seconds jobs in flight may take to finish after a stop signal before they are abandoned.
    #[arg(long, default_value_t = 5.0)]
    grace: f64,
    /// Objectives kept in the cache (least recently added dropped first).
    #[arg(long, default_value_t = 4)]
    cache: usize,
    /// Testing aid: answer every job after the first N with an error.
    #[arg(long, hide = true)]
    fault_fail_after: Option<usize>,
    /// Exit when standard input closes: a parent that spawns this worker holds its stdin, so
    /// the worker ends with the parent even when the parent is killed (`--local` workers).
    #[arg(long)]
    exit_with_stdin: bool,
    /// Testing aid: never answer jobs after the first N.
    #[arg(long, hide = true)]
    fault_hang_after: Option<usize>,
}

/// A count of at least 1: a limit of 0 would start a worker that refuses every job.
fn at_least_one() -> clap::builder::RangedU64ValueParser<usize> {
    clap::builder::RangedU64ValueParser::<usize>::new().range(1..)
}

/// A memory limit in GiB: finite and > 0.
fn positive_gib(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(g) if g.is_finite() && g > 0.0 => Ok(g),
        Ok(g) => Err(format!("{g}: must be a finite number of GiB > 0")),
        Err(e) => Err(e.to_string()),
    }
}

/// Runs the worker with the command line `argv` (its first item the program's name) until it
/// is stopped; a bad command line is an error with clap's usage text (`--help` and `--version`
/// print theirs and return Ok).
pub fn main_from<I, T>(argv: I) -> anyhow::Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let args = match Args::try_parse_from(argv) {
        Ok(a) => a,
        Err(e) if !e.use_stderr() => {
            e.print()?;
            return Ok(());
        }
        Err(e) => anyhow::bail!("{e}"),
    };
    tokio::runtime::Builder::new_multi_thread().enable_all().build()?.block_on(serve(args))
}

async fn serve(args: Args) -> anyhow::Result<()> {
    // A host process (Python) may have set its own subscriber: then that one stays.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .try_init();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = args.threads.unwrap_or((cores / args.slots.max(1) as usize).max(1));
    let token = match &args.token_file {
        Some(f) => Some(
            std::fs::read_to_string(f)
                .map_err(|e| anyhow::anyhow!("--token-file {}: {e}", f.display()))?
                .trim()
                .to_string(),
        ),
        None => None,
    };
    let limits = Limits {
        max_particles: args.max_particles,
        max_memory_bytes: (args.max_memory_gib * (1u64 << 30) as f64) as u64,
        max_steps: args.max_steps,
        cached_objectives: args.cache,
    };
    if args.exit_with_stdin {
        std::thread::spawn(|| {
            let _ = std::io::copy(&mut std::io::stdin().lock(), &mut std::io::sink());
            std::process::exit(0);
        });
    }
    let faults = Faults { fail_after: args.fault_fail_after, hang_after: args.fault_hang_after };
    let service = Arc::new(Service::new(args.slots.max(1), threads, limits, faults)?);
    let check = move |req: Request<()>| -> Result<Request<()>, Status> {
        let Some(token) = &token else { return Ok(req) };
        match req.metadata().get("authorization").and_then(|v| v.to_str().ok()) {
            Some(v) if v.strip_prefix("Bearer ") == Some(token.as_str()) => Ok(req),
            Some(_) => Err(Status::unauthenticated("wrong bearer token")),
            None => Err(Status::unauthenticated("this worker requires a bearer token")),
        }
    };
    let server = WorkerServer::new(Handle(service.clone()))
        .max_decoding_message_size(args.max_request_bytes)
        .max_encoding_message_size(args.max_request_bytes);
    let (health, health_service) = tonic_health::server::health_reporter();
    health.set_serving::<WorkerServer<Handle>>().await;
    let listener = tokio::net::TcpListener::bind(args.listen).await?;
    let addr = listener.local_addr()?;
    tracing::info!(%addr, slots = args.slots, threads, "worker listening");
    let published = match &args.publish {
        Some(dir) => {
            let host = args.advertise.clone().unwrap_or_else(|| match addr.ip() {
                ip if ip.is_unspecified() => gethostname::gethostname().to_string_lossy().into_owned(),
                ip => ip.to_string(),
            });
            let file = lvcal_proto::rendezvous::publish(dir, &host, addr.port())
                .map_err(|e| anyhow::anyhow!("--publish {}: {e}", dir.display()))?;
            tracing::info!(file = %file.display(), "address published");
            Some(file)
        }
        None => None,
    };
    println!("listening on {addr}");
    use std::io::Write;
    std::io::stdout().flush()?;
    let mut builder = tonic::transport::Server::builder();
    if let (Some(cert), Some(key)) = (&args.tls_cert, &args.tls_key) {
        let read = |f: &std::path::Path| std::fs::read(f).map_err(|e| anyhow::anyhow!("{}: {e}", f.display()));
        let identity = tonic::transport::Identity::from_pem(read(cert)?, read(key)?);
        builder = builder
            .tls_config(tonic::transport::ServerTlsConfig::new().identity(identity))
            .map_err(|e| anyhow::anyhow!("--tls-cert/--tls-key: {e}"))?;
    }
    // On the stop signal the worker drains: health says NOT_SERVING, new jobs are refused with
    // UNAVAILABLE (the coordinator moves them), and jobs in flight get `--grace` seconds to
    // finish before the server stops — so a client that keeps its connection open cannot hold
    // the worker past the workload manager's kill timeout.
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let serve = builder
        .add_service(health_service)
        .add_service(tonic::service::interceptor::InterceptedService::new(server, check))
        .serve_with_incoming_shutdown(tonic::transport::server::TcpIncoming::from(listener), async {
            let _ = stop_rx.await;
        });
    tokio::pin!(serve);
    tokio::select! {
        r = &mut serve => r?,
        _ = shutdown(args.publish.clone()) => {
            tracing::info!("draining");
            health.set_not_serving::<WorkerServer<Handle>>().await;
            service.drain();
            let deadline = std::time::Instant::now() + std::time::Duration::from_secs_f64(args.grace.max(0.0));
            while service.in_flight() > 0 && std::time::Instant::now() < deadline {
                tokio::time::sleep(std::time::Duration::from_millis(20)).await;
            }
            if service.in_flight() > 0 {
                tracing::warn!(grace_s = args.grace, jobs = service.in_flight(), "jobs still in flight abandoned");
            }
            let _ = stop_tx.send(());
            let _ = tokio::time::timeout(std::time::Duration::from_millis(500), &mut serve).await;
        }
    }
    if let Some(file) = published {
        let _ = std::fs::remove_file(file);
    }
    tracing::info!("worker stopped");
    Ok(())
}

/// Resolves on Ctrl-C, SIGTERM (what `scancel` and Kubernetes send) or a stop requested in the
/// rendezvous directory: in-flight requests finish, new ones are refused.
async fn shutdown(rendezvous: Option<std::path::PathBuf>) {
    let stop = async {
        match rendezvous {
            Some(dir) => {
                let mark = lvcal_proto::rendezvous::stop_mark(&dir);
                while !lvcal_proto::rendezvous::stop_requested(&dir, mark) {
                    tokio::time::sleep(std::time::Duration::from_millis(250)).await;
                }
            }
            None => std::future::pending::<()>().await,
        }
    };
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        if let Ok(mut s) = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            s.recv().await;
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! { _ = ctrl_c => {}, _ = term => {}, _ = stop => {} }
}
