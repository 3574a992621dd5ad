//! Budgets of time, memory and steps for one claim's verification.
//!
//! [`scope`] runs a verification with a [`Budget`] active on the current thread. Every
//! enumeration that can grow (fact products, Handelman pairs, Gram bases, Bernstein
//! tensors and patches, interval boxes, polynomial products, samples) calls [`reserve`]
//! with the size of what it is about to allocate *before* allocating it, and the long loops
//! call [`check`]. When a limit is passed the claim ends `inconclusive`, naming the step
//! that ran out, instead of running on or taking the machine's memory.
//!
//! Each of those calls is one **step**. A step budget measures work in a unit that does not
//! depend on the machine's speed or load: the same claim with the same step budget ends
//! the same way on any machine (the soundness suite relies on it). Steps of an inner scope
//! count in the scopes around it, and an inner scope has at most the steps its outer scope
//! has left.
//!
//! ```
//! use aftc_verify::budget::{self, Budget};
//! let tight = Budget { memory_mb: 1.0, ..Budget::default() };
//! let ((), out) = budget::scope(tight, || {
//!     assert!(budget::reserve("a table", 1 << 30, 8).is_err());
//! });
//! assert!(out.unwrap().to_string().contains("a table"));
//! let few = Budget { steps: 3, ..Budget::default() };
//! let (used, out) = budget::scope(few, || {
//!     while budget::check_at("a loop").is_ok() {}
//!     budget::steps_used()
//! });
//! assert_eq!(used, 4);
//! assert!(out.unwrap().to_string().contains("step budget of 3"));
//! ```

use aftc_core::sim::Interrupt;
use serde::Serialize;
use std::cell::RefCell;
use std::fmt;
use std::time::{Duration, Instant};

/// The most one claim may take: wall-clock seconds, megabytes for any one structure the
/// verifier builds (an estimate made before allocating it), and steps.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Budget {
    /// Wall-clock time, seconds.
    pub seconds: f64,
    /// Memory, megabytes (10^6 bytes).
    pub memory_mb: f64,
    /// Steps: calls of [`check_at`], [`check`] and [`reserve`], the ones made after the
    /// budget ran out included (`u64::MAX`, the default: no limit).
    pub steps: u64,
}

impl Default for Budget {
    fn default() -> Self {
        Budget {
            seconds: 20.0,
            memory_mb: 2000.0,
            steps: u64::MAX,
        }
    }
}

