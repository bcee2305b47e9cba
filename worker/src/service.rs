//! The `Worker` gRPC service: a bounded cache of objectives (each with its prepared
//! evaluators: discretisation, pattern, symbolic factorisation), a semaphore of slots, and one
//! rayon pool per slot so that simulations never oversubscribe the cores.

use lvcal_core::calibration::objective::{Objective, SCHEMA};
use lvcal_core::calibration::optim::Evaluator;
use lvcal_core::calibration::optim::{EvalFailure, FailureKind};
use lvcal_proto::v1::worker_server::Worker;
use lvcal_proto::v1::{
    failure, simulate_event, simulate_reply, Failure, InfoReply, InfoRequest, NotCached, PutObjectiveReply,
    PutObjectiveRequest, SimulateEvent, SimulateReply, SimulateRequest, Values,
};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::Semaphore;
use tonic::{Request, Response, Status};

/// Work limits: an objective beyond them is refused with RESOURCE_EXHAUSTED.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Particles of the model's discretisation.
    pub max_particles: usize,
    /// Memory of one objective's discretisation (bytes, estimated from its settings before
    /// anything is allocated).
    pub max_memory_bytes: u64,
    /// Load or pressure steps of one evaluation.
    pub max_steps: usize,
    /// Objectives kept in the cache.
    pub cached_objectives: usize,
}

/// Injected faults, for testing the coordinator's fault handling (hidden CLI flags).
#[derive(Clone, Copy, Debug, Default)]
pub struct Faults {
    /// Answer every job after the first `n` with an INTERNAL error.
    pub fail_after: Option<usize>,
    /// Never answer jobs after the first `n`, holding their slot (a stuck simulation).
    pub hang_after: Option<usize>,
}

const GIB: f64 = (1u64 << 30) as f64;

/// A prepared evaluator of one objective.
type Prepared = Box<dyn Evaluator + Send>;

/// An objective and its idle evaluators (one is built per concurrent use).
struct Entry {
    hash: String,
    objective: Arc<Objective>,
    idle: Vec<Prepared>,
}

/// The service state.
pub struct Service {
    slots: u32,
    threads: usize,
    limits: Limits,
    faults: Faults,
    permits: Arc<Semaphore>,
    pools: Arc<Mutex<Vec<rayon::ThreadPool>>>,
    cache: Arc<Mutex<VecDeque<Entry>>>,
    jobs: AtomicUsize,
    /// Jobs accepted and not yet answered.
    in_flight: Arc<AtomicUsize>,
    /// Set on a stop request: new jobs are refused, those in flight finish.
    draining: AtomicBool,
}

/// Counts a job in flight for as long as it lives.
struct InFlight(Arc<AtomicUsize>);

