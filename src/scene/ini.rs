//! A small INI reader that keeps repeated sections and line numbers.
//!
//! Written by hand because the crates that keep repeated sections (rust-ini) do not
//! report the line a key stood on, and every error of docs/scene-format.md must name it.

use crate::error::{Error, Result};
use std::path::Path;

/// One `key = value` line.
#[derive(Debug, Clone)]
pub struct Entry {
    /// The key, lower-cased.
    pub key: String,
    /// The value, trimmed.
    pub value: String,
    /// 1-based line number.
    pub line: usize,
}

/// One `[section]` with its entries, in file order.
#[derive(Debug, Clone)]
pub struct Section {
    /// The section's name, lower-cased.
    pub name: String,
    /// 1-based line of the `[name]` header.
    pub line: usize,
    /// The entries in file order.
    pub entries: Vec<Entry>,
}

/// The scene file's bytes as text: a leading UTF-8 byte-order mark (which some editors
/// write) is skipped; bytes that are not UTF-8 (a Latin-1 `é`) are bad input naming the
/// line and column (1-based, in characters) where they start.
pub fn decode<'b>(file: &Path, bytes: &'b [u8]) -> Result<&'b str> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    std::str::from_utf8(bytes).map_err(|e| {
        let good = &bytes[..e.valid_up_to()];
        let line = 1 + good.iter().filter(|&&b| b == b'\n').count();
        let start = good.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        let column = 1 + String::from_utf8_lossy(&good[start..]).chars().count();
        Error::input(
            file,
            line,
            format!(
                "column {column}: byte 0x{:02X} is not UTF-8; expected a UTF-8 text file (save the scene as UTF-8)",
                bytes[e.valid_up_to()]
            ),
        )
    })
}

/// Parses INI text. `file` is only used in error messages.
///
/// Comments are lines whose first non-blank character is `;` or `#`, and the rest of a
/// line after a `;` or `#` that follows white space.
pub fn parse(file: &Path, text: &str) -> Result<Vec<Section>> {
    let mut sections: Vec<Section> = Vec::new();
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        let content = strip_comment(raw).trim();
        if content.is_empty() {
            continue;
        }
        if let Some(rest) = content.strip_prefix('[') {
            let Some(name) = rest.strip_suffix(']') else {
                return Err(Error::input(
                    file,
                    line,
                    format!("expected a section header like `[terrain]`, found `{content}`"),
                ));
            };
            let name = name.trim();
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(Error::input(
                    file,
                    line,
                    format!("expected a section name of letters, found `[{name}]`"),
                ));
            }
            sections.push(Section {
                name: name.to_ascii_lowercase(),
                line,
                entries: Vec::new(),
            });
            continue;
        }
        let Some((key, value)) = content.split_once('=') else {
            return Err(Error::input(
                file,
                line,
                format!("expected `key = value` or `[section]`, found `{content}`"),
            ));
        };
        let key = key.trim();
        if key.is_empty() {
            return Err(Error::input(file, line, "expected a key before `=`"));
        }
        let Some(section) = sections.last_mut() else {
            return Err(Error::input(
                file,
                line,
                format!("key `{key}` stands before any `[section]`"),
            ));
        };
        section.entries.push(Entry {
            key: key.to_ascii_lowercase(),
            value: value.trim().to_string(),
            line,
        });
    }
    Ok(sections)
}

fn strip_comment(raw: &str) -> &str {
    let trimmed = raw.trim_start();
    if trimmed.starts_with(';') || trimmed.starts_with('#') {
        return "";
    }
    let bytes = raw.as_bytes();
    for i in 1..bytes.len() {
        if (bytes[i] == b';' || bytes[i] == b'#') && bytes[i - 1].is_ascii_whitespace() {
            return &raw[..i];
        }
    }
    raw
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_sections_and_lines() {
        let text = "; c\n[light]\ntype = 1 ; inline\n\n[light]\n# c\nType=2\n";
        let s = parse(Path::new("a.ini"), text).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].entries[0].value, "1");
        assert_eq!(s[1].entries[0].key, "type");
        assert_eq!(s[1].entries[0].line, 7);
    }

    #[test]
    fn a_byte_order_mark_is_skipped_and_latin1_is_located() {
        let f = Path::new("a.ini");
        assert_eq!(
            decode(f, b"\xEF\xBB\xBF[terrain]\n").unwrap(),
            "[terrain]\n"
        );
        let e = decode(f, b"[terrain]\nname = caf\xE9\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.ini:2: column 11: byte 0xE9 is not UTF-8; expected a UTF-8 text file (save the scene as UTF-8)"
        );
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse(Path::new("a.ini"), "[terrain]\nsize 3\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.ini:2: expected `key = value` or `[section]`, found `size 3`"
        );
        let e = parse(Path::new("a.ini"), "size = 3\n").unwrap_err();
        assert!(e.to_string().starts_with("a.ini:1:"));
    }
}
