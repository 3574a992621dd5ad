//! The claim as an [`Objective`] for the falsifier, and the rigorous confirmation of a
//! counterexample: a point counts only if it lies in the domain and the claim fails there
//! on point intervals (so that rounding cannot fake a violation).

use super::Problem;
use super::tape::Tape;
use crate::interval::Interval;
use crate::sample::{self, Objective, SampleOutcome, SampleSettings};
use aftc_core::expr::ast::Rel;
use std::cell::{Cell, RefCell};

/// What sampling found.
#[derive(Clone, Debug, PartialEq)]
pub enum Sampling {
    /// A confirmed counterexample: the point (domain variables, in domain order).
    Counterexample {
        /// The point.
        x: Vec<f64>,
    },
    /// No confirmed violation.
    Clean(Summary),
}

/// The evidence of a clean sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Evaluations done.
    pub n: usize,
    /// Evaluations outside the assumptions (not evidence).
    pub infeasible: usize,
    /// Evaluations where f64 gave no finite value (overflow or 0/0 at extreme points; not
    /// evidence), and the first such point.
    pub nonfinite: (usize, Option<Vec<f64>>),
    /// The point of the smallest margin.
    pub worst: Vec<f64>,
    /// That margin (`rhs − lhs` for `<=`); negative only within rounding.
    pub worst_margin: f64,
}

/// Evaluations excluded from the evidence: outside the assumptions, or not finite in f64.
#[derive(Default)]
struct Excluded {
    infeasible: Cell<usize>,
    nonfinite: Cell<usize>,
    first_nonfinite: RefCell<Option<Vec<f64>>>,
}

struct ClaimObjective<'a> {
    p: &'a Problem,
    sides: Tape,
    excluded: Excluded,
}

impl Objective for ClaimObjective<'_> {
    fn n_vars(&self) -> usize {
        self.p.domain.vars.len()
    }

    /// The margin at the point: in f64 where it is clearly positive, otherwise the upper
    /// bound from point intervals (so a negative value is a violation that rounding cannot
    /// explain); `f64::MAX` (never the worst) where the point is excluded.
    fn margin(&self, c: &[f64]) -> f64 {
        let x = self.p.domain.point(c);
        let ex = &self.excluded;
        if !self.p.domain.assumptions_hold(&x) {
            ex.infeasible.set(ex.infeasible.get() + 1);
            return f64::MAX;
        }
        let v = self.sides.eval(&x);
        let m = self.p.oriented(v[0], v[1]);
        if m.is_finite() && m > 1e-9 * (v[0].abs() + v[1].abs()) {
            // Clearly no violation: the rigorous bound is not needed.
            return m;
        }
        let m = upper_margin(self.p, &self.sides, &x);
        if m.is_finite() {
            return m;
        }
        ex.nonfinite.set(ex.nonfinite.get() + 1);
        ex.first_nonfinite.borrow_mut().get_or_insert(x);
        f64::MAX
    }
}

/// The upper end of the margin's enclosure at the point `x` (NaN when not a number).
fn upper_margin(p: &Problem, sides: &Tape, x: &[f64]) -> f64 {
    let Ok(pt) = x
        .iter()
        .map(|&v| Interval::point(v))
        .collect::<Result<Vec<_>, _>>()
    else {
        return f64::NAN;
    };
    let v = sides.eval_interval(&pt);
    let m = match p.rel {
        Rel::Le | Rel::Lt => v[1] - v[0],
        Rel::Ge | Rel::Gt => v[0] - v[1],
    };
    if m.is_bounded() { m.hi() } else { f64::NAN }
}

