//! The a-posteriori check of a [`Certificate`], independent of the solver that produced it.
//!
//! From the certificate data alone, for each piece (a Bernstein patch, or the whole box):
//!
//! 1. the piece's map must cover the claimed box (patches must cover it together);
//! 2. the identity `p(map(u)) − E(u) = r(u)` is recomputed with [`Tracked`] arithmetic, where
//!    `E` is the certificate's expression; since `|u^α| <= 1` on the reference domain,
//!    `|r| <= Σ_α |r_α|`, bounded rigorously including the check's own rounding (`0` exactly
//!    when the identity holds exactly in f64);
//! 3. a lower bound `L` of `E` on the domain is derived: the smallest Bernstein coefficient; the
//!    Handelman offset plus all negative coefficients (each product lies in `[0, 1]`); the Gram
//!    offset plus `min(0, λ_min(Q)) · |basis|` per block (`0 <= g <= 1`, `|z|² <= |basis|`), with
//!    `λ_min` bounded from below rigorously;
//! 4. the claim holds on the piece when `L − bound(r) > 0` (strict) or `>= 0`.

mod cover;
mod psd;

use crate::interval::{Interval, round};
use crate::poly::{Poly, Tracked};
use crate::sos::{
    BernsteinPatch, CertBody, Certificate, GramBlock, HandelmanTerm, UnitDomain, UnitMap,
};
use nalgebra::DMatrix;
use serde::Serialize;
use std::fmt;

/// What limited a piece's certified lower bound.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Limit {
    /// A (Bernstein or Handelman) coefficient.
    Coefficient {
        /// Its position in the certificate's list.
        index: usize,
        /// Its value (a Bernstein coefficient after dividing out the binomials).
        value: f64,
    },
    /// The certificate's constant offset.
    Offset {
        /// Its value.
        value: f64,
    },
    /// The smallest eigenvalue of a Gram matrix.
    Eigenvalue {
        /// The block.
        block: usize,
        /// The proven lower bound on `λ_min`.
        lower_bound: f64,
        /// nalgebra's estimate of `λ_min`.
        estimate: f64,
    },
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Limit::Coefficient { index, value } => write!(f, "coefficient {index} = {value:e}"),
            Limit::Offset { value } => write!(f, "offset = {value:e}"),
            Limit::Eigenvalue {
                block,
                lower_bound,
                estimate,
            } => {
                write!(
                    f,
                    "Gram block {block}: λ_min >= {lower_bound:e} (estimate {estimate:e})"
                )
            }
        }
    }
}

fn relation(strict: &bool) -> &'static str {
    if *strict { "> 0" } else { ">= 0" }
}

/// Why a certificate was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Rejection {
    /// The certificate is for another polynomial.
    #[error("the certificate is for a different polynomial")]
    PolyMismatch,
    /// The claimed box has the wrong dimension.
    #[error("the box has {found} sides but the polynomial has {expected} variables")]
    DimensionMismatch {
        /// The polynomial's number of variables.
        expected: usize,
        /// The box's dimension.
        found: usize,
    },
    /// A side of the claimed box is not a finite interval.
    #[error("side {dim} of the claimed box, [{lo}, {hi}], is not a finite interval")]
    InvalidBox {
        /// The side.
        dim: usize,
        /// Its lower end.
        lo: f64,
        /// Its upper end.
        hi: f64,
    },
    /// The certificate's maps or patches do not cover the claimed box.
    #[error("the certificate's pieces do not cover the claimed box")]
    NotCovered,
    /// The certificate data are inconsistent.
    #[error("piece {piece}: malformed certificate: {what}")]
    Malformed {
        /// The piece.
        piece: usize,
        /// What is wrong.
        what: String,
    },
    /// The recomputation left the range of the f64 error model.
    #[error("piece {piece}: {what}")]
    Numerical {
        /// The piece.
        piece: usize,
        /// What happened.
        what: String,
    },
    /// The certified margin is insufficient.
    #[error(
        "piece {piece}: lower bound {lower_bound:e} − residual bound {residual_bound:e} = {margin:e}, \
         needed {}; limited by {limit}", relation(.strict)
    )]
    Margin {
        /// The piece.
        piece: usize,
        /// The certificate's lower bound on the piece.
        lower_bound: f64,
        /// The bound on the identity's residual.
        residual_bound: f64,
        /// `lower_bound − residual_bound`, rounded down.
        margin: f64,
        /// Whether `> 0` was needed.
        strict: bool,
        /// What limited the lower bound.
        limit: Limit,
    },
}

