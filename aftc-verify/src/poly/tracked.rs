//! Polynomial arithmetic with a rigorous bound on its accumulated rounding error.
//!
//! Every coefficient of a computed polynomial is a sum of products of input coefficients. A
//! [`Tracked`] carries, next to the computed value, the same computation done on absolute
//! values (the *magnitude* `M_α >= Σ|contributions to α|`) and a bound `k` on the number of
//! roundings any contribution went through. By the standard model of f64 arithmetic (Higham,
//! *Accuracy and Stability of Numerical Algorithms*, §3.1) the exact coefficient then lies within
//! `γ_k · M_α` of the computed one, `γ_k = k·u/(1 − k·u)`, `u = 2^-53`. When no operation
//! rounded at all (checked with error-free transformations), the error is exactly zero.

use super::arith::{self, Flags, Ring};
use super::{Poly, PolyError};
use crate::interval::round;

/// Why [`Tracked::l1_bound`] could not give a bound.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    /// An operation overflowed, underflowed or met a non-finite value.
    #[error("an operation left the f64 rounding model (overflow, underflow or non-finite value)")]
    OutOfModel,
    /// The computation is too long for `γ_k` to be defined.
    #[error("computation too long for the rounding error bound (k = {0})")]
    TooDeep(u64),
}

/// A computed polynomial with the data for a rigorous rounding error bound; see the module doc.
#[derive(Clone, Debug)]
pub struct Tracked {
    value: Poly,
    magnitude: Poly,
    depth: u64,
    flags: Flags,
}

/// `γ_k` rounded up, `None` when `k·u >= 1/2`.
fn gamma(k: u64) -> Option<f64> {
    let ku = round::mul(k as f64, f64::EPSILON / 2.0).up();
    (ku < 0.5).then(|| round::div(ku, round::sub(1.0, ku).down()).up())
}

impl Tracked {
    /// Exact input data.
    pub fn exact(p: &Poly) -> Self {
        Self {
            value: p.clone(),
            magnitude: p.abs_coeffs(),
            depth: 0,
            flags: Flags::default(),
        }
    }

    /// The computed polynomial.
    pub fn value(&self) -> &Poly {
        &self.value
    }

    /// Whether no operation rounded, so the value is the exact result.
    pub fn is_exact(&self) -> bool {
        !self.flags.inexact && !self.flags.unmodelled
    }

    /// `self += c · other` for an exactly known `c`.
    pub fn accumulate(&mut self, other: &Tracked, c: f64) {
        self.plus_scaled(other, c);
    }

    /// `self + other`.
    pub fn add(&self, other: &Tracked) -> Tracked {
        let mut r = self.clone();
        r.accumulate(other, 1.0);
        r
    }

    /// `self − other`.
    pub fn sub(&self, other: &Tracked) -> Tracked {
        let mut r = self.clone();
        r.accumulate(other, -1.0);
        r
    }

    /// `self · other`.
    pub fn mul(&self, other: &Tracked) -> Tracked {
        self.times(other)
    }

    /// `c · self` for an exactly known `c`.
    pub fn scale(&self, c: f64) -> Tracked {
        let mut r = Tracked::exact(&Poly::zero(self.value.n_vars()));
        r.accumulate(self, c);
        r
    }

    /// `p(subs)` for exact data `p`.
    pub fn substitute(p: &Poly, subs: &[Tracked]) -> Result<Tracked, PolyError> {
        let n = subs.iter().map(|s| s.value.n_vars()).max().unwrap_or(0);
        arith::substitute(p, subs, Tracked::exact(&Poly::zero(n)))
    }

    /// `p(offset + scale ⊙ u)` for exact data `p`, `offset`, `scale`.
    pub fn affine(p: &Poly, offset: &[f64], scale: &[f64]) -> Result<Tracked, PolyError> {
        // `offset_i + scale_i·u_i` is exact data: `1·scale_i` is exact and the two terms differ.
        let subs = super::affine_subs(p.n_vars(), offset, scale)?;
        Tracked::substitute(p, &subs.iter().map(Tracked::exact).collect::<Vec<_>>())
    }

