//! The layers of ARCHITECTURE.md, enforced: every `use crate::…` (and every inline
//! `crate::`, `super::` or `self::` path) of every file in `engine/src` and `game/src` is an
//! arrow from its file to the file that defines the name, and the arrows must point down the
//! layer table below, form no cycle between files, and never join `render` and `reference`.
//!
//! A `pub use` is a folder's face, not a dependency: an import through it counts as an import
//! of the file that defines the name. Test code (`#[cfg(test)]` items) is left out.

#[path = "support/scratch.rs"]
mod scratch;

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// The engine's layers, bottom first: a file may import its own layer (without a cycle) and
/// the layers below it. A module path matches the longest prefix listed.
const ENGINE_LAYERS: &[&[&str]] = &[
    &["error", "limits", "colour", "random", "palette"],
    &["lighting"],
    &["scene"],
    &["systems"],
    // The draw list's consumers' shared ground: pure, below both of them.
    &[
        "render::formats",
        "render::request",
        "render::gpu_types",
        "render::shaders",
    ],
    &[
        "render::extract",
        "render::mirror",
        "render::probes",
        "render::stats",
    ],
    &[
        "render::context",
        "render::targets",
        "render::mesh_cache",
        "render::bindings",
        "render::shadow_maps",
        "render::pipelines",
        "render::timestamps",
    ],
    &["render::passes"],
    &["render::recipe"],
    &["render", "render::calibrate"],
    &["reference"],
    &["metrics", "inspect"],
    &["assets"],
    &["scenes"],
    &["snapshot"],
    &[""],
];

/// The viewer, the bench and the CLI sit on the engine; within the game crate, the same rule.
const GAME_LAYERS: &[&[&str]] = &[
    &["args", "setup", "shard"],
    &["bench"],
    &["viewer"],
    &["demo"],
    &["gif"],
    &["snapshot"],
    &[""],
];

