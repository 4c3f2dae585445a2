//! The import graph between the files of a crate, and its cycles.
//!
//! A file depends on another when it names an item of it: in a `use` declaration or in a path
//! written in code (`super::generator::generate(…)`). A path is resolved to the file of the deepest
//! module it names; when the next segment is a name that module re-exports (`pub use`), the
//! re-export is followed to the file that defines it.
//!
//! A module's use of its own submodules is containment, not a dependency: a folder module is one
//! unit that its `mod.rs` speaks for, so `env/mod.rs` re-exporting `environment::StepResult`, or
//! `turbine/mod.rs` calling `file::validate` while `turbine/file.rs` uses `super::Turbine`, is no
//! cycle. Everything else counts, so siblings that use each other (directly, around a loop, or
//! through their parent's re-exports) and files in different folders that use each other are
//! cycles.
//!
//! Left out: tests (`#[cfg(test)]` items), paths in comments and strings, and paths into other
//! crates (Cargo already forbids cycles between crates). Methods called on a type whose `impl`
//! block sits in another file are not seen: only written paths are.

mod lexer;

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use lexer::{tokenize, Token};

/// A module path inside a crate, e.g. `["env", "runner"]`; the root is empty.
type ModulePath = Vec<String>;

/// What one file says about modules and paths.
#[derive(Debug, Default)]
struct FileScan {
    /// Submodules declared with `mod name;`, and inline modules, as paths relative to the file.
    modules: Vec<(ModulePath, bool)>,
    /// `use` leaves: the module they appear in (relative), the path, the alias, whether `pub`.
    uses: Vec<UseLeaf>,
    /// Other paths of two or more segments: the module they appear in (relative) and the segments.
    paths: Vec<(ModulePath, Vec<String>)>,
}

#[derive(Debug, Clone)]
struct UseLeaf {
    module: ModulePath,
    path: Vec<String>,
    alias: Option<String>,
    public: bool,
}

/// The file-level dependency graph of one crate.
#[derive(Debug)]
pub struct ImportGraph {
    files: Vec<PathBuf>,
    /// `(from, to)` with the first path that made the edge.
    edges: BTreeMap<(usize, usize), String>,
}

impl ImportGraph {
    /// Reads the crate whose root file is `root` (e.g. `actor/src/lib.rs`) and every module file it
    /// declares.
    pub fn read(root: &Path) -> std::io::Result<Self> {
        let mut sources = BTreeMap::new();
        let mut pending = vec![root.to_path_buf()];
        while let Some(path) = pending.pop() {
            let text = std::fs::read_to_string(&path)?;
            let scan = scan(&tokenize(&text));
            for (module, inline) in &scan.modules {
                if !inline && module.len() == 1 {
                    pending.extend(module_file(&path, &module[0], Path::exists));
                }
            }
            sources.insert(path, text);
        }
        Ok(Self::build(root, &sources))
    }

    /// The graph of the crate rooted at `root` whose files are `sources` (path → text).
    pub fn build(root: &Path, sources: &BTreeMap<PathBuf, String>) -> Self {
        let mut files: Vec<PathBuf> = Vec::new();
        let mut module_file_of: HashMap<ModulePath, usize> = HashMap::new();
        let mut scans: Vec<(ModulePath, FileScan)> = Vec::new();
        let mut pending = vec![(root.to_path_buf(), ModulePath::new())];
        while let Some((path, module)) = pending.pop() {
            let Some(text) = sources.get(&path) else {
                continue;
            };
            let id = files.len();
            files.push(path.clone());
            let scan = scan(&tokenize(text));
            module_file_of.insert(module.clone(), id);
            for (relative, inline) in &scan.modules {
                let full = [module.clone(), relative.clone()].concat();
                if *inline {
                    module_file_of.insert(full, id);
                } else if relative.len() == 1 {
                    let exists = |p: &Path| sources.contains_key(p);
                    if let Some(child) = module_file(&path, &relative[0], exists) {
                        pending.push((child, full));
                    }
                }
            }
            scans.push((module, scan));
        }
        let resolver = Resolver::new(&module_file_of, &scans);
        let mut edges = BTreeMap::new();
        for (id, (module, scan)) in scans.iter().enumerate() {
            let mut add = |target: Option<usize>, why: &[String]| {
                if let Some(target) = target.filter(|&t| t != id) {
                    edges.entry((id, target)).or_insert_with(|| why.join("::"));
                }
            };
            let written = scan.uses.iter().map(|leaf| (&leaf.module, &leaf.path));
            for (relative, segments) in written.chain(scan.paths.iter().map(|(m, p)| (m, p))) {
                let here = [module.clone(), relative.clone()].concat();
                let Some(absolute) = resolver.absolute(&here, segments, 0) else {
                    continue;
                };
                let own_submodule = absolute.len() > module.len() && absolute.starts_with(module);
                if !own_submodule {
                    add(resolver.file_of(&absolute, 0), segments);
                }
            }
        }
        Self { files, edges }
    }

