//! A streaming CSV table: header by names, strictly checked rows, exact line numbers.

use super::guard::Guard;
use super::input::{Bytes, open_source};
use crate::error::{InputError, quoted};
use crate::text::quoted_bytes;
use std::path::Path;

/// A CSV table read row by row, with `N` required numeric columns, the first of which is time.
#[derive(Debug)]
pub struct TableReader<const N: usize> {
    file: String,
    names: [&'static str; N],
    reader: csv::Reader<Guard>,
    record: csv::ByteRecord,
    index: [usize; N],
    fields: usize,
    extra: Vec<String>,
    optional: Option<(&'static str, usize)>,
    optional_value: Option<f64>,
    rows: u64,
    last_time: Option<(f64, u64)>,
    header_line: u64,
}

/// The 1-based line on which `record`, just read, starts. The csv crate's own record positions do
/// not count the comment and blank lines skipped before a record, so the line is derived from the
/// reader's position after the record: the line after its terminator, minus one, minus the line
/// breaks inside quoted fields (no terminator when the input's last line has none).
fn line_of(reader: &csv::Reader<Guard>, record: &csv::ByteRecord) -> u64 {
    let end = reader.position();
    let inside = record.as_slice().iter().filter(|&&b| b == b'\n').count() as u64;
    let unterminated = reader.get_ref().ends_unterminated_at(end.byte());
    end.line()
        .saturating_sub(inside + u64::from(!unterminated))
        .max(1)
}

impl<const N: usize> TableReader<N> {
    /// Opens `path` (named `file` in errors) and reads its header.
    pub fn open(path: &Path, file: &str, names: [&'static str; N]) -> Result<Self, InputError> {
        Self::open_with(path, file, names, None)
    }

    /// As [`TableReader::open`], with an optional numeric column `optional` (read by
    /// [`TableReader::optional_value`]). When that column is present, times need only not
    /// decrease (the caller checks the rest, e.g. strictly increasing per track).
    pub fn open_with(
        path: &Path,
        file: &str,
        names: [&'static str; N],
        optional: Option<&'static str>,
    ) -> Result<Self, InputError> {
        let (bytes, _) = open_source(path)
            .map_err(|e| InputError::file(file, format!("cannot open the file: {e}")))?;
        Self::from_reader(bytes, file, names, optional)
    }

    /// As [`TableReader::open_with`], reading `bytes` (a file, a pipe, standard input, an
    /// [`super::Input`]; see [`open_source`]).
    pub fn from_reader(
        bytes: Bytes,
        file: &str,
        names: [&'static str; N],
        optional: Option<&'static str>,
    ) -> Result<Self, InputError> {
        // Records end at `\n` only (a `\r` before it is trimmed with the last field), so that line
        // numbers can be derived from the reader's position after each record (see `line_of`).
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .terminator(csv::Terminator::Any(b'\n'))
            .comment(Some(b'#'))
            .buffer_capacity(super::guard::READ_CHUNK)
            .from_reader(Guard::new(bytes));
        let mut header = csv::ByteRecord::new();
        let expected = names.join(",");
        let got = reader
            .read_byte_record(&mut header)
            .map_err(|e| csv_error(file, e))?;
        if !got || header.iter().all(|f| f.trim_ascii().is_empty()) {
            return Err(InputError::at(
                file,
                1,
                format!("the file is empty; expected a header row `{expected}` and data rows"),
            ));
        }
        let header_line = line_of(&reader, &header);
        reader.get_ref().record_ends(reader.position());
        let raw = header.as_slice();
        if raw.contains(&0) {
            return Err(InputError::at(
                file,
                header_line,
                "the file holds NUL bytes: it is not CSV text (a binary file, or UTF-16 text: \
                 save it as UTF-8)",
            ));
        }
        if raw.trim_ascii_end().contains(&b'\r') {
            return Err(InputError::at(
                file,
                header_line,
                "a carriage return (\\r) not followed by a line break: the lines of this file \
                 end with CR alone (classic Mac OS); convert them to LF or CRLF line ends",
            ));
        }
        let shown = quoted_bytes(&header.iter().collect::<Vec<_>>().join(&b',')[..]);
        let found: Vec<String> = header
            .iter()
            .map(|f| String::from_utf8_lossy(f.trim_ascii()).into_owned())
            .collect();
        let looks_like_data = found.iter().all(|f| f.parse::<f64>().is_ok());
        let mut index = [0usize; N];
        for (k, name) in names.iter().enumerate() {
            let at: Vec<usize> = (0..found.len()).filter(|&i| found[i] == *name).collect();
            match at.as_slice() {
                [i] => index[k] = *i,
                [] => {
                    let message = if looks_like_data {
                        format!(
                            "the first row must be a header naming the columns `{expected}` \
                             (in any order); it looks like data: `{shown}`"
                        )
                    } else {
                        format!(
                            "missing column `{name}` in the header `{shown}`; the columns must \
                             be `{expected}` (in any order, extra columns are ignored)"
                        )
                    };
                    return Err(InputError::at(file, header_line, message));
                }
                _ => {
                    return Err(InputError::at(
                        file,
                        header_line,
                        format!("column `{name}` appears {} times in the header", at.len()),
                    ));
                }
            }
        }
        let mut optional_at = None;
        if let Some(name) = optional {
            let at: Vec<usize> = (0..found.len()).filter(|&i| found[i] == name).collect();
            match at.as_slice() {
                [] => {}
                [i] => optional_at = Some((name, *i)),
                _ => {
                    return Err(InputError::at(
                        file,
                        header_line,
                        format!("column `{name}` appears {} times in the header", at.len()),
                    ));
                }
            }
        }
        let extra = found
            .iter()
            .enumerate()
            .filter(|(i, _)| !index.contains(i) && optional_at.is_none_or(|(_, o)| o != *i))
            .map(|(_, f)| f.clone())
            .collect();
        Ok(Self {
            file: file.to_string(),
            names,
            reader,
            record: csv::ByteRecord::new(),
            index,
            fields: found.len(),
            extra,
            optional: optional_at,
            optional_value: None,
            rows: 0,
            last_time: None,
            header_line,
        })
    }

    /// The file's name as used in errors.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// Header columns that are not used.
    pub fn extra_columns(&self) -> &[String] {
        &self.extra
    }

    /// The optional column's value in the row just read (`None` when the file has no such
    /// column).
    pub fn optional_value(&self) -> Option<f64> {
        self.optional_value
    }

    /// Whether the optional column is present.
    pub fn has_optional(&self) -> bool {
        self.optional.is_some()
    }

    /// Data rows read so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Bytes consumed so far.
    pub fn bytes_read(&self) -> u64 {
        self.reader.position().byte()
    }

    /// The next row: its line and the required columns' values in the order of `names`; `None` at
    /// the end. A file with a header and no data rows is an error.
    pub fn next_row(&mut self) -> Result<Option<(u64, [f64; N])>, InputError> {
        let more = loop {
            let more = self
                .reader
                .read_byte_record(&mut self.record)
                .map_err(|e| csv_error(&self.file, e))?;
            self.reader.get_ref().record_ends(self.reader.position());
            // A line of spaces reads as one empty field: skip it like a blank line.
            if !(more && self.record.len() == 1 && self.record[0].trim_ascii().is_empty()) {
                break more;
            }
        };
        if !more {
            if self.rows == 0 {
                return Err(InputError::at(
                    &self.file,
                    self.header_line + 1,
                    format!(
                        "no data rows after the header (the file is empty of data; expected rows of `{}`)",
                        self.names.join(",")
                    ),
                ));
            }
            return Ok(None);
        }
        let line = line_of(&self.reader, &self.record);
        if self.record.len() != self.fields {
            return Err(InputError::at(
                &self.file,
                line,
                format!(
                    "{} fields, but the header has {}",
                    self.record.len(),
                    self.fields
                ),
            ));
        }
        let mut values = [0.0; N];
        for (k, v) in values.iter_mut().enumerate() {
            *v = parse_number(&self.record[self.index[k]])
                .map_err(|m| InputError::at(&self.file, line, m).column(self.names[k]))?;
        }
        if let Some((name, i)) = self.optional {
            self.optional_value = Some(
                parse_number(&self.record[i])
                    .map_err(|m| InputError::at(&self.file, line, m).column(name))?,
            );
        }
        if let Some((t, l)) = self.last_time {
            if self.optional.is_none() && values[0] <= t {
                return Err(InputError::at(
                    &self.file,
                    line,
                    format!(
                        "time {} s is not after {t} s of line {l}; times must increase strictly",
                        values[0]
                    ),
                )
                .column(self.names[0]));
            }
            if values[0] < t {
                return Err(InputError::at(
                    &self.file,
                    line,
                    format!(
                        "time {} s is before {t} s of line {l}; rows must be in time order",
                        values[0]
                    ),
                )
                .column(self.names[0]));
            }
        }
        self.last_time = Some((values[0], line));
        self.rows += 1;
        Ok(Some((line, values)))
    }
}

/// Powers of ten that are exact in `f64`.
const POW10: [f64; 16] = [
    1.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// The common case of a plain decimal (`-123.456`: optional sign, at most 15 digits, at most one
/// point) parsed exactly: the digits form an integer below 2⁵³ and the divisor is an exact power
/// of ten, so the one division is correctly rounded, as `str::parse` would give. `None` for
/// anything else (exponents, more digits, ...), which goes to `str::parse`.
fn parse_plain_decimal(b: &[u8]) -> Option<f64> {
    let (negative, digits) = match b.first()? {
        b'-' => (true, &b[1..]),
        b'+' => (false, &b[1..]),
        _ => (false, b),
    };
    let mut mantissa = 0u64;
    let mut count = 0usize;
    let mut decimals = None;
    for (i, &c) in digits.iter().enumerate() {
        match c {
            b'0'..=b'9' => {
                count += 1;
                // Checked before the product: more digits would overflow (found by fuzzing).
                if count > 15 {
                    return None;
                }
                mantissa = mantissa * 10 + u64::from(c - b'0');
            }
            b'.' if decimals.is_none() => decimals = Some(digits.len() - i - 1),
            _ => return None,
        }
    }
    if count == 0 || count > 15 {
        return None;
    }
    let v = mantissa as f64 / POW10[decimals.unwrap_or(0)];
    Some(if negative { -v } else { v })
}

/// Parses one field (spaces around it allowed) as a finite number; the error message quotes it.
pub fn parse_number(field: &[u8]) -> Result<f64, String> {
    let field = field.trim_ascii();
    if let Some(v) = parse_plain_decimal(field) {
        return Ok(v);
    }
    let text = std::str::from_utf8(field).map_err(|_| {
        format!(
            "`{}` is not UTF-8 text (a Latin-1 file? save it as UTF-8)",
            quoted_bytes(field)
        )
    })?;
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("`{}` is not a finite number", quoted(text))),
        Err(_) if text.is_empty() => Err("the value is missing".to_string()),
        Err(_) => Err(format!("`{}` is not a number", quoted(text))),
    }
}

fn csv_error(file: &str, e: csv::Error) -> InputError {
    if let csv::ErrorKind::Io(io) = e.kind()
        && let Some(refused) = super::guard::Refused::of(io)
    {
        return InputError::at(file, refused.line, refused.message());
    }
    let line = e.position().map(|p| p.line());
    let message = match e.kind() {
        csv::ErrorKind::Io(io) => format!("cannot read the file: {io}"),
        _ => format!("malformed CSV: {e}"),
    };
    match line {
        Some(l) => InputError::at(file, l, message),
        None => InputError::file(file, message),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_decimals_parse_exactly_like_std() {
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        for _ in 0..50_000 {
            let digits = (next() % 15 + 1) as usize;
            let point = (next() % (digits as u64 + 2)) as usize;
            let mut s = String::new();
            if next() % 2 == 0 {
                s.push('-');
            }
            for i in 0..digits {
                if i == point {
                    s.push('.');
                }
                s.push(char::from(b'0' + (next() % 10) as u8));
            }
            let ours = parse_number(s.as_bytes()).unwrap();
            let theirs: f64 = s.parse().unwrap();
            assert_eq!(ours.to_bits(), theirs.to_bits(), "{s}");
        }
        for s in ["1.", ".5", "+3", "-0.0", "007", " 2.5 "] {
            let ours = parse_number(s.as_bytes()).unwrap();
            let theirs: f64 = s.trim().parse().unwrap();
            assert_eq!(ours.to_bits(), theirs.to_bits(), "{s}");
        }
        for s in [
            "1e3",
            "1234567890.1234567",
            "-1.5E-3",
            "123456789012345678901234567890",
            "0.00000000000000000000000000001",
        ] {
            assert_eq!(
                parse_number(s.as_bytes()).unwrap(),
                s.parse::<f64>().unwrap()
            );
        }
        for s in ["", ".", "-", "1.2.3", "1,5", "0x10", "--1"] {
            assert!(parse_number(s.as_bytes()).is_err(), "{s}");
        }
    }
}
