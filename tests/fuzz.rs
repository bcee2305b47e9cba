//! Property-based fuzzing (proptest) of every place outside input enters lvcal: job-file
//! parsing and validation, the recording CSV reader, a worker's decoding of an objective
//! (what `PutObjective` does with its JSON: parse, validate, hash, size), and a resumed
//! evaluation log. Each property starts
//! from a seed — the shipped examples and the hostile inputs of `tests/fuzz-corpus/` — applies
//! random mutations (values replaced by extremes, other types, deleted, keys given twice,
//! cells and lines garbled) and requires an answer: `Ok` or an error, never a panic or a hang.
//!
//! CI runs the default 256 cases per property; run longer with
//! `PROPTEST_CASES=100000 cargo test --release --test fuzz`. A failure prints the smallest
//! mutation list that still fails; add its input to `tests/fuzz-corpus/`.

use lvcal::root;
use lvcal_coordinator::job;
use proptest::prelude::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Seed files of one kind: the examples and the corpus.
fn seeds(ext: &str) -> Vec<PathBuf> {
    let dirs = [root().join("examples"), root().join("examples/data"), root().join("tests/fuzz-corpus")];
    let mut files: Vec<PathBuf> = dirs
        .iter()
        .flat_map(|d| std::fs::read_dir(d).into_iter().flatten().map(|e| e.unwrap().path()))
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    files
}

/// Job seeds (files with a `kind`), their relative paths made absolute so that they resolve
/// wherever the text is parsed.
fn job_seeds() -> Vec<Value> {
    fn absolute(v: &mut Value, dir: &Path) {
        match v {
            Value::String(s) if s.ends_with(".json") || s.ends_with(".csv") => {
                *s = dir.join(&*s).display().to_string();
            }
            Value::Array(a) => a.iter_mut().for_each(|x| absolute(x, dir)),
            Value::Object(o) => o.values_mut().for_each(|x| absolute(x, dir)),
            _ => {}
        }
    }
    let examples = root().join("examples");
    seeds("json")
        .into_iter()
        .filter_map(|p| serde_json::from_str::<Value>(&std::fs::read_to_string(&p).ok()?).ok())
        .filter(|v| v.get("kind").is_some())
        .map(|mut v| {
            absolute(&mut v, &examples);
            v
        })
        .collect()
}

/// Values a hostile user writes.
fn hostile() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        prop_oneof![Just(0.0), Just(-1.0), Just(1e-300), Just(1e308), Just(-1.79e308), Just(0.5), Just(1e9)]
            .prop_map(|x| json!(x)),
        any::<f64>().prop_map(|x| json!(x)),
        prop_oneof![Just(u64::MAX), Just(1u64 << 63), Just(0u64), Just(100_000u64)].prop_map(|x| json!(x)),
        any::<i64>().prop_map(|x| json!(x)),
        prop_oneof![Just(""), Just("x"), Just("1e308"), Just("geometric"), Just("missing.json")].prop_map(|s| json!(s)),
        prop::collection::vec(prop_oneof![Just(json!(0)), Just(json!(2)), Just(json!(1e12)), Just(json!(-3))], 0..5)
            .prop_map(Value::Array),
        Just(json!({})),
    ]
}

/// One change to a JSON document: at the node picked by `at` (mod the node count), replace
/// the value, delete the key or element, or give the key twice (in the text).
#[derive(Clone, Debug)]
enum Edit {
    Replace(usize, Value),
    Delete(usize),
    Twice(usize, Value),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        (any::<usize>(), hostile()).prop_map(|(a, v)| Edit::Replace(a, v)),
        any::<usize>().prop_map(Edit::Delete),
        (any::<usize>(), hostile()).prop_map(|(a, v)| Edit::Twice(a, v)),
    ];
    prop::collection::vec(edit, 1..6)
}

/// JSON pointers of every node below the root.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(o) => o.iter().for_each(|(k, x)| {
            let p = format!("{at}/{}", k.replace('~', "~0").replace('/', "~1"));
            out.push(p.clone());
            pointers(x, p, out);
        }),
        Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| {
            let p = format!("{at}/{i}");
            out.push(p.clone());
            pointers(x, p, out);
        }),
        _ => {}
    }
}

/// A JSON-pointer token back to its key.
fn unescape(token: &str) -> String {
    token.replace("~1", "/").replace("~0", "~")
}

/// The document after the edits, as text.
fn mutate(mut doc: Value, edits: &[Edit]) -> String {
    let mut twice = Vec::new();
    for e in edits {
        let mut all = Vec::new();
        pointers(&doc, String::new(), &mut all);
        if all.is_empty() {
            break;
        }
        let (Edit::Replace(a, _) | Edit::Delete(a) | Edit::Twice(a, _)) = e;
        let at = &all[a % all.len()];
        match e {
            Edit::Replace(_, v) => *doc.pointer_mut(at).expect("listed") = v.clone(),
            Edit::Delete(_) => {
                let (parent, key) = at.rsplit_once('/').expect("below the root");
                match doc.pointer_mut(parent) {
                    Some(Value::Object(o)) => {
                        o.remove(&unescape(key));
                    }
                    Some(Value::Array(a)) => {
                        a.remove(key.parse::<usize>().expect("an index"));
                    }
                    _ => {}
                }
            }
            Edit::Twice(_, v) => {
                if let Some((_, key)) = at.rsplit_once('/') {
                    twice.push((unescape(key), v.clone()));
                }
            }
        }
    }
    let mut text = doc.to_string();
    // A key given twice: inserted after the opening brace of the top-level object.
    for (key, v) in twice {
        if text.starts_with('{') && text.len() > 2 {
            text.insert_str(1, &format!("{}: {v},", json!(key)));
        }
    }
    text
}

