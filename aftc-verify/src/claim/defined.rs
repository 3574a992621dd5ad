//! Where a claim is defined. A claim holds on its domain only if both sides are defined at
//! every point of it: every denominator is nonzero, every root's and logarithm's argument
//! in range, and so on. [`obligations`] lists these conditions for the claim's sides; the
//! verifier proves each on the domain before it uses any algebra that would lose them
//! (cancelling `x - 1` in `(x^2 - 1)/(x - 1)`, `sqrt(X)^2 = X`), and the falsifier looks for
//! a point where one fails, which makes the claim false there.

use super::inline::free_symbols;
use aftc_core::expr::parse::parse_expr;
use aftc_core::expr::{Builtin, Callee, Graph, Id, Node, Sym};
use aftc_core::spec::{Claim, DOT, Def, Spec};
use std::collections::HashSet;

/// What a condition asks of its expression `g`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Need {
    /// `g > 0`.
    Positive,
    /// `g >= 0`.
    Nonnegative,
    /// `g != 0`.
    Nonzero,
}

/// A condition for the claim to be defined: `g > 0`, `g >= 0` or `g != 0` on the domain.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Obligation {
    /// The expression.
    pub g: Id,
    /// What it must be.
    pub need: Need,
    /// The expression it comes from, as written (`1/(x - 1)`).
    pub source: String,
}

impl Obligation {
    /// The condition as text: `x - 1 != 0 (for 1/(x - 1))`.
    pub fn describe(&self, g: &Graph) -> String {
        let rel = match self.need {
            Need::Positive => "> 0",
            Need::Nonnegative => ">= 0",
            Need::Nonzero => "!= 0",
        };
        format!("{} {rel} (for {})", g.print(self.g), self.source)
    }
}

/// The conditions under which the expressions `roots` (inlined: no user function calls
/// left) are defined, each once, innermost first.
pub fn obligations(g: &mut Graph, roots: &[Id]) -> Vec<Obligation> {
    let mut out = Vec::new();
    let mut seen = HashSet::new();
    for &r in roots {
        collect(g, r, &mut seen, &mut out);
    }
    let mut unique = HashSet::new();
    out.retain(|o| unique.insert((o.g, o.need)));
    out
}

fn collect(g: &mut Graph, id: Id, seen: &mut HashSet<Id>, out: &mut Vec<Obligation>) {
    if !seen.insert(id) || !g.is_partial(id) {
        return;
    }
    for c in g.children(id) {
        collect(g, c, seen, out);
    }
    let node = g.node(id).clone();
    let mut need = |g: &mut Graph, e: Id, need: Need| {
        let parts = match need {
            Need::Nonzero => nonzero_factors(g, e),
            _ => vec![e],
        };
        for e in parts {
            if !g.is_constant(e) || !satisfied_constant(g, e, need) {
                out.push(Obligation {
                    g: e,
                    need,
                    source: g.print(id),
                });
            }
        }
    };
    match node {
        Node::Div(_, b) => need(g, b, Need::Nonzero),
        Node::Pow(a, b) => match (g.as_int(b), g.as_rat(b).cloned()) {
            (Some(n), _) if n < 0 => need(g, a, Need::Nonzero),
            (Some(_), _) => {}
            (None, Some(e)) if e > aftc_core::expr::Rat::from_integer(0.into()) => {
                need(g, a, Need::Nonnegative)
            }
            (None, Some(_)) => need(g, a, Need::Positive),
            // A real exponent that is no rational number (`pi`, a variable): `a^b` is
            // defined where `a > 0`, and where `a = 0` with `b > 0` (`0^b = 0`).
            (None, None) => match real_sign(g, b) {
                Some(true) => need(g, a, Need::Nonnegative),
                Some(false) => need(g, a, Need::Positive),
                None => {
                    need(g, a, Need::Nonnegative);
                    let either = g.builtin(Builtin::Max, &[a, b]);
                    need(g, either, Need::Positive);
                }
            },
        },
        Node::Call(Callee::Builtin(f), args) => match f {
            Builtin::Sqrt => need(g, args[0], Need::Nonnegative),
            Builtin::Ln => need(g, args[0], Need::Positive),
            Builtin::Tan => {
                let c = g.builtin(Builtin::Cos, &args[..1]);
                need(g, c, Need::Nonzero);
            }
            Builtin::Atan2 => {
                let two = g.int(2);
                let (y2, x2) = (g.pow(args[0], two), g.pow(args[1], two));
                let r2 = g.add(y2, x2);
                need(g, r2, Need::Positive);
            }
            _ => {}
        },
        _ => {}
    }
}

