//! The calibration over gRPC workers on loopback: in-process, one and two workers give
//! bit-identical parameters (cantilever, passive and systolic LV); a worker killed with SIGKILL mid-batch, one that answers with
//! errors and one that hangs change nothing; a killed coordinator resumes to the same result.
//! Coarse models keep it fast.

use lvcal::{parameters, passive_job, read_json as read, root, scratch};
use lvcal_coordinator::job;
use lvcal_coordinator::local::LocalWorkers;
use lvcal_coordinator::remote::{PoolSettings, Sources};
use lvcal_coordinator::Dispatch;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

/// The shipped cantilever calibration on an 11 × 3 × 3 beam.
fn beam_job(dir: &Path) -> PathBuf {
    let mut j = read(&root().join("examples/cantilever-calibrate.json"));
    j["beam"]["discretisation"]["particles"] = json!([11, 3, 3]);
    let path = dir.join("beam.json");
    std::fs::write(&path, j.to_string()).unwrap();
    path
}

/// The shipped systolic calibration (two iterations) on a 2 × (6 × 4 + 1) LV.
fn systolic_job(dir: &Path) -> PathBuf {
    let mut j = read(&root().join("examples/systolic.json"));
    let mut lv = read(&root().join("examples/lv-coarse.json"));
    lv["discretisation"]["particles"] = json!([2, 6, 4]);
    j["ventricle"] = lv;
    j["data"]["recording"] = json!(root().join("examples/data/systolic.csv"));
    j["optimiser"]["max_iterations"] = json!(2);
    let path = dir.join("systolic.json");
    std::fs::write(&path, j.to_string()).unwrap();
    path
}

fn run(job_file: &Path, out: &Path, dispatch: &Dispatch) -> Vec<u64> {
    let job = job::load(job_file).unwrap();
    lvcal_coordinator::run(&job, out, 2, dispatch).unwrap();
    parameters(out)
}

/// The in-process result of the beam and the passive job, run once for every test that compares
/// with it (they ran once per test).
fn reference(name: &str) -> Vec<u64> {
    static BEAM: OnceLock<Vec<u64>> = OnceLock::new();
    static PASSIVE: OnceLock<Vec<u64>> = OnceLock::new();
    let (cell, job): (_, fn(&Path) -> PathBuf) = match name {
        "beam" => (&BEAM, beam_job),
        "passive" => (&PASSIVE, passive_job),
        _ => unreachable!("{name}"),
    };
    cell.get_or_init(|| {
        let dir = scratch(&format!("distributed-reference-{name}"));
        run(&job(&dir), &dir.join("out"), &Dispatch::default())
    })
    .clone()
}

fn remote(addresses: &[String]) -> Dispatch {
    Dispatch {
        sources: Sources { addresses: addresses.to_vec(), ..Default::default() },
        settings: PoolSettings { job_timeout: Duration::from_secs(5), ..Default::default() },
        ..Default::default()
    }
}

#[test]
fn in_process_one_and_two_workers_give_identical_parameters() {
    let dir = scratch("distributed-identical");
    for job in [beam_job(&dir), passive_job(&dir), systolic_job(&dir)] {
        let name = job.file_stem().unwrap().to_string_lossy().into_owned();
        let reference = match name.as_str() {
            "systolic" => run(&job, &dir.join(format!("{name}-in-process")), &Dispatch::default()),
            shared => reference(shared),
        };
        for n in [1, 2] {
            let got = run(&job, &dir.join(format!("{name}-{n}")), &Dispatch { local: n, ..Default::default() });
            assert_eq!(got, reference, "{name} with {n} local workers");
        }
    }
}

