//! `radar-registration`: the biases of two or more radars from their recordings.
//!
//! For the engineer with two or more radars' recorded plots (and their ships' navigation) who
//! wants the radars' offset and attitude biases (Wang et al. 2013; see `registration-estimators`).
//! The domain logic (readers, navigation, grouping, the estimate pipeline) is in
//! `registration-recording`; this crate is the configuration, the errors and exit codes, progress,
//! output folders and the commands. The binary has four commands:
//!
//! * `simulate --scenario FILE --out DIR [--seed S]`: one run of a scenario written as a recording
//!   ([`simulate`]), with a ready `estimate.toml` and the true biases in `truth.toml`;
//! * `init --plots FILE --navigation FILE ...`: a commented configuration for `estimate`
//!   inferred from a look at the radars' files ([`init`]);
//! * `estimate --config FILE --out DIR`: groups the radars' plots by time and track, interpolates the ships'
//!   navigation, runs the Kalman filter of the configured bias model and writes `biases.toml`,
//!   the rectified plots and the estimate history figure ([`estimate`], [`config`]);
//! * `observability --config FILE`: which combinations of biases the recording's geometry can and
//!   cannot separate ([`observe`]).
//!
//! # Formats
//!
//! CSV with a header row, columns in any order, extra columns ignored with a notice
//! ([`csvio`]): plots `time_s,range_m,azimuth_deg,elevation_deg` (azimuth from North, clockwise,
//! \[0°, 360°)), optionally `track`, navigation `time_s,lat_deg,lon_deg,height_m`. Times increase
//! strictly (per track, with a `track` column).
//!
//! # Streaming
//!
//! Inputs are read as streams: a cheap validation pass over every file first
//! ([`recording::survey`]), so that bad input is refused before any estimation and before
//! anything is written, then the estimation pass, then the rectification pass. Each input is read
//! from its source once: a path may be a named pipe (`<(zcat plots.csv.gz)`), `-` for standard
//! input, or a gzip file, which are copied (decompressed) into an unnamed temporary file in
//! `TMPDIR` while first read; plain files are read again in place, and refused if they changed.
//! A line longer than 64 KiB is refused at its line. Memory does not grow with the input: the
//! grouping reads each radar about two tolerances ahead ([`pairing`]), the navigation two fixes
//! ([`nav`]), the figure at most [`estimate::MAX_HISTORY`] points. Each radar's files are parsed
//! on their own thread ([`stream`]).
//!
//! # Errors
//!
//! Bad input gives an error naming the file, line and column or key, exit code
//! [`error::EXIT_BAD_INPUT`] (2), and no output; quoted input has its control characters
//! escaped and is cut. Output folders are written atomically, concurrent runs into one folder
//! take turns, and Ctrl-C or a dead run leaves nothing behind ([`output`]).

pub mod compare;
pub mod config;
pub mod error;
pub mod estimate;
pub mod figure;
pub mod init;
pub mod observe;
pub mod output;
pub mod own_time;
pub mod recording;
pub mod results;
pub mod simulate;
pub mod text;
pub mod ui;

pub use registration_recording::{csvio, group as pairing, nav, stream};

pub use error::{Error, InputError};
