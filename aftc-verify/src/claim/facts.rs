//! The facts the sign analysis may use: signs of the variables and atoms, the ends of the
//! intervals, the kept assumptions, and the ranges of atoms (`|x| >= ±x`, `|tanh| < 1`,
//! `min(…) <= each argument`).

use super::domain::Domain;
use super::frac::Algebra;
use super::sign::{Fact, Prover, Sign};
use super::tape::Tape;
use super::tape::const_interval;
use crate::interval::Interval;
use crate::interval::round::next_up;
use crate::poly::Poly;
use crate::poly::{Rat, int};
use aftc_core::expr::num::{format_rat, to_f64};
use aftc_core::expr::{Builtin, Callee, Constant, Graph, Id, Node};
use std::f64::consts::FRAC_PI_2;

/// The longest atom text shown in reports.
const ATOM_TEXT: usize = 48;

fn sign_text(name: &str, s: Sign) -> String {
    let rel = match (s.neg, s.zero, s.pos) {
        (false, false, true) => "> 0",
        (false, true, true) => ">= 0",
        (true, false, false) => "< 0",
        (true, true, false) => "<= 0",
        (false, true, false) => "= 0",
        _ => "of unknown sign",
    };
    format!("{name} {rel}")
}

fn short(g: &Graph, id: Id) -> String {
    let t = g.print(id);
    if t.chars().count() > ATOM_TEXT {
        format!("{}…", t.chars().take(ATOM_TEXT).collect::<String>())
    } else {
        t
    }
}

/// A polynomial fact `poly >= 0` (`> 0`).
fn fact(poly: Poly, strict: bool, what: String) -> Fact {
    Fact { poly, strict, what }
}

/// The prover over the claim's variables and the algebra's atoms.
pub fn x_prover(alg: &mut Algebra<'_>, d: &Domain) -> Prover {
    let n = alg.n_vars();
    let syms = d.syms();
    let names = d.names();
    let mut signs = Vec::with_capacity(n);
    let mut hull = Vec::with_capacity(n);
    let mut what = Vec::with_capacity(n);
    for (v, name) in d.vars.iter().zip(&names) {
        let s = Sign::of(v.hull, v.lo_open, v.hi_open);
        signs.push(s);
        hull.push(v.hull);
        what.push(sign_text(name, s));
    }
    for k in 0..alg.atoms.len() {
        let a = alg.atoms[k];
        let iv = Tape::new(alg.graph(), &[a], &syms).map_or(Interval::ENTIRE, |t| {
            t.eval_interval(&d.vars.iter().map(|v| v.hull).collect::<Vec<_>>())[0]
        });
        let s = intersect(
            Sign::of(iv, false, false),
            structural_sign(alg.graph(), a, d),
        );
        let text = short(alg.graph(), a);
        signs.push(s);
        hull.push(iv);
        what.push(sign_text(&text, s));
    }
    let mut facts = end_facts(alg, d);
    for a in &d.assume {
        if let Some(p) = alg.frac(a.g).and_then(|f| f.as_poly(n)) {
            facts.push(fact(p, a.strict, format!("assumption {}", a.text)));
        }
    }
    let mut prover = Prover::new(signs, hull, what, facts);
    prover.trig = alg.sine_cosine_pairs().to_vec();
    for k in 0..alg.atoms.len() {
        let more = atom_facts(alg, &mut prover, k);
        prover.facts.extend(more);
    }
    prover
}

/// A rational form `x / w` of `e` with `w > 0` on the domain (`w = 1` for a polynomial):
/// the denominator's sign, proven by `prover`, is multiplied into both.
fn ratio(alg: &mut Algebra<'_>, prover: &mut Prover, e: Id) -> Option<(Poly, Poly)> {
    let n = alg.n_vars();
    let f = alg.frac(e)?;
    if let Some(p) = f.as_poly(n) {
        return Some((p, Poly::one(n)));
    }
    let (den, num) = alg.single(&f);
    let mut negative = false;
    for &(k, e) in &den {
        let factor = alg.factors[k].clone();
        let (positive, _) = prover.nonzero(&factor)?;
        negative ^= !positive && e % 2 == 1;
    }
    let w = alg.expand(&den);
    Some(if negative {
        (num.negated(), w.negated())
    } else {
        (num, w)
    })
}

