//! The unscented forms of the joint filter's update ([`super::JointForm::Unscented`] and
//! [`super::JointForm::SquareRootUnscented`]).
//!
//! A plot depends on few states: its radar's biases, its clock offset and its track (the columns
//! `c` of the EKF's `H`, `d ≤ 14` of them). The transform runs over those: `2d + 1` sigma points
//! `ẑ`, `ẑ ± γ Lⱼ` (`L` the lower factor of `P_cc`, `γ = √3`: the scaling α = 1, κ = 3 − d, β = 1
//! of the unscented bias filters, [`crate::SigmaScaling::default`]), each predicted on the exact
//! forward model `h` (eqs 1–8; the target `u = p − (v − v_s) δ` relative to the site, as in
//! [`super`]) and whitened against the plot, `eᵢ = Σ^{-1/2} (h(χᵢ) − m)` (the azimuth wrapped).
//! With `w = 1/(2γ²)`:
//!
//! ```text
//! ē = e₀ + w Σᵢ (eᵢ − e₀)                      (the mean's central weight 1 − d/γ²)
//! P_ee = w Σᵢ (eᵢ − e₀)(eᵢ − e₀)ᵀ + I          (about the central point; exact for β = α²)
//! P_ce = w γ Σⱼ Lⱼ (e₊ⱼ − e₋ⱼ)ᵀ
//! ```
//!
//! and every other state's cross-covariance with the plot follows from its covariance with those
//! states, `P_xe = P_xc P_cc⁻¹ P_ce` (exact for the transform's statistical linearisation: the
//! plot depends on `x` only through `c`). The update is `x ← x − K ē`, `P ← P − K P_ee Kᵀ`,
//! `K = P_xe P_ee⁻¹`, NIS `ēᵀ P_ee⁻¹ ē`.
//!
//! **Square root.** The square-root form carries the lower factor `S` of the whole state's
//! covariance (`P = S Sᵀ`) and never forms `P` to update: `L` is the triangular factor of the
//! rows `c` of `S` (a QR of their transpose), `P_xc = S S_cᵀ`, `S_e` the triangular factor of the
//! weighted deviations with the unit noise (a QR again; each `±` pair rotated into its difference
//! and sum), `U = P_xe S_e⁻ᵀ`, `x ← x − U S_e⁻¹ ē` and `S` downdated by the three columns of `U`
//! (a failed downdate is [`FilterError::NotPositiveDefinite`]). A track's prediction `F` adds
//! `Δt` times its velocity rows to its position rows, which leaves its 6 × 6 diagonal block of
//! `S` non-triangular: that block is re-triangularised by an orthogonal rotation of its columns
//! (applied to every row below it), then `Q` enters as rank-one updates. A new track appends
//! rows `[G S_c, chol(D − G P_cc Gᵀ)]` (`G` the start's Jacobian in the constants, `D` its
//! covariance, [`super`] 3); an ended track's rows go, and the rows below are re-triangularised
//! over the columns that remain.

use super::TimedPlot;
use crate::exact::Reference;
use crate::unscented::factor::{lower_factor_of_columns, rank_one, solve_lower};
use crate::{FilterError, PHYSICAL_PER_RADAR, TrueBiases};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use registration_frames::wrap_pi;
use registration_sensor::Radar;

/// `γ²`: the sigma points sit at `±√3` columns of the factor.
const SPREAD: f64 = 3.0;

/// What a plot's prediction needs of the state's columns `c`.
#[derive(Debug, Clone)]
pub(super) struct PlotStates {
    /// The state indices (`c`).
    pub index: Vec<usize>,
    /// For each, its role.
    pub role: Vec<Role>,
}

/// What a state is to one plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Role {
    /// Physical bias `k` of the plot's radar ([`crate::Physical`] order).
    Bias(usize),
    /// The radar's clock offset.
    Clock,
    /// The track's position (0..3) or velocity (3..6) axis.
    Track(usize),
}

/// The plot's frame relative to the centre's: `x = R u + o` in the radar's ENU frame.
struct Frame {
    rotation: Matrix3<f64>,
    offset: Vector3<f64>,
    site_velocity: Vector3<f64>,
}

