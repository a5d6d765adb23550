//! The modules of src/ import one another one way: no module reaches, directly or through
//! others, a module that reaches it (docs/DESIGN.md, the paragraph after the layer list).
//! Read from the source: every path `crate::…`, `super::…`, `self::…` or `wetfoam::…`
//! outside comments is an edge to the deepest module it names; a strongly connected set of
//! more than one module is a cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// `src/engine/run.rs` → ["engine", "run"]; `mod.rs` names its folder; lib.rs and main.rs
/// are the roots.
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if !matches!(stem, "mod" | "lib" | "main") {
        parts.push(stem.to_string());
    }
    parts
}

/// The code without `//` comments (doc comments cite paths that are not imports), without
/// string literals, and without its unit tests (a `#[cfg(test)] mod` at the end of a file
/// may use any module to build its cases; it is not part of the layers).
fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

fn code_only(text: &str) -> String {
    let mut out = String::new();
    let lines: Vec<&str> = text.lines().collect();
    let end = (0..lines.len())
        .find(|&k| {
            lines[k].trim() == "#[cfg(test)]" && lines.get(k + 1).is_some_and(|l| l.trim_start().starts_with("mod "))
        })
        .unwrap_or(lines.len());
    let chars: Vec<char> = lines[..end].join("\n").chars().collect();
    let at = |k: usize| chars.get(k).copied().unwrap_or('\0');
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        match c {
            // a line comment: up to the end of the line
            '/' if at(i + 1) == '/' => {
                while i < chars.len() && chars[i] != '\n' {
                    i += 1;
                }
            }
            // a block comment, nested as Rust nests them; its newlines are kept
            '/' if at(i + 1) == '*' => {
                let mut depth = 0;
                while i < chars.len() {
                    if at(i) == '/' && at(i + 1) == '*' {
                        (depth, i) = (depth + 1, i + 2);
                    } else if at(i) == '*' && at(i + 1) == '/' {
                        (depth, i) = (depth - 1, i + 2);
                        if depth == 0 {
                            break;
                        }
                    } else {
                        if chars[i] == '\n' {
                            out.push('\n');
                        }
                        i += 1;
                    }
                }
            }
            // a raw string r"…" or r#"…"#: no escapes, ends at the quote and as many #
            'r' if (at(i + 1) == '"' || at(i + 1) == '#') && (i == 0 || !is_ident(at(i - 1))) => {
                let mut hashes = 0;
                let mut k = i + 1;
                while at(k) == '#' {
                    (hashes, k) = (hashes + 1, k + 1);
                }
                if at(k) != '"' {
                    out.push(c);
                    i += 1;
                    continue;
                }
                k += 1;
                while k < chars.len() && !(chars[k] == '"' && (1..=hashes).all(|h| at(k + h) == '#')) {
                    k += 1;
                }
                i = k + 1 + hashes;
            }
            // a string, with its escapes
            '"' => {
                i += 1;
                while i < chars.len() && chars[i] != '"' {
                    i += if chars[i] == '\\' { 2 } else { 1 };
                }
                i += 1;
            }
            // a character literal ('"', '\'', '\\', 'x'); a lifetime ('a) is left as it is
            '\'' if at(i + 1) == '\\' || at(i + 2) == '\'' => {
                i += if at(i + 1) == '\\' { 2 } else { 1 };
                while i < chars.len() && chars[i] != '\'' {
                    i += 1;
                }
                i += 1;
            }
            _ => {
                out.push(c);
                i += 1;
            }
        }
    }
    out.push('\n');
    out
}