/// `x − lo >= 0` and `hi − x >= 0` for every polynomial end.
fn end_facts(alg: &mut Algebra<'_>, d: &Domain) -> Vec<Fact> {
    let n = alg.n_vars();
    let mut out = Vec::new();
    for (k, v) in d.vars.iter().enumerate() {
        let x = Poly::var(k, n);
        for (end, open, upper) in [(v.lo, v.lo_open, false), (v.hi, v.hi_open, true)] {
            let Some(e) = alg.frac(end).and_then(|f| f.as_poly(n)) else {
                continue;
            };
            let (poly, rel) = if upper {
                (e.sub(&x), if open { "<" } else { "<=" })
            } else {
                (x.sub(&e), if open { ">" } else { ">=" })
            };
            let text = format!("{} {rel} {} (domain)", v.name, alg.graph().print(end));
            out.push(fact(poly, open, text));
        }
    }
    out
}

/// The leaves of nested calls of `f` (`min(a, min(b, c))` has leaves `a, b, c`).
fn leaves(g: &Graph, id: Id, f: Builtin, out: &mut Vec<Id>) {
    match g.node(id) {
        Node::Call(Callee::Builtin(b), args) if *b == f => {
            for &a in args.iter() {
                leaves(g, a, f, out);
            }
        }
        _ => out.push(id),
    }
}

/// What the kind of atom `k` implies (a `sqrt` atom's square is also recorded in
/// `prover`'s roots).
fn atom_facts(alg: &mut Algebra<'_>, prover: &mut Prover, k: usize) -> Vec<Fact> {
    let n = alg.n_vars();
    let var = alg.n_claim_vars() + k;
    let a = Poly::var(var, n);
    let one = Poly::one(n);
    let node = alg.graph().node(alg.atoms[k]).clone();
    let text = short(alg.graph(), alg.atoms[k]);
    let Node::Call(Callee::Builtin(b), args) = node else {
        return Vec::new();
    };
    let arg = ratio(alg, prover, args[0]);
    if let (Builtin::Sqrt, Some((x, w))) = (b, &arg) {
        prover.roots.push((var, x.clone(), w.clone()));
    }
    let mut out = Vec::new();
    if let Some((x, w)) = &arg {
        out = elementary_facts(b, &a, x, w, &text);
        if b == Builtin::Ln {
            out.extend(log_side_facts(prover, &a, x, w, &text));
        }
        if let Some(pi) = pi_atom(alg) {
            out.extend(angle_facts(prover, b, var, (x, w), &pi, &text));
        }
    }
    let range = match b {
        Builtin::Tanh | Builtin::Sign | Builtin::Sin | Builtin::Cos => {
            let strict = b == Builtin::Tanh;
            vec![
                fact(one.sub(&a), strict, format!("{text} <= 1")),
                fact(one.add(&a), strict, format!("{text} >= -1")),
            ]
        }
        Builtin::Abs => match alg.frac(args[0]).and_then(|f| f.as_poly(n)) {
            Some(x) => {
                let arg = short(alg.graph(), args[0]);
                vec![
                    fact(a.sub(&x), false, format!("{text} >= {arg}")),
                    fact(a.add(&x), false, format!("{text} >= -({arg})")),
                ]
            }
            None => Vec::new(),
        },
        Builtin::Min | Builtin::Max => {
            let mut ls = Vec::new();
            leaves(alg.graph(), alg.atoms[k], b, &mut ls);
            ls.into_iter()
                .filter_map(|l| {
                    let lp = alg.frac(l)?.as_poly(n)?;
                    let lt = short(alg.graph(), l);
                    Some(if b == Builtin::Min {
                        fact(lp.sub(&a), false, format!("min(…) <= {lt}"))
                    } else {
                        fact(a.sub(&lp), false, format!("max(…) >= {lt}"))
                    })
                })
                .collect()
        }
        Builtin::Atan2 => match pi_atom(alg) {
            Some(pi) => vec![
                fact(pi.sub(&a), false, format!("{text} <= pi")),
                fact(pi.add(&a), false, format!("{text} >= -pi")),
            ],
            None => Vec::new(),
        },
        _ => Vec::new(),
    };
    out.extend(range);
    out
}

