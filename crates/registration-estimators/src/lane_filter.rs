//! [`LANES`] registration Kalman filters of one model, updated together in SIMD lanes (one lane
//! per Monte Carlo run): the arithmetic of [`crate::KalmanFilter`] on [`F64x4`], lane for lane
//! bit-identical to [`crate::BiasFilter`] fed the same observations (tested).

use crate::lanes::{
    F64x4, Factors, LANES, M64x4, Real, commit, kalman_step, ldl_factors, nees_from_factors,
};
use crate::observation::{BlockLanes, check_radar_known, check_sightings, measured_block_lanes};
use crate::{BiasModel, FilterError, Observation, PriorSigmas, Sighting};
use registration_frames::lanes::each3;
use registration_sensor::Rows3;

/// [`LANES`] Kalman filters of a constant state of dimension `N` with 3-D measurements, stored
/// as a structure of arrays (every number is an [`F64x4`], one lane per filter).
#[derive(Debug, Clone)]
pub struct KalmanLanes<const N: usize> {
    x: [F64x4; N],
    /// The covariance (`p[cur]`) and the working space of the next update (`p[1 − cur]`).
    p: [[[F64x4; N]; N]; 2],
    /// The factors of `p[cur]` (`factors[cur]`) and working space.
    factors: [Factors<F64x4, N>; 2],
    /// Which of the two buffers holds the state; an update that every lane commits flips it.
    cur: usize,
    updates: [usize; LANES],
}

impl<const N: usize> KalmanLanes<N> {
    /// Every lane with prior mean `x0` and covariance `p0` (column-major, symmetric positive
    /// definite).
    pub fn new(x0: &[f64; N], p0: &[[f64; N]; N]) -> Result<Self, FilterError> {
        let x = x0.map(F64x4::splat);
        let p = p0.map(|c| c.map(F64x4::splat));
        let mut factors = Factors::zeros();
        if !F64x4::all(ldl_factors(&p, &mut factors)) {
            return Err(FilterError::NotPositiveDefinite {
                which: "state",
                update: 0,
            });
        }
        Ok(Self {
            x,
            p: [p, [[F64x4::default(); N]; N]],
            factors: [factors, Factors::zeros()],
            cur: 0,
            updates: [0; LANES],
        })
    }

    /// One update of the lanes of `active` with `z = Hx + v`, `v ~ N(0, R)` (column-major, one
    /// lane per filter); per lane, what [`crate::KalmanFilter::update`] would return (an
    /// inactive lane: `Ok`, unchanged). A refused lane is left unchanged.
    #[inline(always)]
    pub fn update(
        &mut self,
        z: &[F64x4; 3],
        h: &[[F64x4; 3]; N],
        r: &[[F64x4; 3]; 3],
        active: [bool; LANES],
    ) -> [Result<(), FilterError>; LANES] {
        let [p0, p1] = &mut self.p;
        let [f0, f1] = &mut self.factors;
        let (p, next, factors, scratch) = if self.cur == 0 {
            (p0, p1, f0, f1)
        } else {
            (p1, p0, f1, f0)
        };
        let m = kalman_step(
            &mut self.x,
            p,
            next,
            scratch,
            z,
            h,
            r,
            M64x4::from_bools(active),
        );
        if F64x4::all(m.committed) {
            // What the scalar filter copies, the lanes take by swapping the buffers' roles.
            self.cur = 1 - self.cur;
        } else {
            commit(p, factors, next, scratch, m.committed);
        }
        std::array::from_fn(|l| {
            if !active[l] {
                return Ok(());
            }
            let update = self.updates[l];
            for (ok, what) in [(m.finite_z, "z"), (m.finite_h, "H"), (m.finite_r, "R")] {
                if !ok.lane(l) {
                    return Err(FilterError::NonFiniteInput { what, update });
                }
            }
            for (ok, which) in [(m.innovation, "innovation"), (m.state, "state")] {
                if !ok.lane(l) {
                    return Err(FilterError::NotPositiveDefinite { which, update });
                }
            }
            self.updates[l] += 1;
            Ok(())
        })
    }

