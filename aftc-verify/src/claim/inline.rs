//! Substitution in an expression graph: leaves replaced by expressions (parameter values,
//! changes of variables) and user functions inlined, so that what remains is built from
//! numbers, the claim's variables and builtins only.

use aftc_core::expr::{Callee, Graph, Id, Node, Sym};
use std::collections::HashMap;

/// `e` with every leaf `s` in `subst` replaced by `subst[s]` and every user function call
/// replaced by the function's body on its (substituted) arguments.
pub fn substitute(g: &mut Graph, e: Id, subst: &HashMap<Sym, Id>) -> Id {
    Inliner {
        subst,
        memo: HashMap::new(),
    }
    .run(g, e)
}

struct Inliner<'a> {
    subst: &'a HashMap<Sym, Id>,
    memo: HashMap<Id, Id>,
}

impl Inliner<'_> {
    fn run(&mut self, g: &mut Graph, e: Id) -> Id {
        if let Some(&r) = self.memo.get(&e) {
            return r;
        }
        let r = self.step(g, e);
        self.memo.insert(e, r);
        r
    }

    fn step(&mut self, g: &mut Graph, e: Id) -> Id {
        match g.node(e).clone() {
            Node::Var(s) => self.subst.get(&s).copied().unwrap_or(e),
            Node::Call(Callee::User(u), args) => {
                let args: Vec<Id> = args.iter().map(|&a| self.run(g, a)).collect();
                let func = g.function(u).clone();
                let bind = func.args.iter().copied().zip(args).collect();
                substitute(g, func.body, &bind)
            }
            _ => g.map_children(e, &mut |g, a| self.run(g, a)),
        }
    }
}

/// The leaves reachable from `roots`, in order of first appearance (a user function's body
/// uses only its arguments, so calls are not entered).
pub fn free_symbols(g: &Graph, roots: &[Id]) -> Vec<Sym> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    let mut stack: Vec<Id> = roots.iter().rev().copied().collect();
    while let Some(n) = stack.pop() {
        if !seen.insert(n) {
            continue;
        }
        match g.node(n) {
            Node::Var(s) if !out.contains(s) => out.push(*s),
            _ => stack.extend(g.children(n).into_iter().rev()),
        }
    }
    out
}
