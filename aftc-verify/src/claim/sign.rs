//! Exact sign analysis of polynomials from facts about the domain.
//!
//! Facts are signs of variables (from their intervals: `λ ∈ (0, 10]` gives `λ > 0`), and
//! polynomials known to be nonnegative or positive (the ends of dependent intervals,
//! `s_hi − s > 0`; assumptions; the ranges of atoms, `1 − tanh(…) > 0`, `c_k − min(c) >= 0`).
//! [`Prover::prove`] shows `p >= 0` (or `p > 0`) by, recursively:
//!
//! 1. every term's sign is known and nonnegative (`λ·s⁴`);
//! 2. `p = m·q` with `m` the monomial content, of known sign;
//! 3. `p = f·q` for a fact `f` that divides `p` exactly;
//! 4. `p = Σ_k v^k R_k` for a variable `v >= 0` (or one in even powers only), every `R_k >= 0`;
//! 5. an outward-rounded interval enclosure of `p` over the domain's hull;
//! 6. `p = c·f + r` for a fact `f`, a number `c > 0` and `r >= 0` term by term;
//! 7. `p = c·r + q` for a root `r = sqrt(x / w)`: `c >= 0` and `c²x − q²w >= 0`;
//! 8. `p = c·v + q` and a fact `c_f·v + q_f >= 0` linear in the same variable: `v`
//!    eliminated (`|c_f|·q − |c|·q_f >= 0`, `c_f ≠ 0` and `c` of the same sign).
//!
//! Every step is exact algebra or rigorous interval arithmetic; what a proof used is
//! reported with [`Prover::describe`].

use crate::claim::frac::{divide_exact, sines_to_cosines, split_content};
use crate::interval::Interval;
use crate::poly::{Poly, Rat};
use num_traits::{Signed, Zero};
use std::collections::{BTreeMap, BTreeSet};

/// The possible signs of a quantity: which of `< 0`, `= 0`, `> 0` it may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sign {
    /// It may be negative.
    pub neg: bool,
    /// It may be zero.
    pub zero: bool,
    /// It may be positive.
    pub pos: bool,
}

impl Sign {
    /// Any sign.
    pub const UNKNOWN: Sign = Sign {
        neg: true,
        zero: true,
        pos: true,
    };
    /// `> 0`.
    pub const POS: Sign = Sign {
        neg: false,
        zero: false,
        pos: true,
    };

    /// The signs of the values of an interval whose ends may be excluded.
    pub fn of(iv: Interval, lo_open: bool, hi_open: bool) -> Sign {
        let (lo, hi) = (iv.lo(), iv.hi());
        Sign {
            neg: lo < 0.0,
            zero: (lo < 0.0 || (lo == 0.0 && !lo_open)) && (hi > 0.0 || (hi == 0.0 && !hi_open)),
            pos: hi > 0.0,
        }
    }

    /// The sign of a constant.
    pub fn of_num(c: &Rat) -> Sign {
        Sign {
            neg: c.is_negative(),
            zero: c.is_zero(),
            pos: c.is_positive(),
        }
    }

    /// The signs of a product.
    pub fn times(self, o: Sign) -> Sign {
        Sign {
            pos: (self.pos && o.pos) || (self.neg && o.neg),
            neg: (self.pos && o.neg) || (self.neg && o.pos),
            zero: self.zero || o.zero,
        }
    }

    /// The signs of a power.
    pub fn pow(self, k: u32) -> Sign {
        match k {
            0 => Sign::POS,
            _ if k % 2 == 0 => Sign {
                neg: false,
                zero: self.zero,
                pos: self.pos || self.neg,
            },
            _ => self,
        }
    }

    /// Whether it is `>= 0` (`> 0` when `strict`).
    pub fn at_least(self, strict: bool) -> bool {
        !(self.neg || (strict && self.zero))
    }
}

/// A polynomial known to be `>= 0` (`> 0` when `strict`) on the domain.
#[derive(Clone, Debug)]
pub struct Fact {
    /// The polynomial.
    pub poly: Poly,
    /// Whether it is positive.
    pub strict: bool,
    /// What it is, for reports.
    pub what: String,
}

