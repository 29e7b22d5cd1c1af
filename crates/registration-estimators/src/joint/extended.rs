//! The extended form of the joint filter's update: the iterated EKF on the exact Jacobians,
//! touching only the plot's columns of `H` (see [`super::filter`]).

use super::{TimedPlot, to_centre};
use crate::exact::linearise_sighting;
use crate::{FilterError, Sighting, TrueBiases, biases_of};
use nalgebra::{DMatrix, Matrix3, Vector3, Vector6};

/// Most columns of `H` an update touches: 7 biases, a clock offset, 6 track states.
const MAX_COLUMNS: usize = 14;

/// An iterated update stops when no state moves by more than this share of its σ.
pub(super) const ITERATION_TOLERANCE: f64 = 1e-3;

/// The columns of `H` one plot touches and their entries (whitened, 3 rows).
struct Columns {
    index: [usize; MAX_COLUMNS],
    h: [Vector3<f64>; MAX_COLUMNS],
    len: usize,
}

impl Columns {
    fn new() -> Self {
        Self {
            index: [0; MAX_COLUMNS],
            h: [Vector3::zeros(); MAX_COLUMNS],
            len: 0,
        }
    }

    fn push(&mut self, index: usize, h: Vector3<f64>) {
        self.index[self.len] = index;
        self.h[self.len] = h;
        self.len += 1;
    }

    fn iter(&self) -> impl Iterator<Item = (usize, &Vector3<f64>)> {
        self.index[..self.len].iter().copied().zip(&self.h)
    }
}

impl super::JointFilter {
    /// The whitened residual of `plot` and the columns of its Jacobian, linearised at the
    /// constants `constants` (biases `biases`) and the track's `target` (position, velocity).
    fn linearise(
        &self,
        plot: &TimedPlot<'_>,
        at: usize,
        biases: &[TrueBiases],
        constants: &[f64],
        target: &Vector6<f64>,
    ) -> Result<(Vector3<f64>, Columns), FilterError> {
        let p = target.fixed_rows::<3>(0).into_owned();
        let v = target.fixed_rows::<3>(3).into_owned();
        let clock = self.clock_slot(plot.radar);
        let delta = clock.map_or(0.0, |c| constants[c]);
        let relative = v - to_centre(&self.centre, plot.observation.site) * plot.site_velocity_mps;
        let u = p - relative * delta;
        let sighting = Sighting {
            radar: plot.radar,
            observation: plot.observation,
        };
        let b = biases.get(plot.radar).copied().unwrap_or_default();
        let t = linearise_sighting(&self.reference, &sighting, &b, &u)?;
        let mut cols = Columns::new();
        if let Some(slots) = self.map.slots(plot.radar) {
            for (s, slot) in slots.iter().enumerate() {
                if let Some(col) = slot {
                    cols.push(*col, t.hb.column(s).into_owned());
                }
            }
        }
        if let Some(c) = clock {
            cols.push(c, -(t.hu * relative));
        }
        for a in 0..3 {
            cols.push(at + a, t.hu.column(a).into_owned());
        }
        if delta != 0.0 {
            for a in 0..3 {
                cols.push(at + 3 + a, t.hu.column(a) * -delta);
            }
        }
        Ok((t.r, cols))
    }

