//! `radar-registration`: estimate two or more radars' biases from recorded plots and navigation.
//! Run `radar-registration --help`.

use clap::{Parser, Subcommand};
mod ui;

use registration_app::error::Error;
use registration_app::{estimate, init, observe, simulate};
use std::path::PathBuf;
use std::process::ExitCode;

const MAIN_HELP: &str = "\
Example session:
  radar-registration init --plots r1.csv --plots r2.csv --navigation ship1.nmea --navigation site:40.0,116.0,10
  radar-registration simulate --scenario scenarios/paper-2013.toml --out rec
  radar-registration observability --config rec/estimate.toml
  radar-registration estimate --config rec/estimate.toml --out rec-result

Exit codes: 0 success, 2 bad input or usage (nothing written), 1 other failure, 3 a poor fit
with `estimate --strict` (outputs written), 130 interrupted (Ctrl-C; nothing written).";

const SIMULATE_HELP: &str = "\
Writes into DIR, per ship N: radarN_plots.csv (time_s,range_m,azimuth_deg,elevation_deg, and
track when the scenario has several targets; plots beyond the zenith are left out) and shipN_nav.csv
(time_s,lat_deg,lon_deg,height_m) at the scan times t = k·period_s; estimate.toml (a configuration
for `estimate`; [[radars]] for more than two ships) and truth.toml (the true biases, [radarN]). The output folder
is written atomically; a folder holding other files is refused.

Example:
  radar-registration simulate --scenario scenarios/paper-2013.toml --out rec --seed 7
  radar-registration estimate --config rec/estimate.toml --out rec-result";

