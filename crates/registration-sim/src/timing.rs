//! Recordings with real timing: every radar scans at its own times, misses plots and keeps its
//! own clock ([`record`]).
//!
//! # Timing (the `[ships.radar]` keys)
//!
//! Radar `i` scans at the true times `t_k = first_scan_s + k·period_s`, `k = 0, 1, …`, while
//! `t_k < scans × period_s` of the scenario (the recording's span); its defaults are the
//! scenario's `period_s` and 0 s. At each `t_k` it sees every target at its true position at
//! `t_k`, from its ship's true position at `t_k`; each plot is reported with probability
//! `detection_probability` (default 1) and carries the radar's clock, `t_k + clock_offset_s`
//! (the clock minus true time; default 0).
//!
//! # Motion between the scenario's scans
//!
//! Ships and targets move as in the study ([`crate::Study`]): constant velocity with
//! piecewise-constant white acceleration, one acceleration per axis and per interval
//! `[(j − 1)T, jT]` of the scenario's grid (`T` its `period_s`). That is a trajectory in
//! continuous time, so a position at any time inside an interval is exact:
//! `p(t) = p_{j−1} + v_{j−1}τ + aτ²/2`, `τ = t − (j − 1)T`. The grid goes on past the last scan
//! as far as a plot or a navigation fix needs; before 0 s (navigation for a negative clock
//! offset) a ship moves at its initial velocity, with no noise.
//!
//! # Random streams
//!
//! Motion and measurement noise come from the study's generator (PCG-64, state = the seed,
//! stream = the run index), in time order: at grid time `jT` every ship's then every target's
//! acceleration of the interval ending there, then the plots of the times in
//! `((j − 1)T, jT]`, time by time, at one time target by target and radar by radar, three
//! normals per plot (drawn also for plots not reported). Whether a plot is reported comes from a
//! second generator (stream `2⁶⁴ + run`): one uniform `u` per plot, in the same order, reported
//! when `u < detection_probability`; so a detection probability changes which plots are
//! reported and nothing else, and a lower one keeps a subset of a higher one's plots. With
//! every radar at the defaults the draws, and therefore the plots and the navigation, are those
//! of [`crate::Study::recording`] bit for bit. A run does not depend on other runs nor on the
//! thread count.
//!
//! # Navigation
//!
//! Each ship's fixes are in true time on the scenario's grid (every `period_s`), from 0 s (or
//! the grid time before the earliest plot time of the radar's clock, when that is negative) to
//! the grid time at or after the last scan, the last plot's true time and the last plot's
//! recorded time, so that every plot time of either clock is inside its ship's navigation.

use crate::engine::Mover;
use crate::{Scenario, SimError};
use nalgebra::{Matrix3, Vector3};
use rand::RngExt as _;
use rand_pcg::Pcg64;
use registration_frames::{EnuFrame, Geodetic};
use registration_sensor::{Measurement, SensorError};

/// One reported plot of a recording.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plot {
    /// The plot's time in its radar's clock: true time plus `clock_offset_s`, seconds.
    pub time_s: f64,
    /// True time, seconds.
    pub true_time_s: f64,
    /// The radar's scan index `k` (true time `first_scan_s + k·period_s`).
    pub scan: usize,
    /// The target (track id = its index in `[target]` then `[[targets]]`).
    pub track: usize,
    /// Range, azimuth and elevation as the biased radar reports them.
    pub measurement: Measurement,
    /// The radar's ship at the true time.
    pub site: Geodetic,
    /// The target's true position in the radar's ENU frame at the true time, metres.
    pub target_enu_m: Vector3<f64>,
}

/// One navigation fix of a ship, at a true time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// True time, seconds.
    pub time_s: f64,
    /// The ship's geodetic position.
    pub position: Geodetic,
}

/// One run of a scenario with every radar's timing ([`record`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Per radar, its reported plots in time order (at one time, by track).
    pub plots: Vec<Vec<Plot>>,
    /// Per ship, its navigation on the scenario's grid (see the module docs).
    pub navigation: Vec<Vec<Fix>>,
    /// Per radar, the plots not reported because of `detection_probability`.
    pub missed: Vec<usize>,
    /// Per radar, the plots not reported because the biased elevation would pass the zenith.
    pub beyond_zenith: Vec<usize>,
}

/// A plot the radar will try to make: its true time, radar and scan index.
#[derive(Debug, Clone, Copy)]
struct Due {
    time_s: f64,
    radar: usize,
    scan: usize,
}

