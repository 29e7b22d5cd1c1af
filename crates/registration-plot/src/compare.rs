//! Comparison grids: panels of several curves each (estimators against a bound), one legend.

use crate::axis::{extent, linear_range, log_range, log_ticks, tick_label};
use crate::legend::{Legend, Look, REFERENCE, draw_line, draw_marker, look};
use crate::panels::grid;
use crate::{Error, register_font};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

const PANEL_W: u32 = 560;
const PANEL_H: u32 = 300;
const TITLE_H: u32 = 44;
const MAX_TICKS: usize = 6;

/// One curve of a [`ComparisonPanel`].
#[derive(Debug, Clone, Copy)]
pub struct Curve<'a> {
    /// The legend entry; curves of the same label share a colour across panels.
    pub label: &'a str,
    /// One value per x of the panel; non-finite values (and, on a log axis, non-positive ones)
    /// leave a gap, so a curve may start late.
    pub values: &'a [f64],
}

/// One panel of a [`draw_comparison`] grid.
#[derive(Debug, Clone)]
pub struct ComparisonPanel<'a> {
    /// The caption above the panel.
    pub title: String,
    /// The y axis description, unit included (`RMSE / CRLB`).
    pub y_label: String,
    /// The x of each point; values and x go point by point (the shorter sets the length).
    pub x: &'a [f64],
    /// The curves.
    pub curves: &'a [Curve<'a>],
}

/// Options of a [`draw_comparison`] figure.
#[derive(Debug, Clone, Default)]
pub struct ComparisonStyle {
    /// The x axis description of every panel, unit included (`time (s)`).
    pub x_label: String,
    /// Whether the y axes are logarithmic.
    pub log_y: bool,
    /// Whether the x axes are logarithmic (points at x ≤ 0 are then left out).
    pub log_x: bool,
    /// A horizontal line at this y in every panel, drawn dashed black with this legend entry
    /// (`(1.0, "CRLB")`); left out when not finite, or not positive on a log axis.
    pub reference: Option<(f64, String)>,
}

/// Draws `panels` under `title` into an SVG and a PNG file, with one legend below them.
///
/// The panels fill a grid row by row (one column for one panel, two up to eight, three beyond),
/// each 560 × 300 pixels, under a 44-pixel title. The legend below has as many lines of 24
/// pixels as its entries need at the figure's width, plus 16: twelve panels of a few short
/// labels make 1680 × 1284 pixels.
///
/// Curves are told apart by their label, in order of first appearance over all panels, so a
/// label keeps its look from panel to panel: each gets a Tableau 10 colour, from the sixth on a
/// dashed line with a marker (circle, triangle, square, diamond, cross), which keeps them apart
/// in grey print, and past the tenth the colours again with other dash patterns; any number of
/// labels is drawn. The legend lists each label once, then the reference line.
///
/// A panel's x range is that of its finite x (on a log axis, `style.log_x`, of its positive x,
/// padded); its y range covers every value it shows and the reference, padded; on a log axis
/// (`style.log_y`) only positive values are shown. Ticks are round numbers (`0.5, 1, 2, 5, 10`,
/// or powers of ten, on a log axis). A panel with nothing
/// to show says `no values to show`; no panels make a valid figure of only the title, 560 ×
/// 344 pixels, without a legend. Registers the bundled font first ([`register_font`]).
///
/// # Errors
///
/// [`Error::Font`], or [`Error::Draw`] naming the file that could not be written.
pub fn draw_comparison(
    svg: &Path,
    png: &Path,
    title: &str,
    style: &ComparisonStyle,
    panels: &[ComparisonPanel<'_>],
) -> Result<(), Error> {
    let labels = labels(panels);
    register_font()?;
    let reference = style
        .reference
        .as_ref()
        .filter(|(y, _)| !panels.is_empty() && y.is_finite() && (*y > 0.0 || !style.log_y));
    let mut entries: Vec<(&str, Look)> = labels
        .iter()
        .enumerate()
        .map(|(i, l)| (*l, look(i)))
        .collect();
    if let Some((_, name)) = reference {
        entries.push((name, REFERENCE));
    }
    let (rows, cols) = grid(panels.len());
    let width = cols as u32 * PANEL_W;
    let legend = Legend::new(&entries, width);
    let size = (width, rows as u32 * PANEL_H + TITLE_H + legend.height());
    let figure = Figure {
        title,
        style,
        reference: reference.map(|(y, _)| *y),
        labels: &labels,
        legend,
        panels,
    };
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        figure.draw(root).map_err(|e| Error::draw(svg, e))?;
    }
    {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        figure.draw(root).map_err(|e| Error::draw(png, e))?;
    }
    Ok(())
}

