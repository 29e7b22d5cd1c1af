//! Errors about input files, with their place: file, line, column or key.

use crate::text::printable;
use std::fmt;

pub use crate::text::{MAX_QUOTED_CHARS, line_col, quoted};

/// What inside a line an input error is about.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Subject {
    /// A CSV column, by its header name.
    Column(String),
    /// A TOML key, as a dotted path (`radar1.sigma_range_m`).
    Key(String),
}

/// Something wrong with an input file, and where: `FILE:LINE[:COL]: column|key ...: message`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputError {
    /// The file, as the user can find it (relative to the working directory when given so).
    pub file: String,
    /// 1-based line, when known.
    pub line: Option<u64>,
    /// 1-based character column (TOML files), when known.
    pub col: Option<u64>,
    /// The column or key concerned.
    pub subject: Option<Subject>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl InputError {
    /// An error about a whole file (no line).
    pub fn file(file: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            file: file.into(),
            line: None,
            col: None,
            subject: None,
            message: message.into(),
        }
    }

    /// An error at a line of a file.
    pub fn at(file: impl Into<String>, line: u64, message: impl Into<String>) -> Self {
        Self {
            line: Some(line),
            ..Self::file(file, message)
        }
    }

    /// The same error about a CSV column.
    pub fn column(mut self, name: &str) -> Self {
        self.subject = Some(Subject::Column(name.to_string()));
        self
    }

    /// The same error about a TOML key.
    pub fn key(mut self, key: &str) -> Self {
        self.subject = Some(Subject::Key(key.to_string()));
        self
    }

    /// An error in a TOML file at `position` (1-based line and character column, when known)
    /// about the dotted key path `key` (none when empty).
    pub fn in_toml(
        file: impl Into<String>,
        position: Option<(u64, u64)>,
        key: &str,
        message: impl Into<String>,
    ) -> Self {
        let mut e = Self::file(file, message);
        (e.line, e.col) = (position.map(|p| p.0), position.map(|p| p.1));
        if !key.is_empty() {
            e = e.key(key);
        }
        e
    }

    /// The key concerned (a dotted path such as `ships[0].radar.sigma_range_m`), or `""`.
    pub fn key_name(&self) -> &str {
        match &self.subject {
            Some(Subject::Key(k)) => k,
            _ => "",
        }
    }

    /// The line and column, when both are known.
    pub fn position(&self) -> Option<(u64, u64)> {
        self.line.zip(self.col)
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Escaped here too, whatever the message's author quoted: file names and keys come
        // from the user.
        write!(f, "{}", printable(&self.file))?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.col {
                write!(f, ":{c}")?;
            }
        }
        match &self.subject {
            Some(Subject::Column(c)) => write!(f, ": column `{}`", printable(c))?,
            Some(Subject::Key(k)) => write!(f, ": key `{}`", printable(k))?,
            None => {}
        }
        write!(f, ": {}", printable(&self.message))
    }
}

impl std::error::Error for InputError {}

/// What can go wrong with a recording: its input, or the estimator on it.
#[derive(Debug, Clone, PartialEq)]
pub enum RecordingError {
    /// The input is wrong (names the file, line, column or key).
    Input(InputError),
    /// The estimator failed.
    Estimator(registration_estimators::FilterError),
}

impl fmt::Display for RecordingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecordingError::Input(e) => write!(f, "{e}"),
            RecordingError::Estimator(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RecordingError {}

impl From<InputError> for RecordingError {
    fn from(e: InputError) -> Self {
        RecordingError::Input(e)
    }
}

impl From<registration_estimators::FilterError> for RecordingError {
    fn from(e: registration_estimators::FilterError) -> Self {
        RecordingError::Estimator(e)
    }
}
