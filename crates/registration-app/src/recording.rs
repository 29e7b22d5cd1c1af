//! A recording: N radars' plot files and where the radars were. Each input is read from its
//! source once ([`Inputs`]; pipes, standard input and gzip files are copied while first read),
//! in two streaming passes:
//!
//! 1. [`survey`] validates every row of every file (cheap: parsing and checks only), checks that
//!    navigation covers every plot time, and groups the plots by time and track to count epochs.
//!    Any problem in the input is found here, before any estimation and before anything is
//!    written.
//! 2. [`for_each_epoch`] streams the epochs again with each radar's ENU frame at its plot time
//!    (`registration_recording::for_each_epoch`), as often as the commands need.
//!
//! Each radar's file is parsed on its own thread (see [`crate::stream`]); the main thread pairs.

use crate::config::{Config, SiteInput};
use crate::error::{Error, InputError};
use crate::reporter::{PROGRESS_MIN_BYTES, Progress, Reporter, Unit};

use registration_estimators::TrackSizes;
use registration_frames::EnuFrame;
use registration_recording::csvio::PLOT_COLUMNS;
use registration_recording::csvio::{Input, PlotReader};
use registration_recording::{
    Event, FnSource, Grouped, Grouper, Located, NavStats, NavTrack, Plot, PlotStats,
    RadarRecording, SIMULTANEOUS_SHARE, Site, SiteTrack, Source, Timed, stream,
};
use registration_sensor::MeasurementNoise;
use std::sync::Arc;

/// Rows between progress updates.
const PROGRESS_EVERY: u64 = 8192;

mod cached;
mod inputs;
mod merged;
pub use cached::CachedPlots;
use inputs::SiteOf;
pub use inputs::{Inputs, NavExtent, Origin};
pub use merged::for_each_plot;

impl Survey {
    /// Whether the epochs' plots are simultaneous enough for `timing = "paired"`: their mean
    /// time spread is within [`SIMULTANEOUS_SHARE`] of `tolerance_s`. Radars that scan at their
    /// own times fail it, and are better served by `timing = "own"`.
    pub fn paired_plots_simultaneous(&self, tolerance_s: f64) -> bool {
        self.epoch_spread_s.0 <= SIMULTANEOUS_SHARE * tolerance_s
    }

    /// The name of radar `radar`'s plots in messages (a file, or an array such as `plots[0]`).
    pub fn plots_name(&self, radar: usize) -> &str {
        match &self.origin {
            Origin::Files(inputs) => inputs.plots(radar).name(),
            Origin::Memory(radars) => &radars[radar].name,
        }
    }
}

/// What the validation pass found, and the inputs to read again.
#[derive(Debug, Clone)]
pub struct Survey {
    /// Where the plots are: files (read once; later passes read them from their copies) or
    /// arrays in memory.
    pub origin: Origin,
    /// Plots per radar.
    pub plots: Vec<u64>,
    /// Epochs (plots of one track by two or more radars within the tolerance; pairs for two
    /// radars).
    pub pairs: u64,
    /// Plots per radar left without partner.
    pub unpaired: Vec<u64>,
    /// First and last plot time per radar, seconds.
    pub span_s: Vec<(f64, f64)>,
    /// Each ship's navigation span (`None` for a fixed site).
    pub navigation: Vec<Option<NavExtent>>,
    /// Number of distinct tracks seen in epochs.
    pub tracks: usize,
    /// The number of plots of every track, over every radar.
    pub track_plots: TrackSizes,
    /// The mean and the largest time spread of an epoch's plots (latest minus earliest), seconds
    /// (0 without epochs): how far paired plots are from simultaneous.
    pub epoch_spread_s: (f64, f64),
    /// Whether every radar's plot times are in UTC (Unix seconds or ISO 8601), so that a figure
    /// can show them as UTC; otherwise they are seconds of an epoch the files do not state.
    pub utc_times: bool,
    /// What looks like a unit mistake (printed as warnings).
    pub findings: Vec<String>,
}

