//! A recording: two radars' plot files and where the radars were. Two streaming passes:
//!
//! 1. [`survey`] validates every row of every file (cheap: parsing and checks only), checks that
//!    navigation covers every plot time, and pairs the plots by time to count pairs. Any problem
//!    in the input is found here, before any estimation and before anything is written.
//! 2. [`for_each_pair`] streams the pairs again with each radar's ENU frame at its plot time.
//!
//! Each radar's file is parsed on its own thread (see [`crate::stream`]); the main thread pairs.

use crate::config::{EstimateConfig, RadarInput, SiteInput};
use crate::csvio::{NavFix, NavReader, Plot, PlotReader};
use crate::error::{Error, InputError};
use crate::nav::{NavTrack, SiteTrack};
use crate::pairing::{Paired, Pairer, Timed};
use crate::stream;
use crate::ui::{PROGRESS_MIN_BYTES, Ui};
use indicatif::ProgressBar;
use registration_estimators::RadarObservation;
use registration_frames::EnuFrame;
use registration_sensor::MeasurementNoise;

/// Rows between progress updates.
const PROGRESS_EVERY: u64 = 8192;

/// The time span of a navigation file.
#[derive(Debug, Clone, PartialEq)]
pub struct NavExtent {
    /// The file's name in messages.
    pub file: String,
    /// Its first fix.
    pub first: NavFix,
    /// Its last fix.
    pub last: NavFix,
    /// Number of fixes.
    pub fixes: u64,
}

/// What the validation pass found.
#[derive(Debug, Clone, PartialEq)]
pub struct Survey {
    /// Plots per radar.
    pub plots: [u64; 2],
    /// Pairs within the tolerance.
    pub pairs: u64,
    /// Plots per radar left without partner.
    pub unpaired: [u64; 2],
    /// First and last plot time per radar, seconds.
    pub span_s: [(f64, f64); 2],
    /// Each ship's navigation span (`None` for a fixed site).
    pub navigation: [Option<NavExtent>; 2],
}

fn file_size(path: &std::path::Path) -> u64 {
    std::fs::metadata(path).map_or(0, |m| m.len())
}

fn total_bytes(cfg: &EstimateConfig) -> u64 {
    cfg.radars
        .iter()
        .map(|r| {
            file_size(&r.plots)
                + match &r.site {
                    SiteInput::Navigation { path, .. } => file_size(path),
                    SiteInput::Fixed(_) => 0,
                }
        })
        .sum()
}

fn note_extra(ui: &Ui, file: &str, extra: &[String]) {
    if !extra.is_empty() {
        let list: Vec<String> = extra.iter().map(|c| format!("`{c}`")).collect();
        ui.note(&format!(
            "{file}: ignoring extra column(s) {}",
            list.join(", ")
        ));
    }
}

fn survey_navigation(
    path: &std::path::Path,
    file: &str,
    ui: &Ui,
    bar: &ProgressBar,
) -> Result<NavExtent, InputError> {
    let mut r = NavReader::open(path, file)?;
    note_extra(ui, file, r.table().extra_columns());
    let first = r
        .next_fix()?
        .expect("a table without data rows is an error");
    let mut last = first;
    let mut fixes = 1u64;
    let mut reported = 0u64;
    while let Some(f) = r.next_fix()? {
        last = f;
        fixes += 1;
        if fixes.is_multiple_of(PROGRESS_EVERY) {
            let b = r.table().bytes_read();
            bar.inc(b - reported);
            reported = b;
        }
    }
    bar.inc(r.table().bytes_read() - reported);
    Ok(NavExtent {
        file: file.to_string(),
        first,
        last,
        fixes,
    })
}

/// A plot reader that also checks each plot time against the navigation span, and reports its
/// progress.
struct CheckedPlots<'a> {
    reader: PlotReader,
    nav: Option<&'a NavExtent>,
    bar: &'a ProgressBar,
    reported: u64,
}

