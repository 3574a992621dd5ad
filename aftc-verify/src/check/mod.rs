//! The a-posteriori check of a [`Certificate`], independent of the solver that produced it.
//!
//! From the certificate data alone, for each piece (a Bernstein patch, or the whole box):
//!
//! 1. the piece's map must cover the claimed box (patches must cover it together);
//! 2. the identity `p(map(u)) − E(u) = r(u)` is recomputed in exact rational arithmetic
//!    (the polynomial, the box and the maps are exact; the solver's f64 data are read as the
//!    rationals they are), where `E` is the certificate's expression; since `|u^α| <= 1` on
//!    the reference domain, `|r| <= Σ_α |r_α|` (`0` when the identity holds exactly);
//! 3. a lower bound `L` of `E` on the domain is derived: the smallest Bernstein coefficient; the
//!    Handelman offset plus all negative coefficients (each product lies in `[0, 1]`); the Gram
//!    offset plus `min(0, λ_min(Q)) · |basis|` per block (`0 <= g <= 1`, `|z|² <= |basis|`), with
//!    `λ_min` bounded from below rigorously;
//! 4. the claim holds on the piece when `L − bound(r) > 0` (strict) or `>= 0`, decided
//!    exactly.

mod cover;
mod psd;

use crate::poly::{Poly, Rat, exact, int};
use crate::sos::{
    BernsteinPatch, CertBody, Certificate, GramBlock, HandelmanTerm, UnitDomain, UnitMap,
};
use aftc_core::expr::num::{enclose, to_f64};
use nalgebra::DMatrix;
use num_traits::{Signed, Zero};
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
    /// A side of the claimed box is reversed.
    #[error("side {dim} of the claimed box, [{lo}, {hi}], is not an interval")]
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

/// The numbers behind an accepted certificate (exact decisions, shown rounded: lower
/// bounds and margins down, residual bounds up).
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
    /// Whether every identity held exactly (no residual at all).
    pub exact: bool,
}

/// One checked piece.
struct Piece {
    lower: Rat,
    limit: Limit,
    residual: Rat,
    eigen: Option<psd::EigenBound>,
}

fn down(r: &Rat) -> f64 {
    enclose(r).0
}

fn up(r: &Rat) -> f64 {
    enclose(r).1
}

