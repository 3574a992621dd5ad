//! Budgets of time and memory for one claim's verification.
//!
//! [`scope`] runs a verification with a [`Budget`] active on the current thread. Every
//! enumeration that can grow (fact products, Handelman pairs, Gram bases, Bernstein
//! tensors and patches, interval boxes, polynomial products, samples) calls [`reserve`]
//! with the size of what it is about to allocate *before* allocating it, and the long loops
//! call [`check`]. When either limit is passed the claim ends `inconclusive`, naming the
//! step that ran out, instead of running on or taking the machine's memory.
//!
//! ```
//! use aftc_verify::budget::{self, Budget};
//! let tight = Budget { seconds: 10.0, memory_mb: 1.0 };
//! let ((), out) = budget::scope(tight, || {
//!     assert!(budget::reserve("a table", 1 << 30, 8).is_err());
//! });
//! assert!(out.unwrap().to_string().contains("a table"));
//! ```

use aftc_core::sim::Interrupt;
use serde::Serialize;
use std::cell::RefCell;
use std::fmt;
use std::time::{Duration, Instant};

/// The most one claim may take: wall-clock seconds, and megabytes for any one structure the
/// verifier builds (an estimate made before allocating it).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Budget {
    /// Wall-clock time, seconds.
    pub seconds: f64,
    /// Memory, megabytes (10^6 bytes).
    pub memory_mb: f64,
}

impl Default for Budget {
    fn default() -> Self {
        Budget {
            seconds: 20.0,
            memory_mb: 2000.0,
        }
    }
}

impl Budget {
    /// This budget with what `spec` sets replaced.
    pub fn with(self, spec: &aftc_core::spec::BudgetSpec) -> Budget {
        Budget {
            seconds: spec.seconds.unwrap_or(self.seconds),
            memory_mb: spec.memory_mb.unwrap_or(self.memory_mb),
        }
    }

    /// The budget as written on the command line (`"5s, 500MB"`; what is not given keeps
    /// its value in `self`).
    ///
    /// # Errors
    /// A message naming the part that is not a positive number with a unit.
    pub fn parse(&self, text: &str) -> Result<Budget, String> {
        aftc_core::spec::BudgetSpec::parse(text).map(|s| self.with(&s))
    }
}

/// What ran out, and where.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Exhausted {
    /// The step that stopped.
    pub what: String,
    /// Whether it stopped because the scope's [`Interrupt`] was raised (not for want of
    /// time or memory).
    pub interrupted: bool,
}

impl fmt::Display for Exhausted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.what)
    }
}

struct Active {
    deadline: Instant,
    bytes: u128,
    budget: Budget,
    first: Option<Exhausted>,
    stop: Interrupt,
}

thread_local! {
    static ACTIVE: RefCell<Option<Active>> = const { RefCell::new(None) };
}

/// Runs `f` with `budget` active on this thread; returns its value and the first
/// exhaustion met (if any). Scopes nest: the inner one is active inside, and ends when the
/// outer one's [`Interrupt`] is raised.
pub fn scope<T>(budget: Budget, f: impl FnOnce() -> T) -> (T, Option<Exhausted>) {
    let stop = ACTIVE.with(|a| a.borrow().as_ref().map(|a| a.stop.clone()));
    scope_until(budget, &stop.unwrap_or_default(), f)
}

/// [`scope`] that also ends when `stop` is raised (e.g. on SIGINT): the next check then
/// fails, naming the step that was running.
pub fn scope_until<T>(
    budget: Budget,
    stop: &Interrupt,
    f: impl FnOnce() -> T,
) -> (T, Option<Exhausted>) {
    let secs = Duration::try_from_secs_f64(budget.seconds).unwrap_or(Duration::MAX);
    let active = Active {
        deadline: Instant::now().checked_add(secs).unwrap_or_else(far_future),
        bytes: (budget.memory_mb * 1e6) as u128,
        budget,
        first: None,
        stop: stop.clone(),
    };
    let outer = ACTIVE.with(|a| a.borrow_mut().replace(active));
    let value = f();
    let inner = ACTIVE.with(|a| std::mem::replace(&mut *a.borrow_mut(), outer));
    (value, inner.and_then(|a| a.first))
}

fn far_future() -> Instant {
    Instant::now() + Duration::from_secs(1 << 32)
}

fn record(what: String, interrupted: bool) -> Exhausted {
    let e = Exhausted { what, interrupted };
    ACTIVE.with(|a| {
        if let Some(a) = a.borrow_mut().as_mut() {
            a.first.get_or_insert_with(|| e.clone());
        }
    });
    e
}