/// What a proof used: variable signs (`Var(i)`), facts (`Fact(k)`), interval enclosures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Used {
    /// The sign of variable `i`.
    Var(usize),
    /// Fact `k`.
    Fact(usize),
    /// An interval enclosure over the domain.
    Interval,
}

/// The prover; see the module doc.
pub struct Prover {
    /// The sign of each polynomial variable.
    pub signs: Vec<Sign>,
    /// An enclosure of each polynomial variable over the domain.
    pub hull: Vec<Interval>,
    /// What each variable's sign means (`lam > 0`).
    pub sign_what: Vec<String>,
    /// The facts.
    pub facts: Vec<Fact>,
    /// The `(sin, cos)` variable pairs of equal arguments: `p = f·q` is also accepted
    /// modulo `sin² + cos² = 1`.
    pub trig: Vec<(usize, usize)>,
    /// The `sqrt` atoms: `(variable r, x, w)` with `r = sqrt(x / w)` and `w > 0`.
    pub roots: Vec<(usize, Poly, Poly)>,
    budget: usize,
    depth: usize,
}

type Proof = Option<BTreeSet<Used>>;

/// Steps allowed for one [`Prover::prove`].
const BUDGET: usize = 4000;
/// The deepest step at which a fact eliminates a variable (each elimination tries every
/// fact, so deeper ones would spend the budget on goals that fail).
const MAX_ELIMINATION_DEPTH: usize = 2;
/// The deepest nesting of the steps (each a division or grouping of the one above).
const MAX_DEPTH: usize = 48;

impl Prover {
    /// A prover with the given variable signs, hulls (and descriptions) and facts.
    pub fn new(
        signs: Vec<Sign>,
        hull: Vec<Interval>,
        sign_what: Vec<String>,
        facts: Vec<Fact>,
    ) -> Self {
        Prover {
            signs,
            hull,
            sign_what,
            facts,
            roots: Vec::new(),
            trig: Vec::new(),
            budget: BUDGET,
            depth: 0,
        }
    }

    /// What `used` stands for, one line per fact.
    pub fn describe(&self, used: &BTreeSet<Used>) -> Vec<String> {
        used.iter()
            .map(|u| match *u {
                Used::Var(i) => self.sign_what[i].clone(),
                Used::Fact(k) => self.facts[k].what.clone(),
                Used::Interval => "interval enclosure over the domain".to_string(),
            })
            .collect()
    }

    /// The facts, and the variables' signs as facts (`x >= 0`, `-x >= 0`).
    pub fn all_facts(&self) -> Vec<Fact> {
        let n = self.signs.len();
        let mut out = self.facts.clone();
        for (i, s) in self.signs.iter().enumerate() {
            let x = Poly::var(i, n);
            if !s.neg {
                out.push(Fact {
                    poly: x,
                    strict: !s.zero,
                    what: self.sign_what[i].clone(),
                });
            } else if !s.pos {
                out.push(Fact {
                    poly: x.negated(),
                    strict: !s.zero,
                    what: self.sign_what[i].clone(),
                });
            }
        }
        out
    }

    /// A proof that `p >= 0` (`p > 0` when `strict`) on the domain, or `None`.
    pub fn prove(&mut self, p: &Poly, strict: bool) -> Proof {
        self.budget = BUDGET;
        self.depth = 0;
        self.go(p, strict)
    }

    /// The sign of a (nonzero) denominator factor: `Some((positive, proof))`.
    pub fn nonzero(&mut self, f: &Poly) -> Option<(bool, BTreeSet<Used>)> {
        if let Some(u) = self.prove(f, true) {
            return Some((true, u));
        }
        self.prove(&f.negated(), true).map(|u| (false, u))
    }

