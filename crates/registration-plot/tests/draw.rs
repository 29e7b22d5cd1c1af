//! Both figure kinds written as SVG and PNG to a temporary folder.

use registration_plot::{Band, Panel, Series, Style, TimeAxis, draw, draw_panels};
use std::path::Path;

fn non_empty(path: &Path) {
    let len = std::fs::metadata(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .len();
    assert!(len > 0, "{} is empty", path.display());
}

#[test]
fn line_chart_svg_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let (svg, png) = (dir.path().join("line.svg"), dir.path().join("line.png"));
    let x = [0.0, 1.0, 2.0, 3.0];
    let series = [
        Series::new("solid", vec![3.0, 2.0, 1.5, 1.0], Style::Red)
            .with_band(vec![2.5, 1.8, 1.2, 0.9], vec![3.5, 2.2, 1.8, 1.1]),
        Series::new("dashed", vec![2.0, f64::NAN, 1.0, 0.5], Style::BlueDashed),
        Series::new("a bound", vec![50.0, 2.0, 0.8, 0.4], Style::BlueDotted).reference(),
    ];
    draw(&svg, &png, "Tiny line chart", "RMSE (m)", &x, &series).unwrap();
    non_empty(&svg);
    non_empty(&png);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("Tiny line chart"), "SVG lacks the title");
    for s in ["dashed", "a bound", "shaded: Monte Carlo 95% band"] {
        assert!(text.contains(s), "SVG lacks the legend entry `{s}`");
    }
}

#[test]
fn panel_grid_svg_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let (svg, png) = (dir.path().join("panels.svg"), dir.path().join("panels.png"));
    let t = [0.0, 10.0, 20.0];
    let panels = [
        Panel {
            title: "first panel".into(),
            y_label: "a (m)".into(),
            time_s: &t,
            values: &[1.0, 1.2, 1.1],
            band: Band::Sigma(&[0.5, 0.2, 0.1]),
        },
        Panel {
            title: "second panel".into(),
            y_label: "b (deg)".into(),
            time_s: &t,
            values: &[-0.1, 0.0, 0.05],
            band: Band::Sigma(&[0.3, 0.2, 0.1]),
        },
        Panel {
            title: "NIS".into(),
            y_label: "NIS per measurement".into(),
            time_s: &t,
            values: &[0.9, 1.1, 1.0],
            band: Band::Between {
                low: &[0.5, 0.5, 0.5],
                high: &[1.5, 1.5, 1.5],
                line: "mean NIS",
                band: "95% chi-square band",
            },
        },
    ];
    let axis = TimeAxis::Utc {
        midnight_s: -30_600.0,
        date: "2026-12-15".into(),
    };
    draw_panels(
        &svg,
        &png,
        "Tiny panel grid",
        Some("a subtitle"),
        &panels,
        &axis,
    )
    .unwrap();
    non_empty(&svg);
    non_empty(&png);
    let text = std::fs::read_to_string(&svg).unwrap();
    for s in [
        "Tiny panel grid",
        "a subtitle",
        "first panel",
        "second panel",
        "b (deg)",
        "time (UTC), 2026-12-15",
        "08:30:00",
        "estimate",
        "95% chi-square band",
    ] {
        assert!(text.contains(s), "SVG lacks `{s}`");
    }
}

#[test]
fn unwritable_path_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-folder");
    let (svg, png) = (missing.join("x.svg"), missing.join("x.png"));
    let x = [0.0, 1.0];
    let series = [Series::new("s", vec![1.0, 2.0], Style::Black)];
    let e = draw(&svg, &png, "t", "y", &x, &series).unwrap_err();
    assert!(e.to_string().contains("x.svg"), "{e}");
}
