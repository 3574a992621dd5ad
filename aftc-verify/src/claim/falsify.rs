//! The claim as an [`Objective`] for the falsifier, the rigorous confirmation of a
//! counterexample — a point counts only if it lies in the domain and the sign of the margin
//! there is certain: exact where the sides are rational functions, else on point intervals
//! with every constant enclosed — and the search for points where the claim is undefined.

use super::defined::{Need, Obligation};
use super::exact::{self, Value};
use super::inline::substitute;
use super::tape::{Tape, const_interval};
use super::{Counterexample, Problem};
use crate::interval::Interval;
use crate::sample::{self, Objective, SampleOutcome, SampleSettings};
use aftc_core::expr::ast::Rel;
use aftc_core::expr::{Id, Sym};
use num_traits::{Signed, Zero};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;

/// What sampling found.
#[derive(Clone, Debug, PartialEq)]
pub enum Sampling {
    /// A confirmed counterexample.
    Counterexample(Counterexample),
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

/// `lhs rel rhs` over the domain of `p`: the claim itself, or one of its definedness
/// conditions (`0 < g`).
struct ClaimObjective<'a> {
    p: &'a Problem,
    rel: Rel,
    ids: [Id; 2],
    /// Whether both sides are rational functions (exactly evaluable).
    rational: bool,
    /// Exact evaluations left (each costs big-number arithmetic).
    exact_left: Cell<usize>,
    sides: Tape,
    excluded: Excluded,
}

impl ClaimObjective<'_> {
    /// The exact margin at `x` where the sides are rational there, rounded to f64 with its
    /// sign kept (a violation of `1e-17` stays negative).
    fn exact_margin(&self, x: &[f64]) -> Option<f64> {
        let syms = self.p.domain.syms();
        let eval = |id| exact::eval(&self.p.graph, id, &syms, x);
        let (Value::Rat(l), Value::Rat(r)) = (eval(self.ids[0]), eval(self.ids[1])) else {
            return None;
        };
        let m = match self.rel {
            Rel::Le | Rel::Lt => r - l,
            Rel::Ge | Rel::Gt => l - r,
            Rel::Eq => -(r - l).abs(),
        };
        let v = aftc_core::expr::num::to_f64(&m).clamp(-f64::MAX, f64::MAX);
        let tiny = f64::from_bits(1);
        Some(if m.is_negative() {
            v.min(-tiny)
        } else if m.is_zero() {
            0.0
        } else {
            v.max(tiny)
        })
    }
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
        let m = oriented(self.rel, v[0], v[1]);
        if m.is_finite() && m > 1e-6 * (v[0].abs() + v[1].abs() + 1.0) {
            // Clearly no violation: the rigorous bounds are not needed.
            return m;
        }
        let (lo, hi) = margin_interval(self.rel, &self.sides, &x);
        let strict = matches!(self.rel, Rel::Lt | Rel::Gt);
        if lo.is_finite() && (lo > 0.0 || (lo == 0.0 && !strict)) {
            // Certainly no violation here.
            return m.max(lo);
        }
        // Not certain: the exact margin where the sides are rational, else the rigorous
        // upper bound (negative only where the claim certainly fails).
        if self.rational && self.exact_left.get() > 0 {
            self.exact_left.set(self.exact_left.get() - 1);
            if let Some(e) = self.exact_margin(&x) {
                return e;
            }
        }
        if hi.is_finite() {
            return hi;
        }
        ex.nonfinite.set(ex.nonfinite.get() + 1);
        ex.first_nonfinite.borrow_mut().get_or_insert(x);
        f64::MAX
    }
}

/// The most exact evaluations of one search (at the points whose margin is within
/// rounding of zero).
const MAX_EXACT: usize = 512;

fn oriented(rel: Rel, lhs: f64, rhs: f64) -> f64 {
    match rel {
        Rel::Le | Rel::Lt => rhs - lhs,
        Rel::Ge | Rel::Gt => lhs - rhs,
        Rel::Eq => -(rhs - lhs).abs(),
    }
}

/// The margin's enclosure at the point `x` (NaN ends when not a number).
fn margin_interval(rel: Rel, sides: &Tape, x: &[f64]) -> (f64, f64) {
    let Ok(pt) = x
        .iter()
        .map(|&v| Interval::point(v))
        .collect::<Result<Vec<_>, _>>()
    else {
        return (f64::NAN, f64::NAN);
    };
    let v = sides.eval_interval(&pt);
    let m = match rel {
        Rel::Le | Rel::Lt => v[1] - v[0],
        Rel::Ge | Rel::Gt => v[0] - v[1],
        Rel::Eq => -(v[1] - v[0]).abs(),
    };
    if m.is_bounded() {
        (m.lo(), m.hi())
    } else {
        (f64::NAN, f64::NAN)
    }
}