fn file_size(path: &std::path::Path) -> u64 {
    std::fs::metadata(path).map_or(0, |m| m.len())
}

fn total_bytes(cfg: &Config) -> u64 {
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

fn note_extra(ui: &dyn Reporter, file: &str, extra: &[String]) {
    if !extra.is_empty() {
        let list: Vec<String> = extra.iter().map(|c| format!("`{c}`")).collect();
        ui.note(&format!(
            "{file}: ignoring extra column(s) {}",
            list.join(", ")
        ));
    }
}

fn survey_navigation(
    inputs: &Inputs,
    input: &Input,
    ui: &dyn Reporter,
    bar: &dyn Progress,
) -> Result<NavExtent, InputError> {
    let file = input.name();
    let mut r = inputs.nav_reader(input)?;
    note_extra(ui, file, r.extra_columns());
    let first = r
        .next_fix()?
        .expect("a table without data rows is an error");
    let mut last = first;
    let mut fixes = 1u64;
    let mut reported = 0u64;
    let mut stats = NavStats::default();
    stats.add(&first);
    while let Some(f) = r.next_fix()? {
        stats.add(&f);
        last = f;
        fixes += 1;
        if fixes.is_multiple_of(PROGRESS_EVERY) {
            let b = r.bytes_read();
            bar.inc(b - reported);
            reported = b;
        }
    }
    bar.inc(r.bytes_read() - reported);
    Ok(NavExtent {
        file: file.to_string(),
        first,
        last,
        fixes,
        findings: stats.findings(file),
    })
}

/// A plot reader that also checks each plot time against the navigation span, and reports its
/// progress.
struct CheckedPlots<'a> {
    reader: PlotReader,
    nav: Option<&'a NavExtent>,
    bar: &'a dyn Progress,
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
            covered(
                nav,
                &p,
                self.reader.table().file(),
                self.reader.table().header(0),
            )?;
        }
        if self.reader.table().rows().is_multiple_of(PROGRESS_EVERY) {
            let b = self.reader.table().bytes_read();
            self.bar.inc(b - self.reported);
            self.reported = b;
        }
        Ok(Some(p))
    }
}

/// Groups the validated plots of every radar (`sources`, in radar order) by time and track and
/// counts what the survey reports.
fn count<S: Source<Item = Plot, Error = InputError>>(
    cfg: &Config,
    sources: Vec<S>,
    navigation: &[Option<NavExtent>],
    extents: &[NavExtent],
    origin: Origin,
    utc_times: bool,
) -> Result<Survey, InputError> {
    let n = cfg.radars.len();
    let mut grouper = Grouper::new(sources, cfg.pairing_tolerance_s);
    let mut plots = vec![0u64; n];
    let mut unpaired = vec![0u64; n];
    let mut pairs = 0u64;
    let mut span = vec![(f64::NAN, f64::NAN); n];
    let mut tracks = std::collections::BTreeSet::new();
    let mut spread = (0.0f64, 0.0f64);
    let mut stats: Vec<PlotStats> = cfg
        .radars
        .iter()
        .map(|r| PlotStats::with_noise(r.noise))
        .collect();
    let mut track_plots = TrackSizes::default();
    let mut seen = |i: usize, p: &Plot| {
        let t = p.time_s;
        track_plots.add(p.track);
        stats[i].add(p);
        plots[i] += 1;
        if plots[i] == 1 {
            span[i].0 = t;
        }
        span[i].1 = t;
    };
    while let Some(ev) = grouper.next_event()? {
        match ev {
            Grouped::Epoch(members) => {
                pairs += 1;
                tracks.insert(members[0].1.track());
                let (lo, hi) = members
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |a, m| {
                        (a.0.min(m.1.time_s), a.1.max(m.1.time_s))
                    });
                spread = (spread.0 + (hi - lo), spread.1.max(hi - lo));
                for (r, p) in members {
                    seen(r, &p);
                }
            }
            Grouped::Unpaired(r, p) => {
                unpaired[r] += 1;
                seen(r, &p);
            }
        }
    }
    // Unit mistakes no single value shows: the radar's height from its site or navigation.
    let mut findings = Vec::new();
    for (i, r) in cfg.radars.iter().enumerate() {
        let height_m = match (&r.site, &navigation[i]) {
            (SiteInput::Fixed(g), _) => g.height_m(),
            (_, Some(nav)) => nav.first.height_m,
            (_, None) => 0.0,
        };
        findings.extend(stats[i].findings(&r.plots_file, height_m));
    }
    for nav in extents.iter() {
        findings.extend(nav.findings.iter().cloned());
    }
    Ok(Survey {
        origin,
        findings,
        plots,
        pairs,
        unpaired,
        span_s: span,
        navigation: navigation.to_vec(),
        tracks: tracks.len(),
        track_plots,
        epoch_spread_s: (
            if pairs > 0 {
                spread.0 / pairs as f64
            } else {
                0.0
            },
            spread.1,
        ),
        utc_times,
    })
}

