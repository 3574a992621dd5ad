//! The arithmetic kernels of [`Poly`] and the operator overloads.

use super::{Poly, PolyError, Rat};
use num_traits::{One, Zero};
use std::collections::BTreeMap;
use std::collections::btree_map::Entry;
use std::ops::{Add, Mul, Neg, Sub};

/// `e` padded with zeros to length `n`.
fn padded(e: &[u32], n: usize) -> Vec<u32> {
    let mut v = e.to_vec();
    v.resize(n, 0);
    v
}

/// Adds `v` to the coefficient of `key`, dropping zeros.
pub(super) fn accumulate(terms: &mut BTreeMap<Vec<u32>, Rat>, key: Vec<u32>, v: Rat) {
    match terms.entry(key) {
        Entry::Vacant(slot) => {
            if !v.is_zero() {
                slot.insert(v);
            }
        }
        Entry::Occupied(mut slot) => {
            *slot.get_mut() += v;
            if slot.get().is_zero() {
                slot.remove();
            }
        }
    }
}

impl Poly {
    /// `self + c · other`.
    pub(crate) fn add_scaled(&self, other: &Poly, c: &Rat) -> Poly {
        let mut out = self.clone();
        out.add_scaled_assign(other, c);
        out
    }

    /// `self += c · other`, in place: a sum of many terms costs each term's size, not the
    /// sum's size again for every term.
    pub(crate) fn add_scaled_assign(&mut self, other: &Poly, c: &Rat) {
        let n = self.n_vars.max(other.n_vars);
        if n > self.n_vars {
            let terms = std::mem::take(&mut self.terms);
            self.terms = terms.into_iter().map(|(e, v)| (padded(&e, n), v)).collect();
            self.n_vars = n;
        }
        for (e, v) in &other.terms {
            accumulate(&mut self.terms, padded(e, n), c * v);
        }
    }
}

/// `a · b`. A long product stops early (with a partial result) once the active budget's
/// time has passed; the verification that asked for it then ends inconclusive.
pub(super) fn mul(a: &Poly, b: &Poly) -> Poly {
    let n = a.n_vars.max(b.n_vars);
    let mut terms = BTreeMap::new();
    for (k, (ea, x)) in a.terms.iter().enumerate() {
        if k % 64 == 63 && crate::budget::check_at("a polynomial product").is_err() {
            break;
        }
        for (eb, y) in &b.terms {
            let key: Vec<u32> = (0..n)
                .map(|i| ea.get(i).unwrap_or(&0) + eb.get(i).unwrap_or(&0))
                .collect();
            accumulate(&mut terms, key, x * y);
        }
    }
    Poly { n_vars: n, terms }
}

/// `p(subs)`. A long substitution stops early (with a partial result) once the active
/// budget's time has passed, as [`mul`] does.
pub(super) fn substitute(p: &Poly, subs: &[Poly]) -> Result<Poly, PolyError> {
    if subs.len() != p.n_vars {
        return Err(PolyError::DimensionMismatch {
            expected: p.n_vars,
            found: subs.len(),
        });
    }
    let n = subs.iter().map(Poly::n_vars).max().unwrap_or(0);
    let one = Poly::constant(Rat::one(), n);
    let powers: Vec<Vec<Poly>> = subs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut pw = vec![one.clone()];
            for _ in 0..p.degree_in(i) {
                let next = Poly::mul(&pw[pw.len() - 1], s);
                pw.push(next);
            }
            pw
        })
        .collect();
    let mut acc = Poly::zero(n);
    for (k, (e, c)) in p.terms.iter().enumerate() {
        if k % 16 == 15 && crate::budget::check_at("a polynomial substitution").is_err() {
            break;
        }
        let term = e
            .iter()
            .enumerate()
            .filter(|(_, k)| **k > 0)
            .fold(one.clone(), |t, (i, &k)| t.mul(&powers[i][k as usize]));
        acc.add_scaled_assign(&term, c);
    }
    Ok(acc)
}

/// Implements a binary operator for all four owned/borrowed combinations via `Poly::$method`.
macro_rules! binary_op {
    ($trait:ident, $op:ident, $method:ident) => {
        impl $trait<&Poly> for &Poly {
            type Output = Poly;
            fn $op(self, rhs: &Poly) -> Poly {
                Poly::$method(self, rhs)
            }
        }
        impl $trait<Poly> for Poly {
            type Output = Poly;
            fn $op(self, rhs: Poly) -> Poly {
                Poly::$method(&self, &rhs)
            }
        }
        impl $trait<&Poly> for Poly {
            type Output = Poly;
            fn $op(self, rhs: &Poly) -> Poly {
                Poly::$method(&self, rhs)
            }
        }
        impl $trait<Poly> for &Poly {
            type Output = Poly;
            fn $op(self, rhs: Poly) -> Poly {
                Poly::$method(self, &rhs)
            }
        }
    };
}

binary_op!(Add, add, add);
binary_op!(Sub, sub, sub);
binary_op!(Mul, mul, mul);

impl Neg for &Poly {
    type Output = Poly;
    fn neg(self) -> Poly {
        self.negated()
    }
}

impl Neg for Poly {
    type Output = Poly;
    fn neg(self) -> Poly {
        self.negated()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substitution_composes() {
        // (y + 1)^2 at y = x^2: x^4 + 2x^2 + 1.
        let y = Poly::var(0, 1);
        let p = (&y + &Poly::one(1)).pow(2);
        let q = p.substitute(&[y.pow(2)]).unwrap();
        assert_eq!(q.to_string(), "x0^4 + 2*x0^2 + 1");
    }
}
