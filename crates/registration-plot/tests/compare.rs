//! Comparison grids written as SVG and PNG to a temporary folder.

use registration_plot::{ComparisonPanel, ComparisonStyle, Curve, draw_comparison};
use std::path::Path;

const NAMES: [&str; 9] = [
    "MAP",
    "ML",
    "Kalman",
    "UKF",
    "SRUKF",
    "ABCM-SRUKF",
    "exact ML",
    "LS",
    "EM",
];

/// The width and height of a PNG file, from its signature and IHDR chunk; also asserts that
/// the file is larger than `min_len` bytes.
fn png_size(path: &Path, min_len: usize) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.len() > min_len,
        "{}: {} bytes",
        path.display(),
        bytes.len()
    );
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR", "no IHDR first");
    let be = |b: &[u8]| u32::from_be_bytes(b.try_into().expect("4 bytes"));
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

/// The SVG file, and the trimmed contents of its `<text>` elements.
fn svg_texts(path: &Path) -> (String, Vec<String>) {
    let svg = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let texts = svg
        .split("<text")
        .skip(1)
        .filter_map(|t| {
            Some(
                t.split_once('>')?
                    .1
                    .split_once("</text>")?
                    .0
                    .trim()
                    .to_string(),
            )
        })
        .collect();
    (svg, texts)
}

/// Ratios to a bound, decaying towards 1; curves 3, 6 and 9 start late (NaN before).
fn ratios(x: &[f64]) -> Vec<Vec<f64>> {
    (0..9)
        .map(|c| {
            x.iter()
                .enumerate()
                .map(|(k, t)| {
                    if c % 3 == 2 && k < 4 * c {
                        f64::NAN
                    } else {
                        1.0 + 0.05 * c as f64 + (2.0 + c as f64) * (-t / 20.0).exp()
                    }
                })
                .collect()
        })
        .collect()
}

fn panels<'a>(x: &'a [f64], curves: &'a [Curve<'a>], n: usize) -> Vec<ComparisonPanel<'a>> {
    (0..n)
        .map(|i| ComparisonPanel {
            title: format!("panel {i}"),
            y_label: "RMSE / CRLB".into(),
            x,
            curves,
        })
        .collect()
}

#[test]
fn twelve_panels_of_nine_curves_on_log_axes() {
    let dir = tempfile::tempdir().unwrap();
    let (svg, png) = (dir.path().join("c.svg"), dir.path().join("c.png"));
    let x: Vec<f64> = (0..100).map(f64::from).collect();
    let values = ratios(&x);
    assert!(values[2][0].is_nan() && values[8][31].is_nan() && values[8][32].is_finite());
    let curves: Vec<Curve<'_>> = values
        .iter()
        .zip(NAMES)
        .map(|(v, label)| Curve { label, values: v })
        .collect();
    let style = ComparisonStyle {
        x_label: "epoch".into(),
        log_y: true,
        log_x: false,
        reference: Some((1.0, "CRLB".into())),
    };
    let panels = panels(&x, &curves, 12);
    draw_comparison(&svg, &png, "Twelve by nine", &style, &panels).unwrap();

    let (text, texts) = svg_texts(&svg);
    assert!(text.len() > 100_000, "SVG of {} bytes", text.len());
    for s in NAMES
        .iter()
        .chain(&["CRLB", "Twelve by nine", "panel 0", "panel 11", "epoch"])
    {
        assert!(texts.iter().any(|t| t == s), "SVG lacks `{s}`");
    }
    // Round log ticks only: 1, 2, 5, 10 (the values run from 1 to 12).
    for tick in ["1", "2", "5", "10"] {
        assert!(texts.iter().any(|t| t == tick), "SVG lacks the tick {tick}");
    }
    // Three columns of 560, four rows of 300, the title and one legend line.
    assert_eq!(png_size(&png, 50_000), (1680, 4 * 300 + 44 + 24 + 16));
}

#[test]
fn linear_axes_with_five_panels_in_two_columns() {
    let dir = tempfile::tempdir().unwrap();
    let (svg, png) = (dir.path().join("l.svg"), dir.path().join("l.png"));
    let x = [0.0, 10.0, 20.0, 30.0];
    let (a, b) = ([4.0, 2.0, 1.0, 0.5], [f64::NAN, -1.0, 0.0, 1.0]);
    let curves = [
        Curve {
            label: "first",
            values: &a,
        },
        Curve {
            label: "second",
            values: &b,
        },
    ];
    let style = ComparisonStyle {
        x_label: "time (s)".into(),
        log_y: false,
        log_x: false,
        reference: Some((0.25, "goal".into())),
    };
    draw_comparison(&svg, &png, "Linear", &style, &panels(&x, &curves, 5)).unwrap();
    let (_, texts) = svg_texts(&svg);
    for s in ["first", "second", "goal", "time (s)", "RMSE / CRLB"] {
        assert!(texts.iter().any(|t| t == s), "SVG lacks `{s}`");
    }
    // Negative values are shown on a linear axis.
    assert!(texts.iter().any(|t| t == "-1"), "no tick below 0");
    assert_eq!(png_size(&png, 5_000), (1120, 3 * 300 + 44 + 24 + 16));
}