    fn go(&mut self, p: &Poly, strict: bool) -> Proof {
        let over = self.budget == 0 || self.depth >= MAX_DEPTH;
        if over || crate::budget::check_at("the sign analysis").is_err() {
            return None;
        }
        self.budget -= 1;
        self.depth += 1;
        let proof = self
            .termwise(p, strict)
            .or_else(|| self.by_content(p, strict))
            .or_else(|| self.by_division(p, strict))
            .or_else(|| self.by_grouping(p, strict))
            .or_else(|| self.by_interval(p, strict))
            .or_else(|| self.by_subtraction(p, strict))
            .or_else(|| self.by_squaring(p, strict))
            .or_else(|| self.by_elimination(p, strict));
        self.depth -= 1;
        proof
    }

    /// The sign of `x^e` and the variables it used.
    pub fn monomial(&self, e: &[u32]) -> (Sign, BTreeSet<Used>) {
        let mut s = Sign::POS;
        let mut used = BTreeSet::new();
        for (i, &k) in e.iter().enumerate().filter(|(_, k)| **k > 0) {
            let si = self.signs[i].pow(k);
            if si != Sign::UNKNOWN.pow(k) {
                used.insert(Used::Var(i));
            }
            s = s.times(si);
        }
        (s, used)
    }

    fn termwise(&self, p: &Poly, strict: bool) -> Proof {
        let mut used = BTreeSet::new();
        let mut some_positive = false;
        for (e, c) in p.terms() {
            let (s, u) = self.monomial(e);
            let s = s.times(Sign::of_num(c));
            if !s.at_least(false) {
                return None;
            }
            some_positive |= s.at_least(true);
            used.extend(u);
        }
        (!strict || some_positive).then_some(used)
    }

    fn by_content(&mut self, p: &Poly, strict: bool) -> Proof {
        let (content, q) = split_content(p);
        if content.iter().all(|&k| k == 0) {
            return None;
        }
        let (s, mut used) = self.monomial(&content);
        if s.pos && s.neg {
            return None;
        }
        let (q, s) = if s.neg {
            (
                q.negated(),
                Sign {
                    neg: false,
                    zero: s.zero,
                    pos: true,
                },
            )
        } else {
            (q, s)
        };
        if !s.at_least(strict) {
            return None;
        }
        used.extend(self.go(&q, strict)?);
        Some(used)
    }

    fn by_division(&mut self, p: &Poly, strict: bool) -> Proof {
        for k in 0..self.facts.len() {
            let f = &self.facts[k];
            if f.poly.degree() == 0 || f.poly.degree() > p.degree() || (strict && !f.strict) {
                continue;
            }
            let Some(q) =
                divide_exact(p, &f.poly).or_else(|| divide_modulo(p, &f.poly, &self.trig))
            else {
                continue;
            };
            if let Some(mut used) = self.go(&q, strict) {
                used.insert(Used::Fact(k));
                return Some(used);
            }
        }
        None
    }

    fn by_grouping(&mut self, p: &Poly, strict: bool) -> Proof {
        for v in 0..p.n_vars() {
            let groups = split_by(p, v);
            let even = groups.keys().all(|k| k % 2 == 0);
            if groups.len() < 2 || !(self.signs[v].at_least(false) || even) {
                continue;
            }
            if let Some(mut used) = self.all_groups(&groups, strict) {
                if !even {
                    used.insert(Used::Var(v));
                }
                return Some(used);
            }
        }
        None
    }

    /// Proves every `R_k >= 0`, and `R_0 > 0` when `strict`.
    fn all_groups(&mut self, groups: &BTreeMap<u32, Poly>, strict: bool) -> Proof {
        if strict && !groups.contains_key(&0) {
            return None;
        }
        let mut used = BTreeSet::new();
        for (&k, r) in groups {
            used.extend(self.go(r, strict && k == 0)?);
        }
        Some(used)
    }

    /// `p = c·f + r` for a fact `f`, a number `c > 0` that cancels one of `f`'s terms in
    /// `p`, and `r` of known sign term by term (`k_b + z = (k_b − z) + 2z` from `z > 0`).
    fn by_subtraction(&mut self, p: &Poly, strict: bool) -> Proof {
        if self.depth > MAX_ELIMINATION_DEPTH {
            return None;
        }
        for k in 0..self.facts.len() {
            let f = &self.facts[k];
            if f.poly.degree() == 0 {
                continue;
            }
            let ratio = f.poly.terms().find_map(|(e, cf)| {
                let c = p.coeff(e) / cf;
                (e.iter().any(|&k| k > 0) && c.is_positive()).then_some(c)
            });
            let Some(c) = ratio else { continue };
            let (rest, fstrict) = (p.sub(&f.poly.scale(&c)), f.strict);
            if let Some(mut used) = self.termwise(&rest, strict && !fstrict) {
                used.insert(Used::Fact(k));
                return Some(used);
            }
        }
        None
    }

