//! State components of any radar, defined once.
//!
//! Every fact about a component kind — its key, symbol, unit, Jacobian column, true value, the
//! bias values it stands for in the exact model and how its estimate corrects a plot — is in one
//! table, [`KindSpec::of`]. Everything else (keys, columns, truth, corrections, parsing) reads it.

use crate::PriorSigmas;

mod truth;
pub use truth::{
    Corrections, TrueBiases, biases_of, corrections_of, merged_chart, physical_key,
    physical_valid_lanes,
};

/// One of the seven physical biases of a radar and its platform, in the order of the columns of
/// one radar's first-order block `[T A, D]`: `[Δr, k_r, Δθ, Δε, Δφ, Δη, Δψ]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Physical {
    /// Range offset `Δr`, metres.
    RangeOffset = 0,
    /// Range gain `k_r`.
    RangeGain = 1,
    /// Azimuth offset `Δθ`, radians.
    Azimuth = 2,
    /// Elevation offset `Δε`, radians.
    Elevation = 3,
    /// Platform yaw `Δφ`, radians.
    Yaw = 4,
    /// Platform pitch `Δη`, radians.
    Pitch = 5,
    /// Platform roll `Δψ`, radians.
    Roll = 6,
}

/// Number of physical biases per radar (columns of one radar's first-order block).
pub const PHYSICAL_PER_RADAR: usize = 7;

impl Physical {
    /// All seven, in column order.
    pub const ALL: [Physical; PHYSICAL_PER_RADAR] = [
        Physical::RangeOffset,
        Physical::RangeGain,
        Physical::Azimuth,
        Physical::Elevation,
        Physical::Yaw,
        Physical::Pitch,
        Physical::Roll,
    ];
    /// The value of this bias in `t`, internal units (m, 1, rad).
    pub fn value(self, t: &TrueBiases) -> f64 {
        t.to_array()[self as usize]
    }
}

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
    /// The display unit's short name: `m`, `1` or `deg`.
    pub fn name(self) -> &'static str {
        match self {
            Unit::Metres => "m",
            Unit::Dimensionless => "1",
            Unit::Degrees => "deg",
        }
    }
    /// The internal unit's short name: `m`, `1` or `rad`.
    pub fn internal_name(self) -> &'static str {
        match self {
            Unit::Degrees => "rad",
            u => u.name(),
        }
    }
}

/// Which prior standard deviation of [`PriorSigmas`] applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PriorClass {
    Range,
    Gain,
    Angle,
}

/// The one definition of a component kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KindSpec {
    /// The kind.
    pub kind: ComponentKind,
    /// The key's base, e.g. `azimuth_minus_yaw` (the key is `<base>_<radar>_<unit>`).
    pub base: &'static str,
    /// The paper's symbol with `#` for the radar number, e.g. `Δθ#−Δφ#`.
    pub symbol: &'static str,
    /// Display unit.
    pub unit: Unit,
    /// The column of the radar's first-order block `[T A, D]` that the component multiplies.
    pub column: Physical,
    /// The physical biases it accounts for (a merged `Δθ − Δφ` accounts for azimuth and yaw): a
    /// model may not hold two components that account for the same bias of one radar.
    pub covers: &'static [Physical],
    /// Its true value as a combination of the radar's physical biases.
    pub truth: &'static [(Physical, f64)],
    /// The physical bias its value sets when the exact model is evaluated at an estimate.
    pub state: Physical,
    /// How the estimate enters the biases that rectify a plot: each `(bias, c)` adds `c × value`.
    /// Yaw is folded into the azimuth (`Δθ − Δφ`, eq 46) because only their difference is
    /// observable (Proposition 1).
    pub correction: &'static [(Physical, f64)],
    prior: PriorClass,
}

use Physical as P;

