//! The terminal: lines on stdout and stderr that never panic when the reader went away
//! (`aftc simulate | head -1`), and SIGINT and SIGTERM as one interrupt.
//!
//! A closed stdout or stderr drops the lines that follow; the work goes on, so a command
//! whose output is files writes them whole. A command whose output is stdout (`derive`,
//! `verify`) then exits with status 141 (128 + SIGPIPE, as a shell reports a writer that a
//! closed pipe ended), its output not written whole.
//!
//! The first SIGINT or SIGTERM raises the interrupt (the runs end at their next step and
//! write what they computed; the exit status is 128 + the signal: 130 or 143). A signal
//! within [`REPEAT`] of the first is the same interrupt (GNU `timeout -s INT` and a
//! terminal's process group can deliver two at once); one after it quits at once,
//! removing the output directories being written.

use super::End;
use aftc_core::sim::Interrupt;
use std::io::Write;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::time::{Duration, Instant};

/// Whether stdout was found closed.
static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

/// The first signal received (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// Signals closer than this to the first are the same interrupt.
pub const REPEAT: Duration = Duration::from_secs(1);

/// `println!` that drops its line when stdout is closed.
macro_rules! say {
    ($($t:tt)*) => {
        $crate::term::out(format_args!($($t)*))
    };
}
pub(crate) use say;

/// `eprintln!` that drops its line when stderr is closed.
macro_rules! note {
    ($($t:tt)*) => {
        $crate::term::err(format_args!($($t)*))
    };
}
pub(crate) use note;

/// Writes one line to stdout, unless it was found closed (then it is from now on).
pub fn out(line: std::fmt::Arguments<'_>) {
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return;
    }
    if writeln!(std::io::stdout().lock(), "{line}").is_err() {
        STDOUT_CLOSED.store(true, Ordering::Relaxed);
    }
}

/// Writes one line to stderr; a closed stderr drops it.
pub fn err(line: std::fmt::Arguments<'_>) {
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// Whether a line could not be written to stdout.
pub fn stdout_closed() -> bool {
    STDOUT_CLOSED.load(Ordering::Relaxed) || std::io::stdout().flush().is_err()
}

/// How a command whose output is stdout ended: `end`, or [`End::Unread`] when stdout
/// closed before all of it was written.
pub fn end_of_printed(end: End) -> End {
    if stdout_closed() { End::Unread } else { end }
}

/// The exit status of an interruption: 128 + the first signal (130 for SIGINT).
pub fn interrupted_status() -> u8 {
    match SIGNAL.load(Ordering::Relaxed) {
        0 => 130,
        s => u8::try_from(128 + s).unwrap_or(130),
    }
}

/// What the handler does with signal `sig` arriving at `now`, given the first one.
#[derive(Debug, PartialEq, Eq)]
enum Action {
    /// The first: raise the interrupt.
    Interrupt,
    /// A repeat of the first within [`REPEAT`]: nothing.
    Same,
    /// A later one: quit at once.
    Quit,
}

fn action(first: Option<Instant>, now: Instant) -> Action {
    match first {
        None => Action::Interrupt,
        Some(at) if now.duration_since(at) < REPEAT => Action::Same,
        Some(_) => Action::Quit,
    }
}

/// Handles SIGINT and SIGTERM for the rest of the process (see the module's doc).
#[cfg(unix)]
pub fn handle_signals(stop: &Interrupt) {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = match signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) {
        Ok(s) => s,
        Err(e) => {
            note!("warning: SIGINT and SIGTERM will not write a partial output: {e}");
            return;
        }
    };
    let stop = stop.clone();
    std::thread::spawn(move || {
        let mut first = None;
        for sig in signals.forever() {
            match action(first, Instant::now()) {
                Action::Interrupt => {
                    first = Some(Instant::now());
                    SIGNAL.store(sig, Ordering::Relaxed);
                    stop.raise();
                    note!(
                        "interrupted: writing what was computed (a second signal, a second \
                         or more later, quits at once)"
                    );
                }
                Action::Same => {}
                Action::Quit => {
                    aftc_verify::outdir::abandon_all();
                    std::process::exit(i32::from(interrupted_status()));
                }
            }
        }
    });
}

/// Handles Ctrl-C (see the module's doc; no SIGTERM off Unix).
#[cfg(not(unix))]
pub fn handle_signals(stop: &Interrupt) {
    let stop = stop.clone();
    let first = std::sync::Mutex::new(None);
    let handler = move || {
        let mut first = first
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        match action(*first, Instant::now()) {
            Action::Interrupt => {
                *first = Some(Instant::now());
                stop.raise();
                note!("interrupted: writing what was computed");
            }
            Action::Same => {}
            Action::Quit => {
                aftc_verify::outdir::abandon_all();
                std::process::exit(130);
            }
        }
    };
    if let Err(e) = ctrlc::set_handler(handler) {
        note!("warning: Ctrl-C will not write a partial output: {e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_signal_soon_after_the_first_is_the_same_interrupt() {
        let t0 = Instant::now();
        assert_eq!(action(None, t0), Action::Interrupt);
        assert_eq!(
            action(Some(t0), t0 + Duration::from_millis(3)),
            Action::Same
        );
        assert_eq!(action(Some(t0), t0 + REPEAT), Action::Quit);
    }
}
