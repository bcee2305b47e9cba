//! The remote evaluator: every simulation of a batch (the m+1 runs of a Jacobian, line-search
//! trials) is a gRPC job on a worker slot; results go back in parameter order (DESIGN §8).
//!
//! Faults: a job whose worker errs, dies or passes the deadline goes back to the queue (at
//! most `retries` times) and the worker is dropped until the next batch re-probes it; once the
//! queue is empty an idle slot duplicates a job still running elsewhere and the first answer
//! wins. With no worker left the pool re-probes every second and, after `wait_for_workers`,
//! gives up: the remaining points fail and [`Pool::fatal`] says why. A worker that refuses a
//! job for good (over its limits, an objective it cannot take) ends the run at once with its
//! reason. Since a simulation is a pure function of (objective, θ), none of this changes the
//! answer.

use futures::stream::{FuturesUnordered, StreamExt};
use lvcal_core::calibration::objective::{Objective, SCHEMA};
use lvcal_core::calibration::optim::{EvalFailure, Evaluator};
use lvcal_proto::v1::worker_client::WorkerClient;
use lvcal_proto::v1::{failure, simulate_reply, InfoRequest, PutObjectiveRequest, SimulateRequest};
use std::collections::VecDeque;
use std::time::Duration;
use tonic::transport::{Channel, Endpoint};
use tonic::{Code, Request};

/// How the pool treats its workers.
#[derive(Clone, Debug)]
pub struct PoolSettings {
    /// A job not answered within this is moved to another worker.
    pub job_timeout: Duration,
    /// Times a job may be lost to a faulty worker before it counts as failed.
    pub retries: usize,
    /// With no worker alive, wait this long for one before failing.
    pub wait_for_workers: Duration,
    /// Bearer token sent with every request.
    pub token: Option<String>,
    /// Talk TLS, trusting this CA certificate (PEM).
    pub tls_ca: Option<Vec<u8>>,
    /// Name to verify the workers' certificates against (default: each address's host).
    pub tls_domain: Option<String>,
}

impl Default for PoolSettings {
    fn default() -> Self {
        Self {
            job_timeout: Duration::from_secs(600),
            retries: 3,
            wait_for_workers: Duration::from_secs(60),
            token: None,
            tls_ca: None,
            tls_domain: None,
        }
    }
}

/// A connected worker.
#[derive(Clone)]
struct Remote {
    addr: String,
    client: WorkerClient<Channel>,
    slots: usize,
}

/// Where the pool finds workers: fixed addresses and, optionally, a host file re-read before
/// every batch (so workers that join mid-run are used).
#[derive(Clone, Debug, Default)]
pub struct Sources {
    /// host:port addresses.
    pub addresses: Vec<String>,
    /// A file with one host:port per line (`#` comments).
    pub hostfile: Option<std::path::PathBuf>,
    /// A rendezvous directory workers publish their addresses in (`worker --publish`).
    pub rendezvous: Option<std::path::PathBuf>,
    /// host:port names resolved before every batch, each address they resolve to a worker (a
    /// Kubernetes headless Service resolves to every ready pod).
    pub dns: Vec<String>,
}

impl Sources {
    fn all(&self) -> Vec<String> {
        let mut out = self.addresses.clone();
        if let Some(f) = &self.hostfile {
            if let Ok(text) = std::fs::read_to_string(f) {
                out.extend(
                    text.lines()
                        .map(|l| l.split('#').next().unwrap_or("").trim())
                        .filter(|l| !l.is_empty())
                        .map(String::from),
                );
            }
        }
        if let Some(dir) = &self.rendezvous {
            out.extend(lvcal_proto::rendezvous::addresses(dir));
        }
        for name in &self.dns {
            use std::net::ToSocketAddrs;
            let mut found: Vec<String> =
                name.to_socket_addrs().map(|a| a.map(|a| a.to_string()).collect()).unwrap_or_default();
            found.sort();
            out.extend(found);
        }
        let mut seen = std::collections::HashSet::new();
        out.retain(|a| seen.insert(a.clone()));
        out
    }
}

