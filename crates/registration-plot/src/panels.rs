//! Panel grids: one panel per series, its value with the ±1σ band over time.

use crate::{Error, register_font};
use plotters::prelude::*;
use std::path::Path;

const PANEL_W: u32 = 560;
const PANEL_H: u32 = 300;
const TITLE_H: u32 = 44;
const LINE: RGBColor = RGBColor(31, 119, 180);
const BAND: RGBColor = RGBColor(160, 196, 232);

/// One panel of a [`draw_panels`] grid: a series and its 1σ over time.
///
/// `time_s`, `values` and `sigmas` go point by point (the shortest sets the length).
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
    /// The 1σ of each value.
    pub sigmas: &'a [f64],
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

/// Draws `panels` under `title` into an SVG and a PNG file.
///
/// The panels fill a grid row by row: one column for one panel, two for up to eight, three
/// beyond; each panel is 560 × 300 pixels, under a 44-pixel title. Each panel shows its value as
/// a line and `value ± σ` as a shaded band, with a legend (`estimate`, `±1σ`). Its x range is
/// its first to last time; its y range covers every `value ± σ` after the first 5 % of the
/// points (so that a wide initial band, such as a prior's, does not flatten the rest), padded by
/// 8 %, and what lies outside is clipped. Registers the bundled font first ([`register_font`]).
pub fn draw_panels(svg: &Path, png: &Path, title: &str, panels: &[Panel<'_>]) -> Result<(), Error> {
    register_font()?;
    let (rows, cols) = grid(panels.len());
    let size = (cols as u32 * PANEL_W, rows as u32 * PANEL_H + TITLE_H);
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        draw_grid(root, title, panels).map_err(|e| Error::draw(svg, e))?;
    }
    {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        draw_grid(root, title, panels).map_err(|e| Error::draw(png, e))?;
    }
    Ok(())
}

/// The y range shown: every `value ± σ` after the first few percent of the history (the prior's
/// wide band would otherwise flatten the rest), padded; what lies outside is clipped.
fn y_range(v: &[f64], s: &[f64]) -> (f64, f64) {
    let skip = if v.len() > 20 { v.len() / 20 } else { 0 };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (x, e) in v.iter().zip(s).skip(skip) {
        if x.is_finite() && e.is_finite() {
            lo = lo.min(x - e);
            hi = hi.max(x + e);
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

/// The x range of a panel: its first to last time, widened by 1 s each side when empty.
fn x_range(t: &[f64]) -> (f64, f64) {
    let (mut x0, mut x1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0),
    );
    if x1 <= x0 {
        x0 -= 1.0;
        x1 += 1.0;
    }
    (x0, x1)
}

fn draw_grid<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    panels: &[Panel<'_>],
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let (rows, cols) = grid(panels.len());
    let areas = root.split_evenly((rows, cols));
    for (p, area) in panels.iter().zip(areas.iter()) {
        let (t, v, s) = (p.time_s, p.values, p.sigmas);
        let (x0, x1) = x_range(t);
        let (y0, y1) = y_range(v, s);
        let clip = |y: f64| y.clamp(y0, y1);
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(74)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(&p.y_label)
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 13))
            .light_line_style(TRANSPARENT)
            .draw()?;
        let band: Vec<(f64, f64)> = t
            .iter()
            .zip(v.iter().zip(s))
            .map(|(t, (x, e))| (*t, clip(x + e)))
            .chain(
                t.iter()
                    .zip(v.iter().zip(s))
                    .rev()
                    .map(|(t, (x, e))| (*t, clip(x - e))),
            )
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(band, BAND.mix(0.7).filled())))?
            .label("±1σ")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], BAND.filled()));
        // The value where it is inside the shown range, as separate runs of points.
        let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for (t, x) in t.iter().zip(v) {
            if (y0..=y1).contains(x) {
                runs.last_mut().expect("one run").push((*t, *x));
            } else if !runs.last().expect("one run").is_empty() {
                runs.push(Vec::new());
            }
        }
        chart
            .draw_series(
                runs.into_iter()
                    .filter(|r| !r.is_empty())
                    .map(|r| PathElement::new(r, LINE.stroke_width(2))),
            )?
            .label("estimate")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], LINE.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(170, 170, 170))
            .label_font(("sans-serif", 12))
            .draw()?;
    }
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

    #[test]
    fn y_range_skips_the_prior_transient() {
        let mut v = vec![0.0; 100];
        let mut s = vec![1.0; 100];
        s[0] = 500.0;
        v[50] = 2.0;
        let (lo, hi) = y_range(&v, &s);
        assert!(lo < -1.0 && lo > -2.0 && hi > 3.0 && hi < 4.0, "{lo} {hi}");
    }

    #[test]
    fn x_range_of_empty_and_single_times() {
        assert_eq!(x_range(&[]), (0.0, 1.0));
        assert_eq!(x_range(&[5.0]), (4.0, 6.0));
        assert_eq!(x_range(&[1.0, 3.0]), (1.0, 3.0));
    }
}
