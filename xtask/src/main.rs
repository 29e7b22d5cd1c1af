//! Project tasks. Run `cargo xtask --help`.

use clap::{Parser, Subcommand};

/// Project tasks for the registration workspace.
#[derive(Parser)]
#[command(name = "xtask", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Rebuild the paper's figures from a scenario (not implemented yet).
    ReproducePaper,
}

fn main() {
    let cli = Cli::parse();
    match cli.command {
        Command::ReproducePaper => {
            eprintln!("reproduce-paper is not implemented yet");
            std::process::exit(1);
        }
    }
}
