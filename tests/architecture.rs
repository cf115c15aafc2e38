//! The architecture invariants of ARCHITECTURE.md, checked on the source tree: module headers, no
//! import circles inside a crate, I/O only in the programs and `app`, an agent without the simulator.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file below `dir`.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return out };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(rust_files(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out.sort();
    out
}

fn source_dirs() -> Vec<PathBuf> {
    let root = common::root();
    let mut dirs: Vec<PathBuf> = ["agent", "world-sim", "launcher", "tests"].iter().map(|d| root.join(d)).collect();
    let mut crates: Vec<PathBuf> =
        std::fs::read_dir(root.join("crates")).unwrap().flatten().map(|e| e.path()).collect();
    crates.sort();
    dirs.extend(crates);
    dirs
}

/// The crates under `crates/`, by name.
fn libraries() -> BTreeMap<String, PathBuf> {
    std::fs::read_dir(common::root().join("crates"))
        .unwrap()
        .flatten()
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
        .collect()
}

/// The code of a file without its comments (line comments and doc comments).
fn code(text: &str) -> String {
    text.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

/// The identifiers that follow `prefix` in `text`, e.g. the modules after `crate::`.
fn names_after(text: &str, prefix: &str) -> BTreeSet<String> {
    text.match_indices(prefix)
        .map(|(i, _)| {
            text[i + prefix.len()..].chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect::<String>()
        })
        .filter(|n| !n.is_empty())
        .collect()
}

#[test]
fn every_rust_file_starts_with_a_module_doc_line() {
    for dir in source_dirs() {
        for f in rust_files(&dir) {
            let text = std::fs::read_to_string(&f).unwrap();
            assert!(text.starts_with("//!"), "{} does not start with a `//!` line", f.display());
        }
    }
}

#[test]
fn no_crate_has_an_import_circle_between_its_modules() {
    for (name, dir) in libraries() {
        let src = dir.join("src");
        let modules: BTreeMap<String, String> = rust_files(&src)
            .into_iter()
            .filter(|f| f.parent() == Some(src.as_path()))
            .map(|f| {
                (f.file_stem().unwrap().to_string_lossy().into_owned(), code(&std::fs::read_to_string(&f).unwrap()))
            })
            .collect();
        let edges: BTreeMap<&str, BTreeSet<String>> = modules
            .iter()
            .filter(|(m, _)| *m != "lib")
            .map(|(m, text)| {
                let deps = names_after(text, "crate::").into_iter().filter(|d| d != m && modules.contains_key(d));
                (m.as_str(), deps.collect())
            })
            .collect();
        // Depth-first search for a back edge.
        fn visit<'a>(
            m: &'a str,
            edges: &'a BTreeMap<&str, BTreeSet<String>>,
            path: &mut Vec<&'a str>,
            done: &mut BTreeSet<&'a str>,
        ) -> Option<Vec<String>> {
            if let Some(i) = path.iter().position(|p| *p == m) {
                return Some(path[i..].iter().map(|s| s.to_string()).chain([m.to_string()]).collect());
            }
            if !done.insert(m) {
                return None;
            }
            path.push(m);
            for d in edges.get(m).into_iter().flatten() {
                if let Some(c) = visit(d, edges, path, done) {
                    return Some(c);
                }
            }
            path.pop();
            None
        }
        let mut done = BTreeSet::new();
        for m in edges.keys() {
            if let Some(circle) = visit(m, &edges, &mut Vec::new(), &mut done) {
                panic!("crate {name}: modules import each other in a circle: {}", circle.join(" -> "));
            }
        }
    }
}

#[test]
fn only_the_programs_and_the_boundary_crate_do_io() {
    let forbidden = [
        "std::fs",
        "std::net",
        "std::process",
        "std::env",
        "Instant::now",
        "SystemTime",
        "println!",
        "eprintln!",
        "stdout()",
        "stderr()",
        "stdin()",
        "tokio",
        "zenoh",
    ];
    for (name, dir) in libraries() {
        if name == "app" {
            continue;
        }
        for f in rust_files(&dir.join("src")) {
            let text = code(&std::fs::read_to_string(&f).unwrap());
            for word in forbidden {
                assert!(
                    !text.contains(word),
                    "{}: a library uses `{word}`; I/O belongs to the programs and `app`",
                    f.display()
                );
            }
        }
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
        let deps = manifest.split("[dev-dependencies]").next().unwrap_or("");
        // The simulator is a library too, but no other library builds on it (tests may).
        for dep in ["app", "zenoh", "tokio", "world"] {
            let uses =
                deps.lines().any(|l| l.starts_with(&format!("{dep}.workspace")) || l.starts_with(&format!("{dep} =")));
            assert!(!uses, "crates/{name} depends on {dep}");
        }
    }
}

#[test]
fn the_agent_links_no_simulator() {
    for f in rust_files(&common::root().join("agent")) {
        let text = code(&std::fs::read_to_string(&f).unwrap());
        for krate in ["world", "vehicle", "plots"] {
            assert!(
                !text.contains(&format!("{krate}::")),
                "{}: the agent uses `{krate}`; it needs the planner, the protocol and `app` only",
                f.display()
            );
        }
    }
    // Nor does what it builds on.
    for krate in ["app", "brain", "proto", "planner"] {
        let manifest = std::fs::read_to_string(common::root().join("crates").join(krate).join("Cargo.toml")).unwrap();
        let deps = manifest.split("[dev-dependencies]").next().unwrap_or("");
        for sim in ["world.workspace", "vehicle.workspace"] {
            assert!(!deps.contains(sim), "crates/{krate} depends on {sim}, and the agent through it");
        }
    }
}

#[test]
fn no_program_reads_a_metric_by_indexing_untyped_json() {
    for dir in ["launcher", "world-sim", "agent", "crates/app/src"] {
        for f in rust_files(&common::root().join(dir)) {
            let text = code(&std::fs::read_to_string(&f).unwrap());
            for (i, _) in text.match_indices("[\"") {
                let before = text[..i].chars().last().unwrap_or(' ');
                assert!(
                    !(before.is_ascii_alphanumeric() || before == '_' || before == ']' || before == ')'),
                    "{}: indexes JSON by key near `{}`: read it into a type instead",
                    f.display(),
                    &text[i.saturating_sub(20)..(i + 20).min(text.len())]
                );
            }
        }
    }
}
