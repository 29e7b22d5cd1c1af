//! The bytes under the CSV parser, watched: a line (or a quoted record) longer than
//! [`MAX_LINE_BYTES`] is refused when the parser reaches it, before the rest of the input is read
//! (a file of NUL bytes, or of CR-only line ends, is one endless line); and where the input ended,
//! for exact line numbers.

use super::input::Bytes;
use std::cell::Cell;
use std::io::Read;

/// Longest line accepted, in bytes (a plot row is about 60).
pub const MAX_LINE_BYTES: u64 = 64 * 1024;

/// The parser's read size, bytes: the most it reads ahead of the record it parses.
pub(super) const READ_CHUNK: usize = 64 * 1024;

/// Why the input was refused, at which line.
#[derive(Debug)]
pub(super) struct Refused {
    pub(super) line: u64,
    what: What,
}

#[derive(Debug)]
enum What {
    LongLine { cr: bool, nul: bool },
    LongRecord,
}

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message())
    }
}

impl std::error::Error for Refused {}

impl Refused {
    /// The refusal inside an I/O error from the parser, if it is one.
    pub(super) fn of(e: &std::io::Error) -> Option<&Refused> {
        e.get_ref().and_then(|e| e.downcast_ref::<Refused>())
    }

    pub(super) fn message(&self) -> String {
        match self.what {
            What::LongLine { cr, nul } => {
                let cause = if nul {
                    "; it holds NUL bytes: this is not CSV text (a binary file, or UTF-16 text: \
                     save it as UTF-8)"
                } else if cr {
                    "; it holds carriage returns not followed by line breaks: the lines of this \
                     file end with CR alone (classic Mac OS); convert them to LF or CRLF"
                } else {
                    ""
                };
                format!(
                    "the line is longer than {MAX_LINE_BYTES} bytes, the longest allowed (rows \
                     of numbers are far shorter){cause}"
                )
            }
            What::LongRecord => format!(
                "a row starting here runs over more than {MAX_LINE_BYTES} bytes: a quoted \
                 field (`\"`) that is not closed?"
            ),
        }
    }
}

/// The reader under the CSV parser (see the module docs).
pub(super) struct Guard {
    inner: Bytes,
    bytes: u64,
    lines: u64,
    line_len: u64,
    eof: bool,
    last: Option<u8>,
    // One past the last `"` read: a long stretch without a record end is a runaway quoted field
    // only if a quote opened it (comment lines do not count).
    quote_end: u64,
    // Where the parser's last record ended (byte, line): the parser owns the guard, and tells it
    // through a shared reference.
    record_end: Cell<(u64, u64)>,
}

impl std::fmt::Debug for Guard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Guard")
            .field("bytes", &self.bytes)
            .field("lines", &self.lines)
            .finish_non_exhaustive()
    }
}

impl Guard {
    pub(super) fn new(inner: Bytes) -> Self {
        Self {
            inner,
            bytes: 0,
            lines: 0,
            line_len: 0,
            eof: false,
            last: None,
            quote_end: 0,
            record_end: Cell::new((0, 1)),
        }
    }

    /// Records where the parser's last record ended.
    pub(super) fn record_ends(&self, at: &csv::Position) {
        self.line_ends(at.byte(), at.line());
    }

    /// Records where a line reader's last line ended: byte offset after it, and the next line's
    /// number.
    pub(super) fn line_ends(&self, byte: u64, line: u64) {
        self.record_end.set((byte, line));
    }

    /// Whether a record ending at byte `end` is the input's last line, without a line break.
    pub(super) fn ends_unterminated_at(&self, end: u64) -> bool {
        self.eof && self.last != Some(b'\n') && end >= self.bytes
    }

    fn refuse(line: u64, what: What) -> std::io::Error {
        std::io::Error::other(Refused { line, what })
    }
}

impl Read for Guard {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if n == 0 {
            self.eof = !buf.is_empty();
            return Ok(0);
        }
        let chunk = &buf[..n];
        let mut line = self.lines + 1;
        let mut pieces = chunk.split(|&b| b == b'\n').peekable();
        while let Some(piece) = pieces.next() {
            let len = self.line_len + piece.len() as u64;
            if len > MAX_LINE_BYTES {
                let cr = piece.contains(&b'\r');
                let nul = piece.contains(&0);
                return Err(Self::refuse(line, What::LongLine { cr, nul }));
            }
            if pieces.peek().is_some() {
                line += 1;
                self.line_len = 0;
            } else {
                self.line_len = len;
            }
        }
        self.lines = line - 1;
        if let Some(q) = chunk.iter().rposition(|&b| b == b'"') {
            self.quote_end = self.bytes + q as u64 + 1;
        }
        self.bytes += n as u64;
        self.last = chunk.last().copied();
        // The parser reads at most one chunk ahead of the record it parses.
        let (start, start_line) = self.record_end.get();
        if self.quote_end > start
            && self.bytes.saturating_sub(start) > MAX_LINE_BYTES + READ_CHUNK as u64
        {
            return Err(Self::refuse(start_line, What::LongRecord));
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(bytes: Vec<u8>) -> Result<u64, Refused> {
        let mut g = Guard::new(Box::new(std::io::Cursor::new(bytes)));
        let mut buf = vec![0u8; READ_CHUNK];
        loop {
            match g.read(&mut buf) {
                Ok(0) => return Ok(g.lines),
                Ok(_) => {}
                Err(e) => {
                    let r = e.into_inner().unwrap().downcast::<Refused>().unwrap();
                    return Err(*r);
                }
            }
        }
    }

    #[test]
    fn long_lines_are_refused_at_their_line() {
        let ok = [b"x".repeat(MAX_LINE_BYTES as usize), b"\nz\n".to_vec()].concat();
        assert_eq!(read_all(ok).unwrap(), 2);
        let long = [b"a\nb\n".to_vec(), b"y".repeat(MAX_LINE_BYTES as usize + 1)].concat();
        let r = read_all(long).unwrap_err();
        assert_eq!(r.line, 3);
        assert!(matches!(
            r.what,
            What::LongLine {
                cr: false,
                nul: false
            }
        ));
        let r = read_all(b"0,1\r".repeat(40_000)).unwrap_err();
        assert!(r.message().contains("CR alone"), "{}", r.message());
        let r = read_all(vec![0; 200_000]).unwrap_err();
        assert_eq!(r.line, 1);
        assert!(r.message().contains("NUL"), "{}", r.message());
    }

    #[test]
    fn a_record_over_many_lines_is_refused_where_it_starts() {
        // The parser never reports a record end: everything after byte 0 is one record; without
        // a quote (comment lines) that is not refused.
        assert_eq!(read_all(b"#,1\n".repeat(100_000)).unwrap(), 100_000);
        let r = read_all([b"\"".to_vec(), b"0,1\n".repeat(100_000)].concat()).unwrap_err();
        assert_eq!(r.line, 1);
        assert!(matches!(r.what, What::LongRecord));
    }
}
