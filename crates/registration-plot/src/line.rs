//! Line charts: several curves over a common time axis.

use crate::{Error, register_font};
use plotters::prelude::*;
use std::path::Path;

/// Size of a line chart, pixels (SVG units).
const SIZE: (u32, u32) = (1000, 620);

/// Colour and dash of a curve.
#[derive(Debug, Clone, Copy)]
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
}

impl Style {
    fn colour(self) -> RGBColor {
        match self {
            Style::Red | Style::RedDashed => RGBColor(214, 39, 40),
            Style::Blue | Style::BlueDashed => RGBColor(31, 119, 180),
            Style::Black => RGBColor(20, 20, 20),
            Style::Green => RGBColor(44, 160, 44),
        }
    }
    fn dashed(self) -> bool {
        matches!(self, Style::RedDashed | Style::BlueDashed)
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
}

/// Draws the same line chart to an SVG and a PNG file (1000 × 620 pixels).
///
/// The x axis is time in seconds, from 0 to the last of `x` (at least 1); the y axis runs from 0
/// to 5 % above the largest finite value of any series. Each series is drawn against `x` point by
/// point (the shorter of the two sets the length), with its legend in the upper right corner.
/// Registers the bundled font first ([`register_font`]).
pub fn draw(
    svg: &Path,
    png: &Path,
    title: &str,
    ylabel: &str,
    x: &[f64],
    series: &[Series<'_>],
) -> Result<(), Error> {
    register_font()?;
    {
        let root = SVGBackend::new(svg, SIZE).into_drawing_area();
        chart(root, title, ylabel, x, series).map_err(|e| Error::draw(svg, e))?;
    }
    {
        let root = BitMapBackend::new(png, SIZE).into_drawing_area();
        chart(root, title, ylabel, x, series).map_err(|e| Error::draw(png, e))?;
    }
    Ok(())
}

fn chart<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    ylabel: &str,
    x: &[f64],
    series: &[Series<'_>],
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let x_max = x.last().copied().unwrap_or(1.0).max(1.0);
    let y_max = series
        .iter()
        .flat_map(|s| s.values.iter())
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max(*v));
    let y_max = if y_max > 0.0 { y_max * 1.05 } else { 1.0 };
    let mut chart = ChartBuilder::on(&root)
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
    for s in series {
        let colour = s.style.colour();
        let points: Vec<(f64, f64)> = x
            .iter()
            .copied()
            .zip(s.values.iter().copied())
            .filter(|(_, v)| v.is_finite())
            .collect();
        let style = ShapeStyle::from(&colour).stroke_width(2);
        if s.style.dashed() {
            chart
                .draw_series(DashedLineSeries::new(points, 10, 6, style))?
                .label(s.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 8, y)], style));
        } else {
            chart
                .draw_series(LineSeries::new(points, style))?
                .label(s.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(160, 160, 160))
        .label_font(("sans-serif", 16))
        .draw()?;
    root.present()?;
    Ok(())
}
