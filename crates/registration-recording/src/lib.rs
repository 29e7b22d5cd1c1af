//! Radar recordings for bias registration: what a user with N radars' plots (in files or in
//! memory) needs between the data and the estimators of `registration-estimators`.
//!
//! * [`Plot`]s carry a time, a measurement and a track id (several targets per recording);
//! * [`nav`]: where each radar is at a plot's time — a ship's navigation interpolated (longitude
//!   the short way across ±180°), or a fixed site;
//! * [`group`]: the plots of N radars grouped into epochs by time and track, as a stream with
//!   bounded memory ([`Grouper`]);
//! * [`located`]: plots located at their radar's frame and shown to a visitor as
//!   [`registration_estimators::Epoch`]s ([`for_each_epoch`]);
//! * [`pipeline`]: a recording in memory as an [`registration_estimators::EpochSource`]
//!   ([`Recording`]), the multi-pass estimate with its history ([`estimate_with_history`]) and
//!   rectification ([`rectified`]);
//! * [`fit`]: whether the data fit the model (the innovations against their chi-square band);
//! * [`csvio`] (cargo feature `csv`, default): streaming readers of plot and navigation files
//!   whose errors name the file, line and column ([`InputError`]), from files, pipes, standard
//!   input or gzip, each read once ([`csvio::Input`]); [`stream`] parses them on threads;
//! * [`rows`]: the rules every plot and navigation row obeys, whatever it was read from;
//! * [`text`]: input quoted safely in messages, text files read with encoding errors located.
//!
//! Conventions: azimuth from true North, clockwise, in \[0°, 360°); elevation above the
//! horizontal; measured = true + bias; metres and radians inside, degrees at the edges.
//!
//! # Example: estimate and rectify from plots in memory
//!
//! ```
//! use registration_estimators::{BiasModel, Estimator, KalmanBatch, Linearisation, PriorSigmas};
//! use registration_frames::{EnuFrame, Geodetic};
//! use registration_recording::{Plot, RadarRecording, Recording, Site, estimate_with_history};
//! use registration_sensor::{AttitudeBiases, MeasurementNoise, OffsetBiases, Radar};
//!
//! let sites = [Geodetic::from_degrees(40.0, 116.0, 10.0)?, Geodetic::from_degrees(40.75, 115.34, 10.0)?];
//! let noise = MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap();
//! let radar = Radar { offset: OffsetBiases::from_degrees(300.0, 0.01, 2.0, 2.0).unwrap(),
//!                     attitude: AttitudeBiases::default(), noise };
//! let radars = (0..2).map(|i| {
//!     let frame = EnuFrame::at(sites[i]);
//!     let plots = (0..100).map(|k| {
//!         let target = EnuFrame::at(sites[0]).point([60e3 - 850.0 * k as f64, 30e3, 5e3].into());
//!         let measurement = radar.measure_exact(&target.in_frame(&frame).xyz()).unwrap();
//!         Plot { time_s: 5.0 * k as f64, measurement, line: 0, track: 0 }
//!     }).collect();
//!     RadarRecording { name: format!("radar {}", i + 1), plots, site: Site::Fixed(sites[i]), noise }
//! }).collect();
//! let mut recording = Recording { radars, tolerance_s: 0.5 };
//! let batch = KalmanBatch { model: BiasModel::obem(), prior: PriorSigmas::default(),
//!                           linearisation: Linearisation::Iterated, radars: 2 };
//! let (solution, history, _fit) = estimate_with_history(&batch, 8, &mut recording, 100, 10).unwrap();
//! assert_eq!((solution.updates, history.time_s.len()), (100, 11)); // every 10th and the last
//! let fixes = solution.corrections(2).unwrap();
//! let mut rectified = Vec::new();
//! recording.for_each(|e| { if let registration_recording::Event::Epoch { plots, .. } = e {
//!     for (r, loc) in plots { rectified.push(registration_recording::rectified(loc, &fixes[*r]).0); } }
//!     Ok(()) }).unwrap();
//! assert_eq!(rectified.len(), 200);
//! # Ok::<(), registration_frames::FrameError>(())
//! ```

pub mod advice;
#[cfg(feature = "csv")]
pub mod csvio;
pub mod error;
pub mod fit;
pub mod group;
pub mod located;
pub mod nav;
pub mod pipeline;
pub mod plausible;
pub mod rows;
pub mod stream;
pub mod text;

pub use advice::{ModelScore, candidate_models, recommend};
pub use error::{InputError, MAX_QUOTED_CHARS, RecordingError, Subject, line_col, quoted};
pub use fit::{
    FIT_BAND_PROBABILITY, FitCounter, NisBlock, NisBlocks, NisFit, NisTest, chi_square_mean_band,
};
pub use group::{Grouped, Grouper, SIMULTANEOUS_SHARE, Source, Timed};
pub use located::{Event, FnSource, Located, Plot, for_each_epoch, locate};
pub use nav::{NavFix, NavTrack, SiteTrack, interpolate, longitude_step_deg};
pub use pipeline::{History, RadarRecording, Recording, Site, estimate_with_history, rectified};
pub use plausible::{NavStats, PlotStats};
pub use rows::{PlotRules, RowPlace, TRACK_COLUMN, TimeOrder};
pub use text::{TextError, printable, quoted_bytes, read_text_file, shortened};
