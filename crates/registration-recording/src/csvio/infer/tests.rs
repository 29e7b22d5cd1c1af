use super::names::header_match;
use super::*;

fn bytes(text: &str) -> Bytes {
    Box::new(std::io::Cursor::new(text.as_bytes().to_vec()))
}

fn plots(text: &str) -> Result<InferredTable, InputError> {
    infer_plots(bytes(text), "p.csv")
}

fn col(t: &InferredTable, q: Quantity) -> &InferredColumn {
    t.column(q).unwrap_or_else(|| panic!("no {q:?} in {t:?}"))
}

#[test]
fn a_logger_file_with_iso_times_km_track_and_quality() {
    let mut text = "time,range_km,azimuth_deg,elevation_deg,track_id,quality,note\n".to_string();
    for k in 0..40 {
        let s = 10 + k;
        text += &format!(
            "2026-12-15T08:00:{s}.500Z,{},30.5,2.0,{},OK,x{k}\n",
            80.0 + k as f64,
            k % 2
        );
        if k % 10 == 0 {
            text += &format!(
                "2026-12-15T08:00:{s}.500Z,0.001,400,99,{},BAD,y{k}\n",
                k % 2
            );
        }
    }
    let t = plots(&text).unwrap();
    let time = col(&t, Quantity::Time);
    assert_eq!(time.header, "time");
    assert_eq!(time.unit, Unit::Iso8601);
    assert_eq!(time.unit_name, "iso8601");
    assert!(time.needs_map && time.needs_unit);
    assert!(time.reason.contains("ISO 8601"), "{}", time.reason);
    let range = col(&t, Quantity::Range);
    assert_eq!(
        (range.unit, range.needs_map, range.needs_unit),
        (Unit::Scaled(1000.0), false, false)
    );
    assert_eq!(range.reason, "the header's unit suffix");
    let track = col(&t, Quantity::Track);
    assert_eq!(
        (track.header.as_str(), track.needs_map),
        ("track_id", false)
    );
    assert_eq!(t.flags.len(), 1, "{:?}", t.flags);
    assert_eq!(t.flags[0].header, "quality");
    assert_eq!(
        t.flags[0].values,
        vec![("OK".to_string(), 40), ("BAD".to_string(), 4)]
    );
    assert_eq!(t.ignored, vec!["note".to_string()]);
    assert_eq!((t.rows, t.complete), (44, true));
    // Per track (two tracks, alternating), one plot every 2 s; the BAD rows repeat a time.
    assert_eq!(t.median_interval_s, Some(2.0));
    assert_eq!(
        t.first_time_s,
        Some(parse_iso8601("2026-12-15T08:00:10.5Z").unwrap())
    );
    assert!(t.unix_time());
    // The format the reader is given reads the file.
    let f = t.format();
    let mut r = super::super::PlotReader::from_reader_as(bytes(&text), "p.csv", &f).unwrap();
    assert_eq!(
        r.next_plot().unwrap().unwrap().measurement.range_m(),
        80_000.0
    );
}

