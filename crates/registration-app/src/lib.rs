//! The application library of `radar-registration`: the biases of two or more radars from their
//! recordings, for a program of your own.
//!
//! For the engineer with two or more radars' recorded plots (and their ships' navigation) who
//! wants the radars' offset and attitude biases (Wang et al. 2013; the model and estimators are
//! in `registration-estimators`, the readers and the grouping into epochs in
//! `registration-recording`). This crate is everything between a configuration file and the
//! result files: the configuration ([`config`]: `estimate.toml` read, validated and written),
//! the survey of the inputs ([`recording`]), the estimate pipeline for radars that scan together
//! ([`mod@estimate`]) and for radars at their own times ([`own_time`]), the comparison of models
//! ([`compare`]), the observability report ([`observe`]), `init`'s inference ([`init`]), a
//! scenario as a recording ([`simulate`]), the result files ([`results`], [`figure`]) and atomic
//! output folders ([`output`]). It never prints or exits: notes, warnings and progress go through
//! a [`Reporter`] that the caller implements (the command line `radar-registration` and the
//! Python package `radar_registration` are thin layers over it).
//!
//! # The whole pipeline
//!
//! ```
//! # fn main() -> Result<(), registration_app::Error> {
//! # let dir = tempfile::tempdir().unwrap();
//! use registration_app::{Collect, Config, Quiet};
//!
//! // A recording of the built-in scenario `paper-2013`, with its `estimate.toml`.
//! let rec = dir.path().join("rec");
//! registration_app::simulate::run("paper-2013".as_ref(), &rec, Some(1), "obem", &Quiet)?;
//! let path = rec.join("estimate.toml");
//!
//! let reporter = Collect::new(); // or your own `Reporter`
//! let outcome = registration_app::estimate(&Config::from_file(&path)?, &reporter)?;
//! for e in &outcome.estimates {
//!     println!("{:26} {:10.4} ± {:.4}", e.component.key(), e.value, e.sigma);
//! }
//! assert!(outcome.fit.good(), "{:?}", reporter.warnings());
//! # Ok(())
//! # }
//! ```
//!
//! [`estimate::run`] does the same and writes the output folder (`biases.toml`, the rectified
//! plots, the figure) atomically, as `radar-registration estimate` does.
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
//! Bad input gives an [`Error::Input`] naming the file, line and column or key (the command line
//! exits with [`error::EXIT_BAD_INPUT`], 2) and no output; quoted input has its control
//! characters escaped and is cut. Output folders are written atomically, concurrent runs into one
//! folder take turns, and an interrupted run leaves nothing behind when the caller's signal
//! handler calls [`output::abandon_staged`].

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
pub mod reporter;
pub mod results;
pub mod simulate;
pub mod text;

pub use registration_recording::{csvio, group as pairing, nav, stream};

pub use config::Config;
pub use error::{Error, InputError};
pub use reporter::{Collect, Message, Quiet, Reporter};

/// The whole pipeline without output files: surveys the configuration's recording (every input
/// checked), then estimates its biases with the configured model, estimator and timing.
pub fn estimate(config: &Config, reporter: &dyn Reporter) -> Result<estimate::Outcome, Error> {
    let survey = recording::survey(config, reporter)?;
    estimate::estimate(config, &survey, reporter)
}