/// What the range of an angle `x / w` (`w > 0`), proven against the atom `pi`, gives its
/// `sin`, `cos` or `tan` (the atom, variable `var`): `cos > 0` for `|arg| < π/2`, `sin > 0`
/// for `0 < arg < π` (`< 0` mirrored), `tan arg >= arg >= 0` for `0 <= arg < π/2` (mirrored).
/// Signs go into `prover`'s variable signs; the `tan` bounds are returned as facts.
fn angle_facts(
    prover: &mut Prover,
    b: Builtin,
    var: usize,
    (x, w): (&Poly, &Poly),
    pi: &Poly,
    text: &str,
) -> Vec<Fact> {
    if !matches!(b, Builtin::Sin | Builtin::Cos | Builtin::Tan) {
        return Vec::new();
    }
    let two = Poly::constant(Rat::from_integer(2.into()), x.n_vars());
    let mut holds = |p: Poly, strict: bool| prover.prove(&p, strict).is_some();
    let (pw, x2) = (pi.mul(w), two.mul(x));
    let (up, down) = (
        holds(x.clone(), b == Builtin::Sin),
        holds(x.negated(), b == Builtin::Sin),
    );
    let (half_hi, half_lo) = (holds(pw.sub(&x2), true), holds(pw.add(&x2), true));
    let (pi_hi, pi_lo) = (holds(pw.sub(x), true), holds(pw.add(x), true));
    let a = Poly::var(var, x.n_vars());
    let mut set = |s: Sign, why: &str| {
        prover.signs[var] = s;
        prover.sign_what[var] = sign_text(&format!("{text} ({why})"), s);
    };
    match b {
        Builtin::Cos if half_hi && half_lo => set(Sign::POS, "|arg| < pi/2"),
        Builtin::Sin if up && pi_hi => set(Sign::POS, "0 < arg < pi"),
        Builtin::Sin if down && pi_lo => set(Sign::of_num(&int(-1)), "-pi < arg < 0"),
        Builtin::Tan if up && half_hi => {
            return vec![fact(
                a.mul(w).sub(x),
                false,
                format!("{text} >= arg >= 0 (0 <= arg < pi/2)"),
            )];
        }
        Builtin::Tan if down && half_lo => {
            return vec![fact(
                x.sub(&a.mul(w)),
                false,
                format!("{text} <= arg <= 0 (-pi/2 < arg <= 0)"),
            )];
        }
        _ => {}
    }
    Vec::new()
}

/// The polynomial variable of the atom `pi`, if the claim has it.
fn pi_atom(alg: &Algebra<'_>) -> Option<Poly> {
    let n = alg.n_vars();
    (0..alg.atoms.len())
        .find(|&k| *alg.graph().node(alg.atoms[k]) == Node::Const(Constant::Pi))
        .map(|k| Poly::var(alg.n_claim_vars() + k, n))
}