/// The same garbled text as measured traces (the volume column doubling as the ECG): read and
/// imported, with the shift given and estimated, or refused — never a panic.
fn traces_import_or_refuse(text: &str) {
    use lvcal_core::measured::{import, Alignment, PressureColumns, Traces, VolumeColumns};
    let pc = PressureColumns {
        time: "time_s".into(),
        lv_pressure: "pressure_kPa".into(),
        aortic_pressure: None,
        ecg: Some("volume_mm3".into()),
    };
    let vc = VolumeColumns { time: "time_s".into(), lv_volume: "volume_mm3".into(), epicardial_volume: None };
    if let Ok(traces) = Traces::from_csv(text, &pc, text, &vc) {
        for alignment in [Alignment::Given(0.0), Alignment::Estimate(0.05)] {
            let _ = import(traces.clone(), alignment);
            let _ = import(Traces { ecg: None, ..traces.clone() }, alignment);
        }
    }
}

fn objective_seeds() -> Vec<Value> {
    let lv: Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("examples/lv-coarse.json")).unwrap()).unwrap();
    vec![
        json!({"kind": "filling", "ventricle": lv, "names": ["a", "a_comp"], "pressures_kpa": [0.5, 1.0]}),
        json!({"kind": "tip_deflection", "beam": serde_json::to_value(lvcal_core::benchmarks::cantilever::Cantilever::thesis()).unwrap(),
               "names": ["youngs_modulus_pa"], "tractions": [0.25, 0.5]}),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, ..ProptestConfig::default() })]

    /// A mutated job file is parsed and validated to a job or an error naming a field.
    #[test]
    fn job_files_never_panic(seed in any::<prop::sample::Index>(), edits in edits()) {
        let jobs = job_seeds();
        let text = mutate(jobs[seed.index(jobs.len())].clone(), &edits);
        let _ = job::parse(&text, "fuzz.json");
    }

    /// A garbled recording is read or refused with the line and column; as traces, imported or
    /// refused.
    #[test]
    fn recordings_never_panic(
        seed in any::<prop::sample::Index>(),
        garbles in prop::collection::vec((any::<usize>(), any::<usize>(), prop_oneof![
            Just("".to_string()), Just("NaN".to_string()), Just("inf".to_string()), Just("1e306".to_string()),
            Just("-0".to_string()), Just("ivc".to_string()), Just("\"".to_string()), Just(",,".to_string()),
            Just("volume_ml".to_string()), Just("pressure_mmHg".to_string()), ".{0,8}",
        ]), 1..6),
    ) {
        let files = seeds("csv");
        let text = std::fs::read_to_string(&files[seed.index(files.len())]).unwrap();
        let mut lines: Vec<Vec<String>> = text.lines().take(40).map(|l| l.split(',').map(String::from).collect()).collect();
        for (l, c, token) in &garbles {
            let n = lines.len();
            let line = &mut lines[l % n];
            let m = line.len();
            line[c % m] = token.clone();
        }
        let text: String = lines.iter().map(|l| l.join(",") + "\n").collect();
        let _ = lvcal_core::measured::recording::Recording::from_csv(&text);
        traces_import_or_refuse(&text);
    }

    /// A resumed evaluation log, its lines garbled (values replaced, lines cut or swapped,
    /// another objective's hash): loaded or refused naming the log and line, never a panic.
    #[test]
    fn resumed_logs_never_panic(
        garbles in prop::collection::vec((any::<usize>(), prop_oneof![
            Just("".to_string()), Just("{}".to_string()), Just("null".to_string()),
            Just(r#"{"theta_bits":[1],"theta":[1.0],"values_bits":[],"failure":null}"#.to_string()),
            Just(r#"{"theta_bits":[1,2],"theta":[1.0,2.0],"values_bits":[9218868437227405313,1],"failure":null}"#.to_string()),
            Just(r#"{"objective_hash":"other"}"#.to_string()), ".{0,40}",
        ]), 1..4),
    ) {
        use lvcal_coordinator::checkpoint::{Log, Shape};
        let dir = std::env::temp_dir().join(format!("lvcal-fuzz-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("evaluations.jsonl");
        let mut lines = [
            r#"{"objective_hash":"h"}"#.to_string(),
            r#"{"theta_bits":[4607182418800017408],"theta":[1.0],"values_bits":[4611686018427387904,4613937818241073152],"failure":null}"#.to_string(),
            r#"{"theta_bits":[4611686018427387904],"theta":[2.0],"values_bits":null,"failure":"no end"}"#.to_string(),
        ];
        for (k, line) in &garbles {
            let n = lines.len();
            lines[k % n] = line.clone();
        }
        std::fs::write(&path, lines.join("\n")).unwrap();
        let _ = Log::open(&path, "h", Shape { parameters: 1, outputs: 2 }, true);
    }

    /// What a worker does with a `PutObjective` body: parse, validate, hash, size.
    #[test]
    fn objective_requests_never_panic(seed in any::<prop::sample::Index>(), edits in edits()) {
        let objectives = objective_seeds();
        let text = mutate(objectives[seed.index(objectives.len())].clone(), &edits);
        if let Ok(o) = serde_json::from_str::<lvcal_core::calibration::objective::Objective>(&text) {
            if o.validate().is_ok() {
                let _ = (o.hash(), o.particles(), o.memory_bytes(), o.steps());
            }
        }
    }
}
