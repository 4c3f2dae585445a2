//! Resolves written paths to absolute module paths, and those to the file that defines the item,
//! following `pub use` re-exports.

use std::collections::{BTreeSet, HashMap};

use super::scan::{FileScan, ModulePath};

/// Resolves paths to absolute module paths and files.
pub struct Resolver<'a> {
    module_file_of: &'a HashMap<ModulePath, usize>,
    /// Per module: name → absolute path, for every `use` leaf (private and public).
    names: HashMap<ModulePath, HashMap<String, (Vec<String>, ModulePath)>>,
    /// Per module: names it re-exports with `pub use`.
    exported: HashMap<ModulePath, BTreeSet<String>>,
}

/// How many aliases or re-exports a resolution follows before giving up (guards loops).
const MAX_DEPTH: usize = 16;

impl<'a> Resolver<'a> {
    /// A resolver for the modules of `module_file_of` (module path → file) and the `use` leaves of
    /// every file's scan.
    pub fn new(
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
    pub fn absolute(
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
    pub fn file_of(&self, absolute: &[String], depth: usize) -> Option<usize> {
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
