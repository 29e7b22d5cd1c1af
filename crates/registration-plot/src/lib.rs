//! The figures of the registration workspace, as SVG and PNG, with a bundled font.
//!
//! Shared by `xtask` (the paper's figures) and `radar-registration` (the estimate history):
//!
//! * [`draw`]: one line chart of several [`Series`] over a common time axis (the RMSE curves of
//!   the paper reproduction), each in a [`Style`], with optional shaded bands, curves that do not
//!   set the y range (bounds, reference values) and one legend below the plot;
//! * [`draw_panels`]: a grid of [`Panel`]s, one per series, each the value with its band (±1σ, or
//!   any two ends: [`Band`]) over time in seconds or UTC ([`TimeAxis`]), one legend for the grid
//!   (the estimate history of `radar-registration estimate`, with its NIS);
//! * [`draw_comparison`]: a grid of [`ComparisonPanel`]s of several [`Curve`]s each, with one
//!   shared legend and an optional reference line, on linear or log y axes
//!   ([`ComparisonStyle`]): estimators compared against a bound.
//!
//! All write the same figure to an SVG and a PNG file, with [`plotters`]' pure-Rust backends.
//!
//! # Font
//!
//! Text is drawn in DejaVu Sans, bundled in the crate ([`FONT`], from `assets/DejaVuSans.ttf`)
//! and registered as plotters' `sans-serif` family by [`register_font`], so that no system font
//! or font library is needed. The drawing functions register it themselves.
//!
//! The font is not under the crate's license (MIT OR Apache-2.0): it is Bitstream Vera with the
//! DejaVu changes in the public domain, under the Bitstream Vera font license, whose text is
//! [`FONT_LICENSE`] (`assets/DejaVuSans-LICENSE.txt`). That license allows redistribution with
//! its notice; modified fonts must be renamed.

mod axis;
mod compare;
mod legend;
mod line;
mod panels;

pub use compare::{ComparisonPanel, ComparisonStyle, Curve, draw_comparison};
pub use line::{Series, Style, draw, draw_with_band_label};
pub use panels::{Band, Panel, TimeAxis, draw_panels};

use plotters::style::FontStyle;
use std::path::PathBuf;

/// The bundled DejaVu Sans (TrueType), as registered by [`register_font`].
pub static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The license of [`FONT`] (the DejaVu fonts' Bitstream Vera license, Debian copyright format).
pub const FONT_LICENSE: &str = include_str!("../assets/DejaVuSans-LICENSE.txt");

/// What can go wrong while drawing a figure.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// plotters refused the bundled font.
    #[error("cannot register the bundled font")]
    Font,
    /// Drawing or writing a figure file failed.
    #[error("{}: cannot write: {message}", path.display())]
    Draw {
        /// The figure file.
        path: PathBuf,
        /// What plotters reported.
        message: String,
    },
}

impl Error {
    fn draw(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        Error::Draw {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}

/// Registers the bundled DejaVu Sans ([`FONT`]) as plotters' `sans-serif` family.
///
/// The registration happens once per process; later calls return its outcome.
pub fn register_font() -> Result<(), Error> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok { Ok(()) } else { Err(Error::Font) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn font_registers_twice() {
        register_font().unwrap();
        register_font().unwrap();
        assert!(FONT_LICENSE.contains("Bitstream"));
    }
}
