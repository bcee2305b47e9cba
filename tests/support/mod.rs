//! Shared helpers for the workspace-level end-to-end tests in `tests/`.

use std::path::{Path, PathBuf};

/// The workspace root (where `examples/` lives).
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh, empty scratch directory under the target directory, unique per test name.
pub fn scratch(name: &str) -> PathBuf {
    let dir = root().join("target").join("e2e").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch directory");
    dir
}
/// A JSON file, parsed.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The shipped passive calibration on a coarse 3 × (8 × 6 + 1) LV, written into `dir`.
pub fn passive_job(dir: &Path) -> PathBuf {
    let mut j = read_json(&root().join("examples/passive-calibrate.json"));
    let mut lv = read_json(&root().join("examples/lv-coarse.json"));
    lv["discretisation"]["particles"] = serde_json::json!([3, 8, 6]);
    j["ventricle"] = lv;
    let path = dir.join("passive.json");
    std::fs::write(&path, j.to_string()).unwrap();
    path
}

/// The fitted parameters of the calibration in `out` as exact bit patterns.
pub fn parameters(out: &Path) -> Vec<u64> {
    read_json(&out.join("result.json"))["parameters"]
        .as_array()
        .expect("a calibration result")
        .iter()
        .map(|p| p["value"].as_f64().expect("a value").to_bits())
        .collect()
}

pub mod nist;

/// The shipped `examples/measured-import.json` with its trace paths made absolute, or `None`
/// — saying SKIPPED — where the measured swine data in `../shared` are absent.
pub fn measured_import() -> Option<serde_json::Value> {
    let mut job = read_json(&root().join("examples/measured-import.json"));
    for trace in ["pressure", "volume"] {
        let path = root().join("examples").join(job[trace]["file"].as_str().expect("a trace file"));
        if !path.is_file() {
            eprintln!("SKIPPED: the measured swine data are absent ({})", path.display());
            return None;
        }
        job[trace]["file"] = serde_json::json!(path.display().to_string());
    }
    Some(job)
}
