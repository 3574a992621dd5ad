//! The expression arena: one [`Node`] enum for the language, nodes addressed by [`Id`],
//! hash-consed so that equal subexpressions are one node (common subexpressions are
//! shared by construction). The constructors simplify locally: constant folding,
//! neutral and absorbing elements, powers of equal bases, like terms of two operands.

use std::collections::HashMap;

/// Index of a node in a [`Graph`]. Children always have smaller ids than their parents.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(pub u32);

/// Index of an interned name in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Sym(pub u32);

/// Index of a user function in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FnId(pub u32);

/// The elementary functions of the expression language.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Builtin {
    /// `sin(x)`
    Sin,
    /// `cos(x)`
    Cos,
    /// `tan(x)`
    Tan,
    /// `atan2(y, x)`
    Atan2,
    /// `exp(x)`
    Exp,
    /// `ln(x)`
    Ln,
    /// `sqrt(x)`
    Sqrt,
    /// `tanh(x)`
    Tanh,
    /// `abs(x)`
    Abs,
    /// `sign(x)`
    Sign,
    /// `min(a, b)`
    Min,
    /// `max(a, b)`
    Max,
}

impl Builtin {
    /// Every builtin.
    pub const ALL: [Builtin; 12] = [
        Builtin::Sin,
        Builtin::Cos,
        Builtin::Tan,
        Builtin::Atan2,
        Builtin::Exp,
        Builtin::Ln,
        Builtin::Sqrt,
        Builtin::Tanh,
        Builtin::Abs,
        Builtin::Sign,
        Builtin::Min,
        Builtin::Max,
    ];

    /// The name in the expression language (and in `aftc_core::rt`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Sin => "sin",
            Builtin::Cos => "cos",
            Builtin::Tan => "tan",
            Builtin::Atan2 => "atan2",
            Builtin::Exp => "exp",
            Builtin::Ln => "ln",
            Builtin::Sqrt => "sqrt",
            Builtin::Tanh => "tanh",
            Builtin::Abs => "abs",
            Builtin::Sign => "sign",
            Builtin::Min => "min",
            Builtin::Max => "max",
        }
    }

    /// The builtin called `name`, if any.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Builtin> {
        Builtin::ALL.into_iter().find(|b| b.name() == name)
    }

    /// Number of arguments.
    #[must_use]
    pub fn arity(self) -> usize {
        match self {
            Builtin::Atan2 | Builtin::Min | Builtin::Max => 2,
            _ => 1,
        }
    }

    /// Evaluates the builtin through `aftc_core::rt` (the same code generated code calls).
    #[must_use]
    pub fn apply(self, a: &[f64]) -> f64 {
        use crate::rt;
        let x = a.first().copied().unwrap_or(f64::NAN);
        let y = a.get(1).copied().unwrap_or(f64::NAN);
        match self {
            Builtin::Sin => rt::sin(x),
            Builtin::Cos => rt::cos(x),
            Builtin::Tan => rt::tan(x),
            Builtin::Atan2 => rt::atan2(x, y),
            Builtin::Exp => rt::exp(x),
            Builtin::Ln => rt::ln(x),
            Builtin::Sqrt => rt::sqrt(x),
            Builtin::Tanh => rt::tanh(x),
            Builtin::Abs => rt::abs(x),
            Builtin::Sign => rt::sign(x),
            Builtin::Min => rt::min(x, y),
            Builtin::Max => rt::max(x, y),
        }
    }
}

/// What a call calls.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Callee {
    /// An elementary function.
    Builtin(Builtin),
    /// A user function of the spec (or a derivative the engine made of one).
    User(FnId),
}