impl Drop for InFlight {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

impl Service {
    /// `slots` simulations at once, each on its own pool of `threads` threads.
    pub fn new(slots: u32, threads: usize, limits: Limits, faults: Faults) -> anyhow::Result<Self> {
        let pools = (0..slots)
            .map(|_| rayon::ThreadPoolBuilder::new().num_threads(threads).build())
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            slots,
            threads,
            limits,
            faults,
            permits: Arc::new(Semaphore::new(slots as usize)),
            pools: Arc::new(Mutex::new(pools)),
            cache: Arc::new(Mutex::new(VecDeque::new())),
            jobs: AtomicUsize::new(0),
            in_flight: Arc::new(AtomicUsize::new(0)),
            draining: AtomicBool::new(false),
        })
    }

    /// Stops taking jobs; those in flight go on ([`Self::in_flight`]).
    pub fn drain(&self) {
        self.draining.store(true, Ordering::SeqCst);
    }

    /// Jobs accepted and not yet answered.
    pub fn in_flight(&self) -> usize {
        self.in_flight.load(Ordering::SeqCst)
    }

    /// Takes an evaluator of the objective `hash` (one is built later if none is idle); `None`
    /// when the objective is not cached.
    fn checkout(&self, hash: &str) -> Option<(Arc<Objective>, Option<Prepared>)> {
        let mut cache = self.cache.lock().expect("cache lock");
        let entry = cache.iter_mut().find(|e| e.hash == hash)?;
        Some((entry.objective.clone(), entry.idle.pop()))
    }

    /// Runs one job on a free slot; `started` hears once the job holds it.
    async fn run(&self, req: SimulateRequest, started: Option<&Events>) -> Result<SimulateReply, Status> {
        if self.draining.load(Ordering::SeqCst) {
            return Err(Status::unavailable("worker draining: it takes no new jobs"));
        }
        self.in_flight.fetch_add(1, Ordering::SeqCst);
        let _counted = InFlight(self.in_flight.clone());
        let n = self.jobs.fetch_add(1, Ordering::SeqCst);
        if self.faults.fail_after.is_some_and(|k| n >= k) {
            return Err(Status::internal("injected fault"));
        }
        let Some((objective, evaluator)) = self.checkout(&req.objective_hash) else {
            let outcome = simulate_reply::Outcome::NotCached(NotCached { objective_hash: req.objective_hash });
            return Ok(SimulateReply { job_id: req.job_id, outcome: Some(outcome), elapsed_s: 0.0 });
        };
        let names = objective.names().len();
        if req.parameters.len() != names {
            return Err(Status::invalid_argument(format!(
                "parameters: {} values for {names} parameters",
                req.parameters.len()
            )));
        }
        // The slot (permit and thread pool) and the evaluator travel with the computation, so
        // they come back when it ends even if the request is cancelled meanwhile.
        let permit = self.permits.clone().acquire_owned().await.map_err(|_| Status::unavailable("shutting down"))?;
        if let Some(tx) = started {
            let _ = tx.send(Ok(SimulateEvent { event: Some(simulate_event::Event::Started(true)) })).await;
        }
        if self.faults.hang_after.is_some_and(|k| n >= k) {
            std::future::pending::<()>().await;
        }
        let (pools, cache, threads) = (self.pools.clone(), self.cache.clone(), self.threads);
        let (hash, theta) = (req.objective_hash.clone(), req.parameters.clone());
        let outcome = tokio::task::spawn_blocking(move || {
            let _permit = permit;
            let pool = pools.lock().expect("pool lock").pop().expect("a pool per permit");
            let out = pool.install(|| {
                let par = if threads > 1 { faer::Par::rayon(threads) } else { faer::Par::Seq };
                let start = std::time::Instant::now();
                let mut evaluator = match evaluator {
                    Some(e) => e,
                    None => objective.evaluator(par).map_err(|e| Status::invalid_argument(e.to_string()))?,
                };
                let result = evaluator.evaluate(std::slice::from_ref(&theta)).pop().expect("one result");
                if let Some(e) = cache.lock().expect("cache lock").iter_mut().find(|e| e.hash == hash) {
                    e.idle.push(evaluator);
                }
                Ok::<_, Status>((result, start.elapsed().as_secs_f64()))
            });
            pools.lock().expect("pool lock").push(pool);
            out
        })
        .await
        .map_err(|e| Status::internal(format!("simulation panicked: {e}")));
        let (result, elapsed_s) = outcome??;
        let outcome = Some(match result {
            Ok(values) => simulate_reply::Outcome::Values(Values { values }),
            Err(f) => simulate_reply::Outcome::Failure(failure_message(f)),
        });
        tracing::debug!(job = req.job_id, elapsed_s, "job done");
        Ok(SimulateReply { job_id: req.job_id, outcome, elapsed_s })
    }
}

/// The events of one streamed job.
type Events = tokio::sync::mpsc::Sender<Result<SimulateEvent, Status>>;

/// A failure as the protocol carries it, with its kind.
fn failure_message(f: EvalFailure) -> Failure {
    let kind = match f.kind {
        FailureKind::Model => failure::Kind::Model,
        FailureKind::Unavailable => failure::Kind::Unavailable,
    };
    Failure { kind: kind as i32, reason: f.reason }
}

/// The shared service, as tonic serves it.
#[derive(Clone)]
pub struct Handle(pub Arc<Service>);

impl std::ops::Deref for Handle {
    type Target = Service;
    fn deref(&self) -> &Service {
        &self.0
    }
}

