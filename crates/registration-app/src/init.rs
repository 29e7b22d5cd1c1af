//! `init`: a commented configuration for `estimate` from a look at each radar's plot and
//! navigation files. What a column means is inferred by `registration_recording::csvio::infer`;
//! this module writes what it found as the configuration's keys and comments, checks that
//! `estimate` reads the recording with it (its validation pass), and writes it atomically.

use crate::config::{
    Config, DEFAULT_MODEL, DEFAULT_PRIOR_ANGLE_DEG, DEFAULT_PRIOR_RANGE_GAIN, DEFAULT_PRIOR_RANGE_M,
};
use crate::error::{Error, InputError};
use crate::reporter::Reporter;
use crate::text::toml_float;
use registration_frames::Geodetic;
use registration_recording::csvio::infer::{self, InferredNavigation, SAMPLE_ROWS};
use registration_recording::csvio::open_source;
use registration_recording::{SIMULTANEOUS_SHARE, quoted};
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};
use text::{nmea_line, one_line, summary_table, table_keys, toml_path, toml_string};

mod text;

/// The noise 1σ written until the user sets the radar's own: range (m), azimuth and elevation
/// (degrees) — the values of the configuration's documentation and of the paper's radars.
pub const PLACEHOLDER_SIGMAS: (f64, f64, f64) = (50.0, 0.5, 0.5);

/// The prefix of a fixed site given instead of a navigation file.
pub const SITE_PREFIX: &str = "site:";

/// What `init` is asked to look at.
#[derive(Debug, Clone)]
pub struct InitArgs {
    /// Each radar's plot file, radar 1 first.
    pub plots: Vec<PathBuf>,
    /// Each radar's navigation file or `site:LAT,LON,H`, in the same order.
    pub navigation: Vec<String>,
    /// Known clock offsets per radar, seconds: each radar's clock minus true time (empty: none
    /// given).
    pub clock_offsets_s: Vec<f64>,
    /// The configuration to write.
    pub out: PathBuf,
    /// Whether an existing `out` may be replaced.
    pub force: bool,
}

/// Where a radar is, as given.
#[derive(Debug, Clone)]
enum Place {
    File {
        path: PathBuf,
    },
    Site {
        lat_deg: f64,
        lon_deg: f64,
        height_m: f64,
    },
}

/// What `init` did.
#[derive(Debug, Clone)]
pub struct Initialised {
    /// The configuration written.
    pub config: String,
    /// What was inferred, for stdout.
    pub summary: String,
}

/// Parses `site:LAT,LON,H` (degrees, degrees, ellipsoidal metres); `Ok(None)` for a file name.
pub fn parse_site(spec: &str) -> Result<Option<(f64, f64, f64)>, InputError> {
    let Some(rest) = spec.strip_prefix(SITE_PREFIX) else {
        return Ok(None);
    };
    let bad = |why: String| {
        InputError::file(
            "--navigation",
            format!(
                "`{}`: {why}; a fixed site is site:LAT,LON,H (latitude and longitude in degrees, \
                 WGS-84 ellipsoidal height in metres), e.g. site:40.0,116.0,10",
                quoted(spec)
            ),
        )
    };
    let parts: Vec<&str> = rest.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(bad(format!("{} numbers, not 3", parts.len())));
    }
    let mut v = [0.0; 3];
    for (k, p) in parts.iter().enumerate() {
        v[k] = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(format!("`{}` is not a finite number", quoted(p))))?;
    }
    Geodetic::from_degrees(v[0], v[1], v[2]).map_err(|e| bad(format!("not a site: {e}")))?;
    Ok(Some((v[0], v[1], v[2])))
}

/// `path` relative to the folder `base` (both existing), or absolute when they share no root.
fn relative_to(path: &Path, base: &Path) -> PathBuf {
    let (Ok(p), Ok(b)) = (path.canonicalize(), base.canonicalize()) else {
        return std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    };
    let pc: Vec<Component> = p.components().collect();
    let bc: Vec<Component> = b.components().collect();
    let common = pc.iter().zip(&bc).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return p;
    }
    let mut r = PathBuf::new();
    for _ in common..bc.len() {
        r.push("..");
    }
    for c in &pc[common..] {
        r.push(c);
    }
    r
}