/// The numbers behind an accepted certificate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckReport {
    /// The certificate's kind.
    pub kind: &'static str,
    /// Whether `p > 0` was checked (else `p >= 0`).
    pub strict: bool,
    /// The number of pieces checked.
    pub pieces: usize,
    /// The smallest certified lower bound of a piece's expression.
    pub lower_bound: f64,
    /// The largest residual bound of a piece.
    pub residual_bound: f64,
    /// The smallest `lower − residual` of a piece: a proven lower bound on `p` over the box.
    pub margin: f64,
    /// The smallest proven lower bound on a Gram matrix eigenvalue.
    pub min_eigenvalue: Option<f64>,
    /// nalgebra's estimate of `λ_min` for the block with the smallest proven bound.
    pub min_eigenvalue_estimate: Option<f64>,
    /// Whether every identity held exactly in f64.
    pub exact: bool,
}

/// One checked piece.
struct Piece {
    lower: f64,
    limit: Limit,
    residual: f64,
    exact: bool,
    eigen: Option<psd::EigenBound>,
}

/// Checks that `cert` proves `p >= 0` (`p > 0` when `strict`) on the box `bx`.
pub fn check(
    p: &Poly,
    bx: &[(f64, f64)],
    cert: &Certificate,
    strict: bool,
) -> Result<CheckReport, Rejection> {
    check_claim(p, bx, cert)?;
    let pieces = match &cert.body {
        CertBody::Bernstein { patches } => bernstein_pieces(p, bx, patches)?,
        CertBody::Handelman { map, offset, terms } => {
            vec![handelman_piece(p, bx, map, *offset, terms)?]
        }
        CertBody::Gram {
            map,
            offset,
            blocks,
            ..
        } => vec![gram_piece(p, bx, map, *offset, blocks)?],
    };
    let mut report = CheckReport {
        kind: cert.kind(),
        strict,
        pieces: pieces.len(),
        lower_bound: f64::INFINITY,
        residual_bound: 0.0,
        margin: f64::INFINITY,
        min_eigenvalue: None,
        min_eigenvalue_estimate: None,
        exact: true,
    };
    for (i, piece) in pieces.into_iter().enumerate() {
        record(&mut report, i, piece)?;
    }
    Ok(report)
}

/// Adds a piece to the report, or rejects it.
fn record(report: &mut CheckReport, index: usize, piece: Piece) -> Result<(), Rejection> {
    let margin = round::sub(piece.lower, piece.residual).down();
    let ok = if report.strict {
        margin > 0.0
    } else {
        margin >= 0.0
    };
    if !ok {
        return Err(Rejection::Margin {
            piece: index,
            lower_bound: piece.lower,
            residual_bound: piece.residual,
            margin,
            strict: report.strict,
            limit: piece.limit,
        });
    }
    report.lower_bound = report.lower_bound.min(piece.lower);
    report.residual_bound = report.residual_bound.max(piece.residual);
    report.margin = report.margin.min(margin);
    report.exact &= piece.exact;
    if let Some(e) = piece.eigen {
        report.min_eigenvalue = Some(report.min_eigenvalue.map_or(e.lower, |m| m.min(e.lower)));
        report.min_eigenvalue_estimate = Some(
            report
                .min_eigenvalue_estimate
                .map_or(e.estimate, |m| m.min(e.estimate)),
        );
    }
    Ok(())
}