#[test]
fn units_from_values_when_the_header_names_none() {
    let mut km_rad = "Time,RNG,az,el\n".to_string();
    let mut m_deg = "t,range,bearing,elev\n".to_string();
    let mut unix = "timestamp,Range (km),Azimuth [rad],el\n".to_string();
    for k in 0..20 {
        let x = k as f64;
        km_rad += &format!("{},{},{},{}\n", 5.0 * x, 80.0 + x, 0.5 + 0.01 * x, 0.03);
        m_deg += &format!("{},{},{},{}\n", 5.0 * x, 80e3 + x, 30.0 + x, 2.0);
        unix += &format!("{},{},{},{}\n", 1.797e9 + x, 80.0 + x, 0.5, 0.03);
    }
    let t = plots(&km_rad).unwrap();
    assert_eq!(col(&t, Quantity::Time).unit_name, "s");
    assert_eq!(col(&t, Quantity::Range).unit_name, "km");
    assert!(
        col(&t, Quantity::Range)
            .reason
            .contains("implausibly close in metres")
    );
    assert_eq!(col(&t, Quantity::Azimuth).unit_name, "rad");
    assert_eq!(col(&t, Quantity::Elevation).unit_name, "rad");
    assert!(!t.unix_time());
    assert_eq!(t.median_interval_s, Some(5.0));
    let t = plots(&m_deg).unwrap();
    let names: Vec<&str> = t.columns.iter().map(|c| c.unit_name).collect();
    assert_eq!(names, ["s", "m", "deg", "deg"]);
    assert!(t.columns.iter().all(|c| c.needs_map && c.needs_unit));
    let t = plots(&unix).unwrap();
    assert_eq!(col(&t, Quantity::Time).unit_name, "unix_s");
    assert_eq!(col(&t, Quantity::Range).unit_name, "km");
    assert_eq!(col(&t, Quantity::Azimuth).unit_name, "rad");
    // The elevation's header names no unit: the azimuth's says radians.
    let el = col(&t, Quantity::Elevation);
    assert_eq!(el.unit_name, "rad");
    assert!(
        el.reason.contains("`Azimuth [rad]` says rad"),
        "{}",
        el.reason
    );
    // The reader reads them as inferred.
    let mut r =
        super::super::PlotReader::from_reader_as(bytes(&unix), "p.csv", &t.format()).unwrap();
    let p = r.next_plot().unwrap().unwrap();
    assert_eq!((p.time_s, p.measurement.range_m()), (1.797e9, 80_000.0));
    assert!((p.measurement.azimuth_deg() - 0.5f64.to_degrees()).abs() < 1e-9);
}

#[test]
fn headers_name_quantities_and_units() {
    for (h, q, unit, canonical) in [
        ("time_unix_s", Quantity::Time, Some("unix_s"), true),
        ("time_utc", Quantity::Time, Some("iso8601"), true),
        ("timestamp_utc", Quantity::Time, Some("iso8601"), false),
        ("Range (km)", Quantity::Range, Some("km"), false),
        ("range_metres", Quantity::Range, Some("m"), false),
        ("az_rad", Quantity::Azimuth, Some("rad"), false),
        ("Elevation-Degrees", Quantity::Elevation, Some("deg"), false),
        ("Latitude", Quantity::Latitude, None, false),
        ("alt_ft", Quantity::Height, Some("ft"), false),
        ("track", Quantity::Track, Some("id"), true),
        ("TID", Quantity::Track, None, false),
    ] {
        let m = header_match(q, h).unwrap_or_else(|| panic!("{h}"));
        assert_eq!((m.unit.map(|u| u.0), m.canonical), (unit, canonical), "{h}");
    }
    for (h, q) in [
        ("range_ft", Quantity::Range),
        ("quality", Quantity::Time),
        ("azimuthal", Quantity::Azimuth),
    ] {
        assert!(header_match(q, h).is_none(), "{h}");
    }
}

#[test]
fn what_cannot_be_identified_is_refused_with_what_is_accepted() {
    let e = plots("time_s,distance_ft,azimuth_deg,elevation_deg\n0,1,2,3\n").unwrap_err();
    assert_eq!(e.line, Some(1));
    assert!(
        e.message.contains("no column gives the range among the columns found (`time_s`, `distance_ft`, `azimuth_deg`, `elevation_deg`)")
            && e.message.contains("`range_m`, `range_km`, `range_nmi`")
            && e.message.contains("_m, _km, _nmi"),
        "{e}"
    );
    for (text, line, what) in [
        (
            "time_s;range_m;azimuth_deg;elevation_deg\n0;1;2;3\n",
            1,
            "separated by semicolons",
        ),
        ("0,80000,30,2\n5,80000,30,2\n", 1, "looks like data"),
        (
            "time_s,range_m,azimuth_deg,elevation_deg\n",
            2,
            "no data rows",
        ),
        (
            "time,range_m,azimuth_deg,elevation_deg\n2026-12-15T08:00:00,8e4,3,2\n",
            2,
            "without a zone",
        ),
        (
            "time,range_m,azimuth_deg,elevation_deg\n1797321600000,8e4,3,2\n",
            2,
            "Unix milliseconds",
        ),
        (
            "time_s,range_m,azimuth_deg,elevation_deg\n0,far,3,2\n",
            2,
            "taken as the range in m",
        ),
    ] {
        let e = plots(text).unwrap_err();
        assert_eq!(e.line, Some(line), "{e}");
        assert!(e.message.contains(what), "{e}");
    }
    // A few bad values among many good ones: a warning (rows a filter should skip?).
    let mut text = "time_s,range_m,azimuth_deg,elevation_deg\n".to_string();
    for k in 0..10 {
        text += &format!("{k},{},3,2\n", if k == 4 { "-" } else { "8e4" });
    }
    let t = plots(&text).unwrap();
    assert!(
        t.warnings
            .iter()
            .any(|w| w.starts_with("p.csv:6: column `range_m`")),
        "{:?}",
        t.warnings
    );
}

