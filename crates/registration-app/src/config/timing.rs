//! The `timing` of a configuration: paired plots, or every plot at its own time.

use super::{Bad, RawConfig, prior_value};
use crate::error::InputError;
use registration_estimators::JointSettings;
use registration_recording::quoted;
use toml::Spanned;

/// How plots of different radars are brought together.
#[derive(Debug, Clone, PartialEq)]
pub enum Timing {
    /// Plots of one track closer in time than `pairing_tolerance_s` form an epoch, taken as
    /// simultaneous (for radars that scan together).
    Paired,
    /// Every plot at its own time: the joint smoother (batch MAP with every track's trajectory,
    /// [`registration_estimators::JointSmoother`]), for radars that do not scan together.
    Own(OwnTiming),
}

/// The settings of [`Timing::Own`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OwnTiming {
    /// The targets' white-noise acceleration, spectral density per axis (east, north, up),
    /// m²/s³.
    pub process_noise: [f64; 3],
    /// `Some(σ)`: the clock offsets of radars 2.. (s, radar 1 the reference) are estimated with
    /// this zero-mean prior 1σ.
    pub clock_offset_sigma_s: Option<f64>,
}

/// The default prior 1σ of a clock offset, seconds.
pub const DEFAULT_PRIOR_CLOCK_OFFSET_S: f64 = 5.0;

/// Parses `timing` and the keys that go with it (`pairing_tolerance_s` for paired plots;
/// `target_process_noise`, `clock_offsets`, `prior_clock_offset_s`, and the estimator's
/// restriction for every plot at its own time); returns the timing and the tolerance, if given.
pub(super) fn parse<'r>(
    raw: &'r RawConfig,
    file: &str,
    bad: &Bad<'_>,
) -> Result<(Timing, Option<&'r Spanned<f64>>), InputError> {
    // Without `timing`: paired when a tolerance says how, else every plot at its own time.
    let timing = match &raw.timing {
        None if raw.pairing_tolerance_s.is_some() => "paired",
        None => "own",
        Some(t) => match t.get_ref().as_str() {
            "paired" => "paired",
            "own" => "own",
            other => {
                return Err(bad(
                    t.span(),
                    "timing",
                    format!(
                        "unknown timing `{}`: use \"paired\" (plots of the radars closer in \
                             time than pairing_tolerance_s taken together) or \"own\" (every plot \
                             at its own time)",
                        quoted(other)
                    ),
                ));
            }
        },
    };
    let own_only = [
        (
            "target_process_noise",
            raw.target_process_noise.as_ref().map(|s| s.span()),
        ),
        (
            "clock_offsets",
            raw.clock_offsets.as_ref().map(|s| s.span()),
        ),
        (
            "prior_clock_offset_s",
            raw.prior_clock_offset_s.as_ref().map(|s| s.span()),
        ),
    ];
    if timing == "paired"
        && let Some((key, Some(span))) = own_only.iter().find(|(_, s)| s.is_some())
    {
        return Err(bad(
            span.clone(),
            key,
            format!("{key} applies to timing = \"own\" only (every plot at its own time)"),
        ));
    }
    let tol = match &raw.pairing_tolerance_s {
        Some(tol) if !(tol.get_ref().is_finite() && *tol.get_ref() >= 0.0) => {
            return Err(bad(
                tol.span(),
                "pairing_tolerance_s",
                format!("must be a finite number >= 0 s, got {}", tol.get_ref()),
            ));
        }
        Some(tol) => Some(tol),
        None if timing == "paired" => {
            return Err(InputError::file(
                file,
                "pairing_tolerance_s is missing: plots of the radars closer in time than \
                     this (seconds) are taken together; or timing = \"own\" uses every plot at \
                     its own time",
            )
            .key("pairing_tolerance_s"));
        }
        None => None,
    };
    let implicit = if raw.timing.is_none() {
        " (the default without pairing_tolerance_s)"
    } else {
        ""
    };
    let timing = if timing == "paired" {
        Timing::Paired
    } else {
        if let Some(e) = &raw.estimator
            && !matches!(e.get_ref().as_str(), "map" | "ml")
        {
            return Err(bad(
                e.span(),
                "estimator",
                format!(
                    "timing = \"own\"{} uses the joint smoother (MAP, or maximum likelihood, \
                     with every track's trajectory); estimator must be \"map\", \"ml\" or left \
                     out, got `{}`",
                    implicit,
                    quoted(e.get_ref())
                ),
            ));
        }
        if let Some(g) = &raw.gate {
            return Err(bad(
                g.span(),
                "gate",
                format!(
                    "the outlier gate applies to timing = \"paired\" only; the joint smoother of \
                     timing = \"own\"{implicit} has none (remove the key)"
                ),
            ));
        }
        if let Some(l) = &raw.linearisation {
            return Err(bad(
                l.span(),
                "linearisation",
                format!(
                    "linearisation applies to estimator = \"kalman\" only, not to timing = \
                     \"own\"{implicit}"
                ),
            ));
        }
        let process_noise = match &raw.target_process_noise {
            None => JointSettings::default().process_noise,
            Some(q) => match q.get_ref().as_slice() {
                [e, n, u] if [e, n, u].iter().all(|v| v.is_finite() && **v >= 0.0) => [*e, *n, *u],
                other => {
                    return Err(bad(
                        q.span(),
                        "target_process_noise",
                        format!(
                            "three finite numbers >= 0 (east, north, up; m²/s³, the \
                                 targets' white-noise acceleration), got {other:?}"
                        ),
                    ));
                }
            },
        };
        let sigma = prior_value(
            &raw.prior_clock_offset_s,
            "prior_clock_offset_s",
            DEFAULT_PRIOR_CLOCK_OFFSET_S,
            bad,
        )?;
        let clock = raw.clock_offsets.as_ref().is_some_and(|c| *c.get_ref());
        Timing::Own(OwnTiming {
            process_noise,
            clock_offset_sigma_s: clock.then_some(sigma),
        })
    };
    Ok((timing, tol))
}