fn check_claim(p: &Poly, bx: &[(f64, f64)], cert: &Certificate) -> Result<(), Rejection> {
    if cert.poly != *p {
        return Err(Rejection::PolyMismatch);
    }
    if bx.len() != p.n_vars() {
        return Err(Rejection::DimensionMismatch {
            expected: p.n_vars(),
            found: bx.len(),
        });
    }
    match bx
        .iter()
        .enumerate()
        .find(|(_, s)| !(s.0.is_finite() && s.1.is_finite() && s.0 <= s.1))
    {
        Some((dim, &(lo, hi))) => Err(Rejection::InvalidBox { dim, lo, hi }),
        None => Ok(()),
    }
}

fn malformed(piece: usize, what: impl Into<String>) -> Rejection {
    Rejection::Malformed {
        piece,
        what: what.into(),
    }
}

/// A bound on the residual `p(map(u)) − expr(u)` on the reference domain, and whether the
/// identity holds exactly.
fn residual(
    p: &Poly,
    map: &UnitMap,
    expr: &Tracked,
    piece: usize,
) -> Result<(f64, bool), Rejection> {
    let q =
        Tracked::affine(p, &map.offset, &map.scale).map_err(|e| malformed(piece, e.to_string()))?;
    let r = q.sub(expr);
    let bound = r.l1_bound().map_err(|e| Rejection::Numerical {
        piece,
        what: e.to_string(),
    })?;
    Ok((bound, r.is_exact() && r.value().is_zero()))
}

/// `[u_i^0, …, u_i^d]` and `[(1 − u_i)^0, …, (1 − u_i)^d]` as exact-data tracked powers.
fn power_tables(i: usize, n: usize, d: u32) -> (Vec<Tracked>, Vec<Tracked>) {
    let u = Poly::var(i, n);
    let table = |base: Poly| {
        let base = Tracked::exact(&base);
        let mut t = vec![Tracked::exact(&Poly::constant(1.0, n))];
        for _ in 0..d {
            let next = t[t.len() - 1].mul(&base);
            t.push(next);
        }
        t
    };
    (table(u.clone()), table(&Poly::constant(1.0, n) - &u))
}

/// `Σ_k coef_k Π_i u_i^{a_ik} (1 − u_i)^{b_ik}` for exponents at most `max_degree[i]`.
fn product_sum<'a>(
    n: usize,
    max_degree: &[u32],
    terms: impl Iterator<Item = (&'a [u32], Vec<u32>, f64)>,
) -> Tracked {
    let tables: Vec<_> = (0..n).map(|i| power_tables(i, n, max_degree[i])).collect();
    let mut sum = Tracked::exact(&Poly::zero(n));
    for (a, b, coef) in terms.filter(|t| t.2 != 0.0) {
        let factors =
            (0..n).flat_map(|i| [&tables[i].0[a[i] as usize], &tables[i].1[b[i] as usize]]);
        let product = factors.fold(Tracked::exact(&Poly::constant(1.0, n)), |acc, f| acc.mul(f));
        sum.accumulate(&product, coef);
    }
    sum
}

/// `C(d, j)` as an interval (exact while it fits in 53 bits).
fn binomial(d: u32, j: u32) -> Interval {
    let exact = (0..u128::from(j)).fold(1u128, |acc, i| acc * (u128::from(d) - i) / (i + 1));
    let v = exact as f64;
    let (lo, hi) = if v as u128 == exact {
        (v, v)
    } else {
        round::widen(v, 1)
    };
    Interval::new(lo, hi).unwrap_or(Interval::ENTIRE)
}

fn bernstein_pieces(
    p: &Poly,
    bx: &[(f64, f64)],
    patches: &[BernsteinPatch],
) -> Result<Vec<Piece>, Rejection> {
    let boxes: Vec<Vec<(f64, f64)>> = patches
        .iter()
        .map(|pt| pt.lo.iter().copied().zip(pt.hi.iter().copied()).collect())
        .collect();
    let refs: Vec<&[(f64, f64)]> = boxes.iter().map(Vec::as_slice).collect();
    let maps_ok = patches
        .iter()
        .zip(&boxes)
        .all(|(pt, b)| b.len() == bx.len() && cover::map_covers(&pt.map, UnitDomain::ZeroOne, b));
    if !maps_ok || !cover::patches_cover(bx, &refs) {
        return Err(Rejection::NotCovered);
    }
    patches
        .iter()
        .enumerate()
        .map(|(i, pt)| bernstein_piece(p, i, pt))
        .collect()
}

