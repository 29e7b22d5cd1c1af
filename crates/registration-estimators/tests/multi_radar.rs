//! Observations of any number of radars: the two-radar case is the paper's `Z`, `H`, `R`; the
//! dynamic filter is the static one; three radars have the null directions of Proposition 1.

mod common;

use common::{Many, many, paper_biases, random_scene};
use rand::SeedableRng;
use registration_estimators::{
    BiasFilter, BiasModel, Epoch, Estimator, FilterError, Gramian, Linearisation, Observation,
    PairBlocks, PriorSigmas, RecursiveEstimator, RegistrationFilter,
};
use registration_sensor::MeasurementNoise;

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(1e-300)
}

fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |m, x| m.max(x.abs()))
}

fn noise() -> MeasurementNoise {
    MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap()
}

#[test]
fn two_radars_reduce_to_the_papers_z_h_r() {
    let (o, a) = paper_biases();
    for seed in 0..5 {
        let scene = random_scene(seed, 20, o, a, noise());
        let s = Many {
            sites: scene.sites.to_vec(),
            radars: scene.radars.to_vec(),
            targets: scene.targets.clone(),
        };
        let plots = s.plots(Some(seed + 100));
        let model = BiasModel::aam();
        let cols: [usize; 14] = std::array::from_fn(|i| model.components()[i].pair_column());
        s.epochs(&plots, &[0, 1], |e| {
            let obs = Observation::linearise(e, &Linearisation::Measured, &[]).unwrap();
            let o1 = e.sightings[0].observation;
            let o2 = e.sightings[1].observation;
            let pair = PairBlocks::new(&o1, &o2);
            let (z, h, r) = (obs.z(), obs.h(&model), obs.r());
            let zs = pair.z.norm();
            for i in 0..3 {
                assert!(rel(z[i], pair.z[i], zs) < 1e-12, "z");
            }
            let hp = pair.h(&cols);
            let hs = max_abs(hp.iter().copied());
            for (x, y) in h.iter().zip(hp.iter()) {
                assert!(rel(*x, *y, hs) < 1e-12, "H {x} {y}");
            }
            let rs = max_abs(pair.r.iter().copied());
            for (x, y) in r.iter().zip(pair.r.iter()) {
                assert!(rel(*x, *y, rs) < 1e-12, "R {x} {y}");
            }
        });
    }
}

#[test]
fn dynamic_filter_equals_the_static_one() {
    let (o, a) = paper_biases();
    let scene = random_scene(3, 60, o, a, noise());
    let pairs = scene.pairs(Some(&mut rand_pcg::Pcg64Mcg::seed_from_u64(9)));
    let s = Many {
        sites: scene.sites.to_vec(),
        radars: scene.radars.to_vec(),
        targets: scene.targets.clone(),
    };
    let plots = s.plots(Some(9));
    let prior = PriorSigmas::default();
    let mut st = RegistrationFilter::<14>::new(&BiasModel::aam(), &prior).unwrap();
    for b in &pairs {
        st.update(b).unwrap();
    }
    // The run-time sized arithmetic (the fixed-size path is the static filter itself).
    let mut dy = BiasFilter::new(&BiasModel::aam(), &prior, Linearisation::Measured, 2)
        .unwrap()
        .run_time_sized();
    let mut nis = 0.0;
    s.epochs(&plots, &[0, 1], |e| nis += dy.update(e).unwrap().nis);
    assert_eq!(dy.updates(), 60);
    let p = st.filter().covariance();
    for i in 0..14 {
        let sd = p[(i, i)].sqrt();
        assert!(
            (dy.state()[i] - st.filter().state()[i]).abs() < 1e-9 * sd,
            "state {i}"
        );
        for j in 0..14 {
            let scale = (p[(i, i)] * p[(j, j)]).sqrt();
            let d = rel(dy.covariance()[(i, j)], p[(i, j)], scale);
            assert!(d < 1e-9, "P[{i},{j}]: {d:e}");
        }
    }
    assert!(nis.is_finite() && nis > 0.0);
    // NEES from the stored factors equals the static filter's.
    let truth = scene.truth();
    let (a, b) = (dy.nees(&truth), st.nees(&truth));
    assert!((a - b).abs() <= 1e-6 * b, "NEES {a} vs {b}");
    // And the default (fixed-size) path gives the same estimate.
    let mut fx = BiasFilter::new(&BiasModel::aam(), &prior, Linearisation::Measured, 2).unwrap();
    s.epochs(&plots, &[0, 1], |e| {
        fx.update(e).unwrap();
    });
    for i in 0..14 {
        let sd = p[(i, i)].sqrt();
        assert!((fx.state()[i] - st.filter().state()[i]).abs() < 1e-9 * sd);
    }
}

