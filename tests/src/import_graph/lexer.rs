//! A small Rust tokenizer for the import graph: identifiers, `::` and single punctuation
//! characters. Comments, string, byte-string, raw-string and character literals, lifetimes and
//! numbers produce no tokens, so that paths mentioned in docs or text are not taken for imports.

/// One token.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Token {
    /// An identifier or keyword (`r#` of raw identifiers dropped).
    Ident(String),
    /// `::`.
    PathSep,
    /// Any other single character that is not whitespace.
    Punct(char),
}

/// The tokens of `source`.
pub fn tokenize(source: &str) -> Vec<Token> {
    let chars: Vec<char> = source.chars().collect();
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        match c {
            _ if c.is_whitespace() => i += 1,
            '/' if next == Some('/') => {
                while i < chars.len() && chars[i] != '\n' {
                    i += 1;
                }
            }
            '/' if next == Some('*') => i = skip_block_comment(&chars, i),
            '"' => i = skip_string(&chars, i + 1),
            '\'' => i = skip_quote(&chars, i),
            ':' if next == Some(':') => {
                tokens.push(Token::PathSep);
                i += 2;
            }
            _ if c.is_ascii_digit() => {
                while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                    i += 1;
                }
            }
            _ if c.is_alphabetic() || c == '_' => {
                let start = i;
                while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                    i += 1;
                }
                let word: String = chars[start..i].iter().collect();
                match chars.get(i) {
                    Some('"' | '#') if word == "r" || word == "br" => {
                        i = skip_raw_string(&chars, i);
                    }
                    Some('"') if word == "b" => i = skip_string(&chars, i + 1),
                    Some('\'') if word == "b" => i = skip_quote(&chars, i),
                    _ => tokens.push(Token::Ident(word)),
                }
            }
            _ => {
                tokens.push(Token::Punct(c));
                i += 1;
            }
        }
    }
    tokens
}

/// Past a (possibly nested) block comment starting at `i`.
fn skip_block_comment(chars: &[char], mut i: usize) -> usize {
    let mut depth = 0;
    while i < chars.len() {
        if chars[i] == '/' && chars.get(i + 1) == Some(&'*') {
            depth += 1;
            i += 2;
        } else if chars[i] == '*' && chars.get(i + 1) == Some(&'/') {
            depth -= 1;
            i += 2;
            if depth == 0 {
                return i;
            }
        } else {
            i += 1;
        }
    }
    i
}

/// Past the closing quote of a string whose contents start at `i`.
fn skip_string(chars: &[char], mut i: usize) -> usize {
    while i < chars.len() {
        match chars[i] {
            '\\' => i += 2,
            '"' => return i + 1,
            _ => i += 1,
        }
    }
    i
}

/// Past a raw string `#*"…"#*` whose hashes or quote start at `i`.
fn skip_raw_string(chars: &[char], mut i: usize) -> usize {
    let hashes = chars[i..].iter().take_while(|&&c| c == '#').count();
    i += hashes + 1;
    while i < chars.len() {
        if chars[i] == '"' && chars[i + 1..].iter().take(hashes).all(|&c| c == '#') {
            return i + 1 + hashes;
        }
        i += 1;
    }
    i
}

/// Past a character literal starting at `i`, or past the quote of a lifetime.
fn skip_quote(chars: &[char], i: usize) -> usize {
    match (chars.get(i + 1), chars.get(i + 2)) {
        (Some('\\'), _) => {
            let close = chars[i + 2..].iter().position(|&c| c == '\'');
            close.map_or(chars.len(), |p| i + 3 + p)
        }
        (Some(_), Some('\'')) => i + 3,
        _ => i + 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn idents(source: &str) -> Vec<String> {
        tokenize(source)
            .into_iter()
            .filter_map(|t| match t {
                Token::Ident(word) => Some(word),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn comments_and_literals_give_no_tokens() {
        let source = r###"
            // use crate::a;
            /* crate::b /* nested */ crate::c */
            let s = "crate::d \" crate::e";
            let r = r#"crate::f "quoted" "#;
            let c = '"'; let e = '\''; let b = b'x';
            fn f<'a>(x: &'a str) {}
        "###;
        assert_eq!(
            idents(source),
            [
                "let", "s", "let", "r", "let", "c", "let", "e", "let", "b", "fn", "f", "a", "x",
                "a", "str"
            ]
        );
    }

    #[test]
    fn paths_become_identifiers_and_separators() {
        assert_eq!(
            tokenize("super::x::{y}"),
            [
                Token::Ident("super".into()),
                Token::PathSep,
                Token::Ident("x".into()),
                Token::PathSep,
                Token::Punct('{'),
                Token::Ident("y".into()),
                Token::Punct('}'),
            ]
        );
    }
}
