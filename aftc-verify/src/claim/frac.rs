//! Exact rational algebra over *atoms*: an expression becomes a sum of fractions `N / D`
//! where `N` is a polynomial in the claim's variables and its atoms (non-polynomial
//! subexpressions: `tanh(…)`, `cos(…)`, `sqrt(…)`, …, each an extra polynomial variable) and
//! `D` a product of powers of registered *factors* (polynomials, normalised to a positive
//! leading coefficient). Terms with equal `D` are added, so equal terms on both sides of a
//! claim cancel exactly; after every product and sum, factors of `D` that divide `N`
//! exactly are cancelled. Two rewrites keep atoms canonical: `x·sign(x) = |x|` and `|x|² = x²`; and
//! `sqrt(X)^(2k) = X^k`.
//!
//! Every operation is exact rational arithmetic. Cancelling a denominator factor is only
//! sound where that factor is nonzero: the denominators of a claim are proven nonzero on
//! its domain before its rational form is used ([`crate::claim::defined`]).

use crate::poly::{Poly, Rat};
use aftc_core::expr::{Builtin, Callee, Graph, Id, Node, Sym};
use num_traits::{One, Signed};
use std::collections::HashMap;

/// Exponents of the denominator factors, sorted by factor index, no zero exponents.
pub type Den = Vec<(usize, u32)>;

/// A sum of fractions with distinct denominators.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frac {
    /// `(D, N)` pairs.
    pub terms: Vec<(Den, Poly)>,
}

/// The largest integer power expanded (larger powers are atoms).
const MAX_POW: i64 = 32;

/// The converter and its registries.
pub struct Algebra<'g> {
    g: &'g mut Graph,
    vars: Vec<Sym>,
    /// The atoms' defining nodes; atom `k` is polynomial variable `vars.len() + k`.
    pub atoms: Vec<Id>,
    /// The denominator factors.
    pub factors: Vec<Poly>,
    /// Whether the budget refused a product (the results are then not to be used).
    failed: bool,
    /// The atom whose variable stands for atom `k` (itself, or an equal earlier atom).
    alias: Vec<usize>,
    n: usize,
    memo: HashMap<Id, Option<Frac>>,
    /// `(sign atom, abs atom, variable)` triples for the `x·sign(x) = |x|` rewrite.
    sign_abs: Vec<(usize, usize, usize)>,
    /// `(sin atom, cos atom)` pairs of the same argument for `sin² = 1 − cos²`.
    sin_cos: Vec<(usize, usize)>,
    /// Whether products are reduced by `sin² = 1 − cos²` as they are formed.
    reduce_trig: bool,
}

/// Whether the node is not a polynomial operation (an atom), given its children.
fn is_atom(g: &Graph, id: Id) -> bool {
    match g.node(id) {
        Node::Call(..) | Node::Select(..) => true,
        Node::Pow(_, b) => g.as_int(*b).is_none_or(|n| n.abs() > MAX_POW),
        Node::Const(_) => true,
        _ => false,
    }
}

impl<'g> Algebra<'g> {
    /// An algebra over the polynomial variables `vars` whose atoms are those reachable from
    /// `roots`.
    pub fn new(g: &'g mut Graph, vars: Vec<Sym>, roots: &[Id]) -> Self {
        let atoms = collect_atoms(g, roots);
        let mut a = Algebra {
            n: vars.len() + atoms.len(),
            g,
            vars,
            alias: (0..atoms.len()).collect(),
            atoms,
            factors: Vec::new(),
            failed: false,
            memo: HashMap::new(),
            sign_abs: Vec::new(),
            sin_cos: Vec::new(),
            reduce_trig: true,
        };
        a.merge_equal_atoms();
        a.pair_signs_with_abs();
        a.pair_sines_with_cosines();
        a
    }

    /// The graph.
    pub fn graph(&self) -> &Graph {
        self.g
    }

    /// The graph, to add nodes.
    pub fn graph_mut(&mut self) -> &mut Graph {
        self.g
    }

    /// The number of polynomial variables (claim variables, then atoms).
    pub fn n_vars(&self) -> usize {
        self.n
    }

    /// The number of claim variables (the first polynomial variables).
    pub fn n_claim_vars(&self) -> usize {
        self.vars.len()
    }

