//! Expressions compiled to a tape: the nodes reachable from some roots in topological
//! order, evaluated fast in `f64` (by the same `aftc_core::rt` functions as
//! [`Graph::eval`]) or rigorously on [`Interval`]s. [`ExprFn`] is the tape as an
//! [`IntervalFn`] for the branch-and-bound, with its gradient from symbolic derivatives.

use crate::interval::{Interval, IntervalFn, round};
use aftc_core::expr::{Builtin, Callee, Graph, Id, Node, Sym, pow};
use std::collections::HashMap;

/// One instruction; operands are earlier slots.
#[derive(Clone, Debug)]
enum Op {
    Const(f64),
    Var(usize),
    Neg(usize),
    Add(usize, usize),
    Sub(usize, usize),
    Mul(usize, usize),
    Div(usize, usize),
    Pow(usize, usize),
    Call(Builtin, Vec<usize>),
    Select(usize, Vec<usize>),
}

/// A compiled set of expressions over the variables `vars` (slot `i` of an input is
/// variable `vars[i]`).
#[derive(Clone, Debug)]
pub struct Tape {
    ops: Vec<Op>,
    outputs: Vec<usize>,
    n_vars: usize,
    /// Evaluate `sign` as on the interior of the box (`[0, w]` has sign 1), which is what
    /// a derivative needs: a derivative is only used on the interior.
    interior_sign: bool,
}

/// A node that cannot be compiled: a free symbol that is not a variable, or a user call
/// left after inlining.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("cannot evaluate `{0}`: not a variable of the claim")]
pub struct CompileError(pub String);

impl Tape {
    /// Compiles `roots` (each an output) over `vars`.
    pub fn new(g: &Graph, roots: &[Id], vars: &[Sym]) -> Result<Self, CompileError> {
        let mut c = Compiler {
            g,
            vars,
            slots: HashMap::new(),
            ops: Vec::new(),
        };
        let outputs = roots.iter().map(|&r| c.slot(r)).collect::<Result<_, _>>()?;
        Ok(Tape {
            ops: c.ops,
            outputs,
            n_vars: vars.len(),
            interior_sign: false,
        })
    }

    /// The number of variables.
    pub fn n_vars(&self) -> usize {
        self.n_vars
    }

    /// Every output at the point `x`, in f64.
    pub fn eval(&self, x: &[f64]) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.ops.len());
        for op in &self.ops {
            let r = eval_f64(op, &v, x);
            v.push(r);
        }
        self.outputs.iter().map(|&o| v[o]).collect()
    }

    /// Every output's enclosure over the box `x` (outward rounded).
    pub fn eval_interval(&self, x: &[Interval]) -> Vec<Interval> {
        let mut v: Vec<Interval> = Vec::with_capacity(self.ops.len());
        for op in &self.ops {
            let r = match op {
                Op::Call(Builtin::Sign, a) if self.interior_sign => interior_sign(v[a[0]]),
                _ => eval_iv(op, &v, x),
            };
            v.push(r);
        }
        self.outputs.iter().map(|&o| v[o]).collect()
    }
}

struct Compiler<'a> {
    g: &'a Graph,
    vars: &'a [Sym],
    slots: HashMap<Id, usize>,
    ops: Vec<Op>,
}

impl Compiler<'_> {
    fn slot(&mut self, id: Id) -> Result<usize, CompileError> {
        if let Some(&s) = self.slots.get(&id) {
            return Ok(s);
        }
        let op = self.op(id)?;
        self.ops.push(op);
        let s = self.ops.len() - 1;
        self.slots.insert(id, s);
        Ok(s)
    }

    fn op(&mut self, id: Id) -> Result<Op, CompileError> {
        let node = self.g.node(id).clone();
        let s = |c: &mut Self, a: Id| c.slot(a);
        Ok(match node {
            Node::Num(b) => Op::Const(f64::from_bits(b)),
            Node::Var(v) => match self.vars.iter().position(|&x| x == v) {
                Some(i) => Op::Var(i),
                None => return Err(CompileError(self.g.name(v).to_string())),
            },
            Node::Neg(a) => Op::Neg(s(self, a)?),
            Node::Add(a, b) => Op::Add(s(self, a)?, s(self, b)?),
            Node::Sub(a, b) => Op::Sub(s(self, a)?, s(self, b)?),
            Node::Mul(a, b) => Op::Mul(s(self, a)?, s(self, b)?),
            Node::Div(a, b) => Op::Div(s(self, a)?, s(self, b)?),
            Node::Pow(a, b) => Op::Pow(s(self, a)?, s(self, b)?),
            Node::Call(Callee::Builtin(f), args) => {
                let a = args.iter().map(|&a| s(self, a)).collect::<Result<_, _>>()?;
                Op::Call(f, a)
            }
            Node::Call(Callee::User(f), _) => {
                return Err(CompileError(self.g.function(f).name.clone()));
            }
            Node::Select(k, bs) => {
                let k = s(self, k)?;
                let b = bs.iter().map(|&b| s(self, b)).collect::<Result<_, _>>()?;
                Op::Select(k, b)
            }
        })
    }
}

