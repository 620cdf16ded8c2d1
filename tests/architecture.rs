//! The source tree's shape, checked: no two files import each other (directly or round a longer
//! loop), and the mapper and the landmark model use nothing of the face generator.
//!
//! A file's imports are the `crate::…`, `super::…` and `self::…` paths in its non-test code
//! (everything before its `#[cfg(test)] mod`), each resolved to the longest module path that is a
//! file under `src/`. A parent `mod.rs` reached only as a prefix counts too, as the compiler would.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`, by its module path (`["mapper", "solve", "solver"]`).
fn modules(src: &Path) -> BTreeMap<Vec<String>, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let rel = path.strip_prefix(src).unwrap().with_extension("");
                let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
                if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
                    parts.pop();
                }
                if !test_only(&path) {
                    out.insert(parts, path);
                }
            }
        }
    }
    out
}

/// Whether the file's parent declares it under `#[cfg(test)]` (a test module in a file of its own).
fn test_only(path: &Path) -> bool {
    let Some(name) = path.file_stem().and_then(|s| s.to_str()) else { return false };
    let dir = path.parent().unwrap();
    ["mod.rs", "lib.rs", "main.rs"]
        .iter()
        .map(|p| dir.join(p))
        .chain(dir.parent().map(|up| up.join(format!("{}.rs", dir.file_name().unwrap().to_string_lossy()))))
        .filter_map(|parent| std::fs::read_to_string(parent).ok())
        .any(|text| text.contains(&format!("#[cfg(test)]\nmod {name};")))
}

/// The file's text without comments and without its test module.
fn production_code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.split("#[cfg(test)]\nmod ").next().unwrap_or_default();
    text.lines().map(|l| l.split("//").next().unwrap_or_default()).collect::<Vec<_>>().join("\n")
}

/// Paths such as `crate::a::b`, `super::x` and `use super::{a, b::c}`, each as segments.
fn paths(code: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let starts_word = i == 0 || !(bytes[i - 1].is_alphanumeric() || bytes[i - 1] == '_');
        let rest: String = bytes[i..bytes.len().min(i + 7)].iter().collect();
        if starts_word
            && (rest.starts_with("crate::") || rest.starts_with("super::") || rest.starts_with("self::"))
        {
            let (segments, end) = read_path(&bytes, i);
            out.extend(segments);
            i = end;
        } else {
            i += 1;
        }
    }
    out
}

/// Reads one path starting at `i`, expanding one level of braces; returns the paths and the end.
fn read_path(chars: &[char], mut i: usize) -> (Vec<Vec<String>>, usize) {
    let mut head = Vec::new();
    let mut word = String::new();
    while i < chars.len() {
        let c = chars[i];
        if c.is_alphanumeric() || c == '_' {
            word.push(c);
            i += 1;
        } else if c == ':' && chars.get(i + 1) == Some(&':') {
            head.push(std::mem::take(&mut word));
            i += 2;
        } else {
            break;
        }
    }
    if !word.is_empty() {
        head.push(word);
        return (vec![head], i);
    }
    if chars.get(i) != Some(&'{') {
        return (vec![head], i);
    }
    let close = (i..chars.len()).find(|&k| chars[k] == '}').unwrap_or(chars.len());
    let inner: String = chars[i + 1..close].iter().collect();
    let items = inner
        .split(',')
        .filter_map(|item| {
            let first = item.trim().split("::").next()?.split_whitespace().next()?.to_string();
            (!first.is_empty() && first != "self").then(|| [head.clone(), vec![first]].concat())
        })
        .collect::<Vec<_>>();
    (if items.is_empty() { vec![head] } else { items }, close + 1)
}

