//! Rendezvous on a shared directory, for workers whose addresses nobody knows in advance
//! (Slurm steps, MPI-style ranks, ports picked by the system): each worker writes one file
//! `<host>-<port>.addr` holding `host:port` once it listens, and removes it when it stops; the
//! coordinator reads the directory before every batch; a file named `stop` asks every worker
//! publishing there to finish and exit. Files appear atomically (written aside, then renamed),
//! so a reader never sees half an address.

use std::io;
use std::path::{Path, PathBuf};

/// The file that asks the workers of a rendezvous directory to stop.
pub const STOP: &str = "stop";

/// Publishes `host:port` in `dir` (created if missing); returns the file to remove on exit.
pub fn publish(dir: &Path, host: &str, port: u16) -> io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let name = format!("{}-{port}.addr", host.replace(['/', ':', '\\'], "_"));
    let (tmp, path) = (dir.join(format!(".{name}.{}", std::process::id())), dir.join(name));
    std::fs::write(&tmp, format!("{host}:{port}\n"))?;
    std::fs::rename(&tmp, &path)?;
    Ok(path)
}

/// The addresses published in `dir`, in file-name order (none if it does not exist).
pub fn addresses(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "addr"))
        .collect();
    files.sort();
    files
        .iter()
        .filter_map(|f| std::fs::read_to_string(f).ok())
        .map(|t| t.trim().to_string())
        .filter(|a| !a.is_empty())
        .collect()
}

/// Asks the workers publishing in `dir` to stop.
pub fn request_stop(dir: &Path) -> io::Result<()> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join(STOP), "")
}

/// The stop file's modification time, if there is one: a mark to compare later states with.
pub fn stop_mark(dir: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(dir.join(STOP)).and_then(|m| m.modified()).ok()
}

/// True once a stop has been requested in `dir` since `mark` ([`stop_mark`]) was taken: a
/// stop file left from an earlier run does not stop a worker started later.
pub fn stop_requested(dir: &Path, mark: Option<std::time::SystemTime>) -> bool {
    match (stop_mark(dir), mark) {
        (Some(now), Some(then)) => now != then,
        (now, _) => now.is_some(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn published_addresses_are_read_back_and_stop_is_seen() {
        let dir = std::env::temp_dir().join(format!("lvcal-rendezvous-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        assert!(addresses(&dir).is_empty());
        let b = publish(&dir, "node2", 41000).unwrap();
        publish(&dir, "node1", 41001).unwrap();
        assert_eq!(addresses(&dir), ["node1:41001", "node2:41000"]);
        std::fs::remove_file(b).unwrap();
        assert_eq!(addresses(&dir), ["node1:41001"]);
        let mark = stop_mark(&dir);
        assert!(mark.is_none() && !stop_requested(&dir, mark));
        request_stop(&dir).unwrap();
        assert!(stop_requested(&dir, mark));
        // A worker started after that stop is not stopped by it.
        assert!(!stop_requested(&dir, stop_mark(&dir)));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
