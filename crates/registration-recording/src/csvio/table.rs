//! A streaming CSV table: header by names, strictly checked rows, exact line numbers.

use super::format::{ColumnChoice, Quantity, TableFormat, Unit, parse_iso8601};
use super::guard::Guard;
use super::input::{Bytes, open_source};
use crate::error::{InputError, quoted};
use crate::rows::TimeOrder;
use crate::text::quoted_bytes;
use std::path::Path;

/// A CSV table read row by row, with `N` required columns (quantities), the first of which is
/// time, converted to the reader's units as a [`TableFormat`] says.
#[derive(Debug)]
pub struct TableReader<const N: usize> {
    file: String,
    /// The header each quantity is read from.
    headers: [String; N],
    units: [Unit; N],
    /// The canonical headers, for messages.
    canonical: [&'static str; N],
    reader: csv::Reader<Guard>,
    record: csv::ByteRecord,
    index: [usize; N],
    fields: usize,
    extra: Vec<String>,
    optional: Option<(String, usize)>,
    optional_value: Option<f64>,
    filter: Vec<(usize, String)>,
    filtered: u64,
    offset_s: f64,
    rows: u64,
    order: TimeOrder,
    header_line: u64,
}

/// The 1-based line on which `record`, just read, starts. The csv crate's own record positions do
/// not count the comment and blank lines skipped before a record, so the line is derived from the
/// reader's position after the record: the line after its terminator, minus one, minus the line
/// breaks inside quoted fields (no terminator when the input's last line has none).
pub(super) fn line_of(reader: &csv::Reader<Guard>, record: &csv::ByteRecord) -> u64 {
    let end = reader.position();
    let inside = record.as_slice().iter().filter(|&&b| b == b'\n').count() as u64;
    let unterminated = reader.get_ref().ends_unterminated_at(end.byte());
    end.line()
        .saturating_sub(inside + u64::from(!unterminated))
        .max(1)
}

/// A CSV reader of `bytes` as every table is read. Records end at `\n` only (a `\r` before it is
/// trimmed with the last field), so that line numbers can be derived from the reader's position
/// after each record (see [`line_of`]).
pub(super) fn csv_reader(bytes: Bytes) -> csv::Reader<Guard> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .terminator(csv::Terminator::Any(b'\n'))
        .comment(Some(b'#'))
        .buffer_capacity(super::guard::READ_CHUNK)
        .from_reader(Guard::new(bytes))
}

/// A table's header row.
pub(super) struct Header {
    /// The column names, spaces around them trimmed.
    pub found: Vec<String>,
    /// The row as written, quoted for messages.
    pub shown: String,
    /// Its line.
    pub line: u64,
}

/// Opens a CSV reader of `bytes` and reads its header row, refusing an empty file (`expected`
/// names the header it should have), NUL bytes and CR-only line ends.
pub(super) fn read_header(
    bytes: Bytes,
    file: &str,
    expected: &str,
) -> Result<(csv::Reader<Guard>, Header), InputError> {
    let mut reader = csv_reader(bytes);
    let mut header = csv::ByteRecord::new();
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
    let found = header
        .iter()
        .map(|f| String::from_utf8_lossy(f.trim_ascii()).into_owned())
        .collect();
    Ok((
        reader,
        Header {
            found,
            shown,
            line: header_line,
        },
    ))
}

/// Where `q` is in the header `found`, and its unit, as `choice` says (see [`super::format`]).
/// `Ok(None)`: absent (an error for a required quantity, decided by the caller).
fn resolve(
    found: &[String],
    q: Quantity,
    choice: &ColumnChoice,
) -> Result<Option<(usize, String, Unit)>, String> {
    let positions =
        |name: &str| -> Vec<usize> { (0..found.len()).filter(|&i| found[i] == name).collect() };
    let (at, name, suffix_unit) = match &choice.header {
        Some(h) => match positions(h).as_slice() {
            [i] => (*i, h.clone(), q.unit_of_header(h)),
            [] => {
                return Err(format!(
                    "missing column `{}` (columns.{} in the configuration)",
                    quoted(h),
                    q.key()
                ));
            }
            more => {
                return Err(format!(
                    "column `{}` appears {} times in the header",
                    quoted(h),
                    more.len()
                ));
            }
        },
        None => {
            let mut hits = Vec::new();
            for (h, u) in q.headers() {
                match positions(h).as_slice() {
                    [] => {}
                    [i] => hits.push((*i, h.to_string(), Some(*u))),
                    more => {
                        return Err(format!(
                            "column `{h}` appears {} times in the header",
                            more.len()
                        ));
                    }
                }
            }
            match hits.len() {
                0 => return Ok(None),
                1 => hits.remove(0),
                _ => {
                    let names: Vec<String> = hits.iter().map(|h| format!("`{}`", h.1)).collect();
                    return Err(format!(
                        "columns {} all give the {}: keep one, or name the one to use with \
                         columns = {{ {} = \"...\" }} in the configuration",
                        names.join(" and "),
                        q.key(),
                        q.key()
                    ));
                }
            }
        }
    };
    let unit = choice.unit.or(suffix_unit).unwrap_or(q.headers()[0].1);
    Ok(Some((at, name, unit)))
}

