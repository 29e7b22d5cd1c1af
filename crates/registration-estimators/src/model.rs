//! Bias models (layouts) for any number of radars, and the prior.

use crate::{Component, ComponentKind, FilterError, Physical, TrueBiases, physical_key};

/// Prior 1σ of the bias state (the prior mean is zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PriorSigmas {
    /// Range offsets, metres.
    pub range_m: f64,
    /// Range gains.
    pub range_gain: f64,
    /// Every angle (offsets and attitude), radians.
    pub angle_rad: f64,
}

impl Default for PriorSigmas {
    /// This project's default (the paper gives none): 500 m, 0.02, 3°.
    fn default() -> Self {
        Self {
            range_m: 500.0,
            range_gain: 0.02,
            angle_rad: 3f64.to_radians(),
        }
    }
}

/// A bias model: a name and an ordered list of state components of one or more radars.
#[derive(Debug, Clone, PartialEq)]
pub struct BiasModel {
    name: String,
    components: Vec<Component>,
}

use ComponentKind as K;

fn offsets(r: usize, azimuth: ComponentKind) -> [Component; 4] {
    [
        Component::new(K::RangeOffset, r),
        Component::new(K::RangeGain, r),
        Component::new(azimuth, r),
        Component::new(K::Elevation, r),
    ]
}

impl BiasModel {
    /// The All Augmented Model of two radars, 14 states, in the order of docs/model.md.
    pub fn aam() -> Self {
        Self::aam_for(2)
    }
    /// The All Augmented Model of `radars` radars: every radar's offsets, then every platform's
    /// yaw, pitch and roll (`7 × radars` states).
    pub fn aam_for(radars: usize) -> Self {
        let mut c: Vec<Component> = (0..radars).flat_map(|r| offsets(r, K::Azimuth)).collect();
        for r in 0..radars {
            c.extend([K::Yaw, K::Pitch, K::Roll].map(|k| Component::new(k, r)));
        }
        Self {
            name: "aam".into(),
            components: c,
        }
    }

    /// The Optimized Bias Estimation Model of two radars, 8 states (eq 46).
    pub fn obem() -> Self {
        Self::obem_for(2)
    }
    /// OBEM of `radars` radars: `[Δr, k, Δθ−Δφ, Δε]` of each (`4 × radars` states).
    pub fn obem_for(radars: usize) -> Self {
        Self {
            name: "obem".into(),
            components: (0..radars)
                .flat_map(|r| offsets(r, K::AzimuthMinusYaw))
                .collect(),
        }
    }

    /// AAM with azimuth and yaw merged: OBEM plus pitch and roll of both platforms (12 states).
    pub fn merged() -> Self {
        Self::merged_for(2)
    }
    /// The merged model of `radars` radars: OBEM, then every platform's pitch and roll
    /// (`6 × radars` states).
    pub fn merged_for(radars: usize) -> Self {
        let mut m = Self::obem_for(radars);
        m.name = "merged".into();
        for r in 0..radars {
            m.components
                .extend([K::Pitch, K::Roll].map(|k| Component::new(k, r)));
        }
        m
    }

    /// A model of two radars by name: `aam`, `obem` or `merged`.
    pub fn by_name(name: &str) -> Option<Self> {
        Self::by_name_for(name, 2)
    }
    /// A model of `radars` radars by name: `aam`, `obem` or `merged`.
    pub fn by_name_for(name: &str, radars: usize) -> Option<Self> {
        match name {
            "aam" => Some(Self::aam_for(radars)),
            "obem" => Some(Self::obem_for(radars)),
            "merged" => Some(Self::merged_for(radars)),
            _ => None,
        }
    }

    /// Any other model. Refuses an empty list, a repeated component, and two components of one
    /// radar that account for the same bias (e.g. `Δθ1` with `Δθ1−Δφ1`, which share a column).
    pub fn custom(
        name: impl Into<String>,
        components: Vec<Component>,
    ) -> Result<Self, FilterError> {
        if components.is_empty() {
            return Err(FilterError::InvalidModel("no components".into()));
        }
        for (i, c) in components.iter().enumerate() {
            if let Some(d) = components[..i].iter().find(|d| {
                d.radar == c.radar && d.spec().covers.iter().any(|p| c.spec().covers.contains(p))
            }) {
                return Err(FilterError::InvalidModel(if d == c {
                    format!("{} listed twice", c.key())
                } else {
                    format!(
                        "{} and {} both account for the same bias of radar {} (the model would \
                         have two components on one column)",
                        d.key(),
                        c.key(),
                        c.radar + 1
                    )
                }));
            }
        }
        Ok(Self {
            name: name.into(),
            components,
        })
    }

    /// The prior variance of each component (m², 1, rad²), in state order; a prior 1σ that is
    /// not finite and > 0 is refused, naming the component.
    pub fn prior_variances(&self, prior: &PriorSigmas) -> Result<Vec<f64>, FilterError> {
        self.components
            .iter()
            .map(|c| {
                let s = c.prior_sigma(prior);
                if s.is_finite() && s > 0.0 {
                    Ok(s * s)
                } else {
                    Err(FilterError::InvalidPrior {
                        component: c.symbol(),
                        value: s,
                    })
                }
            })
            .collect()
    }

