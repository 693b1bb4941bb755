//! The crate's layers: the top-level modules of `src/` must form no cycle, and each may use only
//! the modules that `src/lib.rs`'s layer list names before it, so that the list stays true.
//!
//! An arrow `x → y` is any `crate::y` path in code under `src/x` (comments and `#[cfg(test)]`
//! modules left out, grouped `use crate::{a, b}` lines read in full, however many lines they
//! span).

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::Path;

/// `x → {y: first place}` for the crate under `src`.
type Graph = BTreeMap<String, BTreeMap<String, String>>;

/// The text of a source file without comments and without its `#[cfg(test)] mod … {` (test
/// modules close a file by this crate's style).
fn code_of(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut kept = String::new();
    for (i, line) in lines.iter().enumerate() {
        if line.trim() == "#[cfg(test)]" {
            let next = lines[i + 1..]
                .iter()
                .map(|l| l.trim())
                .find(|l| !l.is_empty());
            if next.is_some_and(|n| {
                (n.starts_with("mod ") || n.starts_with("pub mod ")) && n.ends_with('{')
            }) {
                break;
            }
        }
        let code = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        kept.push_str(code);
        kept.push('\n');
    }
    kept
}

/// The `crate::x` roots that `code` names, with grouped imports expanded.
fn roots(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        let before = rest[..i].chars().next_back();
        rest = &rest[i + "crate::".len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            // `crate::{a, b::c, d::{e, f}}`: the first path segment of each top-level item.
            let mut depth = 0usize;
            let mut item = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        push_first_segment(&item, &mut out);
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                if depth == 0 {
                    item.push(c);
                }
            }
            push_first_segment(&item, &mut out);
        } else {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                out.insert(name);
            }
        }
    }
    out
}

fn push_first_segment(item: &str, out: &mut BTreeSet<String>) {
    let name: String = item
        .trim()
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    if !name.is_empty() && name != "self" {
        out.insert(name);
    }
}

fn walk(dir: &Path, files: &mut Vec<std::path::PathBuf>) {
    for e in fs::read_dir(dir).expect("read src") {
        let p = e.expect("dir entry").path();
        if p.is_dir() {
            walk(&p, files);
        } else if p.extension().is_some_and(|x| x == "rs") {
            files.push(p);
        }
    }
}

/// The module graph of the crate whose sources are under `src`.
fn graph(src: &Path) -> Graph {
    let mut files = Vec::new();
    walk(src, &mut files);
    files.sort();
    let mut g = Graph::new();
    for f in files {
        let rel = f.strip_prefix(src).expect("under src");
        let parts: Vec<String> = rel
            .iter()
            .map(|c| c.to_string_lossy().into_owned())
            .collect();
        if parts.iter().any(|p| p == "tests" || p == "tests.rs") {
            continue;
        }
        let x = parts[0].trim_end_matches(".rs").to_string();
        if x == "main" || x == "lib" || x == "cli" {
            continue;
        }
        let text = fs::read_to_string(&f).expect("read source");
        for y in roots(&code_of(&text)) {
            if y != x {
                g.entry(x.clone())
                    .or_default()
                    .entry(y)
                    .or_insert_with(|| rel.display().to_string());
            }
        }
    }
    g
}

/// The strongly connected components of more than one module (Tarjan).
fn cycles(g: &Graph) -> Vec<Vec<String>> {
    struct T<'a> {
        g: &'a Graph,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        let n = t.index.len();
        t.index.insert(v, n);
        t.low.insert(v, n);
        t.stack.push(v);
        t.on.insert(v);
        if let Some(ws) = t.g.get(v) {
            for w in ws.keys() {
                let w = w.as_str();
                if !t.index.contains_key(w) {
                    visit(t, w);
                    let l = t.low[v].min(t.low[w]);
                    t.low.insert(v, l);
                } else if t.on.contains(w) {
                    let l = t.low[v].min(t.index[w]);
                    t.low.insert(v, l);
                }
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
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
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

/// The modules `lib.rs`'s doc list names, in order of first mention.
fn layer_order(lib: &str) -> Vec<String> {
    let mut order = Vec::new();
    for line in lib.lines().filter(|l| l.starts_with("//!")) {
        let mut rest = line;
        while let Some(i) = rest.find("[`") {
            rest = &rest[i + 2..];
            let Some(j) = rest.find("`]") else { break };
            let name = &rest[..j];
            if name.chars().all(|c| c.is_alphanumeric() || c == '_')
                && !order.iter().any(|o| o == name)
            {
                order.push(name.to_string());
            }
            rest = &rest[j + 2..];
        }
    }
    order
}

fn src() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

#[test]
fn top_level_modules_form_no_cycle() {
    let g = graph(&src());
    let c = cycles(&g);
    let shown: Vec<String> = c
        .iter()
        .map(|comp| {
            let arrows: Vec<String> = comp
                .iter()
                .flat_map(|x| {
                    g.get(x).into_iter().flat_map(move |ys| {
                        ys.iter()
                            .filter(|(y, _)| comp.contains(y))
                            .map(move |(y, at)| format!("{x} → {y} ({at})"))
                    })
                })
                .collect();
            format!("{}: {}", comp.join(" ⇄ "), arrows.join(", "))
        })
        .collect();
    assert!(c.is_empty(), "module cycles:\n{}", shown.join("\n"));
}

#[test]
fn every_module_uses_only_the_layers_lib_rs_lists_before_it() {
    let lib = fs::read_to_string(src().join("lib.rs")).expect("read lib.rs");
    let order = layer_order(&lib);
    let g = graph(&src());
    let mut wrong = Vec::new();
    for (x, ys) in &g {
        let Some(px) = order.iter().position(|o| o == x) else {
            wrong.push(format!("{x} is not in lib.rs's layer list"));
            continue;
        };
        for (y, at) in ys {
            match order.iter().position(|o| o == y) {
                Some(py) if py < px => {}
                Some(_) => wrong.push(format!("{x} uses {y}, listed after it ({at})")),
                None => wrong.push(format!("{y} (used by {at}) is not in lib.rs's layer list")),
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn a_planted_cycle_is_found() {
    let dir = std::env::temp_dir().join(format!("stir-layers-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(dir.join("b")).unwrap();
    // a → b and a → c through one grouped import over several lines.
    fs::write(
        dir.join("a.rs"),
        "use crate::{\n    c,\n    b::inner,\n};\n",
    )
    .unwrap();
    // Paths in comments are no arrows.
    fs::write(
        dir.join("b/mod.rs"),
        "// crate::a in a comment\npub fn f() {}\n",
    )
    .unwrap();
    fs::write(dir.join("b/x.rs"), "fn g() {} // crate::c::h()\n").unwrap();
    // c → a; its test module's c → b is no arrow.
    fs::write(
        dir.join("c.rs"),
        "pub fn h() { crate::a::k() }\n\n#[cfg(test)]\nmod tests {\n    use crate::b;\n}\n",
    )
    .unwrap();
    let g = graph(&dir);
    let c = cycles(&g);
    fs::remove_dir_all(&dir).unwrap();
    assert_eq!(c, vec![vec!["a".to_string(), "c".to_string()]], "{g:?}");
    assert!(g["a"].contains_key("b"), "{g:?}");
    assert!(!g["c"].contains_key("b"), "{g:?}");
    assert!(!g.contains_key("b"), "{g:?}");
}
