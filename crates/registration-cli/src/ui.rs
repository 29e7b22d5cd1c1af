//! The terminal's [`Reporter`]: notes and warnings on stderr, progress bars when stderr is a
//! terminal.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use registration_app::reporter::{NoProgress, Progress, Reporter, Unit};
use std::io::IsTerminal;

/// Notes and warnings on stderr; progress bars only when stderr is a terminal.
#[derive(Debug, Clone, Copy)]
pub struct Terminal {
    bars: bool,
}

impl Terminal {
    /// Bars when stderr is a terminal.
    pub fn detect() -> Self {
        Self {
            bars: std::io::stderr().is_terminal(),
        }
    }
}

/// An indicatif bar as the library's [`Progress`].
struct Bar(ProgressBar);

impl Progress for Bar {
    fn inc(&self, delta: u64) {
        self.0.inc(delta);
    }
    fn set_position(&self, position: u64) {
        self.0.set_position(position);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

impl Reporter for Terminal {
    fn note(&self, text: &str) {
        // The user's input inside a message is quoted (escaped) by the library.
        eprintln!("note: {text}");
    }

    fn warn(&self, text: &str) {
        eprintln!("warning: {text}");
    }

    fn progress(&self, len: u64, label: &str, unit: Unit, long: bool) -> Box<dyn Progress> {
        if !(self.bars && long) {
            return Box::new(NoProgress);
        }
        let template = match unit {
            Unit::Bytes => "{msg:>12} [{bar:40}] {bytes}/{total_bytes} {elapsed}".to_string(),
            _ => format!(
                "{{msg:>12}} [{{bar:40}}] {{pos}}/{{len}} {} {{elapsed}}",
                unit.noun()
            ),
        };
        let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(&template) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(label.to_string());
        Box::new(Bar(bar))
    }
}
