//! Multivariate polynomials with f64 coefficients.
//!
//! A [`Poly`] in `n` variables maps exponent vectors (length `n`) to nonzero coefficients.
//! Arithmetic between polynomials of different `n_vars()` embeds both in the larger space
//! (variable `i` is the same variable in both). [`Tracked`] repeats the same arithmetic while
//! keeping a rigorous bound on its rounding error, for the certificate checker.

mod arith;
mod tracked;

pub use tracked::{TrackError, Tracked};

use serde::{Serialize, Serializer};
use std::collections::BTreeMap;
use std::fmt;

/// Errors of polynomial construction and evaluation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolyError {
    /// A vector had the wrong length.
    #[error("expected {expected} values (one per variable), got {found}")]
    DimensionMismatch {
        /// The number of variables.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A coefficient or a value was NaN or infinite.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
}

/// A multivariate polynomial `Σ c_α x^α` with f64 coefficients.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Poly {
    n_vars: usize,
    #[serde(serialize_with = "terms_as_list")]
    terms: BTreeMap<Vec<u32>, f64>,
}

fn terms_as_list<S: Serializer>(terms: &BTreeMap<Vec<u32>, f64>, s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(terms.iter())
}

impl Poly {
    /// The zero polynomial in `n` variables.
    pub fn zero(n: usize) -> Self {
        Self {
            n_vars: n,
            terms: BTreeMap::new(),
        }
    }

    /// The constant `c` in `n` variables.
    pub fn constant(c: f64, n: usize) -> Self {
        Self::monomial(vec![0; n], c)
    }

    /// The variable `x_i` in `n` variables. Panics when `i >= n`.
    pub fn var(i: usize, n: usize) -> Self {
        assert!(i < n, "variable x{i} does not exist among {n} variables");
        let mut e = vec![0; n];
        e[i] = 1;
        Self::monomial(e, 1.0)
    }

    /// `c · x^exponents` in `exponents.len()` variables.
    pub fn monomial(exponents: Vec<u32>, c: f64) -> Self {
        let mut p = Self::zero(exponents.len());
        if c != 0.0 {
            p.terms.insert(exponents, c);
        }
        p
    }

    /// The polynomial `Σ c x^e` over `(e, c)`; duplicates are summed. An error when an exponent
    /// vector is not of length `n` or a coefficient is not finite.
    pub fn from_terms(
        n: usize,
        terms: impl IntoIterator<Item = (Vec<u32>, f64)>,
    ) -> Result<Self, PolyError> {
        let mut p = Self::zero(n);
        for (e, c) in terms {
            if e.len() != n {
                return Err(PolyError::DimensionMismatch {
                    expected: n,
                    found: e.len(),
                });
            }
            if !c.is_finite() {
                return Err(PolyError::NonFinite("a coefficient"));
            }
            p = p.add(&Self::monomial(e, c));
        }
        Ok(p)
    }

    /// The number of variables.
    pub fn n_vars(&self) -> usize {
        self.n_vars
    }

    /// The total degree (0 for constants and for the zero polynomial).
    pub fn degree(&self) -> u32 {
        self.terms.keys().map(|e| e.iter().sum()).max().unwrap_or(0)
    }

    /// The degree in variable `i` (0 when `i >= n_vars()`).
    pub fn degree_in(&self, i: usize) -> u32 {
        self.terms
            .keys()
            .filter_map(|e| e.get(i).copied())
            .max()
            .unwrap_or(0)
    }

    /// The terms `(exponents, coefficient)` in lexicographic order of exponents.
    pub fn terms(&self) -> impl Iterator<Item = (&[u32], f64)> {
        self.terms.iter().map(|(e, &c)| (e.as_slice(), c))
    }

    /// The number of nonzero terms.
    pub fn n_terms(&self) -> usize {
        self.terms.len()
    }

