//! The readers on good and bad tables.
use super::*;
use std::io::Write;

fn file_with(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::NamedTempFile::new().unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

fn read_all(text: &str) -> Result<Vec<Plot>, InputError> {
    read_all_bytes(text.as_bytes())
}

fn read_all_bytes(bytes: &[u8]) -> Result<Vec<Plot>, InputError> {
    let mut f = tempfile::NamedTempFile::new().unwrap();
    f.write_all(bytes).unwrap();
    let mut r = PlotReader::open(f.path(), "p.csv")?;
    let mut out = Vec::new();
    while let Some(p) = r.next_plot()? {
        out.push(p);
    }
    Ok(out)
}

#[test]
fn track_column() {
    let h = "time_s,range_m,azimuth_deg,elevation_deg,track\n";
    let ok = read_all(&format!(
        "{h}0,1000,10,1,0\n0,2000,20,2,1\n5,1000,10,1,0\n5,2000,20,2,1\n"
    ))
    .unwrap();
    assert_eq!(ok.iter().map(|p| p.track).collect::<Vec<_>>(), [0, 1, 0, 1]);
    assert!(read_all("time_s,range_m,azimuth_deg,elevation_deg\n0,1,2,3\n").unwrap()[0].track == 0);
    for (rows, what) in [
        ("0,1000,10,1,1.5\n", "track must be an integer"),
        ("0,1000,10,1,-1\n", "track must be an integer"),
        (
            "0,1000,10,1,0\n0,1000,10,1,0\n",
            "not after 0 s of line 2; times must increase strictly within a track",
        ),
        (
            "5,1000,10,1,0\n4,1000,10,1,1\n",
            "rows must be in time order",
        ),
        ("0,1000,10,1,x\n", "column `track`"),
    ] {
        let e = read_all(&format!("{h}{rows}")).unwrap_err().to_string();
        assert!(e.contains(what), "{rows}: {e}");
    }
}

#[test]
fn columns_in_any_order_extra_ignored_comments_and_blanks() {
    let text = "# recorded by radar 1\nazimuth_deg, snr_db ,time_s,elevation_deg,range_m\n\
                359.5,12,0,1.5,1000\n\n# a comment\n  1.0,13,1.5,2,1001\n";
    let f = file_with(text);
    let mut r = PlotReader::open(f.path(), "p.csv").unwrap();
    assert_eq!(r.table().extra_columns(), ["snr_db"]);
    let a = r.next_plot().unwrap().unwrap();
    assert_eq!(a.line, 3);
    assert_eq!(a.time_s, 0.0);
    assert_eq!(a.measurement.range_m(), 1000.0);
    assert!((a.measurement.azimuth_deg() - 359.5).abs() < 1e-12);
    let b = r.next_plot().unwrap().unwrap();
    assert_eq!(b.line, 6);
    assert!((b.measurement.elevation_deg() - 2.0).abs() < 1e-12);
    assert!(r.next_plot().unwrap().is_none());
}

#[test]
fn line_numbers_are_exact() {
    // Comments, blank lines, lines of spaces, CRLF, a quoted field over two lines, and a last
    // line without line break.
    let text = "# c1\r\ntime_s,range_m,azimuth_deg,elevation_deg\r\n0,1,2,3\r\n\r\n# c2\n1,1,2,3\n\n\n\
                2,1,2,3\n   \n3,1,2,3\r\n4,1,2,3\n5,1,\"2\n\",3\n6,1,2,3";
    let lines: Vec<u64> = read_all(text).unwrap().iter().map(|p| p.line).collect();
    assert_eq!(lines, [3, 6, 9, 11, 12, 13, 15]);
    let e =
        read_all("time_s,range_m,azimuth_deg,elevation_deg\n\n# x\n0,1,2,3\n1,x,2,3").unwrap_err();
    assert_eq!(e.line, Some(5), "{e}");
    let e = read_all("\n# x\ntime_s,range_m,azimuth_deg,elevation_deg\n").unwrap_err();
    assert_eq!(e.line, Some(4), "{e}");
}

#[test]
fn azimuth_is_wrapped() {
    let p = read_all("time_s,range_m,azimuth_deg,elevation_deg\n0,1,-1,0\n1,1,361,0\n").unwrap();
    assert!((p[0].measurement.azimuth_deg() - 359.0).abs() < 1e-9);
    assert!((p[1].measurement.azimuth_deg() - 1.0).abs() < 1e-9);
}

#[test]
fn bad_rows_name_line_and_column() {
    let h = "time_s,range_m,azimuth_deg,elevation_deg\n";
    let cases = [
        (
            "0,1,2,3\n1,abc,2,3\n",
            3,
            Some("range_m"),
            "`abc` is not a number",
        ),
        (
            "0,1,2,3\n1,inf,2,3\n",
            3,
            Some("range_m"),
            "not a finite number",
        ),
        ("0,1,NaN,3\n", 2, Some("azimuth_deg"), "not a finite number"),
        ("0,1,2,3\n0,1,2,3\n", 3, Some("time_s"), "increase strictly"),
        ("5,1,2,3\n4,1,2,3\n", 3, Some("time_s"), "increase strictly"),
        ("0,-1,2,3\n", 2, Some("range_m"), "> 0 m"),
        ("0,0,2,3\n", 2, Some("range_m"), "> 0 m"),
        ("0,1e308,2,3\n", 2, Some("range_m"), "<= 40000000 m"),
        ("0,1,2,90.5\n", 2, Some("elevation_deg"), "[-90, 90]"),
        ("0,1,2\n", 2, None, "3 fields, but the header has 4"),
        ("0,1,,3\n", 2, Some("azimuth_deg"), "missing"),
        ("", 2, None, "no data rows"),
    ];
    for (rows, line, col, msg) in cases {
        let e = read_all(&format!("{h}{rows}")).unwrap_err();
        assert_eq!(e.line, Some(line), "{rows}: {e}");
        assert_eq!(
            e.subject,
            col.map(|c| crate::error::Subject::Column(c.into())),
            "{rows}: {e}"
        );
        assert!(e.message.contains(msg), "{rows}: {e}");
        assert!(e.to_string().starts_with("p.csv:"), "{e}");
    }
}

#[test]
fn bad_headers() {
    let e = read_all("").unwrap_err();
    assert!(e.message.contains("the file is empty"), "{e}");
    assert_eq!(e.line, Some(1));
    let e = read_all("time,range_m,azimuth_deg,elevation_deg\n0,1,2,3\n").unwrap_err();
    assert!(e.message.contains("missing column `time_s`"), "{e}");
    let e = read_all("0,1,2,3\n1,1,2,3\n").unwrap_err();
    assert!(e.message.contains("looks like data"), "{e}");
    let e = read_all("time_s,time_s,range_m,azimuth_deg,elevation_deg\n").unwrap_err();
    assert!(e.message.contains("appears 2 times"), "{e}");
}

#[test]
fn navigation_latitude_checked() {
    let f = file_with("time_s,lat_deg,lon_deg,height_m\n0,40,116,10\n1,91,116,10\n");
    let mut r = NavReader::open(f.path(), "n.csv").unwrap();
    assert!(r.next_fix().unwrap().is_some());
    let e = r.next_fix().unwrap_err();
    assert_eq!(e.line, Some(3));
    assert!(e.to_string().contains("column `lat_deg`"), "{e}");
}

#[test]
fn navigation_height_checked() {
    for (h, ok) in [
        ("-11000", true),
        ("40000000", true),
        ("-20000000", false),
        ("5e7", false),
    ] {
        let f = file_with(&format!("time_s,lat_deg,lon_deg,height_m\n0,40,116,{h}\n"));
        let mut r = NavReader::open(f.path(), "n.csv").unwrap();
        match r.next_fix() {
            Ok(Some(_)) => assert!(ok, "{h} accepted"),
            Err(e) => {
                assert!(!ok, "{h}: {e}");
                assert_eq!(e.line, Some(2));
                assert!(
                    e.to_string()
                        .contains("column `height_m`: height must be within"),
                    "{e}"
                );
            }
            Ok(None) => panic!("no row"),
        }
    }
}

#[test]
fn messages_quote_input_safely() {
    let e = read_all("time_s,range_m,azimuth_deg,elevation_deg\n0,\x1b[2J,2,3\n")
        .unwrap_err()
        .to_string();
    assert!(!e.contains('\x1b') && e.contains("\\u{1b}[2J"), "{e}");
    let long = "x".repeat(12_000);
    let e = read_all(&format!("a,{long}\n0,1\n"))
        .unwrap_err()
        .to_string();
    assert!(
        e.len() < 600 && e.contains("(12002 characters)"),
        "{} bytes: {}",
        e.len(),
        &e[..200]
    );
    // CR-only line ends: refused at line 1, whatever the length.
    let h = "time_s,range_m,azimuth_deg,elevation_deg\r";
    for rows in [1, 20_000] {
        let e = read_all(&format!("{h}{}", "0,1,2,3\r".repeat(rows))).unwrap_err();
        assert_eq!(e.line, Some(1), "{e}");
        assert!(
            e.message.contains("CR alone") && e.message.len() < 400,
            "{e}"
        );
    }
    // NUL bytes, with and without line breaks.
    let e = read_all(&"\0".repeat(100_000)).unwrap_err();
    assert!(e.line == Some(1) && e.message.contains("NUL bytes"), "{e}");
    let e = read_all("\0\0\n0,1\n").unwrap_err();
    assert!(e.line == Some(1) && e.message.contains("NUL bytes"), "{e}");
    // Latin-1 values and headers are shown as bytes.
    let e = read_all_bytes(b"time_s,range_m,azimuth_deg,elevation_deg\n0,1\xe9,2,3\n").unwrap_err();
    assert!(
        e.to_string()
            .contains(":2: column `range_m`: `1\\xE9` is not UTF-8 text"),
        "{e}"
    );
    let e = read_all_bytes(b"time_s,r\xe9nge_m\n0,1\n").unwrap_err();
    assert!(e.message.contains("`time_s,r\\xE9nge_m`"), "{e}");
    // A long line is refused at its line, and an unclosed quote where it opens.
    let h = "time_s,range_m,azimuth_deg,elevation_deg\n0,1,2,3\n";
    let e = read_all(&format!("{h}{}\n", "1".repeat(70_000))).unwrap_err();
    assert!(
        e.line == Some(3) && e.message.contains("longer than 65536"),
        "{e}"
    );
    let e = read_all(&format!("{h}1,\"1{}", ",2,3\n".repeat(30_000))).unwrap_err();
    assert!(e.line == Some(3) && e.message.contains("not closed"), "{e}");
}

fn read_as(text: &str, format: &TableFormat) -> Result<Vec<Plot>, InputError> {
    let f = file_with(text);
    let (bytes, _) = open_source(f.path()).unwrap();
    let mut r = PlotReader::from_reader_as(bytes, "p.csv", format)?;
    let mut out = Vec::new();
    while let Some(p) = r.next_plot()? {
        out.push(p);
    }
    Ok(out)
}

#[test]
fn unit_suffixes_are_understood_without_a_map() {
    let p = read_all(
        "time_utc,range_km,azimuth_rad,elevation_deg,track_id\n\
         2026-12-15T08:30:00Z,100.5,1.5707963267948966,2,7\n\
         2026-12-15T09:30:01.5+01:00,100.25,0.0,2.5,7\n",
    )
    .unwrap();
    assert_eq!(p[0].time_s, 1_797_323_400.0);
    assert_eq!(p[1].time_s - p[0].time_s, 1.5);
    assert_eq!(p[0].measurement.range_m(), 100_500.0);
    assert!((p[0].measurement.azimuth_deg() - 90.0).abs() < 1e-12);
    assert_eq!(p[1].track, 7);
    let e = read_all("time_s,range_m,range_km,azimuth_deg,elevation_deg\n0,1,1,2,3\n").unwrap_err();
    assert!(
        e.message
            .contains("columns `range_m` and `range_km` all give the range"),
        "{e}"
    );
    let e = read_all("time_utc,range_m,azimuth_deg,elevation_deg\n08:30:00,1,2,3\n").unwrap_err();
    assert_eq!(e.line, Some(2));
    assert!(
        e.to_string()
            .contains("column `time_utc`: `08:30:00` is not an ISO 8601"),
        "{e}"
    );
    let e = read_all("t,range_m,azimuth_deg,elevation_deg\n0,1,2,3\n").unwrap_err();
    assert!(
        e.message.contains("`time_unix_s`, `time_utc`, `time_iso`")
            && e.message.contains("columns = { time = \"...\" }"),
        "{e}"
    );
}

#[test]
fn a_column_map_with_units_filter_and_clock_offset() {
    let choose = |h: &str, u: Option<Unit>| ColumnChoice {
        header: Some(h.into()),
        unit: u,
    };
    let format = TableFormat {
        columns: vec![
            (Quantity::Time, choose("stamp", Some(Unit::Iso8601))),
            (Quantity::Range, choose("rng", Some(Unit::Scaled(1852.0)))),
            (Quantity::Azimuth, choose("az", None)),
            (Quantity::Elevation, choose("el", None)),
            (Quantity::Track, choose("tid", None)),
        ],
        filter: vec![("quality".into(), "OK".into())],
        clock_offset_s: -1.7,
    };
    let text = "stamp,rng,az,el,tid,quality\n\
                2026-12-15T08:30:00Z,10,45,1,3,OK\n\
                2026-12-15T08:30:05Z,10,45,1,3,BAD\n\
                2026-12-15T08:30:10Z,10,46,1,3, OK \n";
    let p = read_as(text, &format).unwrap();
    assert_eq!(p.len(), 2);
    assert_eq!(p[0].time_s, 1_797_323_400.0 + 1.7);
    assert_eq!((p[0].line, p[1].line), (2, 4));
    assert_eq!(p[0].measurement.range_m(), 18_520.0);
    assert_eq!(p[1].track, 3);
    // Every row filtered out; a mapped column missing; a filter column missing.
    let none = text.replace(",OK", ",NO").replace(", OK ", ",NO");
    let e = read_as(&none, &format).unwrap_err();
    assert!(e.message.contains("(3 rows skipped by the filter)"), "{e}");
    let e = read_as(&text.replace("rng", "range"), &format).unwrap_err();
    assert!(
        e.message
            .contains("missing column `rng` (columns.range in the configuration)"),
        "{e}"
    );
    let e = read_as(&text.replace("quality", "q"), &format).unwrap_err();
    assert!(e.message.contains("the filter's column `quality`"), "{e}");
    // A value error names the mapped header.
    let e = read_as(&text.replace(",10,46,", ",x,46,"), &format).unwrap_err();
    assert!(e.to_string().contains("p.csv:4: column `rng`"), "{e}");
}

#[test]
fn missing_file_is_named() {
    let e = PlotReader::open(Path::new("/nonexistent/x.csv"), "x.csv").unwrap_err();
    assert!(e.to_string().starts_with("x.csv: cannot open"), "{e}");
}