/// Runs `init`: looks at the files, writes the configuration (atomically; an existing one only
/// with `force`), and says what it inferred. Warnings go to stderr through `ui`.
pub fn run(args: &InitArgs, ui: &dyn Reporter) -> Result<Initialised, Error> {
    let (out_name, dir) = checked_args(args)?;
    let looked = look(args)?;
    let (tolerance, tolerance_why) = tolerance_of(&looked.plots);
    let own = own_timing(args, &looked.plots, tolerance);
    let mut s = top_level_keys(own, tolerance, &tolerance_why);
    let mut summary = String::new();
    for i in 0..args.plots.len() {
        radar_table(&mut s, &mut summary, i, args, &dir, &looked)?;
    }
    for w in &looked.warnings {
        ui.warn(w);
    }
    ui.warn(&format!(
        "sigma_range_m, sigma_azimuth_deg, sigma_elevation_deg are placeholders ({} m, {}°, {}°): \
         set them in {out_name} from each radar's specification",
        PLACEHOLDER_SIGMAS.0, PLACEHOLDER_SIGMAS.1, PLACEHOLDER_SIGMAS.2
    ));
    match own {
        Some(d) => {
            let _ = writeln!(
                summary,
                "timing = \"own\": {}; every plot is used at its own time",
                mismatch_words(d)
            );
        }
        None => {
            let _ = writeln!(
                summary,
                "pairing_tolerance_s = {} ({tolerance_why})",
                toml_float(tolerance)
            );
        }
    }
    what_estimate_reads(
        &s,
        &out_name,
        &dir,
        own.is_some(),
        &looked,
        ui,
        &mut summary,
    )?;
    write_atomically(&args.out, &dir, &s, args.force)?;
    Ok(Initialised { config: s, summary })
}

/// The arguments checked before any file is opened: the name of `--out` in messages and the
/// folder the configuration's paths are relative to.
fn checked_args(args: &InitArgs) -> Result<(String, PathBuf), Error> {
    let n = args.plots.len();
    if n < 2 {
        return Err(InputError::file(
            "--plots",
            format!(
                "registration needs two or more radars; {n} --plots given (one --plots and one \
                 --navigation per radar, in order)"
            ),
        )
        .into());
    }
    if args.navigation.len() != n {
        return Err(InputError::file(
            "--navigation",
            format!(
                "{n} --plots but {} --navigation: give one --navigation (a file, or \
                 site:LAT,LON,H for a fixed radar) per --plots, in the same order",
                args.navigation.len()
            ),
        )
        .into());
    }
    if !(args.clock_offsets_s.is_empty() || args.clock_offsets_s.len() == n) {
        return Err(InputError::file(
            "--clock-offset-s",
            format!(
                "{n} --plots but {} --clock-offset-s: give none, or one per radar in order (0 for \
                 a radar whose clock is right)",
                args.clock_offsets_s.len()
            ),
        )
        .into());
    }
    if let Some(t) = args.clock_offsets_s.iter().find(|t| !t.is_finite()) {
        return Err(InputError::file(
            "--clock-offset-s",
            format!("a clock offset must be a finite number of seconds, got {t}"),
        )
        .into());
    }
    let out_name = args.out.display().to_string();
    if args.out.is_dir() {
        return Err(InputError::file(
            &out_name,
            "--out is a folder; give the configuration file to write, e.g. estimate.toml",
        )
        .into());
    }
    if args.out.exists() && !args.force {
        return Err(InputError::file(
            &out_name,
            "the file exists: give --force to replace it, or another --out",
        )
        .into());
    }
    let dir = match args.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(InputError::file(
            &out_name,
            format!("the folder {} of --out does not exist", dir.display()),
        )
        .into());
    }

    Ok((out_name, dir))
}

/// What `init` saw in the radars' files.
struct Looked {
    /// Each radar's plot file, inferred.
    plots: Vec<infer::InferredTable>,
    /// Where each radar is: a navigation file or a fixed site.
    places: Vec<Place>,
    /// Each navigation file, inferred (`None` for a fixed site).
    navs: Vec<Option<InferredNavigation>>,
    /// What the inference warns about, in order.
    warnings: Vec<String>,
}

