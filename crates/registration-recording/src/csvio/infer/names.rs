//! Header names: which quantity a header names, and in which unit.

use super::super::format::{Quantity, Unit};

/// Header names of quality or flag columns.
pub const FLAG_NAMES: [&str; 9] = [
    "quality", "qual", "flag", "flags", "status", "valid", "validity", "state", "ok",
];

/// The names (lower case, without a unit) a logger may give quantity `q`, besides the
/// quantity's own [`Quantity::headers`].
pub fn aliases(q: Quantity) -> &'static [&'static str] {
    match q {
        Quantity::Time => &[
            "time",
            "timestamp",
            "datetime",
            "date_time",
            "utc",
            "stamp",
            "epoch",
            "t",
        ],
        Quantity::Range => &["range", "rng", "slant_range", "distance", "dist", "r"],
        Quantity::Azimuth => &["azimuth", "az", "azi", "bearing", "brg"],
        Quantity::Elevation => &["elevation", "el", "elev", "ele"],
        Quantity::Latitude => &["lat", "latitude"],
        Quantity::Longitude => &["lon", "long", "lng", "longitude"],
        Quantity::Height => &[
            "height",
            "ellipsoidal_height",
            "h",
            "alt",
            "altitude",
            "elevation",
        ],
        Quantity::Track => &[
            "track",
            "track_id",
            "trackid",
            "track_no",
            "track_number",
            "tid",
            "target",
            "target_id",
            "id",
        ],
    }
}

/// A unit as a header may spell it, as the name [`Quantity::units`] gives it.
pub(super) fn unit_synonym(text: &str) -> &str {
    match text {
        "degree" | "degrees" => "deg",
        "radian" | "radians" => "rad",
        "meter" | "meters" | "metre" | "metres" => "m",
        "kilometer" | "kilometers" | "kilometre" | "kilometres" => "km",
        "nm" | "nautical_miles" => "nmi",
        "feet" | "foot" => "ft",
        "sec" | "secs" | "second" | "seconds" => "s",
        "iso" | "utc" | "iso_8601" => "iso8601",
        "unix" | "posix" => "unix_s",
        other => other,
    }
}

/// The unit of `q` that `text` names.
pub(super) fn unit_from_text(q: Quantity, text: &str) -> Option<(&'static str, Unit)> {
    let name = unit_synonym(text);
    q.units().iter().find(|(n, _)| *n == name).copied()
}

/// How a header names a quantity.
#[derive(Debug, Clone, Copy)]
pub(super) struct HeaderMatch {
    /// One of [`Quantity::headers`], as written: the reader finds it without a map.
    pub canonical: bool,
    /// The unit the header states.
    pub unit: Option<(&'static str, Unit)>,
    /// Lower is a better match (canonical, then the alias's rank).
    pub rank: usize,
}

/// Whether `header` names `q`, and with which unit.
pub(super) fn header_match(q: Quantity, header: &str) -> Option<HeaderMatch> {
    let base_rank = |base: &str| aliases(q).iter().position(|a| *a == base);
    if q.unit_of_header(header).is_some() {
        // The suffix after the quantity's key names the unit (`time_unix_s`, `track_id`: none).
        let suffix = header
            .strip_prefix(q.key())
            .and_then(|s| s.strip_prefix('_'));
        let unit = suffix
            .and_then(|s| unit_from_text(q, s))
            .or_else(|| q.units().first().copied());
        return Some(HeaderMatch {
            canonical: true,
            unit,
            rank: 0,
        });
    }
    let lower = header.trim().to_lowercase();
    // `name (unit)` or `name [unit]`.
    for (open, close) in [('(', ')'), ('[', ']')] {
        if let Some(inner) = lower.strip_suffix(close)
            && let Some((base, unit)) = inner.rsplit_once(open)
        {
            let base = normalise(base);
            let unit = normalise(unit);
            if let (Some(r), Some(u)) = (base_rank(&base), unit_from_text(q, &unit)) {
                return Some(HeaderMatch {
                    canonical: false,
                    unit: Some(u),
                    rank: 1 + r,
                });
            }
        }
    }
    let name = normalise(&lower);
    if let Some(r) = base_rank(&name) {
        return Some(HeaderMatch {
            canonical: false,
            unit: None,
            rank: 1 + r,
        });
    }
    // `name_unit`, the unit possibly holding `_` itself (`unix_s`).
    for (i, _) in name.match_indices('_') {
        let (base, unit) = (&name[..i], &name[i + 1..]);
        if let (Some(r), Some(u)) = (base_rank(base), unit_from_text(q, unit)) {
            return Some(HeaderMatch {
                canonical: false,
                unit: Some(u),
                rank: 1 + r,
            });
        }
    }
    None
}

/// Lower case, spaces and dashes as `_`, trimmed.
pub(super) fn normalise(s: &str) -> String {
    s.trim()
        .to_lowercase()
        .chars()
        .map(|c| if c == ' ' || c == '-' { '_' } else { c })
        .collect()
}