/// A pool of gRPC workers evaluating one objective.
pub struct Pool {
    runtime: tokio::runtime::Runtime,
    sources: Sources,
    workers: Vec<Remote>,
    objective_json: String,
    hash: String,
    settings: PoolSettings,
    next_job: u64,
    /// Why the pool gave up, if it did.
    pub fatal: Option<String>,
    /// Workers that refused this coordinator for a reason waiting cannot cure (a missing or
    /// wrong token, another objective schema), with the reason; each said once on stderr.
    refused: std::collections::BTreeMap<String, String>,
    /// Shows jobs done in the batch and workers alive.
    pub progress: Option<crate::progress::Progress>,
}

/// Why a job did not produce a result on a worker.
enum Fault {
    /// The worker erred, died or passed the deadline: another may answer.
    Worker(String),
    /// The worker refused the job for good (`RESOURCE_EXHAUSTED` over its limits,
    /// `INVALID_ARGUMENT`): retrying cannot help, so the run ends with its reason.
    Refused(String),
}

/// The fault a worker's status means.
fn fault(s: &tonic::Status) -> Fault {
    let why = format!("{:?}: {}", s.code(), s.message());
    match s.code() {
        Code::ResourceExhausted | Code::InvalidArgument => Fault::Refused(why),
        _ => Fault::Worker(why),
    }
}

impl Pool {
    /// Connects to the workers of `sources` for `objective`.
    pub fn new(objective: &Objective, sources: Sources, settings: PoolSettings) -> anyhow::Result<Self> {
        let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
        let mut pool = Self {
            runtime,
            sources,
            workers: Vec::new(),
            objective_json: serde_json::to_string(objective)?,
            hash: objective.hash(),
            settings,
            next_job: 0,
            fatal: None,
            refused: Default::default(),
            progress: None,
        };
        pool.refresh();
        Ok(pool)
    }

    /// Workers currently connected.
    pub fn alive(&self) -> usize {
        self.workers.len()
    }

    /// (Re)connects to every source not connected; keeps the connected ones.
    fn refresh(&mut self) {
        let wanted = self.unconnected();
        let settings = self.settings.clone();
        let found = self.runtime.block_on(async {
            let probes = wanted.into_iter().map(|addr| connect(addr, &settings));
            futures::future::join_all(probes).await
        });
        for r in found {
            self.connected(r);
        }
    }

    /// Keeps a connected worker; says why one was not, once per worker and reason.
    fn connected(&mut self, r: Result<Remote, Unreached>) {
        match r {
            Ok(w) => {
                self.refused.remove(&w.addr);
                self.workers.push(w);
            }
            Err(Unreached { addr, why, refused: true }) => {
                if self.refused.get(&addr) != Some(&why) {
                    eprintln!("lvcal: worker {addr} refused this coordinator: {why}");
                }
                self.refused.insert(addr, why);
            }
            Err(Unreached { addr, why, .. }) => tracing::warn!("worker {addr}: {why}"),
        }
    }

    /// With no worker connected: every source refused for a reason waiting cannot cure.
    fn all_refused(&self) -> Option<String> {
        let all = self.sources.all();
        (!all.is_empty() && all.iter().all(|a| self.refused.contains_key(a))).then(|| {
            let why: Vec<String> = self.refused.iter().map(|(a, w)| format!("{a}: {w}")).collect();
            format!("every worker refused this coordinator ({})", why.join("; "))
        })
    }

    /// The sources' addresses not connected now.
    fn unconnected(&self) -> Vec<String> {
        self.sources.all().into_iter().filter(|a| !self.workers.iter().any(|w| &w.addr == a)).collect()
    }

