//! Messages and progress bars on stderr.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::{Arc, Mutex};

/// Inputs larger than this (bytes) get a progress bar.
pub const PROGRESS_MIN_BYTES: u64 = 4 << 20;

/// How a command talks to the user on stderr (or, for library use, into a list).
#[derive(Debug, Clone, Default)]
pub struct Ui {
    /// Whether progress bars may be drawn (stderr is a terminal).
    pub progress: bool,
    /// Where notices and warnings go instead of stderr, if set.
    pub collected: Option<Arc<Mutex<Vec<Message>>>>,
}

/// A notice or warning kept by a collecting [`Ui`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Message {
    /// Whether it is a warning (something the user should look at) or a notice.
    pub warning: bool,
    /// The text.
    pub text: String,
}

impl Ui {
    /// Progress bars only when stderr is a terminal.
    pub fn detect() -> Self {
        Self {
            progress: std::io::stderr().is_terminal(),
            collected: None,
        }
    }

    /// No progress bars (tests, library use).
    pub fn quiet() -> Self {
        Self::default()
    }

    /// No progress bars; notices and warnings kept (read them with [`Ui::messages`]).
    pub fn collecting() -> Self {
        Self {
            progress: false,
            collected: Some(Arc::default()),
        }
    }

    /// The notices and warnings kept so far (none unless [`Ui::collecting`]).
    pub fn messages(&self) -> Vec<Message> {
        self.collected
            .as_ref()
            .map(|c| c.lock().unwrap_or_else(|e| e.into_inner()).clone())
            .unwrap_or_default()
    }

    fn say(&self, warning: bool, text: &str) {
        match &self.collected {
            Some(c) => c.lock().unwrap_or_else(|e| e.into_inner()).push(Message {
                warning,
                text: text.to_string(),
            }),
            None if warning => eprintln!("warning: {text}"),
            None => eprintln!("note: {text}"),
        }
    }

    /// A notice on stderr.
    pub fn note(&self, message: &str) {
        self.say(false, message);
    }

    /// A warning on stderr: something the user should look at.
    pub fn warn(&self, message: &str) {
        self.say(true, message);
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
