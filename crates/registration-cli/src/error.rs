//! Errors with their place in the input, and the process exit codes.

use std::fmt;

/// Exit code of a run that failed because of its input (bad file, bad key, bad value).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code of a run that failed for another reason (cannot write, filter failure).
pub const EXIT_FAILURE: u8 = 1;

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
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.col {
                write!(f, ":{c}")?;
            }
        }
        match &self.subject {
            Some(Subject::Column(c)) => write!(f, ": column `{c}`")?,
            Some(Subject::Key(k)) => write!(f, ": key `{k}`")?,
            None => {}
        }
        write!(f, ": {}", self.message)
    }
}

/// Any failure of a command.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input is wrong (exit code 2). Nothing has been written.
    #[error("{0}")]
    Input(InputError),
    /// Something else failed (exit code 1): writing the output, or the filter.
    #[error("{0}")]
    Failure(String),
}

impl From<InputError> for Error {
    fn from(e: InputError) -> Self {
        Error::Input(e)
    }
}

impl Error {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Input(_) => EXIT_BAD_INPUT,
            Error::Failure(_) => EXIT_FAILURE,
        }
    }

    /// A failure while writing `path`.
    pub fn write(path: &std::path::Path, e: impl fmt::Display) -> Self {
        Error::Failure(format!("{}: cannot write: {e}", path.display()))
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_file_line_and_subject() {
        let e = InputError::at("a.csv", 7, "not a number").column("range_m");
        assert_eq!(e.to_string(), "a.csv:7: column `range_m`: not a number");
        let mut e = InputError::at("c.toml", 3, "bad").key("radar1.plots");
        e.col = Some(5);
        assert_eq!(e.to_string(), "c.toml:3:5: key `radar1.plots`: bad");
        assert_eq!(InputError::file("x", "empty").to_string(), "x: empty");
    }

    #[test]
    fn line_col_counts_characters() {
        let t = "a = 1\nbé = 2\n";
        assert_eq!(line_col(t, 0), (1, 1));
        assert_eq!(line_col(t, 6), (2, 1));
        assert_eq!(line_col(t, t.find('=').unwrap()), (1, 3));
        let second = t.rfind('=').unwrap();
        assert_eq!(line_col(t, second), (2, 4));
        assert_eq!(line_col(t, 1000), (3, 1));
    }
}
