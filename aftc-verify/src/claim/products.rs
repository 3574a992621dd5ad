//! Certificates from products of facts (a Handelman-type LP over the claim's own facts):
//! `p = c_0 + Σ_j c_j Π_{i ∈ S_j} g_i` with `c >= 0` and `g_i >= 0` the facts (interval
//! ends, variable signs, `|x| ∓ x >= 0`, `1 ∓ tanh(…) > 0`, assumptions …), `|S_j| <= 2`, or `<= 3` for claims with few facts.
//!
//! The LP (on clarabel) minimises a generic positive weighting of `c`, so that its optimum is
//! a vertex; the solution is snapped to a dyadic grid and the identity is then recomputed in
//! exact rational arithmetic: the certificate is accepted only when it holds *exactly* with
//! `c >= 0` (`c_0 > 0` for a strict claim). The solver's status alone decides nothing.

use super::sign::Fact;
use crate::poly::{Poly, Rat, exact};
use crate::sos::solve_in_budget;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, SolverStatus, SupportedConeT};
use num_traits::Signed;
use std::collections::BTreeMap;

/// The most facts combined (products of pairs grow quadratically).
const MAX_FACTS: usize = 40;
/// The most facts for products of three (their number grows cubically: 16 facts give 816).
const MAX_TRIPLE_FACTS: usize = 16;
/// Significant bits kept when snapping the LP solution.
const SNAP_BITS: i32 = 20;

/// A checked identity `p = constant + Σ coef · Π facts`.
#[derive(Clone, Debug, PartialEq)]
pub struct ProductCert {
    /// The constant `c_0`.
    pub constant: Rat,
    /// The products used: fact indices and coefficient.
    pub terms: Vec<(Vec<usize>, Rat)>,
}

/// A certificate that `p >= 0` (`> 0` when `strict`) from products of at most two `facts`,
/// or of three when pairs do not suffice and at most 16 facts apply.
pub fn certify(p: &Poly, facts: &[Fact], strict: bool) -> Option<ProductCert> {
    let n = p.n_vars();
    let uses = |f: &Poly| (0..n).all(|i| f.degree_in(i) == 0 || p.degree_in(i) > 0);
    let idx: Vec<usize> = (0..facts.len())
        .filter(|&i| facts[i].poly.degree() > 0 && uses(&facts[i].poly))
        .take(MAX_FACTS)
        .collect();
    let with = |order: usize| {
        let count = crate::poly::count_up_to(idx.len(), order as u32);
        let terms = p.n_terms().max(1) as u128 * 8;
        crate::budget::reserve("the products of facts", count.saturating_mul(terms), 64).ok()?;
        let polys: Vec<(Vec<usize>, Poly)> = multisets(&idx, order)
            .into_iter()
            .filter_map(|s| product(facts, &s, n).map(|q| (s, q)))
            .collect();
        let x = solve(p, &polys, strict)?;
        let cert = snapped(&x, &polys);
        check(p, facts, &cert, strict).then_some(cert)
    };
    with(2).or_else(|| (idx.len() <= MAX_TRIPLE_FACTS).then(|| with(3)).flatten())
}

/// Every multiset of 1 to `order` elements of `idx` (in increasing positions).
fn multisets(idx: &[usize], order: usize) -> Vec<Vec<usize>> {
    let mut all: Vec<Vec<usize>> = Vec::new();
    let mut last: Vec<(usize, Vec<usize>)> = vec![(0, Vec::new())];
    for _ in 0..order {
        let mut next = Vec::new();
        for (from, set) in &last {
            for (a, &i) in idx.iter().enumerate().skip(*from) {
                let mut s = set.clone();
                s.push(i);
                next.push((a, s));
            }
        }
        all.extend(next.iter().map(|(_, s)| s.clone()));
        last = next;
    }
    all
}

/// `Π facts[s]`.
fn product(facts: &[Fact], s: &[usize], n: usize) -> Option<Poly> {
    s.iter()
        .try_fold(Poly::one(n), |acc, &i| Some(acc.mul(&facts.get(i)?.poly)))
}

/// clarabel's `A`, `b` for `c_0 + Σ c_j q_j = p` (one zero-cone row per monomial) and
/// `c >= 0` (one nonnegative-cone row per variable), and the number of identity rows;
/// `None` when a monomial of `p` appears in no product.
fn constraints(
    p: &Poly,
    polys: &[(Vec<usize>, Poly)],
) -> Option<(CscMatrix<f64>, Vec<f64>, usize)> {
    let nv = polys.len() + 1;
    let mut rows: BTreeMap<Vec<u32>, Vec<(usize, f64)>> = BTreeMap::new();
    rows.entry(vec![0; p.n_vars()]).or_default().push((0, 1.0));
    for (j, (_, q)) in polys.iter().enumerate() {
        for (e, c) in q.terms_f64() {
            rows.entry(e.to_vec()).or_default().push((j + 1, c));
        }
    }
    if p.terms().any(|(e, _)| !rows.contains_key(e)) {
        return None;
    }
    let mut t: (Vec<usize>, Vec<usize>, Vec<f64>) = Default::default();
    let mut b = Vec::new();
    for (r, (e, form)) in rows.iter().enumerate() {
        for &(j, c) in form {
            t.0.push(r);
            t.1.push(j);
            t.2.push(c);
        }
        b.push(p.coeff_f64(e));
    }
    let m = rows.len();
    for j in 0..nv {
        t.0.push(m + j);
        t.1.push(j);
        t.2.push(-1.0);
        b.push(0.0);
    }
    Some((
        CscMatrix::new_from_triplets(m + nv, nv, t.0, t.1, t.2),
        b,
        m,
    ))
}

