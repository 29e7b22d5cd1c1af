//! Line charts as SVG and PNG with plotters, with a bundled font (no system font libraries).

use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Registers the bundled DejaVu Sans as the `sans-serif` family (idempotent).
pub fn register_font() -> Result<(), Box<dyn std::error::Error>> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("cannot register the bundled font".into())
    }
}

/// Colour and dash of a curve.
#[derive(Debug, Clone, Copy)]
pub enum Style {
    Red,
    Blue,
    RedDashed,
    BlueDashed,
    Black,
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

/// One curve.
pub struct Series<'a> {
    pub label: &'a str,
    pub values: Vec<f64>,
    pub style: Style,
}

/// Draws the same chart to an SVG and a PNG file.
pub fn draw(
    svg: &Path,
    png: &Path,
    title: &str,
    ylabel: &str,
    x: &[f64],
    series: &[Series<'_>],
) -> Result<(), Box<dyn std::error::Error>> {
    {
        let root = SVGBackend::new(svg, (1000, 620)).into_drawing_area();
        chart(root, title, ylabel, x, series)?;
    }
    {
        let root = BitMapBackend::new(png, (1000, 620)).into_drawing_area();
        chart(root, title, ylabel, x, series)?;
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