    /// The state of lane `lane`.
    pub fn state(&self, lane: usize) -> [f64; N] {
        self.x.map(|v| v.0[lane])
    }

    /// Appends the state of lane `lane` to `out`.
    pub fn extend_with_state(&self, lane: usize, out: &mut Vec<f64>) {
        out.extend(self.x.iter().map(|v| v.0[lane]));
    }

    /// Every lane's NEES against the same true state.
    #[inline(always)]
    pub fn nees(&self, truth: &[f64; N]) -> [f64; LANES] {
        let e: [F64x4; N] = std::array::from_fn(|i| self.x[i] - F64x4::splat(truth[i]));
        nees_from_factors(&self.factors[self.cur], &e).0
    }
}

#[derive(Debug, Clone)]
enum Sized {
    S8(Box<KalmanLanes<8>>),
    S12(Box<KalmanLanes<12>>),
    S14(Box<KalmanLanes<14>>),
}

/// [`LANES`] registration filters on one bias model (of 8, 12 or 14 components: the paper's
/// OBEM, merged model and AAM), updated together with already linearised two-radar observations
/// (3 rows): lane for lane the numbers of [`crate::BiasFilter::update_observation`].
#[derive(Debug, Clone)]
pub struct BiasFilterLanes {
    model: BiasModel,
    radars: usize,
    filters: Sized,
    arch: pulp::Arch,
}

#[inline(always)]
fn gather_observations<const N: usize>(
    obs: &[Option<&Observation>; LANES],
    model: &BiasModel,
) -> ([F64x4; 3], [[F64x4; 3]; N], [[F64x4; 3]; 3]) {
    // Lanes without data get z = 0, H = 0, R = I (a harmless update that is not committed).
    let mut z = [F64x4::default(); 3];
    let mut h = [[F64x4::default(); 3]; N];
    let mut r = [[F64x4::default(); 3]; 3];
    for (c, col) in r.iter_mut().enumerate() {
        col[c] = F64x4::splat(1.0);
    }
    for (l, o) in obs.iter().enumerate() {
        let Some(o) = o else { continue };
        let mut zl = [0.0; 3];
        o.z_into(&mut zl);
        let mut rl = [0.0; 9];
        o.r_into(&mut rl);
        for c in 0..3 {
            z[c].0[l] = zl[c];
            for d in 0..3 {
                r[d][c].0[l] = rl[d * 3 + c];
            }
        }
        o.h_entries(model, |k, c, v| h[k][c].0[l] = v);
    }
    (z, h, r)
}

/// [`gather_observations`] from the lanes' blocks of a two-radar epoch: the same `z`, `H`, `R`
/// (`Z = (X_1s − X_0s) + (offset_1 − offset_0)`, `R = Σ_0 + Σ_1`, `H = [G_0, −G_1]` in the
/// model's columns; [`Observation::z_into`], [`Observation::r_into`],
/// [`Observation::h_entries`]) with the same operations, lane for lane.
#[inline(always)]
fn gather_pair<const N: usize>(
    pair: &LinearisedPair,
    model: &BiasModel,
) -> ([F64x4; 3], [[F64x4; 3]; N], [[F64x4; 3]; 3]) {
    let on = M64x4::from_bools(pair.active);
    let (zero, one) = (F64x4::splat(0.0), F64x4::splat(1.0));
    let keep = |v: F64x4, otherwise: F64x4| F64x4::select(on, v, otherwise);
    let [b0, b1] = &pair.blocks;
    let z = each3(|c| {
        keep(
            (b1.site[c] - b0.site[c]) + (b1.offset[c] - b0.offset[c]),
            zero,
        )
    });
    let r = each3(|d| {
        each3(|c| {
            keep(
                b0.sigma[d][c] + b1.sigma[d][c],
                if c == d { one } else { zero },
            )
        })
    });
    let mut h = [[zero; 3]; N];
    for (col, c) in model.components().iter().enumerate() {
        let slot = c.spec().column as usize;
        if c.radar == pair.radars[0] {
            h[col] = each3(|i| keep(b0.g[slot][i], zero));
        } else if c.radar == pair.radars[1] {
            h[col] = each3(|i| keep(-b1.g[slot][i], zero));
        }
    }
    (z, h, r)
}