    /// Whether this is the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// Whether every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        self.terms.values().all(|c| c.is_finite())
    }

    /// The coefficient of `x^exponents` (0 when absent).
    pub fn coeff(&self, exponents: &[u32]) -> f64 {
        self.terms.get(exponents).copied().unwrap_or(0.0)
    }

    /// `self + other`.
    pub fn add(&self, other: &Poly) -> Poly {
        self.add_scaled(other, 1.0, &mut arith::Flags::default())
    }

    /// `self − other`.
    pub fn sub(&self, other: &Poly) -> Poly {
        self.add_scaled(other, -1.0, &mut arith::Flags::default())
    }

    /// `self · other`.
    pub fn mul(&self, other: &Poly) -> Poly {
        self.mul_flagged(other, &mut arith::Flags::default())
    }

    /// `c · self`.
    pub fn scale(&self, c: f64) -> Poly {
        Poly::zero(self.n_vars).add_scaled(self, c, &mut arith::Flags::default())
    }

    /// `self^k` (`self^0 = 1`).
    pub fn pow(&self, k: u32) -> Poly {
        (0..k).fold(Poly::constant(1.0, self.n_vars), |acc, _| acc.mul(self))
    }

    /// `p(x)`; an error when `x.len() != n_vars()` or the value is not finite.
    pub fn eval(&self, x: &[f64]) -> Result<f64, PolyError> {
        if x.len() != self.n_vars {
            return Err(PolyError::DimensionMismatch {
                expected: self.n_vars,
                found: x.len(),
            });
        }
        let monomial = |e: &[u32]| {
            x.iter()
                .zip(e)
                .map(|(&v, &k)| v.powi(i32::try_from(k).unwrap_or(i32::MAX)))
                .product::<f64>()
        };
        let v: f64 = self.terms.iter().map(|(e, c)| c * monomial(e)).sum();
        if v.is_finite() {
            Ok(v)
        } else {
            Err(PolyError::NonFinite("the value"))
        }
    }

    /// `p(s_0(y), …, s_{n−1}(y))`: substitutes polynomial `subs[i]` for `x_i`.
    pub fn substitute(&self, subs: &[Poly]) -> Result<Poly, PolyError> {
        let n = subs.iter().map(Poly::n_vars).max().unwrap_or(0);
        arith::substitute(self, subs, Poly::zero(n))
    }

    /// The affine change of variables `x_i = offset_i + scale_i · u_i` (e.g. mapping the box
    /// `[lo, hi]` to `[0,1]^n` with `offset = lo`, `scale = hi − lo`).
    pub fn affine(&self, offset: &[f64], scale: &[f64]) -> Result<Poly, PolyError> {
        self.substitute(&affine_subs(self.n_vars, offset, scale)?)
    }

    /// A [`Display`](fmt::Display) of the polynomial with the given variable names (variables
    /// without a name print as `x{i}`).
    pub fn display_with<'a>(&'a self, names: &'a [&'a str]) -> Named<'a> {
        Named { poly: self, names }
    }
}

/// All exponent vectors of length `n` with total degree `<= degree`, by degree then
/// lexicographically.
pub fn exponents_up_to(n: usize, degree: u32) -> Vec<Vec<u32>> {
    fn rec(n: usize, degree: u32) -> Vec<Vec<u32>> {
        if n == 0 {
            return vec![vec![]];
        }
        (0..=degree)
            .flat_map(|k| {
                rec(n - 1, degree - k).into_iter().map(move |mut e| {
                    e.insert(0, k);
                    e
                })
            })
            .collect()
    }
    let mut all = rec(n, degree);
    all.sort_by_key(|e| (e.iter().sum::<u32>(), e.clone()));
    all
}

/// The polynomials `offset_i + scale_i · u_i` in `n` variables.
fn affine_subs(n: usize, offset: &[f64], scale: &[f64]) -> Result<Vec<Poly>, PolyError> {
    for len in [offset.len(), scale.len()] {
        if len != n {
            return Err(PolyError::DimensionMismatch {
                expected: n,
                found: len,
            });
        }
    }
    Ok((0..n)
        .map(|i| Poly::constant(offset[i], n).add(&Poly::var(i, n).scale(scale[i])))
        .collect())
}

/// A polynomial displayed with variable names; see [`Poly::display_with`].
pub struct Named<'a> {
    poly: &'a Poly,
    names: &'a [&'a str],
}

impl Named<'_> {
    fn write_monomial(&self, f: &mut fmt::Formatter<'_>, e: &[u32]) -> fmt::Result {
        let mut first = true;
        for (i, &k) in e.iter().enumerate().filter(|(_, k)| **k > 0) {
            if !first {
                f.write_str("*")?;
            }
            first = false;
            match self.names.get(i) {
                Some(name) => f.write_str(name)?,
                None => write!(f, "x{i}")?,
            }
            if k > 1 {
                write!(f, "^{k}")?;
            }
        }
        Ok(())
    }
}

