//! How the source is laid out: no import circle among the files of `src/cli` (a command
//! never imports another command; what two share has a home below both) or of
//! `src/app` (views, their jobs, actions and keys each depend on what is below them).
//!
//! Read from the source text: every path a file names (`use`, or a call through
//! `crate::`, `super::`, `self::` or one of its own child modules) is resolved to the
//! file of the longest module it starts with, and the files' graph must have no cycle.
//! Test modules (`#[cfg(test)] mod tests`) are left out: what a test imports is not a
//! layer.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// A module path inside the crate, e.g. `["cli", "eval", "ranking"]`.
type Module = Vec<String>;

/// The files of the module tree rooted at `src/<root>.rs`: their module path and text.
fn files_of(root: &str) -> Vec<(Module, String)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = vec![(vec![root.to_owned()], read(&src.join(format!("{root}.rs"))))];
    let mut folders = vec![(vec![root.to_owned()], src.join(root))];
    while let Some((module, dir)) = folders.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for entry in entries {
            let path = entry.unwrap().path();
            let name = path.file_stem().unwrap().to_string_lossy().into_owned();
            let mut child = module.clone();
            child.push(name);
            if path.is_dir() {
                folders.push((child, path));
            } else if path.extension().is_some_and(|ext| ext == "rs") {
                files.push((child, read(&path)));
            }
        }
    }
    files.sort();
    files
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|error| panic!("{}: {error}", path.display()))
}

/// The text of a file without its test module and without comments.
fn code_of(text: &str) -> String {
    let mut code = String::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let test_module = line.trim() == "#[cfg(test)]"
            && lines.peek().is_some_and(|next| next.trim_start().starts_with("mod "));
        if test_module {
            break;
        }
        let line = line.find("//").map_or(line, |at| &line[..at]);
        code.push_str(line);
        code.push('\n');
    }
    code
}

