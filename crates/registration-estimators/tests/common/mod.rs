//! Geometry for the estimator tests: two fixed sites and target positions around them.
#![allow(dead_code)]

use nalgebra::Vector3;
use rand::{Rng, RngExt, SeedableRng};
use registration_estimators::{Epoch, PairBlocks, RadarObservation, Sighting, TrueBiases};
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

    /// Both sites when target `k` is seen.
    pub fn sites_at(&self, k: usize) -> [EnuFrame; 2] {
        [
            self.sites[0],
            self.sites2.as_ref().map_or(self.sites[1], |s| s[k]),
        ]
    }

    /// Both radars' plots of every target (noisy when `seed` is given).
    pub fn plots(&self, seed: Option<u64>) -> Vec<[registration_sensor::Measurement; 2]> {
        let mut rng = seed.map(rand_pcg::Pcg64Mcg::seed_from_u64);
        (0..self.targets.len())
            .map(|k| {
                let target = self.sites[0].point(self.targets[k]);
                let sites = self.sites_at(k);
                [0, 1].map(|i| {
                    let x = target.in_frame(&sites[i]).xyz();
                    match rng.as_mut() {
                        Some(r) => self.radars[i].measure(&x, r).unwrap(),
                        None => self.radars[i].measure_exact(&x).unwrap(),
                    }
                })
            })
            .collect()
    }

    /// Runs `visit` on every target's epoch of `plots` (radar 1 the reference).
    pub fn epochs(
        &self,
        plots: &[[registration_sensor::Measurement; 2]],
        mut visit: impl FnMut(&Epoch<'_>),
    ) {
        for (k, row) in plots.iter().enumerate() {
            let sites = self.sites_at(k);
            let sightings = [0, 1].map(|i| Sighting {
                radar: i,
                observation: RadarObservation {
                    measurement: row[i],
                    site: &sites[i],
                    noise: self.radars[i].noise,
                },
            });
            visit(&Epoch {
                track: 0,
                time_s: k as f64,
                sightings: &sightings,
            });
        }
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

/// `k` radars at random sites within ~100 km, each with its own biases, and `n` targets.
pub struct Many {
    pub sites: Vec<EnuFrame>,
    pub radars: Vec<Radar>,
    pub targets: Vec<Vector3<f64>>,
}

pub fn many(seed: u64, k: usize, n: usize, noise: MeasurementNoise) -> Many {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let lat: f64 = rng.random_range(-60.0..60.0);
    let lon: f64 = rng.random_range(-180.0..180.0);
    let sites = (0..k)
        .map(|_| {
            EnuFrame::at(
                Geodetic::from_degrees(
                    lat + rng.random_range(-0.8..0.8),
                    lon + rng.random_range(-0.8..0.8),
                    rng.random_range(0.0..30.0),
                )
                .unwrap(),
            )
        })
        .collect();
    let radars = (0..k)
        .map(|_| Radar {
            offset: OffsetBiases::from_degrees(
                rng.random_range(-300.0..300.0),
                rng.random_range(-0.01..0.01),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .unwrap(),
            attitude: AttitudeBiases::from_degrees(
                rng.random_range(-1.0..1.0),
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
            )
            .unwrap(),
            noise,
        })
        .collect();
    let targets = (0..n)
        .map(|_| {
            let r = rng.random_range(30e3..150e3);
            let az: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            Vector3::new(r * az.sin(), r * az.cos(), rng.random_range(1e3..10e3))
        })
        .collect();
    Many {
        sites,
        radars,
        targets,
    }
}

impl Many {
    pub fn truth(&self) -> Vec<TrueBiases> {
        self.radars
            .iter()
            .map(|r| TrueBiases {
                offset: r.offset,
                attitude: r.attitude,
            })
            .collect()
    }
    /// Per target, every radar's measurement (noisy when `seed` is given).
    pub fn plots(&self, seed: Option<u64>) -> Vec<Vec<registration_sensor::Measurement>> {
        let mut rng = seed.map(rand_pcg::Pcg64Mcg::seed_from_u64);
        self.targets
            .iter()
            .map(|x| {
                let p = self.sites[0].point(*x);
                self.radars
                    .iter()
                    .zip(&self.sites)
                    .map(|(r, s)| {
                        let xi = p.in_frame(s).xyz();
                        match rng.as_mut() {
                            Some(g) => r.measure(&xi, g).unwrap(),
                            None => r.measure_exact(&xi).unwrap(),
                        }
                    })
                    .collect()
            })
            .collect()
    }
    /// Runs `visit` on each target's epoch, radars in `order`.
    pub fn epochs(
        &self,
        plots: &[Vec<registration_sensor::Measurement>],
        order: &[usize],
        mut visit: impl FnMut(&Epoch<'_>),
    ) {
        for (k, row) in plots.iter().enumerate() {
            let sightings: Vec<Sighting<'_>> = order
                .iter()
                .map(|&i| Sighting {
                    radar: i,
                    observation: RadarObservation {
                        measurement: row[i],
                        site: &self.sites[i],
                        noise: self.radars[i].noise,
                    },
                })
                .collect();
            visit(&Epoch {
                track: 0,
                time_s: k as f64,
                sightings: &sightings,
            });
        }
    }
}

/// The paper's biases with the platforms' yaw zero (attitude 0, 1°, 1°): for these, the merged
/// model's exact parametrisation (azimuth−yaw, pitch, roll) equals the physical biases.
pub fn paper_biases_level() -> ([OffsetBiases; 2], [AttitudeBiases; 2]) {
    let o = OffsetBiases::from_degrees(300.0, 0.01, 2.0, 2.0).unwrap();
    let a = AttitudeBiases::from_degrees(0.0, 1.0, 1.0).unwrap();
    ([o, o], [a, a])
}

/// The paper's study without process noise (docs/model.md, "The paper's study"): two ships from
/// [40°, 116°, 10 m] and [40.75°, 115.34°, 10 m] sailing at (10, 10) m/s in their initial ENU
/// frames, a target from (60, 30, 5) km at (−170, 30, 1) m/s in ship 1's initial frame, one
/// scan every 5 s.
pub struct PaperTrack {
    /// Both ships' frames at every scan.
    pub sites: Vec<[EnuFrame; 2]>,
    /// The target at every scan, in ship 1's initial frame.
    pub targets: Vec<Vector3<f64>>,
    pub start: EnuFrame,
    pub radars: [Radar; 2],
}

pub fn paper_track(
    scans: usize,
    offsets: [OffsetBiases; 2],
    attitude: [AttitudeBiases; 2],
    noise: MeasurementNoise,
) -> PaperTrack {
    let starts = [
        EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0).unwrap()),
        EnuFrame::at(Geodetic::from_degrees(40.75, 115.34, 10.0).unwrap()),
    ];
    let sites = (0..scans)
        .map(|k| {
            let t = 5.0 * k as f64;
            starts.map(|s| {
                EnuFrame::at(
                    s.point(Vector3::new(10.0 * t, 10.0 * t, 0.0))
                        .to_geodetic()
                        .unwrap(),
                )
            })
        })
        .collect();
    let targets = (0..scans)
        .map(|k| {
            let t = 5.0 * k as f64;
            Vector3::new(60e3 - 170.0 * t, 30e3 + 30.0 * t, 5e3 + t)
        })
        .collect();
    PaperTrack {
        sites,
        targets,
        start: starts[0],
        radars: [0, 1].map(|i| Radar {
            offset: offsets[i],
            attitude: attitude[i],
            noise,
        }),
    }
}

impl PaperTrack {
    pub fn truth(&self) -> Vec<TrueBiases> {
        self.radars
            .iter()
            .map(|r| TrueBiases {
                offset: r.offset,
                attitude: r.attitude,
            })
            .collect()
    }
    /// Both radars' plots of every scan (noisy when `seed` is given).
    pub fn plots(&self, seed: Option<u64>) -> Vec<[registration_sensor::Measurement; 2]> {
        let mut rng = seed.map(rand_pcg::Pcg64Mcg::seed_from_u64);
        self.targets
            .iter()
            .zip(&self.sites)
            .map(|(x, sites)| {
                let p = self.start.point(*x);
                [0, 1].map(|i| {
                    let xi = p.in_frame(&sites[i]).xyz();
                    match rng.as_mut() {
                        Some(g) => self.radars[i].measure(&xi, g).unwrap(),
                        None => self.radars[i].measure_exact(&xi).unwrap(),
                    }
                })
            })
            .collect()
    }
    /// Runs `visit` on every scan's epoch.
    pub fn epochs(
        &self,
        plots: &[[registration_sensor::Measurement; 2]],
        mut visit: impl FnMut(&Epoch<'_>),
    ) {
        for (k, (row, sites)) in plots.iter().zip(&self.sites).enumerate() {
            let sightings = [0, 1].map(|i| Sighting {
                radar: i,
                observation: RadarObservation {
                    measurement: row[i],
                    site: &sites[i],
                    noise: self.radars[i].noise,
                },
            });
            visit(&Epoch {
                track: 0,
                time_s: 5.0 * k as f64,
                sightings: &sightings,
            });
        }
    }
}