#[test]
fn the_engine_imports_point_down_its_layers_without_cycles() {
    let graph = Graph::of(&crate_root("engine"));
    let mut problems = graph.problems(ENGINE_LAYERS);
    for (from, to) in graph.edges() {
        let side = |m: &str| {
            if m == "render" || m.starts_with("render::") {
                Some("render")
            } else if m == "reference" || m.starts_with("reference::") {
                Some("reference")
            } else {
                None
            }
        };
        if let (Some(a), Some(b)) = (side(from), side(to))
            && a != b
        {
            problems.push(format!(
                "{} imports {}: render/ and reference/ import nothing of each other",
                graph.file(from),
                graph.file(to)
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_game_imports_point_down_its_layers_without_cycles() {
    let graph = Graph::of(&crate_root("game"));
    let problems = graph.problems(GAME_LAYERS);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The checker itself: a cycle between two files, an upward arrow and a `pub use` facade are
/// told apart (so the tests above can fail).
#[test]
fn the_checker_finds_cycles_and_upward_arrows() {
    let dir = scratch::test_dir().join("crate");
    let write = |path: &str, text: &str| {
        let path = dir.join(path);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    };
    write("lib.rs", "pub mod a;\npub mod b;\npub use a::A;\n");
    write(
        "a/mod.rs",
        "mod inner;\npub use inner::A;\n// use crate::b::B; in a comment\nconst S: &str = \"crate::b::B\";\n",
    );
    write(
        "a/inner.rs",
        "use crate::b::{B, self as bee};\npub struct A;\n",
    );
    write(
        "b.rs",
        "pub struct B;\nfn f() { let _ = crate::a::A; }\n#[cfg(test)]\nmod tests { use crate::b::*; }\n",
    );
    let graph = Graph::of(&dir);
    let edges: BTreeSet<_> = graph.edges().map(|(a, b)| format!("{a} -> {b}")).collect();
    // Through the face `a` to the file that defines `A`; nothing from comments or strings.
    assert_eq!(
        edges,
        BTreeSet::from(["a::inner -> b".to_string(), "b -> a::inner".to_string()])
    );
    let problems = graph.problems(&[&["a"], &["b"], &[""]]);
    assert!(
        problems
            .iter()
            .any(|p| p.contains("cycle: a/inner.rs -> b.rs, b.rs -> a/inner.rs")),
        "{problems:?}"
    );
    assert!(
        problems
            .iter()
            .any(|p| p.contains("a/inner.rs imports b.rs, a layer above")),
        "{problems:?}"
    );
    write("a/inner.rs", "pub struct A;\n");
    assert!(
        Graph::of(&dir)
            .problems(&[&["a"], &["b"], &[""]])
            .is_empty()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

fn crate_root(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(name)
        .join("src")
}

/// The files of one crate and the arrows between them.
struct Graph {
    root: PathBuf,
    /// Module path ("" for the crate root) → its file, relative to the root.
    files: BTreeMap<String, PathBuf>,
    /// Module path → the modules it imports from.
    edges: BTreeMap<String, BTreeSet<String>>,
}

/// One file, read: its imports and its faces (`pub use`).
#[derive(Default)]
struct Parsed {
    /// Absolute paths this file refers to, with the segments spelt out.
    uses: Vec<Vec<String>>,
    /// Name → absolute path of what a `pub use` makes visible here.
    reexports: HashMap<String, Vec<String>>,
    /// The modules a `pub use …::*` makes visible here.
    globs: Vec<Vec<String>>,
    /// The names this file defines (structs, functions, constants, …).
    defines: BTreeSet<String>,
}

impl Graph {
    fn of(root: &Path) -> Self {
        let mut files = BTreeMap::new();
        collect(root, root, &mut files);
        let parsed: BTreeMap<String, Parsed> = files
            .iter()
            .map(|(module, file)| {
                let text = std::fs::read_to_string(root.join(file)).unwrap();
                let is_mod_rs = file
                    .file_name()
                    .is_some_and(|n| n == "mod.rs" || n == "lib.rs" || n == "main.rs");
                let parsed = parse(&strip(&text), module, is_mod_rs, &files);
                (module.clone(), parsed)
            })
            .collect();
        let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (module, p) in &parsed {
            let out = edges.entry(module.clone()).or_default();
            for path in &p.uses {
                if let Some(target) = resolve(path, &files, &parsed, 0)
                    && target != *module
                {
                    out.insert(target);
                }
            }
        }
        Self {
            root: root.to_path_buf(),
            files,
            edges,
        }
    }

    fn file(&self, module: &str) -> String {
        self.files[module].display().to_string()
    }

    fn edges(&self) -> impl Iterator<Item = (&str, &str)> {
        self.edges
            .iter()
            .flat_map(|(a, bs)| bs.iter().map(move |b| (a.as_str(), b.as_str())))
    }

    /// Cycles, upward arrows and modules missing from `layers`, as sentences naming files.
    fn problems(&self, layers: &[&[&str]]) -> Vec<String> {
        let layer_of = |module: &str| -> Option<usize> {
            let mut best: Option<(usize, usize)> = None;
            for (i, layer) in layers.iter().enumerate() {
                for prefix in *layer {
                    let matches = prefix.is_empty()
                        || module == *prefix
                        || module.starts_with(&format!("{prefix}::"));
                    if matches && best.is_none_or(|(len, _)| prefix.len() >= len) {
                        best = Some((prefix.len(), i));
                    }
                }
            }
            best.map(|(_, i)| i)
        };
        let mut problems = Vec::new();
        for module in self.files.keys() {
            if layer_of(module).is_none() {
                problems.push(format!("{} is in no layer", self.file(module)));
            }
        }
        for (from, to) in self.edges() {
            if let (Some(a), Some(b)) = (layer_of(from), layer_of(to))
                && b > a
            {
                problems.push(format!(
                    "{} imports {}, a layer above",
                    self.file(from),
                    self.file(to)
                ));
            }
        }
        for cycle in self.cycles() {
            let arrows: Vec<_> = self
                .edges()
                .filter(|(a, b)| cycle.iter().any(|m| m == a) && cycle.iter().any(|m| m == b))
                .map(|(a, b)| format!("{} -> {}", self.file(a), self.file(b)))
                .collect();
            problems.push(format!("an import cycle: {}", arrows.join(", ")));
        }
        problems.iter_mut().for_each(|p| {
            *p = p.replace(&format!("{}/", self.root.display()), "");
        });
        problems
    }

    /// Strongly connected sets of more than one file (Tarjan's algorithm).
    fn cycles(&self) -> Vec<Vec<String>> {
        struct State<'g> {
            graph: &'g Graph,
            index: HashMap<&'g str, usize>,
            low: HashMap<&'g str, usize>,
            stack: Vec<&'g str>,
            on_stack: BTreeSet<&'g str>,
            out: Vec<Vec<String>>,
        }
        fn visit<'g>(s: &mut State<'g>, v: &'g str) {
            let n = s.index.len();
            s.index.insert(v, n);
            s.low.insert(v, n);
            s.stack.push(v);
            s.on_stack.insert(v);
            for w in s.graph.edges.get(v).into_iter().flatten() {
                let w = w.as_str();
                if !s.index.contains_key(w) {
                    visit(s, w);
                    let low = s.low[v].min(s.low[w]);
                    s.low.insert(v, low);
                } else if s.on_stack.contains(w) {
                    let low = s.low[v].min(s.index[w]);
                    s.low.insert(v, low);
                }
            }
            if s.low[v] == s.index[v] {
                let mut set = Vec::new();
                while let Some(w) = s.stack.pop() {
                    s.on_stack.remove(w);
                    set.push(w.to_string());
                    if w == v {
                        break;
                    }
                }
                if set.len() > 1 {
                    set.sort();
                    s.out.push(set);
                }
            }
        }
        let mut state = State {
            graph: self,
            index: HashMap::new(),
            low: HashMap::new(),
            stack: Vec::new(),
            on_stack: BTreeSet::new(),
            out: Vec::new(),
        };
        for v in self.files.keys() {
            if !state.index.contains_key(v.as_str()) {
                visit(&mut state, v);
            }
        }
        state.out
    }
}

/// Every `.rs` file under `dir`, by module path.
fn collect(root: &Path, dir: &Path, out: &mut BTreeMap<String, PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            collect(root, &path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let relative = path.strip_prefix(root).unwrap().to_path_buf();
            let mut segments: Vec<String> = relative
                .with_extension("")
                .iter()
                .map(|s| s.to_string_lossy().into_owned())
                .collect();
            if matches!(
                segments.last().map(String::as_str),
                Some("mod" | "lib" | "main")
            ) {
                segments.pop();
            }
            out.insert(segments.join("::"), relative);
        }
    }
}

/// The file's text with comments, string and char literals blanked, and `#[cfg(test)]` items
/// removed.
fn strip(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < chars.len() {
                if chars[i] == '/' && chars.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if chars[i] == '*' && chars.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            out.push(' ');
        } else if c == 'r' && (next == Some('#') || next == Some('"')) && !ident_before(&chars, i) {
            // A raw string: r"…" or r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while chars.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if chars.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            j += 1;
            'raw: while j < chars.len() {
                if chars[j] == '"' && (0..hashes).all(|k| chars.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break 'raw;
                }
                j += 1;
            }
            out.push_str("\"\"");
            i = j;
        } else if c == '"' {
            i += 1;
            while i < chars.len() && chars[i] != '"' {
                i += if chars[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if c == '\'' {
            // A char literal ('x', '\n', '\u{..}') or a lifetime ('a).
            if next == Some('\\') {
                i += 2;
                while i < chars.len() && chars[i] != '\'' {
                    i += 1;
                }
                i += 1;
                out.push_str("' '");
            } else if chars.get(i + 2) == Some(&'\'') {
                i += 3;
                out.push_str("' '");
            } else {
                out.push(c);
                i += 1;
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    remove_test_items(&out)
}

fn ident_before(chars: &[char], i: usize) -> bool {
    i > 0 && (chars[i - 1].is_alphanumeric() || chars[i - 1] == '_')
}

/// The text without the items that follow `#[cfg(test)]`: up to the first `;` or the end of
/// the first `{…}` block at the item's own depth.
fn remove_test_items(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        let item = &rest[at + "#[cfg(test)]".len()..];
        let mut depth = 0usize;
        let mut end = item.len();
        for (k, c) in item.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth = depth.saturating_sub(1);
                    if depth == 0 {
                        end = k + 1;
                        break;
                    }
                }
                ';' if depth == 0 => {
                    end = k + 1;
                    break;
                }
                _ => {}
            }
        }
        rest = &item[end..];
    }
    out.push_str(rest);
    out
}

/// The imports and faces of one stripped file, as absolute paths.
fn parse(text: &str, module: &str, is_mod_rs: bool, files: &BTreeMap<String, PathBuf>) -> Parsed {
    let own: Vec<String> = if module.is_empty() {
        Vec::new()
    } else {
        module.split("::").map(str::to_string).collect()
    };
    // `super` of a/b.rs is `a`; of a/mod.rs it is a's parent.
    let parent: Vec<String> = if is_mod_rs || own.is_empty() {
        own[..own.len().saturating_sub(1)].to_vec()
    } else {
        own[..own.len() - 1].to_vec()
    };
    let absolute = |segments: &[String]| -> Option<Vec<String>> {
        let (base, rest) = match segments.first()?.as_str() {
            "crate" => (Vec::new(), &segments[1..]),
            "super" => (parent.clone(), &segments[1..]),
            "self" => (own.clone(), &segments[1..]),
            // A path relative to this module, through one of its child modules.
            first => {
                let mut child = own.clone();
                child.push(first.to_string());
                if !files.contains_key(&child.join("::")) {
                    return None;
                }
                (own.clone(), segments)
            }
        };
        let mut path = base;
        path.extend(rest.iter().filter(|s| *s != "self").cloned());
        Some(path)
    };
    let mut parsed = Parsed::default();
    let mut aliases: HashMap<String, Vec<String>> = HashMap::new();
    let bytes = text.as_bytes();
    let mut statements: Vec<(usize, usize)> = Vec::new();
    let mut i = 0;
    while let Some(at) = text[i..].find("use ") {
        let start = i + at;
        i = start + 4;
        if start > 0 && (bytes[start - 1].is_ascii_alphanumeric() || bytes[start - 1] == b'_') {
            continue;
        }
        let Some(end) = text[start..].find(';') else {
            break;
        };
        let before = text[..start].trim_end();
        let public = before.ends_with("pub") || before.ends_with(')') && before.contains("pub(");
        let tree: String = text[start + 4..start + end]
            .chars()
            .filter(|c| !c.is_whitespace() || *c == ' ')
            .collect();
        for (path, alias) in expand(&tree) {
            let Some(abs) = absolute(&path) else {
                continue;
            };
            if public && tree.trim_end().ends_with('*') && alias == "*" {
                parsed.globs.push(abs);
            } else if public {
                parsed.reexports.insert(alias, abs);
            } else {
                aliases.insert(alias, abs.clone());
                parsed.uses.push(abs);
            }
        }
        statements.push((start, start + end));
        i = start + end;
    }
    let words: Vec<&str> = text
        .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == '!'))
        .filter(|w| !w.is_empty())
        .collect();
    for pair in words.windows(2) {
        if matches!(
            pair[0],
            "struct"
                | "enum"
                | "fn"
                | "const"
                | "type"
                | "trait"
                | "static"
                | "mod"
                | "union"
                | "macro_rules!"
        ) {
            parsed.defines.insert(pair[1].to_string());
        }
    }
    // Inline paths outside `use` statements: `crate::a::b`, `super::x`, `self::y`, and the
    // aliases the file imported (`passes::opaque::draw`).
    let mut code = String::with_capacity(text.len());
    let mut last = 0;
    for (s, e) in statements {
        code.push_str(&text[last..s]);
        last = e;
    }
    code.push_str(&text[last..]);
    let chars: Vec<char> = code.chars().collect();
    let mut k = 0;
    while k < chars.len() {
        if (chars[k].is_alphabetic() || chars[k] == '_')
            && !(k > 0
                && (chars[k - 1].is_alphanumeric() || chars[k - 1] == '_' || chars[k - 1] == ':'))
        {
            let mut segments = Vec::new();
            let mut j = k;
            loop {
                let s = j;
                while j < chars.len() && (chars[j].is_alphanumeric() || chars[j] == '_') {
                    j += 1;
                }
                segments.push(chars[s..j].iter().collect::<String>());
                if chars.get(j) == Some(&':')
                    && chars.get(j + 1) == Some(&':')
                    && chars
                        .get(j + 2)
                        .is_some_and(|c| c.is_alphabetic() || *c == '_')
                {
                    j += 2;
                } else {
                    break;
                }
            }
            if segments.len() > 1 {
                if let Some(abs) = absolute(&segments) {
                    parsed.uses.push(abs);
                } else if let Some(base) = aliases.get(&segments[0]) {
                    let mut abs = base.clone();
                    abs.extend(segments[1..].iter().cloned());
                    parsed.uses.push(abs);
                }
            }
            k = j.max(k + 1);
        } else {
            k += 1;
        }
    }
    parsed
}

/// The paths a use tree names, each with the name it binds: `a::{b, c::d as e, self}` gives
/// (a::b, b), (a::c::d, e), (a, a).
fn expand(tree: &str) -> Vec<(Vec<String>, String)> {
    fn go(prefix: &[String], tree: &str, out: &mut Vec<(Vec<String>, String)>) {
        let tree = tree.trim();
        if let Some(open) = tree.find('{') {
            let head: Vec<String> = tree[..open]
                .split("::")
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect();
            let mut base = prefix.to_vec();
            base.extend(head);
            let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
            let mut depth = 0;
            let mut start = 0;
            for (k, c) in inner.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        go(&base, &inner[start..k], out);
                        start = k + 1;
                    }
                    _ => {}
                }
            }
            go(&base, &inner[start..], out);
        } else if !tree.is_empty() {
            let (path, alias) = match tree.split_once(" as ") {
                Some((p, a)) => (p.trim(), Some(a.trim().to_string())),
                None => (tree, None),
            };
            let mut full = prefix.to_vec();
            full.extend(path.split("::").map(str::trim).map(str::to_string));
            if full.last().is_some_and(|s| s == "*") {
                full.pop();
                out.push((full, "*".to_string()));
                return;
            }
            let name = alias.unwrap_or_else(|| {
                let last = full.last().cloned().unwrap_or_default();
                if last == "self" {
                    full.get(full.len().wrapping_sub(2))
                        .cloned()
                        .unwrap_or_default()
                } else {
                    last
                }
            });
            out.push((full, name));
        }
    }
    let mut out = Vec::new();
    go(&[], tree, &mut out);
    out
}