    /// An upper bound on `Σ_α |c_α|` for the coefficients `c_α` of the exact result, i.e. on
    /// `max |p(u)|` over `[-1, 1]^n` (and over `[0, 1]^n`). Exactly `0` for an exactly computed
    /// zero polynomial.
    pub fn l1_bound(&self) -> Result<f64, TrackError> {
        if self.flags.unmodelled || !self.magnitude.is_finite() || !self.value.is_finite() {
            return Err(TrackError::OutOfModel);
        }
        let g = if self.flags.inexact {
            // The magnitude was itself computed in f64: γ_k·M <= γ_{2k}·fl(M).
            gamma(2 * self.depth + 2).ok_or(TrackError::TooDeep(self.depth))?
        } else {
            0.0
        };
        let total = self.magnitude.terms().try_fold(0.0, |acc: f64, (e, m)| {
            let err = round::mul(g, m).up();
            let coeff = round::add(self.value.coeff(e).abs(), err).up();
            let next = round::add(acc, coeff).up();
            next.is_finite().then_some(next)
        });
        total.ok_or(TrackError::OutOfModel)
    }
}

impl Ring for Tracked {
    fn one_like(&self) -> Self {
        Tracked::exact(&Poly::constant(1.0, self.value.n_vars()))
    }

    fn times(&self, other: &Self) -> Self {
        let mut flags = self.flags.join(other.flags);
        let value = self.value.mul_flagged(&other.value, &mut flags);
        let summands = self.value.n_terms().min(other.value.n_terms()) as u64;
        Tracked {
            value,
            magnitude: self.magnitude.mul(&other.magnitude),
            depth: self.depth + other.depth + summands.max(1),
            flags,
        }
    }

    fn plus_scaled(&mut self, other: &Self, c: f64) {
        let mut flags = self.flags.join(other.flags);
        self.value = self.value.add_scaled(&other.value, c, &mut flags);
        self.magnitude =
            self.magnitude
                .add_scaled(&other.magnitude, c.abs(), &mut Flags::default());
        self.depth = self.depth.max(other.depth + 1) + 1;
        self.flags = flags;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_computations_have_zero_error() {
        // (x + 1)^2 − (x^2 + 2x + 1) = 0 exactly.
        let x = Poly::var(0, 1);
        let one = Poly::constant(1.0, 1);
        let lhs = Tracked::exact(&(&x + &one)).mul(&Tracked::exact(&(&x + &one)));
        let rhs = Tracked::exact(&(&(&x.pow(2) + &x.scale(2.0)) + &one));
        let r = lhs.sub(&rhs);
        assert!(r.is_exact() && r.value().is_zero());
        assert_eq!(r.l1_bound(), Ok(0.0));
    }

    #[test]
    fn inexact_computations_bound_the_true_residual() {
        // 0.1·x·3 − 0.3·x: the exact residual of the f64 data is 0.1·3 − 0.3 ≈ 5.55e-17
        // (0.1 and 0.3 are the f64 values), and rounding may hide it: the bound must not.
        let x = Tracked::exact(&Poly::var(0, 1));
        let r = x.scale(0.1).scale(3.0).sub(&x.scale(0.3));
        assert!(!r.is_exact());
        let exact_residual = 0.1f64.mul_add(3.0, -0.3).abs();
        let bound = r.l1_bound().unwrap();
        assert!(bound >= exact_residual && bound < 1e-15, "{bound}");
    }

    #[test]
    fn affine_substitution_of_dyadic_data_is_exact() {
        let x = Poly::var(0, 1);
        let p = &(&x.pow(4) - &x.pow(2).scale(2.0)) + &Poly::constant(1.0, 1);
        let t = Tracked::affine(&p, &[-2.0], &[4.0]).unwrap();
        assert!(t.is_exact());
        assert_eq!(t.value(), &p.affine(&[-2.0], &[4.0]).unwrap());
    }

    #[test]
    fn overflow_is_reported() {
        let big = Tracked::exact(&Poly::constant(f64::MAX, 1));
        assert_eq!(big.mul(&big).l1_bound(), Err(TrackError::OutOfModel));
    }
}
