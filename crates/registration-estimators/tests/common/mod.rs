//! Geometry for the estimator tests: two fixed sites and target positions around them.
#![allow(dead_code)]

use nalgebra::Vector3;
use rand::{Rng, RngExt, SeedableRng};
use registration_estimators::{PairBlocks, RadarObservation, TrueBiases};
use registration_frames::{EnuFrame, Geodetic};
use registration_sensor::{AttitudeBiases, MeasurementNoise, OffsetBiases, Radar};

pub struct Scene {
    pub sites: [EnuFrame; 2],
    /// When set, radar 2's site for each target (a moving ship whose baseline turns).
    pub sites2: Option<Vec<EnuFrame>>,
    pub radars: [Radar; 2],
    pub targets: Vec<Vector3<f64>>,
}

impl Scene {
    pub fn truth(&self) -> [TrueBiases; 2] {
        self.radars.map(|r| TrueBiases {
            offset: r.offset,
            attitude: r.attitude,
        })
    }

    /// Pairs of measurements of every target; `noisy` draws noise from `rng`.
    pub fn pairs<R: Rng>(&self, rng: Option<&mut R>) -> Vec<PairBlocks> {
        let mut rng = rng;
        self.targets
            .iter()
            .enumerate()
            .map(|(k, x1)| {
                let target = self.sites[0].point(*x1);
                let sites = [
                    self.sites[0],
                    self.sites2.as_ref().map_or(self.sites[1], |s| s[k]),
                ];
                let obs: Vec<_> = (0..2)
                    .map(|i| {
                        let x = target.in_frame(&sites[i]).xyz();
                        let m = match rng.as_deref_mut() {
                            Some(r) => self.radars[i].measure(&x, r).unwrap(),
                            None => self.radars[i].measure_exact(&x).unwrap(),
                        };
                        (m, sites[i])
                    })
                    .collect();
                let o = [0, 1].map(|i| RadarObservation {
                    measurement: obs[i].0,
                    site: &obs[i].1,
                    noise: self.radars[i].noise,
                });
                PairBlocks::new(&o[0], &o[1])
            })
            .collect()
    }
}

/// A random scene: site 1 anywhere within ±70° latitude, site 2 within about 100 km of it, `n`
/// target positions 20–200 km from site 1 at 1–10 km height.
pub fn random_scene(
    seed: u64,
    n: usize,
    offsets: [OffsetBiases; 2],
    attitude: [AttitudeBiases; 2],
    noise: MeasurementNoise,
) -> Scene {
    let spread_deg = 0.9;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let lat = rng.random_range(-70.0..70.0);
    let lon = rng.random_range(-180.0..180.0);
    let g1 = Geodetic::from_degrees(lat, lon, rng.random_range(0.0..30.0)).unwrap();
    let g2 = Geodetic::from_degrees(
        lat + rng.random_range(-spread_deg..spread_deg),
        lon + rng.random_range(-spread_deg..spread_deg),
        10.0,
    )
    .unwrap();
    let sites = [EnuFrame::at(g1), EnuFrame::at(g2)];
    let targets = (0..n)
        .map(|_| {
            let r = rng.random_range(20e3..200e3);
            let az: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            Vector3::new(r * az.sin(), r * az.cos(), rng.random_range(1e3..10e3))
        })
        .collect();
    let radars = [0, 1].map(|i| Radar {
        offset: offsets[i],
        attitude: attitude[i],
        noise,
    });
    Scene {
        sites,
        radars,
        targets,
        sites2: None,
    }
}

/// As [`random_scene`], but radar 2 sails around radar 1 at 100 km, its bearing turning through
/// 120° over the targets, so that the baseline changes direction.
pub fn turning_baseline_scene(
    seed: u64,
    n: usize,
    offsets: [OffsetBiases; 2],
    attitude: [AttitudeBiases; 2],
    noise: MeasurementNoise,
) -> Scene {
    let mut s = random_scene(seed, n, offsets, attitude, noise);
    let sites2 = (0..n)
        .map(|k| {
            let bearing = (30.0 + 120.0 * k as f64 / n as f64).to_radians();
            let p = s.sites[0].point(Vector3::new(
                100e3 * bearing.sin(),
                100e3 * bearing.cos(),
                0.0,
            ));
            EnuFrame::at(p.to_geodetic().unwrap())
        })
        .collect();
    s.sites2 = Some(sites2);
    s
}

/// The paper's biases for both radars: 300 m, 0.01, 2°, 2°; attitude 2°, 1°, 1°.
pub fn paper_biases() -> ([OffsetBiases; 2], [AttitudeBiases; 2]) {
    let o = OffsetBiases::from_degrees(300.0, 0.01, 2.0, 2.0).unwrap();
    let a = AttitudeBiases::from_degrees(2.0, 1.0, 1.0).unwrap();
    ([o, o], [a, a])
}