/// Refuses a plot whose time is outside its ship's navigation (`file` and `header` name the
/// plot's time in errors).
fn covered(nav: &NavExtent, p: &Plot, file: &str, header: &str) -> Result<(), InputError> {
    let outside = if p.time_s < nav.first.time_s {
        Some(("before the first", &nav.first))
    } else if p.time_s > nav.last.time_s {
        Some(("after the last", &nav.last))
    } else {
        None
    };
    match outside {
        Some((where_, fix)) => Err(InputError::at(
            file,
            p.line,
            format!(
                "time {} s is {where_} navigation fix ({}, line {}: {} s); navigation must \
                 cover every plot time",
                p.time_s, nav.file, fix.line, fix.time_s
            ),
        )
        .column(header)),
        None => Ok(()),
    }
}

/// Pass 1: validates the whole recording and pairs it by time (see the module docs). Notices
/// (extra columns, unpaired plots) go to stderr.
pub fn survey(cfg: &Config, ui: &dyn Reporter) -> Result<Survey, InputError> {
    let bytes = total_bytes(cfg);
    let bar = &*ui.progress(bytes, "checking", Unit::Bytes, bytes >= PROGRESS_MIN_BYTES);
    let inputs = Arc::new(Inputs::new(cfg)?);
    // Navigation first (every file at once, each once), so that plot times can be checked
    // against it.
    let mut distinct: Vec<&Input> = Vec::new();
    for i in 0..cfg.radars.len() {
        if let Some(n) = inputs.navigation(i)
            && !distinct.iter().any(|d| std::ptr::eq(*d, n))
        {
            distinct.push(n);
        }
    }
    let extents: Vec<Result<NavExtent, InputError>> = std::thread::scope(|s| {
        let jobs: Vec<_> = distinct
            .iter()
            .map(|input| {
                let inputs = &inputs;
                s.spawn(move || survey_navigation(inputs, input, ui, bar))
            })
            .collect();
        jobs.into_iter()
            .map(|j| j.join().expect("navigation survey thread panicked"))
            .collect()
    });
    let extents: Vec<NavExtent> = extents.into_iter().collect::<Result<_, _>>()?;
    let navigation: Vec<Option<NavExtent>> = (0..cfg.radars.len())
        .map(|i| {
            inputs.navigation(i).map(|n| {
                let k = distinct.iter().position(|d| std::ptr::eq(*d, n));
                extents[k.expect("every navigation input was surveyed")].clone()
            })
        })
        .collect();

    let mut readers = Vec::with_capacity(cfg.radars.len());
    let mut utc_times = true;
    for (i, r) in cfg.radars.iter().enumerate() {
        let reader = inputs.plot_reader(i)?;
        note_extra(ui, &r.plots_file, reader.table().extra_columns());
        // Quantity 0 of a plot table is its time.
        utc_times &= reader.table().unit(0).is_utc_time();
        readers.push(reader);
    }
    let result = std::thread::scope(|s| -> Result<Survey, InputError> {
        let sources = readers
            .into_iter()
            .zip(&navigation)
            .map(|(reader, nav)| {
                let mut c = CheckedPlots {
                    reader,
                    nav: nav.as_ref(),
                    bar,
                    reported: 0,
                };
                stream::spawn(s, move || c.next())
            })
            .collect();
        count(
            cfg,
            sources,
            &navigation,
            &extents,
            Origin::Files(inputs.clone()),
            utc_times,
        )
    });
    bar.finish();
    reported(cfg, result?, ui)
}