/// Simulates run `run` of `scenario` with every radar's timing (module docs). Fails on a
/// scenario that [`Scenario::validate`] refuses, or when a position cannot be converted.
pub fn record(scenario: &Scenario, run: usize) -> Result<Recording, SimError> {
    scenario.validate()?;
    let sc = scenario;
    let sensors = crate::Sensors::of(sc)?;
    let timings = sc.timings();
    let (n, period) = (timings.len(), sc.period_s);
    let span = sc.span_s();
    let mut due = Vec::new();
    for (radar, t) in timings.iter().enumerate() {
        for scan in 0.. {
            let time_s = t.first_scan_s + scan as f64 * t.period_s;
            if time_s >= span {
                break;
            }
            due.push(Due {
                time_s,
                radar,
                scan,
            });
        }
    }
    due.sort_by(|a, b| a.time_s.total_cmp(&b.time_s).then(a.radar.cmp(&b.radar)));
    // The grid: from the last scan (the study's) on, as far as any plot time needs.
    let recorded = |d: &Due| d.time_s + timings[d.radar].clock_offset_s;
    let latest = due
        .iter()
        .map(|d| d.time_s.max(recorded(d)))
        .fold(0.0, f64::max);
    let mut last_grid = sc.scans - 1;
    while (last_grid as f64 * period) < latest {
        last_grid += 1;
    }
    let earliest = due.iter().map(recorded).fold(0.0, f64::min);
    let mut first_grid: i64 = 0;
    while (first_grid as f64 * period) > earliest {
        first_grid -= 1;
    }

    let mut rng = Pcg64::new(sc.seed as u128, run as u128);
    let mut detect = Pcg64::new(sc.seed as u128, (1u128 << 64) | run as u128);
    let mover = |p, v, s| Mover::new(p, v, s);
    let mut ships: Vec<Mover> = sc
        .ships
        .iter()
        .map(|s| mover(s.position_m, s.velocity_mps, s.process_noise_mps2))
        .collect();
    let mut targets: Vec<Mover> = sc
        .all_targets()
        .iter()
        .map(|t| mover(t.position_m, t.velocity_mps, t.process_noise_mps2))
        .collect();
    let rotations: Vec<Matrix3<f64>> = sensors
        .radars
        .iter()
        .map(|r| r.attitude.platform_to_enu())
        .collect();
    let mut out = Recording {
        plots: vec![Vec::new(); n],
        navigation: vec![Vec::new(); n],
        missed: vec![0; n],
        beyond_zenith: vec![0; n],
    };
    let geodetic = |ship: usize, p: Vector3<f64>, scan: usize| {
        sensors.ship_frames[ship]
            .point(p)
            .to_geodetic()
            .map_err(|source| SimError::Frame { run, scan, source })
    };
    // Navigation before 0 s: the initial velocity, no noise.
    for j in first_grid..0 {
        let time_s = j as f64 * period;
        for (i, s) in ships.iter().enumerate() {
            let position = geodetic(i, s.p + s.v * time_s, 0)?;
            out.navigation[i].push(Fix { time_s, position });
        }
    }
    let mut next = 0;
    let (mut ship_acc, mut target_acc) = (Vec::new(), Vec::new());
    for j in 0..=last_grid {
        let grid_s = j as f64 * period;
        // The interval ending at this grid time: its start and its accelerations.
        let (ships_before, targets_before) = (ships.clone(), targets.clone());
        if j > 0 {
            ship_acc = ships.iter().map(|s| s.acceleration(&mut rng)).collect();
            for (s, a) in ships.iter_mut().zip(&ship_acc) {
                s.advance(period, *a);
            }
            target_acc = targets.iter().map(|t| t.acceleration(&mut rng)).collect();
            for (t, a) in targets.iter_mut().zip(&target_acc) {
                t.advance(period, *a);
            }
        }
        for (i, s) in ships.iter().enumerate() {
            let position = geodetic(i, s.p, j)?;
            out.navigation[i].push(Fix {
                time_s: grid_s,
                position,
            });
        }
        // The plots of the times in ((j − 1)T, jT], one time after the other.
        while next < due.len() && due[next].time_s <= grid_s {
            let time_s = due[next].time_s;
            let end = next + due[next..].partition_point(|d| d.time_s == time_s);
            let at_grid = time_s == grid_s;
            let tau = time_s - (j as f64 - 1.0) * period;
            let position = |now: &Mover, before: &Mover, a: &Vector3<f64>| {
                if at_grid {
                    now.p
                } else {
                    before.position_after(tau, *a)
                }
            };
            let mut sites = Vec::with_capacity(end - next);
            for d in &due[next..end] {
                let i = d.radar;
                let site = geodetic(
                    i,
                    position(
                        &ships[i],
                        &ships_before[i],
                        ship_acc.get(i).unwrap_or(&Vector3::zeros()),
                    ),
                    d.scan,
                )?;
                sites.push((site, EnuFrame::at(site)));
            }
            for (track, target) in targets.iter().enumerate() {
                let p = position(
                    target,
                    &targets_before[track],
                    target_acc.get(track).unwrap_or(&Vector3::zeros()),
                );
                let ecef = sensors.centre.point(p).to_ecef();
                for (d, (site, frame)) in due[next..end].iter().zip(&sites) {
                    let i = d.radar;
                    let x = frame.point_from_ecef(&ecef).xyz();
                    // Noise is drawn for every plot, reported or not.
                    let measured = sensors.radars[i].measure_rotated(&rotations[i], &x, &mut rng);
                    let seen = detect.random::<f64>() < timings[i].detection_probability;
                    let measurement = match measured {
                        Ok(m) => m,
                        Err(SensorError::ElevationOutOfRange { .. }) => {
                            out.beyond_zenith[i] += 1;
                            continue;
                        }
                        Err(source) => {
                            return Err(SimError::Sensor {
                                run,
                                scan: d.scan,
                                source,
                            });
                        }
                    };
                    if !seen {
                        out.missed[i] += 1;
                        continue;
                    }
                    out.plots[i].push(Plot {
                        time_s: time_s + timings[i].clock_offset_s,
                        true_time_s: time_s,
                        scan: d.scan,
                        track,
                        measurement,
                        site: *site,
                        target_enu_m: x,
                    });
                }
            }
            next = end;
        }
    }
    Ok(out)
}
