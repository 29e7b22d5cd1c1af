//! Panel grids: one panel per series, its value with a band (±1σ, or any two ends) over time,
//! one legend for the whole grid, and a time axis in seconds or in UTC.

use crate::axis::linear_ticks;
use crate::legend::{Legend, Look};
use crate::{Error, register_font};
use plotters::prelude::*;
use std::path::Path;

const OTHER_LINE: RGBColor = RGBColor(20, 20, 20);
const OTHER_BAND: RGBColor = RGBColor(190, 190, 190);

/// The band of a [`Panel`].
#[derive(Debug, Clone, Copy)]
pub enum Band<'a> {
    /// `value ± σ`, σ at each time: drawn blue, named "estimate" and "±1σ" in the legend.
    Sigma(&'a [f64]),
    /// From `low` to `high` at each time: drawn black on grey, named `line` and `band`.
    Between {
        /// Lower ends.
        low: &'a [f64],
        /// Upper ends.
        high: &'a [f64],
        /// The legend's name of the line.
        line: &'a str,
        /// The legend's name of the band.
        band: &'a str,
    },
}

/// The time axis of a [`draw_panels`] grid.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeAxis {
    /// Seconds since `origin_s` (in the panels' time unit), labelled "time since the first plot
    /// (s)".
    SinceFirstPlot {
        /// The time shown as 0.
        origin_s: f64,
    },
    /// UTC: the panels' times are Unix seconds; ticks at round times of day, `HH:MM:SS`, the
    /// axis labelled "time (UTC), DATE".
    Utc {
        /// Unix seconds of midnight UTC of the first day shown.
        midnight_s: f64,
        /// That day, `YYYY-MM-DD`.
        date: String,
    },
}

impl TimeAxis {
    fn origin(&self) -> f64 {
        match self {
            TimeAxis::SinceFirstPlot { origin_s } => *origin_s,
            TimeAxis::Utc { midnight_s, .. } => *midnight_s,
        }
    }
    fn label(&self) -> String {
        match self {
            TimeAxis::SinceFirstPlot { .. } => "time since the first plot (s)".into(),
            TimeAxis::Utc { date, .. } => format!("time (UTC), {date}"),
        }
    }
}

/// Round ticks of a time-of-day axis over `lo..hi` seconds after midnight: multiples of the
/// smallest of 1, 2, 5, 10, 15, 30 s, 1, 2, 5, 10, 15, 30 min, 1, 2, 3, 6, 12 h, 1 day that leaves at
/// most `max`.
pub(crate) fn time_of_day_ticks(lo: f64, hi: f64, max: usize) -> Vec<f64> {
    const STEPS: [f64; 18] = [
        1.0, 2.0, 5.0, 10.0, 15.0, 30.0, 60.0, 120.0, 300.0, 600.0, 900.0, 1800.0, 3600.0, 7200.0,
        10800.0, 21600.0, 43200.0, 86400.0,
    ];
    if !(lo.is_finite() && hi.is_finite() && hi > lo) || max == 0 {
        return Vec::new();
    }
    for step in STEPS {
        let (a, b) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
        if b - a < max as i64 {
            return (a..=b).map(|i| i as f64 * step).collect();
        }
    }
    linear_ticks(lo, hi, max)
}

/// `HH:MM:SS` of `s` seconds after midnight (`+Nd ` before it from the next day on).
pub(crate) fn time_of_day(s: f64) -> String {
    let total = s.round() as i64;
    let (days, rest) = (total.div_euclid(86_400), total.rem_euclid(86_400));
    let hms = format!(
        "{:02}:{:02}:{:02}",
        rest / 3600,
        rest % 3600 / 60,
        rest % 60
    );
    if days == 0 {
        hms
    } else {
        format!("{days:+}d {hms}")
    }
}

const PANEL_W: u32 = 560;
const PANEL_H: u32 = 300;
const TITLE_H: u32 = 44;
const LINE: RGBColor = RGBColor(31, 119, 180);
const BAND: RGBColor = RGBColor(160, 196, 232);

/// One panel of a [`draw_panels`] grid: a series and its band over time.
///
/// `time_s`, `values` and the band go point by point (the shortest sets the length).
#[derive(Debug, Clone)]
pub struct Panel<'a> {
    /// The caption above the panel.
    pub title: String,
    /// The y axis description, unit included (`Δr1 (m)`).
    pub y_label: String,
    /// The time of each point, seconds, increasing.
    pub time_s: &'a [f64],
    /// The value at each time.
    pub values: &'a [f64],
    /// The band around the values.
    pub band: Band<'a>,
}

impl Panel<'_> {
    /// The band's ends at point `i`.
    fn ends(&self, i: usize) -> (f64, f64) {
        match self.band {
            Band::Sigma(s) => (self.values[i] - s[i], self.values[i] + s[i]),
            Band::Between { low, high, .. } => (low[i], high[i]),
        }
    }
    fn len(&self) -> usize {
        let band = match self.band {
            Band::Sigma(s) => s.len(),
            Band::Between { low, high, .. } => low.len().min(high.len()),
        };
        self.time_s.len().min(self.values.len()).min(band)
    }
    fn colours(&self) -> (RGBColor, RGBColor) {
        match self.band {
            Band::Sigma(_) => (LINE, BAND),
            Band::Between { .. } => (OTHER_LINE, OTHER_BAND),
        }
    }
}