/// Pass 1 for a recording in memory (`radars` in the configuration's radar order, each named as
/// its plots are in messages): the plots' rows were checked when they were made (see
/// `registration_recording::rows`); here every plot time is checked against its navigation,
/// and the plots are grouped and counted as [`survey`] does for files.
pub fn survey_memory(
    cfg: &Config,
    radars: Vec<RadarRecording>,
    ui: &dyn Reporter,
) -> Result<Survey, InputError> {
    let mut extents = Vec::new();
    let mut navigation = Vec::with_capacity(radars.len());
    for (i, r) in radars.iter().enumerate() {
        navigation.push(match (&r.site, &cfg.radars[i].site) {
            (Site::Navigation(fixes), SiteInput::Navigation { file, .. }) => {
                let (Some(first), Some(last)) = (fixes.first(), fixes.last()) else {
                    return Err(InputError::file(file, "no navigation fixes"));
                };
                let mut stats = NavStats::default();
                fixes.iter().for_each(|f| stats.add(f));
                let e = NavExtent {
                    file: file.clone(),
                    first: *first,
                    last: *last,
                    fixes: fixes.len() as u64,
                    findings: stats.findings(file),
                };
                extents.push(e.clone());
                Some(e)
            }
            _ => None,
        });
    }
    let sources: Vec<_> = radars
        .iter()
        .zip(&navigation)
        .map(|(r, nav)| {
            let mut plots = r.plots.iter();
            FnSource(move || -> Result<Option<Plot>, InputError> {
                let Some(p) = plots.next() else {
                    return Ok(None);
                };
                if let Some(nav) = nav {
                    covered(nav, p, &r.name, PLOT_COLUMNS[0])?;
                }
                Ok(Some(*p))
            })
        })
        .collect();
    let survey = count(
        cfg,
        sources,
        &navigation,
        &extents,
        Origin::Memory(radars.clone().into()),
        // Arrays carry seconds of an epoch they do not state.
        false,
    )?;
    reported(cfg, survey, ui)
}

/// A counted survey, refused if it has no pairs; its findings and unpaired plots said.
fn reported(cfg: &Config, survey: Survey, ui: &dyn Reporter) -> Result<Survey, InputError> {
    if cfg.timing != crate::config::Timing::Paired {
        for f in &survey.findings {
            ui.warn(f);
        }
        return Ok(survey);
    }
    if survey.pairs == 0 {
        let spans: Vec<String> = cfg
            .radars
            .iter()
            .zip(&survey.plots)
            .zip(&survey.span_s)
            .map(|((r, p), (a, b))| format!("{} has {p} plots from {a} s to {b} s", r.plots_file))
            .collect();
        return Err(cfg.tolerance_error(format!(
            "no plot pairs within {} s: {}; check the time bases of the files (and the track \
             ids) or raise the tolerance",
            cfg.pairing_tolerance_s,
            spans.join(", "),
        )));
    }
    for f in &survey.findings {
        ui.warn(f);
    }
    if !survey.paired_plots_simultaneous(cfg.pairing_tolerance_s) {
        ui.warn(&format!(
            "the paired plots are not simultaneous: their times differ by {:.3} s on average (up \
             to {:.3} s), and a target's motion in that time is in no covariance; the radars seem \
             to scan at their own times: timing = \"own\" uses every plot at its own time",
            survey.epoch_spread_s.0, survey.epoch_spread_s.1
        ));
    }
    if survey.unpaired.iter().any(|&u| u > 0) {
        let counts: Vec<String> = cfg
            .radars
            .iter()
            .zip(&survey.plots)
            .zip(&survey.unpaired)
            .map(|((r, p), u)| format!("{u} of {p} in {}", r.plots_file))
            .collect();
        ui.note(&format!(
            "{} pairs; unpaired plots: {} (no partner within {} s)",
            survey.pairs,
            counts.join(", "),
            cfg.pairing_tolerance_s
        ));
    }
    Ok(survey)
}

