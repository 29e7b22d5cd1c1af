//! The recording's inputs: each file once, which radar reads which, and how its columns are
//! written.

use crate::config::{Config, SiteInput};
use crate::error::InputError;
use registration_frames::Geodetic;
use registration_recording::csvio::{Input, NavReader, PlotReader, STDIN, TableFormat};
use registration_recording::{NavFix, RadarRecording};
use std::path::{Path, PathBuf};
use std::sync::Arc;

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
    /// What looks implausible in it ([`registration_recording::plausible`]).
    pub findings: Vec<String>,
}

/// Where a radar is: its navigation input, or a fixed site.
#[derive(Debug, Clone, Copy)]
pub(super) enum SiteOf {
    Navigation(usize),
    Fixed(Geodetic),
}

/// The recording's input files, each once (a file named twice, e.g. the navigation of two radars
/// on one ship, is one input), and which radar reads which.
#[derive(Debug)]
pub struct Inputs {
    files: Vec<Input>,
    plots: Vec<usize>,
    sites: Vec<SiteOf>,
    /// Per input file, how its columns are written.
    formats: Vec<TableFormat>,
}

/// What identifies a file: standard input, or its canonical path (so that `a.csv` and `./a.csv`
/// are one input).
fn identity(path: &Path) -> PathBuf {
    if path.as_os_str() == STDIN {
        return path.to_path_buf();
    }
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
}

impl Inputs {
    /// The inputs of `cfg`. Two radars reading one plot file are refused (a plot belongs to one
    /// radar).
    pub fn new(cfg: &Config) -> Result<Self, InputError> {
        let mut files: Vec<Input> = Vec::new();
        let mut ids: Vec<PathBuf> = Vec::new();
        let mut formats: Vec<TableFormat> = Vec::new();
        let mut index = |path: &Path, name: &str, format: &TableFormat| {
            let id = identity(path);
            match ids.iter().position(|i| *i == id) {
                Some(k) if formats[k] != *format => Err(InputError::file(
                    &cfg.file,
                    format!(
                        "`{name}` is read by two radars with different column maps, units or \
                         filters; give both the same"
                    ),
                )),
                Some(k) => Ok(k),
                None => {
                    ids.push(id);
                    files.push(Input::new(path, name));
                    formats.push(format.clone());
                    Ok(files.len() - 1)
                }
            }
        };
        let mut plots = Vec::with_capacity(cfg.radars.len());
        let mut sites = Vec::with_capacity(cfg.radars.len());
        for (i, r) in cfg.radars.iter().enumerate() {
            let k = index(&r.plots, &r.plots_file, &r.plot_format)?;
            if let Some(j) = plots.iter().position(|&p| p == k) {
                return Err(InputError::file(
                    &cfg.file,
                    format!(
                        "{} and {} read the same plot file `{}`; each radar needs its own",
                        cfg.radars[j].name, r.name, r.plots_file
                    ),
                ));
            }
            plots.push(k);
            sites.push(match &r.site {
                SiteInput::Navigation { path, file } => {
                    SiteOf::Navigation(index(path, file, &r.nav_format)?)
                }
                SiteInput::Fixed(g) => SiteOf::Fixed(*g),
            });
            debug_assert_eq!(sites.len(), i + 1);
        }
        Ok(Self {
            files,
            plots,
            sites,
            formats,
        })
    }

    /// Radar `radar`'s plot input.
    pub fn plots(&self, radar: usize) -> &Input {
        &self.files[self.plots[radar]]
    }

    /// A reader of radar `radar`'s plots, from the start.
    pub fn plot_reader(&self, radar: usize) -> Result<PlotReader, InputError> {
        let k = self.plots[radar];
        let input = &self.files[k];
        PlotReader::from_reader_as(input.open()?, input.name(), &self.formats[k])
    }

    /// A reader of navigation input `input` (one of [`Inputs::navigation`]), from the start.
    pub fn nav_reader(&self, input: &Input) -> Result<NavReader, InputError> {
        let k = self
            .files
            .iter()
            .position(|f| std::ptr::eq(f, input))
            .expect("an input of these inputs");
        NavReader::from_reader_as(input.open()?, input.name(), &self.formats[k])
    }

    /// Radar `radar`'s navigation input (`None` for a fixed site).
    pub fn navigation(&self, radar: usize) -> Option<&Input> {
        match self.sites[radar] {
            SiteOf::Navigation(k) => Some(&self.files[k]),
            SiteOf::Fixed(_) => None,
        }
    }
}

/// Where a recording's plots and navigation are.
#[derive(Debug, Clone)]
pub enum Origin {
    /// The configuration's files.
    Files(Arc<Inputs>),
    /// Plots and sites in memory (e.g. arrays from Python), validated by [`super::survey_memory`].
    Memory(Arc<[RadarRecording]>),
}

impl Inputs {
    /// Where radar `radar` is: its navigation input's index, or its fixed site.
    pub(super) fn site_of(&self, radar: usize) -> SiteOf {
        self.sites[radar]
    }

    /// Input file number `k`.
    pub(super) fn file(&self, k: usize) -> &Input {
        &self.files[k]
    }
}
