//! The estimate-history figure: one panel per component, the estimate with its ±1σ band over
//! time, as SVG and PNG (bundled DejaVu Sans font, no system font libraries).

use crate::error::Error;
use crate::estimate::History;
use plotters::prelude::*;
use plotters::style::FontStyle;
use registration_estimators::{Component, Unit};
use std::path::Path;

static FONT: &[u8] = include_bytes!("../../../xtask/assets/DejaVuSans.ttf");

/// Registers the bundled font as `sans-serif` (once per process).
fn register_font() -> Result<(), Error> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(Error::Failure("cannot register the bundled font".into()))
    }
}

const PANEL_W: u32 = 560;
const PANEL_H: u32 = 300;
const TITLE_H: u32 = 44;
const LINE: RGBColor = RGBColor(31, 119, 180);
const BAND: RGBColor = RGBColor(160, 196, 232);

fn grid(n: usize) -> (usize, usize) {
    let cols = match n {
        0 | 1 => 1,
        2..=8 => 2,
        _ => 3,
    };
    (n.div_ceil(cols).max(1), cols)
}

/// Draws `history` of `components` into `svg` and `png`.
pub fn draw_estimates(
    svg: &Path,
    png: &Path,
    title: &str,
    components: &[Component],
    history: &History,
) -> Result<(), Error> {
    register_font()?;
    let (rows, cols) = grid(components.len());
    let size = (cols as u32 * PANEL_W, rows as u32 * PANEL_H + TITLE_H);
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        panels(root, title, components, history).map_err(|e| Error::write(svg, e))?;
    }
    {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        panels(root, title, components, history).map_err(|e| Error::write(png, e))?;
    }
    Ok(())
}

fn unit_label(c: &Component) -> &'static str {
    match c.unit() {
        Unit::Metres => "m",
        Unit::Dimensionless => "1",
        Unit::Degrees => "deg",
    }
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

/// `value ± sigma` with three significant digits of `sigma`.
pub fn plus_minus(value: f64, sigma: f64) -> String {
    let d = if sigma > 0.0 && sigma.is_finite() {
        (2 - sigma.log10().floor() as i32).clamp(0, 12) as usize
    } else {
        6
    };
    format!("{value:.d$} ± {sigma:.d$}")
}

fn panels<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    components: &[Component],
    h: &History,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let (rows, cols) = grid(components.len());
    let areas = root.split_evenly((rows, cols));
    let t = &h.time_s;
    let (mut x0, mut x1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0),
    );
    if x1 <= x0 {
        x0 -= 1.0;
        x1 += 1.0;
    }
    for (i, (c, area)) in components.iter().zip(areas.iter()).enumerate() {
        let (v, s) = (&h.values[i], &h.sigmas[i]);
        let (y0, y1) = y_range(v, s);
        let clip = |y: f64| y.clamp(y0, y1);
        let unit = unit_label(c);
        let caption = match (v.last(), s.last()) {
            (Some(x), Some(e)) => {
                format!("{} {}: {} {unit}", c.symbol(), c.key(), plus_minus(*x, *e))
            }
            _ => format!("{} {}", c.symbol(), c.key()),
        };
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(74)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(format!("{} ({unit})", c.symbol()))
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
        // The estimate where it is inside the shown range, as separate runs of points.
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
    fn plus_minus_rounds_to_sigma() {
        assert_eq!(plus_minus(467.7538, 178.4546), "468 ± 178");
        assert_eq!(plus_minus(0.0079300, 0.0021641), "0.00793 ± 0.00216");
        assert_eq!(plus_minus(-0.02234, 0.05524), "-0.0223 ± 0.0552");
    }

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
}