impl fmt::Display for Named<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut terms: Vec<_> = self.poly.terms().collect();
        if terms.is_empty() {
            return f.write_str("0");
        }
        terms.sort_by_key(|(e, _)| std::cmp::Reverse((e.iter().sum::<u32>(), e.to_vec())));
        for (k, (e, c)) in terms.into_iter().enumerate() {
            match (k, c < 0.0) {
                (0, true) => f.write_str("-")?,
                (0, false) => {}
                (_, true) => f.write_str(" - ")?,
                (_, false) => f.write_str(" + ")?,
            }
            let constant = e.iter().all(|&k| k == 0);
            if constant || c.abs() != 1.0 {
                write!(f, "{}", c.abs())?;
                if !constant {
                    f.write_str("*")?;
                }
            }
            self.write_monomial(f, e)?;
        }
        Ok(())
    }
}

impl fmt::Display for Poly {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.display_with(&[]).fmt(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn x(i: usize) -> Poly {
        Poly::var(i, 2)
    }

    #[test]
    fn arithmetic_and_display() {
        let p = &(&x(0).pow(2) * &x(1)) - &x(0).scale(3.0);
        assert_eq!(p.to_string(), "x0^2*x1 - 3*x0");
        assert_eq!(p.display_with(&["b", "chi"]).to_string(), "b^2*chi - 3*b");
        assert_eq!((-&p).to_string(), "-x0^2*x1 + 3*x0");
        assert_eq!((&p - &p).to_string(), "0");
        assert_eq!(Poly::constant(-2.5, 1).to_string(), "-2.5");
        assert_eq!(
            (p.degree(), p.degree_in(0), p.n_vars(), p.n_terms()),
            (3, 2, 2, 2)
        );
    }

    #[test]
    fn evaluation_checks_dimension_and_finiteness() {
        let p = &x(0).pow(2) + &x(1);
        assert_eq!(p.eval(&[3.0, 1.0]), Ok(10.0));
        assert!(matches!(
            p.eval(&[1.0]),
            Err(PolyError::DimensionMismatch {
                expected: 2,
                found: 1
            })
        ));
        assert_eq!(
            p.eval(&[f64::MAX, 0.0]),
            Err(PolyError::NonFinite("the value"))
        );
    }

    #[test]
    fn affine_substitution_maps_a_box_to_the_unit_box() {
        let p = &(&x(0) * &x(1)) + &Poly::constant(1.0, 2);
        let q = p.affine(&[-2.0, 1.0], &[4.0, 2.0]).unwrap();
        for u in [[0.0, 0.0], [0.25, 1.0], [1.0, 0.5]] {
            let xv = [-2.0 + 4.0 * u[0], 1.0 + 2.0 * u[1]];
            assert_eq!(q.eval(&u).unwrap(), p.eval(&xv).unwrap());
        }
        assert!(p.affine(&[0.0], &[1.0, 1.0]).is_err());
    }

    #[test]
    fn mixed_dimensions_embed_in_the_larger_space() {
        let p = &Poly::var(0, 1) + &Poly::var(1, 2);
        assert_eq!(p.n_vars(), 2);
        assert_eq!(p.coeff(&[1, 0]), 1.0);
    }

    #[test]
    fn exponents_up_to_lists_a_graded_basis() {
        assert_eq!(
            exponents_up_to(2, 1),
            vec![vec![0, 0], vec![0, 1], vec![1, 0]]
        );
        assert_eq!(exponents_up_to(3, 2).len(), 10);
        assert_eq!(exponents_up_to(0, 3), vec![Vec::<u32>::new()]);
    }

    #[test]
    fn from_terms_validates() {
        let p = Poly::from_terms(1, [(vec![1], 2.0), (vec![1], -2.0), (vec![0], 1.0)]).unwrap();
        assert_eq!(p, Poly::constant(1.0, 1));
        assert!(Poly::from_terms(1, [(vec![1, 0], 1.0)]).is_err());
        assert!(Poly::from_terms(1, [(vec![1], f64::NAN)]).is_err());
    }

    #[test]
    fn serializes_as_a_term_list() {
        let json = serde_json::to_string(&(&x(0) + &Poly::constant(2.0, 2))).unwrap();
        assert_eq!(json, r#"{"n_vars":2,"terms":[[[0,0],2.0],[[1,0],1.0]]}"#);
    }
}