const KINDS: [KindSpec; 8] = [
    KindSpec {
        kind: ComponentKind::RangeOffset,
        base: "range_offset",
        symbol: "Δr#",
        unit: Unit::Metres,
        column: P::RangeOffset,
        covers: &[P::RangeOffset],
        truth: &[(P::RangeOffset, 1.0)],
        state: P::RangeOffset,
        correction: &[(P::RangeOffset, 1.0)],
        prior: PriorClass::Range,
    },
    KindSpec {
        kind: ComponentKind::RangeGain,
        base: "range_gain",
        symbol: "k#",
        unit: Unit::Dimensionless,
        column: P::RangeGain,
        covers: &[P::RangeGain],
        truth: &[(P::RangeGain, 1.0)],
        state: P::RangeGain,
        correction: &[(P::RangeGain, 1.0)],
        prior: PriorClass::Gain,
    },
    KindSpec {
        kind: ComponentKind::Azimuth,
        base: "azimuth",
        symbol: "Δθ#",
        unit: Unit::Degrees,
        column: P::Azimuth,
        covers: &[P::Azimuth],
        truth: &[(P::Azimuth, 1.0)],
        state: P::Azimuth,
        correction: &[(P::Azimuth, 1.0)],
        prior: PriorClass::Angle,
    },
    KindSpec {
        kind: ComponentKind::Elevation,
        base: "elevation",
        symbol: "Δε#",
        unit: Unit::Degrees,
        column: P::Elevation,
        covers: &[P::Elevation],
        truth: &[(P::Elevation, 1.0)],
        state: P::Elevation,
        correction: &[(P::Elevation, 1.0)],
        prior: PriorClass::Angle,
    },
    KindSpec {
        kind: ComponentKind::AzimuthMinusYaw,
        base: "azimuth_minus_yaw",
        symbol: "Δθ#−Δφ#",
        unit: Unit::Degrees,
        column: P::Azimuth,
        covers: &[P::Azimuth, P::Yaw],
        truth: &[(P::Azimuth, 1.0), (P::Yaw, -1.0)],
        state: P::Azimuth,
        correction: &[(P::Azimuth, 1.0)],
        prior: PriorClass::Angle,
    },
    KindSpec {
        kind: ComponentKind::Yaw,
        base: "yaw",
        symbol: "Δφ#",
        unit: Unit::Degrees,
        column: P::Yaw,
        covers: &[P::Yaw],
        truth: &[(P::Yaw, 1.0)],
        state: P::Yaw,
        correction: &[(P::Azimuth, -1.0)],
        prior: PriorClass::Angle,
    },
    KindSpec {
        kind: ComponentKind::Pitch,
        base: "pitch",
        symbol: "Δη#",
        unit: Unit::Degrees,
        column: P::Pitch,
        covers: &[P::Pitch],
        truth: &[(P::Pitch, 1.0)],
        state: P::Pitch,
        correction: &[(P::Pitch, 1.0)],
        prior: PriorClass::Angle,
    },
    KindSpec {
        kind: ComponentKind::Roll,
        base: "roll",
        symbol: "Δψ#",
        unit: Unit::Degrees,
        column: P::Roll,
        covers: &[P::Roll],
        truth: &[(P::Roll, 1.0)],
        state: P::Roll,
        correction: &[(P::Roll, 1.0)],
        prior: PriorClass::Angle,
    },
];

impl KindSpec {
    /// The definition of `kind`.
    pub fn of(kind: ComponentKind) -> &'static KindSpec {
        // The table lists the kinds in their declaration order (tested).
        &KINDS[kind as usize]
    }
    /// Every kind's definition.
    pub fn all() -> &'static [KindSpec] {
        &KINDS
    }
}

impl ComponentKind {
    /// Its definition.
    pub fn spec(self) -> &'static KindSpec {
        KindSpec::of(self)
    }
}

/// One state component: a kind, for radar (or platform) `radar` (0-based; keys and symbols
/// number radars from 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Component {
    /// What it is.
    pub kind: ComponentKind,
    /// Radar index: 0 for radar 1, 1 for radar 2, ...
    pub radar: usize,
}

impl Component {
    /// A component of radar `radar` (0-based).
    pub const fn new(kind: ComponentKind, radar: usize) -> Self {
        Self { kind, radar }
    }