#[test]
fn the_reference_radar_does_not_matter() {
    let s = many(4, 3, 40, noise());
    let plots = s.plots(Some(5));
    let model = BiasModel::merged_for(3);
    let run = |order: &[usize]| {
        let mut f =
            BiasFilter::new(&model, &PriorSigmas::default(), Linearisation::Fused, 3).unwrap();
        s.epochs(&plots, order, |e| {
            f.update(e).unwrap();
        });
        f
    };
    let a = run(&[0, 1, 2]);
    let b = run(&[2, 0, 1]);
    for i in 0..model.len() {
        let sd = a.covariance()[(i, i)].sqrt();
        assert!((a.state()[i] - b.state()[i]).abs() < 1e-6 * sd, "{i}");
        assert!(
            rel(
                a.covariance()[(i, i)],
                b.covariance()[(i, i)],
                a.covariance()[(i, i)]
            ) < 1e-6
        );
    }
}

#[test]
fn three_radars_aam_has_one_null_direction_per_radar() {
    let s = many(11, 3, 30, noise());
    let plots = s.plots(None);
    for weighted in [false, true] {
        let mut g = Gramian::new(&BiasModel::aam_for(3), weighted);
        s.epochs(&plots, &[0, 1, 2], |e| {
            let obs = Observation::linearise(e, &Linearisation::Measured, &[]).unwrap();
            g.add_observation(&obs).unwrap();
        });
        let report = g.report().unwrap();
        let nulls: Vec<_> = report.null_space.iter().map(|d| d.label.as_str()).collect();
        assert_eq!(
            nulls,
            ["Δθ1 + Δφ1", "Δθ2 + Δφ2", "Δθ3 + Δφ3"],
            "weighted {weighted}"
        );
        assert_eq!(report.rank, 18);
    }
}

#[test]
fn three_radars_merged_is_consistent_over_seeds() {
    // 20 noisy recordings of 3 radars, 150 targets each: the merged model (18 states), relinearised
    // at the estimate in two passes, is within 3σ of the truth in ≥ 97% of the 360 cases.
    let mut inside = 0;
    let mut total = 0;
    let model = BiasModel::merged_for(3);
    for seed in 0..20 {
        let s = many(
            1000 + seed,
            3,
            150,
            MeasurementNoise::from_degrees(30.0, 0.2, 0.2).unwrap(),
        );
        let plots = s.plots(Some(seed));
        let mut first =
            BiasFilter::new(&model, &PriorSigmas::default(), Linearisation::Iterated, 3).unwrap();
        s.epochs(&plots, &[0, 1, 2], |e| {
            first.update(e).unwrap();
        });
        let at = first.current_biases().unwrap();
        let mut f =
            BiasFilter::new(&model, &PriorSigmas::default(), Linearisation::At(at), 3).unwrap();
        s.epochs(&plots, &[0, 1, 2], |e| {
            f.update(e).unwrap();
        });
        let truth = model.true_state(&s.truth());
        for (i, t) in truth.iter().enumerate() {
            let sd = f.covariance()[(i, i)].sqrt();
            total += 1;
            if (f.state()[i] - t).abs() <= 3.0 * sd {
                inside += 1;
            }
        }
    }
    assert_eq!(total, 360);
    println!("three radars, merged, two passes: {inside} of {total} within 3σ");
    assert!(
        inside as f64 >= 0.97 * total as f64,
        "{inside} of {total} within 3σ"
    );
}

