//! Where a table's bytes come from: a file, standard input (`-`), a pipe, gzip-compressed or not;
//! and an [`Input`] that is read from its source once and then again as often as needed.
//!
//! A recording is read several times (validation, estimation, rectification). A pipe or standard
//! input can be read only once, and a gzip file is cheaper to read decompressed: such an input is
//! copied, decompressed, into an unnamed temporary file (in `TMPDIR`, removed by the system when
//! the process ends, even when killed) while it is first read, and later reads read that copy. A
//! plain regular file is read again in place (no copy of a large recording), and refused if it
//! changed between the reads.

use crate::error::InputError;
use std::fs::{File, Metadata};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::SystemTime;

/// The path that names standard input.
pub const STDIN: &str = "-";

/// A source of bytes.
pub type Bytes = Box<dyn Read + Send>;

/// gzip's magic number (RFC 1952).
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Reads up to two bytes (fewer at the end), retrying short reads of pipes.
fn peek2(r: &mut dyn Read) -> std::io::Result<Vec<u8>> {
    let mut b = [0u8; 2];
    let mut n = 0;
    while n < 2 {
        match r.read(&mut b[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(b[..n].to_vec())
}

/// Opens `path` ([`STDIN`] for standard input), decompressed when it starts with gzip's magic
/// number (whatever its name: `<(cat x.gz)` has none). Also returns the metadata of a plain
/// (uncompressed) regular file, which can be read again in place.
pub fn open_source(path: &Path) -> std::io::Result<(Bytes, Option<Metadata>)> {
    let (raw, meta): (Bytes, Option<Metadata>) = if path.as_os_str() == STDIN {
        (Box::new(std::io::stdin()), None)
    } else {
        let f = File::open(path)?;
        let m = f.metadata()?;
        if m.is_dir() {
            return Err(std::io::Error::other("it is a folder, not a file"));
        }
        (Box::new(f), m.is_file().then_some(m))
    };
    let (bytes, gzip) = decoded(raw)?;
    Ok((bytes, if gzip { None } else { meta }))
}

/// `raw` decompressed when it starts with gzip's magic number, and whether it did.
pub fn decoded(mut raw: Bytes) -> std::io::Result<(Bytes, bool)> {
    let head = peek2(&mut raw)?;
    let gzip = head == GZIP_MAGIC;
    let bytes: Bytes = Box::new(std::io::Cursor::new(head).chain(raw));
    Ok(if gzip {
        (Box::new(flate2::read::MultiGzDecoder::new(bytes)), true)
    } else {
        (bytes, false)
    })
}

/// What was kept of an input read to its end.
#[derive(Debug)]
enum Kept {
    /// A plain regular file, read again in place: its size and time when it was first read.
    InPlace {
        len: u64,
        modified: Option<SystemTime>,
    },
    /// A copy of the bytes, decompressed.
    Copy { file: Arc<File>, len: u64 },
}

/// One input file, read from its source once (see the module docs).
#[derive(Debug)]
pub struct Input {
    path: PathBuf,
    name: String,
    started: AtomicBool,
    kept: Arc<OnceLock<Kept>>,
}

impl Input {
    /// The input at `path` ([`STDIN`] for standard input), named `name` in messages.
    pub fn new(path: impl Into<PathBuf>, name: &str) -> Self {
        Self {
            path: path.into(),
            name: name.to_string(),
            started: AtomicBool::new(false),
            kept: Arc::new(OnceLock::new()),
        }
    }

    /// Its name in messages.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its path ([`STDIN`] for standard input).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its bytes, decompressed. The first call reads the source; later calls, once that first
    /// reader has reached the end, read the copy or the file again.
    pub fn open(&self) -> Result<Bytes, InputError> {
        if !self.started.swap(true, Ordering::SeqCst) {
            return self.first_read();
        }
        let fail = |m: String| InputError::file(&self.name, m);
        match self.kept.get() {
            None => Err(fail(
                "the input is read again before its first reading ended (is it named twice in \
                 the configuration?)"
                    .into(),
            )),
            Some(Kept::Copy { file, len }) => Ok(Box::new(CopyReader {
                file: file.clone(),
                pos: 0,
                len: *len,
            })),
            Some(Kept::InPlace { len, modified }) => {
                let now = std::fs::metadata(&self.path)
                    .map_err(|e| fail(format!("cannot open the file again: {e}")))?;
                if now.len() != *len || now.modified().ok() != *modified {
                    return Err(fail(format!(
                        "the file changed while it was being read ({len} bytes when first \
                         read, {} now); give a file that is complete",
                        now.len()
                    )));
                }
                let (bytes, _) = open_source(&self.path)
                    .map_err(|e| fail(format!("cannot open the file again: {e}")))?;
                Ok(bytes)
            }
        }
    }

    fn first_read(&self) -> Result<Bytes, InputError> {
        let (bytes, meta) = open_source(&self.path)
            .map_err(|e| InputError::file(&self.name, format!("cannot open the file: {e}")))?;
        let copy = match meta {
            Some(_) => None,
            None => {
                let file = tempfile::tempfile().map_err(|e| {
                    InputError::file(
                        &self.name,
                        format!(
                            "cannot create a temporary copy of the input in {} (set TMPDIR to \
                             a writable folder): {e}",
                            std::env::temp_dir().display()
                        ),
                    )
                })?;
                let writer = file.try_clone().map_err(|e| {
                    InputError::file(&self.name, format!("cannot copy the input: {e}"))
                })?;
                Some((BufWriter::with_capacity(1 << 16, writer), Arc::new(file)))
            }
        };
        Ok(Box::new(FirstRead {
            inner: bytes,
            path: self.path.clone(),
            copy,
            len: 0,
            kept: self.kept.clone(),
        }))
    }
}

/// The first reader of an [`Input`]: copies what it reads when the input cannot be read again,
/// and says what was kept when it reaches the end.
struct FirstRead {
    inner: Bytes,
    path: PathBuf,
    copy: Option<(BufWriter<File>, Arc<File>)>,
    len: u64,
    kept: Arc<OnceLock<Kept>>,
}

impl FirstRead {
    fn finish(&mut self) -> std::io::Result<()> {
        let kept = match &mut self.copy {
            Some((w, file)) => {
                w.flush().map_err(copy_error)?;
                Kept::Copy {
                    file: file.clone(),
                    len: self.len,
                }
            }
            None => {
                let m = std::fs::metadata(&self.path)?;
                Kept::InPlace {
                    len: m.len(),
                    modified: m.modified().ok(),
                }
            }
        };
        let _ = self.kept.set(kept);
        Ok(())
    }
}

fn copy_error(e: std::io::Error) -> std::io::Error {
    std::io::Error::other(format!(
        "cannot write the temporary copy of the input in {}: {e}",
        std::env::temp_dir().display()
    ))
}

impl Read for FirstRead {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if let Some((w, _)) = &mut self.copy {
            w.write_all(&buf[..n]).map_err(copy_error)?;
        }
        self.len += n as u64;
        if n == 0 && !buf.is_empty() && self.kept.get().is_none() {
            self.finish()?;
        }
        Ok(n)
    }
}

/// A reader of the temporary copy with its own position (positioned reads), so that two readers
/// of one input do not disturb each other.
struct CopyReader {
    file: Arc<File>,
    pos: u64,
    len: u64,
}

impl Read for CopyReader {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let left = (self.len - self.pos).min(buf.len() as u64) as usize;
        if left == 0 {
            return Ok(0);
        }
        #[cfg(unix)]
        let n = std::os::unix::fs::FileExt::read_at(&*self.file, &mut buf[..left], self.pos)?;
        #[cfg(windows)]
        let n = std::os::windows::fs::FileExt::seek_read(&*self.file, &mut buf[..left], self.pos)?;
        self.pos += n as u64;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(mut r: Bytes) -> Vec<u8> {
        let mut v = Vec::new();
        r.read_to_end(&mut v).unwrap();
        v
    }

    #[test]
    fn a_gzip_file_is_read_decompressed_and_copied() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.csv.gz");
        let text = b"time_s,a\n0,1\n".repeat(1000);
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        gz.write_all(&text).unwrap();
        std::fs::write(&p, gz.finish().unwrap()).unwrap();
        let input = Input::new(&p, "x.csv.gz");
        assert_eq!(all(input.open().unwrap()), text);
        std::fs::remove_file(&p).unwrap();
        // Read again from the copy, twice at once.
        let (a, b) = (input.open().unwrap(), input.open().unwrap());
        assert_eq!(all(a), text);
        assert_eq!(all(b), text);
    }

    #[test]
    fn a_plain_file_is_read_in_place_and_refused_when_changed() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.csv");
        std::fs::write(&p, "abc\n").unwrap();
        let input = Input::new(&p, "x.csv");
        let mut first = input.open().unwrap();
        let e = input
            .open()
            .err()
            .expect("a second reader before the first ended");
        assert!(e.message.contains("before its first reading ended"), "{e}");
        let mut v = Vec::new();
        first.read_to_end(&mut v).unwrap();
        assert_eq!(all(input.open().unwrap()), b"abc\n");
        std::fs::write(&p, "abcd\n").unwrap();
        let e = input.open().err().expect("changed");
        assert!(e.to_string().starts_with("x.csv: the file changed"), "{e}");
    }

    #[test]
    fn short_files_and_folders() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("one");
        std::fs::write(&p, "a").unwrap();
        assert_eq!(all(open_source(&p).unwrap().0), b"a");
        let e = open_source(dir.path()).err().unwrap();
        assert!(e.to_string().contains("folder"), "{e}");
    }
}