impl Budget {
    /// This budget with what `spec` sets replaced (a spec sets no steps).
    pub fn with(self, spec: &aftc_core::spec::BudgetSpec) -> Budget {
        Budget {
            seconds: spec.seconds.unwrap_or(self.seconds),
            memory_mb: spec.memory_mb.unwrap_or(self.memory_mb),
            steps: self.steps,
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
    /// The most steps, the outer scope's remaining ones included.
    steps: u64,
    used: u64,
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
    let outer_left = ACTIVE.with(|a| {
        a.borrow()
            .as_ref()
            .map_or(u64::MAX, |a| a.steps.saturating_sub(a.used))
    });
    let active = Active {
        deadline: Instant::now().checked_add(secs).unwrap_or_else(far_future),
        bytes: (budget.memory_mb * 1e6) as u128,
        budget,
        steps: budget.steps.min(outer_left),
        used: 0,
        first: None,
        stop: stop.clone(),
    };
    let mut outer = ACTIVE.with(|a| a.borrow_mut().replace(active));
    let value = f();
    let inner = ACTIVE.with(|a| a.borrow_mut().take());
    if let (Some(o), Some(i)) = (outer.as_mut(), inner.as_ref()) {
        o.used = o.used.saturating_add(i.used);
    }
    ACTIVE.with(|a| *a.borrow_mut() = outer);
    (value, inner.and_then(|a| a.first))
}

/// The steps taken so far in the active scope, those of the scopes that ran inside it
/// included (0 outside any scope).
pub fn steps_used() -> u64 {
    ACTIVE.with(|a| a.borrow().as_ref().map_or(0, |a| a.used))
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

/// One step: an error when the active budget's steps or time have run out or its
/// [`Interrupt`] was raised (`Ok` outside any scope).
///
/// # Errors
/// [`Exhausted`] naming `what` was running.
pub fn check_at(what: &str) -> Result<(), Exhausted> {
    let (stopped, over, steps) = ACTIVE.with(|a| {
        a.borrow_mut().as_mut().map_or((false, None, None), |a| {
            a.used = a.used.saturating_add(1);
            let over = (Instant::now() > a.deadline).then_some(a.budget.seconds);
            let steps = (a.used > a.steps).then_some(a.steps);
            (a.stop.is_raised(), over, steps)
        })
    });
    match (stopped, over, steps) {
        (true, _, _) => Err(record(format!("interrupted in {what}"), true)),
        (false, _, Some(n)) => Err(record(
            format!("step budget of {n} steps exhausted in {what}"),
            false,
        )),
        (false, Some(s), None) => Err(record(
            format!("time budget of {s} s exhausted in {what}"),
            false,
        )),
        (false, None, None) => Ok(()),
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

/// The active budget with `fraction` of its time and steps left (its memory as it is): the budget of
/// a first attempt that must leave time for a second. Outside any scope, unlimited time.
pub fn share(fraction: f64) -> Budget {
    let (memory_mb, steps_left) = ACTIVE.with(|a| {
        a.borrow().as_ref().map_or((f64::INFINITY, u64::MAX), |a| {
            (a.budget.memory_mb, a.steps.saturating_sub(a.used))
        })
    });
    Budget {
        seconds: seconds_left() * fraction,
        memory_mb,
        // Steps as time: a step budget (deterministic) is shared the same way.
        steps: if steps_left == u64::MAX {
            u64::MAX
        } else {
            (steps_left as f64 * fraction) as u64
        },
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

/// Asks for `items · bytes_each` bytes for `what` before it is allocated (one step).
///
/// # Errors
/// [`Exhausted`] when that exceeds the active memory budget, or the steps or the time
/// have run out.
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
            ..Budget::default()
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
    fn steps_run_out_the_same_way_every_time_and_count_outwards() {
        let run = || {
            let b = Budget {
                steps: 10,
                ..Budget::default()
            };
            scope(b, || {
                let ((), inner) = scope(Budget::default(), || {
                    for _ in 0..4 {
                        assert!(check_at("an inner step").is_ok());
                    }
                });
                assert!(inner.is_none() && steps_used() == 4);
                let tight = Budget {
                    steps: 100,
                    ..Budget::default()
                };
                // At most the 6 steps the outer scope has left.
                let (n, inner) = scope(tight, || (0..).take_while(|_| check().is_ok()).count());
                assert_eq!(n, 6);
                assert!(inner.unwrap().what.contains("step budget of 6 steps"));
                (steps_used(), check_at("the outer step").is_err())
            })
        };
        let ((used, over), out) = run();
        assert_eq!((used, over), (11, true));
        assert!(out.unwrap().what.contains("the outer step"));
        assert_eq!(run().0, (used, over));
        assert_eq!(steps_used(), 0, "outside any scope");
    }

    #[test]
    fn budgets_parse_with_units() {
        let d = Budget::default();
        assert_eq!(
            d.parse("5s, 500MB").unwrap(),
            Budget {
                seconds: 5.0,
                memory_mb: 500.0,
                ..d
            }
        );
        assert_eq!(d.parse("250ms").unwrap().seconds, 0.25);
        assert_eq!(d.parse("2GB").unwrap().memory_mb, 2000.0);
        assert!(d.parse("5").is_err() && d.parse("-1s").is_err() && d.parse("3h").is_err());
    }
}
