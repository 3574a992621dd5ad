//! The facts the sign analysis may use: signs of the variables and atoms, the ends of the
//! intervals, the kept assumptions, and the ranges of atoms (`|x| >= ±x`, `|tanh| < 1`,
//! `min(…) <= each argument`).

use super::domain::Domain;
use super::frac::Algebra;
use super::sign::{Fact, Prover, Sign};
use super::tape::Tape;
use crate::interval::Interval;
use crate::poly::Poly;
use aftc_core::expr::{Builtin, Callee, Graph, Id, Node};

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
        let exp = matches!(
            alg.graph().node(a),
            Node::Call(Callee::Builtin(Builtin::Exp), _)
        );
        let s = if exp {
            Sign::POS
        } else {
            Sign::of(iv, false, false)
        };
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
    for k in 0..alg.atoms.len() {
        facts.extend(atom_facts(alg, k));
    }
    Prover::new(signs, hull, what, facts)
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

/// What the kind of atom `k` implies.
fn atom_facts(alg: &mut Algebra<'_>, k: usize) -> Vec<Fact> {
    let n = alg.n_vars();
    let a = Poly::var(alg.n_claim_vars() + k, n);
    let one = Poly::constant(1.0, n);
    let node = alg.graph().node(alg.atoms[k]).clone();
    let text = short(alg.graph(), alg.atoms[k]);
    let Node::Call(Callee::Builtin(b), args) = node else {
        return Vec::new();
    };
    match b {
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
        _ => Vec::new(),
    }
}

/// The prover over the coordinates of the domain (no atoms).
pub fn coordinate_prover(d: &Domain, names: &[String]) -> Prover {
    let n = d.vars.len();
    let bx = d.coordinate_box();
    let mut signs = Vec::with_capacity(n);
    let mut hull = Vec::with_capacity(n);
    let mut what = Vec::with_capacity(n);
    let mut facts = Vec::new();
    for (k, (v, &(lo, hi))) in d.vars.iter().zip(&bx).enumerate() {
        let iv = Interval::new(lo, hi).unwrap_or(Interval::ENTIRE);
        let s = Sign::of(iv, v.lo_open, v.hi_open);
        signs.push(s);
        hull.push(iv);
        what.push(sign_text(&names[k], s));
        let c = Poly::var(k, n);
        if lo.is_finite() {
            let rel = if v.lo_open { ">" } else { ">=" };
            facts.push(fact(
                c.sub(&Poly::constant(lo, n)),
                v.lo_open,
                format!("{} {rel} {lo}", names[k]),
            ));
        }
        if hi.is_finite() {
            let rel = if v.hi_open { "<" } else { "<=" };
            facts.push(fact(
                Poly::constant(hi, n).sub(&c),
                v.hi_open,
                format!("{} {rel} {hi}", names[k]),
            ));
        }
    }
    Prover::new(signs, hull, what, facts)
}