#[tonic::async_trait]
impl Worker for Handle {
    async fn info(&self, _: Request<InfoRequest>) -> Result<Response<InfoReply>, Status> {
        Ok(Response::new(InfoReply {
            version: env!("CARGO_PKG_VERSION").to_string(),
            slots: self.slots,
            model_schema: SCHEMA,
            build: format!(
                "lvcal-worker {} {} ({})",
                env!("CARGO_PKG_VERSION"),
                env!("LVCAL_BUILD_HASH"),
                std::env::consts::ARCH
            ),
            threads: self.threads as u32,
        }))
    }

    async fn put_objective(&self, req: Request<PutObjectiveRequest>) -> Result<Response<PutObjectiveReply>, Status> {
        let req = req.into_inner();
        if req.model_schema != SCHEMA {
            return Err(Status::failed_precondition(format!(
                "objective schema {} not supported (this worker: {SCHEMA})",
                req.model_schema
            )));
        }
        let objective: Objective = serde_json::from_str(&req.objective_json)
            .map_err(|e| Status::invalid_argument(format!("objective_json: {e}")))?;
        objective.validate().map_err(|e| Status::invalid_argument(format!("objective: {e}")))?;
        if objective.hash() != req.hash {
            return Err(Status::invalid_argument(format!("hash: {} does not match the objective", req.hash)));
        }
        if objective.particles() > self.limits.max_particles {
            return Err(Status::resource_exhausted(format!(
                "objective has {} particles; this worker takes at most {}",
                objective.particles(),
                self.limits.max_particles
            )));
        }
        if objective.memory_bytes() > self.limits.max_memory_bytes {
            return Err(Status::resource_exhausted(format!(
                "objective needs ≈ {} GiB for its discretisation; this worker takes at most {} GiB",
                significant(objective.memory_bytes() as f64 / GIB),
                significant(self.limits.max_memory_bytes as f64 / GIB)
            )));
        }
        if objective.steps() > self.limits.max_steps {
            return Err(Status::resource_exhausted(format!(
                "objective has {} steps; this worker takes at most {}",
                objective.steps(),
                self.limits.max_steps
            )));
        }
        let mut cache = self.cache.lock().expect("cache lock");
        if !cache.iter().any(|e| e.hash == req.hash) {
            cache.push_back(Entry { hash: req.hash, objective: Arc::new(objective), idle: Vec::new() });
            while cache.len() > self.limits.cached_objectives.max(1) {
                cache.pop_front();
            }
        }
        Ok(Response::new(PutObjectiveReply {}))
    }

    async fn simulate(&self, req: Request<SimulateRequest>) -> Result<Response<SimulateReply>, Status> {
        self.run(req.into_inner(), None).await.map(Response::new)
    }

    type SimulateStreamStream = tokio_stream::wrappers::ReceiverStream<Result<SimulateEvent, Status>>;

    async fn simulate_stream(
        &self,
        req: Request<SimulateRequest>,
    ) -> Result<Response<Self::SimulateStreamStream>, Status> {
        let (tx, rx) = tokio::sync::mpsc::channel(4);
        let service = self.clone();
        let req = req.into_inner();
        tokio::spawn(async move {
            let event = |e| Ok(SimulateEvent { event: Some(e) });
            let _ = tx.send(event(simulate_event::Event::Queued(true))).await;
            let last = service
                .run(req, Some(&tx))
                .await
                .map(|r| SimulateEvent { event: Some(simulate_event::Event::Reply(r)) });
            let _ = tx.send(last).await;
        });
        Ok(Response::new(tokio_stream::wrappers::ReceiverStream::new(rx)))
    }
}

/// `x` to three significant digits (a limit of a few MiB is not "0.0 GiB").
fn significant(x: f64) -> String {
    // The decimal exponent after rounding to three digits (0.000999… is 1.00e-3).
    let exponent = format!("{x:.2e}").split('e').nth(1).and_then(|e| e.parse::<i32>().ok()).unwrap_or(0);
    let digits = if x > 0.0 && x.is_finite() { (2 - exponent).max(0) as usize } else { 1 };
    format!("{x:.digits$}")
}
