//! Rewrites that make the scheduled code do less, applied to the program's graph before
//! scheduling (so that the interpreter and generated code, which run the same schedule,
//! still agree to the bit). Each keeps the domain of definition: no factor that may be
//! zero or undefined is cancelled or moved out of a denominator.
//!
//! - **Quotients after exact scaling**: `(2^k·a)/b` becomes `2^k·(a/b)`, which is the same
//!   number (scaling by a power of two commutes with rounding) and shares `a/b` with its
//!   other uses (`2·Δ/Φ` and `Δ/Φ`).
//! - **Divisions by a power of two**: `a/2^k` becomes `2^-k·a`, the same number (both are
//!   `a·2^-k` rounded once) for a multiplication instead of a division.
//! - **Squares of products**: `x²·y²·z²` becomes `(x·y·z)²`: one square, not three.
//! - **One fraction**: a user function's body, its calls of other user functions inlined,
//!   becomes one quotient over the least common denominator of its fractions when that
//!   takes fewer divisions (`Δ = B·∂B/∂s`: one division where three were).

use super::Output;
use crate::expr::{Callee, FnId, Graph, Id, Node, Rat, Sym};
use std::collections::{HashMap, HashSet};

/// Applies the first three rewrites to expressions of one graph, remembering results.
#[derive(Default)]
pub struct Rewriter {
    memo: HashMap<Id, Id>,
}

impl Rewriter {
    /// `id` rewritten (bottom-up).
    pub fn run(&mut self, g: &mut Graph, id: Id) -> Id {
        if let Some(&r) = self.memo.get(&id) {
            return r;
        }
        let rebuilt = g.map_children(id, &mut |g, c| self.run(g, c));
        let r = local(g, rebuilt).map_or(rebuilt, |r| self.run(g, r));
        self.memo.insert(id, r);
        r
    }

    /// `outputs` and `defs` with their formulas rewritten.
    pub fn outputs(
        &mut self,
        g: &mut Graph,
        mut outputs: Vec<Output>,
        mut defs: HashMap<Sym, Id>,
    ) -> (Vec<Output>, HashMap<Sym, Id>) {
        for o in &mut outputs {
            o.expr = self.run(g, o.expr);
        }
        for e in defs.values_mut() {
            *e = self.run(g, *e);
        }
        (outputs, defs)
    }
}

/// Whether a rational is `±2^k` for an integer `k` (multiplying by it is exact).
fn power_of_two(r: &Rat) -> bool {
    let one = |x: &num_bigint::BigInt| x.magnitude().count_ones() == 1;
    one(r.numer()) && one(r.denom())
}

/// Whether a rational is `±2^k` for an integer `|k| <= 1000`, whose reciprocal is a
/// normal `f64` (dividing by it is multiplying by its reciprocal, exactly).
fn small_power_of_two(r: &Rat) -> bool {
    let k = r.numer().bits().abs_diff(r.denom().bits());
    power_of_two(r) && k <= 1000
}

/// One rewrite at the root of `id`, if one applies.
fn local(g: &mut Graph, id: Id) -> Option<Id> {
    match g.node(id).clone() {
        Node::Div(a, b) => {
            if let Some(r) = g.as_rat(b).filter(|r| small_power_of_two(r)) {
                let reciprocal = g.rat(r.recip());
                return Some(g.mul(reciprocal, a));
            }
            let Node::Mul(c, x) = g.node(a).clone() else {
                return None;
            };
            g.as_rat(c).filter(|r| power_of_two(r))?;
            let q = g.div(x, b);
            Some(g.mul(c, q))
        }
        Node::Mul(..) => {
            let factors = product_factors(g, id);
            let squares: Vec<Id> = factors.iter().filter_map(|&f| square_base(g, f)).collect();
            if squares.len() < 2 {
                return None;
            }
            let base = squares.into_iter().reduce(|a, b| g.mul(a, b))?;
            let two = g.int(2);
            let square = g.pow(base, two);
            let rest: Vec<Id> = factors
                .into_iter()
                .filter(|&f| square_base(g, f).is_none())
                .collect();
            Some(rest.into_iter().rev().fold(square, |acc, f| g.mul(f, acc)))
        }
        _ => None,
    }
}

/// The factors of a product, left to right.
fn product_factors(g: &Graph, id: Id) -> Vec<Id> {
    match g.node(id) {
        Node::Mul(a, b) => {
            let mut v = product_factors(g, *a);
            v.extend(product_factors(g, *b));
            v
        }
        _ => vec![id],
    }
}