    /// The files read, in the order they were found.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// Every cycle between files, one per strongly connected group, as lines
    /// `a.rs → (path) → b.rs → (path) → a.rs`.
    pub fn cycles(&self) -> Vec<String> {
        let mut successors: Vec<Vec<usize>> = vec![Vec::new(); self.files.len()];
        for &(from, to) in self.edges.keys() {
            successors[from].push(to);
        }
        let name = |i: usize| self.files[i].display().to_string();
        let mut reported: BTreeSet<usize> = BTreeSet::new();
        let mut cycles = Vec::new();
        for start in 0..self.files.len() {
            if reported.contains(&start) {
                continue;
            }
            let Some(cycle) = shortest_cycle(start, &successors) else {
                continue;
            };
            reported.extend(cycle.iter().copied());
            let mut line = name(start);
            for pair in cycle.windows(2) {
                let why = &self.edges[&(pair[0], pair[1])];
                line.push_str(&format!(" → ({why}) → {}", name(pair[1])));
            }
            cycles.push(line);
        }
        cycles
    }
}

/// The file of module `name` declared in `parent`: `name.rs` or `name/mod.rs` beside a crate root
/// or `mod.rs`, else in the folder named after `parent`.
fn module_file(parent: &Path, name: &str, exists: impl Fn(&Path) -> bool) -> Option<PathBuf> {
    let stem = parent.file_stem()?.to_str()?;
    let folder = parent.parent()?;
    let folder = match stem {
        "lib" | "main" | "mod" => folder.to_path_buf(),
        _ => folder.join(stem),
    };
    [
        folder.join(format!("{name}.rs")),
        folder.join(name).join("mod.rs"),
    ]
    .into_iter()
    .find(|p| exists(p))
}

/// The shortest path from `start` back to itself, as the nodes visited (first = last = start).
fn shortest_cycle(start: usize, successors: &[Vec<usize>]) -> Option<Vec<usize>> {
    let mut parent: HashMap<usize, usize> = HashMap::new();
    let mut frontier = vec![start];
    while !frontier.is_empty() {
        let mut next = Vec::new();
        for &node in &frontier {
            for &succ in &successors[node] {
                if succ == start {
                    // Walk back from `node` to `start`, then read the walk forwards.
                    let mut cycle = vec![start, node];
                    while let Some(&p) = parent.get(cycle.last().expect("non-empty")) {
                        cycle.push(p);
                    }
                    cycle.reverse();
                    return Some(cycle);
                }
                if succ != start && !parent.contains_key(&succ) {
                    parent.insert(succ, node);
                    next.push(succ);
                }
            }
        }
        frontier = next;
    }
    None
}

/// Resolves paths to absolute module paths and files.
struct Resolver<'a> {
    module_file_of: &'a HashMap<ModulePath, usize>,
    /// Per module: name → absolute path, for every `use` leaf (private and public).
    names: HashMap<ModulePath, HashMap<String, (Vec<String>, ModulePath)>>,
    /// Per module: names it re-exports with `pub use`.
    exported: HashMap<ModulePath, BTreeSet<String>>,
}

const MAX_DEPTH: usize = 16;

