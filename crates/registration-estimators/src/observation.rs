//! Observations of one target by any number of radars at one epoch (eqs 14–18 generalised).
//!
//! Radar `i`'s plot, rectified at bias values `b_i`, puts the target at the ECEF position
//! `P_i(b_i) = X_is + T_i g_i(b_i)`; to first order the true position is
//! `P_i(b_i) + G_i (β_i − b_i) + T_iC_iw_i` with `G_i = [T_iA_i, D_i]` (seven columns, see
//! [`crate::Physical`]). With `k` radars seeing the target, differencing every radar against
//! the first (the reference `0`) eliminates the unknown target position exactly:
//!
//! ```text
//! Z_j = q_j − q_0 = G_0β_0 − G_jβ_j + (T_0C_0w_0 − T_jC_jw_j),   q_i = P_i(b_i) − G_ib_i,
//! R_jj = Σ_0 + Σ_j,  R_jl = Σ_0 (j ≠ l),   Σ_i = T_iC_iΣ_iC_iᵀT_iᵀ,   j, l = 1 … k−1.
//! ```
//!
//! The reference's noise is in every difference, hence the off-diagonal blocks. For Gaussian
//! noise this likelihood of the biases is the one with the target position profiled out, so it
//! does not depend on which radar is the reference. For two radars and `b = 0` it is the
//! paper's `Z`, `H`, `R` ([`crate::PairBlocks`]).

use crate::{BiasModel, FilterError, PHYSICAL_PER_RADAR, RadarObservation, TrueBiases};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};
use registration_frames::Ecef;
use registration_frames::lanes::Real;
#[cfg(doc)]
use registration_frames::lanes::{F64x4, LANES};
use registration_sensor::{
    FirstOrder, Measurement, MeasurementNoise, Radar, Rows3, first_order_ecef_lanes, rectify,
    rectify_with_jacobian, rows_of,
};

/// One radar's plot in an epoch: which radar (0-based) and its observation.
#[derive(Debug, Clone, Copy)]
pub struct Sighting<'a> {
    /// Radar index (0 for radar 1).
    pub radar: usize,
    /// The plot, the radar's frame at the plot time and its noise.
    pub observation: RadarObservation<'a>,
}

/// One target (track) seen by two or more radars at one epoch: the unit of data of every
/// estimator. Plots at their own times are not epochs: the joint filter and smoother
/// ([`crate::JointSmoother`]) take them one by one, with the target's state as a nuisance.
#[derive(Debug, Clone, Copy)]
pub struct Epoch<'a> {
    /// The target's track id (observations of different tracks are independent).
    pub track: u32,
    /// The epoch's time, seconds (the reference radar's plot time).
    pub time_s: f64,
    /// The radars' plots, the first being the reference; radars must be distinct.
    pub sightings: &'a [Sighting<'a>],
}

/// Where the first-order model of an epoch is linearised.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Linearisation {
    /// At the measurements, as the paper does (eqs 15–19). Their noise then enters both `H` and
    /// `Z`, which biases the estimates of weakly observable states at large noise.
    #[default]
    Measured,
    /// At the noise-reduced plots predicted from the information-weighted fusion of all plots of
    /// the epoch, each rectified with the current bias estimate ([`fused_points`]).
    Fused,
    /// Both: relinearised at the current estimate on the exact model (`q_i` and `G_i` at `b`),
    /// with the Jacobians taken at the fused plots. Removes the first-order model's truncation at
    /// large biases, which shows on long recordings.
    Iterated,
    /// As `Iterated`, but at fixed bias values (one per radar): a second pass over the data,
    /// linearised at the first pass's final estimate (a Gauss–Newton step), avoids the early,
    /// poor linearisations of a single pass.
    At(Vec<TrueBiases>),
}

