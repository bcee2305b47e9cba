//! Running inside a workload manager: the rendezvous directory of a Slurm allocation, the
//! rank and size an MPI-style launcher gives each process, and waiting for the workers that
//! publish their addresses there (`lvcal_proto::rendezvous`).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// This process's (rank, size) from the launcher's environment: Slurm (`SLURM_PROCID`,
/// `SLURM_NTASKS`), Open MPI (`OMPI_COMM_WORLD_RANK`, `OMPI_COMM_WORLD_SIZE`) or a PMI
/// launcher such as MPICH's Hydra (`PMI_RANK`, `PMI_SIZE`).
pub fn rank_and_size() -> anyhow::Result<(usize, usize)> {
    rank_and_size_in(|k| std::env::var(k).ok())
}

fn rank_and_size_in(var: impl Fn(&str) -> Option<String>) -> anyhow::Result<(usize, usize)> {
    const PAIRS: [(&str, &str); 3] =
        [("OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE"), ("PMI_RANK", "PMI_SIZE"), ("SLURM_PROCID", "SLURM_NTASKS")];
    for (rank, size) in PAIRS {
        if let (Some(r), Some(s)) = (var(rank), var(size)) {
            let parse = |name: &str, v: &str| {
                v.trim().parse::<usize>().map_err(|_| anyhow::anyhow!("{name}={v}: not a non-negative integer"))
            };
            let (r, s) = (parse(rank, &r)?, parse(size, &s)?);
            anyhow::ensure!(r < s, "{rank}={r} is not below {size}={s}");
            anyhow::ensure!(s >= 2, "{size}={s}: an MPI-style run needs rank 0 and at least one worker rank");
            return Ok((r, s));
        }
    }
    anyhow::bail!("no launcher rank found (SLURM_PROCID/SLURM_NTASKS, OMPI_COMM_WORLD_RANK/SIZE or PMI_RANK/PMI_SIZE)")
}

/// The rendezvous directory of the current Slurm job: `$LVCAL_RENDEZVOUS`, else
/// `$SLURM_SUBMIT_DIR/.lvcal-rendezvous/$SLURM_JOB_ID` (the submit directory is on the shared
/// file system the job was submitted from).
pub fn slurm_rendezvous() -> anyhow::Result<PathBuf> {
    if let Ok(dir) = std::env::var("LVCAL_RENDEZVOUS") {
        return Ok(PathBuf::from(dir));
    }
    let job = std::env::var("SLURM_JOB_ID")
        .map_err(|_| anyhow::anyhow!("--slurm: not inside a Slurm job (no SLURM_JOB_ID)"))?;
    let submit = std::env::var("SLURM_SUBMIT_DIR").unwrap_or_else(|_| ".".into());
    Ok(Path::new(&submit).join(".lvcal-rendezvous").join(job))
}

/// Waits until `expected` workers have published addresses in `dir`, up to `timeout`.
pub fn wait_for_workers(dir: &Path, expected: usize, timeout: Duration) -> anyhow::Result<Vec<String>> {
    let start = Instant::now();
    let mut said = usize::MAX;
    loop {
        let found = lvcal_proto::rendezvous::addresses(dir);
        if found.len() >= expected {
            return Ok(found);
        }
        if start.elapsed() > timeout {
            anyhow::bail!(
                "expected {expected} workers in {}, {} published after {:.0} s: {found:?} (are the worker steps running, \
                 with --publish on a shared file system?)",
                dir.display(),
                found.len(),
                timeout.as_secs_f64()
            );
        }
        if found.len() != said {
            eprintln!("lvcal: waiting for workers in {}: {} of {expected}", dir.display(), found.len());
            said = found.len();
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| pairs.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
    }

    #[test]
    fn ranks_come_from_whichever_launcher_set_them() {
        assert_eq!(rank_and_size_in(env(&[("SLURM_PROCID", "2"), ("SLURM_NTASKS", "3")])).unwrap(), (2, 3));
        assert_eq!(
            rank_and_size_in(env(&[("OMPI_COMM_WORLD_RANK", "0"), ("OMPI_COMM_WORLD_SIZE", "4")])).unwrap(),
            (0, 4)
        );
        assert_eq!(rank_and_size_in(env(&[("PMI_RANK", "1"), ("PMI_SIZE", "2")])).unwrap(), (1, 2));
        // mpirun inside a Slurm job: Open MPI's own rank wins over the allocation's.
        let both = [
            ("SLURM_PROCID", "0"),
            ("SLURM_NTASKS", "1"),
            ("OMPI_COMM_WORLD_RANK", "1"),
            ("OMPI_COMM_WORLD_SIZE", "2"),
        ];
        assert_eq!(rank_and_size_in(env(&both)).unwrap(), (1, 2));
        assert!(rank_and_size_in(env(&[])).unwrap_err().to_string().contains("no launcher rank"));
        let e = rank_and_size_in(env(&[("PMI_RANK", "x"), ("PMI_SIZE", "2")])).unwrap_err().to_string();
        assert!(e.contains("PMI_RANK=x"), "{e}");
        let e = rank_and_size_in(env(&[("PMI_RANK", "0"), ("PMI_SIZE", "1")])).unwrap_err().to_string();
        assert!(e.contains("at least one worker"), "{e}");
    }

    #[test]
    fn waiting_for_workers_fails_clearly_after_the_timeout() {
        let dir = std::env::temp_dir().join(format!("lvcal-wait-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        lvcal_proto::rendezvous::publish(&dir, "127.0.0.1", 1).unwrap();
        assert_eq!(wait_for_workers(&dir, 1, Duration::from_millis(10)).unwrap(), ["127.0.0.1:1"]);
        let e = wait_for_workers(&dir, 2, Duration::from_millis(300)).unwrap_err().to_string();
        assert!(e.contains("expected 2 workers") && e.contains("1 published"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
