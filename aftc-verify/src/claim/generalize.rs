//! Generalization of a claim: each argument `X` of an `|X|` in its sides, as written, that
//! is not one of the claim's variables becomes a fresh variable `w` over the whole real
//! line, wherever `X` occurs.
//!
//! `(Δ_l/Φ_l) v cos Θ − (|Δ_l|/Φ_l) v̄ <= 0`, with the signal `Δ_l` a rational function of
//! `s_l`, becomes `(w/Φ_l) v cos Θ − (|w|/Φ_l) v̄ <= 0` for every real `w`, which the
//! products of the facts `|w| >= ±w` prove, where the algebra of `Δ_l` itself (its `|s_l|`
//! times a positive rational function, merged with the other factors) hides the pattern.
//!
//! Sound whatever `X` is: the claim holds at every point once it holds for every value of
//! `w`, since `w = X` is one of them. It must still be defined on its domain, which the
//! verifier proves of the original claim. That argument holds for operators that act point
//! by point, and `dot()` does not: `dot(w)` of a fresh variable is 0, not `dot(X)`. So
//! nothing inside a `dot(...)` is replaced (nor collected); putting `w = X` back restores
//! the claim whichever occurrences were replaced.
//!
//! ```
//! use aftc_core::expr::{lower::lower_str, Graph};
//! use aftc_verify::claim::generalize::generalize;
//!
//! let mut g = Graph::new();
//! let lhs = lower_str(&mut g, "D*v - abs(D)*vbar").unwrap();
//! let zero = lower_str(&mut g, "0").unwrap();
//! let v = ["v", "vbar", "D"].map(|n| g.sym(n));
//! let fresh = generalize(&mut g, [lhs, zero], &v[..2]).unwrap();
//! assert_eq!(fresh.replaced, ["w1 = D"]);
//! assert_eq!(g.print(fresh.sides[0]), "w1*v - abs(w1)*vbar");
//! // Nothing to replace when every `|X|` is of a variable.
//! assert!(generalize(&mut g, [lhs, zero], &v).is_none());
//! ```

use super::domain::RawVar;
use super::inline::free_symbols;
use aftc_core::expr::{Builtin, Callee, Constant, Graph, Id, Node, Sym};
use std::collections::HashMap;

/// The arguments `X` of the `|X|` in `roots` that are neither one of `vars` nor constant,
/// in order of first appearance.
pub fn abs_arguments(g: &Graph, roots: &[Id], vars: &[Sym]) -> Vec<Id> {
    let mut out = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let mut stack = roots.to_vec();
    while let Some(n) = stack.pop() {
        if !seen.insert(n) || is_dot(g, n) {
            continue;
        }
        if let Node::Call(Callee::Builtin(Builtin::Abs), args) = g.node(n) {
            let x = args[0];
            let variable = matches!(g.node(x), Node::Var(s) if vars.contains(s));
            if !variable && !free_symbols(g, &[x]).is_empty() && !out.contains(&x) {
                out.push(x);
            }
        }
        stack.extend(g.children(n));
    }
    out
}

/// Whether `n` is a `dot(...)`, the time derivative along the closed loop (not a function
/// of its argument's value at the point).
fn is_dot(g: &Graph, n: Id) -> bool {
    matches!(g.node(n), Node::Call(Callee::User(f), _) if g.function(*f).name == aftc_core::spec::DOT)
}

/// `e` with every occurrence of each `from[k]` replaced by `to[k]` (outermost first), but
/// for those inside a `dot(...)`, which stay as they are.
pub fn replace(g: &mut Graph, e: Id, from: &[Id], to: &[Id]) -> Id {
    fn go(g: &mut Graph, e: Id, map: &HashMap<Id, Id>, memo: &mut HashMap<Id, Id>) -> Id {
        if is_dot(g, e) {
            return e;
        }
        if let Some(&r) = map.get(&e).or_else(|| memo.get(&e)) {
            return r;
        }
        let r = g.map_children(e, &mut |g, a| go(g, a, map, memo));
        memo.insert(e, r);
        r
    }
    let map = from.iter().copied().zip(to.iter().copied()).collect();
    go(g, e, &map, &mut HashMap::new())
}

/// A claim's sides with their `|X|` arguments replaced by fresh variables.
#[derive(Clone, Debug)]
pub struct Fresh {
    /// The sides, each `X` replaced.
    pub sides: [Id; 2],
    /// The fresh variables, each over `(−inf, inf)`.
    pub vars: Vec<RawVar>,
    /// `w_k = X` for each replacement, as text.
    pub replaced: Vec<String>,
}

/// The generalization of the claim `sides` over the variables `vars`, or `None` when it
/// has nothing to replace.
pub fn generalize(g: &mut Graph, sides: [Id; 2], vars: &[Sym]) -> Option<Fresh> {
    let xs = abs_arguments(g, &sides, vars);
    if xs.is_empty() {
        return None;
    }
    let inf = g.constant(Constant::Inf);
    let minus_inf = g.neg(inf);
    let mut fresh = Vec::new();
    let mut ws = Vec::new();
    let mut replaced = Vec::new();
    for (k, &x) in xs.iter().enumerate() {
        let name = fresh_name(g, k + 1);
        let s = g.sym(&name);
        replaced.push(format!("{name} = {}", g.print(x)));
        fresh.push((s, name, minus_inf, inf, true, true));
        ws.push(g.var_sym(s));
    }
    Some(Fresh {
        sides: sides.map(|e| replace(g, e, &xs, &ws)),
        vars: fresh,
        replaced,
    })
}

/// `w{k}`, primed until no symbol of `g` has the name.
fn fresh_name(g: &Graph, k: usize) -> String {
    let mut name = format!("w{k}");
    while g.lookup(&name).is_some() {
        name.push('\'');
    }
    name
}