/// The expression language: every expression is a DAG of these nodes.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A finite constant, stored as its bits so that nodes can be hashed.
    Num(u64),
    /// A named leaf: parameter, input, state, signal or function argument.
    Var(Sym),
    /// `-a`
    Neg(Id),
    /// `a + b`
    Add(Id, Id),
    /// `a - b`
    Sub(Id, Id),
    /// `a * b`
    Mul(Id, Id),
    /// `a / b`
    Div(Id, Id),
    /// `a ^ b`; an integer constant exponent is generated as repeated squaring.
    Pow(Id, Id),
    /// A call of a builtin or user function.
    Call(Callee, Box<[Id]>),
    /// `branches[k]` where `k` is the value of the first operand (an integer, e.g. the
    /// active fault regime); the last branch serves every larger `k`.
    Select(Id, Box<[Id]>),
}

/// A user function: named arguments and a body over them.
#[derive(Clone, Debug)]
pub struct Function {
    /// Its name.
    pub name: String,
    /// Its arguments, in order.
    pub args: Vec<Sym>,
    /// Its body, an expression over `args` (and constants and other functions).
    pub body: Id,
    /// Equation number in the source paper, if given.
    pub eq: Option<String>,
    /// The formula as written in the spec (or how the engine derived it).
    pub source: String,
    /// Partial derivatives made so far, by argument position.
    pub partials: Vec<Option<FnId>>,
}

/// The arena of expressions, names and user functions.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    nodes: Vec<Node>,
    memo: HashMap<Node, Id>,
    names: Vec<String>,
    name_ids: HashMap<String, Sym>,
    functions: Vec<Function>,
}

impl Graph {
    /// An empty graph.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The node behind `id`.
    #[must_use]
    pub fn node(&self, id: Id) -> &Node {
        &self.nodes[id.0 as usize]
    }

    /// Number of nodes.
    #[must_use]
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph has no nodes.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Interns a name.
    pub fn sym(&mut self, name: &str) -> Sym {
        if let Some(&s) = self.name_ids.get(name) {
            return s;
        }
        let s = Sym(u32::try_from(self.names.len()).expect("fewer than 2^32 names"));
        self.names.push(name.to_string());
        self.name_ids.insert(name.to_string(), s);
        s
    }

    /// The interned name `s`.
    #[must_use]
    pub fn name(&self, s: Sym) -> &str {
        &self.names[s.0 as usize]
    }

    /// The symbol of `name`, if interned.
    #[must_use]
    pub fn lookup(&self, name: &str) -> Option<Sym> {
        self.name_ids.get(name).copied()
    }

    /// The user function `f`.
    #[must_use]
    pub fn function(&self, f: FnId) -> &Function {
        &self.functions[f.0 as usize]
    }

    /// Every user function (including derived partials), in creation order.
    pub fn functions(&self) -> impl Iterator<Item = (FnId, &Function)> {
        self.functions
            .iter()
            .enumerate()
            .map(|(i, f)| (FnId(i as u32), f))
    }

    /// Adds a user function and returns its id.
    pub fn add_function(&mut self, f: Function) -> FnId {
        let id = FnId(u32::try_from(self.functions.len()).expect("fewer than 2^32 functions"));
        self.functions.push(f);
        id
    }

    /// Records that `partial` is the derivative of `f` by its argument `k`.
    pub fn set_partial(&mut self, f: FnId, k: usize, partial: FnId) {
        let parts = &mut self.functions[f.0 as usize].partials;
        if parts.len() <= k {
            parts.resize(k + 1, None);
        }
        parts[k] = Some(partial);
    }