/// The factors whose being nonzero makes `e` nonzero: `A·B ≠ 0` is `A ≠ 0` and `B ≠ 0`,
/// `A^k ≠ 0` (`k > 0` an integer) and `−A ≠ 0` are `A ≠ 0`.
fn nonzero_factors(g: &Graph, e: Id) -> Vec<Id> {
    match *g.node(e) {
        Node::Mul(a, b) => {
            let mut out = nonzero_factors(g, a);
            out.extend(nonzero_factors(g, b));
            out
        }
        Node::Pow(a, k) if g.as_int(k).is_some_and(|k| k > 0) => nonzero_factors(g, a),
        Node::Neg(a) => nonzero_factors(g, a),
        _ => vec![e],
    }
}

/// The definitions (signals, outputs, reference entries) that `claim` reaches, as written:
/// those its sides and lets name ([`Claim::mentions`]) and those its `with` values name,
/// the ones their formulas name in turn, and, where the claim takes `dot()`, what the rates
/// of the states they read name (the chain rule takes each of those rates once) — each
/// once, a name that `with` replaces or a domain variable stands for excepted. A formula as written may name a definition
/// that lowering cancels (`A = 0*B` is lowered to `0`), and the claim is still undefined
/// wherever `B` is: the verifier adds each of these definitions, inlined, to the
/// expressions whose definedness it proves.
pub fn reached(spec: &Spec, claim: &Claim) -> Vec<Sym> {
    let g = &spec.graph;
    let parts = [&spec.plant, &spec.controller];
    let defs: Vec<&Def> = (parts.iter())
        .flat_map(|p| p.signals.iter().chain(&p.outputs))
        .chain(&spec.reference)
        .collect();
    // A name that `with` replaces, or that a domain variable stands for, is not inlined:
    // its formula is not the claim's.
    let replaced: Vec<Sym> = (claim.with.iter().map(|w| w.0))
        .chain(claim.domain.iter().map(|d| d.0))
        .collect();
    fn formula<'a>(s: Sym, among: &[&'a Def], replaced: &[Sym]) -> Option<&'a str> {
        let d = among
            .iter()
            .find(|d| d.sym == s && !replaced.contains(&s))?;
        Some(d.formula.as_str())
    }
    let with_values: Vec<Id> = claim.with.iter().map(|w| w.1).collect();
    let mut start = claim.mentions.clone();
    start.extend(free_symbols(g, &with_values));
    let mut named = close(g, start, &|s| formula(s, &defs, &replaced));
    let roots: Vec<Id> = [claim.lhs, claim.rhs]
        .into_iter()
        .chain(claim.lets.iter().map(|l| l.1))
        .collect();
    if uses_dot(g, &roots) {
        let rates: Vec<&Def> = parts
            .iter()
            .flat_map(|p| &p.states)
            .map(|s| &s.def)
            .collect();
        let mut read: Vec<Sym> = named.clone();
        read.extend(free_symbols(g, &roots));
        let from_rates = read
            .iter()
            .filter_map(|&q| formula(q, &rates, &replaced))
            .flat_map(|f| names_in(g, f))
            .collect();
        named.extend(close(g, from_rates, &|s| formula(s, &defs, &replaced)));
    }
    // The claim's own lets are among its mentions; the spec's definitions are added.
    let mut out = claim.mentions.clone();
    for s in named {
        if defs.iter().any(|d| d.sym == s) && !replaced.contains(&s) && !out.contains(&s) {
            out.push(s);
        }
    }
    out
}