/// The upper end of the margin's enclosure at the point `x` (NaN when not a number).
fn upper_margin(rel: Rel, sides: &Tape, x: &[f64]) -> f64 {
    margin_interval(rel, sides, x).1
}

/// Samples the claim's domain; see [`crate::sample::falsify`].
pub fn sample(p: &Problem, s: &SampleSettings) -> Result<Sampling, String> {
    let (sides, rel) = ([p.lhs, p.rhs], p.rel);
    match search(p, sides, rel, s)? {
        Search::Breaks(c) => Ok(Sampling::Counterexample(
            confirmed(p, c).ok_or("internal: a point that breaks the claim did not re-check")?,
        )),
        Search::Clean(summary) => Ok(Sampling::Clean(summary)),
    }
}

/// What one search of the domain found.
enum Search {
    /// A point (domain variables) where `lhs rel rhs` fails with certain sign.
    Breaks(Vec<f64>),
    /// None.
    Clean(Summary),
}

/// Looks for a point of the domain where `sides[0] rel sides[1]` fails.
fn search(p: &Problem, sides: [Id; 2], rel: Rel, s: &SampleSettings) -> Result<Search, String> {
    let tape = Tape::new(&p.graph, &sides, &p.domain.syms()).map_err(|e| e.to_string())?;
    let obj = ClaimObjective {
        p,
        rel,
        ids: sides,
        rational: sides.iter().all(|&s| exact::is_rational(&p.graph, s)),
        exact_left: Cell::new(MAX_EXACT),
        sides: tape,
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
        SampleOutcome::NonFinite { point, .. } => (point, f64::NAN, s.n_samples),
    };
    let x = p.domain.point(&c);
    let strict = matches!(rel, Rel::Lt | Rel::Gt);
    let violated = margin < 0.0 || (strict && margin == 0.0);
    if violated && certainly_fails(p, sides, rel, &x) {
        let c = polish(p, sides, rel, &obj.sides, c);
        return Ok(Search::Breaks(p.domain.point(&c)));
    }
    let ex = obj.excluded;
    Ok(Search::Clean(Summary {
        n,
        infeasible: ex.infeasible.get(),
        nonfinite: (ex.nonfinite.get(), ex.first_nonfinite.into_inner()),
        worst: x,
        worst_margin: margin,
    }))
}

/// Whether `sides[0] rel sides[1]` fails at the domain point `x` with certain sign: in
/// exact arithmetic where the sides are rational there, else on point intervals.
fn certainly_fails(p: &Problem, sides: [Id; 2], rel: Rel, x: &[f64]) -> bool {
    if !p.domain.contains(x) {
        return false;
    }
    let strict = matches!(rel, Rel::Lt | Rel::Gt);
    let syms = p.domain.syms();
    let eval = |id| exact::eval(&p.graph, id, &syms, x);
    if let (Value::Rat(l), Value::Rat(r)) = (eval(sides[0]), eval(sides[1])) {
        let m = match rel {
            Rel::Le | Rel::Lt => r - l,
            Rel::Ge | Rel::Gt => l - r,
            Rel::Eq => -(r - l).abs(),
        };
        return m.is_negative() || (strict && m.is_zero());
    }
    let Ok(tape) = Tape::new(&p.graph, &sides, &syms) else {
        return false;
    };
    let m = upper_margin(rel, &tape, x);
    if strict { m <= 0.0 } else { m < 0.0 }
}

/// The counterexample at the domain point `x`, when the claim fails there with certain
/// sign or is undefined there (exactly); `None` otherwise.
pub fn confirmed(p: &Problem, x: Vec<f64>) -> Option<Counterexample> {
    if !p.domain.contains(&x) {
        return None;
    }
    let syms = p.domain.syms();
    let undefined = [p.lhs, p.rhs]
        .iter()
        .any(|&s| exact::eval(&p.graph, s, &syms, &x) == Value::Undefined);
    if !undefined && !certainly_fails(p, [p.lhs, p.rhs], p.rel, &x) {
        return None;
    }
    let (lhs, rhs) = p.eval_sides(&x);
    let exact_sides = [p.lhs, p.rhs].map(|s| exact::eval(&p.graph, s, &syms, &x));
    let margin = match exact_sides {
        _ if undefined => f64::NAN,
        // The exact margin where there is one: 1 − 1e-17 − 1 is −1e-17, not 0.
        [Value::Rat(l), Value::Rat(r)] => aftc_core::expr::num::to_f64(&match p.rel {
            Rel::Le | Rel::Lt => r - l,
            Rel::Ge | Rel::Gt => l - r,
            Rel::Eq => -(r - l).abs(),
        }),
        _ => p.oriented(lhs, rhs),
    };
    Some(Counterexample {
        margin,
        point: x,
        lhs,
        rhs,
        undefined: undefined.then(|| "a side is undefined here (a division by zero)".into()),
        exact: None,
    })
}

