//! Progress of long commands on stderr: live bars on a terminal; elsewhere (a batch
//! job's log, a pipe) one line each time a task passes another tenth of its total.

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// A set of tasks shown together.
pub struct Progress {
    bars: Option<MultiProgress>,
}

impl Progress {
    /// Bars when stderr is a terminal, lines otherwise.
    #[must_use]
    pub fn new() -> Progress {
        let bars = std::io::stderr().is_terminal().then(MultiProgress::new);
        Progress { bars }
    }

    /// A task named `label` of `total` `unit`s (e.g. 100 "s" of a run, 200 "runs").
    #[must_use]
    pub fn task(&self, label: &str, total: f64, unit: &str) -> Task {
        let bar = self.bars.as_ref().map(|m| {
            let template =
                format!("{{prefix:>28}} [{{bar:40}}] {{pos:>5}}/{{len}} {unit}  {{elapsed}}");
            let style = ProgressStyle::with_template(&template)
                .unwrap_or_else(|_| ProgressStyle::default_bar());
            m.add(
                ProgressBar::new(total.ceil() as u64)
                    .with_style(style)
                    .with_prefix(label.to_string()),
            )
        });
        Task {
            bar,
            label: label.to_string(),
            unit: unit.to_string(),
            total,
            tenths: AtomicU64::new(0),
            done: AtomicU64::new(0),
            start: Instant::now(),
        }
    }
}

impl Default for Progress {
    fn default() -> Self {
        Progress::new()
    }
}

/// One task's progress; safe to update from several threads.
pub struct Task {
    bar: Option<ProgressBar>,
    label: String,
    unit: String,
    total: f64,
    /// Tenths of the total already reported as lines.
    tenths: AtomicU64,
    /// Units done, for [`Task::inc`].
    done: AtomicU64,
    start: Instant,
}

impl Task {
    /// The task has reached `pos` of its total.
    pub fn set(&self, pos: f64) {
        if let Some(bar) = &self.bar {
            bar.set_position(pos.max(0.0) as u64);
            return;
        }
        let reached = ((pos / self.total).clamp(0.0, 1.0) * 10.0 + 1e-9).floor() as u64;
        let before = self.tenths.fetch_max(reached, Ordering::Relaxed);
        if reached > before {
            // A closed stderr (a log's reader gone) drops the line, not the run.
            let _ = writeln!(std::io::stderr().lock(), "{}", self.line(pos, reached));
        }
    }

    /// One more unit done.
    pub fn inc(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        self.set(done as f64);
    }

    /// The line reported when `tenths` tenths are done at `pos`.
    fn line(&self, pos: f64, tenths: u64) -> String {
        format!(
            "{}: {:>3} % ({} of {} {}, {:.1} s elapsed)",
            self.label,
            tenths * 10,
            trim(pos),
            trim(self.total),
            self.unit,
            self.start.elapsed().as_secs_f64()
        )
    }

    /// Removes the bar (lines need no cleaning up).
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// A count or time without needless decimals.
fn trim(v: f64) -> String {
    if v == v.round() {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_come_once_per_tenth() {
        let task = Progress { bars: None }.task("run", 100.0, "s");
        let mut reported = Vec::new();
        for k in 0..=1000 {
            let before = task.tenths.load(Ordering::Relaxed);
            task.set(f64::from(k) * 0.1);
            let after = task.tenths.load(Ordering::Relaxed);
            if after > before {
                reported.push(after);
            }
        }
        assert_eq!(reported, (1..=10).collect::<Vec<_>>());
        assert!(task.line(30.0, 3).starts_with("run:  30 % (30 of 100 s"));
    }
}
