//! Where in a scenario file something is: key paths, lines and columns.

/// One step of a key path.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Step {
    Key(&'static str),
    Index(usize),
}

/// A problem of a scenario: where (key path) and what.
pub(super) struct Problem {
    pub(super) path: Vec<Step>,
    pub(super) message: String,
}

pub(super) fn path_string(path: &[Step]) -> String {
    let mut s = String::new();
    for p in path {
        match p {
            Step::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Span of a key path in the document, by walking the spanned parse tree.
pub(super) fn span_of(text: &str, path: &[Step]) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let mut start = None;
    let mut value: Option<&toml::Spanned<DeValue<'_>>> = None;
    for step in path {
        match step {
            Step::Key(k) => {
                let t = match value {
                    None => table,
                    Some(v) => match v.get_ref() {
                        DeValue::Table(t) => t,
                        _ => return start,
                    },
                };
                let (key, v) = t.iter().find(|(key, _)| key.get_ref().as_ref() == *k)?;
                start = Some(key.span().start);
                value = Some(v);
                table = t;
            }
            Step::Index(i) => {
                let v = value?;
                match v.get_ref() {
                    DeValue::Array(a) => {
                        let item = a.get(*i)?;
                        start = Some(item.span().start);
                        value = Some(item);
                    }
                    _ => return start,
                }
            }
        }
    }
    start
}

/// The dotted key (`ships[1].radar.sigma_range_m`, `scans`) whose value is at byte `offset` of a
/// TOML text, for parse errors that give a position but no key: the table header above the line
/// (arrays of tables indexed by their count so far) and the last `key =` before the position on
/// its line (with the key of an inline table it sits in). `None` when there is no `key =` there.
pub fn toml_key_at(text: &str, offset: usize) -> Option<String> {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let prefix = &text[line_start..offset];
    let ident = |s: &str| -> Option<String> {
        let s = s.trim_end();
        // After the last character that cannot be in a bare key (any width: found by fuzzing).
        let start = s
            .char_indices()
            .rev()
            .find(|(_, c)| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
            .map_or(0, |(i, c)| i + c.len_utf8());
        (start < s.len()).then(|| s[start..].to_string())
    };
    let line_end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let whole_line = text[line_start..line_end].trim();
    let mut key = match prefix.rfind('=') {
        Some(eq) => {
            let mut key = ident(&prefix[..eq])?;
            if let Some(brace) = prefix[..eq].rfind('{')
                && let Some(outer_eq) = prefix[..brace].rfind('=')
                && let Some(outer) = ident(&prefix[..outer_eq])
            {
                key = format!("{outer}.{key}");
            }
            key
        }
        // A table header given twice: the table is the key.
        None if whole_line.starts_with('[') => {
            let name = whole_line.split(']').next()?.trim_start_matches('[').trim();
            return (!name.is_empty()).then(|| name.to_string());
        }
        // The position is at a key itself (a duplicate key): the key up to its `=`.
        None => ident(text[offset..line_end].split('=').next()?)?,
    };
    let mut table = String::new();
    let mut arrays: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for line in text[..line_start].lines() {
        let t = line.split('#').next().unwrap_or("").trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
            let name = name.trim().to_string();
            let n = arrays.entry(name.clone()).or_insert(0);
            table = format!("{name}[{n}]");
            *n += 1;
        } else if let Some(name) = t.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
            let name = name.trim();
            // A sub-table of the last array entry (`[ships.radar]` after `[[ships]]`).
            table = match name.split_once('.') {
                Some((head, rest)) if arrays.contains_key(head) => {
                    format!("{head}[{}].{rest}", arrays[head] - 1)
                }
                _ => name.to_string(),
            };
        }
    }
    if !table.is_empty() {
        key = format!("{table}.{key}");
    }
    Some(key)
}

/// Where a TOML parse error is (line and column), the key it concerns when one can be found
/// ([`toml_key_at`]), and its message with the input it quotes made safe
/// ([`registration_recording::shortened`]) and a hint for duplicate keys.
pub fn toml_error_parts(
    text: &str,
    e: &toml::de::Error,
) -> (Option<(u64, u64)>, Option<String>, String) {
    let mut message = registration_recording::shortened(e.message().trim());
    if message.starts_with("duplicate key") {
        message.push_str(": each key may be given once in a table");
    }
    match e.span() {
        Some(s) => (
            Some(registration_recording::line_col(text, s.start)),
            toml_key_at(text, s.start).map(|k| registration_recording::quoted(&k)),
            message,
        ),
        None => (None, None, message),
    }
}