#[test]
fn two_targets_give_smaller_sigmas_than_either_alone() {
    let s = many(21, 2, 60, noise());
    let plots = s.plots(Some(3));
    let model = BiasModel::obem();
    let sigmas = |tracks: &[u32]| {
        let mut f =
            BiasFilter::new(&model, &PriorSigmas::default(), Linearisation::Fused, 2).unwrap();
        s.epochs(&plots, &[0, 1], |e| {
            // Even-numbered targets are track 0, odd ones track 1.
            let track = (e.time_s as u32) % 2;
            if tracks.contains(&track) {
                f.update(&Epoch { track, ..*e }).unwrap();
            }
        });
        f.estimates().iter().map(|e| e.sigma).collect::<Vec<_>>()
    };
    let (both, a, b) = (sigmas(&[0, 1]), sigmas(&[0]), sigmas(&[1]));
    for i in 0..model.len() {
        assert!(
            both[i] < a[i] && both[i] < b[i],
            "{i}: {} vs {} {}",
            both[i],
            a[i],
            b[i]
        );
    }
}

#[test]
fn linearising_into_reused_storage_is_linearising_afresh() {
    // One Observation reused over epochs of 3, 2 and 1 (refused) radars and every linearisation:
    // each time the numbers of a fresh one, and no blocks left by a refused epoch.
    let s = many(3, 4, 5, noise());
    let plots = s.plots(Some(7));
    let current = vec![registration_estimators::TrueBiases::default(); 3];
    let mut reused = Observation {
        track: 99,
        time_s: -1.0,
        blocks: Vec::new(),
    };
    for radars in [&[0, 1, 2][..], &[2, 0], &[1]] {
        s.epochs(&plots, radars, |e| {
            for lin in [
                Linearisation::Measured,
                Linearisation::Fused,
                Linearisation::Iterated,
            ] {
                let fresh = Observation::linearise(e, &lin, &current);
                let again = reused.linearise_into(e, &lin, &current);
                match fresh {
                    Ok(f) => {
                        again.unwrap();
                        assert_eq!(f, reused, "{lin:?}, radars {radars:?}");
                    }
                    Err(f) => {
                        assert_eq!(Err(f), again);
                        assert!(reused.blocks.is_empty());
                    }
                }
            }
        });
    }
}

#[test]
fn bad_epochs_and_models_are_refused() {
    let s = many(2, 3, 2, noise());
    let plots = s.plots(None);
    s.epochs(&plots, &[0], |e| {
        assert!(matches!(
            Observation::linearise(e, &Linearisation::Measured, &[]),
            Err(FilterError::InvalidObservation(_))
        ));
    });
    s.epochs(&plots, &[1, 1], |e| {
        assert!(matches!(
            Observation::linearise(e, &Linearisation::Measured, &[]),
            Err(FilterError::InvalidObservation(_))
        ));
    });
    // A model naming radar 3 with data of two radars.
    assert!(matches!(
        BiasFilter::new(
            &BiasModel::obem_for(3),
            &PriorSigmas::default(),
            Linearisation::Measured,
            2
        ),
        Err(FilterError::UnknownRadar { radars: 2, .. })
    ));
    // Plots of radar 3 given to a filter for two radars.
    let mut f = BiasFilter::new(
        &BiasModel::obem(),
        &PriorSigmas::default(),
        Linearisation::Measured,
        2,
    )
    .unwrap();
    s.epochs(&plots, &[0, 2], |e| {
        assert!(matches!(f.update(e), Err(FilterError::UnknownRadar { .. })));
    });
}