/// Opens and infers every radar's plot and navigation files.
fn look(args: &InitArgs) -> Result<Looked, Error> {
    let n = args.plots.len();
    let open = |p: &Path| {
        let name = p.display().to_string();
        if p.as_os_str() == registration_recording::csvio::STDIN {
            return Err(InputError::file(
                "-",
                "init looks at files and names them in the configuration: give a file, not \
                 standard input",
            ));
        }
        open_source(p)
            .map(|(b, _)| (b, name.clone()))
            .map_err(|e| InputError::file(&name, format!("cannot open the file: {e}")))
    };
    let mut plots = Vec::with_capacity(n);
    let mut places = Vec::with_capacity(n);
    let mut navs: Vec<Option<InferredNavigation>> = Vec::with_capacity(n);
    let mut warnings = Vec::new();
    for i in 0..n {
        let (bytes, name) = open(&args.plots[i])?;
        let t = infer::infer_plots(bytes, &name)?;
        warnings.extend(t.warnings.iter().cloned());
        plots.push(t);
        match parse_site(&args.navigation[i])? {
            Some((lat_deg, lon_deg, height_m)) => {
                places.push(Place::Site {
                    lat_deg,
                    lon_deg,
                    height_m,
                });
                navs.push(None);
            }
            None => {
                let path = PathBuf::from(&args.navigation[i]);
                let (bytes, name) = open(&path)?;
                let nav = infer::infer_navigation(bytes, &name)?;
                if let InferredNavigation::Table(t) = &nav {
                    warnings.extend(t.warnings.iter().cloned());
                }
                if let Some(w) = infer::epoch_mismatch(&plots[i], &nav) {
                    warnings.push(w);
                }
                places.push(Place::File { path });
                navs.push(Some(nav));
            }
        }
    }
    Ok(Looked {
        plots,
        places,
        navs,
        warnings,
    })
}

/// The pairing tolerance and why: a quarter of the shortest median interval between a track's
/// plots.
fn tolerance_of(plots: &[infer::InferredTable]) -> (f64, String) {
    let intervals: Vec<f64> = plots.iter().filter_map(|p| p.median_interval_s).collect();
    match infer::pairing_tolerance_s(&intervals) {
        Some(t) => {
            let from = plots
                .iter()
                .filter_map(|p| p.median_interval_s.map(|i| (i, &p.file)))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .expect("an interval");
            (
                t,
                format!(
                    "a quarter of the shortest median interval between a track's plots ({} s, {})",
                    from.0,
                    one_line(from.1)
                ),
            )
        }
        None => (
            0.5,
            "no interval between plots seen: a guess, set it to a quarter of the scan period"
                .to_string(),
        ),
    }
}

/// Radars whose plots are not at radar 1's times (within a small share of the tolerance, the
/// median over the plots looked at, known clock offsets applied): every plot at its own time.
/// `Some(the largest mismatch)` then.
fn own_timing(args: &InitArgs, plots: &[infer::InferredTable], tolerance: f64) -> Option<f64> {
    let n = plots.len();
    let shifted = |i: usize| -> Vec<f64> {
        let clock_s = args.clock_offsets_s.get(i).copied().unwrap_or(0.0);
        plots[i].times_s.iter().map(|t| t - clock_s).collect()
    };
    let reference = shifted(0);
    (1..n)
        .filter_map(|i| infer::median_time_mismatch_s(&reference, &shifted(i)))
        .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.max(d))))
        .filter(|d| *d > SIMULTANEOUS_SHARE * tolerance)
}

/// The configuration's top-level keys, each with why.
fn top_level_keys(own: Option<f64>, tolerance: f64, tolerance_why: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# radar-registration estimate configuration, written by `radar-registration init` \
         (version {})\n# from a look at the first {SAMPLE_ROWS} rows of each file. Each inferred \
         choice says why: check them,\n# set the noise σ from the radars' specifications, then \
         run:\n#   radar-registration observability --config FILE\n#   radar-registration \
         estimate --config FILE --out DIR\n#   radar-registration estimate --config FILE --out \
         DIR --compare   # scores every candidate model\n# Paths are relative to this file.",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        s,
        "\nmodel = {}  # the default (OBEM: range offset and gain, azimuth and elevation offsets \
         per radar);\n# alternatives: \"merged\" (with the platforms' pitch and roll), \"aam\", \
         or a list of component keys\n# (e.g. [\"range_offset_1_m\", \"azimuth_1_deg\", ...]); \
         `estimate --compare` scores them on these data",
        toml_string(DEFAULT_MODEL)
    );
    match own {
        Some(mismatch_s) => {
            s += &own_timing_lines(mismatch_s);
        }
        None => {
            let _ = writeln!(
                s,
                "estimator = \"{}\"  # the default (maximum a posteriori on the exact model); \
                 \"ml\", \"ukf\", \"srukf\",\n# or \"kalman\" with linearisation = \"fused\", \
                 \"iterated\" or \"measured\" (the paper's)\npairing_tolerance_s = {}  # {}\n\
                 # gate = 1e-4  # the outlier gate (the default; 0 turns it off)",
                registration_estimators::Method::default().name(),
                toml_float(tolerance),
                tolerance_why
            );
        }
    }
    let _ = writeln!(
        s,
        "prior_range_m = {}  # prior 1σ (zero mean): the defaults\nprior_range_gain = {}\n\
         prior_angle_deg = {}",
        toml_float(DEFAULT_PRIOR_RANGE_M),
        toml_float(DEFAULT_PRIOR_RANGE_GAIN),
        toml_float(DEFAULT_PRIOR_ANGLE_DEG)
    );
    s
}

