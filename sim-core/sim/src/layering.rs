//! The workspace's layering, checked on its sources: inside every crate no import circle
//! between top-level modules or between sibling modules of a folder, and inside
//! `sim-physics` every reference points down its floors (`math`, `hydraulics`, `terrain`,
//! `contact`, `model`, `data`, `mbs`, `step`, `snapshot`, `load`). Between crates Cargo itself refuses
//! a cycle, and `cargo tree` shows what each crate links.
//!
//! A reference is a `crate::…` or `super::…` path in code (comments and string literals
//! left out), resolved to the longest module prefix. A module's `mod.rs` using its own
//! children, and a child using its parent, are not circles (that is how a folder module is
//! written); two siblings using each other are. The one exemption is named in
//! [`EXEMPT`]: a `#[doc(hidden)]` re-export kept for the old `sim_core::model::…` paths for
//! one release, which nothing in the library uses.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The floors of `sim-physics`, bottom up.
const PHYSICS_FLOORS: [&str; 11] = [
    "math",
    "hydraulics",
    "terrain",
    "contact",
    "model",
    "data",
    "mbs",
    "step",
    "snapshot",
    "load",
    "sim",
];

/// (file relative to the crate's `src`, the line's start): references allowed to point up.
const EXEMPT: [(&str, &str); 1] = [("model.rs", "pub use crate::load::")];

type Module = Vec<String>;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn module_of(src: &Path, file: &Path) -> Module {
    let rel = file.strip_prefix(src).unwrap_or(file).with_extension("");
    let mut m: Module = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if m.last().is_some_and(|l| l == "mod") {
        m.pop();
    }
    if m == ["lib"] || m == ["main"] {
        m.clear();
    }
    m
}

/// The code of a file: `//` comments and string literals blanked.
fn code_lines(text: &str) -> Vec<String> {
    text.lines()
        .map(|l| {
            if l.trim_start().starts_with("//") {
                return String::new();
            }
            let mut out = String::new();
            let mut in_str = false;
            let mut esc = false;
            let mut prev = ' ';
            for c in l.chars() {
                if in_str {
                    if esc {
                        esc = false;
                    } else if c == '\\' {
                        esc = true;
                    } else if c == '"' {
                        in_str = false;
                        out.push('"');
                    }
                    continue;
                }
                if c == '"' {
                    in_str = true;
                    out.push('"');
                    continue;
                }
                if c == '/' && prev == '/' {
                    out.pop();
                    break;
                }
                out.push(c);
                prev = c;
            }
            out
        })
        .collect()
}

/// Every `crate::a::b` / `super::…::x` path in a line, resolved against the file's module.
fn paths_in(line: &str, here: &Module) -> Vec<Module> {
    let mut out = Vec::new();
    let bytes: Vec<char> = line.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let rest: String = bytes[i..].iter().collect();
        let starts = (rest.starts_with("crate::") || rest.starts_with("super::"))
            && (i == 0 || !(bytes[i - 1].is_alphanumeric() || bytes[i - 1] == '_'));
        if !starts {
            i += 1;
            continue;
        }
        let ident_end = rest
            .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
            .unwrap_or(rest.len());
        let path = &rest[..ident_end];
        let mut parts = path.split("::").filter(|p| !p.is_empty());
        let mut base = Vec::new();
        let mut first = parts.next();
        if first == Some("crate") {
            first = parts.next();
        } else {
            base = here.clone();
            while first == Some("super") {
                base.pop();
                first = parts.next();
            }
        }
        if let Some(f) = first {
            base.push(f.to_owned());
        }
        base.extend(parts.map(str::to_owned));
        out.push(base);
        i += ident_end.max(1);
    }
    out
}

struct Report {
    upward: Vec<String>,
    circles: Vec<Vec<String>>,
}