/// `start` and every name the formulas of those names (`formula`, where there is one) use,
/// transitively.
fn close<'a>(g: &Graph, start: Vec<Sym>, formula: &dyn Fn(Sym) -> Option<&'a str>) -> Vec<Sym> {
    let mut out = Vec::new();
    let mut todo = start;
    while let Some(s) = todo.pop() {
        if out.contains(&s) {
            continue;
        }
        out.push(s);
        if let Some(f) = formula(s) {
            todo.extend(names_in(g, f));
        }
    }
    out
}

/// The symbols of the names a formula as written uses (names the graph does not know are
/// left out: they are local to the formula, such as a function's arguments).
fn names_in(g: &Graph, formula: &str) -> Vec<Sym> {
    let mut out = Vec::new();
    if let Ok(ast) = parse_expr(formula) {
        ast.for_each_name(&mut |n| out.extend(g.lookup(n)));
    }
    out
}

/// Whether the expressions take `dot()` somewhere.
fn uses_dot(g: &Graph, roots: &[Id]) -> bool {
    let mut seen = HashSet::new();
    let mut stack = roots.to_vec();
    while let Some(n) = stack.pop() {
        if !seen.insert(n) {
            continue;
        }
        if let Node::Call(Callee::User(f), _) = g.node(n) {
            if g.function(*f).name == DOT {
                return true;
            }
        }
        stack.extend(g.children(n));
    }
    false
}

/// Whether the constant `e` is positive (`Some(true)`) or not (`Some(false)`), from a
/// rigorous enclosure of its value; `None` when `e` is not constant or its enclosure
/// straddles 0.
fn real_sign(g: &Graph, e: Id) -> Option<bool> {
    if !g.is_constant(e) {
        return None;
    }
    let v = super::tape::const_interval(g, e);
    if v.lo() > 0.0 {
        Some(true)
    } else if v.hi() <= 0.0 {
        Some(false)
    } else {
        None
    }
}

/// Whether a constant expression meets the condition, decided on its exact value where it
/// is rational (other constants are left as obligations to prove).
fn satisfied_constant(g: &Graph, e: Id, need: Need) -> bool {
    use num_traits::{Signed, Zero};
    let Some(r) = g.as_rat(e) else {
        return false;
    };
    match need {
        Need::Positive => r.is_positive(),
        Need::Nonnegative => !r.is_negative(),
        Need::Nonzero => !r.is_zero(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aftc_core::expr::lower::lower_str;

    fn texts(text: &str) -> Vec<String> {
        let mut g = Graph::new();
        let e = lower_str(&mut g, text).unwrap();
        obligations(&mut g, &[e])
            .iter()
            .map(|o| o.describe(&g))
            .collect()
    }

    #[test]
    fn each_partial_operation_gives_its_condition() {
        assert_eq!(texts("x/x"), ["x != 0 (for x/x)"]);
        assert_eq!(
            texts("(x^2 - 1)/(x - 1)"),
            ["x - 1 != 0 (for (x^2 - 1)/(x - 1))"]
        );
        assert_eq!(texts("(x^0.5)^2"), ["x >= 0 (for x^0.5)"]);
        // A real exponent: a zero base is fine where the exponent is positive.
        assert_eq!(texts("x^pi"), ["x >= 0 (for x^pi)"]);
        assert_eq!(texts("x^(-pi)"), ["x > 0 (for x^(-pi))"]);
        assert_eq!(
            texts("x^y"),
            ["x >= 0 (for x^y)", "max(x, y) > 0 (for x^y)"]
        );
        assert_eq!(
            texts("ln(y) + sqrt(y)"),
            ["y > 0 (for ln(y))", "y >= 0 (for sqrt(y))"]
        );
        assert!(texts("x^2 + sin(x)/2 + sqrt(4)").is_empty());
        assert_eq!(texts("atan2(y, x)"), ["y^2 + x^2 > 0 (for atan2(y, x))"]);
    }
}
