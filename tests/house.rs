//! The house rules of the source tree: no import cycle between the library's modules (top-level
//! modules, and sibling submodules within one), and no source file over 500 lines outside tests.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_LINES: usize = 500;

fn src_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src")
}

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

/// The source without comments (line comments, block comments) and string literals.
fn code_of(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            i += 2;
            while i < b.len() && !b[i..].starts_with(b"*/") {
                i += 1;
            }
            i += 2;
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

fn ident_at(s: &str) -> String {
    s.chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect()
}

/// Every path named after `crate::`, as its first two segments (`crate::{a::x, b}` expanded).
fn crate_paths(code: &str) -> Vec<(String, String)> {
    let mut out = vec![];
    for (at, _) in code.match_indices("crate::") {
        let rest = &code[at + 7..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let item = item.trim();
                let first = ident_at(item);
                let second = item
                    .strip_prefix(&first)
                    .and_then(|r| r.strip_prefix("::"))
                    .map(ident_at)
                    .unwrap_or_default();
                if !first.is_empty() {
                    out.push((first, second));
                }
            }
        } else {
            let first = ident_at(rest);
            let second = rest[first.len()..]
                .strip_prefix("::")
                .map(ident_at)
                .unwrap_or_default();
            out.push((first, second));
        }
    }
    out
}

/// A cycle in the graph, if there is one (depth-first search).
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(node.to_string(), 1);
        stack.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            match state.get(next.as_str()).copied().unwrap_or(0) {
                1 => {
                    let from = stack.iter().position(|n| n == next).unwrap();
                    let mut cycle = stack[from..].to_vec();
                    cycle.push(next.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(c) = visit(next, graph, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(node.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for node in graph.keys() {
        if state.get(node.as_str()).copied().unwrap_or(0) == 0 {
            let mut stack = vec![];
            if let Some(c) = visit(node, graph, &mut state, &mut stack) {
                return Some(c);
            }
        }
    }
    None
}

/// The module path of a library file: `gpu/buffers.rs` is `["gpu", "buffers"]`, `gpu/mod.rs`
/// and `gpu.rs` are `["gpu"]`.
fn module_of(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .with_extension("")
        .components()
        .map(|c| c.as_os_str().to_string_lossy().to_string())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// Module graphs: between top-level modules, and between the sibling submodules of each.
fn module_graphs() -> BTreeMap<String, BTreeMap<String, BTreeSet<String>>> {
    let src = src_dir();
    let mut files = vec![];
    rust_files(&src, &mut files);
    let submodules: BTreeSet<Vec<String>> = files
        .iter()
        .map(|f| module_of(f.strip_prefix(&src).unwrap()))
        .collect();
    let mut graphs: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for file in &files {
        let rel = file.strip_prefix(&src).unwrap();
        if rel.starts_with("bin") || rel == Path::new("lib.rs") {
            continue;
        }
        let module = module_of(rel);
        let code = code_of(&std::fs::read_to_string(file).unwrap());
        for (first, second) in crate_paths(&code) {
            if first != module[0] {
                graphs
                    .entry("crate".into())
                    .or_default()
                    .entry(module[0].clone())
                    .or_default()
                    .insert(first);
            } else if module.len() > 1
                && second != module[1]
                && submodules.contains(&vec![first.clone(), second.clone()])
            {
                graphs
                    .entry(first.clone())
                    .or_default()
                    .entry(module[1].clone())
                    .or_default()
                    .insert(second);
            }
        }
    }
    graphs
}

#[test]
fn no_import_cycle_between_modules() {
    let graphs = module_graphs();
    // The check sees the known one-way arrows.
    let top = &graphs["crate"];
    assert!(top["backend"].contains("gpu"), "{top:?}");
    assert!(top["urdf"].contains("dynamics"), "{top:?}");
    for (scope, graph) in &graphs {
        assert!(
            find_cycle(graph).is_none(),
            "import cycle among the modules of {scope}: {}",
            find_cycle(graph).unwrap().join(" -> ")
        );
    }
}

#[test]
fn library_modules_import_through_crate_paths_only() {
    // The cycle check reads `crate::` paths: `super::` (other than a test module's `use
    // super::*`) would hide an arrow from it.
    let mut files = vec![];
    rust_files(&src_dir(), &mut files);
    for f in files
        .iter()
        .filter(|f| !f.starts_with(src_dir().join("bin")))
    {
        let code = code_of(&std::fs::read_to_string(f).unwrap());
        for line in code.lines().filter(|l| l.contains("super::")) {
            assert_eq!(line.trim(), "use super::*;", "{}: {line}", f.display());
        }
    }
}

#[test]
fn the_cycle_check_finds_a_cycle() {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    g.entry("a".into()).or_default().insert("b".into());
    g.entry("b".into()).or_default().insert("c".into());
    assert!(find_cycle(&g).is_none());
    g.entry("c".into()).or_default().insert("a".into());
    assert_eq!(find_cycle(&g).unwrap(), ["a", "b", "c", "a"]);
    assert_eq!(
        crate_paths(&code_of(
            "use crate::gpu::GpuError; // crate::x\nuse crate::{a::b, c};\n\"crate::s\""
        )),
        [
            ("gpu".to_string(), "GpuError".to_string()),
            ("a".to_string(), "b".to_string()),
            ("c".to_string(), String::new())
        ]
    );
}

#[test]
fn no_source_file_over_500_lines_outside_tests() {
    let mut files = vec![];
    rust_files(&src_dir(), &mut files);
    let long: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(f).unwrap().lines().count();
            (n > MAX_LINES).then(|| format!("{} ({n} lines)", f.display()))
        })
        .collect();
    assert!(long.is_empty(), "split these: {long:?}");
}