/// Inequalities of an elementary function `f` whose value is the variable `a`, at an
/// argument `x / w` (`w > 0`): `cos x >= 1 − x²/2`, `sin² x <= x²`, `exp x >= 1 + x`,
/// `ln x <= x − 1` and `x ln x >= x − 1` (`x > 0`, which the claim's definedness gives),
/// `x·tanh x >= 0`, each multiplied by the power of `w` that clears it.
fn elementary_facts(f: Builtin, a: &Poly, x: &Poly, w: &Poly, text: &str) -> Vec<Fact> {
    let n = a.n_vars();
    let one = Poly::one(n);
    let half = Poly::constant(Rat::new(1.into(), 2.into()), n);
    // Σ_j c_j·arg^j, cleared: Σ_j c_j·x^j·w^(deg − j).
    let cleared = |c: &[Poly]| {
        let deg = c.len() - 1;
        c.iter().enumerate().fold(Poly::zero(n), |acc, (j, cj)| {
            acc.add(&cj.mul(&x.pow(j as u32)).mul(&w.pow((deg - j) as u32)))
        })
    };
    let zero = Poly::zero(n);
    let facts: Vec<(Vec<Poly>, String)> = match f {
        Builtin::Cos => vec![(
            vec![a.sub(&one), zero, half],
            format!("{text} >= 1 - (arg)^2/2"),
        )],
        Builtin::Sin => vec![(
            vec![a.pow(2).negated(), zero, one],
            format!("{text}^2 <= (arg)^2"),
        )],
        Builtin::Exp => vec![(
            vec![a.sub(&one), one.negated()],
            format!("{text} >= 1 + arg"),
        )],
        Builtin::Ln => vec![
            (
                vec![one.add(a).negated(), one.clone()],
                format!("{text} <= arg - 1"),
            ),
            (
                vec![one.clone(), a.sub(&one)],
                format!("arg*{text} >= arg - 1"),
            ),
        ],
        Builtin::Tanh => vec![(vec![zero, a.clone()], format!("arg*{text} >= 0"))],
        _ => Vec::new(),
    };
    facts
        .into_iter()
        .map(|(c, what)| fact(cleared(&c), false, what))
        .collect()
}

/// The bounds of `a = ln(x / w)` on the side of 1 where the domain keeps its argument:
/// for `arg >= 1`, `2(arg − 1)/(arg + 1) <= ln arg <= (arg² − 1)/(2 arg)`, reversed for
/// `arg <= 1` (equal at 1 to second order, so strict claims away from it can use them).
fn log_side_facts(prover: &mut Prover, a: &Poly, x: &Poly, w: &Poly, text: &str) -> Vec<Fact> {
    let above = if prover.prove(&x.sub(w), false).is_some() {
        true
    } else if prover.prove(&w.sub(x), false).is_some() {
        false
    } else {
        return Vec::new();
    };
    let two = Poly::constant(Rat::from_integer(2.into()), a.n_vars());
    // (x² − w²) − 2xw·a >= 0 and (x + w)·a − 2(x − w) >= 0 above 1.
    let upper = x.pow(2).sub(&w.pow(2)).sub(&two.mul(x).mul(w).mul(a));
    let lower = x.add(w).mul(a).sub(&two.mul(&x.sub(w)));
    let (side, rel) = if above { (1, ">=") } else { (-1, "<=") };
    let scale = |p: Poly| if side > 0 { p } else { p.negated() };
    vec![
        fact(
            scale(upper),
            false,
            format!("{text} <= (arg^2 - 1)/(2 arg), arg {rel} 1"),
        ),
        fact(
            scale(lower),
            false,
            format!("{text} >= 2(arg - 1)/(arg + 1), arg {rel} 1"),
        ),
    ]
}

/// The signs both enclosures allow (each holds, so the truth is in both); the first when
/// they disagree entirely (which rounding of an enclosure cannot cause, but is kept safe).
fn intersect(a: Sign, b: Sign) -> Sign {
    let s = Sign {
        neg: a.neg && b.neg,
        zero: a.zero && b.zero,
        pos: a.pos && b.pos,
    };
    if s.neg || s.zero || s.pos { s } else { a }
}