impl<'a> Resolver<'a> {
    fn new(
        module_file_of: &'a HashMap<ModulePath, usize>,
        scans: &[(ModulePath, FileScan)],
    ) -> Self {
        let mut names: HashMap<ModulePath, HashMap<String, (Vec<String>, ModulePath)>> =
            HashMap::new();
        let mut exported: HashMap<ModulePath, BTreeSet<String>> = HashMap::new();
        for (module, scan) in scans {
            for leaf in &scan.uses {
                let here = [module.clone(), leaf.module.clone()].concat();
                let Some(name) = leaf.alias.clone().or_else(|| leaf.path.last().cloned()) else {
                    continue;
                };
                if name == "*" || name == "self" {
                    continue;
                }
                if leaf.public {
                    exported
                        .entry(here.clone())
                        .or_default()
                        .insert(name.clone());
                }
                names
                    .entry(here.clone())
                    .or_default()
                    .insert(name, (leaf.path.clone(), here));
            }
        }
        Self {
            module_file_of,
            names,
            exported,
        }
    }

    /// `segments` written in module `here` as an absolute path, or `None` if it leaves the crate.
    fn absolute(
        &self,
        here: &ModulePath,
        segments: &[String],
        depth: usize,
    ) -> Option<Vec<String>> {
        let (first, rest) = segments.split_first()?;
        let mut base = match first.as_str() {
            "crate" => Vec::new(),
            "self" => here.clone(),
            "super" => {
                let mut up = here.clone();
                up.pop()?;
                let mut rest = rest;
                while rest.first().map(String::as_str) == Some("super") {
                    up.pop()?;
                    rest = &rest[1..];
                }
                return Some([up, rest.to_vec()].concat());
            }
            _ => {
                let child = [here.clone(), vec![first.clone()]].concat();
                if self.module_file_of.contains_key(&child) {
                    child
                } else if depth < MAX_DEPTH {
                    let (path, module) = self.names.get(here)?.get(first)?;
                    self.absolute(module, path, depth + 1)?
                } else {
                    return None;
                }
            }
        };
        base.extend(rest.iter().cloned());
        Some(base)
    }

    /// The file defining what `absolute` names, following re-exports.
    fn file_of(&self, absolute: &[String], depth: usize) -> Option<usize> {
        let known = (0..=absolute.len())
            .rev()
            .find(|&n| self.module_file_of.contains_key(&absolute[..n]))?;
        let module = absolute[..known].to_vec();
        let file = self.module_file_of[&module];
        let Some(next) = absolute.get(known) else {
            return Some(file);
        };
        let re_exported = self.exported.get(&module).is_some_and(|e| e.contains(next));
        if re_exported && depth < MAX_DEPTH {
            let (path, origin) = &self.names[&module][next];
            let target = self.absolute(origin, path, depth + 1)?;
            let target = [target, absolute[known + 1..].to_vec()].concat();
            return self.file_of(&target, depth + 1).or(Some(file));
        }
        Some(file)
    }
}

/// Reads modules, `use` declarations and paths from a file's tokens.
fn scan(tokens: &[Token]) -> FileScan {
    let mut out = FileScan::default();
    let mut inline: Vec<(String, usize)> = Vec::new();
    let mut depth = 0usize;
    let mut i = 0;
    let ident = |i: usize| match tokens.get(i) {
        Some(Token::Ident(word)) => Some(word.as_str()),
        _ => None,
    };
    let punct = |i: usize, c: char| tokens.get(i) == Some(&Token::Punct(c));
    while i < tokens.len() {
        let here: ModulePath = inline.iter().map(|(name, _)| name.clone()).collect();
        if punct(i, '#') {
            let open = if punct(i + 1, '!') { i + 2 } else { i + 1 };
            let close = matching(tokens, open, '[', ']');
            let is_cfg_test = close == open + 5
                && ident(open + 1) == Some("cfg")
                && ident(open + 3) == Some("test");
            i = close + 1;
            if is_cfg_test {
                i = skip_item(tokens, i);
            }
            continue;
        }
        match &tokens[i] {
            Token::Punct('{') => depth += 1,
            Token::Punct('}') => {
                depth = depth.saturating_sub(1);
                if inline.last().is_some_and(|&(_, d)| d > depth) {
                    inline.pop();
                }
            }
            Token::Ident(word) if word == "mod" => {
                if let Some(name) = ident(i + 1) {
                    let module = [here.clone(), vec![name.to_string()]].concat();
                    if punct(i + 2, '{') {
                        out.modules.push((module, true));
                        inline.push((name.to_string(), depth + 1));
                    } else if here.is_empty() {
                        out.modules.push((module, false));
                    }
                    i += 2;
                    continue;
                }
            }
            Token::Ident(word) if word == "use" => {
                let public = is_public(tokens, i);
                let end = (i..tokens.len())
                    .find(|&j| punct(j, ';'))
                    .unwrap_or(tokens.len());
                let mut leaves = Vec::new();
                use_tree(&tokens[i + 1..end], &mut Vec::new(), &mut leaves);
                for (path, alias) in leaves {
                    out.uses.push(UseLeaf {
                        module: here.clone(),
                        path,
                        alias,
                        public,
                    });
                }
                i = end + 1;
                continue;
            }
            Token::Ident(first) if tokens.get(i + 1) == Some(&Token::PathSep) => {
                let after_sep = i > 0 && tokens[i - 1] == Token::PathSep;
                if !after_sep {
                    let mut segments = vec![first.clone()];
                    let mut j = i + 1;
                    while tokens.get(j) == Some(&Token::PathSep) {
                        let Some(next) = ident(j + 1) else { break };
                        segments.push(next.to_string());
                        j += 2;
                    }
                    out.paths.push((here, segments));
                    i = j;
                    continue;
                }
            }
            _ => {}
        }
        i += 1;
    }
    out
}

