//! The core's layers (`core/src/lib.rs`): each folder imports only the folders before it —
//! numerics → mechanics → model → benchmarks, measured → calibration → diagnosis — and every
//! folder may use the shared `error`. Read from the sources' `crate::` paths (comments and
//! doc links left out), so a new `use` that reaches up a layer fails here.

use std::collections::BTreeSet;
use std::path::Path;

/// The layers, bottom first; each may import the ones listed before it.
const LAYERS: [&str; 7] = ["numerics", "mechanics", "model", "benchmarks", "measured", "calibration", "diagnosis"];

/// Layers that are side by side: neither imports the other.
const BESIDE: [(&str, &str); 1] = [("benchmarks", "measured")];

/// The top-level modules named by `crate::` paths in `text` (comments left out).
fn imported(text: &str) -> BTreeSet<String> {
    let code: String = text.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n");
    let mut found = BTreeSet::new();
    let mut rest = code.as_str();
    while let Some(at) = rest.find("crate::") {
        rest = &rest[at + "crate::".len()..];
        if let Some(inner) = rest.strip_prefix('{') {
            // `crate::{a::x, b::{y, z}}`: the first segment of every top-level item.
            let (mut depth, mut item, mut end) = (0, String::new(), inner.len());
            for (k, c) in inner.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        end = k;
                        break;
                    }
                    '}' => depth -= 1,
                    _ => {}
                }
                if c == ',' && depth == 0 {
                    found.insert(first_segment(&item));
                    item.clear();
                } else {
                    item.push(c);
                }
            }
            found.insert(first_segment(&item));
            rest = &inner[end..];
        } else {
            found.insert(first_segment(rest));
        }
    }
    found.remove("");
    found
}

fn first_segment(path: &str) -> String {
    path.trim().chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect()
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn no_layer_imports_one_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut wrong = Vec::new();
    for (k, layer) in LAYERS.iter().enumerate() {
        let mut files = Vec::new();
        sources(&src.join(layer), &mut files);
        assert!(!files.is_empty(), "no sources under {layer}/");
        let allowed: BTreeSet<&str> = LAYERS[..=k]
            .iter()
            .copied()
            .filter(|l| !BESIDE.iter().any(|&(a, b)| (a == *l && b == *layer) || (b == *l && a == *layer)))
            .chain(["error"])
            .collect();
        for file in files {
            let text = std::fs::read_to_string(&file).unwrap();
            for module in imported(&text) {
                if !allowed.contains(module.as_str()) {
                    wrong.push(format!("{} imports crate::{module}", file.strip_prefix(&src).unwrap().display()));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "imports that reach up a layer:\n{}", wrong.join("\n"));
}

/// The reader itself: the forms a `use` takes, and comments ignored.
#[test]
fn crate_paths_are_read_in_every_form() {
    let text = "use crate::model::cycle::Phase;\nuse crate::{numerics::mls, mechanics::{kinematics, solver}};\n\
                // crate::diagnosis in a comment\nlet x = crate::error::Invalid::new(\"a\", \"b\");";
    let found: Vec<String> = imported(text).into_iter().collect();
    assert_eq!(found, ["error", "mechanics", "model", "numerics"]);
}