/// `e(z) = Σ^{-1/2}(h(z) − m)` of `plot` at the values `z` of its states.
fn whitened_prediction(
    plot: &TimedPlot<'_>,
    frame: &Frame,
    states: &PlotStates,
    z: &[f64],
) -> Result<Vector3<f64>, FilterError> {
    let mut physical = [0.0; PHYSICAL_PER_RADAR];
    let (mut p, mut v, mut delta) = (Vector3::zeros(), Vector3::zeros(), 0.0);
    for (role, value) in states.role.iter().zip(z) {
        match *role {
            Role::Bias(k) => physical[k] = *value,
            Role::Clock => delta = *value,
            Role::Track(a) if a < 3 => p[a] = *value,
            Role::Track(a) => v[a - 3] = *value,
        }
    }
    let b = TrueBiases::from_array(physical, plot.radar)?;
    let u = p - (v - frame.site_velocity) * delta;
    let o = &plot.observation;
    let radar = Radar {
        offset: b.offset,
        attitude: b.attitude,
        noise: o.noise,
    };
    let h = radar
        .measure_exact(&(frame.rotation * u + frame.offset))
        .map_err(|e| FilterError::OutsideModel {
            radar: plot.radar + 1,
            message: format!("a sigma point of the joint filter: {e}"),
        })?;
    let m = &o.measurement;
    Ok(Vector3::new(
        (h.range_m() - m.range_m()) / o.noise.range_m(),
        wrap_pi(h.azimuth_rad() - m.azimuth_rad()) / o.noise.azimuth_rad(),
        (h.elevation_rad() - m.elevation_rad()) / o.noise.elevation_rad(),
    ))
}

/// The transform's moments of one plot.
pub(super) struct Moments {
    /// `ē`.
    pub mean: Vector3<f64>,
    /// The weighted deviations rotated pairwise (3 × 2d): `P_ee = C Cᵀ + I`.
    pub columns: DMatrix<f64>,
    /// `P_ce` (d × 3).
    pub cross: DMatrix<f64>,
}

/// The moments of `plot` over its states at `z` with the lower factor `l` of their covariance.
pub(super) fn moments(
    reference: &Reference,
    centre_rotation: &Matrix3<f64>,
    plot: &TimedPlot<'_>,
    states: &PlotStates,
    z: &DVector<f64>,
    l: &DMatrix<f64>,
) -> Result<Moments, FilterError> {
    let site = plot.observation.site;
    let tj = site.enu_to_ecef_rotation();
    let frame = Frame {
        rotation: tj.tr_mul(&reference.rotation),
        offset: tj.tr_mul(&(reference.origin - site.origin_ecef().vector())),
        site_velocity: centre_rotation * plot.site_velocity_mps,
    };
    let d = z.len();
    let gamma = SPREAD.sqrt();
    let w = 0.5 / SPREAD;
    let e0 = whitened_prediction(plot, &frame, states, z.as_slice())?;
    let mut mean = e0;
    let mut columns = DMatrix::zeros(3, 2 * d);
    let mut cross = DMatrix::zeros(d, 3);
    let mut point = z.clone();
    for j in 0..d {
        let col = l.column(j);
        point.copy_from(z);
        point.axpy(gamma, &col, 1.0);
        let plus = whitened_prediction(plot, &frame, states, point.as_slice())?;
        point.copy_from(z);
        point.axpy(-gamma, &col, 1.0);
        let minus = whitened_prediction(plot, &frame, states, point.as_slice())?;
        mean += ((plus - e0) + (minus - e0)) * w;
        let slope = plus - minus;
        let curve = (plus - e0) + (minus - e0);
        let r = (w / 2.0).sqrt();
        columns.column_mut(j).copy_from(&(slope * r));
        columns.column_mut(d + j).copy_from(&(curve * r));
        // P_ce: w γ Lⱼ (e₊ − e₋)ᵀ.
        for c in 0..3 {
            for i in 0..d {
                cross[(i, c)] += w * gamma * col[i] * slope[c];
            }
        }
    }
    Ok(Moments {
        mean,
        columns,
        cross,
    })
}

/// `P_ee`'s lower factor: of `[C | I]`.
pub(super) fn innovation_factor(m: &Moments) -> Option<DMatrix<f64>> {
    let k = m.columns.ncols();
    let mut a = DMatrix::zeros(3, k + 3);
    a.columns_mut(0, k).copy_from(&m.columns);
    a.view_mut((0, k), (3, 3)).fill_with_identity();
    lower_factor_of_columns(&a)
}

/// `U = P_xe S_e⁻ᵀ` (row by row) and `z = S_e⁻¹ ē`: the update is `x ← x − U z`,
/// `P ← P − U Uᵀ`, NIS `|z|²`.
pub(super) fn gain_columns(
    pxe: &DMatrix<f64>,
    se: &DMatrix<f64>,
    mean: &Vector3<f64>,
) -> (DMatrix<f64>, DVector<f64>) {
    let mut u = pxe.clone();
    for i in 0..u.nrows() {
        let mut row = u.row(i).transpose();
        solve_lower(se, &mut row);
        u.row_mut(i).copy_from(&row.transpose());
    }
    let mut z = DVector::from_column_slice(mean.as_slice());
    solve_lower(se, &mut z);
    (u, z)
}