impl Linearisation {
    /// The names a file gives the linearisations (`At` has none: it is made in code).
    pub const NAMES: [&'static str; 3] = ["measured", "fused", "iterated"];

    /// The linearisation called `name`; the error says what is allowed.
    pub fn parse(name: &str) -> Result<Self, String> {
        match name {
            "measured" => Ok(Linearisation::Measured),
            "fused" => Ok(Linearisation::Fused),
            "iterated" => Ok(Linearisation::Iterated),
            other => Err(format!(
                "unknown linearisation `{other}`: use \"measured\" (the paper's), \"fused\" or \
                 \"iterated\""
            )),
        }
    }

    /// Its name in files (`"at"` for [`Linearisation::At`], which no file names).
    pub fn name(&self) -> &'static str {
        match self {
            Linearisation::Measured => "measured",
            Linearisation::Fused => "fused",
            Linearisation::Iterated => "iterated",
            Linearisation::At(_) => "at",
        }
    }
}

/// One radar's part of an [`Observation`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadarBlock {
    /// Radar index (0-based).
    pub radar: usize,
    /// `X_is`, the radar's ECEF position, metres.
    pub site: Vector3<f64>,
    /// `q_i − X_is` (`T_iX_i` at `b = 0`), metres; kept apart from the site so that differences
    /// of the large site coordinates are taken first.
    pub offset: Vector3<f64>,
    /// `G_i = [T_iA_i, D_i]`, columns for `[Δr, k, Δθ, Δε, Δφ, Δη, Δψ]`.
    pub g: SMatrix<f64, 3, PHYSICAL_PER_RADAR>,
    /// `Σ_i = T_iC_iΣ_iC_iᵀT_iᵀ`, m².
    pub sigma: Matrix3<f64>,
}

/// A linearised epoch: one [`RadarBlock`] per radar, the first the reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Track id.
    pub track: u32,
    /// Time, seconds.
    pub time_s: f64,
    /// The radars' blocks.
    pub blocks: Vec<RadarBlock>,
}

/// `(TC) Σ (TC)ᵀ` for diagonal `Σ`.
pub(crate) fn weighted_gram(tc: &Matrix3<f64>, noise: &MeasurementNoise) -> Matrix3<f64> {
    let cols = std::array::from_fn(|k| [tc[(0, k)], tc[(1, k)], tc[(2, k)]]);
    let g = weighted_gram_lanes(&cols, noise_sigmas(noise));
    Matrix3::from_fn(|i, k| g[k][i])
}

/// A radar's 1σ noise `[range m, azimuth rad, elevation rad]`.
pub(crate) fn noise_sigmas(noise: &MeasurementNoise) -> [f64; 3] {
    [noise.range_m(), noise.azimuth_rad(), noise.elevation_rad()]
}

/// [`weighted_gram`] over [`Real`] with `TC` by columns and the 1σ `s`: `TC` with column `j`
/// scaled by `s_j`, times its transpose, in the order of nalgebra's product (for `f64` the bits
/// of [`weighted_gram`], which calls this). Symmetric bit for bit.
#[inline(always)]
fn weighted_gram_lanes<T: Real>(tc: &[[T; 3]; 3], s: [T; 3]) -> [[T; 3]; 3] {
    // (Loops: closures here were left as calls.)
    let mut sc = [[T::splat(0.0); 3]; 3];
    for j in 0..3 {
        for i in 0..3 {
            sc[j][i] = tc[j][i] * s[j];
        }
    }
    let mut g = [[T::splat(0.0); 3]; 3];
    for j in 0..3 {
        for i in 0..3 {
            g[j][i] = sc[0][i] * sc[0][j] + sc[1][i] * sc[1][j] + sc[2][i] * sc[2][j];
        }
    }
    g
}

/// A [`RadarBlock`]'s numbers over [`Real`], matrices by columns as nalgebra stores them
/// (`g[k][i]` is row `i`, column `k`): with [`F64x4`], one radar's blocks of [`LANES`] epochs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockLanes<T> {
    /// `X_is`, metres.
    pub site: [T; 3],
    /// `q_i − X_is`, metres.
    pub offset: [T; 3],
    /// `G_i` by columns (`[Δr, k, Δθ, Δε, Δφ, Δη, Δψ]`).
    pub g: [[T; 3]; PHYSICAL_PER_RADAR],
    /// `Σ_i`, m² (symmetric).
    pub sigma: [[T; 3]; 3],
}