/// Samples the claim's domain; see [`crate::sample::falsify`].
pub fn sample(p: &Problem, s: &SampleSettings) -> Result<Sampling, String> {
    let sides =
        Tape::new(&p.graph, &[p.lhs, p.rhs], &p.domain.syms()).map_err(|e| e.to_string())?;
    let obj = ClaimObjective {
        p,
        sides,
        excluded: Excluded::default(),
    };
    let out = sample::falsify(&obj, &p.domain.sample_bounds(), s).map_err(|e| e.to_string())?;
    let (c, margin, n) = match out {
        SampleOutcome::Falsified { point, margin } => (point, margin, s.n_samples),
        SampleOutcome::Sampled {
            n,
            worst_point,
            worst_margin,
        } => (worst_point, worst_margin, n),
        SampleOutcome::NonFinite { value, .. } => {
            return Err(format!("the falsifier met the margin {value}"));
        }
    };
    let x = p.domain.point(&c);
    let violated = margin < 0.0 || (p.strict() && margin == 0.0);
    if violated && confirm(p, &x) {
        let c = polish(p, &obj.sides, c);
        return Ok(Sampling::Counterexample {
            x: p.domain.point(&c),
        });
    }
    let ex = obj.excluded;
    Ok(Sampling::Clean(Summary {
        n,
        infeasible: ex.infeasible.get(),
        nonfinite: (ex.nonfinite.get(), ex.first_nonfinite.into_inner()),
        worst: x,
        worst_margin: margin,
    }))
}

/// Bisection steps of [`polish`].
const POLISH_STEPS: usize = 24;

/// A counterexample (in coordinates) moved towards the middle of the domain, first along the
/// segment to the middle, then coordinate by coordinate: to the middle when that still
/// breaks the claim, else halfway from the edge of the violation to the current point.
/// Only confirmed violations by more than a thousandth of the sides' size are kept: a
/// clear breaking point away from the open ends is easier to read and to trust.
fn polish(p: &Problem, sides: &Tape, mut c: Vec<f64>) -> Vec<f64> {
    // A clear violation: by more than a thousandth of the sides' size.
    let fails = |c: &[f64]| {
        let x = p.domain.point(c);
        let Ok(pt) = x
            .iter()
            .map(|&v| Interval::point(v))
            .collect::<Result<Vec<_>, _>>()
        else {
            return false;
        };
        let v = sides.eval_interval(&pt);
        let scale = v[0].mid().abs().max(v[1].mid().abs());
        let m = upper_margin(p, sides, &x);
        m < -1e-3 * scale && p.domain.assumptions_hold(&x) && p.domain.contains(&x)
    };
    if !fails(&c) {
        return c;
    }
    let mid: Vec<f64> = p.domain.sample_bounds().iter().map(middle).collect();
    let towards = |c: &[f64], t: f64, k: Option<usize>| -> Vec<f64> {
        (0..c.len())
            .map(|i| {
                if k.is_none_or(|k| k == i) {
                    mid[i] + t * (c[i] - mid[i])
                } else {
                    c[i]
                }
            })
            .collect()
    };
    for k in std::iter::once(None).chain((0..c.len()).map(Some)) {
        if fails(&towards(&c, 0.0, k)) {
            c = towards(&c, 0.0, k);
            continue;
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..POLISH_STEPS {
            let t = (lo + hi) / 2.0;
            if fails(&towards(&c, t, k)) {
                hi = t
            } else {
                lo = t
            }
        }
        // Halfway between the edge of the violation and the current point.
        let t = (hi + 1.0) / 2.0;
        if fails(&towards(&c, t, k)) {
            c = towards(&c, t, k);
        }
    }
    c
}

/// A middle point of a side (a finite point next to an infinite end).
fn middle(b: &sample::Bound) -> f64 {
    match (b.lo.is_finite(), b.hi.is_finite()) {
        (true, true) => b.lo + (b.hi - b.lo) / 2.0,
        (true, false) => b.lo + 1.0,
        (false, true) => b.hi - 1.0,
        (false, false) => 0.0,
    }
}

/// Whether `x` is in the domain and the claim fails there, on point intervals.
pub fn confirm(p: &Problem, x: &[f64]) -> bool {
    let Ok(tape) = Tape::new(&p.graph, &[p.lhs, p.rhs], &p.domain.syms()) else {
        return false;
    };
    let m = upper_margin(p, &tape, x);
    let fails = if p.strict() { m <= 0.0 } else { m < 0.0 };
    fails && p.domain.contains(x)
}