/// `x` when `id` is `x²`.
fn square_base(g: &Graph, id: Id) -> Option<Id> {
    match g.node(id) {
        Node::Pow(x, e) if g.as_int(*e) == Some(2) => Some(*x),
        _ => None,
    }
}

/// A quotient `num / Π atom^k`, the powers `k > 0`.
struct Frac {
    num: Id,
    den: Vec<(Id, i64)>,
}

/// `body` (of a user function) as one fraction, its calls of user
/// functions inlined, if that has fewer divisions than `body`.
pub fn one_fraction(g: &mut Graph, body: Id) -> Option<Id> {
    let inlined = inline(g, body, &HashMap::new(), &mut HashMap::new());
    let f = frac(g, inlined);
    if f.den.is_empty() {
        return None;
    }
    let den = den_product(g, &f.den);
    let one = g.div(f.num, den);
    (divisions(g, one) < divisions(g, body)).then_some(one)
}

/// `id` with its user calls replaced by their bodies (arguments substituted) and `env`'s
/// symbols by their values.
fn inline(g: &mut Graph, id: Id, env: &HashMap<Sym, Id>, memo: &mut HashMap<Id, Id>) -> Id {
    if let Some(&r) = memo.get(&id) {
        return r;
    }
    let r = match g.node(id).clone() {
        Node::Var(s) => env.get(&s).copied().unwrap_or(id),
        Node::Call(Callee::User(f), args) => {
            let args: Vec<Id> = args.iter().map(|&a| inline(g, a, env, memo)).collect();
            let func = g.function(f).clone();
            let inner: HashMap<Sym, Id> = func.args.iter().copied().zip(args).collect();
            inline(g, func.body, &inner, &mut HashMap::new())
        }
        _ => g.map_children(id, &mut |g, c| inline(g, c, env, memo)),
    };
    memo.insert(id, r);
    r
}

/// The fraction of `id`: products, quotients by non-fractions, sums and positive integer
/// powers of fractions combine; anything else is its own numerator.
fn frac(g: &mut Graph, id: Id) -> Frac {
    let whole = |id| Frac {
        num: id,
        den: Vec::new(),
    };
    match g.node(id).clone() {
        Node::Mul(a, b) => {
            let (fa, fb) = (frac(g, a), frac(g, b));
            Frac {
                num: g.mul(fa.num, fb.num),
                den: merge(&fa.den, &fb.den, |x, y| x + y),
            }
        }
        Node::Div(a, b) => {
            let (fa, fb) = (frac(g, a), frac(g, b));
            // A divisor that is itself a fraction stays whole: flattening it would move its
            // own denominator into the numerator.
            let divisor = if fb.den.is_empty() {
                factors(g, b)
            } else {
                vec![(b, 1)]
            };
            Frac {
                num: fa.num,
                den: merge(&fa.den, &divisor, |x, y| x + y),
            }
        }
        Node::Add(a, b) | Node::Sub(a, b) => {
            let (fa, fb) = (frac(g, a), frac(g, b));
            if fa.den.is_empty() && fb.den.is_empty() {
                return whole(id);
            }
            let lcd = merge(&fa.den, &fb.den, i64::max);
            let scale = |g: &mut Graph, f: &Frac| {
                let rest: Vec<(Id, i64)> = merge(&lcd, &f.den, |x, y| x - y);
                let m = den_product(g, &rest);
                g.mul(f.num, m)
            };
            let (na, nb) = (scale(g, &fa), scale(g, &fb));
            let num = if matches!(g.node(id), Node::Add(..)) {
                g.add(na, nb)
            } else {
                g.sub(na, nb)
            };
            Frac { num, den: lcd }
        }
        Node::Neg(a) => {
            let fa = frac(g, a);
            Frac {
                num: g.neg(fa.num),
                den: fa.den,
            }
        }
        Node::Pow(a, e) => match g.as_int(e) {
            Some(n) if n > 0 => {
                let fa = frac(g, a);
                Frac {
                    num: g.pow(fa.num, e),
                    den: fa.den.iter().map(|&(x, k)| (x, k * n)).collect(),
                }
            }
            _ => whole(id),
        },
        _ => whole(id),
    }
}

/// The atoms of a product with their positive integer powers.
fn factors(g: &Graph, id: Id) -> Vec<(Id, i64)> {
    match g.node(id) {
        Node::Mul(a, b) => {
            let (fa, fb) = (factors(g, *a), factors(g, *b));
            merge(&fa, &fb, |x, y| x + y)
        }
        Node::Pow(x, e) => match g.as_int(*e) {
            Some(n) if n > 0 => factors(g, *x)
                .into_iter()
                .map(|(a, k)| (a, k * n))
                .collect(),
            _ => vec![(id, 1)],
        },
        _ => vec![(id, 1)],
    }
}