/// The prover over the coordinates of the domain (no atoms).
pub fn coordinate_prover(d: &Domain, names: &[String]) -> Prover {
    let n = d.vars.len();
    let mut signs = Vec::with_capacity(n);
    let mut hull = Vec::with_capacity(n);
    let mut what = Vec::with_capacity(n);
    let mut facts = Vec::new();
    for (k, v) in d.vars.iter().enumerate() {
        let lo = v
            .range
            .0
            .as_ref()
            .map_or(f64::NEG_INFINITY, |r| Interval::of_rat(r).lo());
        let hi = v
            .range
            .1
            .as_ref()
            .map_or(f64::INFINITY, |r| Interval::of_rat(r).hi());
        let side = Interval::new(lo, hi).unwrap_or(Interval::ENTIRE);
        let s = Sign::of(side, v.lo_open, v.hi_open);
        signs.push(s);
        hull.push(side);
        what.push(sign_text(&names[k], s));
        let c = Poly::var(k, n);
        if let Some(lo) = &v.range.0 {
            let rel = if v.lo_open { ">" } else { ">=" };
            facts.push(fact(
                c.sub(&Poly::constant(lo.clone(), n)),
                v.lo_open,
                format!("{} {rel} {}", names[k], format_rat(lo)),
            ));
        }
        if let Some(hi) = &v.range.1 {
            let rel = if v.hi_open { "<" } else { "<=" };
            facts.push(fact(
                Poly::constant(hi.clone(), n).sub(&c),
                v.hi_open,
                format!("{} {rel} {}", names[k], format_rat(hi)),
            ));
        }
    }
    Prover::new(signs, hull, what, facts)
}

/// Where an end of a domain variable lies, in units of π/2: exactly, when the end is a
/// rational multiple of π (`pi/2`, `-pi`, `0`), else as an enclosure.
enum Quarter {
    Exact(Rat),
    Approx(Interval),
}

impl Quarter {
    fn of(g: &Graph, end: Id) -> Quarter {
        match g.pi_multiple(end) {
            Some(q) => Quarter::Exact(q * int(2)),
            None => {
                let half_pi =
                    Interval::new(FRAC_PI_2, next_up(FRAC_PI_2)).unwrap_or(Interval::ENTIRE);
                Quarter::Approx(
                    const_interval(g, end)
                        .checked_div(half_pi)
                        .unwrap_or(Interval::ENTIRE),
                )
            }
        }
    }

    /// Whether the position is certainly `>= t` (`> t` when `strict`).
    fn above(&self, t: i64, strict: bool) -> bool {
        match self {
            Quarter::Exact(q) if strict => *q > int(t),
            Quarter::Exact(q) => *q >= int(t),
            Quarter::Approx(i) if strict => i.lo() > t as f64,
            Quarter::Approx(i) => i.lo() >= t as f64,
        }
    }

    /// Whether the position is certainly `<= t` (`< t` when `strict`).
    fn below(&self, t: i64, strict: bool) -> bool {
        match self {
            Quarter::Exact(q) if strict => *q < int(t),
            Quarter::Exact(q) => *q <= int(t),
            Quarter::Approx(i) if strict => i.hi() < t as f64,
            Quarter::Approx(i) => i.hi() <= t as f64,
        }
    }

    fn floor(&self) -> Option<i64> {
        let v = match self {
            Quarter::Exact(q) => to_f64(&q.floor()),
            Quarter::Approx(i) => i.lo().floor(),
        };
        (v.is_finite() && v.abs() < 1e15).then_some(v as i64)
    }
}

/// The sign of `sin(v)` or `cos(v)` for a domain variable `v` with constant ends, from
/// where the ends lie against the multiples of π/2 (exactly for ends such as `pi/2`):
/// `cos` is positive on `(−π/2, π/2)`, `sin` on `(0, π)`, and so on periodically.
fn trig_sign(g: &Graph, d: &Domain, f: Builtin, arg: Id) -> Option<Sign> {
    let Node::Var(s) = g.node(arg) else {
        return None;
    };
    let v = d.vars.iter().find(|v| v.sym == *s)?;
    if !matches!(v.coord, super::Coord::Direct { .. }) {
        return None;
    }
    // cos(x) = sin(x + π/2): shift the positions by one quarter.
    let shift = match f {
        Builtin::Sin => 0,
        Builtin::Cos => 1,
        _ => return None,
    };
    let (lo, hi) = (Quarter::of(g, v.lo), Quarter::of(g, v.hi));
    let shifted = |q: Quarter| match q {
        Quarter::Exact(r) => Quarter::Exact(r + int(shift)),
        Quarter::Approx(i) => {
            Quarter::Approx(i + Interval::point(shift as f64).unwrap_or(Interval::ZERO))
        }
    };
    let (lo, hi) = (shifted(lo), shifted(hi));
    // sin is >= 0 on [2m, 2m + 2] quarters for even m, <= 0 for odd m.
    let m = lo.floor()?.div_euclid(2) * 2;
    if !(lo.above(m, false) && hi.below(m + 2, false)) {
        return None;
    }
    // Zero only at multiples of π: where an end reaches one it has not excluded.
    let lo_clear = lo.above(m, true) || v.lo_open;
    let hi_clear = hi.below(m + 2, true) || v.hi_open;
    let zero = !(lo_clear && hi_clear);
    let positive = m.rem_euclid(4) == 0;
    Some(Sign {
        neg: !positive,
        zero,
        pos: positive,
    })
}

