#![cfg(test)]
//! The shape of the crate, checked: every `crate::X` a module under `src/Y/`
//! names must be in Y's row of the layer table of
//! `docs/decisions/arch-0001-one-engine-thin-shells.md` (the table below is that
//! record's, word for word), and the table has no cycle. It reads the sources,
//! so a new import across layers fails here before it reaches review.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Each top-level module and the modules it may use (arch-0001, "Layers").
const LAYERS: &[(&str, &[&str])] = &[
    ("yaml", &[]),
    ("model", &["yaml"]),
    ("fem", &["model"]),
    ("modal", &["fem", "model"]),
    ("sim", &["fem", "model"]),
    ("analysis", &["fem", "modal", "model", "sim", "yaml"]),
    ("monitor", &["analysis", "fem", "modal", "model"]),
    ("msgs", &[]),
    ("bag", &["msgs", "yaml"]),
    ("params", &["analysis", "model", "monitor", "yaml"]),
    (
        "session",
        &[
            "analysis", "bag", "fem", "modal", "model", "monitor", "msgs", "params",
        ],
    ),
    ("plot", &["analysis", "fem", "modal", "model", "sim"]),
    ("report", &["analysis", "fem", "modal", "model", "sim"]),
    (
        "dashboard",
        &[
            "analysis", "bag", "fem", "modal", "model", "msgs", "params", "session",
        ],
    ),
    (
        "ros",
        &[
            "bag",
            "dashboard",
            "model",
            "monitor",
            "msgs",
            "params",
            "session",
        ],
    ),
    (
        "cli",
        &[
            "analysis",
            "bag",
            "dashboard",
            "fem",
            "modal",
            "model",
            "msgs",
            "params",
            "plot",
            "report",
            "ros",
            "session",
            "sim",
        ],
    ),
];

/// `crate::NAME` references in the code of `text` (comment lines left out).
fn crate_references(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in text.lines().filter(|l| !l.trim_start().starts_with("//")) {
        let mut rest = line;
        while let Some(at) = rest.find("crate::") {
            let after = &rest[at + "crate::".len()..];
            let name: String = after
                .chars()
                .take_while(|c| c.is_ascii_lowercase() || *c == '_' || c.is_ascii_digit())
                .collect();
            if !name.is_empty() {
                out.insert(name);
            }
            rest = after;
        }
    }
    out
}

/// Top-level module → the top-level modules its files reference.
fn actual_uses(src: &Path) -> BTreeMap<String, BTreeMap<String, Vec<String>>> {
    fn walk(dir: &Path, files: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).expect("read src") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                walk(&path, files);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    let mut files = Vec::new();
    walk(src, &mut files);
    let mut uses: BTreeMap<String, BTreeMap<String, Vec<String>>> = BTreeMap::new();
    for file in files {
        let rel = file.strip_prefix(src).expect("under src");
        let first = rel.components().next().expect("a component");
        let top = first
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        if matches!(top.as_str(), "lib" | "main" | "layers_test") {
            continue;
        }
        let text = std::fs::read_to_string(&file).expect("read a source file");
        for used in crate_references(&text).into_iter().filter(|u| *u != top) {
            uses.entry(top.clone())
                .or_default()
                .entry(used)
                .or_default()
                .push(rel.display().to_string());
        }
    }
    uses
}

#[test]
fn every_import_follows_the_layer_table() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let table: BTreeMap<&str, &[&str]> = LAYERS.iter().copied().collect();
    let mut wrong = Vec::new();
    for (module, used) in actual_uses(&src) {
        let Some(allowed) = table.get(module.as_str()) else {
            wrong.push(format!("src/{module}: not in the layer table"));
            continue;
        };
        for (target, files) in used {
            if !allowed.contains(&target.as_str()) {
                wrong.push(format!("{module} -> {target} (in {})", files.join(", ")));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports against arch-0001's layers:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn the_layer_table_has_no_cycle() {
    // Depth-first search over the table; a module met again on its own path is a cycle.
    let table: BTreeMap<&str, &[&str]> = LAYERS.iter().copied().collect();
    fn visit<'a>(
        m: &'a str,
        table: &BTreeMap<&'a str, &'a [&'a str]>,
        path: &mut Vec<&'a str>,
        done: &mut BTreeSet<&'a str>,
    ) {
        if done.contains(m) {
            return;
        }
        assert!(!path.contains(&m), "cycle: {} -> {m}", path.join(" -> "));
        path.push(m);
        for &d in table.get(m).copied().unwrap_or(&[]) {
            assert!(table.contains_key(d), "{m} uses {d}, which has no row");
            visit(d, table, path, done);
        }
        path.pop();
        done.insert(m);
    }
    let mut done = BTreeSet::new();
    for &(m, _) in LAYERS {
        visit(m, &table, &mut Vec::new(), &mut done);
    }
}

#[test]
fn the_reader_finds_references_and_skips_comments() {
    let text = "use crate::model::Model;\n// crate::ros is only mentioned\nlet x = crate::fem::first_dof(2) + crate::modal::dense::N;\n";
    let found: Vec<String> = crate_references(text).into_iter().collect();
    assert_eq!(found, ["fem", "modal", "model"]);
}
