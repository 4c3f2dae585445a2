//! The physics is plain computation: nothing under `src/physics/` names a runtime, RPC or terminal
//! crate, in a `use` line or in a path.

use std::path::{Path, PathBuf};

/// Crates the physics must not name.
const FORBIDDEN: [&str; 3] = ["indicatif", "tokio", "tonic"];

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files.extend(rust_files(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            files.push(path);
        }
    }
    files
}

/// The code lines of `source` (comments left out) that name a forbidden crate, with line numbers.
fn offending_lines(source: &str) -> Vec<(usize, String)> {
    source
        .lines()
        .enumerate()
        .filter_map(|(index, line)| {
            let code = line.split("//").next().unwrap_or("").trim();
            let names = |krate: &str| {
                let used = code
                    .strip_prefix("use ")
                    .or_else(|| code.strip_prefix("pub use "))
                    .or_else(|| code.strip_prefix("extern crate "))
                    .is_some_and(|rest| rest.trim_start_matches("::").starts_with(krate));
                used || code.contains(&format!("{krate}::"))
            };
            FORBIDDEN
                .iter()
                .any(|krate| names(krate))
                .then(|| (index + 1, line.to_string()))
        })
        .collect()
}

#[test]
fn the_checker_sees_uses_and_paths_but_not_comments() {
    let source = "use rayon::prelude::*;\nuse indicatif::ProgressBar;\n// tokio:: is fine in a comment\nlet s = tonic::Status::ok(\"\");\npub use tokio;\n";
    let lines: Vec<usize> = offending_lines(source)
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    assert_eq!(lines, [2, 4, 5]);
}

#[test]
fn physics_names_no_runtime_rpc_or_progress_bar_crate() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/physics");
    let files = rust_files(&root);
    assert!(
        files.len() > 20,
        "found only {} files under {}",
        files.len(),
        root.display()
    );
    let mut offences = Vec::new();
    for file in files {
        let source = std::fs::read_to_string(&file).unwrap();
        for (line, text) in offending_lines(&source) {
            offences.push(format!("{}:{line}: {}", file.display(), text.trim()));
        }
    }
    assert!(
        offences.is_empty(),
        "physics names forbidden crates:\n{}",
        offences.join("\n")
    );
}