#[test]
fn no_panels_make_a_title_only_figure() {
    let dir = tempfile::tempdir().unwrap();
    let (svg, png) = (dir.path().join("e.svg"), dir.path().join("e.png"));
    let style = ComparisonStyle {
        reference: Some((1.0, "CRLB".into())),
        ..ComparisonStyle::default()
    };
    draw_comparison(&svg, &png, "Nothing yet", &style, &[]).unwrap();
    let (text, texts) = svg_texts(&svg);
    assert!(
        texts == ["Nothing yet"] && !text.contains("CRLB"),
        "{texts:?}"
    );
    assert_eq!(png_size(&png, 0), (560, 344));
}

#[test]
fn all_nan_curves_leave_a_note_and_their_legend() {
    let dir = tempfile::tempdir().unwrap();
    let (svg, png) = (dir.path().join("n.svg"), dir.path().join("n.png"));
    let x = [0.0, 1.0, 2.0];
    let nan = [f64::NAN; 3];
    let negative = [-1.0, 0.0, -2.0];
    let curves = [
        Curve {
            label: "lost",
            values: &nan,
        },
        Curve {
            label: "below zero",
            values: &negative,
        },
    ];
    for log_y in [true, false] {
        let style = ComparisonStyle {
            x_label: "epoch".into(),
            log_y,
            log_x: false,
            // Not drawable on a log axis: left out there.
            reference: Some((-0.5, "floor".into())),
        };
        draw_comparison(&svg, &png, "Empty", &style, &panels(&x, &curves, 1)).unwrap();
        let (_, texts) = svg_texts(&svg);
        let has = |s: &str| texts.iter().any(|t| t == s);
        assert!(has("lost") && has("below zero"));
        assert_eq!(has("no values to show"), log_y, "log_y {log_y}");
        assert_eq!(has("floor"), !log_y, "log_y {log_y}");
        assert_eq!(png_size(&png, 1_000).0, 560);
    }
}

/// Any number of labels: 23 curves in two panels are drawn, each label once in the legend.
#[test]
fn twenty_three_labels_are_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let (svg, png) = (dir.path().join("t.svg"), dir.path().join("t.png"));
    let x = [0.0, 1.0];
    let labels: Vec<String> = (0..23).map(|i| format!("curve-{i}")).collect();
    let values: Vec<[f64; 2]> = (0..23).map(|i| [1.0 + i as f64, 2.0 + i as f64]).collect();
    let curves: Vec<Curve<'_>> = labels
        .iter()
        .zip(&values)
        .map(|(label, v)| Curve { label, values: v })
        .collect();
    draw_comparison(
        &svg,
        &png,
        "t",
        &ComparisonStyle::default(),
        &panels(&x, &curves, 2),
    )
    .unwrap();
    let (_, texts) = svg_texts(&svg);
    for l in &labels {
        assert_eq!(
            texts.iter().filter(|t| *t == l).count(),
            1,
            "{l} in the legend once"
        );
    }
    assert!(png.exists());
}

#[test]
fn unwritable_path_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-folder");
    let (svg, png) = (missing.join("x.svg"), missing.join("x.png"));
    let curves = [Curve {
        label: "s",
        values: &[1.0, 2.0],
    }];
    let e = draw_comparison(
        &svg,
        &png,
        "t",
        &ComparisonStyle::default(),
        &panels(&[0.0, 1.0], &curves, 1),
    )
    .unwrap_err();
    assert!(e.to_string().contains("x.svg"), "{e}");
}

#[test]
fn a_log_x_axis_has_decade_ticks_and_leaves_out_x_at_zero() {
    let dir = tempfile::tempdir().unwrap();
    let (svg, png) = (dir.path().join("l.svg"), dir.path().join("l.png"));
    let x = [0.0, 0.01, 0.1, 1.0];
    let v = [5.0, 1.0, 2.0, 3.0];
    let curves = [Curve {
        label: "rmse",
        values: &v,
    }];
    for log_x in [true, false] {
        let style = ComparisonStyle {
            x_label: "σ (deg)".into(),
            log_x,
            ..ComparisonStyle::default()
        };
        draw_comparison(&svg, &png, "Log x", &style, &panels(&x, &curves, 1)).unwrap();
        let (_, texts) = svg_texts(&svg);
        let has = |s: &str| texts.iter().any(|t| t == s);
        // Decades on a log axis, steps of 0.2 on a linear one.
        assert_eq!(has("0.01") && has("0.1"), log_x, "{texts:?}");
        assert_eq!(has("0.4") && has("0.8"), !log_x, "{texts:?}");
        // The point at x = 0 (y = 5) is left out of the log axis's range: y stops below 5.
        assert_eq!(has("5"), !log_x, "{texts:?}");
        assert_eq!(png_size(&png, 1_000).0, 560);
    }
}