    /// `p = c·r + q` for a root `r = sqrt(x / w)` (`c`, `q` free of `r`): `c >= 0` and
    /// `c²·x − q²·w >= 0` give `c·r >= |q| >= −q` (strictly: `c > 0` and `> 0`).
    fn by_squaring(&mut self, p: &Poly, strict: bool) -> Proof {
        for k in 0..self.roots.len() {
            let (r, x, w) = self.roots[k].clone();
            if p.degree_in(r) != 1 {
                continue;
            }
            let groups = split_by(p, r);
            let zero = Poly::zero(p.n_vars());
            let c = groups.get(&1).unwrap_or(&zero);
            let q = groups.get(&0).unwrap_or(&zero);
            let squares = c.pow(2).mul(&x).sub(&q.pow(2).mul(&w));
            if squares.degree_in(r) > 0 {
                continue;
            }
            let Some(mut used) = self.go(c, strict) else {
                continue;
            };
            if let Some(u) = self.go(&squares, strict) {
                used.extend(u);
                return Some(used);
            }
        }
        None
    }

    /// `p = c·v + q` and a fact `f = c_f·v + q_f >= 0`, both linear in a variable `v`
    /// (an atom: `ln(…) <= arg − 1`), with `c_f ≠ 0` and `c` of one sign: then
    /// `|c_f|·p = |c|·f + (|c_f|·q − |c|·q_f)`, and the last, free of `v`, `>= 0` gives `p >= 0`.
    fn by_elimination(&mut self, p: &Poly, strict: bool) -> Proof {
        if self.depth > MAX_ELIMINATION_DEPTH {
            return None;
        }
        let zero = Poly::zero(p.n_vars());
        let part = |g: &BTreeMap<u32, Poly>, k| g.get(&k).unwrap_or(&zero).clone();
        for k in 0..self.facts.len() {
            for v in (0..p.n_vars()).filter(|&v| p.degree_in(v) == 1) {
                if self.facts[k].poly.degree_in(v) != 1 {
                    continue;
                }
                let (gp, gf) = (split_by(p, v), split_by(&self.facts[k].poly, v));
                let (c, q, cf, qf) = (part(&gp, 1), part(&gp, 0), part(&gf, 1), part(&gf, 0));
                for flip in [false, true] {
                    let (c, cf) = if flip {
                        (c.negated(), cf.negated())
                    } else {
                        (c.clone(), cf.clone())
                    };
                    let Some(mut used) = self.go(&cf, true) else {
                        continue;
                    };
                    let Some(u) = self.go(&c, false) else {
                        continue;
                    };
                    let rest = cf.mul(&q).sub(&c.mul(&qf));
                    if let Some(r) = self.go(&rest, strict) {
                        used.extend(u);
                        used.extend(r);
                        used.insert(Used::Fact(k));
                        return Some(used);
                    }
                }
            }
        }
        None
    }

    fn by_interval(&self, p: &Poly, strict: bool) -> Proof {
        let iv = poly_interval(p, &self.hull);
        let ok = if strict {
            iv.lo() > 0.0
        } else {
            iv.lo() >= 0.0
        };
        ok.then(|| BTreeSet::from([Used::Interval]))
    }
}

/// The most terms of a fact divided modulo the trigonometric relations.
const MAX_MODULO_TERMS: usize = 12;
/// The most terms of a polynomial divided modulo them.
const MAX_MODULO_DIVIDEND: usize = 64;