impl<const N: usize> TableReader<N> {
    /// Opens `path` (named `file` in errors) and reads its header: the `quantities`, an optional
    /// numeric one (read by [`TableReader::optional_value`]; when present, times need only not
    /// decrease: the caller checks the rest, e.g. strictly increasing per track), as `format`
    /// says.
    pub fn open(
        path: &Path,
        file: &str,
        quantities: [Quantity; N],
        optional: Option<Quantity>,
        format: &TableFormat,
    ) -> Result<Self, InputError> {
        let (bytes, _) = open_source(path)
            .map_err(|e| InputError::file(file, format!("cannot open the file: {e}")))?;
        Self::from_reader(bytes, file, quantities, optional, format)
    }

    /// As [`TableReader::open`], reading `bytes` (a file, a pipe, standard input, an
    /// [`super::Input`]; see [`open_source`]).
    pub fn from_reader(
        bytes: Bytes,
        file: &str,
        quantities: [Quantity; N],
        optional: Option<Quantity>,
        format: &TableFormat,
    ) -> Result<Self, InputError> {
        let canonical = quantities.map(|q| q.headers()[0].0);
        let expected = canonical.join(",");
        let (reader, header) = read_header(bytes, file, &expected)?;
        let Header {
            found,
            shown,
            line: header_line,
        } = header;
        let looks_like_data = found.iter().all(|f| f.parse::<f64>().is_ok());
        let at_header = |m: String| InputError::at(file, header_line, m);
        let mut index = [0usize; N];
        let mut headers: [String; N] = std::array::from_fn(|_| String::new());
        let mut units = [Unit::Scaled(1.0); N];
        for (k, q) in quantities.iter().enumerate() {
            match resolve(&found, *q, &format.choice(*q)).map_err(at_header)? {
                Some((i, name, unit)) => (index[k], headers[k], units[k]) = (i, name, unit),
                None if looks_like_data => {
                    return Err(at_header(format!(
                        "the first row must be a header naming the columns `{expected}` \
                         (in any order); it looks like data: `{shown}`"
                    )));
                }
                None => {
                    let others: Vec<String> = q.headers()[1..]
                        .iter()
                        .map(|(h, _)| format!("`{h}`"))
                        .collect();
                    return Err(at_header(format!(
                        "missing column `{}` in the header `{shown}`; the columns must be \
                         `{expected}` (in any order, extra columns are ignored; in other units: \
                         {}; or map yours with columns = {{ {} = \"...\" }})",
                        canonical[k],
                        others.join(", "),
                        q.key()
                    )));
                }
            }
        }
        let optional = match optional {
            Some(q) => resolve(&found, q, &format.choice(q))
                .map_err(at_header)?
                .map(|(i, name, _)| (name, i)),
            None => None,
        };
        let mut filter = Vec::with_capacity(format.filter.len());
        for (column, value) in &format.filter {
            let at: Vec<usize> = (0..found.len()).filter(|&i| found[i] == *column).collect();
            match at.as_slice() {
                [i] => filter.push((*i, value.clone())),
                [] => {
                    return Err(at_header(format!(
                        "the filter's column `{}` is not in the header `{shown}`",
                        quoted(column)
                    )));
                }
                more => {
                    return Err(at_header(format!(
                        "the filter's column `{}` appears {} times in the header",
                        quoted(column),
                        more.len()
                    )));
                }
            }
        }
        let extra = found
            .iter()
            .enumerate()
            .filter(|(i, _)| {
                !index.contains(i)
                    && optional.as_ref().is_none_or(|(_, o)| o != i)
                    && !filter.iter().any(|(f, _)| f == i)
            })
            .map(|(_, f)| f.clone())
            .collect();
        Ok(Self {
            file: file.to_string(),
            headers,
            units,
            canonical,
            reader,
            record: csv::ByteRecord::new(),
            index,
            fields: found.len(),
            extra,
            optional,
            optional_value: None,
            filter,
            filtered: 0,
            offset_s: -format.clock_offset_s,
            rows: 0,
            order: TimeOrder::default(),
            header_line,
        })
    }