fn eval_f64(op: &Op, v: &[f64], x: &[f64]) -> f64 {
    match op {
        Op::Const(c) => *c,
        Op::Var(i) => x[*i],
        Op::Neg(a) => -v[*a],
        Op::Add(a, b) => v[*a] + v[*b],
        Op::Sub(a, b) => v[*a] - v[*b],
        Op::Mul(a, b) => v[*a] * v[*b],
        Op::Div(a, b) => v[*a] / v[*b],
        Op::Pow(a, b) => pow(v[*a], v[*b]),
        Op::Call(f, a) => f.apply(&a.iter().map(|&i| v[i]).collect::<Vec<_>>()),
        Op::Select(k, bs) => v[bs[aftc_core::expr::select_index(v[*k], bs.len())]],
    }
}

/// `[lo, hi]`, or the whole line when the ends are not an interval.
fn iv(lo: f64, hi: f64) -> Interval {
    Interval::new(lo, hi).unwrap_or(Interval::ENTIRE)
}

/// An enclosure of the constant `c` (infinite constants only bound the line).
fn constant(c: f64) -> Interval {
    Interval::point(c).unwrap_or(Interval::ENTIRE)
}

fn eval_iv(op: &Op, v: &[Interval], x: &[Interval]) -> Interval {
    match op {
        Op::Const(c) => constant(*c),
        Op::Var(i) => x[*i],
        Op::Neg(a) => -v[*a],
        Op::Add(a, b) => v[*a] + v[*b],
        Op::Sub(a, b) => v[*a] - v[*b],
        Op::Mul(a, b) if a == b => v[*a].sqr(),
        Op::Mul(a, b) => v[*a] * v[*b],
        Op::Div(a, b) => v[*a].checked_div(v[*b]).unwrap_or(Interval::ENTIRE),
        Op::Pow(a, b) => power(v[*a], v[*b]),
        Op::Call(f, a) => builtin(*f, &a.iter().map(|&i| v[i]).collect::<Vec<_>>()),
        Op::Select(k, bs) => select(v[*k], bs, v),
    }
}

/// The sign of the interior points of `x`: `1` on `[0, w]`, `-1` on `[-w, 0]`.
fn interior_sign(x: Interval) -> Interval {
    if x.lo() >= 0.0 && x.hi() > 0.0 {
        Interval::ONE
    } else if x.hi() <= 0.0 && x.lo() < 0.0 {
        -Interval::ONE
    } else {
        x.sign()
    }
}

/// `a^b`: integer constant exponents exactly, otherwise `exp(b ln a)` for `a > 0`.
fn power(a: Interval, b: Interval) -> Interval {
    let n = b.lo();
    if b.lo() == b.hi() && n.fract() == 0.0 && n.abs() <= f64::from(i32::MAX) {
        return a.powi(n as i32).unwrap_or(Interval::ENTIRE);
    }
    if b.lo() == 0.5 && b.hi() == 0.5 {
        return a.sqrt().unwrap_or(Interval::ENTIRE);
    }
    a.ln().map_or(Interval::ENTIRE, |l| (b * l).exp())
}

/// A rigorous enclosure of a builtin over boxes (the whole line where none is known).
fn builtin(f: Builtin, a: &[Interval]) -> Interval {
    let x = a[0];
    match f {
        Builtin::Sin => x.sin(),
        Builtin::Cos => x.cos(),
        Builtin::Tan => x.sin().checked_div(x.cos()).unwrap_or(Interval::ENTIRE),
        Builtin::Atan2 => {
            let pi = round::next_up(std::f64::consts::PI);
            iv(-pi, pi)
        }
        Builtin::Exp => x.exp(),
        Builtin::Ln => x.ln().unwrap_or(Interval::ENTIRE),
        Builtin::Sqrt => x.sqrt().unwrap_or(Interval::ENTIRE),
        Builtin::Tanh => x.tanh(),
        Builtin::Abs => x.abs(),
        Builtin::Sign => x.sign(),
        Builtin::Min => x.min(a[1]),
        Builtin::Max => x.max(a[1]),
    }
}