/// Where an update's data come from.
#[derive(Clone, Copy)]
enum Source<'a> {
    /// One linearised observation per lane.
    Observations(&'a [Option<&'a Observation>; LANES]),
    /// A two-radar epoch per lane, linearised in lanes.
    Pair(&'a LinearisedPair),
}

#[inline(always)]
fn gather<const N: usize>(
    source: Source<'_>,
    model: &BiasModel,
) -> ([F64x4; 3], [[F64x4; 3]; N], [[F64x4; 3]; 3]) {
    match source {
        Source::Observations(obs) => gather_observations(obs, model),
        Source::Pair(pair) => gather_pair(pair, model),
    }
}

/// The plots of a two-radar epoch in up to [`LANES`] runs (one per lane), gathered to be
/// linearised four at a time ([`PairLanes::linearise`]).
#[derive(Debug, Clone)]
pub struct PairLanes {
    /// The two radars (the first the reference), fixed by the first lane set.
    radars: Option<[usize; 2]>,
    active: [bool; LANES],
    inputs: PairInputs,
    linearised: LinearisedPair,
    arch: pulp::Arch,
}

/// Per radar of a [`PairLanes`]: the plot (range m, azimuth rad, elevation rad), the ENU → ECEF
/// rotation (by rows), the site (ECEF, m) and the 1σ noise.
#[derive(Debug, Clone, Default)]
struct PairInputs {
    measurement: [[F64x4; 3]; 2],
    rotation: [Rows3<F64x4>; 2],
    site: [[F64x4; 3]; 2],
    sigmas: [[F64x4; 3]; 2],
}

impl Default for PairLanes {
    fn default() -> Self {
        let zero = [F64x4::default(); 3];
        let block = BlockLanes {
            site: zero,
            offset: zero,
            g: [zero; 7],
            sigma: [zero; 3],
        };
        Self {
            radars: None,
            active: [false; LANES],
            inputs: PairInputs::default(),
            linearised: LinearisedPair {
                radars: [0, 1],
                active: [false; LANES],
                blocks: [block; 2],
            },
            arch: pulp::Arch::new(),
        }
    }
}

impl PairLanes {
    /// No lane set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Every lane unset (the storage is kept).
    pub fn clear(&mut self) {
        self.radars = None;
        self.active = [false; LANES];
    }

    /// Which lanes are set.
    pub fn active(&self) -> [bool; LANES] {
        self.active
    }