/// Radar `i`'s table of the configuration into `s`, and what was inferred of it into `summary`.
fn radar_table(
    s: &mut String,
    summary: &mut String,
    i: usize,
    args: &InitArgs,
    dir: &Path,
    looked: &Looked,
) -> Result<(), Error> {
    let n = args.plots.len();
    let Looked {
        plots,
        places,
        navs,
        ..
    } = looked;
    if n > 2 {
        let _ = writeln!(s, "\n[[radars]]  # radar {}", i + 1);
    } else {
        let _ = writeln!(s, "\n[radar{}]", i + 1);
    }
    let _ = writeln!(
        s,
        "plots = {}",
        toml_path(&relative_to(&args.plots[i], dir))?
    );
    table_keys(s, &plots[i], "");
    match args.clock_offsets_s.get(i) {
        Some(t) => {
            let _ = writeln!(
                s,
                "clock_offset_s = {}  # from --clock-offset-s: the radar's clock minus true \
                     time, subtracted from every plot time",
                toml_float(*t)
            );
        }
        None => {
            let _ = writeln!(
                s,
                "# clock_offset_s = 0.0  # a known clock offset, seconds: the radar's clock \
                     minus true time (plots stamped 1.7 s after the truth: 1.7), subtracted from \
                     every plot time"
            );
        }
    }
    let _ = writeln!(summary, "radar {}:", i + 1);
    summary_table(summary, "plots", &plots[i]);
    match (&places[i], &navs[i]) {
        (
            Place::Site {
                lat_deg,
                lon_deg,
                height_m,
            },
            _,
        ) => {
            let _ = writeln!(
                s,
                "site = {{ lat_deg = {}, lon_deg = {}, height_m = {} }}  # fixed, from \
                     --navigation (ellipsoidal height)",
                toml_float(*lat_deg),
                toml_float(*lon_deg),
                toml_float(*height_m)
            );
            let _ = writeln!(
                summary,
                "  fixed site: {lat_deg}° {lon_deg}°, {height_m} m (ellipsoidal)"
            );
        }
        (Place::File { path, .. }, Some(InferredNavigation::Nmea(nm))) => {
            let _ = writeln!(
                s,
                "navigation = {}\n# {}",
                toml_path(&relative_to(path, dir))?,
                one_line(&nmea_line(nm))
            );
            let _ = writeln!(summary, "  navigation {}: {}", nm.file, nmea_line(nm));
        }
        (Place::File { path, .. }, Some(InferredNavigation::Table(t))) => {
            let _ = writeln!(
                s,
                "navigation = {}  # heights are read as WGS-84 ellipsoidal",
                toml_path(&relative_to(path, dir))?
            );
            table_keys(s, t, "navigation_");
            summary_table(summary, "navigation", t);
        }
        (Place::File { .. }, None) => unreachable!("a navigation file is inferred"),
    }
    let (r, a, e) = PLACEHOLDER_SIGMAS;
    let _ = writeln!(
        s,
        "# The noise 1σ below are PLACEHOLDERS (the paper's radars): set them from this \
             radar's specification.\nsigma_range_m = {}\nsigma_azimuth_deg = {}\n\
             sigma_elevation_deg = {}",
        toml_float(r),
        toml_float(a),
        toml_float(e)
    );
    Ok(())
}