/// The multi-index `j` of position `flat` in row-major order (last variable fastest).
fn multi_index(mut flat: usize, degree: &[u32]) -> Vec<u32> {
    let mut j = vec![0; degree.len()];
    for (ji, &d) in j.iter_mut().zip(degree).rev() {
        *ji = (flat % (d as usize + 1)) as u32;
        flat /= d as usize + 1;
    }
    j
}

/// The smallest Bernstein coefficient `c_j / Π C(d_i, j_i)` (rounded down) and its position;
/// the Bernstein basis is a partition of unity, so it bounds the expansion from below.
fn smallest_bernstein(pt: &BernsteinPatch, index: &[Vec<u32>]) -> (usize, f64) {
    let bernstein = |(j, &c): (&Vec<u32>, &f64)| {
        let binomials = j
            .iter()
            .zip(&pt.degree)
            .fold(Interval::ONE, |acc, (&j, &d)| acc * binomial(d, j));
        Interval::point(c)
            .and_then(|c| c.checked_div(binomials))
            .map_or(f64::NEG_INFINITY, |v| v.lo())
    };
    index
        .iter()
        .zip(&pt.coeffs)
        .map(bernstein)
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, 0.0))
}

/// `offset + Σ costs` rounded down, over the negative costs, and the most negative cost's
/// limit (or the offset's when there is none).
fn offset_plus_costs(offset: f64, costs: impl Iterator<Item = (f64, Limit)>) -> (f64, Limit) {
    let (mut lower, mut limit, mut worst) = (offset, Limit::Offset { value: offset }, 0.0);
    for (cost, cause) in costs.filter(|c| c.0 < 0.0) {
        lower = round::add(lower, cost).down();
        if cost < worst {
            worst = cost;
            limit = cause;
        }
    }
    (lower, limit)
}

fn bernstein_piece(p: &Poly, piece: usize, pt: &BernsteinPatch) -> Result<Piece, Rejection> {
    let n = p.n_vars();
    let size = pt.degree.iter().map(|&d| d as usize + 1).product::<usize>();
    if pt.degree.len() != n || pt.coeffs.len() != size || pt.degree.iter().any(|&d| d > 120) {
        return Err(malformed(
            piece,
            "coefficient tensor does not match the degrees (each <= 120)",
        ));
    }
    let index: Vec<Vec<u32>> = (0..size).map(|f| multi_index(f, &pt.degree)).collect();
    let terms = index.iter().zip(&pt.coeffs).map(|(j, &c)| {
        (
            j.as_slice(),
            pt.degree.iter().zip(j).map(|(d, j)| d - j).collect(),
            c,
        )
    });
    let (residual, exact) = residual(p, &pt.map, &product_sum(n, &pt.degree, terms), piece)?;
    let (index, lower) = smallest_bernstein(pt, &index);
    Ok(Piece {
        lower,
        limit: Limit::Coefficient {
            index,
            value: lower,
        },
        residual,
        exact,
        eigen: None,
    })
}

fn handelman_piece(
    p: &Poly,
    bx: &[(f64, f64)],
    map: &UnitMap,
    offset: f64,
    terms: &[HandelmanTerm],
) -> Result<Piece, Rejection> {
    let n = p.n_vars();
    // The products lie in [0, 1] only on [0,1]^n.
    if !cover::map_covers(map, UnitDomain::ZeroOne, bx) {
        return Err(Rejection::NotCovered);
    }
    if terms.iter().any(|t| t.a.len() != n || t.b.len() != n) || !offset.is_finite() {
        return Err(malformed(
            0,
            "term exponents do not match the number of variables, or non-finite offset",
        ));
    }
    let max_degree: Vec<u32> = (0..n)
        .map(|i| terms.iter().map(|t| t.a[i].max(t.b[i])).max().unwrap_or(0))
        .collect();
    let mut expr = product_sum(
        n,
        &max_degree,
        terms.iter().map(|t| (t.a.as_slice(), t.b.clone(), t.coef)),
    );
    expr.accumulate(&Tracked::exact(&Poly::constant(1.0, n)), offset);
    let (residual, exact) = residual(p, map, &expr, 0)?;
    // Each product lies in [0, 1] on [0,1]^n: negative coefficients cost at most their size.
    let costs = terms.iter().enumerate().map(|(index, t)| {
        (
            t.coef,
            Limit::Coefficient {
                index,
                value: t.coef,
            },
        )
    });
    let (lower, limit) = offset_plus_costs(offset, costs);
    Ok(Piece {
        lower,
        limit,
        residual,
        exact,
        eigen: None,
    })
}