    /// Makes atoms that apply the same function to arguments with equal rational forms
    /// (`tanh(a*b/c)` and `tanh(b*a/c)`) one variable.
    fn merge_equal_atoms(&mut self) {
        let mut keys: Vec<Option<(Callee, Vec<Frac>)>> = Vec::new();
        for k in 0..self.atoms.len() {
            let key = match self.g.node(self.atoms[k]).clone() {
                Node::Call(f, args) => args
                    .iter()
                    .map(|&x| self.frac(x))
                    .collect::<Option<Vec<_>>>()
                    .map(|a| (f, a)),
                _ => None,
            };
            if let Some(j) = key.as_ref().and_then(|key| {
                keys.iter()
                    .position(|o| o.as_ref().is_some_and(|o| same_call(o, key)))
            }) {
                self.alias[k] = self.alias[j];
            }
            keys.push(key);
        }
    }

    /// Records the `sin`/`cos` atoms of equal arguments, for `sin² + cos² = 1`.
    fn pair_sines_with_cosines(&mut self) {
        let nv = self.vars.len();
        let arg_of = |g: &Graph, id: Id, f: Builtin| match g.node(id) {
            Node::Call(Callee::Builtin(b), a) if *b == f => Some(a[0]),
            _ => None,
        };
        for s in 0..self.atoms.len() {
            let Some(x) = arg_of(self.g, self.atoms[s], Builtin::Sin) else {
                continue;
            };
            let partner = (0..self.atoms.len())
                .find(|&c| arg_of(self.g, self.atoms[c], Builtin::Cos) == Some(x));
            if let Some(c) = partner {
                self.sin_cos.push((nv + self.alias[s], nv + self.alias[c]));
            }
        }
    }

    /// Adds `|x|` atoms for every `sign(x)` of a variable `x`, and records the pairs.
    fn pair_signs_with_abs(&mut self) {
        for k in 0..self.atoms.len() {
            let Node::Call(Callee::Builtin(Builtin::Sign), args) =
                self.g.node(self.atoms[k]).clone()
            else {
                continue;
            };
            let Node::Var(s) = *self.g.node(args[0]) else {
                continue;
            };
            let Some(x) = self.vars.iter().position(|&v| v == s) else {
                continue;
            };
            let abs = self.g.builtin(Builtin::Abs, &args);
            let a = match self.atoms.iter().position(|&t| t == abs) {
                Some(a) => a,
                None => {
                    self.atoms.push(abs);
                    self.alias.push(self.atoms.len() - 1);
                    self.n += 1;
                    self.atoms.len() - 1
                }
            };
            let nv = self.vars.len();
            self.sign_abs
                .push((nv + self.alias[k], nv + self.alias[a], x));
        }
    }

    fn var(&self, i: usize) -> Poly {
        Poly::var(i, self.n)
    }

    fn constant(&self, c: Rat) -> Poly {
        Poly::constant(c, self.n)
    }

    /// `e` as a [`Frac`], `None` when it has a leaf that is not a variable or a number.
    pub fn frac(&mut self, e: Id) -> Option<Frac> {
        if let Some(f) = self.memo.get(&e) {
            return f.clone().filter(|_| !self.failed);
        }
        let f = self.convert(e);
        self.memo.insert(e, f.clone());
        f.filter(|_| !self.failed)
    }

    fn convert(&mut self, e: Id) -> Option<Frac> {
        if let Some(k) = self.atoms.iter().position(|&a| a == e) {
            return Some(Frac::poly(self.var(self.vars.len() + self.alias[k])));
        }
        match self.g.node(e).clone() {
            Node::Num(c) => Some(Frac::poly(self.constant(c))),
            Node::Var(s) => {
                let i = self.vars.iter().position(|&v| v == s)?;
                Some(Frac::poly(self.var(i)))
            }
            Node::Neg(a) => Some(self.frac(a)?.neg()),
            Node::Add(a, b) => {
                let (a, b) = (self.frac(a)?, self.frac(b)?);
                Some(self.add(&a, &b))
            }
            Node::Sub(a, b) => {
                let (a, b) = (self.frac(a)?, self.frac(b)?.neg());
                Some(self.add(&a, &b))
            }
            Node::Mul(a, b) => {
                let (a, b) = (self.frac(a)?, self.frac(b)?);
                Some(self.mul(&a, &b))
            }
            Node::Div(a, b) => {
                let a = self.frac(a)?;
                let r = self.recip_node(b)?;
                Some(self.mul(&a, &r))
            }
            Node::Pow(a, b) => self.power(a, b),
            Node::Call(..) | Node::Select(..) | Node::Const(_) => None,
        }
    }