/// Checks that `cert` proves `p >= 0` (`p > 0` when `strict`) on the box `bx`.
pub fn check(
    p: &Poly,
    bx: &[(Rat, Rat)],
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
    let margin = &piece.lower - &piece.residual;
    let ok = if report.strict {
        margin.is_positive()
    } else {
        !margin.is_negative()
    };
    if !ok {
        return Err(Rejection::Margin {
            piece: index,
            lower_bound: down(&piece.lower),
            residual_bound: up(&piece.residual),
            margin: down(&margin),
            strict: report.strict,
            limit: piece.limit,
        });
    }
    report.lower_bound = report.lower_bound.min(down(&piece.lower));
    report.residual_bound = report.residual_bound.max(up(&piece.residual));
    report.margin = report.margin.min(down(&margin));
    report.exact &= piece.residual.is_zero();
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

fn check_claim(p: &Poly, bx: &[(Rat, Rat)], cert: &Certificate) -> Result<(), Rejection> {
    if cert.poly != *p {
        return Err(Rejection::PolyMismatch);
    }
    if bx.len() != p.n_vars() {
        return Err(Rejection::DimensionMismatch {
            expected: p.n_vars(),
            found: bx.len(),
        });
    }
    match bx.iter().enumerate().find(|(_, (lo, hi))| lo > hi) {
        Some((dim, (lo, hi))) => Err(Rejection::InvalidBox {
            dim,
            lo: to_f64(lo),
            hi: to_f64(hi),
        }),
        None => Ok(()),
    }
}

fn malformed(piece: usize, what: impl Into<String>) -> Rejection {
    Rejection::Malformed {
        piece,
        what: what.into(),
    }
}

/// The exact value of a solver's f64, which must be finite.
fn finite(v: f64, piece: usize) -> Result<Rat, Rejection> {
    if v.is_finite() {
        Ok(exact(v))
    } else {
        Err(malformed(piece, "a non-finite value"))
    }
}

/// `Σ_α |r_α|` of the residual `p(map(u)) − expr(u)`, a bound on it on the reference domain.
fn residual(p: &Poly, map: &UnitMap, expr: &Poly, piece: usize) -> Result<Rat, Rejection> {
    let q = p
        .affine(&map.offset, &map.scale)
        .map_err(|e| malformed(piece, e.to_string()))?;
    Ok(q.sub(expr).l1_norm())
}

/// `[u_i^0, …, u_i^d]` and `[(1 − u_i)^0, …, (1 − u_i)^d]`.
fn power_tables(i: usize, n: usize, d: u32) -> (Vec<Poly>, Vec<Poly>) {
    let u = Poly::var(i, n);
    let table = |base: Poly| {
        let mut t = vec![Poly::one(n)];
        for _ in 0..d {
            let next = t[t.len() - 1].mul(&base);
            t.push(next);
        }
        t
    };
    (table(u.clone()), table(&Poly::one(n) - &u))
}

/// `Σ_k coef_k Π_i u_i^{a_ik} (1 − u_i)^{b_ik}` for exponents at most `max_degree[i]`.
fn product_sum<'a>(
    n: usize,
    max_degree: &[u32],
    terms: impl Iterator<Item = (&'a [u32], Vec<u32>, Rat)>,
) -> Poly {
    let tables: Vec<_> = (0..n).map(|i| power_tables(i, n, max_degree[i])).collect();
    let mut sum = Poly::zero(n);
    for (a, b, coef) in terms.filter(|t| !t.2.is_zero()) {
        let factors =
            (0..n).flat_map(|i| [&tables[i].0[a[i] as usize], &tables[i].1[b[i] as usize]]);
        let product = factors.fold(Poly::one(n), |acc, f| acc.mul(f));
        sum.add_scaled_assign(&product, &coef);
    }
    sum
}

fn bernstein_pieces(
    p: &Poly,
    bx: &[(Rat, Rat)],
    patches: &[BernsteinPatch],
) -> Result<Vec<Piece>, Rejection> {
    let boxes: Vec<Vec<(Rat, Rat)>> = patches
        .iter()
        .map(|pt| pt.lo.iter().cloned().zip(pt.hi.iter().cloned()).collect())
        .collect();
    let refs: Vec<&[(Rat, Rat)]> = boxes.iter().map(Vec::as_slice).collect();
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

/// `C(d, j)`, exactly.
fn binomial(d: u32, j: u32) -> Rat {
    (0..j).fold(int(1), |acc, i| {
        acc * int(i64::from(d - i)) / int(i64::from(i + 1))
    })
}

/// The smallest Bernstein coefficient `c_j / Π C(d_i, j_i)` and its position; the Bernstein
/// basis is a partition of unity, so it bounds the expansion from below.
fn smallest_bernstein(pt: &BernsteinPatch, index: &[Vec<u32>]) -> (usize, Rat) {
    index
        .iter()
        .zip(&pt.coeffs)
        .map(|(j, c)| {
            let binomials = j
                .iter()
                .zip(&pt.degree)
                .fold(int(1), |acc, (&j, &d)| acc * binomial(d, j));
            c / binomials
        })
        .enumerate()
        .min_by(|a, b| a.1.cmp(&b.1))
        .unwrap_or((0, Rat::zero()))
}

/// `offset + Σ costs` over the negative costs, and the most negative cost's limit (or the
/// offset's when there is none).
fn offset_plus_costs(offset: Rat, costs: impl Iterator<Item = (Rat, Limit)>) -> (Rat, Limit) {
    let mut limit = Limit::Offset {
        value: to_f64(&offset),
    };
    let (mut lower, mut worst) = (offset, Rat::zero());
    for (cost, cause) in costs.filter(|c| c.0.is_negative()) {
        lower += &cost;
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
    let terms = index.iter().zip(&pt.coeffs).map(|(j, c)| {
        (
            j.as_slice(),
            pt.degree.iter().zip(j).map(|(d, j)| d - j).collect(),
            c.clone(),
        )
    });
    let residual = residual(p, &pt.map, &product_sum(n, &pt.degree, terms), piece)?;
    let (index, lower) = smallest_bernstein(pt, &index);
    Ok(Piece {
        limit: Limit::Coefficient {
            index,
            value: to_f64(&lower),
        },
        lower,
        residual,
        eigen: None,
    })
}

fn handelman_piece(
    p: &Poly,
    bx: &[(Rat, Rat)],
    map: &UnitMap,
    offset: f64,
    terms: &[HandelmanTerm],
) -> Result<Piece, Rejection> {
    let n = p.n_vars();
    // The products lie in [0, 1] only on [0,1]^n.
    if !cover::map_covers(map, UnitDomain::ZeroOne, bx) {
        return Err(Rejection::NotCovered);
    }
    if terms.iter().any(|t| t.a.len() != n || t.b.len() != n) {
        return Err(malformed(
            0,
            "term exponents do not match the number of variables",
        ));
    }
    let offset = finite(offset, 0)?;
    let coefs: Vec<Rat> = terms
        .iter()
        .map(|t| finite(t.coef, 0))
        .collect::<Result<_, _>>()?;
    let max_degree: Vec<u32> = (0..n)
        .map(|i| terms.iter().map(|t| t.a[i].max(t.b[i])).max().unwrap_or(0))
        .collect();
    let expr = product_sum(
        n,
        &max_degree,
        terms
            .iter()
            .zip(&coefs)
            .map(|(t, c)| (t.a.as_slice(), t.b.clone(), c.clone())),
    )
    .add(&Poly::constant(offset.clone(), n));
    let residual = residual(p, map, &expr, 0)?;
    // Each product lies in [0, 1] on [0,1]^n: negative coefficients cost at most their size.
    let costs = coefs.into_iter().enumerate().map(|(index, c)| {
        let value = to_f64(&c);
        (c, Limit::Coefficient { index, value })
    });
    let (lower, limit) = offset_plus_costs(offset, costs);
    Ok(Piece {
        lower,
        limit,
        residual,
        eigen: None,
    })
}

/// `g · zᵀQz` of a Gram block, validated.
fn gram_square(n: usize, block: &GramBlock) -> Result<(Poly, DMatrix<f64>), String> {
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
    let mut square = Poly::zero(n);
    for k in 0..size {
        for l in 0..size {
            let e = block.basis[k]
                .iter()
                .zip(&block.basis[l])
                .map(|(a, b)| a + b)
                .collect();
            square = square.add(&Poly::monomial(e, exact(q[(k, l)])));
        }
    }
    let one = Poly::one(n);
    let g = block
        .multiplier
        .map_or(one.clone(), |i| &one - &Poly::var(i, n).pow(2));
    Ok((square.mul(&g), q))
}

fn gram_piece(
    p: &Poly,
    bx: &[(Rat, Rat)],
    map: &UnitMap,
    offset: f64,
    blocks: &[GramBlock],
) -> Result<Piece, Rejection> {
    let n = p.n_vars();
    // g ∈ [0, 1] and |v^β| <= 1 hold on [-1,1]^n.
    if !cover::map_covers(map, UnitDomain::Symmetric, bx) {
        return Err(Rejection::NotCovered);
    }
    let offset = finite(offset, 0)?;
    let mut expr = Poly::constant(offset.clone(), n);
    let mut bounds = Vec::with_capacity(blocks.len());
    for block in blocks {
        let (square, q) = gram_square(n, block).map_err(|what| malformed(0, what))?;
        expr = expr.add(&square);
        bounds.push(psd::eigen_bound(&q));
    }
    if let Some((block, e)) = bounds
        .iter()
        .enumerate()
        .find(|(_, e)| !e.lower.is_finite())
    {
        return Err(Rejection::Margin {
            piece: 0,
            lower_bound: f64::NEG_INFINITY,
            residual_bound: 0.0,
            margin: f64::NEG_INFINITY,
            strict: false,
            limit: Limit::Eigenvalue {
                block,
                lower_bound: e.lower,
                estimate: e.estimate,
            },
        });
    }
    // On [-1,1]^n: 0 <= g <= 1 and |z|² <= |basis|, so g·zᵀQz >= min(0, λ_min)·|basis|.
    let costs = bounds
        .iter()
        .zip(blocks)
        .enumerate()
        .map(|(block, (e, b))| {
            let cost = exact(e.lower.min(0.0)) * int(b.basis.len() as i64);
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
    let residual = residual(p, map, &expr, 0)?;
    Ok(Piece {
        lower,
        limit,
        residual,
        eigen,
    })
}

#[cfg(test)]
mod tests;