    /// Sets lane `lane` (< [`LANES`]) to an epoch of exactly two sightings, of the same two
    /// radars, in the same order, as every other lane set; refuses anything else (the lane is
    /// then left unset).
    pub fn set(&mut self, lane: usize, sightings: &[Sighting<'_>]) -> Result<(), FilterError> {
        check_sightings(sightings)?;
        let [s0, s1] = sightings else {
            return Err(FilterError::InvalidObservation(format!(
                "the lane filters take observations of two radars (3 rows), got {}",
                3 * (sightings.len() - 1)
            )));
        };
        let radars = [s0.radar, s1.radar];
        if *self.radars.get_or_insert(radars) != radars {
            return Err(FilterError::InvalidObservation(format!(
                "the lanes of one update take one pair of radars; radars {} and {} here",
                radars[0] + 1,
                radars[1] + 1
            )));
        }
        for (k, s) in [s0, s1].into_iter().enumerate() {
            let o = &s.observation;
            let m = &o.measurement;
            let t = o.site.enu_to_ecef_rotation();
            let site = o.site.origin_ecef().vector();
            let sig = crate::observation::noise_sigmas(&o.noise);
            let p = &mut self.inputs;
            for (i, v) in [m.range_m(), m.azimuth_rad(), m.elevation_rad()]
                .into_iter()
                .enumerate()
            {
                p.measurement[k][i].0[lane] = v;
                p.site[k][i].0[lane] = site[i];
                p.sigmas[k][i].0[lane] = sig[i];
                for j in 0..3 {
                    p.rotation[k][i][j].0[lane] = t[(i, j)];
                }
            }
        }
        self.active[lane] = true;
        Ok(())
    }

    /// The set lanes' blocks linearised at their plots ([`crate::Linearisation::Measured`]), four
    /// epochs at a time: lane for lane the blocks of [`Observation::linearise`]. `None` when no
    /// lane is set. (Into storage of its own, which the next call reuses.)
    pub fn linearise(&mut self) -> Option<&LinearisedPair> {
        let radars = self.radars?;
        let arch = self.arch;
        let (inputs, out) = (&self.inputs, &mut self.linearised);
        out.radars = radars;
        out.active = self.active;
        arch.dispatch(LineariseOp {
            inputs,
            out: &mut out.blocks,
        });
        Some(&self.linearised)
    }
}

/// [`PairLanes::linearise`] as a [`pulp::WithSimd`] operation (compiled for the CPU's best
/// instruction set; the same numbers on every path).
struct LineariseOp<'a> {
    inputs: &'a PairInputs,
    out: &'a mut [BlockLanes<F64x4>; 2],
}

impl pulp::WithSimd for LineariseOp<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let p = self.inputs;
        for (k, out) in self.out.iter_mut().enumerate() {
            *out = measured_block_lanes(p.measurement[k], &p.rotation[k], p.site[k], p.sigmas[k]);
        }
    }
}

/// A two-radar epoch of up to [`LANES`] runs linearised in lanes ([`PairLanes::linearise`]), for
/// [`BiasFilterLanes::update_pair`].
#[derive(Debug, Clone)]
pub struct LinearisedPair {
    /// The two radars, the first the reference.
    pub radars: [usize; 2],
    /// The lanes with an epoch.
    pub active: [bool; LANES],
    /// The two radars' blocks (lanes not active hold meaningless numbers).
    pub blocks: [BlockLanes<F64x4>; 2],
}

/// One update of the lanes, as a [`pulp::WithSimd`] operation: its `with_simd` and everything
/// it calls are inlined into the function that `pulp` compiles for each instruction set.
struct UpdateOp<'a> {
    filters: &'a mut Sized,
    model: &'a BiasModel,
    source: Source<'a>,
    active: [bool; LANES],
}

impl pulp::WithSimd for UpdateOp<'_> {
    type Output = [Result<(), FilterError>; LANES];
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        let (obs, model, active) = (self.source, self.model, self.active);
        match self.filters {
            Sized::S8(f) => {
                let (z, h, r) = gather::<8>(obs, model);
                f.update(&z, &h, &r, active)
            }
            Sized::S12(f) => {
                let (z, h, r) = gather::<12>(obs, model);
                f.update(&z, &h, &r, active)
            }
            Sized::S14(f) => {
                let (z, h, r) = gather::<14>(obs, model);
                f.update(&z, &h, &r, active)
            }
        }
    }
}

impl BiasFilterLanes {
    /// [`LANES`] filters on `model` with zero prior mean and the prior 1σ `prior`, for data of
    /// `radars` radars; `None` when the model's size has no lane filter (then use
    /// [`crate::BiasFilter`] per run).
    pub fn new(
        model: &BiasModel,
        prior: &PriorSigmas,
        radars: usize,
    ) -> Result<Option<Self>, FilterError> {
        model.check_radars(radars)?;
        let var = model.prior_variances(prior)?;
        fn make<const N: usize>(var: &[f64]) -> Result<Box<KalmanLanes<N>>, FilterError> {
            let mut p0 = [[0.0; N]; N];
            for (i, v) in var.iter().enumerate() {
                p0[i][i] = *v;
            }
            KalmanLanes::new(&[0.0; N], &p0).map(Box::new)
        }
        let filters = match var.len() {
            8 => Sized::S8(make(&var)?),
            12 => Sized::S12(make(&var)?),
            14 => Sized::S14(make(&var)?),
            _ => return Ok(None),
        };
        Ok(Some(Self {
            model: model.clone(),
            radars,
            filters,
            arch: pulp::Arch::new(),
        }))
    }

