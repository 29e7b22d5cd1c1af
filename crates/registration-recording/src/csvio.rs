//! Streaming CSV tables with a header row: radar plots and navigation fixes (the `csv` feature).
//!
//! Columns are found by their header names, in any order; extra columns are ignored (and listed by
//! [`TableReader::extra_columns`], so that the caller can say so). Every value must be a finite
//! number; the first column (`time_s`) must increase strictly from row to row. Lines starting with
//! `#` are comments, blank lines are skipped, and spaces around values are allowed (trimmed in
//! place). One [`csv::ByteRecord`] is reused for every row: reading allocates nothing per row.

use crate::error::{InputError, quoted};
use crate::located::Plot;
use crate::nav::NavFix;
use registration_sensor::Measurement;
use std::collections::HashMap;
use std::fs::File;
use std::path::Path;

/// The columns of a radar plot file.
pub const PLOT_COLUMNS: [&str; 4] = ["time_s", "range_m", "azimuth_deg", "elevation_deg"];
/// The columns of a navigation file.
pub const NAV_COLUMNS: [&str; 4] = ["time_s", "lat_deg", "lon_deg", "height_m"];

/// A CSV table read row by row, with `N` required numeric columns, the first of which is time.
#[derive(Debug)]
pub struct TableReader<const N: usize> {
    file: String,
    names: [&'static str; N],
    reader: csv::Reader<File>,
    record: csv::ByteRecord,
    index: [usize; N],
    fields: usize,
    extra: Vec<String>,
    optional: Option<(&'static str, usize)>,
    optional_value: Option<f64>,
    rows: u64,
    last_time: Option<(f64, u64)>,
    header_line: u64,
    size: u64,
    ends_with_newline: bool,
}

/// The 1-based line on which `record`, just read, starts. The csv crate's own record positions do
/// not count the comment and blank lines skipped before a record, so the line is derived from the
/// reader's position after the record: the line after its terminator, minus one, minus the line
/// breaks inside quoted fields (none without the terminator when the file's last line has none).
fn line_of<R: std::io::Read>(
    reader: &csv::Reader<R>,
    record: &csv::ByteRecord,
    size: u64,
    ends_with_newline: bool,
) -> u64 {
    let end = reader.position();
    let inside = record.as_slice().iter().filter(|&&b| b == b'\n').count() as u64;
    let unterminated = !ends_with_newline && end.byte() >= size;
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
        let open_error =
            |e: std::io::Error| InputError::file(file, format!("cannot open the file: {e}"));
        let mut handle = File::open(path).map_err(open_error)?;
        let size = handle.metadata().map_err(open_error)?.len();
        let ends_with_newline = size == 0 || {
            use std::io::{Read, Seek, SeekFrom};
            let mut last = [0u8];
            handle.seek(SeekFrom::End(-1)).map_err(open_error)?;
            handle.read_exact(&mut last).map_err(open_error)?;
            handle.seek(SeekFrom::Start(0)).map_err(open_error)?;
            last[0] == b'\n'
        };
        // Records end at `\n` only (a `\r` before it is trimmed with the last field), so that line
        // numbers can be derived from the reader's position after each record (see `line_of`).
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .terminator(csv::Terminator::Any(b'\n'))
            .comment(Some(b'#'))
            .buffer_capacity(1 << 16)
            .from_reader(handle);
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
        let header_line = line_of(&reader, &header, size, ends_with_newline);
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
                             (in any order); it looks like data: `{}`",
                            quoted(&found.join(","))
                        )
                    } else {
                        format!(
                            "missing column `{name}` in the header `{}`; the columns must be \
                             `{expected}` (in any order, extra columns are ignored)",
                            quoted(&found.join(","))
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
            size,
            ends_with_newline,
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
        let line = line_of(
            &self.reader,
            &self.record,
            self.size,
            self.ends_with_newline,
        );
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
                mantissa = mantissa * 10 + u64::from(c - b'0');
                count += 1;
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
    let text = std::str::from_utf8(field).map_err(|_| "the value is not valid UTF-8 text")?;
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("`{}` is not a finite number", quoted(text))),
        Err(_) if text.is_empty() => Err("the value is missing".to_string()),
        Err(_) => Err(format!("`{}` is not a number", quoted(text))),
    }
}