/// Every path that starts at `crate`, `super`, `self` or `wetfoam`, as absolute segments,
/// with a `{a, b::c}` group expanded one level.
fn paths_in(code: &str, here: &[String]) -> Vec<Vec<String>> {
    let bytes: Vec<char> = code.chars().collect();
    let mut found = vec![];
    let mut i = 0;
    while i < bytes.len() {
        if !is_ident(bytes[i]) || (i > 0 && (is_ident(bytes[i - 1]) || bytes[i - 1] == ':')) {
            i += 1;
            continue;
        }
        let start = i;
        while i < bytes.len() && is_ident(bytes[i]) {
            i += 1;
        }
        let word: String = bytes[start..i].iter().collect();
        let base: Option<Vec<String>> = match word.as_str() {
            "crate" | "wetfoam" => Some(vec![]),
            "self" => Some(here.to_vec()),
            // a file's module and a mod.rs's folder both have their parent one level up
            "super" => Some(here[..here.len().saturating_sub(1)].to_vec()),
            _ => None,
        };
        let Some(mut segs) = base else { continue };
        if bytes.get(i) != Some(&':') {
            continue;
        }
        // follow `::name` and `::super`
        let mut group = None;
        while bytes.get(i) == Some(&':') && bytes.get(i + 1) == Some(&':') {
            i += 2;
            if bytes.get(i) == Some(&'{') {
                let close = (i..bytes.len()).find(|&j| bytes[j] == '}').unwrap_or(bytes.len());
                group = Some(bytes[i + 1..close].iter().collect::<String>());
                i = close;
                break;
            }
            let s = i;
            while i < bytes.len() && is_ident(bytes[i]) {
                i += 1;
            }
            let name: String = bytes[s..i].iter().collect();
            if name == "super" {
                segs.pop();
            } else if !name.is_empty() {
                segs.push(name);
            }
        }
        match group {
            None => found.push(segs),
            Some(g) => {
                for item in g.split(',') {
                    let mut p = segs.clone();
                    p.extend(
                        item.trim()
                            .split("::")
                            .map(|s| s.trim().to_string())
                            .filter(|s| !s.is_empty() && s != "self"),
                    );
                    found.push(p);
                }
            }
        }
    }
    found
}

