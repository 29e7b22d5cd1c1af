//! The configuration's keys and comments, and the summary printed, from what was inferred.

use crate::error::InputError;
use registration_recording::csvio::Quantity;
use registration_recording::csvio::infer::{InferredTable, NmeaSummary};
use std::fmt::Write as _;
use std::path::Path;

pub(super) fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// A TOML key: bare when it can be, else quoted.
pub(super) fn toml_key(k: &str) -> String {
    if !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        k.to_string()
    } else {
        toml_string(k)
    }
}

/// A path as a TOML string, with `/` separators.
pub(super) fn toml_path(p: &Path) -> Result<String, InputError> {
    let s = p.to_str().ok_or_else(|| {
        InputError::file(
            p.display().to_string(),
            "the path is not UTF-8: a configuration cannot name it",
        )
    })?;
    Ok(toml_string(&s.replace('\\', "/")))
}

/// One line of a comment, no line breaks inside.
pub(super) fn one_line(s: &str) -> String {
    s.replace(['\n', '\r'], " ")
}

/// The `columns`, `units` maps and comments of one table, keys prefixed `prefix`.
pub(super) fn table_keys(s: &mut String, t: &InferredTable, prefix: &str) {
    for c in &t.columns {
        let _ = writeln!(
            s,
            "# {}: `{}` in {}: {}",
            c.quantity.key(),
            one_line(&c.header),
            c.unit_name,
            one_line(&c.reason)
        );
    }
    for h in &t.ignored {
        let _ = writeln!(s, "# `{}`: not used", one_line(h));
    }
    let columns: Vec<String> = t
        .columns
        .iter()
        .filter(|c| c.needs_map)
        .map(|c| format!("{} = {}", c.quantity.key(), toml_string(&c.header)))
        .collect();
    if !columns.is_empty() {
        let _ = writeln!(s, "{prefix}columns = {{ {} }}", columns.join(", "));
    }
    let units: Vec<String> = t
        .columns
        .iter()
        .filter(|c| c.needs_unit && c.quantity != Quantity::Track)
        .map(|c| format!("{} = \"{}\"", c.quantity.key(), c.unit_name))
        .collect();
    if !units.is_empty() {
        let _ = writeln!(s, "{prefix}units = {{ {} }}", units.join(", "));
    }
    for f in &t.flags {
        let seen: Vec<String> = f
            .values
            .iter()
            .map(|(v, n)| format!("{} ({n} rows)", toml_string(v)))
            .collect();
        let _ = writeln!(
            s,
            "# `{}` looks like a quality flag ({}); values seen: {}.\n# To keep only the good \
             rows, uncomment and set the value they hold:\n# {prefix}filter = {{ {} = \"...\" }}",
            one_line(&f.header),
            one_line(&f.reason),
            one_line(&seen.join(", ")),
            toml_key(&f.header)
        );
    }
}

pub(super) fn sampled(rows: usize, complete: bool) -> String {
    if complete {
        format!("all {rows} rows looked at")
    } else {
        format!("the first {rows} rows looked at")
    }
}

pub(super) fn nmea_line(n: &NmeaSummary) -> String {
    let kinds: Vec<String> = n
        .sentences
        .iter()
        .map(|(k, c)| format!("{k} {c}"))
        .collect();
    let every = n
        .median_interval_s
        .map_or(String::new(), |i| format!(", one every {i} s"));
    format!(
        "NMEA 0183 log (sentences {}; {} fixes{every} in the {} lines looked at): GGA fixes dated \
         by RMC/ZDA, height ellipsoidal = GGA altitude + geoid separation, times Unix seconds",
        kinds.join(", "),
        n.fixes,
        n.lines
    )
}

pub(super) fn summary_table(s: &mut String, what: &str, t: &InferredTable) {
    let _ = writeln!(
        s,
        "  {what} {} (comma-separated; {}):",
        t.file,
        sampled(t.rows, t.complete)
    );
    for c in &t.columns {
        let _ = writeln!(
            s,
            "    {:<10} `{}` in {}: {}",
            c.quantity.key(),
            c.header,
            c.unit_name,
            c.reason
        );
    }
    for f in &t.flags {
        let seen: Vec<String> = f
            .values
            .iter()
            .map(|(v, n)| format!("\"{v}\" ({n})"))
            .collect();
        let _ = writeln!(
            s,
            "    {:<10} `{}`: {}; values {}: set its filter in the configuration",
            "flag?",
            f.header,
            f.reason,
            seen.join(", ")
        );
    }
    for h in &t.ignored {
        let _ = writeln!(s, "    {:<10} `{h}`", "not used");
    }
}