    /// Its kind's definition.
    pub fn spec(&self) -> &'static KindSpec {
        self.kind.spec()
    }

    /// Column of the all-radar first-order matrix `[G_1, G_2, …]` (`G_i = [T_iA_i, D_i]`, seven
    /// columns per radar, see [`Physical`]) that this component multiplies.
    pub fn column(&self) -> usize {
        PHYSICAL_PER_RADAR * self.radar + self.spec().column as usize
    }

    /// Index of the column of the two-radar layout `[T_1A_1, −T_2A_2, D_1, −D_2]` of
    /// [`crate::PairBlocks`] (radars 1 and 2 only).
    pub fn pair_column(&self) -> usize {
        let slot = self.spec().column as usize;
        if slot < 4 {
            4 * self.radar + slot
        } else {
            8 + 3 * self.radar + slot - 4
        }
    }

    /// The paper's symbol, e.g. `Δr1`, `Δθ2−Δφ2`.
    pub fn symbol(&self) -> String {
        self.spec()
            .symbol
            .replace('#', &(self.radar + 1).to_string())
    }

    /// An ASCII key with unit suffix, e.g. `azimuth_minus_yaw_1_deg`, used in files.
    pub fn key(&self) -> String {
        let s = self.spec();
        format!("{}_{}{}", s.base, self.radar + 1, s.unit.suffix())
    }

    /// The unit this component is reported in.
    pub fn unit(&self) -> Unit {
        self.spec().unit
    }

    /// The component's true value (m, 1, rad) given every radar's true biases (indexed by radar),
    /// to first order where it merges biases. A radar index beyond `truth` counts as zero
    /// biases. Within a model use [`crate::BiasModel::true_state`], which states the merged
    /// model's angles exactly.
    pub fn true_value(&self, truth: &[TrueBiases]) -> f64 {
        let t = truth.get(self.radar).copied().unwrap_or_default();
        self.spec().truth.iter().map(|(p, c)| c * p.value(&t)).sum()
    }

    /// Its prior standard deviation (m, 1, rad).
    pub fn prior_sigma(&self, prior: &PriorSigmas) -> f64 {
        match self.spec().prior {
            PriorClass::Range => prior.range_m,
            PriorClass::Gain => prior.range_gain,
            PriorClass::Angle => prior.angle_rad,
        }
    }

    /// Parses a key as written by [`Component::key`] (`elevation_2_deg`), or without its unit
    /// suffix (`elevation_2`). Radars are numbered from 1.
    pub fn from_key(key: &str) -> Option<Self> {
        KINDS.iter().find_map(|s| {
            let rest = key.strip_prefix(s.base)?.strip_prefix('_')?;
            let digits = rest.strip_suffix(s.unit.suffix()).unwrap_or(rest);
            if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            let n: usize = digits.parse().ok()?;
            (n >= 1 && !digits.starts_with('0')).then(|| Component::new(s.kind, n - 1))
        })
    }

    /// Whether estimating this component accounts for the physical bias `p` of radar `radar`.
    pub fn covers(&self, radar: usize, p: Physical) -> bool {
        self.radar == radar && self.spec().covers.contains(&p)
    }
}

/// The key of radar `radar`'s (0-based, at least 1) clock offset, `time_offset_N_s`: its clock
/// minus radar 1's, seconds, so that its plot times are the true times plus the offset (the sign
/// of every other bias: measured = true + bias). The joint smoother estimates it as one more
/// component; `biases.toml` and `truth.toml` key it so.
pub fn clock_offset_key(radar: usize) -> String {
    format!("time_offset_{}_s", radar + 1)
}

