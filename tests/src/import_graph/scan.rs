//! Reads what one file says about modules and paths: `mod` declarations, `use` trees expanded to
//! their leaves, and the other paths written in code, each with the inline module it sits in.
//! `#[cfg(test)]` items are skipped.

use super::lexer::{tokenize, Token};

/// A module path inside a crate, e.g. `["env", "runner"]`; the root is empty.
pub type ModulePath = Vec<String>;

/// What one file says about modules and paths.
#[derive(Debug, Default)]
pub struct FileScan {
    /// Submodules declared with `mod name;` (`false`) and inline modules (`true`), as paths relative
    /// to the file.
    pub modules: Vec<(ModulePath, bool)>,
    /// The leaves of every `use` declaration.
    pub uses: Vec<UseLeaf>,
    /// Other paths of two or more segments: the module they appear in (relative) and the segments.
    pub paths: Vec<(ModulePath, Vec<String>)>,
}

/// One leaf of a `use` tree.
#[derive(Debug, Clone)]
pub struct UseLeaf {
    /// The inline module it is written in, relative to the file.
    pub module: ModulePath,
    /// The path as written (`super`, `self`, `crate` and aliases not yet resolved).
    pub path: Vec<String>,
    /// The `as` name, if any.
    pub alias: Option<String>,
    /// Whether the `use` is `pub` or `pub(…)`: a re-export.
    pub public: bool,
}

/// Reads modules, `use` declarations and paths from a file's text.
pub fn scan(source: &str) -> FileScan {
    let tokens = &tokenize(source);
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