/// Downdates the lower factor `s` by each column of `u` (`S Sᵀ − U Uᵀ`).
pub(super) fn downdate(s: &mut DMatrix<f64>, u: &DMatrix<f64>) -> bool {
    (0..u.ncols()).all(|j| {
        let mut col = u.column(j).into_owned();
        rank_one(s, &mut col, -1.0)
    })
}

/// Re-triangularises rows `at..at + 6` and the columns `at..at + 6` of the lower factor `s` after
/// a row operation on that block: the block's columns are rotated (for every row from `at` on)
/// so that the block is lower triangular again; `S Sᵀ` does not change.
pub(super) fn retriangularise_block(s: &mut DMatrix<f64>, at: usize) -> bool {
    let n = s.nrows();
    let block = s.view((at, at), (6, 6)).into_owned();
    // block = L Q with Q orthogonal: Qᵀ = (Lᵀ)⁻¹ blockᵀ, from block's QR-based factor.
    let Some(l) = lower_factor_of_columns(&block) else {
        return false;
    };
    // Q = L⁻¹ block; the rows below get (their block columns) · Qᵀ.
    let mut q = block.clone();
    for c in 0..6 {
        let mut col = q.column(c).into_owned();
        solve_lower(&l, &mut col);
        q.column_mut(c).copy_from(&col);
    }
    let below = n - at;
    let rows = s.view((at, at), (below, 6)).into_owned() * q.transpose();
    s.view_mut((at, at), (below, 6)).copy_from(&rows);
    s.view_mut((at, at), (6, 6)).copy_from(&l);
    true
}

/// The lower factor after removing states `at..at + 6` (marginalising them): those rows go,
/// and the rows below are re-triangularised over the columns that remain.
pub(super) fn remove_block(s: &DMatrix<f64>, at: usize) -> Option<DMatrix<f64>> {
    let n = s.nrows();
    let m = n - at - 6;
    let mut out = DMatrix::zeros(n - 6, n - 6);
    out.view_mut((0, 0), (at, at))
        .copy_from(&s.view((0, 0), (at, at)));
    if m > 0 {
        out.view_mut((at, 0), (m, at))
            .copy_from(&s.view((at + 6, 0), (m, at)));
        // The rows below over the removed block's columns and their own: [C₁ C₂] (m × (6 + m)).
        let c = s.view((at + 6, at), (m, 6 + m)).into_owned();
        let l = lower_factor_of_columns(&c)?;
        out.view_mut((at, at), (m, m)).copy_from(&l);
    }
    Some(out)
}

impl super::JointFilter {
    /// The states `plot` depends on, the track's at `at`.
    fn plot_states(&self, plot: &TimedPlot<'_>, at: usize) -> PlotStates {
        let mut states = PlotStates {
            index: Vec::with_capacity(14),
            role: Vec::with_capacity(14),
        };
        if let Some(slots) = self.map.slots(plot.radar) {
            for (k, slot) in slots.iter().enumerate() {
                if let Some(col) = slot {
                    states.index.push(*col);
                    states.role.push(Role::Bias(k));
                }
            }
        }
        if let Some(c) = self.clock_slot(plot.radar) {
            states.index.push(c);
            states.role.push(Role::Clock);
        }
        for a in 0..6 {
            states.index.push(at + a);
            states.role.push(Role::Track(a));
        }
        states
    }

