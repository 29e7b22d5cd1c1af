//! Number formatting: TOML floats, `value ± sigma`, and fast fixed-point numbers for large CSV
//! outputs.

use std::io::Write as _;

const POW10: [f64; 10] = [1.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9];
const POW10U: [u64; 10] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
];

/// Appends `x` with `decimals` (at most 9) digits after the point, like `format!("{x:.d$}")` up to
/// the rounding of the last digit, several times faster: `x` is scaled, rounded to an integer and
/// printed with integer arithmetic. Values too large for that (|x|·10^d ≥ 2⁵³), non-finite values
/// and more decimals fall back to `std`'s formatting. Tiny negative values that round to zero
/// print as `0.000…` (without sign).
pub fn push_fixed(out: &mut Vec<u8>, x: f64, decimals: usize) {
    let scaled = if decimals < POW10.len() && x.is_finite() {
        (x.abs() * POW10[decimals]).round()
    } else {
        f64::INFINITY
    };
    if scaled >= 9.007_199_254_740_992e15 {
        let _ = write!(out, "{x:.decimals$}");
        return;
    }
    let n = scaled as u64;
    if x < 0.0 && n != 0 {
        out.push(b'-');
    }
    let p = POW10U[decimals];
    push_uint(out, n / p, 1);
    if decimals > 0 {
        out.push(b'.');
        push_uint(out, n % p, decimals);
    }
}

/// Appends `n` in decimal, zero-padded to at least `width` digits.
fn push_uint(out: &mut Vec<u8>, mut n: u64, width: usize) {
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    while n > 0 || buf.len() - i < width {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
    }
    out.extend_from_slice(&buf[i..]);
}

/// A float as a TOML float: shortest round-trip form with a decimal point or exponent, and
/// `nan`/`inf`/`-inf` for non-finite values.
pub fn toml_float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{x:?}")
    }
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
    fn fixed_matches_std_formatting() {
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut buf = Vec::new();
        for i in 0..20_000 {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            let mant = (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            let x = mant * 10f64.powi((i % 16) - 4);
            let d = i as usize % 10;
            buf.clear();
            push_fixed(&mut buf, x, d);
            let ours = std::str::from_utf8(&buf).unwrap();
            let theirs = format!("{x:.d$}");
            if ours != theirs {
                // Only the last digit's rounding may differ (or the sign of a zero).
                let digits = |s: &str| s.replace(['.', '-'], "").parse::<i128>().unwrap();
                let sign = |s: &str| if s.starts_with('-') { -1 } else { 1 };
                let (a, b) = (sign(ours) * digits(ours), sign(&theirs) * digits(&theirs));
                assert!((a - b).abs() <= 1, "{x} {d}: {ours} vs {theirs}");
            }
        }
        for (x, d, s) in [
            (0.0, 3, "0.000"),
            (-1.5, 0, "-2"),
            (359.99999996, 7, "360.0000000"),
            (-0.0001, 3, "0.000"),
            (1e20, 3, "100000000000000000000.000"),
            (12.5, 1, "12.5"),
            (-4104183.7291, 3, "-4104183.729"),
        ] {
            buf.clear();
            push_fixed(&mut buf, x, d);
            assert_eq!(std::str::from_utf8(&buf).unwrap(), s);
        }
    }

    #[test]
    fn floats_parse_back_as_toml_floats() {
        for x in [
            0.0,
            300.0,
            0.01,
            1e-5,
            -2.5e-12,
            1e300,
            123456.789,
            f64::MIN_POSITIVE,
        ] {
            let t: toml::Table = toml::from_str(&format!("x = {}", toml_float(x))).unwrap();
            assert_eq!(t["x"].as_float(), Some(x), "{x}");
        }
        let t: toml::Table = toml::from_str(&format!("x = {}", toml_float(f64::NAN))).unwrap();
        assert!(t["x"].as_float().unwrap().is_nan());
        assert_eq!(toml_float(f64::NEG_INFINITY), "-inf");
    }
}
