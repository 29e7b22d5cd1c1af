//! Writes a large synthetic recording for timing `estimate`:
//!
//! ```sh
//! cargo run --release -p registration-app --example big_recording -- target/big 1000000 [own]
//! /usr/bin/time -v target/release/radar-registration estimate --config target/big/estimate.toml --out target/big-result
//! ```
//!
//! Two ships circle slowly (radius 2 km) 80 km apart; a target circles 30 km around the point
//! between them at 5 km height; both radars plot it every 0.1 s (N scans, 2N plots). The biases
//! are the paper's with pitch and roll zero (so that OBEM is the right model); they are printed
//! at the end. With `own`, radar 2 plots 0.05 s after radar 1 and `estimate.toml` says
//! `timing = "own"` (every plot at its own time, the joint smoother).

use nalgebra::Vector3;
use rand_pcg::Pcg64;
use registration_frames::{EnuFrame, Geodetic};
use registration_sensor::{AttitudeBiases, MeasurementNoise, OffsetBiases, Radar};
use std::io::Write;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = std::path::PathBuf::from(args.get(1).map_or("target/big", |s| s.as_str()));
    let n: usize = args.get(2).map_or(Ok(1_000_000), |s| s.parse())?;
    let own = args.get(3).is_some_and(|s| s == "own");
    std::fs::create_dir_all(&out)?;
    let centre = EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0)?);
    let radar = Radar {
        offset: OffsetBiases::from_degrees(300.0, 0.01, 2.0, 2.0)?,
        attitude: AttitudeBiases::from_degrees(2.0, 0.0, 0.0)?,
        noise: MeasurementNoise::from_degrees(50.0, 0.5, 0.5)?,
    };
    let mut rng = Pcg64::new(7, 0);
    let file = |name: &str| -> std::io::Result<std::io::BufWriter<std::fs::File>> {
        Ok(std::io::BufWriter::with_capacity(
            1 << 16,
            std::fs::File::create(out.join(name))?,
        ))
    };
    let mut plots = [file("radar1_plots.csv")?, file("radar2_plots.csv")?];
    let mut navs = [file("ship1_nav.csv")?, file("ship2_nav.csv")?];
    for p in plots.iter_mut() {
        writeln!(p, "time_s,range_m,azimuth_deg,elevation_deg")?;
    }
    for v in navs.iter_mut() {
        writeln!(v, "time_s,lat_deg,lon_deg,height_m")?;
    }
    let dt = 0.1;
    for k in 0..n {
        for i in 0..2 {
            let t = k as f64 * dt + if own && i == 1 { 0.05 } else { 0.0 };
            let ship_phase = t / 3000.0;
            let target_phase = t / 1500.0;
            let target = centre
                .point(Vector3::new(
                    30e3 * target_phase.cos(),
                    30e3 * target_phase.sin(),
                    5e3,
                ))
                .to_ecef();
            let side = if i == 0 { -40e3 } else { 40e3 };
            let ship = centre.point(Vector3::new(
                side + 2e3 * ship_phase.cos(),
                2e3 * ship_phase.sin(),
                0.0,
            ));
            let geo = ship.to_geodetic()?;
            let site = EnuFrame::at(geo);
            let m = radar.measure_ecef(&site, &target, &mut rng)?;
            writeln!(
                plots[i],
                "{t:.2},{:.3},{:.6},{:.6}",
                m.range_m(),
                m.azimuth_deg(),
                m.elevation_deg()
            )?;
            writeln!(
                navs[i],
                "{t:.2},{:.9},{:.9},{:.3}",
                geo.lat_deg(),
                geo.lon_deg(),
                geo.height_m()
            )?;
        }
    }
    for w in plots.iter_mut().chain(navs.iter_mut()) {
        w.flush()?;
    }
    // The target's centripetal acceleration is (20 m/s)²/30 km ≈ 0.013 m/s².
    let mut cfg = String::from(if own {
        "model = \"obem\"\ntiming = \"own\"\ntarget_process_noise = [0.001, 0.001, 0.0001]\n"
    } else {
        "model = \"obem\"\npairing_tolerance_s = 0.02\n"
    });
    for i in 1..=2 {
        cfg.push_str(&format!(
            "\n[radar{i}]\nplots = \"radar{i}_plots.csv\"\nnavigation = \"ship{i}_nav.csv\"\n\
             sigma_range_m = 50.0\nsigma_azimuth_deg = 0.5\nsigma_elevation_deg = 0.5\n"
        ));
    }
    std::fs::write(out.join("estimate.toml"), cfg)?;
    println!(
        "wrote {n} scans to {}; true biases (both radars): range 300 m, gain 0.01, \
         azimuth minus yaw 0°, elevation 2°",
        out.display()
    );
    Ok(())
}