/// The block of [`Linearisation::Measured`] over [`Real`]: linearised at the plot
/// `measurement = [range m, azimuth rad, elevation rad]` of a radar at `site` (ECEF, metres)
/// whose ENU → ECEF rotation is `t` (by rows) and whose 1σ noise is `sigmas`. For `f64` the
/// block of [`Observation::linearise`] (which calls this); with [`F64x4`], four epochs at once,
/// lane for lane the same bits.
#[inline(always)]
pub fn measured_block_lanes<T: Real>(
    measurement: [T; 3],
    t: &Rows3<T>,
    site: [T; 3],
    sigmas: [T; 3],
) -> BlockLanes<T> {
    let b = first_order_ecef_lanes(measurement[0], measurement[1], measurement[2], t);
    BlockLanes {
        site,
        // Linearised at the plot itself, `T_i X_i` is the plot in ECEF: no second sin/cos.
        offset: b.tx,
        g: [b.ta[0], b.ta[1], b.ta[2], b.ta[3], b.d[0], b.d[1], b.d[2]],
        sigma: weighted_gram_lanes(&b.tc, sigmas),
    }
}

fn first_order_block(o: &RadarObservation<'_>, radar: usize, at: &Measurement) -> RadarBlock {
    let t = o.site.enu_to_ecef_rotation();
    let b = measured_block_lanes(
        [at.range_m(), at.azimuth_rad(), at.elevation_rad()],
        &rows_of(&t),
        o.site.origin_ecef().vector().into(),
        noise_sigmas(&o.noise),
    );
    RadarBlock {
        radar,
        site: b.site.into(),
        offset: if *at == o.measurement {
            b.offset.into()
        } else {
            t * o.measurement.cartesian()
        },
        g: SMatrix::from_fn(|i, k| b.g[k][i]),
        sigma: Matrix3::from_fn(|i, k| b.sigma[k][i]),
    }
}

/// The exact model at `b` with the Jacobians at `at`: `G_i` and `Σ_i` at `at`, and
/// `q_i = P_i(b) − G_i b` from the measured plot.
fn exact_block(
    o: &RadarObservation<'_>,
    radar: usize,
    at: &Measurement,
    b: &TrueBiases,
) -> RadarBlock {
    let t = o.site.enu_to_ecef_rotation();
    let jat = rectify_with_jacobian(at, &b.offset, &b.attitude);
    let jm = rectify_with_jacobian(&o.measurement, &b.offset, &b.attitude);
    let mut g = SMatrix::<f64, 3, PHYSICAL_PER_RADAR>::zeros();
    g.fixed_view_mut::<3, 4>(0, 0).copy_from(&(t * jat.offsets));
    g.fixed_view_mut::<3, 3>(0, 4)
        .copy_from(&(t * jat.attitude));
    let bv = SMatrix::<f64, PHYSICAL_PER_RADAR, 1>::from(b.to_array());
    RadarBlock {
        radar,
        site: o.site.origin_ecef().vector(),
        offset: t * jm.x - g * bv,
        g,
        sigma: weighted_gram(&(t * jat.measurement), &o.noise),
    }
}

fn bias_for(b: &[TrueBiases], radar: usize) -> TrueBiases {
    b.get(radar).copied().unwrap_or_default()
}

