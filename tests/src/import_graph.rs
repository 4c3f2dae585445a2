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
//! The same edges also give the module-level graph ([`ImportGraph::module_cycles`]): within one
//! folder, each child module (a file, or a sub-folder with everything in it) is one unit, and a
//! unit depends on a sibling when any file inside it depends on any file inside the sibling. A
//! loop there (`controllers/` → `environment.rs` → `error.rs` → `controllers/error.rs`) is a
//! circle between modules even where no file imports itself around a loop; a folder whose
//! children form no such loop is a downward chain.
//!
//! Left out: tests (`#[cfg(test)]` items), paths in comments and strings, and paths into other
//! crates (Cargo already forbids cycles between crates). Methods called on a type whose `impl`
//! block sits in another file are not seen: only written paths are.

mod lexer;
mod resolve;
mod scan;

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use resolve::Resolver;
use scan::{scan, FileScan, ModulePath};

#[derive(Debug)]
pub struct ImportGraph {
    files: Vec<PathBuf>,
    /// The module path of each file (same index as `files`).
    modules: Vec<ModulePath>,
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
            let scan = scan(&text);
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
        let mut modules: Vec<ModulePath> = Vec::new();
        let mut module_file_of: HashMap<ModulePath, usize> = HashMap::new();
        let mut scans: Vec<(ModulePath, FileScan)> = Vec::new();
        let mut pending = vec![(root.to_path_buf(), ModulePath::new())];
        while let Some((path, module)) = pending.pop() {
            let Some(text) = sources.get(&path) else {
                continue;
            };
            let id = files.len();
            files.push(path.clone());
            modules.push(module.clone());
            let scan = scan(text);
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
        Self {
            files,
            modules,
            edges,
        }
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

    /// Every circle between sibling modules (see the module docs), one per strongly connected
    /// group, as lines `in crate::env: controllers → (a.rs uses b.rs: path) → environment → … →
    /// controllers`.
    pub fn module_cycles(&self) -> Vec<String> {
        let mut units: Vec<(ModulePath, String)> = Vec::new();
        let mut unit_of = HashMap::new();
        let mut edges: BTreeMap<(usize, usize), String> = BTreeMap::new();
        for (&(from, to), why) in &self.edges {
            let (a, b) = (&self.modules[from], &self.modules[to]);
            let shared = a.iter().zip(b).take_while(|(x, y)| x == y).count();
            let (Some(unit_a), Some(unit_b)) = (a.get(shared), b.get(shared)) else {
                continue; // one contains the other: containment, not a sibling's dependency
            };
            let parent = a[..shared].to_vec();
            let mut id = |unit: &String| {
                let key = (parent.clone(), unit.clone());
                *unit_of.entry(key.clone()).or_insert_with(|| {
                    units.push(key);
                    units.len() - 1
                })
            };
            let (ia, ib) = (id(unit_a), id(unit_b));
            edges.entry((ia, ib)).or_insert_with(|| {
                format!(
                    "{} uses {}: {why}",
                    self.files[from].display(),
                    self.files[to].display()
                )
            });
        }
        let mut successors: Vec<Vec<usize>> = vec![Vec::new(); units.len()];
        for &(from, to) in edges.keys() {
            successors[from].push(to);
        }
        let mut reported: BTreeSet<usize> = BTreeSet::new();
        let mut cycles = Vec::new();
        for start in 0..units.len() {
            if reported.contains(&start) {
                continue;
            }
            let Some(cycle) = shortest_cycle(start, &successors) else {
                continue;
            };
            reported.extend(cycle.iter().copied());
            let (parent, first) = &units[start];
            let mut line = format!("in crate::{}: {first}", parent.join("::"));
            for pair in cycle.windows(2) {
                let why = &edges[&(pair[0], pair[1])];
                line.push_str(&format!(" → ({why}) → {}", units[pair[1]].1));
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
    fn a_circle_between_sibling_modules_is_found_through_their_files() {
        // No file imports itself around a loop, but the module `c` (a folder) uses `e`, `e` uses
        // `r`, and `r` uses a file inside `c`: the three siblings form a circle.
        let g = graph(&[
            ("src/lib.rs", "pub mod env;"),
            ("src/env/mod.rs", "pub mod c; pub mod e; pub mod r;"),
            ("src/env/c/mod.rs", "pub mod fail; use super::e::M;"),
            ("src/env/c/fail.rs", "pub struct Fail;"),
            ("src/env/e.rs", "use super::r::Error; pub struct M;"),
            (
                "src/env/r.rs",
                "use super::c::fail::Fail; pub struct Error;",
            ),
        ]);
        assert_eq!(g.cycles(), Vec::<String>::new());
        let cycles = g.module_cycles();
        assert_eq!(cycles.len(), 1, "{cycles:?}");
        assert!(cycles[0].starts_with("in crate::env: "), "{}", cycles[0]);
        assert!(cycles[0].contains("src/env/r.rs uses src/env/c/fail.rs"));
    }

    #[test]
    fn a_child_using_its_parents_items_is_no_module_circle() {
        let g = graph(&[
            ("src/lib.rs", "pub mod env;"),
            (
                "src/env/mod.rs",
                "pub mod controllers; pub mod runner; pub struct Measurements; \
                 fn f() { runner::run() }",
            ),
            ("src/env/controllers.rs", "use super::Measurements;"),
            (
                "src/env/runner.rs",
                "use super::controllers; use super::Measurements; pub fn run() {}",
            ),
        ]);
        assert_eq!(g.module_cycles(), Vec::<String>::new());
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
