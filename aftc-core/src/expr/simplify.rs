//! Global simplification: sums and products are flattened, like terms and equal bases
//! merged, constants folded, and the result rebuilt through the simplifying constructors.
//! Terms keep the order of their first appearance, so a simplified formula still reads
//! like the one that was written.

use super::graph::{Graph, Id, Node};
use std::collections::HashMap;

/// A flattened sum: `konst + Σ coef·term`.
#[derive(Default)]
struct Sum {
    konst: f64,
    terms: Vec<(Id, f64)>,
}

/// A flattened product: `(num · Π base^exp, exp > 0) / (den · Π base^-exp, exp < 0)`.
struct Product {
    num: f64,
    den: f64,
    factors: Vec<(Id, f64)>,
}

fn merge(list: &mut Vec<(Id, f64)>, id: Id, by: f64) {
    match list.iter_mut().find(|(t, _)| *t == id) {
        Some((_, c)) => *c += by,
        None => list.push((id, by)),
    }
}

impl Graph {
    /// Simplifies `id` bottom-up.
    ///
    /// ```
    /// use aftc_core::expr::{Graph, parse::parse_expr};
    /// let mut g = Graph::new();
    /// let x = g.var("x");
    /// let y = g.var("y");
    /// let a = g.add(x, y);
    /// let b = g.sub(a, x);           // x + y - x
    /// let c = g.mul(b, y);           // (x + y - x) * y
    /// let s = g.simplify(c);
    /// assert_eq!(g.print(s), "y^2");
    /// ```
    pub fn simplify(&mut self, id: Id) -> Id {
        let mut memo = HashMap::new();
        self.simplify_memo(id, &mut memo)
    }

    fn simplify_memo(&mut self, id: Id, memo: &mut HashMap<Id, Id>) -> Id {
        if let Some(&r) = memo.get(&id) {
            return r;
        }
        let rebuilt = self.rebuild(id, memo);
        let r = match self.node(rebuilt) {
            Node::Add(..) | Node::Sub(..) | Node::Neg(_) => self.collect_sum(rebuilt),
            Node::Mul(..) | Node::Div(..) => self.collect_product(rebuilt),
            _ => rebuilt,
        };
        memo.insert(id, r);
        r
    }

    /// The node with simplified children, through the simplifying constructors.
    fn rebuild(&mut self, id: Id, memo: &mut HashMap<Id, Id>) -> Id {
        self.map_children(id, &mut |g, a| g.simplify_memo(a, memo))
    }

    fn flatten_sum(&self, id: Id, sign: f64, out: &mut Sum) {
        match self.node(id) {
            Node::Add(a, b) => {
                self.flatten_sum(*a, sign, out);
                self.flatten_sum(*b, sign, out);
            }
            Node::Sub(a, b) => {
                self.flatten_sum(*a, sign, out);
                self.flatten_sum(*b, -sign, out);
            }
            Node::Neg(a) => self.flatten_sum(*a, -sign, out),
            Node::Num(b) => out.konst += sign * f64::from_bits(*b),
            Node::Mul(c, t) if self.as_num(*c).is_some() => {
                let c = self.as_num(*c).unwrap_or(1.0);
                merge(&mut out.terms, *t, sign * c);
            }
            _ => merge(&mut out.terms, id, sign),
        }
    }

    fn collect_sum(&mut self, id: Id) -> Id {
        let mut sum = Sum::default();
        self.flatten_sum(id, 1.0, &mut sum);
        let mut acc: Option<Id> = None;
        // Lead with a positive term where there is one, so the sum does not start with `-`.
        sum.terms.sort_by_key(|&(_, c)| c < 0.0);
        for (t, c) in sum.terms.into_iter().filter(|&(_, c)| c != 0.0) {
            let mag = self.num(c.abs());
            let term = self.mul(mag, t);
            acc = Some(match acc {
                None if c < 0.0 => self.neg(term),
                None => term,
                Some(a) if c < 0.0 => self.sub(a, term),
                Some(a) => self.add(a, term),
            });
        }
        let k = self.num(sum.konst.abs());
        match acc {
            None => self.num(sum.konst),
            Some(a) if sum.konst < 0.0 => self.sub(a, k),
            Some(a) => self.add(a, k),
        }
    }

    fn flatten_product(&self, id: Id, exp: f64, out: &mut Product) {
        match self.node(id) {
            Node::Mul(a, b) => {
                self.flatten_product(*a, exp, out);
                self.flatten_product(*b, exp, out);
            }
            Node::Div(a, b) => {
                self.flatten_product(*a, exp, out);
                self.flatten_product(*b, -exp, out);
            }
            Node::Neg(a) => {
                out.num = -out.num;
                self.flatten_product(*a, exp, out);
            }
            Node::Num(b) if exp == 1.0 => out.num *= f64::from_bits(*b),
            Node::Num(b) if exp == -1.0 => out.den *= f64::from_bits(*b),
            Node::Pow(b, e) if self.as_num(*e).is_some_and(|n| n.fract() == 0.0) => {
                let n = self.as_num(*e).unwrap_or(1.0);
                merge(&mut out.factors, *b, exp * n);
            }
            _ => merge(&mut out.factors, id, exp),
        }
    }

    fn collect_product(&mut self, id: Id) -> Id {
        let mut p = Product {
            num: 1.0,
            den: 1.0,
            factors: Vec::new(),
        };
        self.flatten_product(id, 1.0, &mut p);
        let mut num = self.num(p.num.abs());
        let mut den = self.num(p.den.abs());
        for (b, e) in p.factors {
            let e_abs = self.num(e.abs());
            let f = self.pow(b, e_abs);
            if e > 0.0 {
                num = self.mul(num, f);
            } else if e < 0.0 {
                den = self.mul(den, f);
            }
        }
        let q = self.div(num, den);
        if (p.num < 0.0) != (p.den < 0.0) {
            self.neg(q)
        } else {
            q
        }
    }
}