    /// The bias model.
    pub fn model(&self) -> &BiasModel {
        &self.model
    }

    /// One update of every lane that has an observation; per lane, what
    /// [`crate::BiasFilter::update_observation`] would return (`Ok` for a lane without one). An
    /// observation of other than two radars is refused for its lane.
    pub fn update_observations(
        &mut self,
        obs: [Option<&Observation>; LANES],
    ) -> [Result<(), FilterError>; LANES] {
        let mut out: [Result<(), FilterError>; LANES] = std::array::from_fn(|_| Ok(()));
        let mut usable = obs;
        for (l, o) in obs.iter().enumerate() {
            let Some(o) = o else { continue };
            let checked = o
                .blocks
                .iter()
                .try_for_each(|b| crate::observation::check_radar_known(b.radar, self.radars))
                .and_then(|_| match o.rows() {
                    3 => Ok(()),
                    m => Err(FilterError::InvalidObservation(format!(
                        "the lane filters take observations of two radars (3 rows), got {m}"
                    ))),
                });
            if let Err(e) = checked {
                out[l] = Err(e);
                usable[l] = None;
            }
        }
        let active = usable.map(|o| o.is_some());
        let (filters, model) = (&mut self.filters, &self.model);
        // Inside `dispatch` the (inlined) update is compiled for the best instruction set the
        // CPU has (AVX2: one instruction per F64x4 operation), found at run time; the numbers
        // are the same on every path (IEEE operations, none fused).
        let done = self.arch.dispatch(UpdateOp {
            filters,
            model,
            source: Source::Observations(&usable),
            active,
        });
        for (o, d) in out.iter_mut().zip(done) {
            if o.is_ok() {
                *o = d;
            }
        }
        out
    }

    /// One update of every lane of `pair` that has an epoch; per lane, what
    /// [`BiasFilterLanes::update_observations`] would return for the epoch's [`Observation`]
    /// (`Ok` for a lane without one), with the same numbers bit for bit.
    pub fn update_pair(&mut self, pair: &LinearisedPair) -> [Result<(), FilterError>; LANES] {
        let known = pair
            .radars
            .iter()
            .try_for_each(|r| check_radar_known(*r, self.radars));
        if let Err(e) = known {
            return std::array::from_fn(|l| {
                if pair.active[l] {
                    Err(e.clone())
                } else {
                    Ok(())
                }
            });
        }
        let (filters, model) = (&mut self.filters, &self.model);
        self.arch.dispatch(UpdateOp {
            filters,
            model,
            source: Source::Pair(pair),
            active: pair.active,
        })
    }

    /// Writes lane `lane`'s state (m, 1, rad; the model's order) into `out`.
    pub fn state_into(&self, lane: usize, out: &mut Vec<f64>) {
        out.clear();
        match &self.filters {
            Sized::S8(f) => f.extend_with_state(lane, out),
            Sized::S12(f) => f.extend_with_state(lane, out),
            Sized::S14(f) => f.extend_with_state(lane, out),
        }
    }

    /// Every lane's state (m, 1, rad; the model's order), one [`F64x4`] per component.
    pub fn states_lanes(&self) -> &[F64x4] {
        match &self.filters {
            Sized::S8(f) => &f.x,
            Sized::S12(f) => &f.x,
            Sized::S14(f) => &f.x,
        }
    }

    /// Every lane's NEES against the true state `truth` (m, 1, rad; the model's order).
    pub fn nees(&self, truth: &[f64]) -> [f64; LANES] {
        self.arch.dispatch(NeesOp {
            filters: &self.filters,
            truth,
        })
    }
}