/// Opens radar `radar`'s site: its navigation track or its fixed site.
pub fn open_site(inputs: &Inputs, radar: usize) -> Result<SiteTrack, InputError> {
    Ok(match inputs.site_of(radar) {
        SiteOf::Navigation(k) => {
            let input = inputs.file(k);
            let mut reader = inputs.nav_reader(input)?;
            let track = NavTrack::new(input.name(), Box::new(move || reader.next_fix()))?;
            SiteTrack::Moving(Box::new(track))
        }
        SiteOf::Fixed(g) => SiteTrack::Fixed(EnuFrame::at(g)),
    })
}

/// A producer of located plots.
pub type LocatedPlots = Box<dyn FnMut() -> Result<Option<Located>, InputError> + Send>;

/// A producer of located plots for radar `radar` of a surveyed recording (plots and navigation
/// read again as streams, or from memory).
pub fn located_plots(survey: &Survey, radar: usize) -> Result<LocatedPlots, InputError> {
    Ok(match &survey.origin {
        Origin::Files(inputs) => {
            let input = inputs.plots(radar);
            let mut reader = inputs.plot_reader(radar)?;
            Box::new(registration_recording::locate(
                input.name(),
                move || reader.next_plot(),
                open_site(inputs, radar)?,
            ))
        }
        Origin::Memory(radars) => {
            let r = &radars[radar];
            let site = r.site.track(&r.name)?;
            let all = radars.clone();
            let mut k = 0;
            Box::new(registration_recording::locate(
                &r.name,
                move || {
                    k += 1;
                    Ok(all[radar].plots.get(k - 1).copied())
                },
                site,
            ))
        }
    })
}

/// Pass 2: calls `f(epoch index, event)` for every epoch (and unpaired plot) in time order,
/// with a progress bar of `survey.pairs` epochs labelled `what`.
pub fn for_each_epoch(
    cfg: &Config,
    survey: &Survey,
    ui: &dyn Reporter,
    what: &str,
    mut f: impl FnMut(u64, Event<'_>) -> Result<(), Error>,
) -> Result<(), Error> {
    let mut producers = Vec::with_capacity(cfg.radars.len());
    for i in 0..cfg.radars.len() {
        producers.push(located_plots(survey, i)?);
    }
    let noise: Vec<MeasurementNoise> = cfg.radars.iter().map(|r| r.noise).collect();
    let bar = &*ui.progress(
        survey.pairs,
        what,
        Unit::Pairs,
        total_bytes(cfg) >= PROGRESS_MIN_BYTES,
    );
    let result = std::thread::scope(|s| -> Result<(), Error> {
        let sources: Vec<_> = producers.into_iter().map(|p| stream::spawn(s, p)).collect();
        let mut k = 0u64;
        registration_recording::for_each_epoch(
            sources,
            &noise,
            cfg.pairing_tolerance_s,
            |event| -> Result<(), Error> {
                let is_epoch = matches!(event, Event::Epoch { .. });
                f(k, event)?;
                if is_epoch {
                    k += 1;
                    if k.is_multiple_of(PROGRESS_EVERY) {
                        bar.set_position(k);
                    }
                }
                Ok(())
            },
        )
    });
    bar.finish();
    result
}
