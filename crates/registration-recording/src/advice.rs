//! Which model to use: the candidate models estimated on the same recording, scored by their
//! fit, an information criterion and their observability, and a recommendation with its reason.
//!
//! Each model's misfit is the sum, over the pairs, of the exact-model profile residual at that
//! model's estimate (`registration_estimators::MisfitModel`): `−2 log L` of the data up to a
//! constant, the same statistic for every model whatever its parametrisation. To compare like
//! with like, the sum runs over the pairs no model's outlier gate rejected. The Bayesian
//! information criterion `BIC = misfit + k ln(n)` (`k` components, `n` scalar residuals: three per
//! pair of two radars) charges each component for what it buys. The recommendation is the
//! lowest BIC among the models every component of which is observable and whose fit test
//! passes; if none passes, the lowest BIC among the observable ones, said so.

use registration_estimators::{BiasModel, Component, ComponentKind};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// One candidate model on a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelScore {
    /// The model's name.
    pub name: String,
    /// Its number of components.
    pub components: usize,
    /// Σ misfit over the common pairs (see the module docs).
    pub misfit: f64,
    /// Σ degrees of freedom of those pairs.
    pub rows: u64,
    /// Whether its estimate's fit test passed.
    pub fit_good: bool,
    /// Its mean NIS per measurement (of its own estimate, its own pairs).
    pub mean_nis_per_row: f64,
    /// Pairs its gate rejected.
    pub rejected: usize,
    /// The combinations of its components the recording cannot separate (empty: all observable).
    pub null_directions: Vec<String>,
    /// Why it could not be estimated, if it could not.
    pub failed: Option<String>,
    /// The prior's part of the Laplace evidence: `b̂ᵀP₀⁻¹b̂ + ln det P₀ − ln det P` (`P₀` the
    /// prior covariance, `P` the estimate's); 0 when no prior applies.
    pub occam: f64,
}

impl ModelScore {
    /// A model that could not be estimated (`why`), with what is known of its observability.
    pub fn failed(
        name: &str,
        components: usize,
        null_directions: Vec<String>,
        why: String,
    ) -> Self {
        Self {
            name: name.to_string(),
            components,
            misfit: f64::NAN,
            rows: 0,
            fit_good: false,
            mean_nis_per_row: f64::NAN,
            rejected: 0,
            null_directions,
            failed: Some(why),
            occam: f64::NAN,
        }
    }

    /// The Bayesian information criterion, `misfit + k ln(rows)` (infinite when it failed).
    pub fn bic(&self) -> f64 {
        if self.failed.is_some() || self.rows == 0 {
            return f64::INFINITY;
        }
        self.misfit + self.components as f64 * (self.rows as f64).ln()
    }

    /// `−2 ln` of the Laplace approximation of the model's evidence with the prior,
    /// `misfit + occam` (up to a constant common to all models).
    pub fn evidence(&self) -> f64 {
        if self.failed.is_some() || self.rows == 0 {
            return f64::INFINITY;
        }
        self.misfit + self.occam
    }

    /// Whether it can be recommended at all.
    fn usable(&self) -> bool {
        self.failed.is_none() && self.null_directions.is_empty() && self.bic().is_finite()
    }
}

/// The candidate models for `radars` radars: offsets without range gain (range, azimuth,
/// elevation per radar), OBEM, merged, AAM — from the fewest components to the most.
pub fn candidate_models(radars: usize) -> Vec<BiasModel> {
    let offsets: Vec<Component> = (0..radars)
        .flat_map(|r| {
            [
                ComponentKind::RangeOffset,
                ComponentKind::Azimuth,
                ComponentKind::Elevation,
            ]
            .map(|k| Component::new(k, r))
        })
        .collect();
    vec![
        BiasModel::custom("offsets", offsets).expect("distinct components"),
        BiasModel::obem_for(radars),
        BiasModel::merged_for(radars),
        BiasModel::aam_for(radars),
    ]
}

