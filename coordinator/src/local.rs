//! Local workers: `--local N` spawns N `worker` processes on loopback (port 0, each printing
//! the address it bound) and stops them when dropped. Each holds the read end of a pipe from
//! this process (`--exit-with-stdin`), so a coordinator killed outright leaves no orphans.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};

/// Spawned worker processes.
pub struct LocalWorkers {
    children: Vec<Child>,
    /// Their addresses (host:port).
    pub addresses: Vec<String>,
}

/// The `worker` binary: `$LVCAL_WORKER`, else next to this executable (or one directory up,
/// for test executables under `target/*/deps`).
pub fn worker_binary() -> anyhow::Result<PathBuf> {
    if let Some(p) = std::env::var_os("LVCAL_WORKER") {
        return Ok(PathBuf::from(p));
    }
    let exe = std::env::current_exe()?;
    let name = format!("worker{}", std::env::consts::EXE_SUFFIX);
    let dir = exe.parent().ok_or_else(|| anyhow::anyhow!("no directory for {}", exe.display()))?;
    [dir.join(&name), dir.join("..").join(&name)].into_iter().find(|p| p.is_file()).ok_or_else(|| {
        anyhow::anyhow!(
            "the `worker` binary is not next to {} (build it with `cargo build --release -p lvcal-worker`, or set LVCAL_WORKER)",
            exe.display()
        )
    })
}

impl LocalWorkers {
    /// Starts `n` workers of the [`worker_binary`] with one slot each, sharing `threads` cores
    /// between them, with `extra` arguments.
    pub fn spawn(
        n: usize,
        threads: usize,
        token_file: Option<&std::path::Path>,
        extra: &[String],
    ) -> anyhow::Result<Self> {
        Self::spawn_program(&worker_binary()?, n, threads, token_file, extra)
    }

    /// As [`LocalWorkers::spawn`], with the worker program `bin` (the Python package's
    /// `lvcal-worker`, say).
    pub fn spawn_program(
        bin: &std::path::Path,
        n: usize,
        threads: usize,
        token_file: Option<&std::path::Path>,
        extra: &[String],
    ) -> anyhow::Result<Self> {
        let per = (threads / n.max(1)).max(1);
        let mut out = Self { children: Vec::new(), addresses: Vec::new() };
        for _ in 0..n {
            let mut cmd = Command::new(bin);
            cmd.args(["--listen", "127.0.0.1:0", "--slots", "1", "--threads", &per.to_string(), "--exit-with-stdin"]);
            if let Some(f) = token_file {
                cmd.arg("--token-file").arg(f);
            }
            cmd.args(extra);
            let mut child = cmd.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::inherit()).spawn()?;
            let stdout = child.stdout.take().expect("piped stdout");
            let mut line = String::new();
            BufReader::new(stdout).read_line(&mut line)?;
            let addr = line.trim().strip_prefix("listening on ").map(String::from);
            out.children.push(child);
            match addr {
                Some(a) => out.addresses.push(a),
                None => anyhow::bail!("worker {} did not start: {line:?}", bin.display()),
            }
        }
        Ok(out)
    }

    /// Process ids (for tests that kill one).
    pub fn pids(&self) -> Vec<u32> {
        self.children.iter().map(|c| c.id()).collect()
    }
}

impl Drop for LocalWorkers {
    fn drop(&mut self) {
        for c in &mut self.children {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}