    /// The unscented update with `plot` of the track at `at` (module docs); returns the NIS.
    pub(super) fn correct_unscented(
        &mut self,
        plot: &TimedPlot<'_>,
        at: usize,
    ) -> Result<f64, FilterError> {
        let n = self.x.len();
        let states = self.plot_states(plot, at);
        let d = states.index.len();
        let z = DVector::from_iterator(d, states.index.iter().map(|&i| self.x[i]));
        let failed =
            |which: &'static str, update: usize| FilterError::NotPositiveDefinite { which, update };
        let update = self.updates + 1;
        // The factor of P_cc and P_xc.
        let (l, pxc) = if self.factor {
            let sc = self.p.select_rows(states.index.iter());
            let l = lower_factor_of_columns(&sc).ok_or(failed("state", update))?;
            (l, &self.p * sc.transpose())
        } else {
            let pcc = self
                .p
                .select_rows(states.index.iter())
                .select_columns(states.index.iter());
            let l = crate::unscented::factor::cholesky(&pcc).ok_or(failed("state", update))?;
            (l, self.p.select_columns(states.index.iter()))
        };
        let to_centre = super::to_centre(&self.centre, plot.observation.site);
        let m = moments(&self.reference, &to_centre, plot, &states, &z, &l)?;
        // P_xe = P_xc P_cc⁻¹ P_ce, P_cc = L Lᵀ.
        let mut a = m.cross.clone();
        for c in 0..3 {
            let mut col = a.column(c).into_owned();
            solve_lower(&l, &mut col);
            let _ = l.tr_solve_lower_triangular_mut(&mut col);
            a.column_mut(c).copy_from(&col);
        }
        let pxe = &pxc * a;
        let se = innovation_factor(&m).ok_or(failed("innovation", update))?;
        let (u, w) = gain_columns(&pxe, &se, &m.mean);
        if self.factor {
            let mut s = self.p.clone();
            if !downdate(&mut s, &u) {
                return Err(failed("state", update));
            }
            self.p = s;
        } else {
            for j in 0..n {
                for i in 0..n {
                    self.p[(i, j)] -=
                        u[(i, 0)] * u[(j, 0)] + u[(i, 1)] * u[(j, 1)] + u[(i, 2)] * u[(j, 2)];
                }
            }
        }
        self.x -= &u * &w;
        Ok(w.norm_squared())
    }

    /// The constant-velocity prediction of the track at `at` by `dt` seconds on the lower factor
    /// (module docs).
    pub(super) fn predict_factor(&mut self, at: usize, dt: f64) -> Result<(), FilterError> {
        if dt == 0.0 {
            return Ok(());
        }
        let n = self.x.len();
        for a in 0..3 {
            self.x[at + a] += dt * self.x[at + 3 + a];
            // S ← F S: the position row gains dt times the velocity row.
            for j in 0..n {
                let v = self.p[(at + 3 + a, j)];
                self.p[(at + a, j)] += dt * v;
            }
        }
        let failed = FilterError::NotPositiveDefinite {
            which: "state (a prediction)",
            update: self.updates,
        };
        if !retriangularise_block(&mut self.p, at) {
            return Err(failed);
        }
        // Q per axis = g₁g₁ᵀ + g₂g₂ᵀ, its Cholesky columns.
        for (a, q) in self.settings.process_noise.iter().enumerate() {
            if *q == 0.0 {
                continue;
            }
            let l11 = (q / 3.0).sqrt() * dt.powf(1.5);
            let l21 = (3.0 * q * dt).sqrt() / 2.0;
            let l22 = (q * dt).sqrt() / 2.0;
            for (pos, vel) in [(l11, l21), (0.0, l22)] {
                let mut g = DVector::zeros(n);
                g[at + a] = pos;
                g[at + 3 + a] = vel;
                if !rank_one(&mut self.p, &mut g, 1.0) {
                    return Err(failed);
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::unscented::factor::cholesky;

    /// A well-conditioned covariance of `n` states.
    fn spd(n: usize) -> DMatrix<f64> {
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j * 3) % 7) as f64 / 3.0 - 1.0);
        &b * b.transpose() + DMatrix::identity(n, n) * n as f64
    }

    fn lower(s: &DMatrix<f64>) -> bool {
        (0..s.nrows()).all(|i| (i + 1..s.ncols()).all(|j| s[(i, j)] == 0.0))
    }

    #[test]
    fn a_block_rotated_back_to_triangular_keeps_the_covariance() {
        for at in [0, 2, 5] {
            let n = at + 6 + 4;
            let mut s = cholesky(&spd(n)).unwrap();
            // F S: position rows gain 2 s times the velocity rows.
            for a in 0..3 {
                for j in 0..n {
                    let v = s[(at + 3 + a, j)];
                    s[(at + a, j)] += 2.0 * v;
                }
            }
            let want = &s * s.transpose();
            assert!(retriangularise_block(&mut s, at));
            assert!(lower(&s), "at {at}");
            let got = &s * s.transpose();
            assert!(
                (got - &want).abs().max() < 1e-11 * want.abs().max(),
                "at {at}"
            );
        }
    }

    #[test]
    fn removing_a_block_marginalises_it() {
        for (at, after) in [(3, 0), (3, 6), (0, 12)] {
            let n = at + 6 + after;
            let p = spd(n);
            let s = cholesky(&p).unwrap();
            let r = remove_block(&s, at).unwrap();
            assert!(lower(&r));
            let want = p.clone().remove_rows(at, 6).remove_columns(at, 6);
            let got = &r * r.transpose();
            assert!(
                (got - &want).abs().max() < 1e-11 * want.abs().max(),
                "{at}, {after}"
            );
        }
    }
}
