//! The user's input made safe to print, and text files read with their encoding errors located.
//!
//! A message quotes pieces of the input (a header, a value, a key). Printed raw, a piece could
//! hold an escape sequence (`ESC [2J` clears the terminal), a NUL, bytes that are not UTF-8, or a
//! whole file read as one line: so every quoted piece has its control characters escaped, its
//! invalid bytes shown as `\xNN`, and is cut after [`MAX_QUOTED_CHARS`] characters.

use std::borrow::Cow;
use std::io::Read;
use std::path::Path;

/// Longest piece of input quoted in a message, in characters.
pub const MAX_QUOTED_CHARS: usize = 80;

/// Largest TOML file (configuration, scenario) read, in bytes: these files are a few KiB, and a
/// bound keeps a wrong path (a recording, `/dev/zero`) from being read into memory whole.
pub const MAX_TEXT_FILE_BYTES: u64 = 1 << 20;

/// `text` with its control characters escaped (`\u{1b}`, `\n`); nothing is cut.
pub fn printable(text: &str) -> Cow<'_, str> {
    if !text.chars().any(char::is_control) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

/// A piece of the user's input made safe to print in a message: control characters escaped (so
/// that an escape sequence in a file cannot drive the terminal), and cut after
/// [`MAX_QUOTED_CHARS`] characters with the total length said.
pub fn quoted(text: &str) -> String {
    let total = text.chars().count();
    let cut: String = text.chars().take(MAX_QUOTED_CHARS).collect();
    let mut out = printable(&cut).into_owned();
    if total > MAX_QUOTED_CHARS {
        out.push_str(&format!("… ({total} characters)"));
    }
    out
}

/// As [`quoted`], for bytes that may not be UTF-8: each invalid byte is shown as `\xNN`.
pub fn quoted_bytes(bytes: &[u8]) -> String {
    let mut text = String::new();
    for chunk in bytes.utf8_chunks() {
        text.push_str(chunk.valid());
        for b in chunk.invalid() {
            // Private-use marks, replaced after cutting so that `\xNN` counts as one character.
            text.push(char::from_u32(0xF_0000 + u32::from(*b)).unwrap_or('?'));
        }
    }
    let mut out = String::with_capacity(text.len());
    for c in quoted(&text).chars() {
        match u32::from(c) {
            v @ 0xF_0000..=0xF_00FF => out.push_str(&format!("\\x{:02X}", v - 0xF_0000)),
            _ => out.push(c),
        }
    }
    out
}

/// A message written by a parser (TOML, serde) that echoes the input between backticks or double
/// quotes: every such piece is made safe as by [`quoted`], the rest made [`printable`].
pub fn shortened(message: &str) -> String {
    let mut out = String::with_capacity(message.len().min(1024));
    let mut rest = message;
    while let Some(i) = rest.find(['`', '"']) {
        // Both delimiters are ASCII: `i + 1` is a character boundary.
        let q = &rest[i..=i];
        out.push_str(&printable(&rest[..i]));
        out.push_str(q);
        let inside = &rest[i + 1..];
        match inside.find(q) {
            Some(j) => {
                out.push_str(&quoted(&inside[..j]));
                out.push_str(q);
                rest = &inside[j + 1..];
            }
            None => {
                out.push_str(&quoted(inside));
                return out;
            }
        }
    }
    out.push_str(&printable(rest));
    out
}

/// 1-based line and character column of a byte offset in `text`.
pub fn line_col(text: &str, offset: usize) -> (u64, u64) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() as u64 + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) as u64 + 1;
    (line, col)
}

/// Why a text file could not be read: the place (line, column) when the problem is in the text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TextError {
    /// 1-based line and character column of the problem, when it has one.
    pub line_col: Option<(u64, u64)>,
    /// What is wrong and what is allowed.
    pub message: String,
}

/// `bytes` as UTF-8 text, or the line and column of the first byte that is not UTF-8.
pub fn utf8_text(bytes: Vec<u8>) -> Result<String, TextError> {
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let at = e.utf8_error().valid_up_to();
        // The prefix is valid UTF-8 by construction.
        let before = std::str::from_utf8(&bytes[..at]).unwrap_or("");
        let end = (at + 4).min(bytes.len());
        TextError {
            line_col: Some(line_col(before, at)),
            message: format!(
                "the file is not UTF-8 text: `{}` here is not UTF-8 (a Latin-1 or Windows-1252 \
                 file? save it as UTF-8, e.g. `iconv -f latin1 -t utf-8`)",
                quoted_bytes(&bytes[at..end])
            ),
        }
    })
}

/// Reads a small text file (at most [`MAX_TEXT_FILE_BYTES`]) that must be UTF-8.
pub fn read_text_file(path: &Path) -> Result<String, TextError> {
    let whole = |message: String| TextError {
        line_col: None,
        message,
    };
    let file =
        std::fs::File::open(path).map_err(|e| whole(format!("cannot read the file: {e}")))?;
    let mut bytes = Vec::new();
    file.take(MAX_TEXT_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| whole(format!("cannot read the file: {e}")))?;
    if bytes.len() as u64 > MAX_TEXT_FILE_BYTES {
        return Err(whole(format!(
            "the file is larger than {MAX_TEXT_FILE_BYTES} bytes; a TOML file here is a few \
             KiB (is this the right file?)"
        )));
    }
    utf8_text(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoting_escapes_and_cuts() {
        assert_eq!(quoted("a\x1b[2Jb\0"), "a\\u{1b}[2Jb\\u{0}");
        let long = quoted(&"é".repeat(200));
        assert_eq!(long, format!("{}… (200 characters)", "é".repeat(80)));
        assert_eq!(quoted_bytes(b"ab\xe9c"), "ab\\xE9c");
        let long = quoted_bytes(&[0xff; 100]);
        assert!(long.starts_with("\\xFF\\xFF") && long.ends_with("(100 characters)"));
        assert_eq!(printable("ok"), Cow::Borrowed("ok"));
    }

    #[test]
    fn parser_messages_are_shortened_inside_quotes_only() {
        let m = format!("unknown field `x{}`, expected `a`", "y".repeat(500));
        let s = shortened(&m);
        assert!(s.starts_with("unknown field `xyyy"), "{s}");
        assert!(s.contains("… (501 characters)`, expected `a`"), "{s}");
        assert_eq!(
            shortened("invalid type: string \"fifty\", expected f64"),
            "invalid type: string \"fifty\", expected f64"
        );
        assert_eq!(shortened("a\x1bb `\x1b`"), "a\\u{1b}b `\\u{1b}`");
        assert_eq!(shortened("open `abc"), "open `abc");
    }

    #[test]
    fn encoding_errors_are_located() {
        let e = utf8_text(b"a = 1\nname = \"W\xe9ng\"\n".to_vec()).unwrap_err();
        assert_eq!(e.line_col, Some((2, 10)), "{e:?}");
        assert!(e.message.contains("`\\xE9ng\"`"), "{}", e.message);
        assert_eq!(utf8_text(b"ok".to_vec()).unwrap(), "ok");
    }
}