/// The recommended model (its index in `scores`) and the reason, in words; `None` when no model
/// is observable.
pub fn recommend(scores: &[ModelScore]) -> Option<(usize, String)> {
    let best_of = |ok: &dyn Fn(&ModelScore) -> bool| {
        scores
            .iter()
            .enumerate()
            .filter(|(_, s)| s.usable() && ok(s))
            .min_by(|a, b| a.1.bic().total_cmp(&b.1.bic()))
            .map(|(i, _)| i)
    };
    let (best, fits) = match best_of(&|s| s.fit_good) {
        Some(i) => (i, true),
        None => (best_of(&|_| true)?, false),
    };
    let b = &scores[best];
    let runner = scores
        .iter()
        .enumerate()
        .filter(|(i, s)| *i != best && s.usable())
        .min_by(|a, c| a.1.bic().total_cmp(&c.1.bic()));
    let mut reason = if fits {
        format!(
            "{}: the lowest information criterion (BIC {:.1}) among the observable models that fit",
            b.name,
            b.bic()
        )
    } else {
        format!(
            "{}: the lowest information criterion (BIC {:.1}) among the observable models, but \
             none fits the data (see the fit column): check the noise σ and the inputs first",
            b.name,
            b.bic()
        )
    };
    if let Some((_, r)) = runner {
        let more = r.components > b.components;
        reason += &format!(
            "; {} is {:.1} higher{}",
            r.name,
            r.bic() - b.bic(),
            if more {
                " (its extra components do not pay for themselves)"
            } else if !r.fit_good {
                " (it leaves biases in the residuals)"
            } else {
                ""
            }
        );
    }
    // A richer model the data cannot rule out: its lower misfit is what chance gives whether or
    // not its extra biases exist.
    for r in scores
        .iter()
        .filter(|r| r.usable() && r.components > b.components && r.misfit <= b.misfit)
    {
        let extra = r.components - b.components;
        let q = ChiSquared::new(extra as f64)
            .map(|c| c.inverse_cdf(0.99))
            .unwrap_or(f64::INFINITY);
        if b.misfit - r.misfit < q {
            reason += &format!(
                "; but the data cannot tell whether {}'s {extra} extra biases are present ({}'s \
                 misfit is only {:.1} lower, below the 99% chance level {q:.1}): if they may be, \
                 prefer {} — {}'s estimates would absorb them",
                r.name,
                r.name,
                b.misfit - r.misfit,
                r.name,
                b.name
            );
            break;
        }
    }
    for s in scores.iter().filter(|s| !s.null_directions.is_empty()) {
        reason += &format!(
            "; {} is not observable here ({})",
            s.name,
            s.null_directions.join(", ")
        );
    }
    Some((best, reason))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn score(name: &str, k: usize, misfit: f64, fit: bool, null: &[&str]) -> ModelScore {
        ModelScore {
            name: name.into(),
            components: k,
            misfit,
            rows: 600,
            fit_good: fit,
            mean_nis_per_row: misfit / 600.0,
            rejected: 0,
            null_directions: null.iter().map(|s| s.to_string()).collect(),
            failed: None,
            occam: 0.0,
        }
    }

    #[test]
    fn the_lowest_bic_that_fits_and_is_observable() {
        // ln 600 = 6.4 per component.
        let scores = [
            score("offsets", 6, 2000.0, false, &[]),
            score("obem", 8, 610.0, true, &[]),
            score("merged", 12, 600.0, true, &[]),
            score("aam", 14, 590.0, true, &["Δθ1 + Δφ1"]),
        ];
        let (i, why) = recommend(&scores).unwrap();
        assert_eq!(scores[i].name, "obem", "{why}");
        assert!(
            why.contains("merged is") && why.contains("do not pay"),
            "{why}"
        );
        // merged's misfit is 10 lower for 4 more components: below χ²(4)'s 99% level, 13.3.
        assert!(
            why.contains("cannot tell whether merged's 4 extra biases"),
            "{why}"
        );
        assert!(
            why.contains("aam is not observable here (Δθ1 + Δφ1)"),
            "{why}"
        );
        // Pitch and roll in the data: OBEM's misfit is far larger.
        let scores = [
            score("obem", 8, 900.0, false, &[]),
            score("merged", 12, 600.0, true, &[]),
        ];
        assert_eq!(scores[recommend(&scores).unwrap().0].name, "merged");
        let scores = [
            score("obem", 8, 620.0, true, &[]),
            score("merged", 12, 600.0, true, &[]),
        ];
        let (i, why) = recommend(&scores).unwrap();
        assert_eq!(scores[i].name, "obem");
        assert!(
            !why.contains("cannot tell"),
            "a 20 lower misfit is no chance: {why}"
        );
        // None fits: still the best, and said so.
        let scores = [
            score("obem", 8, 900.0, false, &[]),
            score("merged", 12, 850.0, false, &[]),
        ];
        let (i, why) = recommend(&scores).unwrap();
        assert_eq!(scores[i].name, "merged");
        assert!(why.contains("none fits"), "{why}");
        assert!(recommend(&[score("aam", 14, 1.0, true, &["x"])]).is_none());
    }

    #[test]
    fn candidates_grow() {
        let m = candidate_models(2);
        let k: Vec<usize> = m.iter().map(|m| m.len()).collect();
        assert_eq!(k, [6, 8, 12, 14]);
    }
}
