//! Messages and progress bars on stderr.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// Inputs larger than this (bytes) get a progress bar.
pub const PROGRESS_MIN_BYTES: u64 = 4 << 20;

/// How a command talks to the user on stderr.
#[derive(Debug, Clone, Copy)]
pub struct Ui {
    /// Whether progress bars may be drawn (stderr is a terminal).
    pub progress: bool,
}

impl Ui {
    /// Progress bars only when stderr is a terminal.
    pub fn detect() -> Self {
        Self {
            progress: std::io::stderr().is_terminal(),
        }
    }

    /// No progress bars (tests, library use).
    pub fn quiet() -> Self {
        Self { progress: false }
    }

    /// A notice on stderr.
    pub fn note(&self, message: &str) {
        eprintln!("note: {message}");
    }

    /// A warning on stderr: something the user should look at.
    pub fn warn(&self, message: &str) {
        eprintln!("warning: {message}");
    }

    /// A progress bar of `len` units, drawn only when enabled and `show` (the input is long);
    /// `unit` is `"bytes"` or a plain noun.
    pub fn bar(&self, len: u64, message: &str, unit: &str, show: bool) -> ProgressBar {
        if !(self.progress && show) {
            return ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden());
        }
        let template = if unit == "bytes" {
            "{msg:>12} [{bar:40}] {bytes}/{total_bytes} {elapsed}".to_string()
        } else {
            format!("{{msg:>12}} [{{bar:40}}] {{pos}}/{{len}} {unit} {{elapsed}}")
        };
        let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(&template) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(message.to_string());
        bar
    }
}