impl CheckedPlots<'_> {
    fn next(&mut self) -> Result<Option<Plot>, InputError> {
        let Some(p) = self.reader.next_plot()? else {
            let b = self.reader.table().bytes_read();
            self.bar.inc(b - self.reported);
            self.reported = b;
            return Ok(None);
        };
        if let Some(nav) = self.nav {
            let outside = if p.time_s < nav.first.time_s {
                Some(("before the first", &nav.first))
            } else if p.time_s > nav.last.time_s {
                Some(("after the last", &nav.last))
            } else {
                None
            };
            if let Some((where_, fix)) = outside {
                return Err(InputError::at(
                    self.reader.table().file(),
                    p.line,
                    format!(
                        "time {} s is {where_} navigation fix ({}, line {}: {} s); navigation \
                         must cover every plot time",
                        p.time_s, nav.file, fix.line, fix.time_s
                    ),
                )
                .column("time_s"));
            }
        }
        if self.reader.table().rows().is_multiple_of(PROGRESS_EVERY) {
            let b = self.reader.table().bytes_read();
            self.bar.inc(b - self.reported);
            self.reported = b;
        }
        Ok(Some(p))
    }
}

/// Pass 1: validates the whole recording and pairs it by time (see the module docs). Notices
/// (extra columns, unpaired plots) go to stderr.
pub fn survey(cfg: &EstimateConfig, ui: &Ui) -> Result<Survey, InputError> {
    let bytes = total_bytes(cfg);
    let bar = ui.bar(bytes, "checking", "bytes", bytes >= PROGRESS_MIN_BYTES);
    // Navigation first (both files at once), so that plot times can be checked against it.
    let navigation: [Result<Option<NavExtent>, InputError>; 2] = std::thread::scope(|s| {
        let jobs = cfg.radars.each_ref().map(|r| {
            let bar = &bar;
            s.spawn(move || match &r.site {
                SiteInput::Navigation { path, file } => {
                    survey_navigation(path, file, ui, bar).map(Some)
                }
                SiteInput::Fixed(_) => Ok(None),
            })
        });
        jobs.map(|j| j.join().expect("navigation survey thread panicked"))
    });
    let [n1, n2] = navigation;
    let navigation = [n1?, n2?];

    let mut readers = Vec::with_capacity(2);
    for r in &cfg.radars {
        let reader = PlotReader::open(&r.plots, &r.plots_file)?;
        note_extra(ui, &r.plots_file, reader.table().extra_columns());
        readers.push(reader);
    }
    let mut readers = readers.into_iter();
    let (r1, r2) = (readers.next().expect("two"), readers.next().expect("two"));
    let result = std::thread::scope(|s| -> Result<Survey, InputError> {
        let mut c1 = CheckedPlots {
            reader: r1,
            nav: navigation[0].as_ref(),
            bar: &bar,
            reported: 0,
        };
        let mut c2 = CheckedPlots {
            reader: r2,
            nav: navigation[1].as_ref(),
            bar: &bar,
            reported: 0,
        };
        let src1 = stream::spawn(s, move || c1.next());
        let src2 = stream::spawn(s, move || c2.next());
        let mut pairer = Pairer::new(src1, src2, cfg.pairing_tolerance_s)?;
        let mut plots = [0u64; 2];
        let mut unpaired = [0u64; 2];
        let mut pairs = 0u64;
        let mut span = [(f64::NAN, f64::NAN); 2];
        let mut seen = |i: usize, t: f64| {
            plots[i] += 1;
            if plots[i] == 1 {
                span[i].0 = t;
            }
            span[i].1 = t;
        };
        while let Some(ev) = pairer.next_event()? {
            match ev {
                Paired::Both(a, b) => {
                    pairs += 1;
                    seen(0, a.time_s());
                    seen(1, b.time_s());
                }
                Paired::OnlyFirst(a) => {
                    unpaired[0] += 1;
                    seen(0, a.time_s());
                }
                Paired::OnlySecond(b) => {
                    unpaired[1] += 1;
                    seen(1, b.time_s());
                }
            }
        }
        Ok(Survey {
            plots,
            pairs,
            unpaired,
            span_s: span,
            navigation: navigation.clone(),
        })
    });
    bar.finish_and_clear();
    let survey = result?;
    if survey.pairs == 0 {
        let [(a0, a1), (b0, b1)] = survey.span_s;
        return Err(cfg.tolerance_error(format!(
            "no plot pairs within {} s: {} has {} plots from {a0} s to {a1} s, {} has {} plots \
             from {b0} s to {b1} s; check the time bases of the two files or raise the tolerance",
            cfg.pairing_tolerance_s,
            cfg.radars[0].plots_file,
            survey.plots[0],
            cfg.radars[1].plots_file,
            survey.plots[1],
        )));
    }
    if survey.unpaired.iter().any(|&u| u > 0) {
        ui.note(&format!(
            "{} pairs; unpaired plots: {} of {} in {}, {} of {} in {} (no partner within {} s)",
            survey.pairs,
            survey.unpaired[0],
            survey.plots[0],
            cfg.radars[0].plots_file,
            survey.unpaired[1],
            survey.plots[1],
            cfg.radars[1].plots_file,
            cfg.pairing_tolerance_s
        ));
    }
    Ok(survey)
}

