//! Prints the final RMSEs of a scenario: `cargo run --release -p registration-sim --example paper [FILE]`.

use registration_sim::{Scenario, Study};

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenarios/paper-2013.toml".into());
    let scenario = Scenario::load(std::path::Path::new(&path)).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let study = Study::new(scenario).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let t = std::time::Instant::now();
    let acc = study.run(&|_| {}).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    eprintln!("study: {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    let last = acc.scans() - 1;
    let mid = 50.min(last);
    for (i, m) in acc.metrics().metrics().iter().enumerate() {
        println!(
            "{:48} {:>12.5} (scan {mid}: {:.5})",
            m.name(),
            acc.value_at(i, last),
            acc.value_at(i, mid)
        );
    }
    if acc.dropped_pairs() > 0 {
        eprintln!(
            "{} scans of runs dropped (a plot beyond the zenith)",
            acc.dropped_pairs()
        );
    }
}
