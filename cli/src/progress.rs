//! A one-line progress display on the terminal (stderr), silent when stderr is not a terminal.

use biped_runtime::optimize::SqpStats;
use std::io::{IsTerminal, Write};

/// Shows the optimizer's iterations as it goes.
pub(crate) struct Progress {
    label: &'static str,
    shown: bool,
    enabled: bool,
}

impl Progress {
    /// A display headed `label`.
    pub(crate) fn new(label: &'static str) -> Self {
        Self { label, shown: false, enabled: std::io::stderr().is_terminal() }
    }

    /// Shows one SQP iteration.
    pub(crate) fn iteration(&mut self, stats: &SqpStats, cost: f64) {
        if self.enabled {
            let mut err = std::io::stderr().lock();
            // Progress is best effort: a closed stderr must not stop the design.
            let _ = write!(
                err,
                "\r{}: iteration {:>3}  J = {cost:>10.4}  violation {:.1e}  stationarity {:.1e}   ",
                self.label, stats.iterations, stats.violation, stats.stationarity
            );
            let _ = err.flush();
            self.shown = true;
        }
    }

    /// Shows a line of status.
    pub(crate) fn status(&mut self, text: &str) {
        if self.enabled {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r{}: {text}   ", self.label);
            let _ = err.flush();
            self.shown = true;
        }
    }

    /// Shows `done` of `total` units of work with the time left at the rate so far.
    pub(crate) fn count(&mut self, what: &str, done: usize, total: usize, elapsed: f64) {
        if self.enabled {
            let left = if done > 0 { elapsed * (total - done.min(total)) as f64 / done as f64 } else { f64::NAN };
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r{}: {done}/{total} {what}, {elapsed:.1} s, about {left:.1} s left   ", self.label);
            let _ = err.flush();
            self.shown = true;
        }
    }

    /// Ends the line.
    pub(crate) fn finish(&mut self) {
        if self.shown {
            let _ = writeln!(std::io::stderr().lock());
            self.shown = false;
        }
    }
}
