//! The house rules that neither rustfmt nor clippy checks (clippy checks
//! function lengths, `too-many-lines-threshold` in clippy.toml): no source
//! file over 900 lines outside the tests, and no circle of `use crate::` /
//! `use super::` imports between the modules of a crate.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Longest source file outside the tests, lines.
const MAX_FILE_LINES: usize = 900;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `src` folders of the workspace's crates.
fn source_roots() -> Vec<PathBuf> {
    let mut roots = vec![root().join("src")];
    let crates = std::fs::read_dir(root().join("crates")).unwrap();
    let mut dirs: Vec<PathBuf> = crates.map(|e| e.unwrap().path().join("src")).collect();
    dirs.sort();
    roots.extend(dirs.into_iter().filter(|d| d.is_dir()));
    roots
}

/// Every `.rs` file below `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// A file of tests only (a `tests.rs` module or one named `*_tests.rs`).
fn is_test_file(path: &Path) -> bool {
    let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    name == "tests" || name.ends_with("_tests")
}

/// The module path of `file` below `src` (`engine::rows`; `""` for the
/// crate root).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// The code of a file before its `#[cfg(test)]` items, without comments.
fn code(text: &str) -> String {
    let before_tests = text.split("#[cfg(test)]").next().unwrap_or("");
    before_tests
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The paths after every `crate::` and `super::` in `code`, as module paths
/// relative to the crate root (`super::` resolved against `module`).
fn imported_paths(code: &str, module: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for (prefix, base) in [
        ("crate::", vec![]),
        ("super::", module[..module.len().saturating_sub(1)].to_vec()),
    ] {
        let mut rest = code;
        while let Some(at) = rest.find(prefix) {
            let preceded_by_ident = rest[..at]
                .chars()
                .last()
                .is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':');
            rest = &rest[at + prefix.len()..];
            if preceded_by_ident {
                continue;
            }
            let path: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let mut full = base.clone();
            full.extend(path.split("::").filter(|s| !s.is_empty()).map(String::from));
            out.push(full);
        }
    }
    out
}

/// The import graph between the modules of the crate in `src`: an edge
/// from a module to each module it names, other than its ancestors and
/// descendants (a parent declares its children; a child may use its
/// parent's items).
fn import_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeMap<String, PathBuf> = files
        .iter()
        .map(|f| (module_of(src, f).join("::"), f.clone()))
        .collect();
    let mut graph = BTreeMap::new();
    for (name, file) in &modules {
        let module: Vec<String> = name
            .split("::")
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect();
        let text = std::fs::read_to_string(file).unwrap();
        let mut edges = BTreeSet::new();
        for path in imported_paths(&code(&text), &module) {
            // The longest prefix of the path that is a module.
            let target = (1..=path.len())
                .rev()
                .map(|k| path[..k].join("::"))
                .find(|m| modules.contains_key(m));
            if let Some(t) = target {
                let related = t == *name
                    || name.starts_with(&format!("{t}::"))
                    || t.starts_with(&format!("{name}::"))
                    || name.is_empty();
                if !related {
                    edges.insert(t);
                }
            }
        }
        graph.insert(name.clone(), edges);
    }
    graph
}

/// A circle in `graph`, if any (as the modules along it).
fn find_circle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        v: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == v) {
            let mut circle = path[i..].to_vec();
            circle.push(v.to_string());
            return Some(circle);
        }
        if done.contains(v) {
            return None;
        }
        path.push(v.to_string());
        for w in graph.get(v).into_iter().flatten() {
            if let Some(c) = visit(w, graph, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(v.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|v| visit(v, graph, &mut Vec::new(), &mut done))
}

#[test]
fn no_source_file_outside_the_tests_is_over_900_lines() {
    let mut long = Vec::new();
    for src in source_roots() {
        let mut files = Vec::new();
        rust_files(&src, &mut files);
        for f in files.iter().filter(|f| !is_test_file(f)) {
            let lines = std::fs::read_to_string(f).unwrap().lines().count();
            if lines > MAX_FILE_LINES {
                long.push(format!("{} ({lines} lines)", f.display()));
            }
        }
    }
    assert!(
        long.is_empty(),
        "source files over {MAX_FILE_LINES} lines (split them along their seams): {long:?}"
    );
}

#[test]
fn the_modules_of_every_crate_import_each_other_without_a_circle() {
    for src in source_roots() {
        let graph = import_graph(&src);
        if let Some(circle) = find_circle(&graph) {
            panic!(
                "{}: modules import each other in a circle: {}",
                src.display(),
                circle.join(" -> ")
            );
        }
    }
}

#[test]
fn the_circle_check_finds_a_circle() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::write(src.join("lib.rs"), "mod a;\nmod b;\nmod c;\n").unwrap();
    std::fs::write(
        src.join("a.rs"),
        "use crate::b::B;\n// use crate::c::C; (a comment)\n",
    )
    .unwrap();
    std::fs::write(src.join("b.rs"), "use super::c::C;\npub struct B;\n").unwrap();
    std::fs::write(
        src.join("c.rs"),
        "pub struct C;\nfn f() -> crate::a::A { todo!() }\n",
    )
    .unwrap();
    let circle = find_circle(&import_graph(src)).expect("a -> b -> c -> a");
    assert_eq!(circle.len(), 4, "{circle:?}");
    // Without c's use of a there is none; a comment or a test does not count.
    std::fs::write(
        src.join("c.rs"),
        "pub struct C;\n#[cfg(test)]\nmod t { use crate::a::A; }\n",
    )
    .unwrap();
    assert_eq!(find_circle(&import_graph(src)), None);
}
