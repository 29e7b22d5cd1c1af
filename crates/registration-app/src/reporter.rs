//! How the pipeline talks to its caller: notes, warnings and progress go through a [`Reporter`]
//! the caller implements (the command line draws bars on a terminal, Python turns warnings into
//! `RuntimeWarning`s, a test keeps them in a list). The library itself never prints or exits.

use std::sync::Mutex;

/// Inputs larger than this (bytes) are worth a progress display.
pub const PROGRESS_MIN_BYTES: u64 = 4 << 20;

/// What a [`Progress`] counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// Bytes of input read.
    Bytes,
    /// Plots read or written.
    Plots,
    /// Epochs (pairs of plots) of a pass.
    Pairs,
}

impl Unit {
    /// The plain noun of the unit (`"bytes"`, `"plots"`, `"pairs"`).
    pub fn noun(self) -> &'static str {
        match self {
            Unit::Bytes => "bytes",
            Unit::Plots => "plots",
            Unit::Pairs => "pairs",
        }
    }
}

/// A counter of work done, shown (or not) by the caller. Shared by the threads of one pass.
pub trait Progress: Send + Sync {
    /// `delta` more units done.
    fn inc(&self, delta: u64);
    /// `position` units done in all.
    fn set_position(&self, position: u64);
    /// The work is over (a display is removed).
    fn finish(&self);
}

/// A [`Progress`] that shows nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn inc(&self, _: u64) {}
    fn set_position(&self, _: u64) {}
    fn finish(&self) {}
}

/// Receives what the pipeline has to say. Every method has a default that drops it, so a
/// caller implements only what it shows. Called from several threads at once.
pub trait Reporter: Sync {
    /// Something the user may like to know (a column ignored, a folder cleaned).
    fn note(&self, _text: &str) {}
    /// Something the user should look at (a suspected unit mistake, a poor fit).
    fn warn(&self, _text: &str) {}
    /// A counter of `len` units of work labelled `label`; `long` says the input is long enough
    /// for a display to be worth drawing.
    fn progress(&self, _len: u64, _label: &str, _unit: Unit, _long: bool) -> Box<dyn Progress> {
        Box::new(NoProgress)
    }
}

/// Drops everything: for inner runs whose messages would repeat the outer run's.
#[derive(Debug, Clone, Copy, Default)]
pub struct Quiet;

impl Reporter for Quiet {}

/// A note or warning kept by [`Collect`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Message {
    /// Whether it is a warning (something the user should look at) or a note.
    pub warning: bool,
    /// The text.
    pub text: String,
}

/// Keeps every note and warning in order (for tests, and for bindings that raise them later).
#[derive(Debug, Default)]
pub struct Collect {
    messages: Mutex<Vec<Message>>,
}

impl Collect {
    /// An empty list.
    pub fn new() -> Self {
        Self::default()
    }

    /// The notes and warnings kept so far, in order.
    pub fn messages(&self) -> Vec<Message> {
        self.lock().clone()
    }

    /// The warnings kept so far, in order.
    pub fn warnings(&self) -> Vec<String> {
        self.lock()
            .iter()
            .filter(|m| m.warning)
            .map(|m| m.text.clone())
            .collect()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<Message>> {
        self.messages.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn push(&self, warning: bool, text: &str) {
        self.lock().push(Message {
            warning,
            text: text.to_string(),
        });
    }
}

impl Reporter for Collect {
    fn note(&self, text: &str) {
        self.push(false, text);
    }

    fn warn(&self, text: &str) {
        self.push(true, text);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collect_keeps_notes_and_warnings_in_order() {
        let c = Collect::new();
        let r: &dyn Reporter = &c;
        r.note("a");
        r.warn("b");
        r.note("c");
        let texts: Vec<_> = c.messages().into_iter().map(|m| m.text).collect();
        assert_eq!(texts, ["a", "b", "c"]);
        assert_eq!(c.warnings(), ["b"]);
        // The default progress counts nothing and does not fail.
        let p = r.progress(10, "x", Unit::Plots, true);
        p.inc(3);
        p.set_position(7);
        p.finish();
        Quiet.warn("dropped");
    }
}