#[test]
fn dynamic_filter_refuses_non_finite_input_and_keeps_its_state() {
    use nalgebra::{DMatrix, DVector};
    use registration_estimators::DynKalmanFilter;
    let mut f = DynKalmanFilter::new(DVector::zeros(2), DMatrix::identity(2, 2)).unwrap();
    let h = [1.0, 0.0, 0.0, 1.0];
    let r = [1.0, 0.0, 0.0, 1.0];
    f.update(&[1.0, 2.0], &h, &r).unwrap();
    let before = f.clone();
    for (z, h, r, what) in [
        ([f64::NAN, 0.0], h, r, "z"),
        ([0.0, 0.0], [1.0, f64::INFINITY, 0.0, 1.0], r, "H"),
        ([0.0, 0.0], h, [f64::NAN, 0.0, 0.0, 1.0], "R"),
    ] {
        match f.update(&z, &h, &r) {
            Err(FilterError::NonFiniteInput { what: w, update: 1 }) => assert_eq!(w, what),
            other => panic!("{what}: {other:?}"),
        }
        assert_eq!(f, before);
    }
    // A singular innovation covariance.
    assert!(matches!(
        f.update(&[0.0], &[0.0, 0.0], &[0.0]),
        Err(FilterError::NotPositiveDefinite {
            which: "innovation",
            ..
        })
    ));
    assert_eq!(f.state(), before.state());
}

/// The first-order blocks the way `FirstOrder` and nalgebra form them (`T·A`, `T·M`, `T·X`,
/// `(TC)Σ(TC)ᵀ`), against which the linearisation over `Real` is checked bit for bit.
fn nalgebra_block(o: &registration_estimators::RadarObservation<'_>) -> [Vec<u64>; 3] {
    use registration_sensor::FirstOrder;
    let t = o.site.enu_to_ecef_rotation();
    let f = FirstOrder::at(&o.measurement);
    let b = registration_sensor::FirstOrderEcef {
        tx: t * f.x,
        ta: t * f.a,
        tc: t * f.c,
        d: t * f.m,
    };
    let mut g = nalgebra::SMatrix::<f64, 3, 7>::zeros();
    g.fixed_view_mut::<3, 4>(0, 0).copy_from(&b.ta);
    g.fixed_view_mut::<3, 3>(0, 4).copy_from(&b.d);
    let mut scaled = b.tc;
    let n = o.noise;
    for (j, s) in [n.range_m(), n.azimuth_rad(), n.elevation_rad()]
        .iter()
        .enumerate()
    {
        scaled.column_mut(j).scale_mut(*s);
    }
    let sigma = scaled * scaled.transpose();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    [
        bits(b.tx.as_slice()),
        bits(g.as_slice()),
        bits(sigma.as_slice()),
    ]
}

#[test]
fn measured_blocks_are_nalgebras_first_order_blocks_bit_for_bit() {
    let (o, a) = paper_biases();
    for seed in 0..4 {
        let scene = random_scene(seed, 30, o, a, noise());
        scene.epochs(&scene.plots(Some(seed + 7)), |e| {
            let obs = Observation::linearise(e, &Linearisation::Measured, &[]).unwrap();
            for (b, s) in obs.blocks.iter().zip(e.sightings) {
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                let got = [
                    bits(b.offset.as_slice()),
                    bits(b.g.as_slice()),
                    bits(b.sigma.as_slice()),
                ];
                assert_eq!(got, nalgebra_block(&s.observation), "seed {seed}");
            }
        });
    }
}