/// The sign of `e` read off its structure, before any expansion: sums and products of
/// terms of known sign, even powers (`(x + y + z)^12 >= 0`), `abs`, `sqrt`, `exp`, and the
/// domain's variable signs. Partial operations count as defined (the claim's definedness
/// is proven separately); anything else is of unknown sign.
pub fn structural_sign(g: &Graph, e: Id, d: &Domain) -> Sign {
    let rec = |x: Id| structural_sign(g, x, d);
    let flip = |s: Sign| Sign {
        neg: s.pos,
        zero: s.zero,
        pos: s.neg,
    };
    match g.node(e) {
        Node::Num(r) => Sign::of_num(r),
        Node::Const(Constant::Pi) => Sign::POS,
        Node::Var(s) => d
            .vars
            .iter()
            .find(|v| v.sym == *s)
            .map_or(Sign::UNKNOWN, |v| Sign::of(v.hull, v.lo_open, v.hi_open)),
        Node::Neg(a) => flip(rec(*a)),
        Node::Add(a, b) => sum_sign(rec(*a), rec(*b)),
        Node::Sub(a, b) => sum_sign(rec(*a), flip(rec(*b))),
        Node::Mul(a, b) => rec(*a).times(rec(*b)),
        Node::Div(a, b) => rec(*a).times(nonzero(rec(*b))),
        Node::Pow(a, b) => match g.as_int(*b) {
            Some(n) if n < 0 => nonzero(rec(*a)).pow(n.unsigned_abs() as u32),
            Some(n) => rec(*a).pow(n as u32),
            // A real power is defined for a base >= 0 only.
            None => Sign {
                neg: false,
                ..rec(*a)
            },
        },
        Node::Call(Callee::Builtin(f), args) => match f {
            Builtin::Exp => Sign::POS,
            Builtin::Abs | Builtin::Sqrt => Sign {
                neg: false,
                zero: rec(args[0]).zero,
                pos: true,
            },
            Builtin::Tanh | Builtin::Sign => rec(args[0]),
            Builtin::Min | Builtin::Max => {
                let (x, y) = (rec(args[0]), rec(args[1]));
                Sign {
                    neg: x.neg || y.neg,
                    zero: x.zero || y.zero,
                    pos: x.pos || y.pos,
                }
            }
            Builtin::Sin | Builtin::Cos => trig_sign(g, d, *f, args[0]).unwrap_or(Sign::UNKNOWN),
            // atan2(y, x) has the sign of y, but is π (positive) on y = 0, x < 0.
            Builtin::Atan2 => {
                let y = rec(args[0]);
                Sign {
                    neg: y.neg,
                    zero: y.zero,
                    pos: y.pos || y.zero,
                }
            }
            _ => Sign::UNKNOWN,
        },
        _ => Sign::UNKNOWN,
    }
}

/// The signs of a sum of two terms.
fn sum_sign(a: Sign, b: Sign) -> Sign {
    let nonneg = !a.neg && !b.neg;
    let nonpos = !a.pos && !b.pos;
    if nonneg || nonpos {
        Sign {
            neg: a.neg || b.neg,
            zero: a.zero && b.zero,
            pos: a.pos || b.pos,
        }
    } else {
        Sign::UNKNOWN
    }
}

/// A denominator's signs, zero excluded (it is proven nonzero before this is used).
fn nonzero(s: Sign) -> Sign {
    Sign { zero: false, ..s }
}
