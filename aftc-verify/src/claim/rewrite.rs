//! Identities of the elementary functions, applied to a claim's margin before the algebra
//! sees it, so that what is equal becomes the same expression:
//!
//! - `sqrt(X^(2k)) = |X|^k`, `sqrt(X·Y) = sqrt(X)·sqrt(Y)` for squares, `|X·Y| = |X|·|Y|`,
//!   `|−X| = |X|`, `sign(X·Y) = sign(X)·sign(Y)`, `sign(−X) = −sign(X)`;
//! - `|X|`, `sign(X)` of an `X` of known sign (`|X| = X` where `X >= 0`, `sign(X) = 1` where
//!   `X > 0`, `sign(X) = 0` where `X = 0`), `max(A, B)`, `min(A, B)` where `A − B` has a
//!   known sign;
//! - `ln(exp(X)) = X`, `exp(ln(X)) = X`, `ln(X·Y) = ln X + ln Y` and `ln(X^n) = n ln X` where
//!   `X, Y > 0`;
//! - `sin(A ± B)`, `cos(A ± B)` expanded, `2X` read as `X + X`.
//!
//! Every rewrite is an identity wherever the claim is defined, which the verifier proves
//! before it uses the result ([`crate::claim::defined`]); signs come from the domain
//! (`facts::structural_sign`).

use super::domain::Domain;
use super::facts::structural_sign;
use super::sign::Sign;
use aftc_core::expr::{Builtin, Callee, Graph, Id, Node};
use std::collections::HashMap;

/// `e` with the identities of the module doc applied, bottom-up.
pub fn canonical(g: &mut Graph, e: Id, d: &Domain) -> Id {
    let mut memo = HashMap::new();
    go(g, e, d, &mut memo)
}

fn go(g: &mut Graph, e: Id, d: &Domain, memo: &mut HashMap<Id, Id>) -> Id {
    if let Some(&r) = memo.get(&e) {
        return r;
    }
    let rebuilt = g.map_children(e, &mut |g, c| go(g, c, d, memo));
    let r = match g.node(rebuilt).clone() {
        Node::Call(Callee::Builtin(f), args) => builtin(g, f, &args, d).unwrap_or(rebuilt),
        _ => rebuilt,
    };
    memo.insert(e, r);
    r
}

fn call(g: &mut Graph, f: Builtin, x: Id) -> Id {
    g.builtin(f, &[x])
}

/// `Some(true)` where `x` is nonnegative everywhere on the domain (positive when
/// `strict`), `Some(false)` where it is nonpositive (negative), `None` when neither is known.
fn known(g: &Graph, x: Id, d: &Domain, strict: bool) -> Option<bool> {
    let s = structural_sign(g, x, d);
    let flipped = Sign {
        neg: s.pos,
        zero: s.zero,
        pos: s.neg,
    };
    if s.at_least(strict) {
        Some(true)
    } else if flipped.at_least(strict) {
        Some(false)
    } else {
        None
    }
}

/// `f(x)` with the rewrites at its top applied (for the calls a rewrite makes).
fn apply(g: &mut Graph, f: Builtin, x: Id, d: &Domain) -> Id {
    builtin(g, f, &[x], d).unwrap_or_else(|| call(g, f, x))
}

/// One rewrite at the top of `f(args)`, if one applies.
fn builtin(g: &mut Graph, f: Builtin, args: &[Id], d: &Domain) -> Option<Id> {
    let x = args[0];
    let node = g.node(x).clone();
    match (f, node) {
        (Builtin::Abs | Builtin::Sign, Node::Neg(a)) => {
            let inner = apply(g, f, a, d);
            Some(if f == Builtin::Abs {
                inner
            } else {
                g.neg(inner)
            })
        }
        (Builtin::Abs | Builtin::Sign, Node::Mul(a, b)) => {
            let (fa, fb) = (apply(g, f, a, d), apply(g, f, b, d));
            Some(g.mul(fa, fb))
        }
        (Builtin::Abs, _) => known(g, x, d, false).map(|up| if up { x } else { g.neg(x) }),
        (Builtin::Sign, _)
            if {
                let s = structural_sign(g, x, d);
                !s.neg && !s.pos
            } =>
        {
            Some(g.int(0))
        }
        (Builtin::Sign, _) => known(g, x, d, true).map(|up| g.int(if up { 1 } else { -1 })),
        (Builtin::Sqrt, _) => root(g, x),
        (Builtin::Max | Builtin::Min, _) if args.len() == 2 => {
            let diff = g.sub(args[0], args[1]);
            let first_larger = known(g, diff, d, false)?;
            Some(if first_larger == (f == Builtin::Max) {
                args[0]
            } else {
                args[1]
            })
        }
        (Builtin::Ln, Node::Call(Callee::Builtin(Builtin::Exp), a)) => Some(a[0]),
        (Builtin::Exp, Node::Call(Callee::Builtin(Builtin::Ln), a)) => Some(a[0]),
        (Builtin::Ln, Node::Mul(a, b)) if positive(g, a, d) && positive(g, b, d) => {
            let (la, lb) = (call(g, Builtin::Ln, a), call(g, Builtin::Ln, b));
            Some(g.add(la, lb))
        }
        (Builtin::Ln, Node::Pow(a, n)) if g.as_rat(n).is_some() && positive(g, a, d) => {
            let la = call(g, Builtin::Ln, a);
            Some(g.mul(n, la))
        }
        (Builtin::Sin | Builtin::Cos, _) => angle_sum(g, f, x),
        _ => None,
    }
}