    /// Every free slot of the connected workers, as (worker index, address).
    fn slots(&self) -> Vec<(usize, String)> {
        self.workers.iter().enumerate().flat_map(|(i, w)| (0..w.slots).map(move |_| (i, w.addr.clone()))).collect()
    }

    /// Evaluates a batch on the workers; results in the order of `points`.
    async fn batch(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        let n = points.len();
        let mut jobs = Jobs::new(n);
        let mut free = self.slots();
        let mut dead: Vec<String> = Vec::new();
        let mut running = FuturesUnordered::new();
        let mut waiting_since: Option<std::time::Instant> = None;
        loop {
            let done = jobs.done();
            if let Some(p) = &self.progress {
                p.batch(done, n, self.workers.len().saturating_sub(dead.len()));
            }
            if done == n {
                break;
            }
            free.retain(|(_, addr)| !dead.contains(addr));
            while let Some(slot) = free.pop() {
                let Some(job) = jobs.choose() else {
                    free.push(slot);
                    break;
                };
                let w = self.workers[slot.0].clone();
                self.next_job += 1;
                let req = SimulateRequest {
                    objective_hash: self.hash.clone(),
                    parameters: points[job].clone(),
                    job_id: self.next_job,
                };
                let (json, timeout, token) =
                    (self.objective_json.clone(), self.settings.job_timeout, self.settings.token.clone());
                running.push(async move {
                    let out = tokio::time::timeout(timeout, simulate(w.client, req, json, token)).await;
                    let out =
                        out.unwrap_or_else(|_| Err(Fault::Worker(format!("{}: no answer within {timeout:?}", w.addr))));
                    (slot, job, out)
                });
            }
            if running.is_empty() {
                // Nothing runs and work remains: every worker is gone.
                if let Some(why) = self.all_refused() {
                    self.fatal = Some(why.clone());
                    return jobs.finish(|| EvalFailure::unavailable(why.clone()));
                }
                let since = *waiting_since.get_or_insert_with(std::time::Instant::now);
                if since.elapsed() > self.settings.wait_for_workers {
                    let why = format!("no worker answered for {:?}", self.settings.wait_for_workers);
                    self.fatal = Some(why.clone());
                    return jobs.finish(|| EvalFailure::unavailable(why.clone()));
                }
                eprintln!(
                    "lvcal: no worker alive; waiting for one ({:.0} s left)",
                    (self.settings.wait_for_workers - since.elapsed()).as_secs_f64()
                );
                tokio::time::sleep(Duration::from_secs(1)).await;
                self.reconnect(&mut dead).await;
                free = self.slots();
                continue;
            }
            waiting_since = None;
            // Wake at least every 100 ms, so an idle slot can pick up a straggler.
            let next = tokio::select! {
                next = running.next() => next,
                _ = tokio::time::sleep(Duration::from_millis(100)), if !free.is_empty() => continue,
            };
            let Some((slot, job, out)) = next else { continue };
            match out {
                Ok(r) => {
                    jobs.answered(job, r);
                    free.push(slot);
                }
                Err(Fault::Refused(why)) => {
                    let why = format!("worker {} refused the job for good (retrying cannot help): {why}", slot.1);
                    self.fatal = Some(why.clone());
                    return jobs.finish(|| EvalFailure::unavailable(why.clone()));
                }
                Err(Fault::Worker(why)) => {
                    tracing::warn!("{why}; its jobs go to other workers");
                    eprintln!("lvcal: worker fault: {why}");
                    if !dead.contains(&slot.1) {
                        dead.push(slot.1.clone());
                    }
                    jobs.lost(job, self.settings.retries, &why);
                }
            }
        }
        // Faulty workers are dropped now and re-probed before the next batch.
        self.workers.retain(|w| !dead.contains(&w.addr));
        jobs.finish(|| unreachable!("all done"))
    }