/// A plot with its radar's ENU frame at the plot time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Located {
    /// The plot.
    pub plot: Plot,
    /// The radar's local ENU frame at `plot.time_s`.
    pub frame: EnuFrame,
}

impl Located {
    /// The plot as the estimators' observation, with the radar's noise σ.
    pub fn observation(&self, noise: MeasurementNoise) -> RadarObservation<'_> {
        RadarObservation {
            measurement: self.plot.measurement,
            site: &self.frame,
            noise,
        }
    }
}

impl Timed for Located {
    fn time_s(&self) -> f64 {
        self.plot.time_s
    }
}

/// Opens a radar's site: its navigation track or its fixed site.
pub fn open_site(r: &RadarInput) -> Result<SiteTrack, InputError> {
    Ok(match &r.site {
        SiteInput::Navigation { path, file } => {
            SiteTrack::Moving(Box::new(NavTrack::open(path, file)?))
        }
        SiteInput::Fixed(g) => SiteTrack::Fixed(EnuFrame::at(*g)),
    })
}

/// A producer of located plots for one radar (plots and navigation read as streams).
pub fn located_plots(
    r: &RadarInput,
) -> Result<impl FnMut() -> Result<Option<Located>, InputError> + Send + use<>, InputError> {
    let mut reader = PlotReader::open(&r.plots, &r.plots_file)?;
    let mut site = open_site(r)?;
    let file = r.plots_file.clone();
    Ok(move || {
        let Some(plot) = reader.next_plot()? else {
            return Ok(None);
        };
        let frame = site.frame_at(plot.time_s, &file, plot.line)?;
        Ok(Some(Located { plot, frame }))
    })
}

/// Pass 2: calls `f(pair index, radar 1, radar 2)` for every pair, in time order, with a progress
/// bar of `survey.pairs` pairs labelled `what`.
pub fn for_each_pair(
    cfg: &EstimateConfig,
    survey: &Survey,
    ui: &Ui,
    what: &str,
    mut f: impl FnMut(u64, &Located, &Located) -> Result<(), Error>,
) -> Result<(), Error> {
    let p1 = located_plots(&cfg.radars[0])?;
    let p2 = located_plots(&cfg.radars[1])?;
    let bar = ui.bar(
        survey.pairs,
        what,
        "pairs",
        total_bytes(cfg) >= PROGRESS_MIN_BYTES,
    );
    let result = std::thread::scope(|s| -> Result<(), Error> {
        let src1 = stream::spawn(s, p1);
        let src2 = stream::spawn(s, p2);
        let mut pairer = Pairer::new(src1, src2, cfg.pairing_tolerance_s)?;
        let mut k = 0u64;
        while let Some(ev) = pairer.next_event()? {
            if let Paired::Both(a, b) = ev {
                f(k, &a, &b)?;
                k += 1;
                if k.is_multiple_of(PROGRESS_EVERY) {
                    bar.set_position(k);
                }
            }
        }
        Ok(())
    });
    bar.finish_and_clear();
    result
}