const ESTIMATE_HELP: &str = "\
The configuration (TOML; unknown keys are refused; paths relative to it):

  model = \"obem\"              # \"obem\", \"aam\", \"merged\", or a list of component keys, e.g.
                              # [\"range_offset_1_m\", \"azimuth_minus_yaw_1_deg\", \"elevation_2_deg\"]
  pairing_tolerance_s = 0.5   # plots of one track this close in time form a pair (an epoch)
  timing = \"paired\"          # optional: \"paired\" (the pairs above, for radars that scan together;
                              # the default with pairing_tolerance_s) or \"own\" (every plot at its
                              # own time: the joint smoother, MAP over the biases and every track's
                              # trajectory; no pairing_tolerance_s, no gate, estimator \"map\"; the
                              # default without pairing_tolerance_s), with, for \"own\" only:
  target_process_noise = [1.0, 1.0, 0.1]  # the targets' white-noise acceleration, m²/s³ per
                              # axis east, north, up (default shown)
  clock_offsets = false       # true: estimate radars 2..'s clock offsets time_offset_N_s (their
                              # clock minus radar 1's; needs targets on different courses)
  prior_clock_offset_s = 5.0  # their prior 1σ (default shown)
  prior_range_m = 500.0       # prior 1σ, zero mean (optional; defaults shown)
  prior_range_gain = 0.02
  prior_angle_deg = 3.0
  estimator = \"map\"           # optional: \"map\" (default; maximum a posteriori on the exact model,
                              # consistent and at the Cramér–Rao bound on the paper's scenarios),
                              # \"ml\" (maximum likelihood: no prior; needs an observable model),
                              # \"ukf\", \"srukf\" (unscented filters on the exact model) or
                              # \"kalman\" (the paper's linear Kalman filter, one or two passes)
  linearisation = \"fused\"     # \"kalman\" only: \"fused\" (default), \"iterated\" (two passes
                              # relinearised on the exact model) or \"measured\" (the paper's)
  gate = 1e-4                 # optional: the outlier gate, the probability that a good pair is
                              # rejected (default 1e-4; 0 turns it off; at most 0.05)
  [radar1]
  plots = \"radar1_plots.csv\"  # time_s,range_m,azimuth_deg,elevation_deg (any column order)
  navigation = \"ship1_nav.csv\" # time_s,lat_deg,lon_deg,height_m; or, for a fixed radar:
                              # site = { lat_deg = 40.0, lon_deg = 116.0, height_m = 10.0 }
  sigma_range_m = 50.0        # measurement noise 1σ
  sigma_azimuth_deg = 0.5
  sigma_elevation_deg = 0.5
  # optional, for files as loggers write them:
  columns = { time = \"stamp\", range = \"rng\", track = \"tid\" }  # the headers of the quantities
  units = { time = \"iso8601\", range = \"km\", angles = \"rad\" }  # time: s, unix_s, iso8601;
                              # range: m, km, nmi; angles (azimuth, elevation): deg, rad
  filter = { quality = \"OK\" } # keep only rows whose column holds this value
  clock_offset_s = 1.7        # a known clock offset: the radar's clock minus true time
                              # (plots stamped 1.7 s late), subtracted from every plot time
  navigation_columns = { lat = \"latitude\" }  # the same for the navigation file
  navigation_units = { height = \"ft\" }       # (time, lat, lon, height: m, ft)
  navigation_filter = { fix = \"1\" }         # keep only the navigation rows holding this value
  [radar2]                    # the same keys

Headers with a unit suffix need no map: range_km, range_nmi, azimuth_rad, elevation_rad,
lat_rad, lon_rad, height_ft, track_id; time_unix_s (Unix seconds), time_utc or time_iso (ISO 8601
with a zone, e.g. 2026-12-15T08:30:00.25Z). A navigation file starting with `$` is an NMEA 0183
log: GGA fixes (quality 0 dropped) dated by RMC or ZDA, checksums checked, times in Unix seconds;
its height is ellipsoidal = altitude + geoid separation. Every height the tool reads is WGS-84
ellipsoidal, in CSV files too. Values that look like unit mistakes (a median range below 1 km,
ranges beyond the radio horizon, angles that look like radians, targets faster than 2000 m/s
beyond their plots' noise, ships faster than 100 m/s) are warned about.

Two or more radars can instead be [[radars]] entries with the same keys (and an optional name);
radar N is the N-th entry, named by the component keys (range_offset_3_m). A plot file may have a
`track` column (an integer per target): plots of different tracks are never paired.

A path may be `-` (standard input), a named pipe, or gzip-compressed (`.csv.gz`, found by its
content); each input is read once (pipes, standard input and gzip are copied into TMPDIR). The whole
recording is checked first; bad input is reported with file and line, exit code 2, and
nothing is written. Pairs must be near-simultaneous: the target's motion between the two plots of
a pair is not compensated. Writes into DIR (atomically): biases.toml (estimates, covariance, fit,
and [settings]: everything used, with the version), biases.json (the same, the covariance also in
the keys' units), history.csv (the estimates over the last pass), residuals.csv (per pair: NIS,
misfit at the estimate, rejected), rejected.csv, rectified_radarN.csv per radar (with a time_utc
column, ISO 8601, when the plots' times are UTC), estimates.svg,
estimates.png. Pairs whose plots do not fit the estimate (their misfit on the
exact model beyond the gate's chi-square quantile, after a robust scale) are left out and the
estimate made again without them; rejected.csv lists their plots (file, line, misfit). The fit is tested after the estimate: the mean NIS per
measurement of the whole recording and of its last fifth against their 99.9% chi-square bands;
outside, `warning:` lines on stderr name the likely causes, biases.toml says fit = \"poor\", and
--strict exits with 3.

With --compare, every candidate model (offsets, OBEM, merged, AAM) is also estimated and scored
(misfit on the exact model, BIC, evidence, fit, observability), a model is recommended with its
reason (lowest BIC among the observable models that fit; a caution when the data cannot rule out a
richer one), and the table is written as models.csv. With timing = \"own\" each model is estimated
without and with the clock offsets of radars 2.. (obem+clocks, ...) through the joint smoother,
whose misfit (the targets' trajectories eliminated) is scored.

Example:
  radar-registration estimate --config rec/estimate.toml --out rec-result";

const INIT_HELP: &str = "\
Looks at the first 2000 rows of each file and writes a commented configuration that `estimate`
reads as it is; prints what it inferred, with warnings on stderr.

Inferred: which column is the time (headers time_s, time_unix_s, time_utc, time_iso, or time,
timestamp, stamp, ... with an optional unit; else a column of ISO 8601 values) and its format
(ISO 8601 with a zone, Unix seconds for numbers from 1e8 to 1e10, else seconds of the file's own
epoch); range (unit from the header's suffix, range_km or `Range (km)`; without one, km when the
median would be under 1 km in metres); azimuth and elevation (deg or rad from the suffix, else
radians when every azimuth is within 2π and every elevation within π/2); a track id column (track,
track_id, id, tid, target, ...; integers); columns that look like a quality flag (quality, flag,
status, ... or a few distinct words), reported with the values seen and written as a commented-out
filter, since which value marks the good rows is not guessed; a navigation file as an NMEA 0183
log (lines starting with `$`, checksums checked; height = GGA altitude + geoid separation,
ellipsoidal) or a table (lat, lon, height). Not inferred: the noise sigmas (placeholders 50 m,
0.5 deg, 0.5 deg are written, with a warning: set them from the radars' specifications), clock
offsets (give --clock-offset-s), which flag value is good, km against nautical miles without a
suffix. Timing: radars whose plots are a median more than a tenth of the pairing tolerance from
radar 1's nearest plot time (the rows looked at, --clock-offset-s applied) do not scan together;
then timing = \"own\" is written (every plot at its own time) instead of pairing_tolerance_s.
The recording is then checked as `estimate` checks it; its unit warnings are printed.

Bad input (a file missing or unreadable, no header, a column that cannot be identified, counts of
--plots and --navigation that differ, a bad site:) exits with 2 and writes nothing. The file is
written through a temporary and renamed; an existing --out is replaced only with --force.

Example:
  radar-registration init --plots r1.csv --plots r2.csv --navigation ship1.nmea --navigation ship2.nmea --clock-offset-s 0 --clock-offset-s 1.7 --out estimate.toml
  radar-registration estimate --config estimate.toml --out result --compare";

const OBSERVABILITY_HELP: &str = "\
Prints the Fisher-information Gramian report of the configured model over the recording's pairs:
rank, condition number, eigenvalues, the combinations of biases the data cannot separate (null
directions, by name), the weakest observable directions, and each component's expected 1σ.

Example:
  radar-registration observability --config rec/estimate.toml";

/// Estimate the range, azimuth, elevation and platform attitude biases of two or more radars that
/// watch the same targets (Wang et al. 2013), from their recorded plots and navigation.
#[derive(Parser)]
#[command(name = "radar-registration", version, after_help = MAIN_HELP)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one run of a scenario and write it as a recording, with its true biases.
    #[command(after_help = SIMULATE_HELP)]
    Simulate {
        /// Scenario file (TOML), e.g. scenarios/paper-2013.toml.
        #[arg(long, value_name = "FILE")]
        scenario: PathBuf,
        /// Output folder (must not hold other files).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Seed of the noise (default: the scenario's). Run index 0.
        #[arg(long, value_name = "S")]
        seed: Option<u64>,
        /// Model written into the generated estimate.toml.
        #[arg(long, value_name = "NAME", default_value = registration_app::config::DEFAULT_MODEL,
              value_parser = ["obem", "aam", "merged"])]
        model: String,
    },
    /// Write a commented configuration for `estimate` inferred from the radars' files.
    #[command(after_help = INIT_HELP)]
    Init {
        /// A radar's plot file (CSV); one per radar, radar 1 first.
        #[arg(long = "plots", value_name = "FILE", required = true)]
        plots: Vec<PathBuf>,
        /// A radar's navigation (CSV or NMEA 0183 log), or `site:LAT,LON,H` for a fixed radar
        /// (degrees, degrees, ellipsoidal metres); one per --plots, in the same order.
        #[arg(
            long = "navigation",
            value_name = "FILE|site:LAT,LON,H",
            required = true
        )]
        navigation: Vec<String>,
        /// A known clock offset per radar, seconds: its clock minus true time (plots stamped
        /// late: positive), subtracted from its plot times (one per --plots).
        #[arg(
            long = "clock-offset-s",
            value_name = "S",
            allow_negative_numbers = true
        )]
        clock_offset_s: Vec<f64>,
        /// The configuration file to write.
        #[arg(long, value_name = "FILE", default_value = "estimate.toml")]
        out: PathBuf,
        /// Replace --out if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Estimate the biases from a recording: biases.toml, rectified plots, figure.
    #[command(after_help = ESTIMATE_HELP)]
    Estimate {
        /// Configuration file (TOML) naming the recording.
        #[arg(long, value_name = "FILE")]
        config: PathBuf,
        /// Output folder (written atomically; must not hold other files).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Exit with code 3 (after writing the outputs) when the data do not fit the model.
        #[arg(long)]
        strict: bool,
        /// Also estimate every candidate model (offsets, OBEM, merged, AAM) and recommend one:
        /// a table on stdout and models.csv.
        #[arg(long)]
        compare: bool,
    },
    /// Report which combinations of biases the recording can and cannot separate.
    #[command(after_help = OBSERVABILITY_HELP)]
    Observability {
        /// Configuration file (TOML) naming the recording.
        #[arg(long, value_name = "FILE")]
        config: PathBuf,
    },
}

/// Prints to stdout; a closed pipe (`| head`) is not an error.
fn out_text(text: &str) {
    use std::io::Write;
    let _ = std::io::stdout().write_all(text.as_bytes());
}

fn run(cli: Cli) -> Result<ExitCode, Error> {
    let ui = ui::Terminal::detect();
    match cli.command {
        Command::Simulate {
            scenario,
            out,
            seed,
            model,
        } => {
            let s = simulate::run(&scenario, &out, seed, &model, &ui)?;
            eprintln!(
                "simulated {} (seed {}): {} scans; wrote {}",
                s.scenario.name,
                s.scenario.seed,
                s.scans,
                out.display()
            );
        }
        Command::Init {
            plots,
            navigation,
            clock_offset_s,
            out,
            force,
        } => {
            let args = init::InitArgs {
                plots,
                navigation,
                clock_offsets_s: clock_offset_s,
                out: out.clone(),
                force,
            };
            let done = init::run(&args, &ui)?;
            out_text(&done.summary);
            eprintln!("wrote {}", out.display());
        }
        Command::Estimate {
            config,
            out,
            strict,
            compare,
        } => {
            let (o, comparison) = estimate::run(&config, &out, &ui, compare)?;
            out_text(&registration_app::results::summary(&o));
            if let Some(c) = &comparison {
                out_text(&registration_app::compare::text(c));
            }
            for cause in o.fit.causes() {
                eprintln!("warning: the data do not fit the model: {cause}");
            }
            eprintln!("wrote {}", out.display());
            if strict && !o.fit.good() {
                return Ok(ExitCode::from(registration_app::error::EXIT_POOR_FIT));
            }
        }
        Command::Observability { config } => {
            let (cfg, o) = observe::run(&config, &ui)?;
            out_text(&observe::text(&cfg, &o));
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Ctrl-C and SIGTERM: nothing half-written is left behind, exit status 130.
    let _ = ctrlc::set_handler(|| {
        registration_app::output::abandon_staged(|| {
            eprintln!("interrupted; nothing written");
            std::process::exit(130);
        })
    });
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            // Paths and values come from the user: no control characters reach the terminal.
            eprintln!(
                "error: {}",
                registration_recording::printable(&e.to_string())
            );
            ExitCode::from(e.exit_code())
        }
    }
}