    /// `a^n` for an integer constant `n` (`sqrt(X)^(2k) = X^k`).
    fn power(&mut self, a: Id, b: Id) -> Option<Frac> {
        let n = self.g.as_int(b)?;
        if let Node::Call(Callee::Builtin(Builtin::Sqrt), x) = self.g.node(a).clone() {
            if n.rem_euclid(2) == 0 {
                let x = self.frac(x[0])?;
                return self.powi(&x, n / 2);
            }
        }
        // (X^q)^n = X^(qn) for an integer qn (X >= 0 where X^q is defined).
        if let Node::Pow(x, q) = self.g.node(a).clone() {
            let qn = self.g.as_rat(q).map(|q| q * Rat::from_integer(n.into()));
            if let Some(k) = qn.and_then(|r| aftc_core::expr::num::as_i64(&r)) {
                let x = self.frac(x)?;
                return self.powi(&x, k);
            }
        }
        let a = self.frac(a)?;
        self.powi(&a, n)
    }

    fn powi(&mut self, a: &Frac, n: i64) -> Option<Frac> {
        if n < 0 {
            let p = self.powi(a, -n)?;
            return self.recip(&p);
        }
        let mut acc = Frac::poly(self.constant(Rat::one()));
        let mut base = a.clone();
        let mut k = u32::try_from(n).ok()?;
        while k > 0 {
            if k & 1 == 1 {
                acc = self.mul(&acc, &base);
            }
            k >>= 1;
            if k > 0 {
                base = self.mul(&base, &base);
            }
        }
        Some(acc)
    }

    fn padd(&mut self, a: &Poly, b: &Poly) -> Poly {
        a.add(b)
    }

    /// `a · b`, after asking the budget for its size; when refused the algebra is marked
    /// failed (every later [`Algebra::frac`] is `None`) and zero is returned.
    fn pmul(&mut self, a: &Poly, b: &Poly) -> Poly {
        let terms = (a.n_terms() as u128).saturating_mul(b.n_terms() as u128);
        let bytes =
            64 + 4 * self.n as u128 + u128::from(a.coefficient_bits() + b.coefficient_bits()) / 4;
        if self.failed || crate::budget::reserve("a polynomial product", terms, bytes).is_err() {
            self.failed = true;
            return Poly::zero(self.n);
        }
        let product = a.mul(b);
        self.failed |= crate::budget::exhausted();
        product
    }

    /// `a + b`.
    pub fn add(&mut self, a: &Frac, b: &Frac) -> Frac {
        let mut out = a.clone();
        for (d, p) in &b.terms {
            self.insert(&mut out, d.clone(), p.clone());
        }
        out
    }

    /// Adds the term `p / d` to `f`.
    fn insert(&mut self, f: &mut Frac, d: Den, p: Poly) {
        if p.is_zero() {
            return;
        }
        match f.terms.iter().position(|(e, _)| *e == d) {
            Some(i) => {
                let s = self.padd(&f.terms[i].1, &p);
                if s.is_zero() {
                    f.terms.remove(i);
                    return;
                }
                // A sum may gain a factor of its denominator (cos ψ·(…)/cos ψ).
                let (e, s) = self.cancel(d.clone(), s);
                if e == d {
                    f.terms[i].1 = s;
                } else {
                    f.terms.remove(i);
                    self.insert(f, e, s);
                }
            }
            None => f.terms.push((d, p)),
        }
    }

    /// `a · b`, with cancellation.
    pub fn mul(&mut self, a: &Frac, b: &Frac) -> Frac {
        let mut out = Frac::default();
        for (da, pa) in &a.terms {
            for (db, pb) in &b.terms {
                let prod = self.pmul(pa, pb);
                let prod = self.canonical(&prod);
                let (d, p) = self.cancel(merge(da, db, 1), prod);
                self.insert(&mut out, d, p);
            }
        }
        out
    }

    /// `1 / e` keeping the factors written in `e` (a product, quotient or power) apart, so
    /// that they are registered as separate denominator factors.
    fn recip_node(&mut self, e: Id) -> Option<Frac> {
        let is_int = |g: &Graph, b: Id| g.as_int(b).is_some_and(|n| n.abs() <= MAX_POW);
        if self.atoms.contains(&e) {
            let f = self.frac(e)?;
            return self.recip(&f);
        }
        match self.g.node(e).clone() {
            Node::Mul(a, b) => {
                let (a, b) = (self.recip_node(a)?, self.recip_node(b)?);
                Some(self.mul(&a, &b))
            }
            Node::Div(a, b) => {
                let (a, b) = (self.recip_node(a)?, self.frac(b)?);
                Some(self.mul(&a, &b))
            }
            Node::Neg(a) => Some(self.recip_node(a)?.neg()),
            Node::Pow(a, b) if is_int(self.g, b) && !self.is_sqrt(a) => {
                let r = self.recip_node(a)?;
                let n = self.g.as_int(b)?;
                self.powi(&r, n)
            }
            _ => {
                let f = self.frac(e)?;
                self.recip(&f)
            }
        }
    }

