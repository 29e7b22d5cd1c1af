//! Named state components and bias models (layouts).

use crate::FilterError;
use registration_sensor::{AttitudeBiases, OffsetBiases};

/// What a state component is, independent of which radar it belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ComponentKind {
    /// Range offset `Δr`, metres.
    RangeOffset,
    /// Range gain `k_r`, dimensionless.
    RangeGain,
    /// Azimuth offset `Δθ`, radians.
    Azimuth,
    /// Elevation offset `Δε`, radians.
    Elevation,
    /// The merged azimuth-minus-yaw `Δθ − Δφ` of OBEM, radians.
    AzimuthMinusYaw,
    /// Platform yaw `Δφ`, radians.
    Yaw,
    /// Platform pitch `Δη`, radians.
    Pitch,
    /// Platform roll `Δψ`, radians.
    Roll,
}

/// The unit a component is reported in at the API edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// Metres (stored as metres).
    Metres,
    /// Dimensionless.
    Dimensionless,
    /// Degrees (stored as radians).
    Degrees,
}

impl Unit {
    /// Converts an internal value (m, 1, rad) to this display unit.
    pub fn display(self, value: f64) -> f64 {
        match self {
            Unit::Degrees => value.to_degrees(),
            _ => value,
        }
    }
    /// Converts a value in this display unit to the internal unit.
    pub fn internal(self, value: f64) -> f64 {
        match self {
            Unit::Degrees => value.to_radians(),
            _ => value,
        }
    }
    /// Suffix used in keys and headers.
    pub fn suffix(self) -> &'static str {
        match self {
            Unit::Metres => "_m",
            Unit::Dimensionless => "",
            Unit::Degrees => "_deg",
        }
    }
}

/// One state component: a kind, for radar (or platform) 0 or 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Component {
    /// What it is.
    pub kind: ComponentKind,
    /// Radar index: 0 for radar 1, 1 for radar 2.
    pub radar: usize,
}

impl Component {
    /// A component of radar `radar` (0 or 1).
    pub const fn new(kind: ComponentKind, radar: usize) -> Self {
        Self { kind, radar }
    }

    /// Index of the column of `[T_1A_1, −T_2A_2, D_1, −D_2]` that this component multiplies.
    pub fn column(&self) -> usize {
        let r = self.radar;
        match self.kind {
            ComponentKind::RangeOffset => 4 * r,
            ComponentKind::RangeGain => 4 * r + 1,
            ComponentKind::Azimuth | ComponentKind::AzimuthMinusYaw => 4 * r + 2,
            ComponentKind::Elevation => 4 * r + 3,
            ComponentKind::Yaw => 8 + 3 * r,
            ComponentKind::Pitch => 9 + 3 * r,
            ComponentKind::Roll => 10 + 3 * r,
        }
    }

    /// The paper's symbol, e.g. `Δr1`, `Δθ2−Δφ2`.
    pub fn symbol(&self) -> String {
        let n = self.radar + 1;
        match self.kind {
            ComponentKind::RangeOffset => format!("Δr{n}"),
            ComponentKind::RangeGain => format!("k{n}"),
            ComponentKind::Azimuth => format!("Δθ{n}"),
            ComponentKind::Elevation => format!("Δε{n}"),
            ComponentKind::AzimuthMinusYaw => format!("Δθ{n}−Δφ{n}"),
            ComponentKind::Yaw => format!("Δφ{n}"),
            ComponentKind::Pitch => format!("Δη{n}"),
            ComponentKind::Roll => format!("Δψ{n}"),
        }
    }

    /// An ASCII key with unit suffix, e.g. `azimuth_minus_yaw_1_deg`, used in files.
    pub fn key(&self) -> String {
        let base = match self.kind {
            ComponentKind::RangeOffset => "range_offset",
            ComponentKind::RangeGain => "range_gain",
            ComponentKind::Azimuth => "azimuth",
            ComponentKind::Elevation => "elevation",
            ComponentKind::AzimuthMinusYaw => "azimuth_minus_yaw",
            ComponentKind::Yaw => "yaw",
            ComponentKind::Pitch => "pitch",
            ComponentKind::Roll => "roll",
        };
        format!("{base}_{}{}", self.radar + 1, self.unit().suffix())
    }

    /// The unit this component is reported in.
    pub fn unit(&self) -> Unit {
        match self.kind {
            ComponentKind::RangeOffset => Unit::Metres,
            ComponentKind::RangeGain => Unit::Dimensionless,
            _ => Unit::Degrees,
        }
    }

