//! The source tree's shape: module imports form no cycle, the production code never reaches
//! for the simulator, and no file outgrows what a reader can hold.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every Rust file under `src/` by its module path (`extract::grow`; the crate root is ``),
/// with its code: comments and test modules left out (a test may use anything).
fn modules() -> BTreeMap<String, String> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    walk(&src, &mut files);
    let mut out = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(&src).unwrap().with_extension("");
        let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into()).collect();
        if matches!(
            parts.last().map(String::as_str),
            Some("mod" | "lib" | "main")
        ) {
            parts.pop();
        }
        // Test-only files (`#[cfg(test)] mod tests;`, shared test helpers).
        if matches!(parts.last().map(String::as_str), Some("tests" | "testing")) {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let code: String = text
            .split("\n#[cfg(test)]\nmod tests")
            .next()
            .unwrap()
            .split("\n#[cfg(test)]\npub(crate) mod tests")
            .next()
            .unwrap()
            .lines()
            .map(|l| l.split("//").next().unwrap())
            .collect::<Vec<_>>()
            .join("\n");
        out.insert(parts.join("::"), code);
    }
    out
}

/// The module paths one file's code names, through `crate::`, `vbspc::` or `super::`, each
/// resolved to the deepest module that exists (`crate::io::crd::parse` is `io::crd`).
fn imports(module: &str, code: &str, all: &BTreeMap<String, String>) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let bytes = code.as_bytes();
    let word = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    for root in ["crate::", "vbspc::", "super::"] {
        let mut from = 0;
        while let Some(k) = code[from..].find(root) {
            let start = from + k;
            from = start + root.len();
            if start > 0 && (word(bytes[start - 1]) || bytes[start - 1] == b':') {
                continue;
            }
            let base: Vec<&str> = match root {
                "super::" => {
                    let mut m: Vec<&str> = module.split("::").collect();
                    m.pop();
                    m
                }
                _ => Vec::new(),
            };
            // The path, and where it opens a `{...}` group, every path inside it.
            let tail = &code[from..];
            let end = tail
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .unwrap_or(tail.len());
            let head: Vec<&str> = tail[..end].split("::").filter(|s| !s.is_empty()).collect();
            let mut paths = vec![head.clone()];
            if tail[end..].starts_with('{') {
                let group = &tail[end + 1..tail[end..].find(';').map_or(tail.len(), |e| end + e)];
                for item in group.split([',', '{', '}']) {
                    let item = item.trim();
                    if !item.is_empty() && item != "self" {
                        let mut p = head.clone();
                        p.extend(item.split("::"));
                        paths.push(p);
                    }
                }
            }
            for p in paths {
                let mut full: Vec<&str> = base.clone();
                full.extend(p.iter().filter(|s| !s.is_empty()));
                // The deepest prefix that names a module file.
                let target = (0..=full.len())
                    .rev()
                    .map(|n| full[..n].join("::"))
                    .find(|m| all.contains_key(m))
                    .unwrap();
                if target != module {
                    found.insert(target);
                }
            }
        }
    }
    found
}

#[test]
fn module_imports_form_no_cycle() {
    let all = modules();
    let graph: BTreeMap<&str, BTreeSet<String>> = all
        .iter()
        .map(|(m, code)| (m.as_str(), imports(m, code, &all)))
        .collect();
    // Depth-first, each module on the path at most once: a module met again on its own path
    // closes a cycle.
    fn visit<'a>(
        m: &'a str,
        graph: &'a BTreeMap<&str, BTreeSet<String>>,
        path: &mut Vec<&'a str>,
        done: &mut BTreeSet<&'a str>,
    ) {
        if let Some(k) = path.iter().position(|p| *p == m) {
            panic!(
                "module imports form a cycle: {}",
                path[k..].join(" -> ") + " -> " + m
            );
        }
        if !done.insert(m) {
            return;
        }
        path.push(m);
        for next in &graph[m] {
            visit(next, graph, path, done);
        }
        path.pop();
    }
    let mut done = BTreeSet::new();
    for m in graph.keys() {
        visit(m, &graph, &mut Vec::new(), &mut done);
    }
    // The check sees through the tree: the CLI reaches the library, the library its stages.
    assert!(graph["extract::search"].contains("extract::adopt"));
    assert!(graph["cli::extract"].contains("jobs::job"));
}

#[test]
fn only_the_simulation_jobs_and_the_cli_use_the_simulator() {
    let all = modules();
    for (m, code) in &all {
        let users = imports(m, code, &all);
        let simulates = users.iter().any(|u| u == "sim" || u.starts_with("sim::"));
        let allowed = m.starts_with("sim")
            || m.starts_with("cli")
            || ["jobs::bench", "jobs::compare", "jobs::study"].contains(&m.as_str())
            || m.starts_with("jobs::study::");
        assert!(!simulates || allowed, "{m} uses the simulator");
    }
}

#[test]
fn no_source_file_outgrows_a_reading() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut long = Vec::new();
    for dir in ["src", "tests", "benches"] {
        let mut stack = vec![root.join(dir)];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.extension().is_some_and(|x| x == "rs") {
                    let n = std::fs::read_to_string(&p).unwrap().lines().count();
                    if n > 700 {
                        long.push(format!("{} ({n} lines)", p.display()));
                    }
                }
            }
        }
    }
    assert!(long.is_empty(), "split by idea: {long:?}");
    let main = std::fs::read_to_string(root.join("src/main.rs")).unwrap();
    assert!(
        main.lines().count() <= 150,
        "main.rs only parses and dispatches"
    );
}