/// Tarjan's strongly connected components of more than one node.
fn cycles(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct T<'a> {
        g: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        let i = t.index.len();
        t.index.insert(v, i);
        t.low.insert(v, i);
        t.stack.push(v);
        t.on.insert(v);
        if let Some(ws) = t.g.get(v) {
            for w in ws {
                let w = w.as_str();
                if !t.index.contains_key(w) {
                    visit(t, w);
                    let l = t.low[w].min(t.low[v]);
                    t.low.insert(v, l);
                } else if t.on.contains(w) {
                    let l = t.index[w].min(t.low[v]);
                    t.low.insert(v, l);
                }
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = vec![];
            loop {
                let w = t.stack.pop().unwrap();
                t.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T {
        g: graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: vec![],
        on: BTreeSet::new(),
        out: vec![],
    };
    for v in graph.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

fn import_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = vec![];
    rust_files(src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(src, f)).collect();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let here = module_of(src, f);
        let code = code_only(&std::fs::read_to_string(f).unwrap());
        let node = here.join("::");
        graph.entry(node.clone()).or_default();
        for path in paths_in(&code, &here) {
            // the deepest module the path names
            let target = (0..=path.len())
                .rev()
                .map(|k| path[..k].to_vec())
                .find(|p| modules.contains(p))
                .unwrap_or_default();
            // a path into a module's own items, or to the root, is no edge
            if target == here || target.is_empty() {
                continue;
            }
            graph.entry(node.clone()).or_default().insert(target.join("::"));
        }
    }
    graph
}

#[test]
fn no_module_imports_one_that_imports_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let graph = import_graph(&src);
    assert!(graph.len() > 50, "the source tree was read: {} modules", graph.len());
    let found = cycles(&graph);
    let shown: Vec<String> = found.iter().map(|c| c.join(" ↔ ")).collect();
    assert!(found.is_empty(), "import cycles in src/:\n{}", shown.join("\n"));
}

/// The check finds what it is meant to find: a planted cycle through three modules, and
/// `super::` resolved from a file and from a mod.rs; paths in comments (nested block
/// comments too), strings over several lines, raw strings and after a `'"'` character
/// literal are read as Rust reads them.
#[test]
fn the_cycle_check_sees_a_planted_cycle() {
    let dir = std::env::temp_dir().join(format!("wetfoam-layering-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("a")).unwrap();
    std::fs::write(dir.join("lib.rs"), "pub mod a;\npub mod b;\n").unwrap();
    std::fs::write(dir.join("a/mod.rs"), "pub mod x;\npub mod y;\nuse crate::b::Thing;\n").unwrap();
    std::fs::write(
        dir.join("a/x.rs"),
        concat!(
            "// crate::b is a comment\n",
            "const Q: char = '\"'; use super::y::Y; const S: &str = \"a \\\" quote, crate::b\n",
            "  and a second line: crate::b\";\n",
            "/* a block comment: crate::b /* nested */ crate::b */\n",
            "const R: &str = r#\"raw \" crate::b\"#; fn f<'a>(x: &'a str) {}\n",
        ),
    )
    .unwrap();
    std::fs::write(dir.join("a/y.rs"), "fn f() -> super::super::b::Thing { todo!() }\n").unwrap();
    std::fs::write(
        dir.join("b.rs"),
        "use crate::{a::x, c};\n#[cfg(test)]\nmod tests {\n    use crate::a::Z;\n}\n",
    )
    .unwrap();
    let g = import_graph(&dir);
    assert_eq!(g["a::x"], BTreeSet::from(["a::y".to_string()]));
    assert_eq!(g["a::y"], BTreeSet::from(["b".to_string()]));
    assert_eq!(g["a"], BTreeSet::from(["b".to_string()]));
    // b's unit tests reach `a`, which is no edge
    assert_eq!(g["b"], BTreeSet::from(["a::x".to_string()]));
    assert_eq!(
        cycles(&g),
        vec![vec!["a::x".to_string(), "a::y".to_string(), "b".to_string()]]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The named types (struct, enum, union, trait and top-level type aliases) declared in
/// `code`; associated types (indented `type`) are not names of the crate.
fn declared_types(code: &str) -> Vec<String> {
    let mut out = vec![];
    for line in code.lines() {
        let indented = line.starts_with(char::is_whitespace);
        let mut words = line.split_whitespace().peekable();
        while let Some(w) = words.peek() {
            if *w == "pub" || w.starts_with("pub(") {
                words.next();
            } else {
                break;
            }
        }
        let (Some(kind), Some(name)) = (words.next(), words.next()) else {
            continue;
        };
        let is_type = matches!(kind, "struct" | "enum" | "union" | "trait") || (kind == "type" && !indented);
        if is_type {
            let name: String = name.chars().take_while(|c| is_ident(*c)).collect();
            out.push(name);
        }
    }
    out
}

/// Every type name is declared once in the library and the binary (unit tests aside), so
/// that a name says which notion it is.
#[test]
fn every_type_name_is_unique() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = vec![];
    rust_files(&src, &mut files);
    let mut seen: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for f in &files {
        for name in declared_types(&code_only(&std::fs::read_to_string(f).unwrap())) {
            seen.entry(name).or_default().push(module_of(&src, f).join("::"));
        }
    }
    assert!(seen.len() > 100, "the source tree was read: {} type names", seen.len());
    let twice: Vec<String> = seen
        .iter()
        .filter(|(_, at)| at.len() > 1)
        .map(|(name, at)| format!("{name}: {}", at.join(", ")))
        .collect();
    assert!(
        twice.is_empty(),
        "type names declared more than once:\n{}",
        twice.join("\n")
    );
    let planted = declared_types("pub struct A;\npub(crate) enum B {}\ntrait C {\n    type D;\n}\ntype E = u8;\n");
    assert_eq!(planted, ["A", "B", "C", "E"]);
}

/// The text files a clone holds (source, tests, docs, manifests, Python, schema), read
/// from the tree under the crate root, build output and results aside.
fn tracked_text(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if p.is_dir() {
            if (name == ".ci" || !name.starts_with('.'))
                && !matches!(name.as_str(), "target" | "results" | "__pycache__")
            {
                tracked_text(&p, out);
            }
        } else if ["rs", "md", "toml", "py", "json", "cff", "sh"]
            .iter()
            .any(|x| name.ends_with(&format!(".{x}")))
            || name == "run"
        {
            out.push(p);
        }
    }
}

/// Whether a line points at the developers' notes outside the repository (the model's
/// specification by file name, or the folder beside the clone) instead of its own docs.
fn cites_notes_outside(line: &str) -> bool {
    [
        "MODEL.md",
        "MECHANICS.md",
        "SLURM-NOTES.md",
        "RUST-NOTES.md",
        "STYLE.md",
        "../shared",
    ]
    .iter()
    .any(|n| line.contains(n))
}

/// A clone stands alone: no file cites notes it does not hold. docs/model.md is the
/// model's description in the repository.
#[test]
fn no_file_cites_notes_a_clone_lacks() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = vec![];
    tracked_text(root, &mut files);
    assert!(files.len() > 150, "the tree was read: {} files", files.len());
    let this = root.join("tests/layering.rs");
    let hits: Vec<String> = files
        .iter()
        .filter(|f| **f != this)
        .flat_map(|f| {
            let text = std::fs::read_to_string(f).unwrap_or_default();
            let rel = f.strip_prefix(root).unwrap().display().to_string();
            text.lines()
                .enumerate()
                .filter(|(_, l)| cites_notes_outside(l))
                .map(|(i, l)| format!("{rel}:{}: {}", i + 1, l.trim()))
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(
        hits.is_empty(),
        "cites notes a clone lacks (cite docs/ instead):\n{}",
        hits.join("\n")
    );
    assert!(cites_notes_outside("//! Gas exchange (MODEL.md §3)"));
    assert!(!cites_notes_outside(
        "//! Gas exchange (docs/model.md, \"Gas exchange\")"
    ));
}