/// `q` with `p ≡ f·q` modulo `sin² + cos² = 1` (`pairs`), for `f = a·v + b` with `a` a
/// number: the remainder `p(v = −b/a)` must reduce to 0.
fn divide_modulo(p: &Poly, f: &Poly, pairs: &[(usize, usize)]) -> Option<Poly> {
    if pairs.is_empty() || f.n_terms() > MAX_MODULO_TERMS || p.n_terms() > MAX_MODULO_DIVIDEND {
        return None;
    }
    let v = (0..f.n_vars())
        .find(|&v| f.degree_in(v) == 1 && p.degree_in(v) > 0 && split_by(f, v)[&1].degree() == 0)?;
    let gf = split_by(f, v);
    let a = gf[&1].terms().next()?.1.clone();
    let zero = Poly::zero(f.n_vars());
    let root = gf.get(&0).unwrap_or(&zero).scale(&(-a.recip()));
    let mut rem = Poly::zero(p.n_vars());
    for (k, pk) in split_by(p, v) {
        rem = rem.add(&pk.mul(&root.pow(k)));
    }
    if !sines_to_cosines(&rem, pairs).is_zero() {
        return None;
    }
    divide_exact(&p.sub(&rem), f)
}

/// `p = Σ_k v^k R_k`: the `R_k` by exponent `k`.
fn split_by(p: &Poly, v: usize) -> BTreeMap<u32, Poly> {
    let mut groups: BTreeMap<u32, Vec<(Vec<u32>, Rat)>> = BTreeMap::new();
    for (e, c) in p.terms() {
        let mut rest = e.to_vec();
        rest[v] = 0;
        groups.entry(e[v]).or_default().push((rest, c.clone()));
    }
    groups
        .into_iter()
        .map(|(k, t)| {
            (
                k,
                Poly::from_terms(p.n_vars(), t).unwrap_or_else(|_| Poly::zero(p.n_vars())),
            )
        })
        .collect()
}

/// An outward-rounded enclosure of `p` over the box `x` (each coefficient enclosed).
pub fn poly_interval(p: &Poly, x: &[Interval]) -> Interval {
    p.terms().fold(Interval::ZERO, |acc, (e, c)| {
        let m = e
            .iter()
            .enumerate()
            .filter(|(_, k)| **k > 0)
            .fold(Interval::of_rat(c), |m, (i, &k)| m * x[i].powu(k));
        acc + m
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A prover over `(λ, s, t)` with `λ ∈ (0, 1]`, `s ∈ [-1, 1]`, `t ∈ [-1, 1]`, and the fact
    /// `1 - t >= 0`.
    fn prover() -> Prover {
        let iv = |lo, hi| Interval::new(lo, hi).unwrap();
        let n = 3;
        let t = Poly::var(2, n);
        let fact = Fact {
            poly: Poly::one(n).sub(&t),
            strict: false,
            what: "t <= 1".into(),
        };
        Prover::new(
            vec![Sign::POS, Sign::UNKNOWN, Sign::UNKNOWN],
            vec![iv(0.0, 1.0), iv(-1.0, 1.0), iv(-1.0, 1.0)],
            vec!["lam > 0".into(), String::new(), String::new()],
            vec![fact],
        )
    }

    #[test]
    fn monomials_contents_facts_and_groups() {
        let v = |i| Poly::var(i, 3);
        let mut p = prover();
        // λ s⁴ >= 0, and > 0 fails (s may be 0).
        let l_s4 = v(0).mul(&v(1).pow(4));
        assert!(p.prove(&l_s4, false).is_some() && p.prove(&l_s4, true).is_none());
        // λ s² (1 − t) >= 0 by content and the fact; −λ s² is not.
        let with_fact = l_s4.mul(&Poly::one(3).sub(&v(2)));
        let used = p.prove(&with_fact, false).unwrap();
        assert!(p.describe(&used).contains(&"t <= 1".to_string()));
        assert!(p.prove(&v(0).mul(&v(1).pow(2)).negated(), false).is_none());
        // s² + s⁴ t² is a sum in even powers of s with nonnegative groups.
        let groups = v(1).pow(2).add(&v(1).pow(4).mul(&v(2).pow(2)));
        assert!(p.prove(&groups, false).is_some());
        assert!(p.prove(&v(1), false).is_none());
    }
}
