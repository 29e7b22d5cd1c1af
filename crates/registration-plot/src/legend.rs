//! How comparison curves look, and the shared legend that names them.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

const LEGEND_ROW: u32 = 24;
const LEGEND_PAD: u32 = 16;
/// Length of a legend entry's line sample, pixels.
const SAMPLE: i32 = 36;
const LEGEND_FONT: u32 = 14;

/// Tableau 10 (matplotlib's `tab10`), in its usual order.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Marker shapes of curves 6 to 10, in order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Marker {
    Circle,
    Triangle,
    Square,
    Diamond,
    Cross,
}

/// How a curve is drawn.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Look {
    pub(crate) colour: RGBColor,
    /// Dash and gap lengths, pixels; solid when `None`.
    pub(crate) dash: Option<(u32, u32)>,
    pub(crate) marker: Option<Marker>,
    /// Line width, pixels.
    pub(crate) width: u32,
    /// A shaded band: its legend sample is a filled box, not a line.
    pub(crate) band: bool,
}

/// Dash and gap lengths of the labels past the first ten, ten labels each: dotted, long-dashed,
/// short-dashed, then these again (with other markers).
const LATER_DASHES: [(u32, u32); 3] = [(3, 3), (14, 7), (6, 3)];

/// The look of the `i`-th label (any number of them): the first ten each a Tableau 10 colour,
/// solid for the first five and dashed with a marker after; each later ten the ten colours again,
/// with a dash pattern of their own ([`LATER_DASHES`]) and a marker, so that no two of the first
/// forty look alike and every label from the sixth on carries a marker (for grey print).
pub(crate) fn look(i: usize) -> Look {
    const MARKERS: [Marker; 5] = [
        Marker::Circle,
        Marker::Triangle,
        Marker::Square,
        Marker::Diamond,
        Marker::Cross,
    ];
    let (ten, within) = (i / PALETTE.len(), i % PALETTE.len());
    let (dash, marker) = match (ten, within.checked_sub(5)) {
        (0, None) => (None, None),
        (0, Some(j)) => (Some((10, 5)), Some(MARKERS[j])),
        (t, _) => (
            Some(LATER_DASHES[(t - 1) % LATER_DASHES.len()]),
            Some(MARKERS[(within + t) % MARKERS.len()]),
        ),
    };
    Look {
        colour: PALETTE[within],
        dash,
        marker,
        width: 2,
        band: false,
    }
}

/// The look of the reference line: dashed black.
pub(crate) const REFERENCE: Look = Look {
    colour: BLACK,
    dash: Some((7, 5)),
    marker: None,
    width: 2,
    band: false,
};

/// The shared legend: entries in lines of equal columns, centred.
pub(crate) struct Legend<'a> {
    entries: &'a [(&'a str, Look)],
    column: u32,
    columns: usize,
}

impl<'a> Legend<'a> {
    /// Lays `entries` out in as many equal columns as fit in `width` pixels (one at least).
    pub(crate) fn new(entries: &'a [(&'a str, Look)], width: u32) -> Self {
        let font = ("sans-serif", LEGEND_FONT).into_font();
        let text = entries
            .iter()
            .map(|(l, _)| font.box_size(l).map_or(8 * l.len() as u32, |(w, _)| w))
            .max()
            .unwrap_or(0);
        // Sample, 8-pixel gap, the longest label, 28 pixels to the next column.
        let column = SAMPLE as u32 + 8 + text + 28;
        let fit = ((width.saturating_sub(2 * LEGEND_PAD)) / column).max(1) as usize;
        Legend {
            entries,
            column,
            columns: fit.min(entries.len()).max(1),
        }
    }

    fn lines(&self) -> u32 {
        self.entries.len().div_ceil(self.columns) as u32
    }

    /// Pixels the legend needs below the panels; none without entries.
    pub(crate) fn height(&self) -> u32 {
        if self.entries.is_empty() {
            0
        } else {
            self.lines() * LEGEND_ROW + LEGEND_PAD
        }
    }

    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        if self.entries.is_empty() {
            return Ok(());
        }
        let (w, _) = area.dim_in_pixel();
        let used = self.columns as u32 * self.column;
        let x0 = (w.saturating_sub(used) / 2) as i32;
        let y0 = (LEGEND_PAD / 2) as i32;
        // A frame 6 pixels left of the first entry, 14 (half a column gap) right of the last.
        area.draw(&Rectangle::new(
            [
                (x0 - 6, y0 - 4),
                (
                    x0 + used as i32 - 14,
                    y0 + (self.lines() * LEGEND_ROW) as i32 + 4,
                ),
            ],
            RGBColor(170, 170, 170),
        ))?;
        let text = ("sans-serif", LEGEND_FONT)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        for (k, (label, look)) in self.entries.iter().enumerate() {
            let x = x0 + (k % self.columns) as i32 * self.column as i32 + 4;
            let y = y0 + (k / self.columns) as i32 * LEGEND_ROW as i32 + LEGEND_ROW as i32 / 2;
            if look.band {
                area.draw(&Rectangle::new(
                    [(x, y - 6), (x + SAMPLE, y + 6)],
                    look.colour.mix(0.3).filled(),
                ))?;
            } else {
                draw_line(area, vec![(x, y), (x + SAMPLE, y)], *look)?;
            }
            if let Some(m) = look.marker {
                draw_marker(area, m, (x + SAMPLE / 2, y), look.colour)?;
            }
            area.draw_text(label, &text, (x + SAMPLE + 8, y))?;
        }
        Ok(())
    }
}