/// An error when the active budget's time has passed or its [`Interrupt`] was raised
/// (`Ok` outside any scope).
///
/// # Errors
/// [`Exhausted`] naming `what` was running.
pub fn check_at(what: &str) -> Result<(), Exhausted> {
    let (stopped, over) = ACTIVE.with(|a| {
        a.borrow().as_ref().map_or((false, None), |a| {
            let over = (Instant::now() > a.deadline).then_some(a.budget.seconds);
            (a.stop.is_raised(), over)
        })
    });
    match (stopped, over) {
        (true, _) => Err(record(format!("interrupted in {what}"), true)),
        (false, Some(s)) => Err(record(
            format!("time budget of {s} s exhausted in {what}"),
            false,
        )),
        (false, None) => Ok(()),
    }
}

/// Wall-clock seconds left of the active budget (0 once it has passed, `f64::INFINITY`
/// outside any scope): the time limit of a solver call that cannot be interrupted from
/// outside, such as clarabel's; 0 also once the scope's [`Interrupt`] is raised.
pub fn seconds_left() -> f64 {
    ACTIVE.with(|a| {
        a.borrow()
            .as_ref()
            .map_or(f64::INFINITY, |a| match a.stop.is_raised() {
                true => 0.0,
                false => a
                    .deadline
                    .saturating_duration_since(Instant::now())
                    .as_secs_f64(),
            })
    })
}

/// The active budget with `fraction` of its time left (its memory as it is): the budget of
/// a first attempt that must leave time for a second. Outside any scope, unlimited time.
pub fn share(fraction: f64) -> Budget {
    let memory_mb = ACTIVE.with(|a| {
        a.borrow()
            .as_ref()
            .map_or(f64::INFINITY, |a| a.budget.memory_mb)
    });
    Budget {
        seconds: seconds_left() * fraction,
        memory_mb,
    }
}

/// [`check_at`] for a step that needs no name.
///
/// # Errors
/// [`Exhausted`] when the time has passed.
pub fn check() -> Result<(), Exhausted> {
    check_at("the verifier")
}

/// Whether the active budget has been exhausted anywhere (time or memory).
pub fn exhausted() -> bool {
    let _ = check();
    ACTIVE.with(|a| a.borrow().as_ref().is_some_and(|a| a.first.is_some()))
}

/// Asks for `items · bytes_each` bytes for `what` before it is allocated.
///
/// # Errors
/// [`Exhausted`] when that exceeds the active memory budget or the time has passed.
pub fn reserve(what: &str, items: u128, bytes_each: u128) -> Result<(), Exhausted> {
    check_at(what)?;
    let need = items.saturating_mul(bytes_each);
    let over = ACTIVE.with(|a| {
        a.borrow()
            .as_ref()
            .and_then(|a| (need > a.bytes).then_some(a.budget.memory_mb))
    });
    match over {
        Some(mb) => Err(record(
            format!(
                "memory budget of {mb} MB exhausted: {what} would need about {} MB",
                need / 1_000_000
            ),
            false,
        )),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_runs_out_and_is_reported_once() {
        let b = Budget {
            seconds: 0.0,
            memory_mb: 1.0,
        };
        let ((), out) = scope(b, || {
            std::thread::sleep(Duration::from_millis(2));
            assert!(check_at("the test loop").is_err());
            assert!(exhausted());
        });
        assert!(out.unwrap().what.contains("the test loop"));
        assert!(check().is_ok() && !exhausted(), "outside any scope");
    }

    #[test]
    fn a_raised_interrupt_ends_the_scope_and_its_inner_scopes() {
        let stop = Interrupt::default();
        let ((), out) = scope_until(Budget::default(), &stop, || {
            assert!(check().is_ok() && seconds_left() > 1.0);
            stop.raise();
            let ((), inner) = scope(Budget::default(), || {
                assert!(check_at("an inner step").is_err());
                assert_eq!(seconds_left(), 0.0);
            });
            assert!(inner.is_some_and(|e| e.interrupted));
            assert!(check_at("the outer step").is_err());
        });
        let out = out.unwrap();
        assert!(out.interrupted && out.what == "interrupted in the outer step");
    }

    #[test]
    fn budgets_parse_with_units() {
        let d = Budget::default();
        assert_eq!(
            d.parse("5s, 500MB").unwrap(),
            Budget {
                seconds: 5.0,
                memory_mb: 500.0
            }
        );
        assert_eq!(d.parse("250ms").unwrap().seconds, 0.25);
        assert_eq!(d.parse("2GB").unwrap().memory_mb, 2000.0);
        assert!(d.parse("5").is_err() && d.parse("-1s").is_err() && d.parse("3h").is_err());
    }
}