/// `g · zᵀQz` of a Gram block, validated.
fn gram_square(n: usize, block: &GramBlock) -> Result<(Tracked, DMatrix<f64>), String> {
    let size = block.basis.len();
    if block.basis.iter().any(|e| e.len() != n) || block.multiplier.is_some_and(|i| i >= n) {
        return Err(
            "basis exponents or multiplier index do not match the number of variables".into(),
        );
    }
    if block.gram.len() != size || block.gram.iter().any(|row| row.len() != size) {
        return Err(format!("Gram matrix is not {size}×{size}"));
    }
    let q = DMatrix::from_fn(size, size, |k, l| block.gram[k][l]);
    if q.iter().any(|v| !v.is_finite()) || q != q.transpose() {
        return Err("Gram matrix is not finite and symmetric".into());
    }
    let mut square = Tracked::exact(&Poly::zero(n));
    for k in 0..size {
        for l in 0..size {
            let e = block.basis[k]
                .iter()
                .zip(&block.basis[l])
                .map(|(a, b)| a + b)
                .collect();
            square.accumulate(&Tracked::exact(&Poly::monomial(e, 1.0)), q[(k, l)]);
        }
    }
    let one = Poly::constant(1.0, n);
    let g = block
        .multiplier
        .map_or(one.clone(), |i| &one - &Poly::var(i, n).pow(2));
    Ok((square.mul(&Tracked::exact(&g)), q))
}

fn gram_piece(
    p: &Poly,
    bx: &[(f64, f64)],
    map: &UnitMap,
    offset: f64,
    blocks: &[GramBlock],
) -> Result<Piece, Rejection> {
    let n = p.n_vars();
    // g ∈ [0, 1] and |v^β| <= 1 hold on [-1,1]^n.
    if !cover::map_covers(map, UnitDomain::Symmetric, bx) {
        return Err(Rejection::NotCovered);
    }
    if !offset.is_finite() {
        return Err(malformed(0, "non-finite offset"));
    }
    let mut expr = Tracked::exact(&Poly::constant(offset, n));
    let mut bounds = Vec::with_capacity(blocks.len());
    for block in blocks {
        let (square, q) = gram_square(n, block).map_err(|what| malformed(0, what))?;
        expr.accumulate(&square, 1.0);
        bounds.push(psd::eigen_bound(&q));
    }
    // On [-1,1]^n: 0 <= g <= 1 and |z|² <= |basis|, so g·zᵀQz >= min(0, λ_min)·|basis|.
    let costs = bounds
        .iter()
        .zip(blocks)
        .enumerate()
        .map(|(block, (e, b))| {
            let cost = round::mul(e.lower.min(0.0), b.basis.len() as f64).down();
            (
                cost,
                Limit::Eigenvalue {
                    block,
                    lower_bound: e.lower,
                    estimate: e.estimate,
                },
            )
        });
    let (lower, limit) = offset_plus_costs(offset, costs);
    let eigen = bounds
        .into_iter()
        .min_by(|a, b| a.lower.total_cmp(&b.lower));
    let (residual, exact) = residual(p, map, &expr, 0)?;
    Ok(Piece {
        lower,
        limit,
        residual,
        exact,
        eigen,
    })
}

#[cfg(test)]
mod tests;