/// The child modules a file declares (`mod name;`).
fn children_of(code: &str) -> BTreeSet<String> {
    code.lines()
        .filter_map(|line| {
            let line = line.trim();
            let rest =
                line.strip_prefix("pub ").or(line.strip_prefix("pub(crate) ")).unwrap_or(line);
            rest.strip_prefix("mod ")?.strip_suffix(';').map(str::to_owned)
        })
        .collect()
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The paths of the use tree or path expression starting at `at` (`a::b::{c, d::e}`
/// gives `a::b::c` and `a::b::d::e`).
fn paths_at(code: &[char], at: &mut usize) -> Vec<Vec<String>> {
    let mut prefix = Vec::new();
    loop {
        let start = *at;
        while *at < code.len() && is_ident(code[*at]) {
            *at += 1;
        }
        if *at > start {
            prefix.push(code[start..*at].iter().collect::<String>());
        }
        let colons = code.get(*at..*at + 2) == Some(&[':', ':'][..]);
        if !colons {
            return vec![prefix];
        }
        *at += 2;
        while code.get(*at).is_some_and(|c| c.is_whitespace()) {
            *at += 1;
        }
        if code.get(*at) == Some(&'{') {
            *at += 1;
            let mut paths = Vec::new();
            loop {
                while code.get(*at).is_some_and(|c| c.is_whitespace() || *c == ',') {
                    *at += 1;
                }
                match code.get(*at) {
                    None => return paths,
                    Some('}') => {
                        *at += 1;
                        return paths;
                    }
                    Some(c) if !is_ident(*c) => *at += 1,
                    Some(_) => {
                        for tail in paths_at(code, at) {
                            let mut path = prefix.clone();
                            path.extend(tail.into_iter().filter(|segment| segment != "self"));
                            paths.push(path);
                        }
                    }
                }
            }
        }
    }
}

/// The modules a file's code names, as absolute paths (not yet cut to a file).
fn named_by(module: &Module, code: &str) -> Vec<Module> {
    let children = children_of(code);
    let chars: Vec<char> = code.chars().collect();
    let mut named = Vec::new();
    let mut at = 0;
    while at < chars.len() {
        let starts_word = at == 0 || !(is_ident(chars[at - 1]) || chars[at - 1] == ':');
        if !starts_word || !is_ident(chars[at]) {
            at += 1;
            continue;
        }
        let end = (at..chars.len()).find(|&i| !is_ident(chars[i])).unwrap_or(chars.len());
        let word: String = chars[at..end].iter().collect();
        let is_path = chars.get(end..end + 2) == Some(&[':', ':'][..]);
        if !is_path
            || !(["crate", "super", "self"].contains(&word.as_str()) || children.contains(&word))
        {
            at = end;
            continue;
        }
        for path in paths_at(&chars, &mut at) {
            let mut segments = path.into_iter().peekable();
            let mut absolute = match segments.peek().map(String::as_str) {
                Some("crate") => {
                    segments.next();
                    Vec::new()
                }
                Some("self") => {
                    segments.next();
                    module.clone()
                }
                Some("super") => {
                    let mut base = module.clone();
                    while segments.peek().is_some_and(|s| s == "super") {
                        segments.next();
                        base.pop();
                    }
                    base
                }
                _ => module.clone(),
            };
            absolute.extend(segments);
            named.push(absolute);
        }
    }
    named
}

/// Which files each file imports from: the longest file module each named path starts
/// with, inside the same tree, other than the file itself.
fn imports(files: &[(Module, String)]) -> BTreeMap<Module, BTreeSet<Module>> {
    let known: BTreeSet<&Module> = files.iter().map(|(module, _)| module).collect();
    let mut graph = BTreeMap::new();
    for (module, text) in files {
        let mut targets = BTreeSet::new();
        for path in named_by(module, &code_of(text)) {
            let file =
                (1..=path.len()).rev().map(|n| path[..n].to_vec()).find(|p| known.contains(p));
            if let Some(file) = file.filter(|file| file != module) {
                targets.insert(file);
            }
        }
        graph.insert(module.clone(), targets);
    }
    graph
}

/// A cycle of the graph, if it has one, as the files along it.
fn cycle(graph: &BTreeMap<Module, BTreeSet<Module>>) -> Option<Vec<Module>> {
    fn visit(
        node: &Module,
        graph: &BTreeMap<Module, BTreeSet<Module>>,
        path: &mut Vec<Module>,
        done: &mut BTreeSet<Module>,
    ) -> Option<Vec<Module>> {
        if let Some(start) = path.iter().position(|m| m == node) {
            let mut found = path[start..].to_vec();
            found.push(node.clone());
            return Some(found);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.clone());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(found) = visit(next, graph, path, done) {
                return Some(found);
            }
        }
        path.pop();
        done.insert(node.clone());
        None
    }
    let mut done = BTreeSet::new();
    graph.keys().find_map(|node| visit(node, graph, &mut Vec::new(), &mut done))
}

fn assert_no_circle(root: &str) {
    let files = files_of(root);
    let graph = imports(&files);
    // A file that imports from its tree has an edge: else the reading missed it.
    for (module, text) in &files {
        let code = code_of(text);
        let imports_tree =
            code.contains("use super::") || code.contains(&format!("use crate::{root}::"));
        assert!(
            !imports_tree || !graph[module].is_empty(),
            "{} imports from src/{root}, but no import was read",
            module.join("::")
        );
    }
    if let Some(found) = cycle(&graph) {
        let names: Vec<String> = found.iter().map(|m| m.join("::")).collect();
        panic!("an import circle among the files of src/{root}: {}", names.join(" -> "));
    }
}

#[test]
fn no_import_circle_among_the_files_of_src_cli() {
    assert_no_circle("cli");
}

#[test]
fn no_import_circle_among_the_files_of_src_app() {
    assert_no_circle("app");
}

fn module(path: &str) -> Module {
    path.split("::").map(str::to_owned).collect()
}

#[test]
fn a_command_importing_another_is_a_circle_through_their_parent() {
    let files = vec![
        (
            module("cli"),
            "mod live;\nmod record;\nfn main() { live::run(); record::run(); }\n".to_owned(),
        ),
        (module("cli::live"), "use super::record::{self, announce};\n".to_owned()),
        (module("cli::record"), "fn run() { crate::cli::live::setup(); }\n".to_owned()),
    ];
    let graph = imports(&files);
    assert_eq!(graph[&module("cli")], [module("cli::live"), module("cli::record")].into());
    assert_eq!(graph[&module("cli::live")], [module("cli::record")].into());
    assert!(cycle(&graph).is_some());
    let files = vec![
        (module("cli"), "mod live;\nmod say;\nfn main() { live::run(); }\n".to_owned()),
        (
            module("cli::live"),
            "use super::say::say;\n#[cfg(test)]\nmod tests { use super::super::*; }\n".to_owned(),
        ),
        (module("cli::say"), "pub fn say() {}\n".to_owned()),
    ];
    let graph = imports(&files);
    assert_eq!(graph[&module("cli::live")], [module("cli::say")].into());
    assert_eq!(cycle(&graph), None);
}

/// Every `.rs` file of `src` with a folder of child modules beside it, and `lib.rs`.
fn parents() -> Vec<(String, String)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut parents = vec![("lib.rs".to_owned(), read(&src.join("lib.rs")))];
    let mut folders = vec![src.clone()];
    while let Some(dir) = folders.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                folders.push(path);
            } else if path.extension().is_some_and(|ext| ext == "rs")
                && path.with_extension("").is_dir()
            {
                let name = path.strip_prefix(&src).unwrap().display().to_string();
                parents.push((name, read(&path)));
            }
        }
    }
    parents.sort();
    parents
}

#[test]
fn every_module_is_in_its_parents_map() {
    let mut missing = Vec::new();
    for (file, text) in parents() {
        let map: String = text.lines().filter(|line| line.starts_with("//!")).collect();
        for child in children_of(&code_of(&text)) {
            let named = map.contains(&format!("`{child}`")) || map.contains(&format!("`{child}::"));
            if !named {
                missing.push(format!("{file}: {child}"));
            }
        }
    }
    assert!(missing.is_empty(), "modules missing from their parent's doc map: {missing:?}");
}

#[test]
fn every_top_module_is_in_the_readmes_layout() {
    let readme = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md"));
    let layout = readme.split("## Layout").nth(1).expect("the README has a Layout section");
    let layout = layout.split("\n## ").next().unwrap_or(layout);
    let lib = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs"));
    let missing: Vec<String> = children_of(&code_of(&lib))
        .into_iter()
        .filter(|name| {
            !layout.contains(&format!("`src/{name}/`"))
                && !layout.contains(&format!("`src/{name}.rs`"))
        })
        .collect();
    assert!(missing.is_empty(), "modules of lib.rs missing from the README's layout: {missing:?}");
}