fn csv_error(file: &str, e: csv::Error) -> InputError {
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

/// Largest plot range accepted, metres (40,000 km: the heights the frames are validated to).
pub const MAX_RANGE_M: f64 = 40_000_000.0;
/// Navigation heights accepted, metres: the interval the frames' conversions are validated on
/// against PROJ (`registration-frames/tests/data`), −11 km to 40,000 km.
pub const HEIGHT_LIMITS_M: (f64, f64) = (-11_000.0, 40_000_000.0);

/// The optional track-id column of a plot file.
pub const TRACK_COLUMN: &str = "track";

/// A radar plot file: `time_s,range_m,azimuth_deg,elevation_deg`, optionally `track` (an
/// integer id of the target; rows then in non-decreasing time, strictly increasing per track).
#[derive(Debug)]
pub struct PlotReader(TableReader<4>, HashMap<u32, (f64, u64)>);

impl PlotReader {
    /// Opens a plot file.
    pub fn open(path: &Path, file: &str) -> Result<Self, InputError> {
        TableReader::open_with(path, file, PLOT_COLUMNS, Some(TRACK_COLUMN))
            .map(|t| Self(t, HashMap::new()))
    }
    /// The underlying table.
    pub fn table(&self) -> &TableReader<4> {
        &self.0
    }
    /// The next plot. Refuses negative ranges and elevations outside \[−90°, 90°\]; any finite
    /// azimuth is accepted and wrapped into \[0°, 360°).
    pub fn next_plot(&mut self) -> Result<Option<Plot>, InputError> {
        let Some((line, [t, r, az, el])) = self.0.next_row()? else {
            return Ok(None);
        };
        if !(r > 0.0 && r <= MAX_RANGE_M) {
            return Err(InputError::at(
                self.0.file(),
                line,
                format!("range must be > 0 m and <= {MAX_RANGE_M} m (40,000 km), got {r} m"),
            )
            .column("range_m"));
        }
        if el.abs() > 90.0 {
            return Err(InputError::at(
                self.0.file(),
                line,
                format!("elevation must be within [-90, 90] degrees, got {el}"),
            )
            .column("elevation_deg"));
        }
        let measurement = Measurement::from_degrees(r, az, el).map_err(|e| {
            InputError::at(self.0.file(), line, format!("invalid measurement: {e}"))
        })?;
        let track = match self.0.optional_value() {
            None => 0,
            Some(v) => {
                if !(v >= 0.0 && v <= u32::MAX as f64 && v.fract() == 0.0) {
                    return Err(InputError::at(
                        self.0.file(),
                        line,
                        format!("track must be an integer from 0 to {}, got {v}", u32::MAX),
                    )
                    .column(TRACK_COLUMN));
                }
                let track = v as u32;
                if let Some((t0, l0)) = self.1.insert(track, (t, line))
                    && t <= t0
                {
                    return Err(InputError::at(
                        self.0.file(),
                        line,
                        format!(
                            "time {t} s of track {track} is not after {t0} s of line {l0}; times \
                             must increase strictly within a track"
                        ),
                    )
                    .column("time_s"));
                }
                track
            }
        };
        Ok(Some(Plot {
            time_s: t,
            measurement,
            line,
            track,
        }))
    }
}

/// A navigation file: `time_s,lat_deg,lon_deg,height_m`.
#[derive(Debug)]
pub struct NavReader(TableReader<4>);

impl NavReader {
    /// Opens a navigation file.
    pub fn open(path: &Path, file: &str) -> Result<Self, InputError> {
        TableReader::open(path, file, NAV_COLUMNS).map(Self)
    }
    /// The underlying table.
    pub fn table(&self) -> &TableReader<4> {
        &self.0
    }
    /// The next fix. Refuses latitudes outside \[−90°, 90°\].
    pub fn next_fix(&mut self) -> Result<Option<NavFix>, InputError> {
        let Some((line, [t, lat, lon, h])) = self.0.next_row()? else {
            return Ok(None);
        };
        if lat.abs() > 90.0 {
            return Err(InputError::at(
                self.0.file(),
                line,
                format!("latitude must be within [-90, 90] degrees, got {lat}"),
            )
            .column("lat_deg"));
        }
        let (low, high) = HEIGHT_LIMITS_M;
        if !(low..=high).contains(&h) {
            return Err(InputError::at(
                self.0.file(),
                line,
                format!("height must be within [{low}, {high}] m (−11 km to 40,000 km), got {h} m"),
            )
            .column("height_m"));
        }
        Ok(Some(NavFix {
            time_s: t,
            lat_deg: lat,
            lon_deg: lon,
            height_m: h,
            line,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn file_with(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    fn read_all(text: &str) -> Result<Vec<Plot>, InputError> {
        let f = file_with(text);
        let mut r = PlotReader::open(f.path(), "p.csv")?;
        let mut out = Vec::new();
        while let Some(p) = r.next_plot()? {
            out.push(p);
        }
        Ok(out)
    }

    #[test]
    fn track_column() {
        let h = "time_s,range_m,azimuth_deg,elevation_deg,track\n";
        let ok = read_all(&format!(
            "{h}0,1000,10,1,0\n0,2000,20,2,1\n5,1000,10,1,0\n5,2000,20,2,1\n"
        ))
        .unwrap();
        assert_eq!(ok.iter().map(|p| p.track).collect::<Vec<_>>(), [0, 1, 0, 1]);
        assert!(
            read_all("time_s,range_m,azimuth_deg,elevation_deg\n0,1,2,3\n").unwrap()[0].track == 0
        );
        for (rows, what) in [
            ("0,1000,10,1,1.5\n", "track must be an integer"),
            ("0,1000,10,1,-1\n", "track must be an integer"),
            (
                "0,1000,10,1,0\n0,1000,10,1,0\n",
                "not after 0 s of line 2; times must increase strictly within a track",
            ),
            (
                "5,1000,10,1,0\n4,1000,10,1,1\n",
                "rows must be in time order",
            ),
            ("0,1000,10,1,x\n", "column `track`"),
        ] {
            let e = read_all(&format!("{h}{rows}")).unwrap_err().to_string();
            assert!(e.contains(what), "{rows}: {e}");
        }
    }

    #[test]
    fn columns_in_any_order_extra_ignored_comments_and_blanks() {
        let text = "# recorded by radar 1\nazimuth_deg, snr_db ,time_s,elevation_deg,range_m\n\
                    359.5,12,0,1.5,1000\n\n# a comment\n  1.0,13,1.5,2,1001\n";
        let f = file_with(text);
        let mut r = PlotReader::open(f.path(), "p.csv").unwrap();
        assert_eq!(r.table().extra_columns(), ["snr_db"]);
        let a = r.next_plot().unwrap().unwrap();
        assert_eq!(a.line, 3);
        assert_eq!(a.time_s, 0.0);
        assert_eq!(a.measurement.range_m(), 1000.0);
        assert!((a.measurement.azimuth_deg() - 359.5).abs() < 1e-12);
        let b = r.next_plot().unwrap().unwrap();
        assert_eq!(b.line, 6);
        assert!((b.measurement.elevation_deg() - 2.0).abs() < 1e-12);
        assert!(r.next_plot().unwrap().is_none());
    }

    #[test]
    fn line_numbers_are_exact() {
        // Comments, blank lines, lines of spaces, CRLF, a quoted field over two lines, and a last
        // line without line break.
        let text = "# c1\r\ntime_s,range_m,azimuth_deg,elevation_deg\r\n0,1,2,3\r\n\r\n# c2\n1,1,2,3\n\n\n\
                    2,1,2,3\n   \n3,1,2,3\r\n4,1,2,3\n5,1,\"2\n\",3\n6,1,2,3";
        let lines: Vec<u64> = read_all(text).unwrap().iter().map(|p| p.line).collect();
        assert_eq!(lines, [3, 6, 9, 11, 12, 13, 15]);
        let e = read_all("time_s,range_m,azimuth_deg,elevation_deg\n\n# x\n0,1,2,3\n1,x,2,3")
            .unwrap_err();
        assert_eq!(e.line, Some(5), "{e}");
        let e = read_all("\n# x\ntime_s,range_m,azimuth_deg,elevation_deg\n").unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
    }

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
        for s in ["1e3", "1234567890.1234567", "-1.5E-3"] {
            assert_eq!(
                parse_number(s.as_bytes()).unwrap(),
                s.parse::<f64>().unwrap()
            );
        }
        for s in ["", ".", "-", "1.2.3", "1,5", "0x10", "--1"] {
            assert!(parse_number(s.as_bytes()).is_err(), "{s}");
        }
    }

    #[test]
    fn azimuth_is_wrapped() {
        let p =
            read_all("time_s,range_m,azimuth_deg,elevation_deg\n0,1,-1,0\n1,1,361,0\n").unwrap();
        assert!((p[0].measurement.azimuth_deg() - 359.0).abs() < 1e-9);
        assert!((p[1].measurement.azimuth_deg() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn bad_rows_name_line_and_column() {
        let h = "time_s,range_m,azimuth_deg,elevation_deg\n";
        let cases = [
            (
                "0,1,2,3\n1,abc,2,3\n",
                3,
                Some("range_m"),
                "`abc` is not a number",
            ),
            (
                "0,1,2,3\n1,inf,2,3\n",
                3,
                Some("range_m"),
                "not a finite number",
            ),
            ("0,1,NaN,3\n", 2, Some("azimuth_deg"), "not a finite number"),
            ("0,1,2,3\n0,1,2,3\n", 3, Some("time_s"), "increase strictly"),
            ("5,1,2,3\n4,1,2,3\n", 3, Some("time_s"), "increase strictly"),
            ("0,-1,2,3\n", 2, Some("range_m"), "> 0 m"),
            ("0,0,2,3\n", 2, Some("range_m"), "> 0 m"),
            ("0,1e308,2,3\n", 2, Some("range_m"), "<= 40000000 m"),
            ("0,1,2,90.5\n", 2, Some("elevation_deg"), "[-90, 90]"),
            ("0,1,2\n", 2, None, "3 fields, but the header has 4"),
            ("0,1,,3\n", 2, Some("azimuth_deg"), "missing"),
            ("", 2, None, "no data rows"),
        ];
        for (rows, line, col, msg) in cases {
            let e = read_all(&format!("{h}{rows}")).unwrap_err();
            assert_eq!(e.line, Some(line), "{rows}: {e}");
            assert_eq!(
                e.subject,
                col.map(|c| crate::error::Subject::Column(c.into())),
                "{rows}: {e}"
            );
            assert!(e.message.contains(msg), "{rows}: {e}");
            assert!(e.to_string().starts_with("p.csv:"), "{e}");
        }
    }

    #[test]
    fn bad_headers() {
        let e = read_all("").unwrap_err();
        assert!(e.message.contains("the file is empty"), "{e}");
        assert_eq!(e.line, Some(1));
        let e = read_all("time,range_m,azimuth_deg,elevation_deg\n0,1,2,3\n").unwrap_err();
        assert!(e.message.contains("missing column `time_s`"), "{e}");
        let e = read_all("0,1,2,3\n1,1,2,3\n").unwrap_err();
        assert!(e.message.contains("looks like data"), "{e}");
        let e = read_all("time_s,time_s,range_m,azimuth_deg,elevation_deg\n").unwrap_err();
        assert!(e.message.contains("appears 2 times"), "{e}");
    }

    #[test]
    fn navigation_latitude_checked() {
        let f = file_with("time_s,lat_deg,lon_deg,height_m\n0,40,116,10\n1,91,116,10\n");
        let mut r = NavReader::open(f.path(), "n.csv").unwrap();
        assert!(r.next_fix().unwrap().is_some());
        let e = r.next_fix().unwrap_err();
        assert_eq!(e.line, Some(3));
        assert!(e.to_string().contains("column `lat_deg`"), "{e}");
    }

    #[test]
    fn navigation_height_checked() {
        for (h, ok) in [
            ("-11000", true),
            ("40000000", true),
            ("-20000000", false),
            ("5e7", false),
        ] {
            let f = file_with(&format!("time_s,lat_deg,lon_deg,height_m\n0,40,116,{h}\n"));
            let mut r = NavReader::open(f.path(), "n.csv").unwrap();
            match r.next_fix() {
                Ok(Some(_)) => assert!(ok, "{h} accepted"),
                Err(e) => {
                    assert!(!ok, "{h}: {e}");
                    assert_eq!(e.line, Some(2));
                    assert!(
                        e.to_string()
                            .contains("column `height_m`: height must be within"),
                        "{e}"
                    );
                }
                Ok(None) => panic!("no row"),
            }
        }
    }

    #[test]
    fn messages_quote_input_safely() {
        let e = read_all("time_s,range_m,azimuth_deg,elevation_deg\n0,\x1b[2J,2,3\n")
            .unwrap_err()
            .to_string();
        assert!(!e.contains('\x1b') && e.contains("\\u{1b}[2J"), "{e}");
        let long = "x".repeat(12_000);
        let e = read_all(&format!("{long}\r0,1,2,3\r"))
            .unwrap_err()
            .to_string();
        assert!(
            e.len() < 600 && e.contains("characters)"),
            "{} bytes: {}",
            e.len(),
            &e[..200]
        );
    }

    #[test]
    fn missing_file_is_named() {
        let e = PlotReader::open(Path::new("/nonexistent/x.csv"), "x.csv").unwrap_err();
        assert!(e.to_string().starts_with("x.csv: cannot open"), "{e}");
    }
}