    /// The refresh while no worker is alive: drops the dead, connects every source not
    /// connected.
    async fn reconnect(&mut self, dead: &mut Vec<String>) {
        self.workers.retain(|w| !dead.contains(&w.addr));
        dead.clear();
        for addr in self.unconnected() {
            let r = connect(addr, &self.settings).await;
            self.connected(r);
        }
    }
}

/// The jobs of one batch: results so far, the queue, and what each job's copies are doing.
struct Jobs {
    results: Vec<Option<Result<Vec<f64>, EvalFailure>>>,
    queue: VecDeque<usize>,
    /// Times each job was lost to a faulty worker.
    lost: Vec<usize>,
    /// Copies of each job running now.
    copies: Vec<usize>,
    /// When each job first started.
    started: Vec<Option<std::time::Instant>>,
    /// Wall times of the jobs answered (s).
    durations: Vec<f64>,
}

impl Jobs {
    fn new(n: usize) -> Self {
        Self {
            results: vec![None; n],
            queue: (0..n).collect(),
            lost: vec![0; n],
            copies: vec![0; n],
            started: vec![None; n],
            durations: Vec::new(),
        }
    }

    fn done(&self) -> usize {
        self.results.iter().filter(|r| r.is_some()).count()
    }

    /// The job for a free slot: the next queued one, else a straggler — a job running once for
    /// more than twice the median job so far — to duplicate (the first answer wins).
    fn choose(&mut self) -> Option<usize> {
        let slow = median(&self.durations).map(|m| 2.0 * m);
        let job = self.queue.pop_front().or_else(|| {
            let slow = slow?;
            (0..self.results.len())
                .filter(|&j| self.results[j].is_none() && self.copies[j] == 1 && !self.queue.contains(&j))
                .find(|&j| self.started[j].is_some_and(|t| t.elapsed().as_secs_f64() > slow))
        })?;
        self.copies[job] += 1;
        self.started[job].get_or_insert_with(std::time::Instant::now);
        Some(job)
    }

    /// A worker answered `job` (a later copy's answer is dropped).
    fn answered(&mut self, job: usize, r: Result<Vec<f64>, EvalFailure>) {
        self.copies[job] = self.copies[job].saturating_sub(1);
        if self.results[job].is_none() {
            self.results[job] = Some(r);
            self.durations.extend(self.started[job].map(|t| t.elapsed().as_secs_f64()));
        }
    }

    /// `job`'s worker failed: queue it again, or give up on it after `retries` losses — an
    /// unavailable evaluation, not a model result.
    fn lost(&mut self, job: usize, retries: usize, why: &str) {
        self.copies[job] = self.copies[job].saturating_sub(1);
        if self.results[job].is_some() {
            return;
        }
        self.lost[job] += 1;
        if self.lost[job] > retries {
            self.results[job] =
                Some(Err(EvalFailure::unavailable(format!("lost on {} workers: {why}", self.lost[job]))));
        } else if self.copies[job] == 0 && !self.queue.contains(&job) {
            self.queue.push_front(job);
        }
    }

    /// The results, each missing one from `missing`.
    fn finish(self, missing: impl Fn() -> EvalFailure) -> Vec<Result<Vec<f64>, EvalFailure>> {
        self.results.into_iter().map(|r| r.unwrap_or_else(|| Err(missing()))).collect()
    }
}

impl Evaluator for Pool {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        if let Some(why) = &self.fatal {
            return points.iter().map(|_| Err(EvalFailure::unavailable(why.clone()))).collect();
        }
        self.refresh();
        // The runtime is moved out for the duration of the batch so `batch` can borrow self.
        let runtime = std::mem::replace(
            &mut self.runtime,
            tokio::runtime::Builder::new_current_thread().build().expect("a runtime"),
        );
        let out = runtime.block_on(self.batch(points));
        self.runtime = runtime;
        out
    }
}

fn median(v: &[f64]) -> Option<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.get(s.len() / 2).copied()
}