    /// The file's name as used in errors.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The header the `k`-th quantity is read from (to name it in errors).
    pub fn header(&self, k: usize) -> &str {
        &self.headers[k]
    }

    /// The unit the `k`-th quantity is read in.
    pub fn unit(&self, k: usize) -> Unit {
        self.units[k]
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

    /// The optional column's header, when the file has it.
    pub fn optional_header(&self) -> Option<&str> {
        self.optional.as_ref().map(|(n, _)| n.as_str())
    }

    /// Whether the optional column is present.
    pub fn has_optional(&self) -> bool {
        self.optional.is_some()
    }

    /// Data rows read so far (those the filter skipped not counted).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Rows skipped by the filter so far.
    pub fn filtered(&self) -> u64 {
        self.filtered
    }

    /// Bytes consumed so far.
    pub fn bytes_read(&self) -> u64 {
        self.reader.position().byte()
    }

    /// The next row: its line and the required quantities' values in order, converted
    /// (seconds with the time offset added, metres, degrees); `None` at the end. A file with a
    /// header and no data rows (after the filter) is an error.
    pub fn next_row(&mut self) -> Result<Option<(u64, [f64; N])>, InputError> {
        let (more, line) = loop {
            let more = self
                .reader
                .read_byte_record(&mut self.record)
                .map_err(|e| csv_error(&self.file, e))?;
            self.reader.get_ref().record_ends(self.reader.position());
            // A line of spaces reads as one empty field: skip it like a blank line.
            if more && self.record.len() == 1 && self.record[0].trim_ascii().is_empty() {
                continue;
            }
            if !more {
                break (false, 0);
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
            let record = &self.record;
            if self
                .filter
                .iter()
                .all(|(i, v)| record[*i].trim_ascii() == v.as_bytes())
            {
                break (true, line);
            }
            self.filtered += 1;
        };
        if !more {
            if self.rows == 0 {
                let kept = if self.filtered > 0 {
                    format!(" ({} rows skipped by the filter)", self.filtered)
                } else {
                    String::new()
                };
                return Err(InputError::at(
                    &self.file,
                    self.header_line + 1,
                    format!(
                        "no data rows after the header{kept} (expected rows of `{}`)",
                        self.canonical.join(",")
                    ),
                ));
            }
            return Ok(None);
        }
        let mut values = [0.0; N];
        for (k, v) in values.iter_mut().enumerate() {
            let field = &self.record[self.index[k]];
            *v = match self.units[k] {
                Unit::Scaled(f) => parse_number(field).map(|x| x * f),
                Unit::UnixSeconds => parse_number(field),
                Unit::Iso8601 => parse_time_text(field),
            }
            .map_err(|m| InputError::at(&self.file, line, m).column(&self.headers[k]))?;
        }
        values[0] += self.offset_s;
        if let Some((name, i)) = &self.optional {
            self.optional_value = Some(
                parse_number(&self.record[*i])
                    .map_err(|m| InputError::at(&self.file, line, m).column(name))?,
            );
        }
        self.order.check(
            &self.file,
            &self.headers[0],
            line,
            values[0],
            self.optional.is_none(),
        )?;
        self.rows += 1;
        Ok(Some((line, values)))
    }
}

/// An ISO 8601 field (spaces around it allowed) as Unix seconds.
fn parse_time_text(field: &[u8]) -> Result<f64, String> {
    let field = field.trim_ascii();
    let text = std::str::from_utf8(field).map_err(|_| {
        format!(
            "`{}` is not UTF-8 text (a Latin-1 file? save it as UTF-8)",
            quoted_bytes(field)
        )
    })?;
    if text.is_empty() {
        return Err("the value is missing".to_string());
    }
    parse_iso8601(text)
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

pub(super) fn csv_error(file: &str, e: csv::Error) -> InputError {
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
