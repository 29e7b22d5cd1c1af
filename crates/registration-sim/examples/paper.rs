//! Prints the final RMSEs of a scenario: `cargo run --release -p registration-sim --example paper [FILE]`.

use registration_sim::{Metric, Scenario, Study};

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenarios/paper-2013.toml".into());
    let scenario = Scenario::load(std::path::Path::new(&path)).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let study = Study::new(scenario).unwrap();
    let t = std::time::Instant::now();
    let acc = study.run(&|_| {}).unwrap();
    eprintln!("study: {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    let last = acc.scans() - 1;
    for m in Metric::ALL {
        println!(
            "{:40} {:>12.5} (scan 50: {:.5})",
            m.name(),
            acc.value(*m, last),
            acc.value(*m, 50.min(last))
        );
    }
}
