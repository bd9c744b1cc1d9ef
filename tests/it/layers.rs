//! The architecture's layers only point down (`engine/README.md`):
//! `cli` → `optimize` / `validate` → `runner` / `report` → `analysis` → `store` → `study` →
//! `integrate` → `control` / `disk` → `model` / `stats` / `rare` → `math`. A module may use its own layer and the layers
//! below it, never one above. This test reads every source file of a layer and
//! fails on a `crate::<layer>` path that points up.

use std::path::Path;

/// Each top-level module and its rank (lower = higher up).
const LAYERS: &[(&str, u32)] = &[
    ("cli", 0),
    ("validate", 1),
    ("optimize", 1),
    ("runner", 2),
    ("report", 2),
    ("analysis", 3),
    ("store", 4),
    ("study", 5),
    ("integrate", 6),
    ("control", 7),
    ("disk", 7),
    ("model", 8),
    ("stats", 8),
    ("rare", 8),
    ("math", 9),
];

fn rank(name: &str) -> Option<u32> {
    LAYERS.iter().find(|(n, _)| *n == name).map(|(_, r)| *r)
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The layers a source text names through `crate::`, including grouped
/// imports (`use crate::{a, b::c}`).
fn named_layers(src: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = src;
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let name: String = item.trim().chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
                out.push(name);
            }
        } else {
            out.push(rest.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect());
        }
    }
    out
}

#[test]
fn no_module_imports_from_a_layer_above_it() {
    let root = Path::new("engine");
    let mut files = Vec::new();
    sources(root, &mut files);
    let mut bad = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(root).unwrap();
        let top = rel.components().next().unwrap().as_os_str().to_string_lossy().trim_end_matches(".rs").to_string();
        let Some(own) = rank(&top) else { continue };
        let src = std::fs::read_to_string(f).unwrap();
        for named in named_layers(&src) {
            if let Some(r) = rank(&named) {
                if r < own {
                    bad.push(format!("{}: `{top}` uses `crate::{named}`, a layer above it", f.display()));
                }
            }
        }
    }
    assert!(files.len() > 30, "read only {} files", files.len());
    bad.sort();
    bad.dedup();
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn the_check_sees_grouped_imports() {
    assert_eq!(named_layers("use crate::{study::Study, model};"), vec!["study", "model"]);
    assert_eq!(named_layers("let x = crate::runner::run();"), vec!["runner"]);
}
