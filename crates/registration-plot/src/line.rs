//! Line charts: several curves over a common time axis, each with an optional shaded band,
//! and one legend below the plot, where it hides no curve.

use crate::legend::{Legend, Look};
use crate::{Error, register_font};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Width of a line chart and height of its plot (title, axes, curves), pixels (SVG units); the
/// legend below adds its own height.
const SIZE: (u32, u32) = (1000, 600);

const RED: RGBColor = RGBColor(214, 39, 40);
const BLUE: RGBColor = RGBColor(31, 119, 180);
const BLACK: RGBColor = RGBColor(20, 20, 20);
const GREEN: RGBColor = RGBColor(44, 160, 44);
const GREY: RGBColor = RGBColor(110, 110, 110);
const ORANGE: RGBColor = RGBColor(255, 127, 14);
const PURPLE: RGBColor = RGBColor(148, 103, 189);

/// Colour and dash of a curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    /// Solid red.
    Red,
    /// Solid blue.
    Blue,
    /// Dashed red.
    RedDashed,
    /// Dashed blue.
    BlueDashed,
    /// Solid black (near-black).
    Black,
    /// Solid green.
    Green,
    /// Dotted red (a bound, say).
    RedDotted,
    /// Dotted blue.
    BlueDotted,
    /// Long thin dashes, red (a second bound).
    RedLongDashed,
    /// Long thin dashes, blue.
    BlueLongDashed,
    /// Dotted orange (a third curve's bound).
    OrangeDotted,
    /// Dotted purple (a fourth curve's bound).
    PurpleDotted,
    /// Long thin dashes, orange.
    OrangeLongDashed,
    /// Long thin dashes, purple.
    PurpleLongDashed,
    /// Thin grey dash-dot-like short dashes: a reference value (a true value, a threshold).
    Reference,
}

impl Style {
    fn look(self) -> Look {
        use Style::*;
        let colour = match self {
            Red | RedDashed | RedDotted | RedLongDashed => RED,
            Blue | BlueDashed | BlueDotted | BlueLongDashed => BLUE,
            Black => BLACK,
            Green => GREEN,
            OrangeDotted | OrangeLongDashed => ORANGE,
            PurpleDotted | PurpleLongDashed => PURPLE,
            Reference => GREY,
        };
        let (dash, width) = match self {
            Red | Blue | Black | Green => (None, 2),
            RedDashed | BlueDashed => (Some((10, 6)), 2),
            RedDotted | BlueDotted | OrangeDotted | PurpleDotted => (Some((2, 4)), 2),
            RedLongDashed | BlueLongDashed | OrangeLongDashed | PurpleLongDashed => {
                (Some((16, 5)), 1)
            }
            Reference => (Some((6, 3)), 1),
        };
        Look {
            colour,
            dash,
            marker: None,
            width,
            band: false,
        }
    }
}

/// One curve of a [`draw`] chart.
#[derive(Debug, Clone)]
pub struct Series<'a> {
    /// The legend entry.
    pub label: &'a str,
    /// One value per time of the chart's x axis; non-finite values are left out of the curve.
    pub values: Vec<f64>,
    /// Colour and dash.
    pub style: Style,
    /// A band around the curve (lower and upper end at each time), shaded in its colour; its
    /// ends count for the y range like the values.
    pub band: Option<(Vec<f64>, Vec<f64>)>,
    /// Whether the curve sets the y range. A curve that does not (a bound, a reference value)
    /// is drawn only where it lies inside the range the others set.
    pub sets_range: bool,
}

impl<'a> Series<'a> {
    /// A curve without band that sets the y range.
    pub fn new(label: &'a str, values: Vec<f64>, style: Style) -> Self {
        Self {
            label,
            values,
            style,
            band: None,
            sets_range: true,
        }
    }
    /// With the band `low` to `high` (one pair of ends per time).
    pub fn with_band(mut self, low: Vec<f64>, high: Vec<f64>) -> Self {
        self.band = Some((low, high));
        self
    }
    /// Drawn only inside the y range the other curves set (see [`Series::sets_range`]).
    pub fn reference(mut self) -> Self {
        self.sets_range = false;
        self
    }
}