fn sentence(body: &str) -> String {
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{sum:02X}")
}

#[test]
fn navigation_tables_and_nmea_logs() {
    let mut text = String::new();
    for s in 0..5 {
        let hms = format!("0830{s:02}.00");
        text += &sentence(&format!(
            "GPRMC,{hms},A,4000.0000,N,11600.0000,E,10.0,45.0,151226,,,A"
        ));
        text += "\r\n";
        text += &sentence(&format!(
            "GPGGA,{hms},4000.0000,N,11600.0000,E,1,08,0.9,12.5,M,-8.0,M,,"
        ));
        text += "\r\n";
    }
    let InferredNavigation::Nmea(n) = infer_navigation(bytes(&text), "n.nmea").unwrap() else {
        panic!("not NMEA")
    };
    assert_eq!(
        n.sentences,
        vec![("GGA".to_string(), 5), ("RMC".to_string(), 5)]
    );
    assert_eq!((n.fixes, n.lines, n.complete), (5, 10, true));
    assert_eq!(n.first_time_s, Some(1_797_323_400.0));
    assert_eq!(n.median_interval_s, Some(1.0));
    let e = infer_navigation(bytes("$GPGGA,083000.00,4000.0000,N\n"), "n.nmea").unwrap_err();
    assert!(e.message.contains("has no checksum"), "{e}");
    let broken = text.replacen("4000.0000", "4000.0001", 1);
    let e = infer_navigation(bytes(&broken), "n.nmea").unwrap_err();
    assert!(
        e.message.contains("checksum mismatch") && e.line == Some(1),
        "{e}"
    );

    let csv = "time_utc,Latitude,lon_deg,altitude\n2026-12-15T08:30:00Z,40,116,10\n2026-12-15T08:30:01Z,40,116,10\n";
    let InferredNavigation::Table(t) = infer_navigation(bytes(csv), "n.csv").unwrap() else {
        panic!("not a table")
    };
    let names: Vec<(&str, &str)> = t
        .columns
        .iter()
        .map(|c| (c.header.as_str(), c.unit_name))
        .collect();
    assert_eq!(
        names,
        [
            ("time_utc", "iso8601"),
            ("Latitude", "deg"),
            ("lon_deg", "deg"),
            ("altitude", "m")
        ]
    );
    assert!(
        t.warnings
            .iter()
            .any(|w| w.contains("above mean sea level")),
        "{:?}",
        t.warnings
    );
    let InferredNavigation::Nmea(nmea) = infer_navigation(bytes(&text), "n.nmea").unwrap() else {
        unreachable!()
    };
    // Seconds of an own epoch against NMEA's Unix seconds: not one clock.
    let p = plots("time_s,range_m,azimuth_deg,elevation_deg\n0,8e4,3,2\n5,8e4,3,2\n").unwrap();
    let w = epoch_mismatch(&p, &InferredNavigation::Nmea(nmea.clone())).unwrap();
    assert!(w.contains("must be on one clock"), "{w}");
    assert!(epoch_mismatch(&t_plots_unix(), &InferredNavigation::Nmea(nmea)).is_none());
}

fn t_plots_unix() -> InferredTable {
    plots("time_unix_s,range_m,azimuth_deg,elevation_deg\n1797323400,8e4,3,2\n1797323405,8e4,3,2\n")
        .unwrap()
}

#[test]
fn the_tolerance_is_a_quarter_of_the_shortest_interval() {
    assert_eq!(pairing_tolerance_s(&[5.0, 4.0, f64::NAN]), Some(1.0));
    assert_eq!(pairing_tolerance_s(&[]), None);
}