    /// The iterated update with `plot` of the track at `at`; returns the NIS. The iteration
    /// stops when no state moves by more than [`ITERATION_TOLERANCE`] of its σ.
    pub(super) fn correct(
        &mut self,
        plot: &TimedPlot<'_>,
        at: usize,
        along: Option<&Vector6<f64>>,
    ) -> Result<f64, FilterError> {
        let n = self.x.len();
        let nb = self.model.len();
        let nc = self.constants();
        let iterations = if along.is_some() && self.at_constants.is_some() {
            1
        } else {
            self.settings.iterations
        };
        let mut ph = std::mem::replace(&mut self.scratch, DMatrix::zeros(0, 0));
        ph.resize_mut(n, 3, 0.0);
        let mut x = self.x.clone();
        let mut nis = f64::NAN;
        for i in 0..iterations {
            // The point: the iterate, its constants and target replaced by the fixed ones.
            let running;
            let (constants, biases): (&[f64], &[TrueBiases]) = match &self.at_constants {
                Some((c, b)) => (c, b),
                None => {
                    running = biases_of(self.model.components(), &x.as_slice()[..nb], self.radars)?;
                    (&x.as_slice()[..nc], &running)
                }
            };
            let target = along
                .copied()
                .unwrap_or_else(|| x.fixed_rows::<6>(at).into_owned());
            let (r, cols) = self.linearise(plot, at, biases, constants, &target)?;
            // The innovation of the linearisation at the point: r − H (prior − point).
            let mut y = r;
            for (j, h) in cols.iter() {
                let point = if j < nc { constants[j] } else { target[j - at] };
                y -= h * (self.x[j] - point);
            }
            // P Hᵀ over the touched columns (P symmetric, column-major: column j is row j).
            let pd = self.p.as_slice();
            let phd = ph.as_mut_slice();
            phd.fill(0.0);
            for (j, h) in cols.iter() {
                let pj = &pd[j * n..(j + 1) * n];
                for c in 0..3 {
                    let hc = h[c];
                    for (d, v) in phd[c * n..(c + 1) * n].iter_mut().zip(pj) {
                        *d += hc * v;
                    }
                }
            }
            let mut s = Matrix3::identity();
            for (j, h) in cols.iter() {
                for c in 0..3 {
                    let v = phd[c * n + j];
                    for r in 0..3 {
                        s[(r, c)] += h[r] * v;
                    }
                }
            }
            let chol = s.cholesky().ok_or(FilterError::NotPositiveDefinite {
                which: "innovation covariance",
                update: self.updates + 1,
            })?;
            // W = P Hᵀ L⁻ᵀ (in place of P Hᵀ): each row solves L wᵢ = (P Hᵀ)ᵢ.
            let l = chol.l();
            let (l00, l10, l11, l20, l21, l22) = (
                l[(0, 0)],
                l[(1, 0)],
                l[(1, 1)],
                l[(2, 0)],
                l[(2, 1)],
                l[(2, 2)],
            );
            let (w0, rest) = phd.split_at_mut(n);
            let (w1, w2) = rest.split_at_mut(n);
            for ((a, b), c) in w0.iter_mut().zip(w1.iter_mut()).zip(w2.iter_mut()) {
                *a /= l00;
                *b = (*b - l10 * *a) / l11;
                *c = (*c - l20 * *a - l21 * *b) / l22;
            }
            let mut z = y;
            let _ = l.solve_lower_triangular_mut(&mut z);
            if i == 0 {
                nis = z.norm_squared();
            }
            // The next iterate, prior + W z, and how far it moved.
            let mut moved = 0.0f64;
            let last = i + 1 == iterations;
            for k in 0..n {
                let next = self.x[k] + w0[k] * z[0] + w1[k] * z[1] + w2[k] * z[2];
                if !last {
                    let sd = pd[k * n + k].max(0.0).sqrt();
                    if sd > 0.0 {
                        moved = moved.max((next - x[k]).abs() / sd);
                    }
                }
                x[k] = next;
            }
            if last || moved < ITERATION_TOLERANCE {
                break;
            }
        }
        // P ← P − W Wᵀ, exactly symmetric (each entry the same sum of products).
        {
            let phd = ph.as_slice();
            let (w0, w1, w2) = (&phd[..n], &phd[n..2 * n], &phd[2 * n..3 * n]);
            let pd = self.p.as_mut_slice();
            for j in 0..n {
                let (a, b, c) = (w0[j], w1[j], w2[j]);
                for (i, v) in pd[j * n..(j + 1) * n].iter_mut().enumerate() {
                    *v -= w0[i] * a + w1[i] * b + w2[i] * c;
                }
            }
        }
        self.scratch = ph;
        self.x = x;
        Ok(nis)
    }
}
