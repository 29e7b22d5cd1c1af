//! One registration update: build `Z`, `H`, `R` from two measurements, then the filter update;
//! and whole 200-epoch runs of the unscented filters.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use registration_estimators::lanes::BiasFilterLanes;
use registration_estimators::{
    BiasFilter, BiasModel, Epoch, Linearisation, Observation, PairBlocks, PriorSigmas,
    RadarObservation, RecursiveEstimator, RegistrationFilter, Sighting, UnscentedFilter,
    UnscentedForm, UnscentedOptions,
};
use registration_frames::{EnuFrame, Geodetic};
use registration_sensor::{AttitudeBiases, Measurement, MeasurementNoise, OffsetBiases, Radar};
use std::hint::black_box;

fn inputs() -> (Vec<[Measurement; 2]>, [EnuFrame; 2], MeasurementNoise) {
    track(64)
}

/// The paper-like geometry: its two sites, its biases and noise, a target crossing in `scans`
/// plots.
fn track(scans: usize) -> (Vec<[Measurement; 2]>, [EnuFrame; 2], MeasurementNoise) {
    let sites = [
        EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0).unwrap()),
        EnuFrame::at(Geodetic::from_degrees(40.75, 115.34, 10.0).unwrap()),
    ];
    let noise = MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap();
    let radar = Radar {
        offset: OffsetBiases::from_degrees(300.0, 0.01, 2.0, 2.0).unwrap(),
        attitude: AttitudeBiases::from_degrees(2.0, 1.0, 1.0).unwrap(),
        noise,
    };
    let pairs = (0..scans)
        .map(|k| {
            let p = sites[0].point(Vector3::new(
                60e3 - 850.0 * k as f64,
                30e3 + 150.0 * k as f64,
                5e3 + 5.0 * k as f64,
            ));
            [0, 1].map(|i| radar.measure_exact(&p.in_frame(&sites[i]).xyz()).unwrap())
        })
        .collect();
    (pairs, sites, noise)
}

/// `f` of the epoch of the two radars' plots `m`.
fn with_epoch<R>(
    m: &[Measurement; 2],
    sites: &[EnuFrame; 2],
    noise: MeasurementNoise,
    f: impl FnOnce(&Epoch<'_>) -> R,
) -> R {
    let sightings = [0, 1].map(|i| Sighting {
        radar: i,
        observation: RadarObservation {
            measurement: m[i],
            site: &sites[i],
            noise,
        },
    });
    f(&Epoch {
        track: 0,
        time_s: 0.0,
        sightings: &sightings,
    })
}

fn blocks(m: &[Measurement; 2], sites: &[EnuFrame; 2], noise: MeasurementNoise) -> PairBlocks {
    let o = [0, 1].map(|i| RadarObservation {
        measurement: m[i],
        site: &sites[i],
        noise,
    });
    PairBlocks::new(&o[0], &o[1])
}

fn bench_model<const N: usize>(c: &mut Criterion, model: BiasModel) {
    let (pairs, sites, noise) = inputs();
    let mut f = RegistrationFilter::<N>::new(&model, &PriorSigmas::default()).unwrap();
    let mut k = 0usize;
    c.bench_function(&format!("update_{}", model.name()), |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let blocks = blocks(black_box(&pairs[k]), &sites, noise);
            black_box(f.update(&blocks).unwrap())
        })
    });
}

/// `BiasFilter` on the same data, from the radars' plots: linearising the epoch (`Observation`),
/// building `Z`, `H`, `R` and the update, as the study does; on the fixed-size path (the
/// default for these sizes) or on the run-time sized arithmetic.
fn bench_dynamic(c: &mut Criterion, model: BiasModel, run_time_sized: bool) {
    let (pairs, sites, noise) = inputs();
    let mut f =
        BiasFilter::new(&model, &PriorSigmas::default(), Linearisation::Measured, 2).unwrap();
    if run_time_sized {
        f = f.run_time_sized();
    }
    let mut k = 0usize;
    let kind = if run_time_sized {
        "run_time_sized"
    } else {
        "epoch"
    };
    c.bench_function(&format!("update_{kind}_{}", model.name()), |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let m = black_box(&pairs[k]);
            black_box(with_epoch(m, &sites, noise, |e| f.update(e).unwrap()))
        })
    });
}

fn blocks_only(c: &mut Criterion) {
    let (pairs, sites, noise) = inputs();
    let mut k = 0usize;
    c.bench_function("pair_blocks", |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            black_box(blocks(black_box(&pairs[k]), &sites, noise))
        })
    });
}

/// One 200-epoch run of an unscented filter, from the prior, epochs built from the plots.
fn bench_unscented(c: &mut Criterion) {
    let (pairs, sites, noise) = track(200);
    let mut group = c.benchmark_group("unscented");
    let form = |form| UnscentedOptions {
        form,
        ..UnscentedOptions::default()
    };
    let filters = [
        ("ukf-merged", BiasModel::merged(), form(UnscentedForm::Ukf)),
        (
            "srukf-merged",
            BiasModel::merged(),
            form(UnscentedForm::SquareRoot),
        ),
        ("abcm-srukf", BiasModel::aam(), UnscentedOptions::abcm()),
    ];
    for (name, model, options) in filters {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut f =
                    UnscentedFilter::new(&model, &PriorSigmas::default(), options, 2).unwrap();
                for m in black_box(&pairs) {
                    with_epoch(m, &sites, noise, |e| f.update(e).unwrap());
                }
                black_box(f)
            })
        });
    }
    group.finish();
}

/// [`BiasFilterLanes`]: one update of four runs' filters in SIMD lanes from already linearised
/// observations (as the study does; divide by four for a run's update).
fn bench_lanes(c: &mut Criterion, model: BiasModel) {
    let (pairs, sites, noise) = inputs();
    let obs: Vec<Observation> = pairs
        .iter()
        .map(|m| {
            with_epoch(m, &sites, noise, |e| {
                Observation::linearise(e, &Linearisation::Measured, &[]).unwrap()
            })
        })
        .collect();
    let mut f = BiasFilterLanes::new(&model, &PriorSigmas::default(), 2)
        .unwrap()
        .unwrap();
    let mut k = 0usize;
    c.bench_function(&format!("update_lanes_4_runs_{}", model.name()), |b| {
        b.iter(|| {
            k = (k + 4) & 63;
            let o = std::array::from_fn(|l| Some(&obs[k + l]));
            black_box(f.update_observations(black_box(o)))
        })
    });
}

fn updates(c: &mut Criterion) {
    blocks_only(c);
    bench_model::<8>(c, BiasModel::obem());
    bench_model::<12>(c, BiasModel::merged());
    bench_model::<14>(c, BiasModel::aam());
    bench_lanes(c, BiasModel::obem());
    bench_lanes(c, BiasModel::aam());
    for run_time_sized in [false, true] {
        bench_dynamic(c, BiasModel::obem(), run_time_sized);
        bench_dynamic(c, BiasModel::aam(), run_time_sized);
    }
}

criterion_group!(benches, updates, bench_unscented);
criterion_main!(benches);
