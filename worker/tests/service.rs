//! The `worker` binary over loopback: token checks, malformed and oversized requests, cache
//! misses and bad parameter vectors are clear statuses — the worker keeps serving.

use lvcal_core::calibration::objective::{Objective, SCHEMA};
use lvcal_proto::v1::worker_client::WorkerClient;
use lvcal_proto::v1::{failure, simulate_event, simulate_reply, InfoRequest, PutObjectiveRequest, SimulateRequest};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use tonic::{Code, Request};

struct Worker {
    child: Child,
    addr: String,
}

impl Drop for Worker {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start(extra: &[&str]) -> Worker {
    let mut child = Command::new(env!("CARGO_BIN_EXE_worker"))
        .args(["--listen", "127.0.0.1:0"])
        .args(extra)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let addr = line.trim().strip_prefix("listening on ").expect("the worker prints its address").to_string();
    Worker { child, addr }
}

fn with_token<T>(msg: T, token: Option<&str>) -> Request<T> {
    let mut r = Request::new(msg);
    if let Some(t) = token {
        r.metadata_mut().insert("authorization", format!("Bearer {t}").parse().unwrap());
    }
    r
}

/// With `--exit-with-stdin` a worker ends when its parent's end of the pipe closes — as it
/// does when the parent (a coordinator with `--local` workers) is killed outright.
#[test]
fn a_worker_ends_with_the_parent_holding_its_stdin() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_worker"))
        .args(["--listen", "127.0.0.1:0", "--exit-with-stdin"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    assert!(line.starts_with("listening on"), "{line}");
    drop(child.stdin.take());
    for _ in 0..200 {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "{status:?}");
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    let _ = child.kill();
    panic!("the worker outlived its parent's pipe");
}

/// Limits that would make a worker refuse every job are refused at start, naming the flag:
/// a non-positive or non-finite memory, zero particles, steps or slots.
#[test]
fn limits_that_refuse_everything_are_refused_at_start() {
    for flag in [
        "--max-memory-gib=-1",
        "--max-memory-gib=nan",
        "--max-memory-gib=0",
        "--max-particles=0",
        "--max-steps=0",
        "--slots=0",
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_worker")).args(["--listen", "127.0.0.1:0", flag]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let name = flag.split('=').next().unwrap();
        assert!(!out.status.success() && err.contains(name), "{flag}: {err}");
    }
}

fn beam() -> Objective {
    Objective::TipDeflection {
        beam: lvcal_core::benchmarks::cantilever::Cantilever {
            discretisation: lvcal_core::numerics::discretisation::Settings {
                particles: [6, 2, 2],
                ..lvcal_core::benchmarks::cantilever::Cantilever::thesis().discretisation
            },
            ..lvcal_core::benchmarks::cantilever::Cantilever::thesis()
        },
        names: vec![lvcal_core::calibration::tip_deflection::BeamParameter::YoungsModulus.into()],
        tractions: vec![0.25],
    }
}

fn put(o: &Objective) -> PutObjectiveRequest {
    PutObjectiveRequest { hash: o.hash(), objective_json: serde_json::to_string(o).unwrap(), model_schema: SCHEMA }
}

#[tokio::test]
async fn a_set_token_is_required_and_checked() {
    let dir = std::env::temp_dir().join(format!("lvcal-worker-token-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("token");
    std::fs::write(&file, "s3cret\n").unwrap();
    let w = start(&["--token-file", file.to_str().unwrap()]);
    let mut c = WorkerClient::connect(format!("http://{}", w.addr)).await.unwrap();
    for (token, ok) in [(None, false), (Some("wrong"), false), (Some("s3cret"), true)] {
        let r = c.info(with_token(InfoRequest {}, token)).await;
        match (r, ok) {
            (Ok(info), true) => assert_eq!(info.into_inner().model_schema, SCHEMA),
            (Err(s), false) => assert_eq!(s.code(), Code::Unauthenticated, "{token:?}: {}", s.message()),
            (r, _) => panic!("{token:?}: {r:?}"),
        }
    }
}

#[tokio::test]
async fn bad_requests_get_clear_statuses_and_the_worker_keeps_serving() {
    let w = start(&["--max-request-bytes", "20000", "--max-particles", "1000"]);
    let mut c = WorkerClient::connect(format!("http://{}", w.addr)).await.unwrap();
    let o = beam();
    // A job for an objective the worker does not hold.
    let job = SimulateRequest { objective_hash: o.hash(), parameters: vec![2100.0], job_id: 1 };
    let reply = c.simulate(job.clone()).await.unwrap().into_inner();
    assert!(matches!(&reply.outcome, Some(simulate_reply::Outcome::NotCached(m)) if m.objective_hash == o.hash()));
    // Malformed JSON, a wrong hash, an unknown schema, a too-large model.
    let bad = PutObjectiveRequest { objective_json: "{\"kind\": \"tip_deflection\"".into(), ..put(&o) };
    let s = c.put_objective(bad).await.unwrap_err();
    assert_eq!(s.code(), Code::InvalidArgument);
    assert!(s.message().contains("objective_json"), "{}", s.message());
    let s = c.put_objective(PutObjectiveRequest { hash: "0".repeat(64), ..put(&o) }).await.unwrap_err();
    assert_eq!(s.code(), Code::InvalidArgument);
    let s = c.put_objective(PutObjectiveRequest { model_schema: SCHEMA + 1, ..put(&o) }).await.unwrap_err();
    assert_eq!(s.code(), Code::FailedPrecondition);
    let Objective::TipDeflection { beam, names, tractions } = beam() else { unreachable!() };
    let mut big = beam.clone();
    big.discretisation.particles = [50, 5, 5];
    let s = c.put_objective(put(&Objective::TipDeflection { beam: big, names, tractions })).await.unwrap_err();
    assert_eq!(s.code(), Code::ResourceExhausted, "{}", s.message());
    // An oversized request.
    let huge = SimulateRequest { parameters: vec![1.0; 10_000], ..job.clone() };
    let s = c.simulate(huge).await.unwrap_err();
    assert!(matches!(s.code(), Code::OutOfRange | Code::ResourceExhausted | Code::Internal), "{s:?}");
    // Still serving: the objective is accepted and simulated; a wrong-length θ is refused.
    c.put_objective(put(&o)).await.unwrap();
    let s = c.simulate(SimulateRequest { parameters: vec![1.0, 2.0], ..job.clone() }).await.unwrap_err();
    assert_eq!(s.code(), Code::InvalidArgument);
    let reply = c.simulate(job).await.unwrap().into_inner();
    assert!(matches!(reply.outcome, Some(simulate_reply::Outcome::Values(v)) if v.values.len() == 1));
    // A simulation that fails for its parameters is a typed result, not an error.
    let neg = SimulateRequest { objective_hash: o.hash(), parameters: vec![-5.0], job_id: 2 };
    let reply = c.simulate(neg).await.unwrap().into_inner();
    assert!(
        matches!(&reply.outcome, Some(simulate_reply::Outcome::Failure(f)) if f.kind() == failure::Kind::Model),
        "{reply:?}"
    );
}

/// Work is bounded by what it costs, with checked arithmetic, before anything is allocated: a
/// lattice whose particle product overflows and a background grid of 10⁹ cells are invalid;
/// a model over the worker's memory limit is refused as exhausting it — and the worker serves on.
#[tokio::test]
async fn requests_beyond_any_machine_or_this_worker_are_refused_before_allocating() {
    let w = start(&["--max-memory-gib", "0.001"]);
    let mut c = WorkerClient::connect(format!("http://{}", w.addr)).await.unwrap();
    let Objective::TipDeflection { beam, names, tractions } = beam() else { unreachable!() };
    let with = |edit: &dyn Fn(&mut lvcal_core::numerics::discretisation::Settings)| {
        let mut b = beam.clone();
        edit(&mut b.discretisation);
        Objective::TipDeflection { beam: b, names: names.clone(), tractions: tractions.clone() }
    };
    for (what, o) in [
        ("particles", with(&|d| d.particles = [2, 1 << 63, 2])),
        ("cells", with(&|d| d.cells = Some([100_000, 100, 100]))),
    ] {
        let s = c.put_objective(put(&o)).await.unwrap_err();
        assert_eq!(s.code(), Code::InvalidArgument, "{what}: {}", s.message());
        assert!(s.message().contains(what), "{what}: {}", s.message());
    }
    let s = c.put_objective(put(&with(&|_| {}))).await.unwrap_err();
    assert_eq!(s.code(), Code::ResourceExhausted, "{}", s.message());
    // Both sizes to three significant digits: a 0.001 GiB limit is not "0.0 GiB".
    assert!(s.message().contains("at most 0.00100 GiB"), "{}", s.message());
    assert!(c.info(InfoRequest {}).await.is_ok(), "still serving");
}

/// A streamed job reports `started` only once it holds a slot: with the only slot taken by a
/// stuck job, a second job is queued and stays so.
#[tokio::test]
async fn a_streamed_job_starts_only_when_it_holds_a_slot() {
    let w = start(&["--slots", "1", "--fault-hang-after", "0"]);
    let mut c = WorkerClient::connect(format!("http://{}", w.addr)).await.unwrap();
    let o = beam();
    c.put_objective(put(&o)).await.unwrap();
    let job = SimulateRequest { objective_hash: o.hash(), parameters: vec![2100.0], job_id: 1 };
    let mut first = c.simulate_stream(job.clone()).await.unwrap().into_inner();
    let mut events = Vec::new();
    while events.len() < 2 {
        events.push(first.message().await.unwrap().unwrap().event.unwrap());
    }
    assert!(matches!(events[1], simulate_event::Event::Started(true)), "{events:?}");
    let mut second = c.simulate_stream(SimulateRequest { job_id: 2, ..job }).await.unwrap().into_inner();
    let queued = second.message().await.unwrap().unwrap().event.unwrap();
    assert!(matches!(queued, simulate_event::Event::Queued(true)), "{queued:?}");
    let next = tokio::time::timeout(std::time::Duration::from_millis(500), second.message()).await;
    assert!(next.is_err(), "a job without a slot reported {next:?}");
}

/// While it drains after a stop request, the worker's health service says NOT_SERVING.
#[tokio::test]
async fn a_draining_worker_reports_not_serving() {
    use tonic_health::pb::health_check_response::ServingStatus;
    use tonic_health::pb::{health_client::HealthClient, HealthCheckRequest};
    let dir = std::env::temp_dir().join(format!("lvcal-worker-drain-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let w = start(&["--publish", dir.to_str().unwrap(), "--grace", "5", "--fault-hang-after", "0"]);
    let channel =
        tonic::transport::Endpoint::from_shared(format!("http://{}", w.addr)).unwrap().connect().await.unwrap();
    let mut health = HealthClient::new(channel.clone());
    let status = |r: tonic_health::pb::HealthCheckResponse| r.status();
    let service = HealthCheckRequest { service: "lvcal.v1.Worker".into() };
    assert_eq!(status(health.check(service.clone()).await.unwrap().into_inner()), ServingStatus::Serving);
    // A job in flight keeps the worker draining for its grace period.
    let mut c = WorkerClient::new(channel);
    let o = beam();
    c.put_objective(put(&o)).await.unwrap();
    let job = SimulateRequest { objective_hash: o.hash(), parameters: vec![2100.0], job_id: 1 };
    let mut stream = c.simulate_stream(job).await.unwrap().into_inner();
    stream.message().await.unwrap();
    lvcal_proto::rendezvous::request_stop(&dir).unwrap();
    let start = std::time::Instant::now();
    loop {
        let r = health.check(service.clone()).await.map(|r| status(r.into_inner()));
        if r.as_ref().is_ok_and(|s| *s == ServingStatus::NotServing) {
            break;
        }
        assert!(start.elapsed().as_secs() < 4, "still {r:?} while draining");
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    // New jobs are refused while it drains, so the coordinator moves them elsewhere.
    let job = SimulateRequest { objective_hash: o.hash(), parameters: vec![2100.0], job_id: 2 };
    assert_eq!(c.simulate(job).await.unwrap_err().code(), Code::Unavailable);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[tokio::test]
async fn a_published_worker_stops_on_request_even_with_a_client_connected() {
    let dir = std::env::temp_dir().join(format!("lvcal-worker-publish-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut w = start(&["--publish", dir.to_str().unwrap(), "--grace", "1"]);
    let published = lvcal_proto::rendezvous::addresses(&dir);
    assert_eq!(published, [w.addr.clone()]);
    // A connected client keeps its channel open, as a coordinator does.
    let mut c = WorkerClient::connect(format!("http://{}", w.addr)).await.unwrap();
    c.info(InfoRequest {}).await.unwrap();
    lvcal_proto::rendezvous::request_stop(&dir).unwrap();
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(s) = w.child.try_wait().unwrap() {
            break s;
        }
        assert!(start.elapsed().as_secs() < 10, "the worker did not stop");
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    };
    assert!(status.success(), "{status}");
    assert!(lvcal_proto::rendezvous::addresses(&dir).is_empty(), "the address file is removed");
    std::fs::remove_dir_all(&dir).unwrap();
}
