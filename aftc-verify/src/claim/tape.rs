//! Expressions compiled to a tape — the [`Schedule`] the code generator and the interpreter
//! use, over the claim's variables as inputs — evaluated in `f64` by [`Schedule::run`] or
//! rigorously on [`Interval`]s. [`ExprFn`] is the tape as an [`IntervalFn`] for the
//! branch-and-bound, with its gradient from symbolic derivatives.

use crate::interval::{Interval, IntervalFn, round};
use aftc_core::expr::{Builtin, Callee, Constant, Graph, Id, Node, Sym};
use aftc_core::program::{Op, Output, Role, Schedule};
use std::collections::HashMap;

/// A compiled set of expressions over the variables `vars` (input `i` is `vars[i]`).
#[derive(Clone, Debug)]
pub struct Tape {
    schedule: Schedule,
    /// The enclosure of each constant step's exact value (the schedule holds only the f64
    /// nearest it): `0.1` encloses 1/10, `pi/6` encloses π/6.
    constants: Vec<Interval>,
    n_vars: usize,
    /// Evaluate `sign` as on the interior of the box (`[0, w]` has sign 1), which is what
    /// a derivative needs: a derivative is only used on the interior.
    interior_sign: bool,
}

/// An expression that cannot be compiled: it needs a name that is not a variable of the
/// claim, or calls a user function left after inlining.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("cannot evaluate the claim: {0}")]
pub struct CompileError(pub String);

impl Tape {
    /// Compiles `roots` (each an output) over `vars`.
    pub fn new(g: &Graph, roots: &[Id], vars: &[Sym]) -> Result<Self, CompileError> {
        let outputs: Vec<Output> = roots
            .iter()
            .enumerate()
            .map(|(k, &expr)| Output {
                name: format!("root {k}"),
                role: Role::Signal,
                expr,
                eq: None,
                formula: String::new(),
            })
            .collect();
        let schedule = Schedule::new(g, "claim", &[], vars, &outputs, &HashMap::new())
            .map_err(|e| CompileError(e.message))?;
        if let Some(&f) = schedule.calls().first() {
            let name = &g.function(f).name;
            return Err(CompileError(format!(
                "it calls `{name}`, which was not inlined"
            )));
        }
        let constants = schedule
            .steps
            .iter()
            .map(|st| match st.op {
                Op::Const(_) => const_interval(g, st.node),
                _ => Interval::ENTIRE,
            })
            .collect();
        Ok(Tape {
            schedule,
            constants,
            n_vars: vars.len(),
            interior_sign: false,
        })
    }

    /// The number of variables.
    pub fn n_vars(&self) -> usize {
        self.n_vars
    }

    /// Every output at the point `x`, in f64 (as the generated code computes it).
    pub fn eval(&self, x: &[f64]) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.schedule.steps.len());
        self.schedule.run(&[], x, &mut v, &|_, _| f64::NAN);
        self.schedule.outputs.iter().map(|&o| v[o]).collect()
    }

    /// Every output's enclosure over the box `x` (outward rounded).
    pub fn eval_interval(&self, x: &[Interval]) -> Vec<Interval> {
        let mut v: Vec<Interval> = Vec::with_capacity(self.schedule.steps.len());
        for (k, step) in self.schedule.steps.iter().enumerate() {
            let r = match &step.op {
                Op::Const(_) => self.constants[k],
                Op::Builtin(Builtin::Sign, a) if self.interior_sign => interior_sign(v[a[0]]),
                op => eval_iv(op, &v, x),
            };
            v.push(r);
        }
        self.schedule.outputs.iter().map(|&o| v[o]).collect()
    }
}

/// `[lo, hi]`, or the whole line when the ends are not an interval.
fn iv(lo: f64, hi: f64) -> Interval {
    Interval::new(lo, hi).unwrap_or(Interval::ENTIRE)
}

/// A rigorous enclosure of the exact value of a constant expression (`0.1`, `pi/6`,
/// `sqrt(2)`); `inf` encloses as `[MAX, inf]`.
pub fn const_interval(g: &Graph, id: Id) -> Interval {
    let arg = |a: Id| const_interval(g, a);
    match g.node(id) {
        Node::Num(r) => Interval::of_rat(r),
        Node::Const(Constant::Pi) => iv(std::f64::consts::PI, round::next_up(std::f64::consts::PI)),
        Node::Const(Constant::Inf) => iv(f64::MAX, f64::INFINITY),
        Node::Var(_) | Node::Call(Callee::User(_), _) => Interval::ENTIRE,
        Node::Neg(a) => -arg(*a),
        Node::Add(a, b) => arg(*a) + arg(*b),
        Node::Sub(a, b) => arg(*a) - arg(*b),
        Node::Mul(a, b) => arg(*a) * arg(*b),
        Node::Div(a, b) => arg(*a).checked_div(arg(*b)).unwrap_or(Interval::ENTIRE),
        Node::Pow(a, b) => match g.as_int(*b) {
            Some(n) if n.abs() <= i64::from(i32::MAX) => {
                arg(*a).powi(n as i32).unwrap_or(Interval::ENTIRE)
            }
            _ => power(arg(*a), arg(*b)),
        },
        Node::Call(Callee::Builtin(f), args) => {
            builtin(*f, &args.iter().map(|&x| arg(x)).collect::<Vec<_>>())
        }
        Node::Select(k, bs) => {
            let vals: Vec<Interval> = bs.iter().map(|&b| arg(b)).collect();
            let idx: Vec<usize> = (0..vals.len()).collect();
            select(arg(*k), &idx, &vals)
        }
    }
}

/// One step on intervals. A tape has no parameters and no user calls ([`Tape::new`]
/// refuses them); were one there, it would bound nothing (the whole line).
fn eval_iv(op: &Op, v: &[Interval], x: &[Interval]) -> Interval {
    match op {
        Op::Const(c) => Interval::point(*c).unwrap_or(Interval::ENTIRE),
        Op::Input(i) => x[*i],
        Op::Param(_) | Op::Call(..) => Interval::ENTIRE,
        Op::Neg(a) => -v[*a],
        Op::Add(a, b) => v[*a] + v[*b],
        Op::Sub(a, b) => v[*a] - v[*b],
        Op::Mul(a, b) if a == b => v[*a].sqr(),
        Op::Mul(a, b) => v[*a] * v[*b],
        Op::Div(a, b) => v[*a].checked_div(v[*b]).unwrap_or(Interval::ENTIRE),
        Op::PowI(a, n) => v[*a].powi(*n).unwrap_or(Interval::ENTIRE),
        Op::PowF(a, b) => power(v[*a], v[*b]),
        Op::Builtin(f, a) => builtin(*f, &a.iter().map(|&i| v[i]).collect::<Vec<_>>()),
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
        Builtin::Atan2 => x.atan2(a[1]),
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
pub fn has_jumps(g: &Graph, id: Id) -> bool {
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
