//! Shared by the integration tests: scenarios and a bias filter driven on a recording.

// Each test crate uses only some of these.
#![allow(dead_code)]

use registration_estimators::{
    BiasFilter, BiasModel, Epoch, EpochSource, Estimator, FilterError, Linearisation,
    RecursiveEstimator,
};
use registration_frames::Ecef;
use registration_sim::{ScanRecord, Scenario, Study};

/// A scenario of `scenarios/`.
pub fn scenario(file: &str) -> Scenario {
    let path = format!("{}/../../scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
    Scenario::load(std::path::Path::new(&path)).unwrap()
}

/// `scenarios/paper-2013.toml`.
pub fn paper() -> Scenario {
    scenario("paper-2013.toml")
}

/// A bias filter on `model`, linearised as `lin`, updated with every epoch of `records` (one
/// per target and scan, with the radars that reported it; as the engine does).
pub fn filter_on(
    study: &Study,
    records: &[ScanRecord],
    model: &BiasModel,
    lin: Linearisation,
) -> BiasFilter {
    let radars = study.radars();
    let sc = study.scenario();
    let mut f = BiasFilter::new(model, &sc.estimator.prior(), lin, radars.len()).unwrap();
    epochs_of(study, records, |epoch, _| {
        f.update(epoch).unwrap();
    });
    f
}

/// The two-pass estimate: pass 1 relinearised at the running estimate, pass 2 linearised at
/// pass 1's final estimate.
pub fn two_pass(study: &Study, records: &[ScanRecord], model: &BiasModel) -> BiasFilter {
    let first = filter_on(study, records, model, Linearisation::Iterated);
    let at = first.current_biases().unwrap();
    filter_on(study, records, model, Linearisation::At(at))
}

/// Per component, (estimate − truth)/σ of a filter's final estimate.
pub fn z_scores(study: &Study, f: &BiasFilter) -> Vec<f64> {
    let truth = f.model().true_state(study.truth());
    let p = f.covariance();
    f.state()
        .iter()
        .zip(&truth)
        .enumerate()
        .map(|(i, (x, t))| (x - t) / p[(i, i)].sqrt())
        .collect()
}

/// Runs `visit` with every epoch of a recording and the target's true position.
pub fn epochs_of(study: &Study, records: &[ScanRecord], mut visit: impl FnMut(&Epoch<'_>, &Ecef)) {
    let sc = study.scenario();
    for rec in records {
        let sites = rec.sites();
        for track in 0..rec.measurements.len() {
            let sightings = rec.sightings(track, &sites, study.radars());
            if sightings.len() < 2 {
                continue;
            }
            let epoch = Epoch {
                track: track as u32,
                time_s: rec.scan as f64 * sc.period_s,
                sightings: &sightings,
            };
            visit(
                &epoch,
                &sites[0].point(rec.target_enu_m[track][0]).to_ecef(),
            );
        }
    }
}

/// One run's recording as an epoch source.
pub struct Source<'a> {
    pub study: &'a Study,
    pub records: Vec<ScanRecord>,
}

impl EpochSource for Source<'_> {
    type Error = FilterError;
    fn replay(
        &mut self,
        visit: &mut dyn FnMut(&Epoch<'_>) -> Result<(), FilterError>,
    ) -> Result<(), FilterError> {
        let mut out = Ok(());
        epochs_of(self.study, &self.records, |e, _| {
            if out.is_ok() {
                out = visit(e);
            }
        });
        out
    }
}

/// Runs `f` on a rayon pool of `threads` threads.
pub fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}
