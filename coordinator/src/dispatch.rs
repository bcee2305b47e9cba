//! Where a job's simulations run: in this process, on local workers it spawns, or on the
//! workers its sources name.

use crate::{cluster, local, remote};
use std::path::PathBuf;

/// The threads a job runs on: `requested`, or every core.
pub fn threads(requested: Option<usize>) -> usize {
    requested.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1)
}

/// The rayon pool a job's assembly and factorisations run in, of `threads` threads.
pub fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> {
    rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build()
}

/// Where a calibration's simulations run.
#[derive(Clone, Debug, Default)]
pub struct Dispatch {
    /// Local workers to spawn on loopback (0 and no other source: in-process).
    pub local: usize,
    /// Worker addresses (host:port) and host file.
    pub sources: remote::Sources,
    /// File with the bearer token workers require.
    pub token_file: Option<PathBuf>,
    /// Deadlines and retries.
    pub settings: remote::PoolSettings,
    /// Continue from the evaluation log in the output directory.
    pub resume: bool,
    /// Wait for this many workers in the rendezvous directory before the first batch.
    pub expect_workers: Option<usize>,
    /// The program local workers run (default: [`local::worker_binary`]).
    pub worker_program: Option<PathBuf>,
}

impl Dispatch {
    /// No workers at all: evaluate in this process.
    pub fn in_process(&self) -> bool {
        self.local == 0
            && self.sources.addresses.is_empty()
            && self.sources.hostfile.is_none()
            && self.sources.rendezvous.is_none()
            && self.sources.dns.is_empty()
    }

    /// A worker pool for `objective` (spawning the local workers, returned so they live as
    /// long as the pool).
    pub fn pool(
        &self,
        objective: &lvcal_core::calibration::objective::Objective,
        threads: usize,
    ) -> anyhow::Result<(remote::Pool, Option<local::LocalWorkers>)> {
        let mut sources = self.sources.clone();
        let mut settings = self.settings.clone();
        if let Some(f) = &self.token_file {
            let t = std::fs::read_to_string(f).map_err(|e| anyhow::anyhow!("--token-file {}: {e}", f.display()))?;
            settings.token = Some(t.trim().to_string());
        }
        if let (Some(dir), Some(n)) = (&sources.rendezvous, self.expect_workers) {
            cluster::wait_for_workers(dir, n, settings.wait_for_workers)?;
        }
        let local = if self.local > 0 {
            let w = self.local_workers(threads)?;
            sources.addresses.extend(w.addresses.iter().cloned());
            Some(w)
        } else {
            None
        };
        Ok((remote::Pool::new(objective, sources, settings)?, local))
    }

    /// Spawns the `local` workers, sharing `threads` cores.
    pub fn local_workers(&self, threads: usize) -> anyhow::Result<local::LocalWorkers> {
        let program = match &self.worker_program {
            Some(p) => p.clone(),
            None => local::worker_binary()?,
        };
        local::LocalWorkers::spawn_program(&program, self.local, threads, self.token_file.as_deref(), &[])
    }
}