fn positive(g: &Graph, x: Id, d: &Domain) -> bool {
    known(g, x, d, true) == Some(true)
}

/// `sqrt` of a product of even powers (and of a rational square) as `|·|` powers.
fn root(g: &mut Graph, x: Id) -> Option<Id> {
    match g.node(x).clone() {
        Node::Pow(a, n) => {
            let k = g.as_int(n).filter(|k| *k > 0 && k % 2 == 0)? / 2;
            let abs = call(g, Builtin::Abs, a);
            let kk = g.int(k);
            Some(g.pow(abs, kk))
        }
        Node::Mul(a, b) => {
            let (ra, rb) = (root(g, a)?, root(g, b)?);
            Some(g.mul(ra, rb))
        }
        Node::Num(_) => {
            let r = g.builtin(Builtin::Sqrt, &[x]);
            g.as_rat(r).is_some().then_some(r)
        }
        _ => None,
    }
}

/// `sin`/`cos` of `A + B`, `A − B` or `2A`, expanded (recursively, for nested sums).
fn angle_sum(g: &mut Graph, f: Builtin, x: Id) -> Option<Id> {
    let (a, b, minus) = match g.node(x).clone() {
        Node::Add(a, b) => (a, b, false),
        Node::Sub(a, b) => (a, b, true),
        Node::Mul(c, a) if g.as_int(c) == Some(2) => (a, a, false),
        _ => return None,
    };
    // Nested sums (`sin(a + b - c)`) expand all the way down.
    let expanded = |g: &mut Graph, f: Builtin, x: Id| {
        let c = call(g, f, x);
        angle_sum(g, f, x).unwrap_or(c)
    };
    let (sa, ca) = (expanded(g, Builtin::Sin, a), expanded(g, Builtin::Cos, a));
    let (sb, cb) = (expanded(g, Builtin::Sin, b), expanded(g, Builtin::Cos, b));
    let (p, q) = if f == Builtin::Sin {
        (g.mul(sa, cb), g.mul(ca, sb))
    } else {
        (g.mul(ca, cb), g.mul(sa, sb))
    };
    // sin(a ± b) = sa cb ± ca sb; cos(a ± b) = ca cb ∓ sa sb.
    Some(if (f == Builtin::Sin) != minus {
        g.add(p, q)
    } else {
        g.sub(p, q)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use aftc_core::expr::lower::lower_str;

    /// `text` rewritten on the domain `x ∈ [lo, hi]`, printed.
    fn rewritten(text: &str, lo: f64, hi: f64) -> String {
        let mut g = Graph::new();
        let (l, h) = (g.num(lo), g.num(hi));
        let raw = vec![(g.sym("x"), "x".to_string(), l, h, false, false)];
        let d = Domain::new(&mut g, raw, &[]).unwrap();
        let e = lower_str(&mut g, text).unwrap();
        let r = canonical(&mut g, e, &d);
        g.print(r)
    }

    #[test]
    fn signs_of_negative_arguments_are_negative() {
        assert_eq!(rewritten("abs(x)", -2.0, -1.0), rewritten("-x", -2.0, -1.0));
        assert_eq!(rewritten("sign(x)", -2.0, -1.0), "-1");
        assert_eq!(rewritten("sign(x)", 1.0, 2.0), "1");
        assert_eq!(rewritten("max(x, 0)", -2.0, 0.0), "0");
        assert_eq!(rewritten("min(x, 0)", 0.0, 2.0), "0");
        assert_eq!(rewritten("max(x, 0)", -2.0, 2.0), "max(x, 0)");
        assert_eq!(rewritten("sign(-x)", 1.0, 2.0), "-1");
        assert_eq!(
            rewritten("abs(-2*x)", -2.0, -1.0),
            rewritten("2*(-x)", -2.0, -1.0)
        );
    }
}