/// Rows and columns of the grid of `n` panels: one column for one panel, two up to eight, three
/// beyond.
pub(crate) fn grid(n: usize) -> (usize, usize) {
    let cols = match n {
        0 | 1 => 1,
        2..=8 => 2,
        _ => 3,
    };
    (n.div_ceil(cols).max(1), cols)
}

/// Draws `panels` under `title` (and a `subtitle` line, if any) into an SVG and a PNG file.
///
/// The panels fill a grid row by row: one column for one panel, two for up to eight, three
/// beyond; each panel is 560 × 300 pixels, under a 44-pixel title (66 with a subtitle). Each
/// panel shows its value as a line and its band shaded. One legend below the grid names the
/// lines and bands (one entry per kind of band present). Every panel's x range is the first to
/// the last time of all panels, on `axis`; a panel's y range covers its band after the first 5 %
/// of its points (so that a wide initial band, such as a prior's, does not flatten the rest),
/// padded by 8 %, and what lies outside is clipped. Registers the bundled font first
/// ([`register_font`]).
pub fn draw_panels(
    svg: &Path,
    png: &Path,
    title: &str,
    subtitle: Option<&str>,
    panels: &[Panel<'_>],
    axis: &TimeAxis,
) -> Result<(), Error> {
    register_font()?;
    let mut entries: Vec<(&str, Look)> = Vec::new();
    let look = |colour: RGBColor, band: bool| Look {
        colour,
        dash: None,
        marker: None,
        width: 2,
        band,
    };
    if panels.iter().any(|p| matches!(p.band, Band::Sigma(_))) {
        entries.push(("estimate", look(LINE, false)));
        entries.push(("±1σ", look(BAND, true)));
    }
    let mut seen: Vec<(&str, &str)> = Vec::new();
    for p in panels {
        if let Band::Between { line, band, .. } = p.band
            && !seen.contains(&(line, band))
        {
            seen.push((line, band));
            entries.push((line, look(OTHER_LINE, false)));
            entries.push((band, look(OTHER_BAND, true)));
        }
    }
    let (rows, cols) = grid(panels.len());
    let legend = Legend::new(&entries, cols as u32 * PANEL_W);
    let title_h = if subtitle.is_some() {
        TITLE_H + 22
    } else {
        TITLE_H
    };
    let size = (
        cols as u32 * PANEL_W,
        rows as u32 * PANEL_H + title_h + legend.height(),
    );
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        draw_grid(root, title, subtitle, panels, axis, &legend, title_h)
            .map_err(|e| Error::draw(svg, e))?;
    }
    {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        draw_grid(root, title, subtitle, panels, axis, &legend, title_h)
            .map_err(|e| Error::draw(png, e))?;
    }
    Ok(())
}