/// Which files each file imports.
fn import_graph(src: &Path) -> BTreeMap<PathBuf, BTreeSet<PathBuf>> {
    let modules = modules(src);
    let mut graph = BTreeMap::new();
    for (module, path) in &modules {
        let is_dir_module = matches!(path.file_stem().and_then(|s| s.to_str()), Some("mod" | "lib" | "main"));
        let mut edges = BTreeSet::new();
        for segments in paths(&production_code(path)) {
            let mut base: Vec<String> = match segments[0].as_str() {
                "crate" => Vec::new(),
                "self" => module.clone(),
                _ if is_dir_module => module.clone(),
                _ => module[..module.len().saturating_sub(1)].to_vec(),
            };
            let mut rest = &segments[1..];
            if segments[0] == "super" {
                // The leading `super` is the parent step already taken above; more climb further.
                while rest.first().is_some_and(|s| s == "super") {
                    base.pop();
                    rest = &rest[1..];
                }
                if is_dir_module {
                    base.pop();
                }
            }
            let candidate: Vec<String> = base.into_iter().chain(rest.iter().cloned()).collect();
            if let Some(target) =
                (1..=candidate.len()).rev().find_map(|k| modules.get(&candidate[..k]).filter(|t| *t != path))
            {
                edges.insert(target.clone());
            }
        }
        graph.insert(path.clone(), edges);
    }
    graph
}

/// The strongly connected groups of more than one file (Tarjan).
fn loops(graph: &BTreeMap<PathBuf, BTreeSet<PathBuf>>) -> Vec<Vec<PathBuf>> {
    struct State<'a> {
        graph: &'a BTreeMap<PathBuf, BTreeSet<PathBuf>>,
        index: BTreeMap<&'a PathBuf, usize>,
        low: BTreeMap<&'a PathBuf, usize>,
        stack: Vec<&'a PathBuf>,
        next: usize,
        out: Vec<Vec<PathBuf>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a PathBuf) {
        s.index.insert(v, s.next);
        s.low.insert(v, s.next);
        s.next += 1;
        s.stack.push(v);
        for w in &s.graph[v] {
            if !s.index.contains_key(w) {
                visit(s, w);
                let low = s.low[w].min(s.low[v]);
                s.low.insert(v, low);
            } else if s.stack.contains(&w) {
                let low = s.index[w].min(s.low[v]);
                s.low.insert(v, low);
            }
        }
        if s.low[v] == s.index[v] {
            let mut group = Vec::new();
            while let Some(w) = s.stack.pop() {
                group.push(w.clone());
                if w == v {
                    break;
                }
            }
            if group.len() > 1 {
                group.sort();
                s.out.push(group);
            }
        }
    }
    let mut state = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !state.index.contains_key(v) {
            visit(&mut state, v);
        }
    }
    state.out
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

#[test]
fn no_file_imports_a_file_that_imports_it_back() {
    let found = loops(&import_graph(&src()));
    assert!(found.is_empty(), "import loops among files: {found:#?}");
}

#[test]
fn the_loop_finder_finds_a_planted_loop() {
    let dir = tempfile::Builder::new()
        .prefix(&format!("yanimoji-architecture-{}-", std::process::id()))
        .tempdir()
        .unwrap();
    std::fs::create_dir_all(dir.path().join("a")).unwrap();
    std::fs::write(dir.path().join("lib.rs"), "pub mod a;\n").unwrap();
    std::fs::write(dir.path().join("a/mod.rs"), "mod x;\nmod y;\n").unwrap();
    std::fs::write(dir.path().join("a/x.rs"), "use super::y::Y;\npub struct X;\n").unwrap();
    std::fs::write(dir.path().join("a/y.rs"), "use crate::a::{x::X, self};\npub struct Y;\n").unwrap();
    let found = loops(&import_graph(dir.path()));
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(found[0].iter().any(|p| p.ends_with("a/x.rs")) && found[0].iter().any(|p| p.ends_with("a/y.rs")));
}

#[test]
fn the_mapper_and_the_landmark_model_use_nothing_of_the_generator() {
    let graph = import_graph(&src());
    let face = src().join("face");
    for (file, imports) in &graph {
        let below = file.starts_with(src().join("mapper")) || file.starts_with(src().join("landmark_model"));
        if below {
            let wrong: Vec<_> = imports.iter().filter(|t| t.starts_with(&face)).collect();
            assert!(wrong.is_empty(), "{} imports the generator: {wrong:?}", file.display());
        }
    }
}