    fn is_sqrt(&self, e: Id) -> bool {
        matches!(
            self.g.node(e),
            Node::Call(Callee::Builtin(Builtin::Sqrt), _)
        )
    }

    /// `1 / a`, `None` for `a = 0`.
    pub fn recip(&mut self, a: &Frac) -> Option<Frac> {
        let (d, p) = self.single(a);
        if p.is_zero() {
            return None;
        }
        let (content, rest) = split_content(&p);
        let mut den: Den = Vec::new();
        for (i, &k) in content.iter().enumerate().filter(|(_, k)| **k > 0) {
            let (id, _) = self.factor(self.var(i));
            den = merge(&den, &vec![(id, k)], 1);
        }
        let unit = rest.n_terms() == 1
            && rest.degree() == 0
            && rest.terms().all(|(_, c)| c.abs().is_one());
        let sign = if unit {
            rest.terms().map(|(_, c)| c.clone()).sum()
        } else {
            let (id, sign) = self.factor(rest);
            den = merge(&den, &vec![(id, 1)], 1);
            sign
        };
        let num = self.expand(&d).scale(&sign);
        let (den, num) = self.cancel(den, num);
        Some(Frac {
            terms: vec![(den, num)],
        })
    }

    /// The index of factor `p` (normalised to a positive leading coefficient) and the sign
    /// taken out of it.
    fn factor(&mut self, p: Poly) -> (usize, Rat) {
        let negative = p.terms().last().is_some_and(|(_, c)| c.is_negative());
        let (p, sign) = if negative {
            (p.negated(), -Rat::one())
        } else {
            (p, Rat::one())
        };
        let id = match self.factors.iter().position(|f| *f == p) {
            Some(i) => i,
            None => {
                self.factors.push(p);
                self.factors.len() - 1
            }
        };
        (id, sign)
    }

    /// `Π factor^e` expanded.
    pub fn expand(&mut self, d: &Den) -> Poly {
        let mut acc = self.constant(Rat::one());
        for &(f, e) in d {
            for _ in 0..e {
                let fp = self.factors[f].clone();
                acc = self.pmul(&acc, &fp);
            }
        }
        acc
    }

    /// `a` as one fraction `N / D` (`D` the least common denominator of its terms).
    pub fn single(&mut self, a: &Frac) -> (Den, Poly) {
        let mut lcm: Den = Vec::new();
        for (d, _) in &a.terms {
            lcm = lcm_of(&lcm, d);
        }
        let mut num = Poly::zero(self.n);
        for (d, p) in &a.terms {
            let missing = merge(&lcm, d, -1);
            let m = self.expand(&missing);
            let t = self.pmul(p, &m);
            num = self.padd(&num, &t);
        }
        self.cancel(lcm, num)
    }

    /// Removes from `d` the factors that divide `p` exactly.
    fn cancel(&mut self, d: Den, mut p: Poly) -> (Den, Poly) {
        let mut out = Vec::new();
        for (f, mut e) in d {
            while e > 0 {
                match divide_exact(&p, &self.factors[f]) {
                    Some(q) => {
                        p = q;
                        e -= 1;
                    }
                    None => break,
                }
            }
            if e > 0 {
                out.push((f, e));
            }
        }
        (out, p)
    }

    /// Applies `x·sign(x) = |x|`, `|x|² = x²` and `sin² = 1 − cos²` to every monomial.
    fn canonical(&mut self, p: &Poly) -> Poly {
        let p = if self.reduce_trig {
            self.sines_to_cosines(p)
        } else {
            p.clone()
        };
        if self.sign_abs.is_empty() {
            return p;
        }
        let terms = p.terms().map(|(e, c)| {
            // `p` may predate the atoms named since (`|x|` for `x·sign(x)`): their
            // exponents are 0.
            let mut e = e.to_vec();
            e.resize(self.n.max(e.len()), 0);
            for &(s, a, x) in &self.sign_abs {
                let k = e[s].min(e[x]);
                (e[s], e[x], e[a]) = (e[s] - k, e[x] - k, e[a] + k);
                let pairs = e[a] / 2;
                (e[a], e[x]) = (e[a] - 2 * pairs, e[x] + 2 * pairs);
            }
            (e, c.clone())
        });
        Poly::from_terms(self.n, terms).unwrap_or_else(|_| p.clone())
    }