/// The linearisation points of [`Linearisation::Fused`]: every plot rectified with its radar's
/// `biases` (exact inverse model), fused in ECEF with weights `Σ_i⁻¹`, and the fused point
/// measured again, noise-free, by each biased radar. Falls back to the measurements where that is
/// not possible (singular weights, a predicted elevation beyond 90°).
pub fn fused_points(sightings: &[Sighting<'_>], biases: &[TrueBiases]) -> Vec<Measurement> {
    let measured: Vec<Measurement> = sightings
        .iter()
        .map(|s| s.observation.measurement)
        .collect();
    let mut info = Matrix3::zeros();
    let mut weighted = Vector3::zeros();
    for s in sightings {
        let o = &s.observation;
        let b = bias_for(biases, s.radar);
        let t = o.site.enu_to_ecef_rotation();
        let tc = t * FirstOrder::at(&o.measurement).c;
        let Some(w) = weighted_gram(&tc, &o.noise).try_inverse() else {
            return measured;
        };
        let p = o
            .site
            .point(rectify(&o.measurement, &b.offset, &b.attitude))
            .to_ecef()
            .vector();
        info += w;
        weighted += w * p;
    }
    let Some(cov) = info.try_inverse() else {
        return measured;
    };
    let fused = Ecef::from_vector(cov * weighted);
    let mut out = measured.clone();
    for (s, m) in sightings.iter().zip(out.iter_mut()) {
        let b = bias_for(biases, s.radar);
        let o = &s.observation;
        let radar = Radar {
            offset: b.offset,
            attitude: b.attitude,
            noise: o.noise,
        };
        match radar.measure_exact(&o.site.point_from_ecef(&fused).xyz()) {
            Ok(p) => *m = p,
            Err(_) => return measured,
        }
    }
    out
}

/// Refuses an epoch of fewer than two sightings or with a radar seen twice (every estimator's
/// check of an epoch's shape).
pub(crate) fn check_sightings(s: &[Sighting<'_>]) -> Result<(), FilterError> {
    if s.len() < 2 {
        return Err(FilterError::InvalidObservation(format!(
            "an epoch needs plots of two or more radars, got {}",
            s.len()
        )));
    }
    for (i, a) in s.iter().enumerate() {
        if s[..i].iter().any(|b| b.radar == a.radar) {
            return Err(FilterError::InvalidObservation(format!(
                "radar {} appears twice in one epoch",
                a.radar + 1
            )));
        }
    }
    Ok(())
}

/// Refuses a plot of a radar (0-based index) beyond an estimator's `radars`.
pub(crate) fn check_radar_known(radar: usize, radars: usize) -> Result<(), FilterError> {
    if radar < radars {
        Ok(())
    } else {
        Err(FilterError::UnknownRadar {
            component: format!("a plot of radar {}", radar + 1),
            radars,
        })
    }
}

impl Observation {
    /// Linearises an epoch as `lin` says; `current` is the current estimate as bias values per
    /// radar (used by [`Linearisation::Fused`] and [`Linearisation::Iterated`]). Refuses fewer
    /// than two sightings and a radar seen twice.
    pub fn linearise(
        epoch: &Epoch<'_>,
        lin: &Linearisation,
        current: &[TrueBiases],
    ) -> Result<Self, FilterError> {
        let mut o = Self {
            track: epoch.track,
            time_s: epoch.time_s,
            blocks: Vec::with_capacity(epoch.sightings.len()),
        };
        o.linearise_into(epoch, lin, current)?;
        Ok(o)
    }

    /// [`Observation::linearise`] into `self`, reusing its blocks' storage (a study linearises
    /// millions of epochs). On an error `self` is left with no blocks.
    pub fn linearise_into(
        &mut self,
        epoch: &Epoch<'_>,
        lin: &Linearisation,
        current: &[TrueBiases],
    ) -> Result<(), FilterError> {
        self.blocks.clear();
        let s = epoch.sightings;
        check_sightings(s)?;
        self.track = epoch.track;
        self.time_s = epoch.time_s;
        let blocks = &mut self.blocks;
        match lin {
            Linearisation::Measured => {
                blocks.extend(s.iter().map(|x| {
                    first_order_block(&x.observation, x.radar, &x.observation.measurement)
                }))
            }
            Linearisation::Fused => {
                let at = fused_points(s, current);
                blocks.extend(
                    s.iter()
                        .zip(&at)
                        .map(|(x, a)| first_order_block(&x.observation, x.radar, a)),
                )
            }
            Linearisation::Iterated | Linearisation::At(_) => {
                let b = match lin {
                    Linearisation::At(b) => b.as_slice(),
                    _ => current,
                };
                let at = fused_points(s, b);
                blocks.extend(
                    s.iter().zip(&at).map(|(x, a)| {
                        exact_block(&x.observation, x.radar, a, &bias_for(b, x.radar))
                    }),
                )
            }
        }
        Ok(())
    }

    /// Number of rows of `Z`: `3 (k − 1)`.
    pub fn rows(&self) -> usize {
        3 * self.blocks.len().saturating_sub(1)
    }

    /// `Z` (length [`Observation::rows`]), metres.
    pub fn z(&self) -> DVector<f64> {
        let mut z = DVector::zeros(self.rows());
        self.z_into(z.as_mut_slice());
        z
    }

    /// Writes `Z` into `out` (length [`Observation::rows`]).
    pub fn z_into(&self, out: &mut [f64]) {
        let r = &self.blocks[0];
        for (j, b) in self.blocks[1..].iter().enumerate() {
            let v = (b.site - r.site) + (b.offset - r.offset);
            out[3 * j..3 * j + 3].copy_from_slice(v.as_slice());
        }
    }

    /// `R` (rows × rows), m².
    pub fn r(&self) -> DMatrix<f64> {
        let m = self.rows();
        let mut r = DMatrix::zeros(m, m);
        self.r_into(r.as_mut_slice());
        r
    }

    /// Writes `R` column-major into `out` (rows² values).
    pub fn r_into(&self, out: &mut [f64]) {
        let m = self.rows();
        let s0 = &self.blocks[0].sigma;
        for j in 0..self.blocks.len() - 1 {
            for l in 0..self.blocks.len() - 1 {
                let block = if j == l {
                    s0 + self.blocks[j + 1].sigma
                } else {
                    *s0
                };
                for c in 0..3 {
                    for rr in 0..3 {
                        out[(3 * l + c) * m + 3 * j + rr] = block[(rr, c)];
                    }
                }
            }
        }
    }

    /// `H` of `model` (rows × states): for difference `j`, `+G_0` in the reference radar's
    /// columns and `−G_j` in radar `j`'s; zero for radars not in the epoch.
    pub fn h(&self, model: &BiasModel) -> DMatrix<f64> {
        let m = self.rows();
        let mut h = DMatrix::zeros(m, model.len());
        self.h_into(model, h.as_mut_slice());
        h
    }

    /// Writes `H` of `model` column-major into `out` (rows × states values, zeroed first).
    pub fn h_into(&self, model: &BiasModel, out: &mut [f64]) {
        let m = self.rows();
        out.fill(0.0);
        self.h_entries(model, |col, row, v| out[col * m + row] = v);
    }

    /// The entries of `H` of `model` that can be nonzero, as `put(column, row, value)` (each
    /// once; the others are zero), for callers that lay `H` out their own way.
    #[inline]
    pub fn h_entries(&self, model: &BiasModel, mut put: impl FnMut(usize, usize, f64)) {
        // Two radars (one difference), the common case, without the general bookkeeping.
        if let [b0, b1] = self.blocks.as_slice() {
            for (col, c) in model.components().iter().enumerate() {
                let slot = c.spec().column as usize;
                if c.radar == b0.radar {
                    for i in 0..3 {
                        put(col, i, b0.g[(i, slot)]);
                    }
                } else if c.radar == b1.radar {
                    for i in 0..3 {
                        put(col, i, -b1.g[(i, slot)]);
                    }
                }
            }
            return;
        }
        let r0 = self.blocks[0].radar;
        for (col, c) in model.components().iter().enumerate() {
            let slot = c.spec().column as usize;
            if c.radar == r0 {
                let g = self.blocks[0].g.column(slot);
                for j in 0..self.blocks.len() - 1 {
                    for (i, x) in g.iter().enumerate() {
                        put(col, 3 * j + i, *x);
                    }
                }
            } else if let Some(j) = self.blocks[1..].iter().position(|b| b.radar == c.radar) {
                let g = self.blocks[j + 1].g.column(slot);
                for (i, x) in g.iter().enumerate() {
                    put(col, 3 * j + i, -x);
                }
            }
        }
    }
}