/// [`BiasFilterLanes::nees`] as a [`pulp::WithSimd`] operation, compiled for each instruction
/// set.
struct NeesOp<'a> {
    filters: &'a Sized,
    truth: &'a [f64],
}

impl pulp::WithSimd for NeesOp<'_> {
    type Output = [f64; LANES];
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> [f64; LANES] {
        #[inline(always)]
        fn of<const N: usize>(f: &KalmanLanes<N>, t: &[f64]) -> [f64; LANES] {
            match <&[f64; N]>::try_from(t) {
                Ok(t) => f.nees(t),
                Err(_) => [f64::INFINITY; LANES],
            }
        }
        match self.filters {
            Sized::S8(f) => of(f, self.truth),
            Sized::S12(f) => of(f, self.truth),
            Sized::S14(f) => of(f, self.truth),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::KalmanFilter;
    use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

    /// A small deterministic generator (no dependency on the rand streams).
    fn numbers(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    #[test]
    fn every_lane_is_the_scalar_filter_bit_for_bit() {
        const N: usize = 5;
        let mut p0 = [[0.0; N]; N];
        for (i, c) in p0.iter_mut().enumerate() {
            c[i] = 1.0 + i as f64;
        }
        let mut lanes = KalmanLanes::<N>::new(&[0.0; N], &p0).unwrap();
        let scalar0 = KalmanFilter::<N>::new(
            SVector::zeros(),
            SMatrix::from_data(nalgebra::ArrayStorage(p0)),
        )
        .unwrap();
        let mut scalar = [(); LANES].map(|_| scalar0.clone());
        let mut rnd = numbers(7);
        for step in 0..40 {
            let mut z = [F64x4::default(); 3];
            let mut h = [[F64x4::default(); 3]; N];
            let mut r = [[F64x4::default(); 3]; 3];
            // Lane 1 skips every third update; lane 3 gets a non-finite z once and an R that is
            // not positive definite once: both refused, for that lane only.
            let active = [true, step % 3 != 0, true, true];
            let mut expected = Vec::new();
            for l in 0..LANES {
                let zl = Vector3::from_fn(|_, _| rnd() * 10.0);
                let hl = SMatrix::<f64, 3, N>::from_fn(|_, _| rnd());
                let mut rl = Matrix3::from_fn(|_, _| 0.1 * rnd());
                rl = rl * rl.transpose() + Matrix3::identity() * 0.5;
                let zl = if l == 3 && step == 10 {
                    Vector3::new(f64::NAN, 0.0, 0.0)
                } else {
                    zl
                };
                if l == 3 && step == 20 {
                    rl = -Matrix3::identity() * 1e6;
                }
                for c in 0..3 {
                    z[c].0[l] = zl[c];
                    for d in 0..3 {
                        r[d][c].0[l] = rl[(c, d)];
                    }
                    for k in 0..N {
                        h[k][c].0[l] = hl[(c, k)];
                    }
                }
                expected.push(if active[l] {
                    scalar[l].update(&zl, &hl, &rl).map(|_| ())
                } else {
                    Ok(())
                });
            }
            let got = lanes.update(&z, &h, &r, active);
            assert_eq!(got.to_vec(), expected, "step {step}");
            let truth = [0.1; N];
            let nees = lanes.nees(&truth);
            for l in 0..LANES {
                let s = scalar[l].state();
                let lane = lanes.state(l);
                assert!(
                    (0..N).all(|i| s[i].to_bits() == lane[i].to_bits()),
                    "step {step}, lane {l}"
                );
                let sn = scalar[l].nees(&SVector::from(truth));
                assert_eq!(sn.to_bits(), nees[l].to_bits(), "step {step}, lane {l}");
            }
        }
        assert!(expected_refusals(&lanes));
    }

    fn expected_refusals(f: &KalmanLanes<5>) -> bool {
        // Lane 3 was refused twice, lane 1 skipped 14 of 40.
        f.updates == [40, 26, 40, 38]
    }
}