/// Two factor lists combined atom by atom with `op` (an atom missing from one has power
/// 0 there); atoms with power 0 are dropped. Order: first appearance.
fn merge(a: &[(Id, i64)], b: &[(Id, i64)], op: impl Fn(i64, i64) -> i64) -> Vec<(Id, i64)> {
    let mut atoms: Vec<Id> = a.iter().map(|x| x.0).collect();
    atoms.extend(
        b.iter()
            .map(|x| x.0)
            .filter(|x| !a.iter().any(|y| y.0 == *x)),
    );
    let power = |v: &[(Id, i64)], x: Id| v.iter().find(|y| y.0 == x).map_or(0, |y| y.1);
    atoms
        .into_iter()
        .map(|x| (x, op(power(a, x), power(b, x))))
        .filter(|&(_, k)| k > 0)
        .collect()
}

/// `Π atom^k`, as `(Π atom)^k` when every power is `k`; `1` when empty.
fn den_product(g: &mut Graph, den: &[(Id, i64)]) -> Id {
    let one = g.int(1);
    let same = den
        .first()
        .map(|f| f.1)
        .filter(|&k| den.iter().all(|f| f.1 == k));
    if let Some(k) = same.filter(|&k| k > 1) {
        let base = den.iter().fold(one, |acc, f| g.mul(acc, f.0));
        let e = g.int(k);
        return g.pow(base, e);
    }
    den.iter().fold(one, |acc, &(x, k)| {
        let e = g.int(k);
        let p = g.pow(x, e);
        g.mul(acc, p)
    })
}

/// The number of distinct divisions (and negative powers) in `id`.
fn divisions(g: &Graph, id: Id) -> usize {
    let mut seen = HashSet::new();
    let mut todo = vec![id];
    let mut n = 0;
    while let Some(x) = todo.pop() {
        if !seen.insert(x) {
            continue;
        }
        match g.node(x) {
            Node::Div(..) => n += 1,
            Node::Pow(_, e) if g.as_int(*e).is_some_and(|k| k < 0) => n += 1,
            Node::Call(Callee::User(f), _) => {
                todo.push(g.function(*f).body);
            }
            _ => {}
        }
        todo.extend(g.children(x));
    }
    n
}

/// The user functions `id` calls (directly).
pub fn user_calls(g: &Graph, id: Id) -> Vec<FnId> {
    let mut seen = HashSet::new();
    let mut todo = vec![id];
    let mut calls = Vec::new();
    while let Some(x) = todo.pop() {
        if !seen.insert(x) {
            continue;
        }
        if let Node::Call(Callee::User(f), _) = g.node(x) {
            calls.push(*f);
        }
        todo.extend(g.children(x));
    }
    calls
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_bigint::BigInt;

    /// A division by `±2^k` becomes the multiplication by its reciprocal, with the bits of
    /// the division for every `x` (zeros, subnormals, infinities, NaN, the extremes, and
    /// bit patterns across the range); other divisors, and powers of two whose reciprocal
    /// is not a normal `f64`, stay divisions.
    #[test]
    fn divisions_by_powers_of_two_become_exact_multiplications() {
        let mut g = Graph::new();
        let x = g.var("x");
        let rat = |n: BigInt, d: BigInt| Rat::new(n, d);
        let one = || BigInt::from(1);
        let divisors = [
            (rat(BigInt::from(2), one()), true),
            (rat(BigInt::from(-4), one()), true),
            (rat(one(), BigInt::from(8)), true),
            (rat(one() << 1000, one()), true),
            (rat(BigInt::from(3), one()), false),
            (rat(BigInt::from(2), BigInt::from(3)), false),
            (rat(one() << 1100, one()), false),
        ];
        let mut xs = vec![0.0, -0.0, 1.0, -3.5, 5e-324, -2.2e-308, 1.7e308, f64::MAX];
        xs.extend([
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ]);
        xs.extend((0..2000u64).map(|i| f64::from_bits(i.wrapping_mul(0x9E37_79B9_7F4A_7C15))));
        let sym = g.lookup("x").unwrap();
        for (d, rewritten) in divisors {
            let c = g.rat(d.clone());
            let q = g.div(x, c);
            let r = Rewriter::default().run(&mut g, q);
            assert_eq!(matches!(g.node(r), Node::Mul(..)), rewritten, "x/{d}");
            for &v in &xs {
                let env = |s: Sym| (s == sym).then_some(v);
                let (want, got) = (g.eval(q, &env), g.eval(r, &env));
                assert_eq!(want.to_bits(), got.to_bits(), "x/{d} at x = {v:e}");
            }
        }
    }
}