/// Whether the `use` at `at` is preceded by `pub` or `pub(…)`.
fn is_public(tokens: &[Token], at: usize) -> bool {
    let pub_at = |i: usize| tokens.get(i) == Some(&Token::Ident("pub".into()));
    if at >= 1 && pub_at(at - 1) {
        return true;
    }
    if at >= 1 && tokens[at - 1] == Token::Punct(')') {
        let open = (0..at - 1).rev().find(|&j| tokens[j] == Token::Punct('('));
        return open.is_some_and(|j| j >= 1 && pub_at(j - 1));
    }
    false
}

/// The index of the bracket closing the one at `open`.
fn matching(tokens: &[Token], open: usize, left: char, right: char) -> usize {
    let mut depth = 0;
    for (j, token) in tokens.iter().enumerate().skip(open) {
        if *token == Token::Punct(left) {
            depth += 1;
        } else if *token == Token::Punct(right) {
            depth -= 1;
            if depth == 0 {
                return j;
            }
        }
    }
    tokens.len()
}

/// Past the item starting at `i` (further attributes included): to its `;` or its closing `}`.
fn skip_item(tokens: &[Token], mut i: usize) -> usize {
    while tokens.get(i) == Some(&Token::Punct('#')) {
        i = matching(tokens, i + 1, '[', ']') + 1;
    }
    for j in i..tokens.len() {
        match tokens[j] {
            Token::Punct(';') => return j + 1,
            Token::Punct('{') => return matching(tokens, j, '{', '}') + 1,
            _ => {}
        }
    }
    tokens.len()
}

