//! Calibrations through a real workload manager (issue 8), on the local two-node Slurm cluster
//! of `deploy/slurm/local-cluster.sh` and under Open MPI's `mpirun`: the fitted parameters are
//! bit-identical to the in-process run, also when a worker node is cancelled mid-run.
//!
//! These need the cluster, so they are `#[ignore]`d in the plain test run; `.ci/run` brings
//! the cluster up and runs them with
//! `SLURM_CONF=/tmp/lvcal-slurm/slurm.conf cargo test --release --workspace --test slurm -- --ignored`.
//! Everything listens on loopback (`LVCAL_WORKER_BIND=127.0.0.1`).

use lvcal::{parameters, passive_job, root, scratch};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// The in-process result of the passive job, computed once for all the tests.
fn reference() -> &'static [u64] {
    static REFERENCE: std::sync::OnceLock<Vec<u64>> = std::sync::OnceLock::new();
    REFERENCE.get_or_init(|| {
        let dir = scratch("slurm-reference");
        let j = lvcal_coordinator::job::load(&passive_job(&dir)).unwrap();
        lvcal_coordinator::run(&j, &dir.join("in-process"), 2, &Default::default()).unwrap();
        parameters(&dir.join("in-process"))
    })
}

fn bin() -> PathBuf {
    root().join("target/release")
}

/// A Slurm command run in `dir` with the test's environment.
fn slurm(program: &str, dir: &Path) -> Command {
    assert!(
        std::env::var_os("SLURM_CONF").is_some(),
        "SLURM_CONF is not set: run deploy/slurm/local-cluster.sh up and export SLURM_CONF=/tmp/lvcal-slurm/slurm.conf"
    );
    let mut c = Command::new(program);
    c.current_dir(dir).env("LVCAL_BIN", bin()).env("LVCAL_WORKER_BIND", "127.0.0.1");
    c
}

fn run_ok(mut c: Command) -> String {
    let out = c.output().unwrap_or_else(|e| panic!("{c:?}: {e}"));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "{c:?}: {}\n{text}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    text
}

/// `sbatch --wait` of a deploy/slurm script with `options`, the job file and an output
/// directory; panics with the job's log if it fails.
fn submit_and_wait(dir: &Path, options: &[&str], script: &str, job: &Path, out: &Path) {
    let mut c = slurm("sbatch", dir);
    c.args(["--wait", "--time=10", "--output=slurm-%j.out"]).args(options);
    c.arg(root().join("deploy/slurm").join(script)).arg(job).arg(out);
    let status = c.output().unwrap();
    assert!(status.status.success(), "sbatch: {}\n{}", String::from_utf8_lossy(&status.stderr), slurm_log(dir));
}

/// The job's Slurm output file, for failure messages.
fn slurm_log(dir: &Path) -> String {
    let mut text = String::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        if e.file_name().to_string_lossy().ends_with(".out") {
            text += &std::fs::read_to_string(e.path()).unwrap_or_default();
        }
    }
    text
}

#[test]
#[ignore = "needs the local Slurm cluster (deploy/slurm/local-cluster.sh up)"]
fn an_sbatch_calibration_on_two_nodes_matches_the_in_process_run() {
    let dir = scratch("slurm-sbatch");
    let job = passive_job(&dir);
    let reference = reference();
    submit_and_wait(&dir, &["--nodes=2", "--ntasks-per-node=1"], "calibrate.sbatch", &job, &dir.join("slurm"));
    assert_eq!(parameters(&dir.join("slurm")), reference, "{}", slurm_log(&dir));
    let log = slurm_log(&dir);
    assert!(log.contains("waiting for workers") || log.contains("calibration"), "{log}");
}

#[test]
#[ignore = "needs the local Slurm cluster (deploy/slurm/local-cluster.sh up)"]
fn a_worker_node_cancelled_mid_run_changes_nothing() {
    let dir = scratch("slurm-cancel");
    let job = passive_job(&dir);
    let reference = reference();
    let mut c = slurm("sbatch", &dir);
    c.args(["--parsable", "--nodes=2", "--ntasks-per-node=1", "--time=10", "--output=slurm-%j.out"]);
    c.arg(root().join("deploy/slurm/calibrate.sbatch")).arg(&job).arg(dir.join("slurm"));
    let id = run_ok(c).trim().split(';').next().unwrap().to_string();
    let log = dir.join("slurm/evaluations.jsonl");
    let deadline = Instant::now() + Duration::from_secs(300);
    let evaluations = || std::fs::read_to_string(&log).map_or(0, |t| t.lines().count());
    while evaluations() < 4 {
        assert!(Instant::now() < deadline, "no progress:\n{}", slurm_log(&dir));
        std::thread::sleep(Duration::from_millis(100));
    }
    // The worker step on node2 (step IDs are not in launch order: find it by name).
    let mut q = slurm("squeue", &dir);
    q.args(["-h", "-s", "-j", &id, "-o", "%i %j"]);
    let steps = run_ok(q);
    let step = steps.lines().find(|l| l.ends_with("lvcal-worker-node2")).unwrap_or_else(|| panic!("steps:\n{steps}"));
    let mut cancel = slurm("scancel", &dir);
    cancel.arg(step.split_whitespace().next().unwrap());
    run_ok(cancel);
    loop {
        let mut q = slurm("squeue", &dir);
        q.args(["-h", "-j", &id]);
        if run_ok(q).trim().is_empty() {
            break;
        }
        assert!(Instant::now() < deadline, "job {id} did not end:\n{}", slurm_log(&dir));
        std::thread::sleep(Duration::from_millis(200));
    }
    assert_eq!(parameters(&dir.join("slurm")), reference, "{}", slurm_log(&dir));
}

#[test]
#[ignore = "needs the local Slurm cluster (deploy/slurm/local-cluster.sh up)"]
fn an_mpi_style_launch_under_srun_matches_the_in_process_run() {
    let dir = scratch("slurm-mpi");
    let job = passive_job(&dir);
    let reference = reference();
    submit_and_wait(&dir, &["--ntasks=3"], "mpi.sbatch", &job, &dir.join("mpi"));
    assert_eq!(parameters(&dir.join("mpi")), reference, "{}", slurm_log(&dir));
}

#[test]
#[ignore = "needs Open MPI's mpirun (Debian package openmpi-bin)"]
fn an_mpi_style_launch_under_mpirun_matches_the_in_process_run() {
    let dir = scratch("mpirun");
    let job = passive_job(&dir);
    let reference = reference();
    let mut c = Command::new("mpirun");
    c.args(["--allow-run-as-root", "--oversubscribe", "-np", "3"]);
    c.arg(bin().join("coordinator")).arg("--mpi").arg("--rendezvous").arg(dir.join("rendezvous"));
    c.arg("--job").arg(&job).arg("--out").arg(dir.join("mpi")).args(["--threads", "1"]);
    let out = c.output().unwrap_or_else(|e| panic!("mpirun: {e} (install openmpi-bin)"));
    assert!(
        out.status.success(),
        "mpirun: {}\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(parameters(&dir.join("mpi")), reference);
}