    /// Checks that every component names one of `radars` radars.
    pub fn check_radars(&self, radars: usize) -> Result<(), FilterError> {
        match self.components.iter().find(|c| c.radar >= radars) {
            Some(c) => Err(FilterError::UnknownRadar {
                component: c.key(),
                radars,
            }),
            None => Ok(()),
        }
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Its components, in state order.
    pub fn components(&self) -> &[Component] {
        &self.components
    }
    /// Number of states.
    pub fn len(&self) -> usize {
        self.components.len()
    }
    /// Whether the model has no states (never true for a constructed model).
    pub fn is_empty(&self) -> bool {
        self.components.is_empty()
    }
    /// Number of radars it names: the highest radar index + 1.
    pub fn radars(&self) -> usize {
        self.components
            .iter()
            .map(|c| c.radar + 1)
            .max()
            .unwrap_or(0)
    }
    /// The index of `c` in the state, if the model has it.
    pub fn position(&self, c: Component) -> Option<usize> {
        self.components.iter().position(|k| *k == c)
    }
    /// The true state vector (m, 1, rad), given every radar's true biases.
    ///
    /// A radar whose merged azimuth `Δθ−Δφ`, pitch and roll are all in the model (and not its
    /// yaw: [`crate::merged_chart`]) is stated in the exact parametrisation of the merged model
    /// ([`registration_sensor::merged_equivalent`]: the rotation vector of the platform's
    /// rotation), the one its estimators and rectification use; to first order it is
    /// `(Δθ − Δφ, Δη, Δψ)`. Every other component is its
    /// [`Component::true_value`].
    pub fn true_state(&self, truth: &[TrueBiases]) -> Vec<f64> {
        exact_true_state(&self.components, truth)
    }
    /// Whether the model accounts for the physical bias `p` of radar `radar`.
    pub fn covers(&self, radar: usize, p: Physical) -> bool {
        self.components.iter().any(|c| c.covers(radar, p))
    }
    /// The keys of the physical biases of `radars` radars that the model does not account for
    /// (zero in its rectification), e.g. `yaw_1_deg`.
    pub fn not_estimated(&self, radars: usize) -> Vec<String> {
        (0..radars)
            .flat_map(|r| Physical::ALL.map(move |p| (r, p)))
            .filter(|(r, p)| !self.covers(*r, *p))
            .map(|(r, p)| physical_key(r, p))
            .collect()
    }
}

/// [`BiasModel::true_state`] of a list of components.
pub(crate) fn exact_true_state(components: &[Component], truth: &[TrueBiases]) -> Vec<f64> {
    let mut x: Vec<f64> = components.iter().map(|c| c.true_value(truth)).collect();
    let radars = components.iter().map(|c| c.radar + 1).max().unwrap_or(0);
    for r in (0..radars).filter(|r| crate::merged_chart(components, *r)) {
        let at = |k| components.iter().position(|c| *c == Component::new(k, r));
        if let (Some(a), Some(p), Some(q)) = (
            at(ComponentKind::AzimuthMinusYaw),
            at(ComponentKind::Pitch),
            at(ComponentKind::Roll),
        ) {
            let t = truth.get(r).copied().unwrap_or_default();
            let m = registration_sensor::merged_equivalent(t.offset.azimuth_rad(), &t.attitude);
            x[a] = m.azimuth_minus_yaw_rad;
            x[p] = m.pitch_rad;
            x[q] = m.roll_rad;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{biases_of, corrections_of};

    #[test]
    fn columns_are_unique_within_standard_models() {
        for m in [
            BiasModel::aam_for(3),
            BiasModel::merged_for(4),
            BiasModel::obem_for(5),
        ] {
            let mut cols: Vec<usize> = m.components().iter().map(|c| c.column()).collect();
            cols.sort_unstable();
            cols.dedup();
            assert_eq!(cols.len(), m.len(), "{}", m.name());
            assert_eq!(BiasModel::custom("x", m.components().to_vec()).unwrap(), {
                let mut n = m.clone();
                n.name = "x".into();
                n
            });
        }
    }

    #[test]
    fn overlapping_components_are_refused() {
        let az = Component::new(K::Azimuth, 0);
        let azy = Component::new(K::AzimuthMinusYaw, 0);
        let yaw = Component::new(K::Yaw, 0);
        for pair in [[az, azy], [yaw, azy], [az, az]] {
            assert!(matches!(
                BiasModel::custom("x", pair.to_vec()),
                Err(FilterError::InvalidModel(_))
            ));
        }
        // Different radars do not overlap.
        BiasModel::custom("x", vec![az, Component::new(K::AzimuthMinusYaw, 1)]).unwrap();
    }

    #[test]
    fn radar_indices_are_checked() {
        let m = BiasModel::obem_for(3);
        assert_eq!(m.radars(), 3);
        m.check_radars(3).unwrap();
        assert!(matches!(
            m.check_radars(2),
            Err(FilterError::UnknownRadar { radars: 2, .. })
        ));
    }

    #[test]
    fn corrections_fold_yaw_and_biases_keep_it() {
        let m = BiasModel::aam();
        let mut v = vec![0.0; 14];
        v[2] = 0.03; // Δθ1
        v[8] = 0.01; // Δφ1
        let fix = corrections_of(m.components(), &v, 2).unwrap();
        assert!((fix[0].offset.azimuth_rad() - 0.02).abs() < 1e-15);
        assert_eq!(fix[0].attitude.yaw_rad(), 0.0);
        let at = biases_of(m.components(), &v, 2).unwrap();
        assert_eq!(at[0].offset.azimuth_rad(), 0.03);
        assert_eq!(at[0].attitude.yaw_rad(), 0.01);
        v[1] = -1.5; // k1 outside the model
        assert!(matches!(
            biases_of(m.components(), &v, 2),
            Err(FilterError::OutsideModel { radar: 1, .. })
        ));
        assert!(corrections_of(m.components(), &v, 2).is_err());
    }

    #[test]
    fn not_estimated_lists_what_the_model_leaves_out() {
        assert_eq!(
            BiasModel::obem().not_estimated(2),
            ["pitch_1_deg", "roll_1_deg", "pitch_2_deg", "roll_2_deg"]
        );
        assert!(BiasModel::aam_for(3).not_estimated(3).is_empty());
    }
}