/// The falsifier's settings for a definedness condition: no local search (a condition
/// fails on a set the samples meet, or at an exact point they hit).
fn condition_settings(s: &SampleSettings) -> SampleSettings {
    SampleSettings {
        n_samples: s.n_samples / 4,
        local_starts: 1,
        local_search_iters: 64,
        ..s.clone()
    }
}

/// A point where the claim is undefined: a sample where a condition fails with certain
/// sign (`sqrt` of a negative, `ln` of a nonpositive number), a sample where a denominator
/// is exactly zero, or a denominator that takes both signs (it vanishes between them; the
/// point reported is where bisection brackets the zero).
pub fn undefined_point(
    p: &mut Problem,
    obligations: &[Obligation],
    s: &SampleSettings,
) -> Option<Counterexample> {
    let cs = condition_settings(s);
    for o in obligations {
        let what = o.describe(&p.graph);
        let zero = p.graph.int(0);
        let neg = p.graph.neg(o.g);
        let tries: Vec<([Id; 2], Rel)> = match o.need {
            Need::Positive => vec![([zero, o.g], Rel::Lt)],
            Need::Nonnegative => vec![([zero, o.g], Rel::Le)],
            Need::Nonzero => vec![([zero, o.g], Rel::Lt), ([zero, neg], Rel::Lt)],
        };
        let mut seen = Vec::new();
        for (sides, rel) in tries {
            let Ok(Search::Breaks(x)) = search(p, sides, rel, &cs) else {
                continue;
            };
            let exact_zero = |x: &[f64]| {
                exact::eval(&p.graph, o.g, &p.domain.syms(), x) == Value::Rat(crate::poly::int(0))
            };
            if o.need != Need::Nonzero || exact_zero(&x) {
                return Some(undefined_at(p, x, &what));
            }
            seen.push(x);
        }
        if let [a, b] = seen.as_slice() {
            if let Some(x) = bracket_zero(p, o.g, a, b) {
                return Some(undefined_at(
                    p,
                    x,
                    &format!("{what}: it changes sign, so it is 0 next to this point"),
                ));
            }
        }
    }
    None
}

fn undefined_at(p: &Problem, x: Vec<f64>, what: &str) -> Counterexample {
    let (lhs, rhs) = p.eval_sides(&x);
    Counterexample {
        point: x,
        lhs,
        rhs,
        margin: f64::NAN,
        undefined: Some(format!("undefined: the condition {what} fails")),
        exact: None,
    }
}

/// Bisection on the segment from `a` to `b` (domain points where `g` has opposite certain
/// signs) to the last pair of distinct f64 points, when `g` is continuous there (no jumps,
/// itself defined everywhere); the point on the side of `a`.
fn bracket_zero(p: &Problem, g: Id, a: &[f64], b: &[f64]) -> Option<Vec<f64>> {
    if p.graph.is_partial(g) || super::tape::has_jumps(&p.graph, g) {
        return None;
    }
    let syms = p.domain.syms();
    let tape = Tape::new(&p.graph, &[g], &syms).ok()?;
    let sign_at = |x: &[f64]| -> Option<bool> {
        let pt: Vec<Interval> = x
            .iter()
            .map(|&v| Interval::point(v).ok())
            .collect::<Option<_>>()?;
        let v = tape.eval_interval(&pt)[0];
        (v.lo() > 0.0)
            .then_some(true)
            .or((v.hi() < 0.0).then_some(false))
    };
    let sa = sign_at(a)?;
    if sign_at(b)? == sa {
        return None;
    }
    let at = |t: f64| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect() };
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = lo + (hi - lo) / 2.0;
        if mid <= lo || mid >= hi {
            break;
        }
        match sign_at(&at(mid)) {
            Some(s) if s == sa => lo = mid,
            Some(_) => hi = mid,
            None => return p.domain.contains(&at(mid)).then(|| at(mid)),
        }
    }
    let x = at(lo);
    p.domain.contains(&x).then_some(x)
}

/// Bisection steps of [`polish`].
const POLISH_STEPS: usize = 24;