fn authorised<T>(msg: T, token: &Option<String>) -> Request<T> {
    let mut req = Request::new(msg);
    if let Some(t) = token {
        if let Ok(v) = format!("Bearer {t}").parse() {
            req.metadata_mut().insert("authorization", v);
        }
    }
    req
}

/// Why a source is not connected: unreachable (it may come up yet), or `refused` — it
/// answered and turned this coordinator away (token, schema, TLS), which waiting cannot cure.
struct Unreached {
    addr: String,
    why: String,
    refused: bool,
}

/// Connects (over TLS when configured) and asks for the worker's slots; refuses a worker of
/// another objective schema.
async fn connect(addr: String, settings: &PoolSettings) -> Result<Remote, Unreached> {
    let fail = |why: String, refused: bool| Unreached { addr: addr.clone(), why, refused };
    let token = &settings.token;
    let scheme = if settings.tls_ca.is_some() { "https" } else { "http" };
    let endpoint = Endpoint::from_shared(format!("{scheme}://{addr}")).map_err(|e| fail(e.to_string(), true))?;
    let mut endpoint = endpoint.connect_timeout(Duration::from_secs(5));
    if let Some(ca) = &settings.tls_ca {
        let host = addr.rsplit_once(':').map_or(addr.as_str(), |(h, _)| h);
        let domain = settings.tls_domain.clone().unwrap_or_else(|| host.trim_matches(['[', ']']).to_string());
        let tls = tonic::transport::ClientTlsConfig::new()
            .ca_certificate(tonic::transport::Certificate::from_pem(ca))
            .domain_name(domain);
        endpoint = endpoint.tls_config(tls).map_err(|e| fail(format!("TLS: {e}"), true))?;
    }
    let channel = endpoint.connect().await.map_err(|e| fail(e.to_string(), false))?;
    let mut client = WorkerClient::new(channel).max_decoding_message_size(64 << 20).max_encoding_message_size(64 << 20);
    let info = tokio::time::timeout(Duration::from_secs(10), client.info(authorised(InfoRequest {}, token)))
        .await
        .map_err(|_| fail("no answer to Info".into(), false))?
        .map_err(|e| {
            let cure = !matches!(e.code(), Code::Unauthenticated | Code::PermissionDenied | Code::FailedPrecondition);
            fail(format!("{:?}: {}", e.code(), e.message()), !cure)
        })?
        .into_inner();
    if info.model_schema != SCHEMA {
        return Err(fail(format!("objective schema {} (coordinator: {SCHEMA})", info.model_schema), true));
    }
    Ok(Remote { addr, client, slots: info.slots.max(1) as usize })
}

/// One job: a cache miss is answered by sending the objective, then the job is repeated.
async fn simulate(
    mut client: WorkerClient<Channel>,
    req: SimulateRequest,
    objective_json: String,
    token: Option<String>,
) -> Result<Result<Vec<f64>, EvalFailure>, Fault> {
    for _ in 0..2 {
        match client.simulate(authorised(req.clone(), &token)).await {
            Ok(reply) => match reply.into_inner().outcome {
                Some(simulate_reply::Outcome::Values(v)) => return Ok(Ok(v.values)),
                Some(simulate_reply::Outcome::Failure(f)) => {
                    return Ok(Err(match f.kind() {
                        failure::Kind::Model => EvalFailure::model(f.reason),
                        failure::Kind::Unavailable => EvalFailure::unavailable(f.reason),
                    }))
                }
                None => return Err(Fault::Worker("empty reply".into())),
                Some(simulate_reply::Outcome::NotCached(_)) => {
                    let put = PutObjectiveRequest {
                        hash: req.objective_hash.clone(),
                        objective_json: objective_json.clone(),
                        model_schema: SCHEMA,
                    };
                    client.put_objective(authorised(put, &token)).await.map_err(|s| fault(&s))?;
                }
            },
            Err(s) => return Err(fault(&s)),
        }
    }
    Err(Fault::Worker("objective not accepted".into()))
}