#[test]
// Steps and lanes index several tables at once.
#[allow(clippy::needless_range_loop)]
fn epochs_linearised_in_lanes_update_the_lane_filters_as_observations_do() {
    use registration_estimators::lanes::{BiasFilterLanes, LANES, PairLanes};
    let (o, a) = paper_biases();
    // One scene per lane; lane 2 has no epoch at every third step.
    let scenes: Vec<_> = (0..LANES as u64)
        .map(|l| random_scene(40 + l, 25, o, a, noise()))
        .collect();
    let plots: Vec<_> = scenes
        .iter()
        .enumerate()
        .map(|(l, s)| s.plots(Some(l as u64)))
        .collect();
    for model in [BiasModel::aam(), BiasModel::obem()] {
        let prior = PriorSigmas::default();
        let mut by_pair = BiasFilterLanes::new(&model, &prior, 2).unwrap().unwrap();
        let mut by_obs = by_pair.clone();
        let mut pairs = PairLanes::new();
        for k in 0..25 {
            pairs.clear();
            let sites: Vec<_> = scenes.iter().map(|s| s.sites_at(k)).collect();
            let sightings: Vec<Vec<_>> = (0..LANES)
                .map(|l| {
                    (0..2)
                        .map(|i| registration_estimators::Sighting {
                            radar: i,
                            observation: registration_estimators::RadarObservation {
                                measurement: plots[l][k][i],
                                site: &sites[l][i],
                                noise: scenes[l].radars[i].noise,
                            },
                        })
                        .collect()
                })
                .collect();
            let mut obs = Vec::new();
            for (l, s) in sightings.iter().enumerate() {
                let e = Epoch {
                    track: 0,
                    time_s: k as f64,
                    sightings: s,
                };
                obs.push(if l == 2 && k % 3 == 0 {
                    None
                } else {
                    pairs.set(l, s).unwrap();
                    Some(Observation::linearise(&e, &Linearisation::Measured, &[]).unwrap())
                });
            }
            let pair = pairs.linearise().unwrap();
            assert_eq!(pair.active, [true, true, k % 3 != 0, true]);
            // The blocks in lanes are the observation's, lane for lane.
            for (l, ob) in obs.iter().enumerate() {
                let Some(ob) = ob else { continue };
                for (b, lb) in ob.blocks.iter().zip(&pair.blocks) {
                    for i in 0..3 {
                        assert_eq!(b.offset[i].to_bits(), lb.offset[i].0[l].to_bits());
                        assert_eq!(b.site[i].to_bits(), lb.site[i].0[l].to_bits());
                        for c in 0..7 {
                            assert_eq!(b.g[(i, c)].to_bits(), lb.g[c][i].0[l].to_bits());
                        }
                        for c in 0..3 {
                            assert_eq!(b.sigma[(i, c)].to_bits(), lb.sigma[c][i].0[l].to_bits());
                        }
                    }
                }
            }
            let refs: [Option<&Observation>; LANES] = std::array::from_fn(|l| obs[l].as_ref());
            assert_eq!(by_pair.update_pair(pair), by_obs.update_observations(refs));
            for l in 0..LANES {
                let (mut x, mut y) = (Vec::new(), Vec::new());
                by_pair.state_into(l, &mut x);
                by_obs.state_into(l, &mut y);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&x), bits(&y), "step {k}, lane {l}");
            }
            let t = vec![0.001; model.len()];
            let (n1, n2) = (by_pair.nees(&t), by_obs.nees(&t));
            assert_eq!(n1.map(f64::to_bits), n2.map(f64::to_bits));
        }
        // Anything but one pair of known radars is refused, for its lane.
        pairs.clear();
        let sites = scenes[0].sites_at(0);
        let s = |radar: usize, i: usize| registration_estimators::Sighting {
            radar,
            observation: registration_estimators::RadarObservation {
                measurement: plots[0][0][i],
                site: &sites[i],
                noise: scenes[0].radars[i].noise,
            },
        };
        assert!(matches!(
            pairs.set(0, &[s(0, 0)]),
            Err(FilterError::InvalidObservation(_))
        ));
        assert!(matches!(
            pairs.set(0, &[s(0, 0), s(0, 1)]),
            Err(FilterError::InvalidObservation(_))
        ));
        assert!(matches!(
            pairs.set(0, &[s(0, 0), s(1, 1), s(2, 1)]),
            Err(FilterError::InvalidObservation(m)) if m.contains("two radars")
        ));
        pairs.set(0, &[s(0, 0), s(2, 1)]).unwrap();
        assert!(
            matches!(pairs.set(1, &[s(0, 0), s(1, 1)]), Err(FilterError::InvalidObservation(m)) if m.contains("one pair"))
        );
        assert_eq!(pairs.active(), [true, false, false, false]);
        let done = by_pair.update_pair(pairs.linearise().unwrap());
        assert!(
            matches!(done[0], Err(FilterError::UnknownRadar { .. })),
            "{done:?}"
        );
        assert!(done[1..].iter().all(|d| d.is_ok()));
    }
}