/// Draws the same line chart to an SVG and a PNG file (1000 pixels wide, 600 high plus the
/// legend's lines).
///
/// The x axis is time in seconds, from 0 to the last of `x` (at least 1); the y axis runs from 0
/// to 5 % above the largest finite value (or band end) of the series that set the range
/// ([`Series::sets_range`]). Each series is drawn against `x` point by point (the shorter of the
/// two sets the length), its band shaded under the curves. The legend is below the plot, in
/// as many columns as fit, with one entry "shaded: {band_label}" when some series has a band; a
/// curve that does not set the range and has no point inside it is named "(outside the plotted
/// range)" there.
/// Registers the bundled font first ([`register_font`]).
pub fn draw(
    svg: &Path,
    png: &Path,
    title: &str,
    ylabel: &str,
    x: &[f64],
    series: &[Series<'_>],
) -> Result<(), Error> {
    draw_with_band_label(svg, png, title, ylabel, x, series, "Monte Carlo 95% band")
}

/// [`draw`], naming the bands `band_label` in the legend.
pub fn draw_with_band_label(
    svg: &Path,
    png: &Path,
    title: &str,
    ylabel: &str,
    x: &[f64],
    series: &[Series<'_>],
    band_label: &str,
) -> Result<(), Error> {
    register_font()?;
    let band_entry = format!("shaded: {band_label}");
    // A curve that does not set the range and lies wholly outside it says so in the legend.
    let top = y_top(series);
    let labels: Vec<String> = series
        .iter()
        .map(|s| {
            if !s.sets_range && visible_runs(x, &s.values, top).is_empty() {
                format!("{} (outside the plotted range)", s.label)
            } else {
                s.label.to_string()
            }
        })
        .collect();
    let mut entries: Vec<(&str, Look)> = series
        .iter()
        .zip(&labels)
        .map(|(s, l)| (l.as_str(), s.style.look()))
        .collect();
    if series.iter().any(|s| s.band.is_some()) {
        entries.push((
            band_entry.as_str(),
            Look {
                colour: GREY,
                dash: None,
                marker: None,
                width: 2,
                band: true,
            },
        ));
    }
    let legend = Legend::new(&entries, SIZE.0);
    let size = (SIZE.0, SIZE.1 + legend.height());
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        chart(root, title, ylabel, x, series, &legend).map_err(|e| Error::draw(svg, e))?;
    }
    {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        chart(root, title, ylabel, x, series, &legend).map_err(|e| Error::draw(png, e))?;
    }
    Ok(())
}

/// The largest finite value or band end of the series that set the range.
fn y_top(series: &[Series<'_>]) -> f64 {
    let y_max = series
        .iter()
        .filter(|s| s.sets_range)
        .flat_map(|s| {
            s.values
                .iter()
                .chain(s.band.iter().flat_map(|(_, hi)| hi.iter()))
        })
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max(*v));
    if y_max > 0.0 { y_max * 1.05 } else { 1.0 }
}

/// The runs of consecutive points whose value is finite and within `0..=top`.
fn visible_runs(x: &[f64], v: &[f64], top: f64) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (t, y) in x.iter().zip(v) {
        if y.is_finite() && (0.0..=top).contains(y) {
            runs.last_mut().expect("one run").push((*t, *y));
        } else if !runs.last().expect("one run").is_empty() {
            runs.push(Vec::new());
        }
    }
    runs.retain(|r| !r.is_empty());
    runs
}

fn chart<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    ylabel: &str,
    x: &[f64],
    series: &[Series<'_>],
    legend: &Legend<'_>,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (plot_area, legend_area) = root.split_vertically(SIZE.1);
    let x_max = x.last().copied().unwrap_or(1.0).max(1.0);
    let y_max = y_top(series);
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| {
            if y_max >= 20.0 {
                format!("{v:.0}")
            } else if y_max >= 2.0 {
                format!("{v:.1}")
            } else {
                format!("{v:.2}")
            }
        })
        .y_desc(ylabel)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    // Bands first, under every curve.
    for s in series {
        let Some((lo, hi)) = &s.band else { continue };
        let clip = |y: f64| y.clamp(0.0, y_max);
        let pts: Vec<(f64, f64, f64)> = x
            .iter()
            .zip(lo.iter().zip(hi))
            .filter(|(_, (l, h))| l.is_finite() && h.is_finite())
            .map(|(t, (l, h))| (*t, clip(*l), clip(*h)))
            .collect();
        if pts.len() < 2 {
            continue;
        }
        let polygon: Vec<(f64, f64)> = pts
            .iter()
            .map(|(t, _, h)| (*t, *h))
            .chain(pts.iter().rev().map(|(t, l, _)| (*t, *l)))
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(
            polygon,
            s.style.look().colour.mix(0.16).filled(),
        )))?;
    }
    for s in series {
        let look = s.style.look();
        for run in visible_runs(x, &s.values, y_max) {
            crate::legend::draw_line(chart.plotting_area(), run, look)?;
        }
    }
    legend.draw(&legend_area)?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_do_not_set_the_range_and_bands_do() {
        let s = [
            Series::new("a", vec![1.0, 2.0], Style::Red).with_band(vec![0.5, 1.5], vec![1.5, 4.0]),
            Series::new("bound", vec![100.0, 0.5], Style::RedDotted).reference(),
        ];
        assert!((y_top(&s) - 4.2).abs() < 1e-12, "{}", y_top(&s));
        assert_eq!(y_top(&[]), 1.0);
    }

    #[test]
    fn out_of_range_points_split_the_curve() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let v = [1.0, 9.0, 2.0, f64::NAN, 3.0];
        let runs = visible_runs(&x, &v, 5.0);
        assert_eq!(
            runs,
            vec![vec![(0.0, 1.0)], vec![(2.0, 2.0)], vec![(4.0, 3.0)]]
        );
    }

    #[test]
    fn styles_are_told_apart() {
        let all = [
            Style::Red,
            Style::Blue,
            Style::RedDashed,
            Style::BlueDashed,
            Style::Black,
            Style::Green,
            Style::RedDotted,
            Style::BlueDotted,
            Style::RedLongDashed,
            Style::BlueLongDashed,
            Style::OrangeDotted,
            Style::PurpleDotted,
            Style::OrangeLongDashed,
            Style::PurpleLongDashed,
            Style::Reference,
        ];
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                let (la, lb) = (a.look(), b.look());
                assert!(
                    la.colour != lb.colour || la.dash != lb.dash || la.width != lb.width,
                    "{a:?} and {b:?} look alike"
                );
            }
        }
    }
}