    /// The component's true value (m, 1, rad) given both radars' true biases.
    pub fn true_value(&self, truth: &[TrueBiases; 2]) -> f64 {
        let t = &truth[self.radar];
        match self.kind {
            ComponentKind::RangeOffset => t.offset.range_m(),
            ComponentKind::RangeGain => t.offset.range_gain(),
            ComponentKind::Azimuth => t.offset.azimuth_rad(),
            ComponentKind::Elevation => t.offset.elevation_rad(),
            ComponentKind::AzimuthMinusYaw => t.offset.azimuth_rad() - t.attitude.yaw_rad(),
            ComponentKind::Yaw => t.attitude.yaw_rad(),
            ComponentKind::Pitch => t.attitude.pitch_rad(),
            ComponentKind::Roll => t.attitude.roll_rad(),
        }
    }

    /// Its prior standard deviation (m, 1, rad).
    pub fn prior_sigma(&self, prior: &PriorSigmas) -> f64 {
        match self.kind {
            ComponentKind::RangeOffset => prior.range_m,
            ComponentKind::RangeGain => prior.range_gain,
            _ => prior.angle_rad,
        }
    }

    /// Parses a key as written by [`Component::key`], or without its unit suffix
    /// (`elevation_2`).
    pub fn from_key(key: &str) -> Option<Self> {
        (0..2)
            .flat_map(|r| ALL_KINDS.iter().map(move |k| Component::new(*k, r)))
            .find(|c| c.key() == key || c.key().trim_end_matches(c.unit().suffix()) == key)
    }
}

const ALL_KINDS: [ComponentKind; 8] = [
    ComponentKind::RangeOffset,
    ComponentKind::RangeGain,
    ComponentKind::Azimuth,
    ComponentKind::Elevation,
    ComponentKind::AzimuthMinusYaw,
    ComponentKind::Yaw,
    ComponentKind::Pitch,
    ComponentKind::Roll,
];

/// The true biases of one radar and its platform (for metrics and tests).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrueBiases {
    /// Offset biases of the radar.
    pub offset: OffsetBiases,
    /// Attitude biases of the platform.
    pub attitude: AttitudeBiases,
}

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

/// A bias model: a name and an ordered list of state components.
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
    /// The All Augmented Model, 14 states, in the order of MODEL.md.
    pub fn aam() -> Self {
        let mut c: Vec<Component> = offsets(0, K::Azimuth)
            .into_iter()
            .chain(offsets(1, K::Azimuth))
            .collect();
        for r in 0..2 {
            c.extend([K::Yaw, K::Pitch, K::Roll].map(|k| Component::new(k, r)));
        }
        Self {
            name: "aam".into(),
            components: c,
        }
    }

    /// The Optimized Bias Estimation Model, 8 states (eq 46).
    pub fn obem() -> Self {
        Self {
            name: "obem".into(),
            components: offsets(0, K::AzimuthMinusYaw)
                .into_iter()
                .chain(offsets(1, K::AzimuthMinusYaw))
                .collect(),
        }
    }

    /// AAM with azimuth and yaw merged: OBEM plus pitch and roll of both platforms (12 states).
    pub fn merged() -> Self {
        let mut m = Self::obem();
        m.name = "merged".into();
        for r in 0..2 {
            m.components
                .extend([K::Pitch, K::Roll].map(|k| Component::new(k, r)));
        }
        m
    }

    /// A model by name: `aam`, `obem` or `merged`.
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "aam" => Some(Self::aam()),
            "obem" => Some(Self::obem()),
            "merged" => Some(Self::merged()),
            _ => None,
        }
    }

    /// Any other model. Refuses an empty list and repeated components.
    pub fn custom(
        name: impl Into<String>,
        components: Vec<Component>,
    ) -> Result<Self, FilterError> {
        if components.is_empty() {
            return Err(FilterError::InvalidModel("no components".into()));
        }
        if components.len() > crate::FULL_COLUMNS {
            return Err(FilterError::InvalidModel(format!(
                "{} components, at most 14",
                components.len()
            )));
        }
        for (i, c) in components.iter().enumerate() {
            if c.radar > 1 {
                return Err(FilterError::InvalidModel(format!(
                    "radar index {} (0 or 1)",
                    c.radar
                )));
            }
            if components[..i].contains(c) {
                return Err(FilterError::InvalidModel(format!(
                    "{} listed twice",
                    c.symbol()
                )));
            }
        }
        Ok(Self {
            name: name.into(),
            components,
        })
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
    /// The true state vector (m, 1, rad).
    pub fn true_state(&self, truth: &[TrueBiases; 2]) -> Vec<f64> {
        self.components
            .iter()
            .map(|c| c.true_value(truth))
            .collect()
    }
}
