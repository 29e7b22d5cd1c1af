//! Navigation from NMEA 0183 logs: `GGA` fixes dated by `RMC` or `ZDA` sentences.
//!
//! * Every sentence's checksum is checked (by the [`nmea`] crate); a mismatch is refused at its
//!   line. Sentences other than GGA, RMC and ZDA are skipped, as are lines that are not
//!   sentences at all only if they are blank (anything else is refused).
//! * GGA gives the time of day only: the date is the last RMC or ZDA date seen (GGA fixes before
//!   the first date wait for it); a time of day earlier than the previous fix's on the same date
//!   moves to the next day (midnight).
//! * Fixes of quality 0 (no fix) are dropped; so is a second fix of the same instant (several
//!   talkers, `$GPGGA` and `$GNGGA`, reporting one fix).
//! * The height is **ellipsoidal**: the GGA altitude (above the geoid, mean sea level) plus the
//!   geoid separation; a fix without geoid separation is refused, since its ellipsoidal height is
//!   unknown. (The crate carries altitudes as `f32`: about a micrometre at ship heights.)
//! * Times are seconds since the Unix epoch (UTC), so the plots' times must be Unix seconds or
//!   ISO 8601 (`time_unix_s`, `time_utc`).

use super::guard::{Guard, Refused};
use super::input::Bytes;
use crate::error::{InputError, quoted};
use crate::nav::NavFix;
use chrono::{NaiveDate, NaiveTime, Timelike};
use std::collections::VecDeque;
use std::io::BufRead;

/// Most GGA fixes kept while waiting for the first date.
const MAX_UNDATED: usize = 10_000;

/// Whether `head` (the first bytes of a file) looks like an NMEA log: its first non-blank
/// character is `$` or `!`.
pub fn looks_like_nmea(head: &[u8]) -> bool {
    head.iter()
        .find(|b| !b.is_ascii_whitespace())
        .is_some_and(|b| *b == b'$' || *b == b'!')
}

/// Reads navigation fixes from an NMEA 0183 log (see the module docs).
pub struct NmeaReader {
    file: String,
    reader: std::io::BufReader<Guard>,
    line: u64,
    buf: Vec<u8>,
    date: Option<NaiveDate>,
    /// GGA fixes waiting for a date: line, time of day, lat, lon, height.
    undated: VecDeque<(u64, NaiveTime, f64, f64, f64)>,
    ready: VecDeque<NavFix>,
    last: Option<(f64, u64, NaiveTime)>,
    fixes: u64,
    dropped: u64,
    bytes: u64,
    done: bool,
}

impl std::fmt::Debug for NmeaReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NmeaReader")
            .field("file", &self.file)
            .field("line", &self.line)
            .finish_non_exhaustive()
    }
}

impl NmeaReader {
    /// A reader of `bytes` (named `file` in errors).
    pub fn new(bytes: Bytes, file: &str) -> Self {
        Self {
            file: file.to_string(),
            reader: std::io::BufReader::new(Guard::new(bytes)),
            line: 0,
            buf: Vec::new(),
            date: None,
            undated: VecDeque::new(),
            ready: VecDeque::new(),
            last: None,
            fixes: 0,
            dropped: 0,
            bytes: 0,
            done: false,
        }
    }

    /// The file's name in errors.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// Bytes consumed so far.
    pub fn bytes_read(&self) -> u64 {
        self.bytes
    }