/// The hull of the branches `k` may select.
fn select(k: Interval, bs: &[usize], v: &[Interval]) -> Interval {
    let first = aftc_core::expr::select_index(k.lo(), bs.len());
    let last = aftc_core::expr::select_index(k.hi(), bs.len());
    if !k.is_bounded() {
        return bs
            .iter()
            .map(|&b| v[b])
            .reduce(Interval::hull)
            .unwrap_or(Interval::ENTIRE);
    }
    (first.min(last)..=first.max(last))
        .map(|i| v[bs[i]])
        .reduce(Interval::hull)
        .unwrap_or(Interval::ENTIRE)
}

/// An expression as an [`IntervalFn`], with its gradient (from [`aftc_core::diff::diff`])
/// when the expression is locally Lipschitz: not when it uses `sign`, `atan2` or a selection,
/// whose jumps the mean-value form of the search would step over.
pub struct ExprFn {
    f: Tape,
    grad: Option<Tape>,
}

/// Whether `id` reaches a call that jumps (`sign`, `atan2`) or a selection.
fn has_jumps(g: &Graph, id: Id) -> bool {
    let mut stack = vec![id];
    let mut seen = std::collections::HashSet::new();
    while let Some(n) = stack.pop() {
        if !seen.insert(n) {
            continue;
        }
        match g.node(n) {
            Node::Call(Callee::Builtin(Builtin::Sign | Builtin::Atan2), _) | Node::Select(..) => {
                return true;
            }
            _ => stack.extend(g.children(n)),
        }
    }
    false
}

impl ExprFn {
    /// The function `f` over `vars`.
    pub fn new(g: &mut Graph, f: Id, vars: &[Sym]) -> Result<Self, CompileError> {
        let grad = if has_jumps(g, f) {
            None
        } else {
            let roots: Vec<Id> = vars
                .iter()
                .map(|&v| {
                    let d = aftc_core::diff::diff(g, f, v, &|_| None);
                    g.simplify(d)
                })
                .collect();
            let mut t = Tape::new(g, &roots, vars)?;
            t.interior_sign = true;
            Some(t)
        };
        Ok(ExprFn {
            f: Tape::new(g, &[f], vars)?,
            grad,
        })
    }
}

impl IntervalFn for ExprFn {
    fn n_vars(&self) -> usize {
        self.f.n_vars()
    }

    fn eval_interval(&self, x: &[Interval]) -> Interval {
        self.f.eval_interval(x)[0]
    }

    fn eval(&self, x: &[f64]) -> f64 {
        self.f.eval(x)[0]
    }

    fn grad_interval(&self, x: &[Interval]) -> Option<Vec<Interval>> {
        self.grad.as_ref().map(|t| t.eval_interval(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aftc_core::expr::lower::lower_str;

    #[test]
    fn f64_and_interval_evaluation_agree() {
        let mut g = Graph::new();
        let e = lower_str(&mut g, "abs(x) - x*tanh(x/y) + sqrt(y)^3").unwrap();
        let vars = [g.sym("x"), g.sym("y")];
        let t = Tape::new(&g, &[e], &vars).unwrap();
        let at = [0.7, 1.3];
        let env = |s| vars.iter().position(|&v| v == s).map(|i| at[i]);
        assert_eq!(t.eval(&at)[0], g.eval(e, &env));
        let bx = [
            Interval::new(0.5, 1.0).unwrap(),
            Interval::new(1.0, 2.0).unwrap(),
        ];
        assert!(t.eval_interval(&bx)[0].contains(t.eval(&at)[0]));
        assert!(Tape::new(&g, &[e], &vars[..1]).is_err());
    }

    #[test]
    fn gradients_use_the_interior_sign() {
        let mut g = Graph::new();
        let e = lower_str(&mut g, "abs(x)").unwrap();
        let x = g.lookup("x").unwrap();
        let f = ExprFn::new(&mut g, e, &[x]).unwrap();
        let grad = f
            .grad_interval(&[Interval::new(0.0, 1.0).unwrap()])
            .unwrap();
        assert_eq!(grad[0], Interval::ONE);
        let s = lower_str(&mut g, "sign(x)").unwrap();
        let jumps = ExprFn::new(&mut g, s, &[x]).unwrap();
        assert!(
            jumps
                .grad_interval(&[Interval::new(-1.0, 1.0).unwrap()])
                .is_none()
        );
    }
}