fn analyse(src: &Path, floors: Option<&[&str]>) -> Report {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeSet<Module> = files.iter().map(|f| module_of(src, f)).collect();
    let mut edges: BTreeMap<Module, BTreeSet<Module>> = BTreeMap::new();
    let mut upward = Vec::new();
    for f in &files {
        let here = module_of(src, f);
        if here.is_empty() {
            continue;
        }
        let rel = f
            .strip_prefix(src)
            .unwrap_or(f)
            .to_string_lossy()
            .into_owned();
        let text = std::fs::read_to_string(f).unwrap_or_default();
        for line in code_lines(&text) {
            let exempt = EXEMPT
                .iter()
                .any(|(file, start)| rel == *file && line.trim_start().starts_with(start));
            for p in paths_in(&line, &here) {
                let Some(target) = (1..=p.len())
                    .rev()
                    .map(|k| p[..k].to_vec())
                    .find(|m| modules.contains(m))
                else {
                    continue;
                };
                if exempt {
                    continue;
                }
                if target[0] != here[0] {
                    edges
                        .entry(vec![here[0].clone()])
                        .or_default()
                        .insert(vec![target[0].clone()]);
                    if let Some(fl) = floors {
                        let pos = |m: &str| fl.iter().position(|x| *x == m);
                        if let (Some(a), Some(b)) = (pos(&here[0]), pos(&target[0]))
                            && b > a
                        {
                            upward.push(format!("{rel}: {}", target.join("::")));
                        }
                    }
                } else {
                    let i = here.iter().zip(&target).take_while(|(a, b)| a == b).count();
                    if i < here.len() && i < target.len() {
                        edges
                            .entry(here[..=i].to_vec())
                            .or_default()
                            .insert(target[..=i].to_vec());
                    }
                }
            }
        }
    }
    Report {
        upward,
        circles: strongly_connected(&edges),
    }
}

/// Tarjan's strongly connected components of more than one module.
fn strongly_connected(edges: &BTreeMap<Module, BTreeSet<Module>>) -> Vec<Vec<String>> {
    struct T<'a> {
        edges: &'a BTreeMap<Module, BTreeSet<Module>>,
        index: BTreeMap<Module, usize>,
        low: BTreeMap<Module, usize>,
        stack: Vec<Module>,
        next: usize,
        out: Vec<Vec<String>>,
    }
    fn visit(t: &mut T, v: &Module) {
        t.index.insert(v.clone(), t.next);
        t.low.insert(v.clone(), t.next);
        t.next += 1;
        t.stack.push(v.clone());
        let succ: Vec<Module> = t.edges.get(v).into_iter().flatten().cloned().collect();
        for w in succ {
            if !t.index.contains_key(&w) {
                visit(t, &w);
                let lw = t.low[&w];
                let lv = t.low.get_mut(v).expect("visited");
                *lv = (*lv).min(lw);
            } else if t.stack.contains(&w) {
                let iw = t.index[&w];
                let lv = t.low.get_mut(v).expect("visited");
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                let done = &w == v;
                comp.push(w.join("::"));
                if done {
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
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        next: 0,
        out: Vec::new(),
    };
    let nodes: Vec<Module> = edges.keys().cloned().collect();
    for v in nodes {
        if !t.index.contains_key(&v) {
            visit(&mut t, &v);
        }
    }
    t.out
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn physics_references_point_down_its_floors_and_no_crate_has_an_import_circle() {
    let root = workspace();
    let crates = [
        ("sim-core/physics/src", Some(&PHYSICS_FLOORS[..])),
        ("sim-core/ipc/src", None),
        ("sim-core/session/src", None),
        ("sim-core/sim/src", None),
        ("io-bridge/src", None),
        ("viewer/src", None),
        ("benches/src", None),
    ];
    let mut problems = Vec::new();
    for (dir, floors) in crates {
        let src = root.join(dir);
        assert!(src.is_dir(), "{} is not a folder", src.display());
        let r = analyse(&src, floors);
        println!(
            "{dir}: {} upward references, {} import circles",
            r.upward.len(),
            r.circles.len()
        );
        for u in r.upward {
            problems.push(format!("{dir}: upward reference {u}"));
        }
        for c in r.circles {
            problems.push(format!("{dir}: import circle {}", c.join(" <-> ")));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_checker_finds_a_circle_and_an_upward_reference() {
    let dir = std::env::temp_dir().join(format!("layering_{}", std::process::id()));
    let src = dir.join("src");
    std::fs::create_dir_all(src.join("step")).expect("temp dir");
    std::fs::write(src.join("lib.rs"), "pub mod math;\npub mod step;\n").expect("write");
    std::fs::write(src.join("math.rs"), "use crate::step::Thing; // up\n").expect("write");
    std::fs::write(src.join("step/mod.rs"), "mod a;\nmod b;\n").expect("write");
    std::fs::write(src.join("step/a.rs"), "use super::b::x;\n").expect("write");
    std::fs::write(
        src.join("step/b.rs"),
        "use super::a::y;\n// use crate::math;\nlet s = \"crate::math\";\n",
    )
    .expect("write");
    let r = analyse(&src, Some(&["math", "step"]));
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(r.upward, vec!["math.rs: step".to_owned()]);
    // The comment and the string in b.rs are not references: no math <-> step circle.
    assert_eq!(
        r.circles,
        vec![vec!["step::a".to_owned(), "step::b".to_owned()]]
    );
}