/// Expands a use tree (`a::b::{c, d::e as f, g::*}`) into its leaves `(path, alias)`.
fn use_tree(
    tokens: &[Token],
    prefix: &mut Vec<String>,
    leaves: &mut Vec<(Vec<String>, Option<String>)>,
) {
    let mut i = 0;
    let depth_before = prefix.len();
    while i < tokens.len() {
        match &tokens[i] {
            Token::Ident(word) if word == "as" => {
                if let Some(Token::Ident(alias)) = tokens.get(i + 1) {
                    if let Some(last) = leaves.last_mut() {
                        last.1 = Some(alias.clone());
                    }
                }
                i += 2;
                continue;
            }
            Token::Ident(word) => {
                prefix.push(word.clone());
                if tokens.get(i + 1) != Some(&Token::PathSep) {
                    let mut path = prefix.clone();
                    if path.last().map(String::as_str) == Some("self") {
                        path.pop();
                    }
                    leaves.push((path, None));
                    prefix.truncate(depth_before);
                }
            }
            Token::Punct('*') => {
                let mut path = prefix.clone();
                path.push("*".into());
                leaves.push((path, None));
                prefix.truncate(depth_before);
            }
            Token::Punct('{') => {
                let close = matching(tokens, i, '{', '}');
                for part in split_top_level(&tokens[i + 1..close.min(tokens.len())]) {
                    use_tree(part, prefix, leaves);
                }
                prefix.truncate(depth_before);
                i = close + 1;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
}

/// Splits the inside of a `{…}` group at its top-level commas.
fn split_top_level(tokens: &[Token]) -> Vec<&[Token]> {
    let mut parts = Vec::new();
    let (mut depth, mut start) = (0, 0);
    for (j, token) in tokens.iter().enumerate() {
        match token {
            Token::Punct('{') => depth += 1,
            Token::Punct('}') => depth -= 1,
            Token::Punct(',') if depth == 0 => {
                parts.push(&tokens[start..j]);
                start = j + 1;
            }
            _ => {}
        }
    }
    parts.push(&tokens[start..]);
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph(files: &[(&str, &str)]) -> ImportGraph {
        let sources = files
            .iter()
            .map(|(path, text)| (PathBuf::from(path), text.to_string()))
            .collect();
        ImportGraph::build(Path::new("src/lib.rs"), &sources)
    }

    #[test]
    fn a_use_cycle_between_siblings_is_found_with_its_paths() {
        let g = graph(&[
            ("src/lib.rs", "mod a; mod b;"),
            ("src/a.rs", "use crate::b::B; pub struct A;"),
            ("src/b.rs", "use crate::a::{self, A as Renamed};"),
        ]);
        assert_eq!(g.files().len(), 3);
        let cycles = g.cycles();
        assert_eq!(cycles.len(), 1, "{cycles:?}");
        assert!(cycles[0].contains("(crate::b::B)"), "{}", cycles[0]);
        assert!(cycles[0].contains("src/a.rs") && cycles[0].contains("src/b.rs"));
    }

    #[test]
    fn a_path_written_in_code_counts_like_a_use() {
        let g = graph(&[
            ("src/lib.rs", "pub mod t;"),
            (
                "src/t/mod.rs",
                "pub mod field; pub mod generator; pub mod stats;",
            ),
            (
                "src/t/field.rs",
                "pub struct F; impl F { fn g() { super::generator::make() } }",
            ),
            (
                "src/t/generator.rs",
                "use super::stats::mean; pub fn make() {}",
            ),
            ("src/t/stats.rs", "use super::field::F; pub fn mean() {}"),
        ]);
        let cycles = g.cycles();
        assert_eq!(cycles.len(), 1, "{cycles:?}");
        assert!(
            cycles[0].contains("super::generator::make"),
            "{}",
            cycles[0]
        );
    }

    #[test]
    fn a_modules_re_exports_are_its_interface_not_a_dependency() {
        let g = graph(&[
            ("src/lib.rs", "pub mod env;"),
            (
                "src/env/mod.rs",
                "pub mod controllers; pub mod runner; pub use controllers::Controller; \
                 pub struct Measurements; fn f() { runner::run() }",
            ),
            (
                "src/env/controllers.rs",
                "use super::Measurements; pub trait Controller {}",
            ),
            (
                "src/env/runner.rs",
                "use crate::env::{Controller, Measurements}; pub fn run() {}",
            ),
        ]);
        assert_eq!(g.cycles(), Vec::<String>::new());
    }

    #[test]
    fn re_exports_are_followed_to_the_defining_file() {
        let g = graph(&[
            ("src/lib.rs", "mod m; mod z;"),
            ("src/m/mod.rs", "mod x; pub use x::X;"),
            (
                "src/m/x.rs",
                "pub struct X; fn f() -> crate::z::Z { todo!() }",
            ),
            ("src/z.rs", "use crate::m::X; pub struct Z;"),
        ]);
        let cycles = g.cycles();
        assert_eq!(cycles.len(), 1, "{cycles:?}");
        assert!(cycles[0].contains("src/m/x.rs") && cycles[0].contains("src/z.rs"));
        assert!(!cycles[0].contains("src/m/mod.rs"), "{}", cycles[0]);
    }

    #[test]
    fn tests_comments_and_strings_are_left_out() {
        let g = graph(&[
            ("src/lib.rs", "mod a; mod b;"),
            (
                "src/a.rs",
                "// use crate::b::B;\n/// [`crate::b::B`]\nconst S: &str = \"crate::b::B\";\n\
                 #[cfg(test)]\nmod tests { use crate::b::B; }\npub struct A;",
            ),
            ("src/b.rs", "use crate::a::A; pub struct B;"),
        ]);
        assert_eq!(g.cycles(), Vec::<String>::new());
    }
}