    /// `p` with every `sin(a)^(2j+r)` (paired with `cos(a)`) as `sin(a)^r (1 − cos(a)²)^j`.
    fn sines_to_cosines(&self, p: &Poly) -> Poly {
        sines_to_cosines(p, &self.sin_cos)
    }

    /// This algebra with `sin² = 1 − cos²` left out of its products (they then keep the
    /// exact factorizations that the reduction breaks, `g·h/g = h`); [`sines_to_cosines`]
    /// applies it afterwards.
    pub fn unreduced(mut self) -> Self {
        self.reduce_trig = false;
        self
    }

    /// The `(sin, cos)` variable pairs of equal arguments (`sin² + cos² = 1` between them).
    pub fn sine_cosine_pairs(&self) -> &[(usize, usize)] {
        &self.sin_cos
    }
}

/// `p` with `sin² = 1 − cos²` applied for each `(sin, cos)` variable pair: its normal form
/// modulo `sin² + cos² − 1` (degree in each sine at most 1).
pub fn sines_to_cosines(p: &Poly, pairs: &[(usize, usize)]) -> Poly {
    let n = p.n_vars();
    let mut p = p.clone();
    for &(s, c) in pairs {
        if p.degree_in(s) < 2 {
            continue;
        }
        let one_minus = Poly::one(n).sub(&Poly::var(c, n).pow(2));
        let mut out = Poly::zero(n);
        for (e, k) in p.terms() {
            let mut e = e.to_vec();
            let j = e[s] / 2;
            e[s] %= 2;
            out = out.add(&Poly::monomial(e, k.clone()).mul(&one_minus.pow(j)));
        }
        p = out;
    }
    p
}

/// Whether two calls apply the same function to equal fractions (terms in any order).
fn same_call(a: &(Callee, Vec<Frac>), b: &(Callee, Vec<Frac>)) -> bool {
    let same = |x: &Frac, y: &Frac| {
        x.terms.len() == y.terms.len() && x.terms.iter().all(|t| y.terms.contains(t))
    };
    a.0 == b.0 && a.1.len() == b.1.len() && a.1.iter().zip(&b.1).all(|(x, y)| same(x, y))
}

impl Frac {
    /// The polynomial `p` as a fraction.
    pub fn poly(p: Poly) -> Frac {
        if p.is_zero() {
            return Frac::default();
        }
        Frac {
            terms: vec![(Vec::new(), p)],
        }
    }

    /// `-self`.
    pub fn neg(&self) -> Frac {
        Frac {
            terms: self
                .terms
                .iter()
                .map(|(d, p)| (d.clone(), p.negated()))
                .collect(),
        }
    }

    /// The polynomial, when `self` has no denominator.
    pub fn as_poly(&self, n: usize) -> Option<Poly> {
        match self.terms.as_slice() {
            [] => Some(Poly::zero(n)),
            [(d, p)] if d.is_empty() => Some(p.clone()),
            _ => None,
        }
    }
}

/// `a + sign·b` exponent-wise (`sign = -1` subtracts; zero exponents dropped).
fn merge(a: &Den, b: &Den, sign: i64) -> Den {
    let mut m: std::collections::BTreeMap<usize, i64> =
        a.iter().map(|&(f, e)| (f, e.into())).collect();
    for &(f, e) in b {
        *m.entry(f).or_insert(0) += sign * i64::from(e);
    }
    m.into_iter()
        .filter(|(_, e)| *e > 0)
        .map(|(f, e)| (f, u32::try_from(e).unwrap_or(u32::MAX)))
        .collect()
}

/// The exponent-wise maximum.
fn lcm_of(a: &Den, b: &Den) -> Den {
    let mut m: std::collections::BTreeMap<usize, u32> = a.iter().copied().collect();
    for &(f, e) in b {
        let x = m.entry(f).or_insert(0);
        *x = (*x).max(e);
    }
    m.into_iter().collect()
}