/// Draws a line through `points` in the colour, dash and width of `look`.
pub(crate) fn draw_line<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    points: Vec<CT::From>,
    look: Look,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    CT::From: Clone,
{
    let stroke = look.colour.stroke_width(look.width);
    match look.dash {
        Some((d, g)) => area.draw(&DashedPathElement::new(points, d, g, stroke)),
        None => area.draw(&PathElement::new(points, stroke)),
    }
}

/// Draws a filled marker of `colour` centred on `at`.
pub(crate) fn draw_marker<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    m: Marker,
    at: CT::From,
    colour: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let at = EmptyElement::at(at);
    if m == Marker::Circle {
        area.draw(&(at + Circle::new((0, 0), 4, colour.filled())))
    } else {
        area.draw(&(at + Polygon::new(outline(m), colour.filled())))
    }
}

/// The outline of a marker around its centre, pixels (about 10 wide).
fn outline(m: Marker) -> Vec<(i32, i32)> {
    match m {
        Marker::Circle => Vec::new(), // drawn as a `Circle`
        Marker::Triangle => vec![(0, -5), (5, 4), (-5, 4)],
        Marker::Square => vec![(-4, -4), (4, -4), (4, 4), (-4, 4)],
        Marker::Diamond => vec![(0, -6), (5, 0), (0, 6), (-5, 0)],
        // An X with arms 3 pixels thick.
        Marker::Cross => vec![
            (-5, -3),
            (-3, -5),
            (0, -2),
            (3, -5),
            (5, -3),
            (2, 0),
            (5, 3),
            (3, 5),
            (0, 2),
            (-3, 5),
            (-5, 3),
            (-2, 0),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ten_looks_are_apart() {
        let looks: Vec<Look> = (0..10).map(look).collect();
        for (i, a) in looks.iter().enumerate() {
            assert_eq!(a.dash.is_some(), i >= 5, "curve {}", i + 1);
            assert_eq!(a.marker.is_some(), i >= 5, "curve {}", i + 1);
            for b in &looks[i + 1..] {
                assert_ne!(a.colour, b.colour);
                assert_ne!(a.colour, REFERENCE.colour);
                if a.marker.is_some() {
                    assert_ne!(a.marker, b.marker);
                }
            }
        }
        assert!(outline(Marker::Cross).len() > 4 && outline(Marker::Triangle).len() == 3);
    }

    #[test]
    fn forty_looks_are_apart() {
        let key = |l: &Look| (l.colour, l.dash);
        for i in 0..40 {
            let a = look(i);
            assert_eq!(
                a.marker.is_some(),
                i % 10 >= 5 || i >= 10,
                "curve {}",
                i + 1
            );
            for j in i + 1..40 {
                assert_ne!(key(&a), key(&look(j)), "curves {} and {}", i + 1, j + 1);
            }
        }
    }

    #[test]
    fn legend_lines_fit_the_width() {
        let entries: Vec<(&str, Look)> = (0..10).map(|i| ("ABCM-SRUKF", look(i))).collect();
        let wide = Legend::new(&entries, 1680);
        assert_eq!((wide.lines(), wide.height()), (1, 40));
        let narrow = Legend::new(&entries, 560);
        assert!(narrow.lines() >= 3, "{}", narrow.lines());
        assert!(narrow.columns as u32 * narrow.column <= 560 - 2 * LEGEND_PAD);
        assert_eq!(Legend::new(&[], 560).height(), 0);
    }
}
