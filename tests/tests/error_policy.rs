//! The error policy holds: library code returns typed errors (thiserror), never `anyhow` and never
//! a bare `String`; `anyhow` stays in the binaries and the command-line and runtime glue.
//!
//! Every typed error's message is complete on its own: it names the field or the fault and
//! includes the text of any underlying error, so `{}` and anyhow's `{:#}` print the same thing.

use std::path::{Path, PathBuf};

use integration_tests::scratch_dir;

/// The library folders and files, relative to the workspace root.
const LIBRARY: [&str; 8] = [
    "actor/src/physics",
    "actor/src/env",
    "common",
    "learner/src/trainer/sac",
    "learner/src/trainer/bc",
    "learner/src/trainer/replay.rs",
    "learner/src/trainer/checkpoint.rs",
    "learner/src/trainer/seeds.rs",
];

/// Every `.rs` file under `path` (or `path` itself), sorted.
fn rust_files(path: &Path) -> Vec<PathBuf> {
    if path.is_file() {
        return vec![path.to_path_buf()];
    }
    let mut files = Vec::new();
    let entries =
        std::fs::read_dir(path).unwrap_or_else(|e| panic!("{}: cannot list: {e}", path.display()));
    for entry in entries {
        let entry = entry.expect("directory entry");
        let child = entry.path();
        if child.is_dir() {
            files.extend(rust_files(&child));
        } else if child.extension().is_some_and(|e| e == "rs") {
            files.push(child);
        }
    }
    files.sort();
    files
}

/// The 1-based lines where a `Result<T, String>` starts, however the type is spread over lines.
fn string_error_lines(text: &str) -> Vec<usize> {
    // The text without whitespace, each character with its line.
    let chars: Vec<(char, usize)> = text
        .lines()
        .enumerate()
        .flat_map(|(i, line)| {
            line.chars()
                .filter(|c| !c.is_whitespace())
                .map(move |c| (c, i + 1))
        })
        .collect();
    let opening: Vec<char> = "Result<".chars().collect();
    let mut lines = Vec::new();
    for start in 0..chars.len() {
        let is_result = chars[start..]
            .iter()
            .map(|(c, _)| *c)
            .take(opening.len())
            .eq(opening.iter().copied());
        if !is_result {
            continue;
        }
        // Walk the type arguments, noting the top-level commas; the error type follows the last.
        let (mut depth, mut commas) = (0i32, Vec::new());
        for k in start + opening.len() - 1..chars.len() {
            match chars[k].0 {
                '<' | '(' | '[' => depth += 1,
                '>' if chars[k - 1].0 == '-' => {}
                '>' | ')' | ']' => depth -= 1,
                ',' if depth == 1 => commas.push(k),
                _ => {}
            }
            if depth == 0 {
                let mut end = k;
                if commas.last() == Some(&(k - 1)) {
                    end = k - 1; // a trailing comma
                    commas.pop();
                }
                if let Some(&comma) = commas.last() {
                    let error: String = chars[comma + 1..end].iter().map(|(c, _)| *c).collect();
                    if error == "String" {
                        lines.push(chars[start].1);
                    }
                }
                break;
            }
        }
    }
    lines
}

/// `path:line: text` for every line of the files under `roots` that breaks the policy.
fn violations(root: &Path, roots: &[&str]) -> Vec<String> {
    let mut found = Vec::new();
    for relative in roots {
        let folder = root.join(relative);
        assert!(folder.exists(), "{} does not exist", folder.display());
        for file in rust_files(&folder) {
            let text = std::fs::read_to_string(&file)
                .unwrap_or_else(|e| panic!("{}: cannot read: {e}", file.display()));
            let string_errors = string_error_lines(&text);
            for (i, line) in text.lines().enumerate() {
                if line.contains("anyhow") || string_errors.contains(&(i + 1)) {
                    let shown = file.strip_prefix(root).unwrap_or(&file);
                    found.push(format!("{}:{}: {}", shown.display(), i + 1, line.trim()));
                }
            }
        }
    }
    found
}

#[test]
fn library_code_uses_neither_anyhow_nor_string_errors() {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let found = violations(root, &LIBRARY);
    assert!(
        found.is_empty(),
        "library code must return typed (thiserror) errors:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_scan_finds_anyhow_and_string_errors() {
    let dir = scratch_dir("error_policy");
    std::fs::create_dir_all(dir.join("lib/nested")).unwrap();
    std::fs::write(
        dir.join("lib/clean.rs"),
        "fn f() -> Result<(String, u8), Error> {}\nfn g() -> Result<Vec<String>, E> {}\n\
         fn h(m: HashMap<u8, String>) -> Result<Box<dyn Fn() -> u8>, Error> {}\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("lib/nested/glue.rs"),
        "use anyhow::Context;\nfn g() -> Result<\n    Vec<u8>,\n    String,\n> {}\n\
         fn h() -> Result<(u8, u8), String> {}\n",
    )
    .unwrap();
    std::fs::write(dir.join("lib/notes.txt"), "anyhow\n").unwrap();
    let found = violations(&dir, &["lib"]);
    assert_eq!(
        found,
        [
            "lib/nested/glue.rs:1: use anyhow::Context;",
            "lib/nested/glue.rs:2: fn g() -> Result<",
            "lib/nested/glue.rs:6: fn h() -> Result<(u8, u8), String> {}",
        ]
    );
}