    /// Adds `node` (or finds the equal node already there).
    pub fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.memo.get(&node) {
            return id;
        }
        let id = Id(u32::try_from(self.nodes.len()).expect("fewer than 2^32 nodes"));
        self.nodes.push(node.clone());
        self.memo.insert(node, id);
        id
    }

    /// The constant of `id`, if it is one.
    #[must_use]
    pub fn as_num(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Num(bits) => Some(f64::from_bits(*bits)),
            _ => None,
        }
    }

    /// The constant `v`. Negative zero is stored as zero.
    pub fn num(&mut self, v: f64) -> Id {
        let v = if v == 0.0 { 0.0 } else { v };
        self.intern(Node::Num(v.to_bits()))
    }

    /// The leaf named `name`.
    pub fn var(&mut self, name: &str) -> Id {
        let s = self.sym(name);
        self.intern(Node::Var(s))
    }

    /// The leaf of symbol `s`.
    pub fn var_sym(&mut self, s: Sym) -> Id {
        self.intern(Node::Var(s))
    }

    /// Folds `f` over constants when the result is finite.
    fn fold(&mut self, args: &[Id], f: impl FnOnce(&[f64]) -> f64) -> Option<Id> {
        let vals: Option<Vec<f64>> = args.iter().map(|&a| self.as_num(a)).collect();
        let v = f(&vals?);
        v.is_finite().then(|| self.num(v))
    }

    fn is(&self, id: Id, v: f64) -> bool {
        self.as_num(id) == Some(v)
    }

    /// Splits `c * x` (or `-x`, or `x`) into the constant factor and the rest.
    fn coef_term(&self, id: Id) -> (f64, Option<Id>) {
        match self.node(id) {
            Node::Num(b) => (f64::from_bits(*b), None),
            Node::Neg(x) => {
                let (c, t) = self.coef_term(*x);
                (-c, t)
            }
            Node::Mul(a, b) => match self.as_num(*a) {
                Some(c) => (c, Some(*b)),
                None => (1.0, Some(id)),
            },
            _ => (1.0, Some(id)),
        }
    }

    /// `c * t` with the usual shortcuts.
    fn scaled(&mut self, c: f64, t: Id) -> Id {
        if c == 1.0 {
            t
        } else if c == -1.0 {
            self.neg(t)
        } else {
            let c = self.num(c);
            self.mul(c, t)
        }
    }

    /// Merges `a + sa*b` when both are multiples of one term (like terms).
    fn like_terms(&mut self, a: Id, b: Id, sign: f64) -> Option<Id> {
        let (ca, ta) = self.coef_term(a);
        let (cb, tb) = self.coef_term(b);
        if ta.is_none() || ta != tb {
            return None;
        }
        let c = ca + sign * cb;
        Some(if c == 0.0 {
            self.num(0.0)
        } else {
            self.scaled(c, ta?)
        })
    }

    /// `a + b`.
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        if let Some(r) = self.fold(&[a, b], |v| v[0] + v[1]) {
            return r;
        }
        if self.is(a, 0.0) {
            return b;
        }
        if self.is(b, 0.0) {
            return a;
        }
        if let Some(r) = self.like_terms(a, b, 1.0) {
            return r;
        }
        if let Some(c) = self.as_num(b).filter(|c| *c < 0.0) {
            let m = self.num(-c);
            return self.sub(a, m);
        }
        match (self.node(a).clone(), self.node(b).clone()) {
            (_, Node::Neg(y)) => self.sub(a, y),
            (Node::Neg(x), _) => self.sub(b, x),
            _ => self.intern(Node::Add(a, b)),
        }
    }

    /// `a - b`.
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        if let Some(r) = self.fold(&[a, b], |v| v[0] - v[1]) {
            return r;
        }
        if self.is(b, 0.0) {
            return a;
        }
        if self.is(a, 0.0) {
            return self.neg(b);
        }
        if let Some(r) = self.like_terms(a, b, -1.0) {
            return r;
        }
        if let Some(c) = self.as_num(b).filter(|c| *c < 0.0) {
            let m = self.num(-c);
            return self.add(a, m);
        }
        match self.node(b).clone() {
            Node::Neg(y) => self.add(a, y),
            _ => self.intern(Node::Sub(a, b)),
        }
    }

    /// `-a`.
    pub fn neg(&mut self, a: Id) -> Id {
        if let Some(r) = self.fold(&[a], |v| -v[0]) {
            return r;
        }
        match self.node(a).clone() {
            Node::Neg(x) => x,
            Node::Mul(c, x) if self.as_num(c).is_some() => {
                let c = self.as_num(c).unwrap_or(1.0);
                self.scaled(-c, x)
            }
            Node::Sub(x, y) => self.sub(y, x),
            _ => self.intern(Node::Neg(a)),
        }
    }

    /// Splits `x^n` (integer constant `n`) into base and exponent; anything else is `x^1`.
    fn base_exp(&self, id: Id) -> (Id, Option<f64>) {
        match self.node(id) {
            Node::Pow(b, e) => match self.as_num(*e) {
                Some(n) if n.fract() == 0.0 => (*b, Some(n)),
                _ => (id, None),
            },
            _ => (id, Some(1.0)),
        }
    }

    /// `a * b`.
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        if let Some(r) = self.fold(&[a, b], |v| v[0] * v[1]) {
            return r;
        }
        if self.is(a, 0.0) || self.is(b, 0.0) {
            return self.num(0.0);
        }
        if self.is(a, 1.0) {
            return b;
        }
        if self.is(b, 1.0) {
            return a;
        }
        if self.is(a, -1.0) {
            return self.neg(b);
        }
        if self.as_num(b).is_some() && self.as_num(a).is_none() {
            return self.mul(b, a);
        }
        self.mul_general(a, b)
    }

    fn mul_general(&mut self, a: Id, b: Id) -> Id {
        let (ba, ea) = self.base_exp(a);
        let (bb, eb) = self.base_exp(b);
        if let (true, Some(ea), Some(eb)) = (ba == bb, ea, eb) {
            let e = self.num(ea + eb);
            return self.pow(ba, e);
        }
        match (self.node(a).clone(), self.node(b).clone()) {
            (Node::Neg(x), Node::Neg(y)) => self.mul(x, y),
            (Node::Neg(x), _) => {
                let p = self.mul(x, b);
                self.neg(p)
            }
            (_, Node::Neg(y)) => {
                let p = self.mul(a, y);
                self.neg(p)
            }
            (Node::Mul(c, x), _) if self.as_num(c).is_some() => {
                let xb = self.mul(x, b);
                self.mul(c, xb)
            }
            (Node::Num(_), Node::Mul(c, y)) if self.as_num(c).is_some() => {
                let cc = self.mul(a, c);
                self.mul(cc, y)
            }
            _ => self.intern(Node::Mul(a, b)),
        }
    }

    /// `a / b`.
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        if let Some(r) = self.fold(&[a, b], |v| v[0] / v[1]) {
            return r;
        }
        if self.is(b, 1.0) {
            return a;
        }
        if self.is(b, -1.0) {
            return self.neg(a);
        }
        if self.is(a, 0.0) && !self.is(b, 0.0) {
            return a;
        }
        if a == b {
            return self.num(1.0);
        }
        let (ba, ea) = self.base_exp(a);
        let (bb, eb) = self.base_exp(b);
        if let (true, Some(ea), Some(eb)) = (ba == bb, ea, eb) {
            let e = self.num(ea - eb);
            return self.pow(ba, e);
        }
        match (self.node(a).clone(), self.node(b).clone()) {
            (Node::Neg(x), Node::Neg(y)) => self.div(x, y),
            (Node::Neg(x), _) => {
                let q = self.div(x, b);
                self.neg(q)
            }
            _ => self.intern(Node::Div(a, b)),
        }
    }

    /// `a ^ b`.
    pub fn pow(&mut self, a: Id, b: Id) -> Id {
        if let Some(r) = self.fold(&[a, b], |v| crate::rt::powf(v[0], v[1])) {
            return r;
        }
        if self.is(b, 0.0) {
            return self.num(1.0);
        }
        if self.is(b, 1.0) {
            return a;
        }
        let (base, e) = self.base_exp(a);
        match (e, self.as_num(b)) {
            (Some(m), Some(n)) if m != 1.0 && n.fract() == 0.0 => {
                let e = self.num(m * n);
                self.pow(base, e)
            }
            _ => self.intern(Node::Pow(a, b)),
        }
    }

    /// A call of a builtin, folded when every argument is a constant.
    pub fn builtin(&mut self, f: Builtin, args: &[Id]) -> Id {
        if let Some(r) = self.fold(args, |v| f.apply(v)) {
            return r;
        }
        self.intern(Node::Call(Callee::Builtin(f), args.into()))
    }

    /// A call of the user function `f`.
    pub fn call(&mut self, f: FnId, args: &[Id]) -> Id {
        self.intern(Node::Call(Callee::User(f), args.into()))
    }

    /// `branches[k]`, folded when `k` is a constant or every branch is the same node.
    pub fn select(&mut self, k: Id, branches: &[Id]) -> Id {
        if let Some(kv) = self.as_num(k) {
            return branches[select_index(kv, branches.len())];
        }
        if branches.windows(2).all(|w| w[0] == w[1]) {
            return branches[0];
        }
        self.intern(Node::Select(k, branches.into()))
    }

    /// The children of a node, in order.
    #[must_use]
    pub fn children(&self, id: Id) -> Vec<Id> {
        match self.node(id) {
            Node::Num(_) | Node::Var(_) => Vec::new(),
            Node::Neg(a) => vec![*a],
            Node::Add(a, b)
            | Node::Sub(a, b)
            | Node::Mul(a, b)
            | Node::Div(a, b)
            | Node::Pow(a, b) => {
                vec![*a, *b]
            }
            Node::Call(_, args) => args.to_vec(),
            Node::Select(k, bs) => std::iter::once(*k).chain(bs.iter().copied()).collect(),
        }
    }

    /// The node `id` rebuilt through the simplifying constructors with every child `c`
    /// replaced by `f(self, c)` (children in order; leaves are returned as they are).
    pub fn map_children(&mut self, id: Id, f: &mut dyn FnMut(&mut Graph, Id) -> Id) -> Id {
        let node = self.node(id).clone();
        match node {
            Node::Num(_) | Node::Var(_) => id,
            Node::Neg(a) => {
                let a = f(self, a);
                self.neg(a)
            }
            Node::Add(a, b)
            | Node::Sub(a, b)
            | Node::Mul(a, b)
            | Node::Div(a, b)
            | Node::Pow(a, b) => {
                let (a, b) = (f(self, a), f(self, b));
                match node {
                    Node::Add(..) => self.add(a, b),
                    Node::Sub(..) => self.sub(a, b),
                    Node::Mul(..) => self.mul(a, b),
                    Node::Div(..) => self.div(a, b),
                    _ => self.pow(a, b),
                }
            }
            Node::Call(callee, args) => {
                let args: Vec<Id> = args.iter().map(|&a| f(self, a)).collect();
                match callee {
                    Callee::Builtin(b) => self.builtin(b, &args),
                    Callee::User(u) => self.call(u, &args),
                }
            }
            Node::Select(k, bs) => {
                let k = f(self, k);
                let bs: Vec<Id> = bs.iter().map(|&b| f(self, b)).collect();
                self.select(k, &bs)
            }
        }
    }
}

pub use crate::rt::select_index;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_consing_shares_equal_subexpressions() {
        let mut g = Graph::new();
        let x = g.var("x");
        let y = g.var("y");
        let a = g.add(x, y);
        let b = g.add(x, y);
        assert_eq!(a, b);
    }

    #[test]
    fn local_simplification() {
        let mut g = Graph::new();
        let x = g.var("x");
        let zero = g.num(0.0);
        let one = g.num(1.0);
        let two = g.num(2.0);
        assert_eq!(g.add(x, zero), x);
        assert_eq!(g.mul(one, x), x);
        assert_eq!(g.mul(zero, x), zero);
        let xx = g.mul(x, x);
        assert_eq!(g.node(xx), &Node::Pow(x, two));
        let two_x = g.mul(two, x);
        let three_x = g.add(two_x, x);
        assert_eq!(g.coef_term(three_x), (3.0, Some(x)));
        assert_eq!(g.sub(three_x, three_x), zero);
        let nx = g.neg(x);
        assert_eq!(g.neg(nx), x);
        assert_eq!(g.div(x, x), one);
        let x3 = g.mul(xx, x);
        let back = g.div(x3, xx);
        assert_eq!(back, x);
    }
}
