//! The estimate-history figure: one panel per component, the estimate with its ±1σ band over
//! time, and a panel of the per-pair NIS against its 95% chi-square band, as SVG and PNG, drawn by
//! `registration-plot` (bundled DejaVu Sans font, no system font libraries). This module only
//! turns the components, their history and the NIS blocks into panels.
//!
//! Units as a user reads them: metres, degrees, and the range gain in ppm (10⁻⁶) rather than
//! the bare ratio. The time axis is UTC when every plots file's times are (Unix seconds or ISO
//! 8601), otherwise seconds since the recording's first plot. A batch estimate (MAP, maximum
//! likelihood) has no history: its panels show the final value and ±1σ over the recording, and
//! the subtitle says so.

use crate::error::Error;
use crate::text::plus_minus;
use registration_estimators::{Component, Unit};
use registration_plot::{Band, Panel, TimeAxis};
use registration_recording::NisBlock;
use std::path::Path;

/// What the figure shows besides the components.
pub struct FigureInput<'a> {
    /// The title.
    pub title: &'a str,
    /// The components, in the history's order.
    pub components: &'a [Component],
    /// The time of each history point, seconds.
    pub time_s: &'a [f64],
    /// Per component, the estimate at each time (display units: m, 1, deg).
    pub values: &'a [Vec<f64>],
    /// Per component, its 1σ at each time.
    pub sigmas: &'a [Vec<f64>],
    /// The NIS of the last pass in blocks of pairs (or plots), with the pairs per block.
    pub nis: (&'a [NisBlock], u64),
    /// Whether the times are Unix seconds (UTC).
    pub utc: bool,
    /// The recording's first plot time, seconds (the origin when not UTC).
    pub first_time_s: f64,
    /// A batch estimate without history (MAP, ML): shown as its final value.
    pub batch: bool,
    /// What one NIS is of: "pair" (paired plots) or "plot" (every plot at its own time).
    pub unit_of_nis: &'a str,
}

/// A component's display unit for the figure and the factor from the history's display unit
/// (m, 1, deg): the range gain in ppm.
fn figure_unit(c: &Component) -> (&'static str, f64) {
    match c.unit() {
        Unit::Dimensionless => ("ppm", 1e6),
        u => (u.name(), 1.0),
    }
}

/// Draws the figure into `svg` and `png`.
pub fn draw_estimates(svg: &Path, png: &Path, f: &FigureInput<'_>) -> Result<(), Error> {
    let n = f.time_s.len();
    // Batch: the final value and 1σ over the whole recording (two points).
    let span: Vec<f64> = match (f.time_s.first(), f.time_s.last()) {
        (Some(a), Some(b)) if f.batch => vec![*a, *b],
        _ => f.time_s.to_vec(),
    };
    let scaled: Vec<(Vec<f64>, Vec<f64>)> = f
        .components
        .iter()
        .zip(f.values.iter().zip(f.sigmas))
        .map(|(c, (v, s))| {
            let k = figure_unit(c).1;
            let pick = |x: &Vec<f64>| -> Vec<f64> {
                if f.batch {
                    let last = x.last().copied().unwrap_or(f64::NAN);
                    vec![last * k; span.len()]
                } else {
                    x.iter().take(n).map(|y| y * k).collect()
                }
            };
            (pick(v), pick(s))
        })
        .collect();
    let mut panels: Vec<Panel<'_>> = f
        .components
        .iter()
        .zip(&scaled)
        .map(|(c, (v, s))| panel(c, &span, v, s))
        .collect();
    let (blocks, per_block) = f.nis;
    let nis_t: Vec<f64> = blocks.iter().map(|b| b.time_s).collect();
    let nis_v: Vec<f64> = blocks.iter().map(|b| b.mean_per_row).collect();
    let nis_lo: Vec<f64> = blocks.iter().map(|b| b.band.0).collect();
    let nis_hi: Vec<f64> = blocks.iter().map(|b| b.band.1).collect();
    let line = if per_block > 1 {
        format!(
            "NIS per measurement, mean of {per_block} {}s",
            f.unit_of_nis
        )
    } else {
        format!("NIS per measurement, each {}", f.unit_of_nis)
    };
    if !blocks.is_empty() {
        panels.push(Panel {
            title: format!(
                "NIS of the last pass ({}): 1 when the noise σ and model fit",
                if f.batch {
                    "residuals at the solution"
                } else {
                    "innovations"
                }
            ),
            y_label: "NIS / measurement".into(),
            time_s: &nis_t,
            values: &nis_v,
            band: Band::Between {
                low: &nis_lo,
                high: &nis_hi,
                line: &line,
                band: "95% chi-square band",
            },
        });
    }
    let axis = match (
        f.utc,
        registration_recording::csvio::utc_day(f.first_time_s),
    ) {
        (true, Some((midnight_s, date))) => TimeAxis::Utc { midnight_s, date },
        _ => TimeAxis::SinceFirstPlot {
            origin_s: f.first_time_s,
        },
    };
    let subtitle = f
        .batch
        .then_some("batch estimate: no history; the final value and its ±1σ over the recording");
    registration_plot::draw_panels(svg, png, f.title, subtitle, &panels, &axis).map_err(plot_error)
}

/// The panel of component `c`: captioned with its final `value ± σ`, its y axis in its unit.
fn panel<'a>(c: &Component, time_s: &'a [f64], v: &'a [f64], s: &'a [f64]) -> Panel<'a> {
    let unit = figure_unit(c).0;
    let title = match (v.last(), s.last()) {
        (Some(x), Some(e)) => format!("{} {}: {} {unit}", c.symbol(), c.key(), plus_minus(*x, *e)),
        _ => format!("{} {}", c.symbol(), c.key()),
    };
    Panel {
        title,
        y_label: format!("{} ({unit})", c.symbol()),
        time_s,
        values: v,
        band: Band::Sigma(s),
    }
}

/// The command's failure for a figure that could not be drawn or written.
fn plot_error(e: registration_plot::Error) -> Error {
    match e {
        registration_plot::Error::Draw { path, message } => Error::write(&path, message),
        e => Error::Failure(e.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use registration_estimators::ComponentKind;

    #[test]
    fn the_gain_is_in_ppm_and_angles_in_degrees() {
        let gain = Component::new(ComponentKind::RangeGain, 0);
        assert_eq!(figure_unit(&gain), ("ppm", 1e6));
        let el = Component::new(ComponentKind::Elevation, 1);
        assert_eq!(figure_unit(&el), ("deg", 1.0));
        let r = Component::new(ComponentKind::RangeOffset, 0);
        assert_eq!(figure_unit(&r), ("m", 1.0));
    }
}