/// The y range shown: the band after the first few percent of the points (the prior's wide band
/// would otherwise flatten the rest), padded; what lies outside is clipped.
fn y_range(p: &Panel<'_>) -> (f64, f64) {
    let n = p.len();
    let skip = if n > 20 { n / 20 } else { 0 };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in skip..n {
        let (a, b) = p.ends(i);
        if a.is_finite() && b.is_finite() && p.values[i].is_finite() {
            lo = lo.min(a).min(p.values[i]);
            hi = hi.max(b).max(p.values[i]);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08)
        .max(1e-12 * hi.abs().max(lo.abs()))
        .max(1e-15);
    (lo - pad, hi + pad)
}

/// The x range: the first to last time of every panel, widened by 1 s each side when empty.
fn x_range(panels: &[Panel<'_>]) -> (f64, f64) {
    let firsts = panels.iter().filter_map(|p| p.time_s.first().copied());
    let lasts = panels.iter().filter_map(|p| p.time_s.last().copied());
    let (mut x0, mut x1) = (
        firsts.fold(f64::INFINITY, f64::min),
        lasts.fold(f64::NEG_INFINITY, f64::max),
    );
    if !(x0.is_finite() && x1.is_finite()) {
        (x0, x1) = (0.0, 1.0);
    }
    if x1 <= x0 {
        x0 -= 1.0;
        x1 += 1.0;
    }
    (x0, x1)
}

#[allow(clippy::too_many_arguments)]
fn draw_grid<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    subtitle: Option<&str>,
    panels: &[Panel<'_>],
    axis: &TimeAxis,
    legend: &Legend<'_>,
    title_h: u32,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (w, h) = root.dim_in_pixel();
    let (head, rest) = root.split_vertically(title_h);
    let (body, legend_area) = rest.split_vertically(h - title_h - legend.height());
    let centre = plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Center,
    );
    head.draw_text(
        title,
        &("sans-serif", 22).into_font().color(&BLACK).pos(centre),
        ((w / 2) as i32, 22),
    )?;
    if let Some(sub) = subtitle {
        head.draw_text(
            sub,
            &("sans-serif", 16)
                .into_font()
                .color(&RGBColor(90, 90, 90))
                .pos(centre),
            ((w / 2) as i32, 48),
        )?;
    }
    let origin = axis.origin();
    let (t0, t1) = x_range(panels);
    let (x0, x1) = (t0 - origin, t1 - origin);
    let ticks = match axis {
        TimeAxis::Utc { .. } => time_of_day_ticks(x0, x1, 5),
        TimeAxis::SinceFirstPlot { .. } => linear_ticks(x0, x1, 6),
    };
    let utc = matches!(axis, TimeAxis::Utc { .. });
    let x_label = axis.label();
    let (rows, cols) = grid(panels.len());
    let areas = body.split_evenly((rows, cols));
    for (p, area) in panels.iter().zip(areas.iter()) {
        let n = p.len();
        let t: Vec<f64> = p.time_s[..n].iter().map(|t| t - origin).collect();
        let (line_colour, band_colour) = p.colours();
        let (y0, y1) = y_range(p);
        let clip = |y: f64| y.clamp(y0, y1);
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, ("sans-serif", 15))
            .margin(8)
            .margin_right(18)
            .x_label_area_size(34)
            .y_label_area_size(74)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(&x_label)
            .y_desc(&p.y_label)
            .x_labels(0)
            .y_labels(6)
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 13))
            .light_line_style(TRANSPARENT)
            .draw()?;
        // The x ticks at round times (plotters' own would be round numbers of seconds).
        let base = area.get_base_pixel();
        let tick_font = ("sans-serif", 12).into_font().color(&BLACK).pos(
            plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Top,
            ),
        );
        for x in &ticks {
            let (px, py) = chart.backend_coord(&(*x, y0));
            let (px, py) = (px - base.0, py - base.1);
            area.draw(&PathElement::new(vec![(px, py), (px, py + 5)], BLACK))?;
            let text = if utc {
                time_of_day(*x)
            } else {
                crate::axis::tick_label(*x)
            };
            area.draw_text(&text, &tick_font, (px, py + 7))?;
        }
        let band: Vec<(f64, f64)> = (0..n)
            .map(|i| (t[i], clip(p.ends(i).1)))
            .chain((0..n).rev().map(|i| (t[i], clip(p.ends(i).0))))
            .filter(|(_, y)| y.is_finite())
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(
            band,
            band_colour.mix(0.7).filled(),
        )))?;
        // The value where it is inside the shown range, as separate runs of points.
        let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for (t, x) in t.iter().zip(p.values) {
            if (y0..=y1).contains(x) {
                runs.last_mut().expect("one run").push((*t, *x));
            } else if !runs.last().expect("one run").is_empty() {
                runs.push(Vec::new());
            }
        }
        chart.draw_series(
            runs.into_iter()
                .filter(|r| !r.is_empty())
                .map(|r| PathElement::new(r, line_colour.stroke_width(2))),
        )?;
    }
    legend.draw(&legend_area)?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_shapes() {
        assert_eq!(grid(1), (1, 1));
        assert_eq!(grid(8), (4, 2));
        assert_eq!(grid(12), (4, 3));
        assert_eq!(grid(14), (5, 3));
    }

    fn panel<'a>(t: &'a [f64], v: &'a [f64], s: &'a [f64]) -> Panel<'a> {
        Panel {
            title: String::new(),
            y_label: String::new(),
            time_s: t,
            values: v,
            band: Band::Sigma(s),
        }
    }

    #[test]
    fn y_range_skips_the_prior_transient() {
        let t = vec![0.0; 100];
        let mut v = vec![0.0; 100];
        let mut s = vec![1.0; 100];
        s[0] = 500.0;
        v[50] = 2.0;
        let (lo, hi) = y_range(&panel(&t, &v, &s));
        assert!(lo < -1.0 && lo > -2.0 && hi > 3.0 && hi < 4.0, "{lo} {hi}");
    }

    #[test]
    fn x_range_of_empty_and_single_times() {
        assert_eq!(x_range(&[]), (0.0, 1.0));
        assert_eq!(x_range(&[panel(&[5.0], &[1.0], &[1.0])]), (4.0, 6.0));
        assert_eq!(
            x_range(&[
                panel(&[1.0, 3.0], &[1.0; 2], &[1.0; 2]),
                panel(&[0.5, 2.0], &[1.0; 2], &[1.0; 2])
            ]),
            (0.5, 3.0)
        );
    }

    #[test]
    fn utc_ticks_are_round_times_of_day() {
        // 08:30:00.25 to 08:46:40: every 5 minutes.
        let t = time_of_day_ticks(30_600.25, 31_600.0, 5);
        assert_eq!(t, vec![30_900.0, 31_200.0, 31_500.0]);
        assert_eq!(time_of_day(t[0]), "08:35:00");
        assert_eq!(time_of_day(86_400.0 + 61.0), "+1d 00:01:01");
        assert!(time_of_day_ticks(5.0, 5.0, 5).is_empty());
    }
}