/// The module whose file defines what `path` names, through `pub use` faces.
fn resolve(
    path: &[String],
    files: &BTreeMap<String, PathBuf>,
    parsed: &BTreeMap<String, Parsed>,
    depth: usize,
) -> Option<String> {
    if depth > 16 {
        return None;
    }
    let mut k = path.len();
    while !files.contains_key(&path[..k].join("::")) {
        k = k.checked_sub(1)?;
    }
    let module = path[..k].join("::");
    let Some(name) = path.get(k) else {
        return Some(module);
    };
    let here = &parsed[&module];
    let through = |target: &[String]| {
        let mut next = target.to_vec();
        next.push(name.clone());
        next.extend(path[k + 1..].iter().cloned());
        (next != path)
            .then(|| resolve(&next, files, parsed, depth + 1))
            .flatten()
    };
    if let Some(target) = here.reexports.get(name) {
        let mut next = target.clone();
        next.extend(path[k + 1..].iter().cloned());
        if next != path {
            return resolve(&next, files, parsed, depth + 1);
        }
    }
    if !here.defines.contains(name) {
        // A glob face: the module among its targets that defines the name.
        for glob in &here.globs {
            if let Some(found) = through(glob)
                && parsed[&found].defines.contains(name)
            {
                return Some(found);
            }
        }
    }
    Some(module)
}