/// The monomial content of `p` (the exponent-wise minimum over its terms) and `p` divided by it.
pub fn split_content(p: &Poly) -> (Vec<u32>, Poly) {
    let n = p.n_vars();
    let mut content: Option<Vec<u32>> = None;
    for (e, _) in p.terms() {
        content = Some(match content {
            None => e.to_vec(),
            Some(c) => c.iter().zip(e).map(|(a, b)| (*a).min(*b)).collect(),
        });
    }
    let content = content.unwrap_or_else(|| vec![0; n]);
    let rest = p.terms().map(|(e, c)| {
        (
            e.iter().zip(&content).map(|(a, b)| a - b).collect(),
            c.clone(),
        )
    });
    let rest = Poly::from_terms(n, rest).unwrap_or_else(|_| p.clone());
    (content, rest)
}

/// `p / f` when `f` divides `p` exactly (multivariate division by the leading term).
pub fn divide_exact(p: &Poly, f: &Poly) -> Option<Poly> {
    if (0..f.n_vars()).any(|i| f.degree_in(i) > p.degree_in(i)) {
        return None;
    }
    let (ef, cf) = f.terms().last()?;
    let (ef, cf) = (ef.to_vec(), cf.clone());
    let n = p.n_vars().max(f.n_vars());
    let mut r = p.clone();
    let mut q = Poly::zero(n);
    let mut steps = 0;
    while let Some((er, cr)) = r.terms().last() {
        steps += 1;
        let late = crate::budget::check_at("a polynomial division").is_err();
        if late || steps > 4 * p.n_terms() + 64 || er.iter().zip(&ef).any(|(a, b)| a < b) {
            return None;
        }
        let shift: Vec<u32> = (0..n)
            .map(|i| er.get(i).copied().unwrap_or(0) - ef.get(i).copied().unwrap_or(0))
            .collect();
        let m = Poly::monomial(shift, cr / &cf);
        q = q.add(&m);
        r = r.sub(&m.mul(f));
    }
    Some(q)
}

/// Every atom reachable from `roots` (also inside other atoms' arguments), children first.
fn collect_atoms(g: &Graph, roots: &[Id]) -> Vec<Id> {
    let mut seen = std::collections::HashSet::new();
    let mut atoms = Vec::new();
    let mut stack: Vec<(Id, bool)> = roots.iter().map(|&r| (r, false)).collect();
    while let Some((n, done)) = stack.pop() {
        if done {
            if is_atom(g, n) {
                atoms.push(n);
            }
            continue;
        }
        if !seen.insert(n) {
            continue;
        }
        stack.push((n, true));
        stack.extend(g.children(n).into_iter().map(|c| (c, false)));
    }
    atoms
}

#[cfg(test)]
mod tests {
    use super::*;
    use aftc_core::expr::lower::lower_str;

    /// The claim variables `x`, `y` and the rational form of `text`.
    fn frac_of(g: &mut Graph, text: &str) -> (Frac, usize) {
        let e = lower_str(g, text).unwrap();
        let vars = vec![g.sym("x"), g.sym("y")];
        let mut a = Algebra::new(g, vars, &[e]);
        let f = a.frac(e).unwrap();
        (f, a.n_vars())
    }

    #[test]
    fn equal_terms_cancel_and_factors_divide_out() {
        let mut g = Graph::new();
        let (f, n) = frac_of(&mut g, "(x^2 - 1)/(x - 1) - x");
        assert_eq!(f.as_poly(n), Some(Poly::one(n)));
        let (f, n) = frac_of(&mut g, "x/((x - y)*(x + y)) - x/(x + y)/(x - y)");
        assert_eq!(f.as_poly(n), Some(Poly::zero(n)));
    }

    #[test]
    fn atoms_with_equal_arguments_are_one_variable() {
        let mut g = Graph::new();
        let (f, n) = frac_of(&mut g, "tanh(x*y/2) - tanh(y*x*0.5) + x*sign(x) - abs(x)");
        assert_eq!(f.as_poly(n), Some(Poly::zero(n)));
    }

    #[test]
    fn decimals_are_exact() {
        let mut g = Graph::new();
        let (f, n) = frac_of(
            &mut g,
            "(0.1*x + 0.2)*(0.3*x + 0.7) - (3*x^2/100 + 13*x/100 + 14/100)",
        );
        assert_eq!(f.as_poly(n), Some(Poly::zero(n)));
        let (f, n) = frac_of(&mut g, "0.1*x^2 - x^2/10");
        assert_eq!(f.as_poly(n), Some(Poly::zero(n)));
    }
}
