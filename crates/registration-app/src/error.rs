//! Errors with their place in the input, and the process exit codes.

use std::fmt;

pub use registration_recording::{InputError, Subject, line_col};

/// Exit code of a run that failed because of its input (bad file, bad key, bad value).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code of a run that failed for another reason (cannot write, filter failure).
pub const EXIT_FAILURE: u8 = 1;
/// Exit code of `estimate --strict` when the data do not fit the model (the outputs are written).
pub const EXIT_POOR_FIT: u8 = 3;

/// Any failure of a command.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input is wrong (exit code 2). Nothing has been written.
    #[error("{0}")]
    Input(InputError),
    /// Something else failed (exit code 1): writing the output, or the filter.
    #[error("{0}")]
    Failure(String),
    /// The estimator failed as a whole (exit code 1), e.g. did not converge.
    #[error("{0}")]
    Estimator(registration_estimators::FilterError),
}

impl From<InputError> for Error {
    fn from(e: InputError) -> Self {
        Error::Input(e)
    }
}

/// An estimator failure (exit code 1).
impl From<registration_estimators::FilterError> for Error {
    fn from(e: registration_estimators::FilterError) -> Self {
        Error::Estimator(e)
    }
}

impl Error {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Input(_) => EXIT_BAD_INPUT,
            Error::Failure(_) | Error::Estimator(_) => EXIT_FAILURE,
        }
    }

    /// A failure while writing `path`.
    pub fn write(path: &std::path::Path, e: impl fmt::Display) -> Self {
        Error::Failure(format!("{}: cannot write: {e}", path.display()))
    }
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
