//! Holds the code to ARCHITECTURE.md: the imports between the workspace's
//! source files run the way its `layers` block says, no files import each
//! other in a circle, and no source file outgrows the stated length.
//!
//! The rules live in ARCHITECTURE.md alone (one text for each rule); this
//! test reads them from there. It reads the code as text: `use` trees and
//! `crate::`/`super::`/`self::` paths, resolved to the file that defines the
//! module they name, through `pub use` re-exports, so that an import of
//! `crate::Plan` counts as one of the file where `Plan` is defined. A child
//! module may use its parent's (and ancestors') items: those are no arrows,
//! so a parent and its children sharing the parent's state make no circle,
//! while a circle that leaves the family (a parent that imports its child,
//! which imports a file that imports the parent) is still one.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// The workspace's library crates: the name other crates import them by, and their source folder.
const CRATES: [(&str, &str); 5] = [
    ("rmuq", "src"),
    ("rmuq_proto", "proto/src"),
    ("rmuq_server", "server/src"),
    ("rmuq_client", "client/src"),
    ("rmuq_python", "python/src"),
];

/// Where source files live whose length ARCHITECTURE.md bounds.
const SOURCE_FOLDERS: [&str; 14] = [
    "src",
    "tests",
    "benches",
    "proto/src",
    "proto/tests",
    "server/src",
    "server/tests",
    "server/benches",
    "server/assets",
    "client/src",
    "client/tests",
    "python/src",
    "python/rmuq",
    "python/tests",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn architecture() -> String {
    std::fs::read_to_string(root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md at the workspace's top")
}

#[test]
fn no_files_import_each_other_in_a_circle() {
    let mut circles = Vec::new();
    for (name, folder) in CRATES {
        let krate = Crate::read(&root().join(folder));
        for circle in krate.circles() {
            circles.push(format!("{name}: {}", krate.describe(&circle)));
        }
    }
    assert!(circles.is_empty(), "import circles (file -> file: names):\n{}", circles.join("\n"));
}

#[test]
fn imports_run_the_way_architecture_md_says() {
    let layers = Layers::parse(&architecture());
    let mut wrong = Vec::new();
    for (name, folder) in CRATES {
        let Some(order) = layers.0.get(name) else {
            wrong.push(format!("ARCHITECTURE.md's layers block has no line for the crate {name}"));
            continue;
        };
        let krate = Crate::read(&root().join(folder));
        for file in krate.files.values() {
            if !file.module.is_empty() && order.layer(&file.module).is_none() {
                wrong.push(format!("{}: module `{}` is in no layer of {name}", file.path, file.module.join("::")));
            }
        }
        for ((from, to), names) in &krate.arrows {
            let (a, b) = (&krate.files[from], &krate.files[to]);
            if a.module.is_empty() || b.module.is_empty() {
                continue;
            }
            if let (Some(la), Some(lb)) = (order.layer(&a.module), order.layer(&b.module))
                && la > lb
            {
                let names = names.iter().cloned().collect::<Vec<_>>().join(", ");
                wrong.push(format!(
                    "{} imports {} ({names}): a lower layer may not import a higher one",
                    a.path, b.path
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "imports against ARCHITECTURE.md:\n{}", wrong.join("\n"));
}

#[test]
fn no_source_file_is_longer_than_architecture_md_allows() {
    let text = architecture();
    let limit: usize = text
        .lines()
        .find_map(|l| l.strip_prefix("- longest source file: ")?.split_whitespace().next()?.parse().ok())
        .expect("ARCHITECTURE.md states `- longest source file: N lines`");
    let mut long = Vec::new();
    for folder in SOURCE_FOLDERS {
        for path in source_files(&root().join(folder), &["rs", "py", "js"]) {
            let lines = std::fs::read_to_string(&path).unwrap().lines().count();
            if lines > limit && !path.components().any(|c| c.as_os_str() == "vendor") {
                long.push(format!("{}: {lines} lines", relative(&path)));
            }
        }
    }
    assert!(long.is_empty(), "files longer than {limit} lines:\n{}", long.join("\n"));
}

/// The checker's own reading of the code, on a small crate written here.
#[test]
fn the_checker_sees_a_circle_through_a_re_export_and_passes_parent_and_child() {
    let dir = tempfile::tempdir().unwrap();
    let write = |p: &str, s: &str| {
        let path = dir.path().join(p);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, s).unwrap();
    };
    write("lib.rs", "pub mod a;\npub mod b;\npub mod c;\npub use a::Thing;\n");
    write("a/mod.rs", "mod inner;\nuse inner::Detail; // a parent and its child\npub struct Thing;\n");
    write("a/inner.rs", "use super::Thing;\nuse crate::b::{self, Other as O};\npub struct Detail;\n");
    write(
        "b.rs",
        "/* use crate::c; */ pub struct Other;\nfn f() -> crate::Thing { let _ = \"crate::c\"; crate::Thing }\n",
    );
    write("c.rs", "use crate::b::*;\n");
    write("d/mod.rs", "mod e;\npub use e::E;\npub struct D;\nmod tests { use super::*; }\n");
    write("d/e.rs", "use super::D;\npub struct E(pub D);\n#[cfg(test)]\nmod tests { use crate::a::Thing; }\n");
    let krate = Crate::read(dir.path());
    let circles: Vec<_> = krate.circles().iter().map(|c| krate.describe(c)).collect();
    assert_eq!(circles.len(), 1, "{circles:?}");
    assert!(circles[0].starts_with("3 files"), "{circles:?}");
    assert!(circles[0].contains("a/mod.rs -> a/inner.rs: Detail"), "{circles:?}");
    assert!(circles[0].contains("a/inner.rs -> b.rs: Other, b"), "{circles:?}");
    assert!(circles[0].contains("b.rs -> a/mod.rs: Thing"), "{circles:?}");
    assert!(!circles[0].contains("c.rs"), "commented and quoted paths are no imports: {circles:?}");
    assert!(!circles[0].contains("d/"), "a parent and its child sharing the parent's items: {circles:?}");
}

/// One crate's files, keyed by their module path, and what each imports.
struct Crate {
    files: BTreeMap<Vec<String>, File>,
    /// Every module path, inline modules included, to the module path of its file.
    modules: HashMap<Vec<String>, Vec<String>>,
    /// What each file imports from another, found once when the crate is read.
    arrows: Arrows,
}

/// (importing file, imported file) -> the names taken.
type Arrows = BTreeMap<(Vec<String>, Vec<String>), BTreeSet<String>>;

struct File {
    path: String,
    module: Vec<String>,
    code: Code,
}

impl Crate {
    fn read(folder: &Path) -> Crate {
        let mut files = BTreeMap::new();
        let mut modules = HashMap::new();
        for path in source_files(folder, &["rs"]) {
            let rel = path.strip_prefix(folder).unwrap();
            let Some(module) = module_of(rel) else { continue };
            let code = Code::read(&std::fs::read_to_string(&path).unwrap());
            for inline in &code.inline_modules {
                let mut full = module.clone();
                full.extend(inline.iter().cloned());
                modules.insert(full, module.clone());
            }
            modules.insert(module.clone(), module.clone());
            let path = if path.starts_with(root()) { relative(&path) } else { relative_to(&path, folder) };
            files.insert(module.clone(), File { path, module, code });
        }
        let tests: Vec<Vec<String>> = (files.values())
            .flat_map(|f: &File| f.code.test_modules.iter().map(|t| f.module.iter().chain(t).cloned().collect()))
            .collect();
        for test in tests {
            files.retain(|module, _| !module.starts_with(&test));
            modules.retain(|module, _| !module.starts_with(&test));
        }
        let mut krate = Crate { files, modules, arrows: BTreeMap::new() };
        krate.arrows = krate.find_arrows();
        krate
    }

    /// Arrows between files, with the names taken, leaving out those to a
    /// module's own ancestors (a child using its parent's items).
    fn find_arrows(&self) -> Arrows {
        let mut arrows: BTreeMap<_, BTreeSet<String>> = BTreeMap::new();
        for file in self.files.values() {
            for (scope, path) in &file.code.paths {
                let Some(absolute) = self.absolute(&file.module, scope, path) else { continue };
                let Some((to, name)) = self.resolve(&absolute, 0) else { continue };
                if file.module.starts_with(&to) {
                    continue;
                }
                arrows.entry((file.module.clone(), to)).or_default().insert(name);
            }
        }
        arrows
    }

    /// A path as the file wrote it, made absolute within the crate; None for another crate's.
    fn absolute(&self, file: &[String], scope: &[String], path: &[String]) -> Option<Vec<String>> {
        let mut here: Vec<String> = file.iter().chain(scope).cloned().collect();
        let mut rest = path;
        match rest.first().map(String::as_str)? {
            "crate" => {
                here.clear();
                rest = &rest[1..];
            }
            "self" => rest = &rest[1..],
            "super" => {
                while rest.first().map(String::as_str) == Some("super") {
                    here.pop()?;
                    rest = &rest[1..];
                }
            }
            first => {
                // An edition-2018 path starts at a module in scope, or names another crate.
                let mut child = here.clone();
                child.push(first.to_string());
                if !self.modules.contains_key(&child) {
                    return None;
                }
            }
        }
        here.extend(rest.iter().cloned());
        Some(here)
    }

    /// The file that defines what an absolute path names, following `pub use`.
    fn resolve(&self, path: &[String], depth: usize) -> Option<(Vec<String>, String)> {
        let mut module = Vec::new();
        let mut at = 0;
        while at < path.len() {
            let mut next = module.clone();
            next.push(path[at].clone());
            if !self.modules.contains_key(&next) {
                break;
            }
            module = next;
            at += 1;
        }
        let file = self.modules.get(&module)?.clone();
        let name = path.get(at).or(path.last()).cloned().unwrap_or_default();
        if let Some(item) = path.get(at)
            && depth < 8
            && let Some(target) = self.files[&file].code.reexports.get(&(module[file.len()..].to_vec(), item.clone()))
        {
            let Some(mut absolute) = self.absolute(&module, &[], target) else {
                return Some((file, name));
            };
            absolute.extend(path[at + 1..].iter().cloned());
            return self.resolve(&absolute, depth + 1).map(|(f, _)| (f, name));
        }
        Some((file, name))
    }

    /// Groups of two or more files that reach each other (Tarjan's strongly connected components).
    fn circles(&self) -> Vec<Vec<Vec<String>>> {
        let arrows = &self.arrows;
        let mut next: BTreeMap<&Vec<String>, Vec<&Vec<String>>> = BTreeMap::new();
        for (from, to) in arrows.keys() {
            next.entry(from).or_default().push(to);
        }
        let mut tarjan = Tarjan {
            next: &next,
            index: HashMap::new(),
            low: HashMap::new(),
            stack: vec![],
            on: BTreeSet::new(),
            out: vec![],
        };
        for module in self.files.keys() {
            if !tarjan.index.contains_key(module) {
                tarjan.visit(module);
            }
        }
        tarjan.out.into_iter().filter(|c| c.len() > 1).map(|c| c.into_iter().cloned().collect()).collect()
    }

    fn describe(&self, circle: &[Vec<String>]) -> String {
        let arrows = &self.arrows;
        let inside: BTreeSet<_> = circle.iter().collect();
        let mut out = vec![format!("{} files", circle.len())];
        for ((from, to), names) in arrows {
            if inside.contains(from) && inside.contains(to) {
                let names: Vec<_> = names.iter().cloned().collect();
                out.push(format!("{} -> {}: {}", self.short(from), self.short(to), names.join(", ")));
            }
        }
        out.join("; ")
    }

    fn short(&self, module: &Vec<String>) -> String {
        let path = &self.files[module].path;
        CRATES.iter().find_map(|(_, f)| path.strip_prefix(&format!("{f}/"))).unwrap_or(path).to_string()
    }
}

struct Tarjan<'a> {
    next: &'a BTreeMap<&'a Vec<String>, Vec<&'a Vec<String>>>,
    index: HashMap<&'a Vec<String>, usize>,
    low: HashMap<&'a Vec<String>, usize>,
    stack: Vec<&'a Vec<String>>,
    on: BTreeSet<&'a Vec<String>>,
    out: Vec<Vec<&'a Vec<String>>>,
}

impl<'a> Tarjan<'a> {
    fn visit(&mut self, v: &'a Vec<String>) {
        let n = self.index.len();
        self.index.insert(v, n);
        self.low.insert(v, n);
        self.stack.push(v);
        self.on.insert(v);
        for &w in self.next.get(v).map(Vec::as_slice).unwrap_or(&[]) {
            if !self.index.contains_key(w) {
                self.visit(w);
                let low = self.low[v].min(self.low[w]);
                self.low.insert(v, low);
            } else if self.on.contains(w) {
                let low = self.low[v].min(self.index[w]);
                self.low.insert(v, low);
            }
        }
        if self.low[v] == self.index[v] {
            let mut group = Vec::new();
            while let Some(w) = self.stack.pop() {
                self.on.remove(w);
                group.push(w);
                if w == v {
                    break;
                }
            }
            self.out.push(group);
        }
    }
}

/// What one file says about modules: the paths it names (with the inline
/// module they stand in), its inline modules, and its `pub use` re-exports.
#[derive(Default)]
struct Code {
    paths: Vec<(Vec<String>, Vec<String>)>,
    inline_modules: Vec<Vec<String>>,
    /// Modules in files of their own declared `#[cfg(test)] mod name;`.
    test_modules: Vec<Vec<String>>,
    /// (inline module, name) -> the path it re-exports.
    reexports: HashMap<(Vec<String>, String), Vec<String>>,
}

impl Code {
    fn read(text: &str) -> Code {
        let tokens = tokens(&strip(text));
        let mut code = Code::default();
        // Inline modules open at a brace depth and close when it falls back.
        let mut scope: Vec<(String, usize)> = Vec::new();
        let mut depth = 0;
        let mut i = 0;
        while i < tokens.len() {
            let here: Vec<String> = scope.iter().map(|(m, _)| m.clone()).collect();
            match tokens[i].as_str() {
                "{" => depth += 1,
                "}" => {
                    depth -= 1;
                    if scope.last().is_some_and(|(_, d)| *d == depth) {
                        scope.pop();
                    }
                }
                "mod" if tokens.get(i + 2).map(String::as_str) == Some("{") => {
                    let name = tokens[i + 1].clone();
                    let mut inner = here.clone();
                    inner.push(name.clone());
                    code.inline_modules.push(inner);
                    scope.push((name, depth));
                }
                "use" => {
                    let public =
                        i > 0 && tokens[i - 1] == "pub" || i > 3 && tokens[i - 1] == ")" && tokens[i - 4] == "pub";
                    let end = (i..tokens.len()).find(|&j| tokens[j] == ";").unwrap_or(tokens.len());
                    for (path, alias) in use_tree(&tokens[i + 1..end], &[]) {
                        if public && let Some(alias) = alias.or_else(|| path.last().cloned()) {
                            code.reexports.insert((here.clone(), alias), path.clone());
                        }
                        code.paths.push((here.clone(), path));
                    }
                    i = end;
                }
                "#" if tokens[i..].iter().zip(CFG_TEST_MOD).filter(|(t, c)| t == c).count() == CFG_TEST_MOD.len() => {
                    // Unit tests stand above the code they test: their imports are no arrows.
                    let open = i + CFG_TEST_MOD.len() + 1;
                    if tokens.get(open).map(String::as_str) == Some("{") {
                        i = matching(&tokens, open);
                    } else if let Some(name) = tokens.get(open - 1) {
                        let mut child = here.clone();
                        child.push(name.clone());
                        code.test_modules.push(child);
                    }
                }
                first if is_name(first) && (i == 0 || tokens[i - 1] != "::") => {
                    // A path: `crate::a::B`, `super::x`, or `child::Item` (kept where
                    // `child` turns out to be a module in scope).
                    let mut path = vec![tokens[i].clone()];
                    let mut j = i + 1;
                    while tokens.get(j).map(String::as_str) == Some("::")
                        && tokens.get(j + 1).is_some_and(|t| is_name(t))
                    {
                        path.push(tokens[j + 1].clone());
                        j += 2;
                    }
                    if path.len() > 1 {
                        code.paths.push((here.clone(), path));
                    }
                    i = j - 1;
                }
                _ => {}
            }
            i += 1;
        }
        code
    }
}

/// `#[cfg(test)] mod`: what opens a file's unit tests.
const CFG_TEST_MOD: [&str; 8] = ["#", "[", "cfg", "(", "test", ")", "]", "mod"];

/// The paths of a `use` tree (`a::{b, c::*, d as e}`), each with its alias.
fn use_tree(tokens: &[String], prefix: &[String]) -> Vec<(Vec<String>, Option<String>)> {
    let mut out = Vec::new();
    let mut path = prefix.to_vec();
    let mut i = 0;
    while i < tokens.len() {
        match tokens[i].as_str() {
            "::" => {}
            "{" => {
                let close = matching(tokens, i);
                for item in split_top(&tokens[i + 1..close]) {
                    out.extend(use_tree(item, &path));
                }
                return out;
            }
            "*" => break,
            "as" => {
                let alias = tokens.get(i + 1).cloned();
                out.push((path, alias));
                return out;
            }
            // `a::{self, b}`: `self` is the prefix itself.
            "self" if !path.is_empty() => {}
            name if is_name(name) => path.push(name.to_string()),
            _ => {}
        }
        i += 1;
    }
    if !path.is_empty() {
        out.push((path, None));
    }
    out
}

fn matching(tokens: &[String], open: usize) -> usize {
    let mut depth = 0;
    for (j, t) in tokens.iter().enumerate().skip(open) {
        match t.as_str() {
            "{" => depth += 1,
            "}" => {
                depth -= 1;
                if depth == 0 {
                    return j;
                }
            }
            _ => {}
        }
    }
    tokens.len()
}

fn split_top(tokens: &[String]) -> Vec<&[String]> {
    let (mut parts, mut start, mut depth) = (Vec::new(), 0, 0);
    for (j, t) in tokens.iter().enumerate() {
        match t.as_str() {
            "{" => depth += 1,
            "}" => depth -= 1,
            "," if depth == 0 => {
                parts.push(&tokens[start..j]);
                start = j + 1;
            }
            _ => {}
        }
    }
    parts.push(&tokens[start..]);
    parts.into_iter().filter(|p| !p.is_empty()).collect()
}

fn is_name(t: &str) -> bool {
    t.chars().next().is_some_and(|c| c.is_alphabetic() || c == '_')
        && t.chars().all(|c| c.is_alphanumeric() || c == '_')
}

/// Names, `::` and single punctuation.
fn tokens(code: &str) -> Vec<String> {
    let chars: Vec<char> = code.chars().collect();
    let (mut out, mut i) = (Vec::new(), 0);
    while i < chars.len() {
        let c = chars[i];
        if c.is_alphanumeric() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push(chars[start..i].iter().collect());
            continue;
        }
        if c == ':' && chars.get(i + 1) == Some(&':') {
            out.push("::".into());
            i += 2;
            continue;
        }
        if !c.is_whitespace() {
            out.push(c.to_string());
        }
        i += 1;
    }
    out
}

/// The code without comments, string and character literals (each becomes a space).
fn strip(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let (mut out, mut i) = (String::with_capacity(text.len()), 0);
    while i < c.len() {
        if c[i] == '/' && peek(&c, i + 1) == '/' {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if c[i] == '/' && peek(&c, i + 1) == '*' {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && peek(&c, i + 1) == '*' {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && peek(&c, i + 1) == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if c[i] == 'r'
            && (peek(&c, i + 1) == '"' || peek(&c, i + 1) == '#')
            && (i == 0 || !c[i - 1].is_alphanumeric())
        {
            let hashes = (1..).take_while(|&k| peek(&c, i + k) == '#').count();
            if peek(&c, i + 1 + hashes) != '"' {
                out.push(c[i]);
                i += 1;
                continue;
            }
            i += 2 + hashes;
            while i < c.len() && !(c[i] == '"' && (1..=hashes).all(|k| peek(&c, i + k) == '#')) {
                i += 1;
            }
            i += 1 + hashes;
        } else if c[i] == '"' {
            i += 1;
            while i < c.len() && c[i] != '"' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
        } else if c[i] == '\'' && (peek(&c, i + 1) == '\\' || peek(&c, i + 2) == '\'') {
            i += 1;
            while i < c.len() && c[i] != '\'' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
        } else {
            out.push(c[i]);
            i += 1;
            continue;
        }
        out.push(' ');
    }
    out
}

fn peek(c: &[char], i: usize) -> char {
    c.get(i).copied().unwrap_or('\0')
}

/// A file's module path within its crate: `a/b.rs` and `a/b/mod.rs` are `a::b`; the crate's root is empty.
fn module_of(rel: &Path) -> Option<Vec<String>> {
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let file = parts.pop()?.strip_suffix(".rs")?.to_string();
    if parts.is_empty() && file == "main" {
        return None; // a binary: its own crate, importing the library by name
    }
    if parts.first().is_some_and(|p| p == "bin") {
        return None;
    }
    if !(parts.is_empty() && file == "lib" || file == "mod") {
        parts.push(file);
    }
    Some(parts)
}

fn source_files(folder: &Path, extensions: &[&str]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(folder) else { return out };
    let mut entries: Vec<_> = entries.map(|e| e.unwrap().path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            out.extend(source_files(&path, extensions));
        } else if path.extension().is_some_and(|e| extensions.iter().any(|x| e == *x)) {
            out.push(path);
        }
    }
    out
}

fn relative(path: &Path) -> String {
    relative_to(path, &root())
}

fn relative_to(path: &Path, folder: &Path) -> String {
    path.strip_prefix(folder).unwrap_or(path).to_string_lossy().into_owned()
}

/// ARCHITECTURE.md's `layers` block: per crate, its module prefixes from the
/// top layer down, `>` between layers and spaces within one.
struct Layers(HashMap<String, Order>);

struct Order(Vec<Vec<Vec<String>>>);

impl Layers {
    fn parse(text: &str) -> Layers {
        let block = text.split("```layers\n").nth(1).and_then(|b| b.split("```").next());
        let block = block.expect("ARCHITECTURE.md has a ```layers block");
        let mut lines: Vec<String> = Vec::new();
        for line in block.lines().map(|l| l.split('#').next().unwrap()) {
            if line.starts_with(char::is_whitespace) && !lines.is_empty() {
                lines.last_mut().unwrap().push_str(line);
            } else if !line.trim().is_empty() {
                lines.push(line.to_string());
            }
        }
        let mut crates = HashMap::new();
        for line in lines {
            let (name, order) = line.split_once(':').expect("a layers line reads `crate: a b > c > d`");
            let layers = order
                .split('>')
                .map(|layer| layer.split_whitespace().map(|m| m.split('/').map(String::from).collect()).collect())
                .collect();
            crates.insert(name.trim().to_string(), Order(layers));
        }
        Layers(crates)
    }
}

impl Order {
    /// The layer of a module, by its longest listed prefix: 0 is the top.
    fn layer(&self, module: &[String]) -> Option<usize> {
        let mut best: Option<(usize, usize)> = None;
        for (layer, prefixes) in self.0.iter().enumerate() {
            for prefix in prefixes {
                if module.starts_with(prefix) && best.is_none_or(|(len, _)| prefix.len() > len) {
                    best = Some((prefix.len(), layer));
                }
            }
        }
        best.map(|(_, layer)| layer)
    }
}