    /// GGA fixes dropped so far (quality 0, or a repeat of the same instant).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    fn error(&self, line: u64, message: String) -> InputError {
        InputError::at(&self.file, line, message)
    }

    /// The next fix, in time order; `None` at the end. A log without any fix is an error.
    pub fn next_fix(&mut self) -> Result<Option<NavFix>, InputError> {
        loop {
            if let Some(f) = self.ready.pop_front() {
                self.fixes += 1;
                return Ok(Some(f));
            }
            if self.done {
                return Ok(None);
            }
            self.read_sentence()?;
        }
    }

    /// Reads one line and queues what it yields.
    fn read_sentence(&mut self) -> Result<(), InputError> {
        self.buf.clear();
        let n =
            self.reader
                .read_until(b'\n', &mut self.buf)
                .map_err(|e| match Refused::of(&e) {
                    Some(r) => InputError::at(&self.file, r.line, r.message()),
                    None => InputError::file(&self.file, format!("cannot read the file: {e}")),
                })?;
        self.bytes += n as u64;
        self.reader.get_ref().line_ends(self.bytes, self.line + 2);
        if n == 0 {
            self.done = true;
            if let Some((line, ..)) = self.undated.front() {
                return Err(self.error(
                    *line,
                    "GGA fixes without a date: GGA gives only the time of day, and the log has no \
                     RMC or ZDA sentence with the date"
                        .into(),
                ));
            }
            if self.fixes == 0 && self.ready.is_empty() {
                return Err(InputError::file(
                    &self.file,
                    format!(
                        "no GGA fix with a position in the log ({} dropped for quality 0)",
                        self.dropped
                    ),
                ));
            }
            return Ok(());
        }
        self.line += 1;
        let line = self.line;
        let text = match std::str::from_utf8(&self.buf) {
            Ok(t) => t.trim(),
            Err(_) => {
                return Err(self.error(line, "the line is not ASCII text".into()));
            }
        };
        if text.is_empty() {
            return Ok(());
        }
        if !(text.starts_with('$') || text.starts_with('!')) {
            return Err(self.error(
                line,
                format!(
                    "`{}` is not an NMEA 0183 sentence (they start with `$`)",
                    quoted(text)
                ),
            ));
        }
        match nmea::parse_str(text) {
            Ok(nmea::ParseResult::GGA(g)) => self.gga(line, &g),
            Ok(nmea::ParseResult::RMC(r)) => {
                if let Some(d) = r.fix_date {
                    self.dated(d);
                }
                Ok(())
            }
            Ok(nmea::ParseResult::ZDA(z)) => {
                if let Some(d) = z.utc_date() {
                    self.dated(d);
                }
                Ok(())
            }
            Ok(_)
            | Err(nmea::Error::DisabledSentence)
            | Err(nmea::Error::Unsupported(_))
            | Err(nmea::Error::Unknown(_)) => Ok(()),
            Err(nmea::Error::ChecksumMismatch { calculated, found }) => Err(self.error(
                line,
                format!(
                    "checksum mismatch: the sentence says {found:02X}, its characters give \
                     {calculated:02X} (a corrupted line)"
                ),
            )),
            Err(e) => Err(self.error(line, format!("not a valid NMEA sentence: {e}"))),
        }
    }

    fn dated(&mut self, d: NaiveDate) {
        self.date = Some(d);
        while let Some((line, t, lat, lon, h)) = self.undated.pop_front() {
            self.push(line, d, t, lat, lon, h);
        }
    }

    fn gga(&mut self, line: u64, g: &nmea::sentences::GgaData) -> Result<(), InputError> {
        if !g.fix_type.is_some_and(|f| f.is_valid()) {
            self.dropped += 1;
            return Ok(());
        }
        let (Some(t), Some(lat), Some(lon), Some(alt)) =
            (g.fix_time, g.latitude, g.longitude, g.altitude)
        else {
            return Err(self.error(
                line,
                "a GGA fix without time, latitude, longitude or altitude".into(),
            ));
        };
        let Some(sep) = g.geoid_separation else {
            return Err(self.error(
                line,
                "a GGA fix without geoid separation: its ellipsoidal height (altitude + geoid \
                 separation) is unknown"
                    .into(),
            ));
        };
        let h = f64::from(alt) + f64::from(sep);
        match self.date {
            Some(d) => self.push(line, d, t, lat, lon, h),
            None if self.undated.len() < MAX_UNDATED => {
                self.undated.push_back((line, t, lat, lon, h))
            }
            None => {
                return Err(self.error(
                    line,
                    format!(
                        "{MAX_UNDATED} GGA fixes without a date: the log needs RMC or ZDA \
                         sentences with the date"
                    ),
                ));
            }
        }
        Ok(())
    }

    fn push(&mut self, line: u64, mut date: NaiveDate, t: NaiveTime, lat: f64, lon: f64, h: f64) {
        // Past midnight on the same date: the next day.
        if let Some((_, _, last_t)) = self.last
            && t < last_t
            && self.date == Some(date)
            && let Some(next) = date.succ_opt()
        {
            date = next;
            self.date = Some(next);
        }
        let time_s = date.and_time(t).and_utc().timestamp() as f64
            + f64::from(t.nanosecond() % 1_000_000_000) * 1e-9;
        if let Some((prev, ..)) = self.last
            && time_s <= prev
        {
            self.dropped += 1;
            return;
        }
        self.last = Some((time_s, line, t));
        self.ready.push_back(NavFix {
            time_s,
            lat_deg: lat,
            lon_deg: lon,
            height_m: h,
            line,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sentence with its checksum.
    pub(crate) fn sentence(body: &str) -> String {
        let sum = body.bytes().fold(0u8, |a, b| a ^ b);
        format!("${body}*{sum:02X}")
    }

    fn read(text: &str) -> Result<Vec<NavFix>, InputError> {
        let bytes: Bytes = Box::new(std::io::Cursor::new(text.as_bytes().to_vec()));
        let mut r = NmeaReader::new(bytes, "n.nmea");
        let mut out = Vec::new();
        while let Some(f) = r.next_fix()? {
            out.push(f);
        }
        Ok(out)
    }

    fn gga(time: &str, quality: u8, alt: &str, sep: &str) -> String {
        sentence(&format!(
            "GPGGA,{time},4000.0000,N,11600.0000,E,{quality},08,0.9,{alt},M,{sep},M,,"
        ))
    }

    #[test]
    fn gga_dated_by_rmc_with_ellipsoidal_height() {
        let rmc = sentence("GPRMC,083000.00,A,4000.0000,N,11600.0000,E,10.0,45.0,151226,,,A");
        let text = format!(
            "{}\n{rmc}\n{}\n{}\n\n{}\n",
            gga("083000.00", 1, "12.5", "-8.0"),
            gga("083001.00", 0, "12.5", "-8.0"),
            gga("083001.50", 2, "13.0", "-8.0"),
            sentence("GPGSV,1,1,01,01,40,083,46")
        );
        let f = read(&text).unwrap();
        assert_eq!(f.len(), 2, "{f:?}");
        // 2026-12-15T08:30:00Z.
        assert_eq!(f[0].time_s, 1_797_323_400.0);
        assert_eq!(f[1].time_s, 1_797_323_401.5);
        assert_eq!((f[0].line, f[1].line), (1, 4));
        assert_eq!(f[0].height_m, 4.5);
        assert_eq!(f[0].lat_deg, 40.0);
    }

    #[test]
    fn midnight_and_repeats() {
        let zda = sentence("GPZDA,235959.00,15,12,2026,00,00");
        let text = format!(
            "{zda}\n{}\n{}\n{}\n",
            gga("235959.00", 1, "1", "0"),
            sentence("GNGGA,235959.00,4000.0000,N,11600.0000,E,1,08,0.9,1,M,0,M,,"),
            gga("000000.00", 1, "1", "0"),
        );
        let f = read(&text).unwrap();
        assert_eq!(
            f.len(),
            2,
            "the GNGGA repeat of the same instant is dropped"
        );
        assert_eq!(f[1].time_s - f[0].time_s, 1.0);
    }

    #[test]
    fn bad_logs_are_refused_at_their_line() {
        let good = gga("083000.00", 1, "1", "0");
        let broken = good.replace("4000.0000", "4000.0001");
        for (text, line, what) in [
            (format!("{good}\n{broken}\n"), Some(2), "checksum mismatch"),
            (format!("{good}\n"), Some(1), "without a date"),
            (
                format!(
                    "{}\n{}\n",
                    sentence("GPZDA,083000.00,15,12,2026,00,00"),
                    gga("083000.00", 1, "1", "")
                ),
                Some(2),
                "without geoid separation",
            ),
            ("hello\n".to_string(), Some(1), "not an NMEA 0183 sentence"),
            (
                format!("{}\n", gga("083000.00", 0, "1", "0")),
                None,
                "no GGA fix",
            ),
        ] {
            let e = read(&text).unwrap_err();
            assert_eq!(e.line, line, "{e}");
            assert!(e.message.contains(what), "{e}");
        }
    }

    #[test]
    fn nmea_is_recognised_by_content() {
        assert!(looks_like_nmea(b"\n  $GPGGA,..."));
        assert!(!looks_like_nmea(b"time_s,lat_deg"));
    }
}