/// The LP: `c_0 + Σ c_j q_j = p` coefficientwise, `c >= 0`, minimising generic weights
/// (maximising `c_0` when `strict`). `x[0]` is `c_0`.
fn solve(p: &Poly, polys: &[(Vec<usize>, Poly)], strict: bool) -> Option<Vec<f64>> {
    let nv = polys.len() + 1;
    let (a, b, m) = constraints(p, polys)?;
    let golden = 0.618_033_988_749_895_f64;
    let mut q: Vec<f64> = (0..nv).map(|j| 1.0 + (j as f64 * golden).fract()).collect();
    if strict {
        q[0] = -1.0;
    }
    let cones = [
        SupportedConeT::ZeroConeT(m),
        SupportedConeT::NonnegativeConeT(nv),
    ];
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..DefaultSettings::default()
    };
    let pm = CscMatrix::zeros((nv, nv));
    let solver = solve_in_budget(&pm, &q, &a, &b, &cones, settings).ok()?;
    let solved = matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    );
    solved.then(|| solver.solution.x.clone())
}

/// The solution rounded to the grid `2^(e − SNAP_BITS)` (`2^e` the largest value's binade),
/// negative values to zero.
fn snapped(x: &[f64], polys: &[(Vec<usize>, Poly)]) -> ProductCert {
    let largest = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let grid = if largest > 0.0 {
        2f64.powi(largest.log2().floor() as i32 - SNAP_BITS)
    } else {
        1.0
    };
    let snap = |v: f64| exact(((v / grid).round() * grid).max(0.0));
    ProductCert {
        constant: snap(x[0]),
        terms: polys
            .iter()
            .zip(&x[1..])
            .map(|((s, _), &v)| (s.clone(), snap(v)))
            .filter(|(_, v)| v.is_positive())
            .collect(),
    }
}

/// The a-posteriori check: the identity recomputed exactly, the coefficients nonnegative,
/// and a positive constant for a strict claim.
pub fn check(p: &Poly, facts: &[Fact], cert: &ProductCert, strict: bool) -> bool {
    let n = p.n_vars();
    let nonneg = |c: &Rat| !c.is_negative();
    let signs_ok = nonneg(&cert.constant) && cert.terms.iter().all(|(_, c)| nonneg(c));
    let strict_ok = !strict || cert.constant.is_positive();
    let mut acc = Poly::constant(cert.constant.clone(), n);
    for (s, c) in &cert.terms {
        let Some(q) = product(facts, s, n) else {
            return false;
        };
        acc.add_scaled_assign(&q, c);
    }
    signs_ok && strict_ok && acc == *p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fact(poly: Poly) -> Fact {
        Fact {
            poly,
            strict: false,
            what: String::new(),
        }
    }

    #[test]
    fn the_tanh_gap_is_a_sum_of_products_of_facts() {
        // |b| − b·tanh = ½(|b| − b)(1 + tanh) + ½(|b| + b)(1 − tanh), variables (b, A, T).
        let v = |i| Poly::var(i, 3);
        let one = Poly::one(3);
        let (b, a, t) = (v(0), v(1), v(2));
        let facts = vec![
            fact(a.sub(&b)),
            fact(a.add(&b)),
            fact(one.sub(&t)),
            fact(one.add(&t)),
        ];
        let p = a.sub(&b.mul(&t));
        let cert = certify(&p, &facts, false).expect("a certificate");
        assert!(check(&p, &facts, &cert, false));
        let mut bad = cert.clone();
        bad.terms[0].1 *= Rat::new(3.into(), 2.into());
        assert!(!check(&p, &facts, &bad, false));
        assert!(certify(&b.mul(&t), &facts, false).is_none());
    }

    #[test]
    fn a_bound_of_three_factors_needs_triple_products() {
        // |w| v̄ − w v c >= 0 from |w| ∓ w, v̄ ∓ v, 1 ∓ c >= 0, variables (w, A, v, v̄, c):
        // it is ¼ Σ (A ∓ w)(v̄ ∓ v)(1 ∓ c) over the sign patterns with an even number of −.
        let x = |i| Poly::var(i, 5);
        let one = Poly::one(5);
        let (w, a, v, vbar, c) = (x(0), x(1), x(2), x(3), x(4));
        let facts = vec![
            fact(a.sub(&w)),
            fact(a.add(&w)),
            fact(vbar.sub(&v)),
            fact(vbar.add(&v)),
            fact(one.sub(&c)),
            fact(one.add(&c)),
        ];
        let p = a.mul(&vbar).sub(&w.mul(&v).mul(&c));
        let cert = certify(&p, &facts, false).expect("a certificate");
        assert!(check(&p, &facts, &cert, false));
        assert!(cert.terms.iter().any(|(s, _)| s.len() == 3));
        assert_eq!(multisets(&[7, 8], 3).len(), 2 + 3 + 4);
    }
}
