//! Draws two sample comparison figures of made-up estimator curves:
//! `cargo run -p registration-plot --example comparison [FOLDER]` writes there (default: the
//! system's temporary folder) `compare_sample.{svg,png}`, 12 panels of 9 curves against a bound
//! on log axes, and `compare_sample_linear.{svg,png}`, 5 panels in metres, one of them empty.

use registration_plot::{ComparisonPanel, ComparisonStyle, Curve, draw_comparison};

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

fn main() {
    let dir = std::env::args()
        .nth(1)
        .map_or_else(std::env::temp_dir, Into::into);
    let x: Vec<f64> = (0..200).map(f64::from).collect();
    // values[panel][curve]: a ratio to the bound that decays towards 1 + bias.
    let values: Vec<Vec<Vec<f64>>> = (0..12)
        .map(|p| {
            (0..9)
                .map(|c| {
                    let (a, tau, bias) = (
                        3.0 + 2.0 * c as f64,
                        10.0 + 6.0 * c as f64,
                        0.02 * (c as f64) + 0.01 * p as f64,
                    );
                    let start = if c % 3 == 2 { 5 * c } else { 0 };
                    x.iter()
                        .enumerate()
                        .map(|(k, t)| {
                            if k < start {
                                f64::NAN
                            } else {
                                let wiggle = 0.03 * (0.3 * t + c as f64 + p as f64).sin();
                                1.0 + bias + a * (-t / tau).exp() + wiggle
                            }
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    let curves: Vec<Vec<Curve<'_>>> = values
        .iter()
        .map(|p| {
            p.iter()
                .zip(NAMES)
                .map(|(v, label)| Curve { label, values: v })
                .collect()
        })
        .collect();
    let panels: Vec<ComparisonPanel<'_>> = curves
        .iter()
        .enumerate()
        .map(|(i, c)| ComparisonPanel {
            title: format!(
                "sensor {} {}",
                i / 3 + 1,
                ["range", "azimuth", "elevation"][i % 3]
            ),
            y_label: "RMSE / CRLB".into(),
            x: &x,
            curves: c,
        })
        .collect();
    let style = ComparisonStyle {
        x_label: "epoch".into(),
        log_y: true,
        log_x: false,
        reference: Some((1.0, "CRLB".into())),
    };
    write(
        &dir,
        "compare_sample",
        "Estimators against the CRLB",
        &style,
        &panels,
    );

    // RMSE in metres: the ratios times a bound of 0.2 m, the last panel without values.
    let metres: Vec<Vec<f64>> = values[0]
        .iter()
        .map(|v| v.iter().map(|r| 0.2 * r).collect())
        .collect();
    let nothing = vec![f64::NAN; x.len()];
    let some: Vec<Curve<'_>> = metres
        .iter()
        .zip(NAMES)
        .map(|(v, label)| Curve { label, values: v })
        .collect();
    let none: Vec<Curve<'_>> = NAMES
        .iter()
        .map(|label| Curve {
            label,
            values: &nothing,
        })
        .collect();
    let linear: Vec<ComparisonPanel<'_>> = (0..5)
        .map(|i| ComparisonPanel {
            title: format!("sensor {} range offset", i + 1),
            y_label: "RMSE (m)".into(),
            x: &x,
            curves: if i == 4 { &none } else { &some },
        })
        .collect();
    let style = ComparisonStyle {
        x_label: "time (s)".into(),
        log_y: false,
        log_x: false,
        reference: Some((0.5, "requirement".into())),
    };
    write(
        &dir,
        "compare_sample_linear",
        "Range offsets",
        &style,
        &linear,
    );
}

/// Writes `NAME.svg` and `NAME.png` into `dir`, or exits with the error.
fn write(
    dir: &std::path::Path,
    name: &str,
    title: &str,
    style: &ComparisonStyle,
    panels: &[ComparisonPanel<'_>],
) {
    let (svg, png) = (
        dir.join(format!("{name}.svg")),
        dir.join(format!("{name}.png")),
    );
    if let Err(e) = draw_comparison(&svg, &png, title, style, panels) {
        eprintln!("{e}");
        std::process::exit(1);
    }
    println!("{}\n{}", svg.display(), png.display());
}
