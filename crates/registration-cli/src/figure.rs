//! The estimate-history figure: one panel per component, the estimate with its ±1σ band over
//! time, as SVG and PNG, drawn by `registration-plot` (bundled DejaVu Sans font, no system font
//! libraries). This module only turns the components and their history into panels.

use crate::error::Error;
use crate::text::plus_minus;
use registration_estimators::Component;
use registration_plot::Panel;
use std::path::Path;

/// Draws the history of `components` into `svg` and `png`: `values[i]` and `sigmas[i]` are
/// component `i`'s estimate and 1σ (display units) at each of `time_s` (seconds).
pub fn draw_estimates(
    svg: &Path,
    png: &Path,
    title: &str,
    components: &[Component],
    time_s: &[f64],
    values: &[Vec<f64>],
    sigmas: &[Vec<f64>],
) -> Result<(), Error> {
    let panels: Vec<Panel<'_>> = components
        .iter()
        .zip(values.iter().zip(sigmas))
        .map(|(c, (v, s))| panel(c, time_s, v, s))
        .collect();
    registration_plot::draw_panels(svg, png, title, &panels).map_err(plot_error)
}

/// The panel of component `c`: captioned with its final `value ± σ`, its y axis in its unit.
fn panel<'a>(c: &Component, time_s: &'a [f64], v: &'a [f64], s: &'a [f64]) -> Panel<'a> {
    let unit = c.unit().name();
    let title = match (v.last(), s.last()) {
        (Some(x), Some(e)) => format!("{} {}: {} {unit}", c.symbol(), c.key(), plus_minus(*x, *e)),
        _ => format!("{} {}", c.symbol(), c.key()),
    };
    Panel {
        title,
        y_label: format!("{} ({unit})", c.symbol()),
        time_s,
        values: v,
        sigmas: s,
    }
}

/// The command's failure for a figure that could not be drawn or written.
fn plot_error(e: registration_plot::Error) -> Error {
    match e {
        registration_plot::Error::Draw { path, message } => Error::write(&path, message),
        e => Error::Failure(e.to_string()),
    }
}
