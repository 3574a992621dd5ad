//! The arithmetic kernels of [`Poly`], which record whether any rounding happened, and the
//! operator overloads.

use super::{Poly, PolyError};
use crate::interval::round::{self, Rounded};
use std::collections::BTreeMap;
use std::collections::btree_map::Entry;
use std::ops::{Add, Mul, Neg, Sub};

/// What the kernels observed about their rounding.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Flags {
    /// Some operation was inexact.
    pub inexact: bool,
    /// Some operation left the standard rounding model (overflow, underflow, non-finite).
    pub unmodelled: bool,
}

impl Flags {
    /// Records `r` and returns its value.
    fn note(&mut self, r: Rounded) -> f64 {
        self.inexact |= !r.is_exact();
        self.unmodelled |= !r.is_modelled();
        r.value
    }

    /// Both sets of observations.
    pub fn join(self, other: Flags) -> Flags {
        Flags {
            inexact: self.inexact || other.inexact,
            unmodelled: self.unmodelled || other.unmodelled,
        }
    }
}

/// `e` padded with zeros to length `n`.
fn padded(e: &[u32], n: usize) -> Vec<u32> {
    let mut v = e.to_vec();
    v.resize(n, 0);
    v
}

/// Adds `v` to the coefficient of `key`, dropping exact zeros.
fn accumulate(terms: &mut BTreeMap<Vec<u32>, f64>, key: Vec<u32>, v: f64, flags: &mut Flags) {
    match terms.entry(key) {
        Entry::Vacant(slot) => {
            if v != 0.0 {
                slot.insert(v);
            }
        }
        Entry::Occupied(mut slot) => {
            let s = flags.note(round::add(*slot.get(), v));
            if s == 0.0 {
                slot.remove();
            } else {
                *slot.get_mut() = s;
            }
        }
    }
}

impl Poly {
    /// `self + c · other`.
    pub(crate) fn add_scaled(&self, other: &Poly, c: f64, flags: &mut Flags) -> Poly {
        let n = self.n_vars.max(other.n_vars);
        let mut terms: BTreeMap<Vec<u32>, f64> =
            self.terms.iter().map(|(e, &v)| (padded(e, n), v)).collect();
        for (e, &v) in &other.terms {
            let scaled = flags.note(round::mul(c, v));
            accumulate(&mut terms, padded(e, n), scaled, flags);
        }
        Poly { n_vars: n, terms }
    }

    /// `self · other`.
    pub(crate) fn mul_flagged(&self, other: &Poly, flags: &mut Flags) -> Poly {
        let n = self.n_vars.max(other.n_vars);
        let mut terms = BTreeMap::new();
        for (ea, &a) in &self.terms {
            for (eb, &b) in &other.terms {
                let key: Vec<u32> = (0..n)
                    .map(|i| ea.get(i).unwrap_or(&0) + eb.get(i).unwrap_or(&0))
                    .collect();
                let v = flags.note(round::mul(a, b));
                accumulate(&mut terms, key, v, flags);
            }
        }
        Poly { n_vars: n, terms }
    }

    /// The polynomial with every coefficient replaced by its absolute value.
    pub(crate) fn abs_coeffs(&self) -> Poly {
        Poly {
            n_vars: self.n_vars,
            terms: self
                .terms
                .iter()
                .map(|(e, c)| (e.clone(), c.abs()))
                .collect(),
        }
    }
}

/// The operations polynomial substitution needs; implemented by [`Poly`] and
/// [`Tracked`](super::Tracked) so that both share one substitution routine.
pub(crate) trait Ring: Clone {
    /// The constant 1 in the same space as `self`.
    fn one_like(&self) -> Self;
    /// `self · other`.
    fn times(&self, other: &Self) -> Self;
    /// `self += c · other` for an exactly known constant `c`.
    fn plus_scaled(&mut self, other: &Self, c: f64);
}

impl Ring for Poly {
    fn one_like(&self) -> Self {
        Poly::constant(1.0, self.n_vars)
    }
    fn times(&self, other: &Self) -> Self {
        self.mul(other)
    }
    fn plus_scaled(&mut self, other: &Self, c: f64) {
        *self = self.add_scaled(other, c, &mut Flags::default());
    }
}

/// `p(subs)` computed in the ring of `zero`.
pub(crate) fn substitute<R: Ring>(p: &Poly, subs: &[R], zero: R) -> Result<R, PolyError> {
    if subs.len() != p.n_vars {
        return Err(PolyError::DimensionMismatch {
            expected: p.n_vars,
            found: subs.len(),
        });
    }
    let one = zero.one_like();
    let powers: Vec<Vec<R>> = subs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut pw = vec![one.clone()];
            for _ in 0..p.degree_in(i) {
                let next = pw[pw.len() - 1].times(s);
                pw.push(next);
            }
            pw
        })
        .collect();
    let mut acc = zero;
    for (e, &c) in &p.terms {
        let factors = e
            .iter()
            .enumerate()
            .filter(|(_, k)| **k > 0)
            .map(|(i, &k)| &powers[i][k as usize]);
        let term = factors.fold(None, |t: Option<R>, f| {
            Some(t.map_or_else(|| f.clone(), |t| t.times(f)))
        });
        acc.plus_scaled(term.as_ref().unwrap_or(&one), c);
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
        self.scale(-1.0)
    }
}

impl Neg for Poly {
    type Output = Poly;
    fn neg(self) -> Poly {
        self.scale(-1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_record_inexact_operations() {
        let x = Poly::var(0, 1);
        let mut flags = Flags::default();
        let p = x.add_scaled(&Poly::constant(0.1, 1), 3.0, &mut flags);
        assert!(flags.inexact && !flags.unmodelled);
        let mut flags = Flags::default();
        let q = p.mul_flagged(&Poly::constant(2.0, 1), &mut flags);
        assert!(!flags.inexact);
        assert_eq!(q.coeff(&[1]), 2.0);
        let mut flags = Flags::default();
        Poly::constant(f64::MAX, 1).mul_flagged(&Poly::constant(2.0, 1), &mut flags);
        assert!(flags.unmodelled);
    }

    #[test]
    fn substitution_composes() {
        // (y + 1)^2 at y = x^2: x^4 + 2x^2 + 1.
        let y = Poly::var(0, 1);
        let p = (&y + &Poly::constant(1.0, 1)).pow(2);
        let q = p.substitute(&[y.pow(2)]).unwrap();
        assert_eq!(q.to_string(), "x0^4 + 2*x0^2 + 1");
    }
}