#[test]
fn a_worker_killed_mid_batch_changes_nothing() {
    let dir = scratch("distributed-kill");
    let job = beam_job(&dir);
    let reference = reference("beam");
    let workers = LocalWorkers::spawn(2, 2, None, &[]).unwrap();
    let victim = workers.pids()[1];
    let out = dir.join("killed");
    let log = out.join("evaluations.jsonl");
    let killer = std::thread::spawn(move || {
        // Kill once a few evaluations are in: the calibration is then mid-run.
        for _ in 0..600 {
            if std::fs::read_to_string(&log).map(|t| t.lines().count()).unwrap_or(0) >= 4 {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        std::process::Command::new("kill").args(["-9", &victim.to_string()]).status().unwrap();
    });
    let got = run(&job, &out, &remote(&workers.addresses));
    killer.join().unwrap();
    assert_eq!(got, reference);
}

#[test]
fn failing_and_hanging_workers_change_nothing() {
    let dir = scratch("distributed-faults");
    let job = beam_job(&dir);
    let reference = reference("beam");
    for fault in ["--fault-fail-after", "--fault-hang-after"] {
        let good = LocalWorkers::spawn(1, 1, None, &[]).unwrap();
        let bad = LocalWorkers::spawn(1, 1, None, &[fault.to_string(), "3".to_string()]).unwrap();
        let addresses = [bad.addresses.clone(), good.addresses.clone()].concat();
        let got = run(&job, &dir.join(fault.trim_start_matches('-')), &remote(&addresses));
        assert_eq!(got, reference, "{fault}");
    }
}

#[test]
fn a_killed_coordinator_resumes_to_the_same_result() {
    let dir = scratch("distributed-resume");
    let job = passive_job(&dir);
    let reference = reference("passive");
    let out = dir.join("resumed");
    let coordinator = std::env::current_exe().unwrap().parent().unwrap().parent().unwrap().join("coordinator");
    let args = |extra: &[&str]| {
        let mut a: Vec<String> =
            ["--job", job.to_str().unwrap(), "--out", out.to_str().unwrap(), "--local", "0", "--threads", "2"]
                .map(String::from)
                .to_vec();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let mut child = std::process::Command::new(&coordinator).args(args(&[])).spawn().unwrap();
    let checkpoint = out.join("checkpoint.json");
    for _ in 0..3000 {
        if checkpoint.exists() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(checkpoint.exists(), "the first iteration was checkpointed");
    let status = std::process::Command::new(&coordinator).args(args(&["--resume"])).status().unwrap();
    assert!(status.success());
    assert_eq!(parameters(&out), reference);
    let result = read(&out.join("result.json"));
    assert!(result["evaluations_from_log"].as_u64().unwrap() > 0, "finished evaluations are not redone");
}

#[test]
fn workers_serve_tls_and_the_pool_verifies_them() {
    let tls = root().join("tests/data/tls");
    let arg = |f: &str| tls.join(f).to_string_lossy().into_owned();
    let extra = ["--tls-cert".to_string(), arg("worker.pem"), "--tls-key".to_string(), arg("worker.key")];
    let workers = LocalWorkers::spawn(1, 1, None, &extra).unwrap();
    let objective = lvcal_core::calibration::objective::Objective::TipDeflection {
        beam: lvcal_core::benchmarks::cantilever::Cantilever::thesis(),
        names: vec![lvcal_core::calibration::tip_deflection::BeamParameter::YoungsModulus.into()],
        tractions: vec![0.25],
    };
    let sources = Sources { addresses: workers.addresses.clone(), ..Default::default() };
    let ca = std::fs::read(tls.join("ca.pem")).unwrap();
    let settings = PoolSettings { tls_ca: Some(ca), tls_domain: Some("localhost".into()), ..Default::default() };
    let mut pool = lvcal_coordinator::remote::Pool::new(&objective, sources.clone(), settings).unwrap();
    assert_eq!(pool.alive(), 1, "connected over TLS");
    use lvcal_core::calibration::optim::Evaluator;
    let got = pool.evaluate(&[vec![2100.0]]).pop().unwrap().unwrap();
    let mut direct = objective.evaluator(faer::Par::Seq).unwrap();
    assert_eq!(got, direct.evaluate(&[vec![2100.0]]).pop().unwrap().unwrap());
    // Without TLS, or trusting another CA, the worker is not reachable.
    let plain = lvcal_coordinator::remote::Pool::new(&objective, sources, PoolSettings::default()).unwrap();
    assert_eq!(plain.alive(), 0);
}

/// With no worker reachable the calibration waits, then fails with a clear message (no hang).
/// The evaluations it could not have are not results: none is logged, and a resumed run with
/// workers gives what a fresh run gives (replaying them as model failures would end it at the
/// start point).
#[test]
fn no_worker_at_all_is_a_clear_error_and_a_resume_redoes_what_was_unavailable() {
    let dir = scratch("distributed-none");
    let job_file = beam_job(&dir);
    let job = job::load(&job_file).unwrap();
    // A port nothing listens on: bind one, then free it.
    let addr = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().to_string();
    let mut dispatch = remote(&[addr]);
    dispatch.settings.wait_for_workers = Duration::from_secs(2);
    let start = std::time::Instant::now();
    let out = dir.join("out");
    let err = lvcal_coordinator::run(&job, &out, 2, &dispatch).unwrap_err();
    assert!(err.to_string().contains("no worker answered"), "{err}");
    assert!(start.elapsed() < Duration::from_secs(60));
    let log = std::fs::read_to_string(out.join("evaluations.jsonl")).unwrap();
    assert_eq!(log.lines().count(), 1, "unavailable evaluations were logged as results:\n{log}");
    let resumed = run(&job_file, &out, &Dispatch { local: 1, resume: true, ..Default::default() });
    assert_eq!(resumed, run(&job_file, &dir.join("fresh"), &Dispatch::default()));
}

/// A resume refuses the evaluation log of another objective (the model changed in between),
/// naming both hashes, instead of answering from another model's results.
#[test]
fn a_resume_refuses_the_log_of_another_objective() {
    let dir = scratch("distributed-other-log");
    let job_file = beam_job(&dir);
    let out = dir.join("out");
    run(&job_file, &out, &Dispatch::default());
    let mut changed = read(&job_file);
    changed["beam"]["discretisation"]["particles"] = json!([11, 3, 4]);
    let changed_file = dir.join("changed.json");
    std::fs::write(&changed_file, changed.to_string()).unwrap();
    let (old, new) = (job::load(&job_file).unwrap(), job::load(&changed_file).unwrap());
    let hash = |j: &job::Job| match j {
        job::Job::Calibrate(c) => {
            let ids = lvcal_core::calibration::parameter::Parameter::ids(&c.parameters);
            lvcal_coordinator::calibrate::objective(c, &ids).0.hash()
        }
        _ => unreachable!("a calibration"),
    };
    let err = lvcal_coordinator::run(&new, &out, 2, &Dispatch { resume: true, ..Default::default() }).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains(&hash(&old)) && msg.contains(&hash(&new)) && msg.contains("evaluations.jsonl"), "{msg}");
}

/// A worker that turns the coordinator away (no token, or the wrong one) says so at once,
/// and when every worker does the calibration stops early with that reason instead of
/// waiting for workers that will never take it.
#[test]
fn workers_that_refuse_the_coordinator_say_why_and_stop_it_early() {
    use lvcal_core::calibration::optim::Evaluator;
    let dir = scratch("distributed-refused");
    let token = dir.join("token");
    std::fs::write(&token, "s3cret\n").unwrap();
    let workers = LocalWorkers::spawn(1, 1, Some(&token), &[]).unwrap();
    let objective = lvcal_core::calibration::objective::Objective::TipDeflection {
        beam: lvcal_core::benchmarks::cantilever::Cantilever::thesis(),
        names: vec![lvcal_core::calibration::tip_deflection::BeamParameter::YoungsModulus.into()],
        tractions: vec![0.25],
    };
    for given in [None, Some("wrong")] {
        let mut dispatch = remote(&workers.addresses);
        dispatch.settings.wait_for_workers = Duration::from_secs(60);
        dispatch.settings.token = given.map(String::from);
        let start = std::time::Instant::now();
        let mut pool = lvcal_coordinator::remote::Pool::new(&objective, dispatch.sources, dispatch.settings).unwrap();
        let out = pool.evaluate(&[vec![2100.0]]);
        assert!(out[0].as_ref().is_err_and(|f| !f.is_model()), "{given:?}: {out:?}");
        let why = pool.fatal.clone().unwrap_or_default();
        assert!(why.contains("Unauthenticated") && why.contains(&workers.addresses[0]), "{given:?}: {why}");
        assert!(start.elapsed() < Duration::from_secs(20), "{given:?}: stopped after {:?}", start.elapsed());
    }
}

/// A worker that refuses a job for good (a model over its `--max-particles`) ends the run at
/// once with its reason, instead of the job being retried as a fault until "lost on 4 workers".
#[test]
fn a_permanent_refusal_ends_the_run_with_the_workers_reason() {
    use lvcal_core::calibration::optim::Evaluator;
    let workers = LocalWorkers::spawn(1, 1, None, &["--max-particles=10".to_string()]).unwrap();
    let objective = lvcal_core::calibration::objective::Objective::TipDeflection {
        beam: lvcal_core::benchmarks::cantilever::Cantilever::thesis(),
        names: vec![lvcal_core::calibration::tip_deflection::BeamParameter::YoungsModulus.into()],
        tractions: vec![0.25],
    };
    let dispatch = remote(&workers.addresses);
    let mut pool = lvcal_coordinator::remote::Pool::new(&objective, dispatch.sources, dispatch.settings).unwrap();
    let out = pool.evaluate(&[vec![2100.0]]);
    assert!(out[0].as_ref().is_err_and(|f| !f.is_model()), "{out:?}");
    let why = pool.fatal.clone().unwrap_or_default();
    assert!(why.contains("ResourceExhausted") && why.contains(&workers.addresses[0]), "{why}");
    assert!(!why.contains("lost on"), "{why}");
}

/// Workers listed in a host file that joins later are used from the next batch on.
#[test]
fn a_worker_added_to_the_hostfile_joins_at_the_next_batch() {
    use lvcal_core::calibration::optim::Evaluator;
    let dir = scratch("distributed-join");
    let first = LocalWorkers::spawn(1, 1, None, &[]).unwrap();
    let hostfile = dir.join("hosts");
    std::fs::write(&hostfile, format!("# workers\n{}\n", first.addresses[0])).unwrap();
    let objective = lvcal_core::calibration::objective::Objective::TipDeflection {
        beam: lvcal_core::benchmarks::cantilever::Cantilever::thesis(),
        names: vec![lvcal_core::calibration::tip_deflection::BeamParameter::YoungsModulus.into()],
        tractions: vec![0.25],
    };
    let sources = Sources { hostfile: Some(hostfile.clone()), ..Default::default() };
    let mut pool = lvcal_coordinator::remote::Pool::new(&objective, sources, PoolSettings::default()).unwrap();
    let batch = [vec![2100.0], vec![2200.0]];
    let before = pool.evaluate(&batch);
    assert_eq!(pool.alive(), 1);
    let second = LocalWorkers::spawn(1, 1, None, &[]).unwrap();
    let mut text = std::fs::read_to_string(&hostfile).unwrap();
    text.push_str(&format!("{}\n", second.addresses[0]));
    std::fs::write(&hostfile, text).unwrap();
    let after = pool.evaluate(&batch);
    assert_eq!(pool.alive(), 2, "the new worker is connected");
    assert_eq!(before, after, "and the answers do not change");
}