/// What `estimate` will make of the configuration `s`: it must load (else a bug); the recording
/// is checked as `estimate` checks it, its findings warnings, its counts in `summary`.
fn what_estimate_reads(
    s: &str,
    out_name: &str,
    dir: &Path,
    own: bool,
    looked: &Looked,
    ui: &dyn Reporter,
    summary: &mut String,
) -> Result<(), Error> {
    let cfg = Config::from_toml_str(s, out_name, dir).map_err(|e| {
        Error::Failure(format!(
            "init wrote a configuration that estimate refuses (a bug; please report it): {e}"
        ))
    })?;
    match crate::recording::survey(&cfg, ui) {
        Ok(sv) if own => {
            let counts: Vec<String> = sv.plots.iter().map(u64::to_string).collect();
            let _ = writeln!(
                summary,
                "estimate reads the recording as configured: {} plots, each at its own time",
                counts.join(" + "),
            );
        }
        Ok(sv) => {
            let counts: Vec<String> = sv.plots.iter().map(u64::to_string).collect();
            let _ = writeln!(
                summary,
                "estimate reads the recording as configured: {} plots, {} pairs",
                counts.join(" + "),
                sv.pairs
            );
        }
        Err(e) => {
            let flagged = looked.plots.iter().any(|p| !p.flags.is_empty());
            ui.warn(&format!(
                "estimate refuses the recording as configured: {e}{}",
                if flagged {
                    " (rows a quality flag marks? set the filter in the configuration)"
                } else {
                    ""
                }
            ));
        }
    }
    Ok(())
}

/// What a median time mismatch `mismatch_s` between radars' plots means, in words.
fn mismatch_words(mismatch_s: f64) -> String {
    format!(
        "the radars' plots are a median {mismatch_s:.3} s from radar 1's nearest (in the rows \
         looked at)"
    )
}

/// The estimator and timing lines for radars that do not scan together (see
/// [`mismatch_words`]).
fn own_timing_lines(mismatch_s: f64) -> String {
    let q = registration_estimators::JointSettings::default().process_noise;
    format!(
        "estimator = \"map\"  # timing = \"own\" takes the joint smoother: maximum a posteriori \
         over the biases\n# and every track's trajectory\n\
         # The radars do not scan together: {}.\n\
         # So every plot is used at its own time (timing = \"paired\" with pairing_tolerance_s\n\
         # would take plots that far apart as simultaneous, the target's motion between them in\n\
         # no covariance).\n\
         timing = \"own\"\n\
         target_process_noise = [{}, {}, {}]  # m²/s³ per axis (east, north, up): the targets' \
         white-noise\n# acceleration (the default); set it from how your targets manoeuvre\n\
         # clock_offsets = true  # estimate radars 2..'s clock offsets against radar 1's \
         (time_offset_N_s);\n# separable with several targets on different courses or a \
         manoeuvring one\n",
        mismatch_words(mismatch_s).replace(" (in", "\n# (in"),
        toml_float(q[0]),
        toml_float(q[1]),
        toml_float(q[2])
    )
}

/// Writes `text` to `out` through a temporary file in `dir`, renamed; an existing `out` is
/// replaced only with `force`.
fn write_atomically(out: &Path, dir: &Path, text: &str, force: bool) -> Result<(), Error> {
    use std::io::Write;
    let mut tmp = tempfile::Builder::new()
        .prefix(".init-")
        .suffix(".partial")
        .tempfile_in(dir)
        .map_err(|e| Error::write(out, e))?;
    tmp.write_all(text.as_bytes())
        .and_then(|_| tmp.as_file().sync_all())
        .map_err(|e| Error::write(out, e))?;
    if force {
        tmp.persist(out).map_err(|e| Error::write(out, e.error))?;
    } else {
        tmp.persist_noclobber(out).map_err(|e| {
            if e.error.kind() == std::io::ErrorKind::AlreadyExists {
                Error::Input(InputError::file(
                    out.display().to_string(),
                    "the file exists: give --force to replace it, or another --out",
                ))
            } else {
                Error::write(out, e.error)
            }
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sites_are_parsed_or_refused() {
        assert_eq!(
            parse_site("site:40.0, 116.0,10").unwrap(),
            Some((40.0, 116.0, 10.0))
        );
        assert_eq!(parse_site("ship1.csv").unwrap(), None);
        for (bad, what) in [
            ("site:40,116", "2 numbers, not 3"),
            ("site:40,east,10", "`east` is not a finite number"),
            ("site:95,116,10", "not a site"),
            ("site:40,116,inf", "not a finite number"),
        ] {
            let e = parse_site(bad).unwrap_err();
            assert!(
                e.message.contains(what) && e.message.contains("site:LAT,LON,H"),
                "{e}"
            );
        }
    }

    #[test]
    fn paths_relative_to_the_configuration() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("data/r1.csv");
        std::fs::create_dir_all(a.parent().unwrap()).unwrap();
        std::fs::write(&a, "x").unwrap();
        std::fs::create_dir_all(dir.path().join("cfg")).unwrap();
        assert_eq!(
            relative_to(&a, &dir.path().join("cfg")),
            PathBuf::from("../data/r1.csv")
        );
        assert_eq!(relative_to(&a, dir.path()), PathBuf::from("data/r1.csv"));
    }
}