/// The distinct curve labels, in order of first appearance.
fn labels<'a>(panels: &[ComparisonPanel<'a>]) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    for c in panels.iter().flat_map(|p| p.curves) {
        if !out.contains(&c.label) {
            out.push(c.label);
        }
    }
    out
}

/// The runs of consecutive points that can be drawn: finite x, and values that pass `keep`.
fn runs(x: &[f64], values: &[f64], keep: impl Fn(f64) -> bool) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (&x, &v) in x.iter().zip(values) {
        let last = out.last_mut().expect("one run");
        if x.is_finite() && keep(v) {
            last.push((x, v));
        } else if !last.is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

/// What every panel shares.
struct Figure<'a> {
    title: &'a str,
    style: &'a ComparisonStyle,
    reference: Option<f64>,
    labels: &'a [&'a str],
    legend: Legend<'a>,
    panels: &'a [ComparisonPanel<'a>],
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

impl Figure<'_> {
    fn keep(&self) -> impl Fn(f64) -> bool + use<> {
        let log = self.style.log_y;
        move |v: f64| v.is_finite() && (v > 0.0 || !log)
    }

    /// The x values shown: finite, and positive on a log axis.
    fn keep_x(&self) -> impl Fn(f64) -> bool + use<> {
        let log = self.style.log_x;
        move |x: f64| x.is_finite() && (x > 0.0 || !log)
    }

    /// `x` with what cannot be shown as NaN (so that the curves break there).
    fn shown_x(&self, x: &[f64]) -> Vec<f64> {
        let keep = self.keep_x();
        x.iter()
            .map(|v| if keep(*v) { *v } else { f64::NAN })
            .collect()
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let root = root.titled(self.title, ("sans-serif", 22))?;
        let (_, h) = root.dim_in_pixel();
        let (body, legend) = root.split_vertically(h.saturating_sub(self.legend.height()));
        let (rows, cols) = grid(self.panels.len());
        for (p, area) in self
            .panels
            .iter()
            .zip(body.split_evenly((rows, cols)).iter())
        {
            self.panel(area, p)?;
        }
        self.legend.draw(&legend)?;
        root.present()?;
        Ok(())
    }

    /// Chooses the panel's axes, then draws it.
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        p: &ComparisonPanel<'_>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let n = p.curves.iter().map(|c| c.values.len()).max().unwrap_or(0);
        let all_x = self.shown_x(p.x);
        let x = &all_x[..all_x.len().min(n)];
        let (x0, x1) = if self.style.log_x {
            log_range(extent(x.iter().copied(), f64::is_finite))
        } else {
            match extent(x.iter().copied(), f64::is_finite) {
                Some((a, b)) if b > a => (a, b),
                Some((a, _)) => (a - 1.0, a + 1.0),
                None => (0.0, 1.0),
            }
        };
        let keep = self.keep();
        let shown = p.curves.iter().flat_map(|c| {
            c.values
                .iter()
                .zip(x)
                .filter(|(_, x)| x.is_finite())
                .map(|(v, _)| *v)
        });
        let data = extent(shown.chain(self.reference), &keep);
        if self.style.log_y {
            let (lo, hi) = log_range(data);
            let ys = (lo..hi)
                .log_scale()
                .with_key_points(log_ticks(lo, hi, MAX_TICKS));
            self.with_x(area, p, (x0, x1), ys, lo * (hi / lo).powf(0.75))
        } else {
            let (lo, hi) = linear_range(data);
            self.with_x(area, p, (x0, x1), lo..hi, lo + 0.75 * (hi - lo))
        }
    }

    /// Draws a panel on the given y axis and the x axis of the style.
    fn with_x<DB: DrawingBackend, Y>(
        &self,
        area: &DrawingArea<DB, Shift>,
        p: &ComparisonPanel<'_>,
        (x0, x1): (f64, f64),
        ys: Y,
        y_note: f64,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
        Y: AsRangedCoord<Value = f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        if self.style.log_x {
            let xs = (x0..x1)
                .log_scale()
                .with_key_points(log_ticks(x0, x1, MAX_TICKS));
            self.chart(area, p, xs, ys, y_note)
        } else {
            self.chart(area, p, x0..x1, ys, y_note)
        }
    }

    /// Draws a panel on the given axes (plotters' round ticks on a linear one); a note at
    /// `y_note` when there is nothing to show.
    fn chart<DB: DrawingBackend, X, Y>(
        &self,
        area: &DrawingArea<DB, Shift>,
        p: &ComparisonPanel<'_>,
        xs: X,
        ys: Y,
        y_note: f64,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
        X: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y: AsRangedCoord<Value = f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let px = self.shown_x(p.x);
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(64)
            .build_cartesian_2d(xs, ys)?;
        chart
            .configure_mesh()
            .x_desc(&self.style.x_label)
            .y_desc(&p.y_label)
            .x_labels(MAX_TICKS)
            .y_labels(MAX_TICKS)
            .x_label_formatter(&|v| tick_label(*v))
            .y_label_formatter(&|v| tick_label(*v))
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 13))
            .bold_line_style(RGBColor(228, 228, 228))
            .light_line_style(TRANSPARENT)
            .draw()?;
        let (x0, x1) = {
            let r = chart.x_range();
            (r.start, r.end)
        };
        let mut drawn = false;
        for c in p.curves {
            let i = self.labels.iter().position(|l| *l == c.label).unwrap_or(0);
            let look = look(i);
            let runs = runs(&px, c.values, self.keep());
            drawn |= !runs.is_empty();
            for run in runs {
                if let [single] = run[..] {
                    // A point between gaps, too short for a line.
                    let dot = Circle::new(single, 2, look.colour.filled());
                    chart.plotting_area().draw(&dot)?;
                } else {
                    draw_line(chart.plotting_area(), run, look)?;
                }
            }
            if let Some(m) = look.marker {
                // About eight markers a curve, staggered so that curves do not share them.
                let n = px.len().min(c.values.len());
                let step = (n / 8).max(1);
                let offset = (i.saturating_sub(5) * step) / 5;
                let keep = self.keep();
                let at = px
                    .iter()
                    .zip(c.values)
                    .enumerate()
                    .filter(|(k, (x, v))| k % step == offset && x.is_finite() && keep(**v))
                    .map(|(_, (x, v))| (*x, *v));
                for c in at {
                    draw_marker(chart.plotting_area(), m, c, look.colour)?;
                }
            }
        }
        if let Some(y) = self.reference {
            draw_line(chart.plotting_area(), vec![(x0, y), (x1, y)], REFERENCE)?;
        }
        if !drawn {
            let style = ("sans-serif", 14)
                .into_font()
                .color(&RGBColor(120, 120, 120))
                .pos(Pos::new(HPos::Center, VPos::Center));
            chart.draw_series(std::iter::once(Text::new(
                "no values to show",
                ((x0 + x1) / 2.0, y_note),
                style,
            )))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_in_order_of_first_appearance() {
        let v = [1.0];
        let a = [
            Curve {
                label: "b",
                values: &v,
            },
            Curve {
                label: "a",
                values: &v,
            },
        ];
        let b = [
            Curve {
                label: "a",
                values: &v,
            },
            Curve {
                label: "c",
                values: &v,
            },
        ];
        let panel = |curves| ComparisonPanel {
            title: String::new(),
            y_label: String::new(),
            x: &v,
            curves,
        };
        assert_eq!(labels(&[panel(&a), panel(&b)]), ["b", "a", "c"]);
        assert!(labels(&[]).is_empty());
    }

    #[test]
    fn runs_break_at_gaps() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0, f64::NAN, 6.0, 7.0];
        let v = [f64::NAN, 1.0, 2.0, -1.0, 4.0, 5.0, 6.0, 7.0];
        let positive = |v: f64| v.is_finite() && v > 0.0;
        assert_eq!(
            runs(&x, &v, positive),
            [
                vec![(1.0, 1.0), (2.0, 2.0)],
                vec![(4.0, 4.0)],
                vec![(6.0, 6.0), (7.0, 7.0)]
            ]
        );
        assert_eq!(runs(&x, &v, f64::is_finite)[0].len(), 4);
        assert!(runs(&x, &[f64::NAN; 8], f64::is_finite).is_empty());
        // The shorter of x and the values sets the length.
        assert_eq!(runs(&x[..2], &v, f64::is_finite), [vec![(1.0, 1.0)]]);
    }
}