/// A counterexample (in coordinates) moved towards the middle of the domain, first along the
/// segment to the middle, then coordinate by coordinate: to the middle when that still
/// breaks the claim, else halfway from the edge of the violation to the current point.
/// Only confirmed violations by more than a thousandth of the sides' size are kept: a
/// clear breaking point away from the open ends is easier to read and to trust.
fn polish(p: &Problem, ids: [Id; 2], rel: Rel, sides: &Tape, mut c: Vec<f64>) -> Vec<f64> {
    // A clear violation: by more than a thousandth of the sides' size (where the sides
    // overflow f64, a certain one).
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
        let m = upper_margin(rel, sides, &x);
        let clear = if m.is_nan() {
            certainly_fails(p, ids, rel, &x)
        } else {
            m < -1e-3 * scale
        };
        clear && p.domain.assumptions_hold(&x) && p.domain.contains(&x)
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

/// The most exact points evaluated.
const MAX_CORNERS: usize = 256;

/// A point of exact values where the claim fails with an exactly known margin: each
/// variable at a closed end (`1 + 1e-17`, `pi/2`: points no f64 sample can reach) or at 0
/// inside its side (where factors of margins vanish and a margin may touch zero: a strict
/// claim that holds everywhere else fails there).
pub fn exact_corner(p: &mut Problem) -> Option<Counterexample> {
    let n = p.domain.vars.len();
    if n >= usize::BITS as usize || (1usize << n) > MAX_CORNERS {
        return None;
    }
    let mut left = MAX_CORNERS;
    exact_points(p, &mut HashMap::new(), &mut Vec::new(), &mut left)
}

/// Depth-first over the variables' exact values (the ends of later variables may depend
/// on earlier ones), at most `left` points in all.
fn exact_points(
    p: &mut Problem,
    subst: &mut HashMap<Sym, Id>,
    ends: &mut Vec<Id>,
    left: &mut usize,
) -> Option<Counterexample> {
    let k = ends.len();
    if k == p.domain.vars.len() {
        *left = left.saturating_sub(1);
        return failing_at(p, subst, ends);
    }
    for e in exact_values(p, k, subst) {
        if *left == 0 {
            return None;
        }
        subst.insert(p.domain.vars[k].sym, e);
        ends.push(e);
        let found = exact_points(p, subst, ends, left);
        ends.pop();
        if found.is_some() {
            return found;
        }
    }
    subst.remove(&p.domain.vars[k].sym);
    None
}

/// The exact values tried for variable `k`: its closed finite constant ends, and 0 when it
/// lies strictly inside its side.
fn exact_values(p: &mut Problem, k: usize, subst: &HashMap<Sym, Id>) -> Vec<Id> {
    let v = p.domain.vars[k].clone();
    let (lo, hi) = (
        substitute(&mut p.graph, v.lo, subst),
        substitute(&mut p.graph, v.hi, subst),
    );
    let (lo_iv, hi_iv) = (const_interval(&p.graph, lo), const_interval(&p.graph, hi));
    // An end is a point of the domain only where its side is not empty there.
    let closed = !v.lo_open && !v.hi_open;
    let ordered = match (p.graph.as_rat(lo), p.graph.as_rat(hi)) {
        (Some(a), Some(b)) => a < b || (a == b && closed),
        _ => lo_iv.hi() < hi_iv.lo(),
    };
    let mut out = Vec::new();
    for (e, open) in [(lo, v.lo_open), (hi, v.hi_open)] {
        let exact = p.graph.is_constant(e) && const_interval(&p.graph, e).is_bounded();
        if ordered && !open && exact && !out.contains(&e) {
            out.push(e);
        }
    }
    if lo_iv.hi() < 0.0 && 0.0 < hi_iv.lo() {
        out.push(p.graph.int(0));
    }
    out
}

/// The counterexample at the exact point `subst` (values `ends`), if the claim fails there.
fn failing_at(p: &mut Problem, subst: &HashMap<Sym, Id>, ends: &[Id]) -> Option<Counterexample> {
    let margin = p.margin_expr();
    let m = substitute(&mut p.graph, margin, subst);
    let fails = match p.graph.as_rat(m) {
        Some(r) => r.is_negative() || (p.strict() && r.is_zero()),
        None => return None,
    };
    let kept = p.domain.assume.clone().iter().all(|a| {
        let g = substitute(&mut p.graph, a.g, subst);
        p.graph
            .as_rat(g)
            .is_some_and(|r| r.is_positive() || (!a.strict && r.is_zero()))
    });
    if !fails || !kept {
        return None;
    }
    let point: Vec<f64> = ends.iter().map(|&e| p.graph.eval(e, &|_| None)).collect();
    let (lhs, rhs) = p.eval_sides(&point);
    Some(Counterexample {
        margin: p.graph.as_num(m).unwrap_or(f64::NAN),
        lhs,
        rhs,
        undefined: None,
        exact: Some(ends.iter().map(|&e| p.graph.print(e)).collect()),
        point,
    })
}