/// The radar (0-based) of a key written by [`clock_offset_key`], if it is one.
pub fn clock_offset_radar(key: &str) -> Option<usize> {
    let digits = key.strip_prefix("time_offset_")?.strip_suffix("_s")?;
    if digits.is_empty() || digits.starts_with('0') || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse::<usize>().ok().map(|n| n - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ComponentKind as K;

    #[test]
    fn clock_offset_keys_read_back_and_are_no_bias_keys() {
        for radar in [1, 2, 9, 10, 123] {
            let key = clock_offset_key(radar);
            assert_eq!(clock_offset_radar(&key), Some(radar), "{key}");
            assert_eq!(Component::from_key(&key), None, "{key}");
        }
        assert_eq!(clock_offset_key(1), "time_offset_2_s");
        for bad in [
            "time_offset_s",
            "time_offset_0_s",
            "time_offset_02_s",
            "time_offset_x_s",
            "time_offset_2",
        ] {
            assert_eq!(clock_offset_radar(bad), None, "{bad}");
        }
        for spec in KindSpec::all() {
            assert_eq!(
                clock_offset_radar(&Component::new(spec.kind, 1).key()),
                None
            );
        }
    }

    proptest::proptest! {
        /// The physical values in lanes are `apply_into`'s biases, and the lanes' validity is
        /// `from_array`'s, lane for lane, for AAM's and OBEM's corrections.
        #[test]
        fn corrections_in_lanes_are_apply_intos(
            states in proptest::array::uniform4(proptest::collection::vec(
                proptest::prop_oneof![
                    -2.0f64..2.0,
                    proptest::strategy::Just(-1.0),
                    proptest::strategy::Just(-1.0 - f64::EPSILON),
                    proptest::strategy::Just(-1.0 + f64::EPSILON / 2.0),
                    proptest::strategy::Just(-0.0),
                    proptest::strategy::Just(f64::NAN),
                    proptest::strategy::Just(f64::INFINITY),
                ],
                14,
            )),
        ) {
            use crate::lanes::F64x4;
            use crate::BiasModel;
            for model in [BiasModel::aam(), BiasModel::obem()] {
                let c = Corrections::new(model.components(), 2);
                proptest::prop_assert!(c.is_linear());
                let n = model.len();
                let x: Vec<F64x4> = (0..n).map(|i| F64x4(states.clone().map(|s| s[i]))).collect();
                let mut lanes = Vec::new();
                c.values_lanes(&x, &mut lanes);
                for (l, state) in states.iter().enumerate() {
                    let mut fixes = Vec::new();
                    let scalar = c.apply_into(&state[..n], &mut fixes);
                    let valid = lanes.iter().all(|v| physical_valid_lanes(v).lane(l));
                    proptest::prop_assert_eq!(valid, scalar.is_ok(), "lane {}", l);
                    for (r, f) in fixes.iter().enumerate() {
                        let want = f.to_array();
                        for p in 0..PHYSICAL_PER_RADAR {
                            proptest::prop_assert_eq!(lanes[r][p].0[l].to_bits(), want[p].to_bits());
                        }
                        let one: [f64; PHYSICAL_PER_RADAR] = std::array::from_fn(|p| lanes[r][p].0[l]);
                        proptest::prop_assert_eq!(
                            physical_valid_lanes(&one),
                            TrueBiases::from_array(one, r).is_ok()
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_kind_table_is_in_declaration_order() {
        for (i, s) in KindSpec::all().iter().enumerate() {
            assert_eq!(s.kind as usize, i, "{:?}", s.kind);
            assert_eq!(KindSpec::of(s.kind).kind, s.kind);
        }
    }

    #[test]
    fn keys_parse_back_for_many_radars() {
        for s in KindSpec::all() {
            for r in [0, 1, 2, 9, 11] {
                let c = Component::new(s.kind, r);
                assert_eq!(Component::from_key(&c.key()), Some(c), "{}", c.key());
                let bare = c.key().trim_end_matches(c.unit().suffix()).to_string();
                assert_eq!(Component::from_key(&bare), Some(c), "{bare}");
            }
        }
        assert_eq!(
            Component::from_key("azimuth_minus_yaw_3_deg"),
            Some(Component::new(K::AzimuthMinusYaw, 2))
        );
        for bad in [
            "azimuth_0_deg",
            "azimuth_01_deg",
            "azimuth__deg",
            "range_offset_1_deg",
        ] {
            assert_eq!(Component::from_key(bad), None, "{bad}");
        }
    }
}
