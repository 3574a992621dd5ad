//! Rigorous lower bounds on the smallest eigenvalue of a symmetric matrix.

use crate::interval::round;
use nalgebra::{Cholesky, DMatrix, SymmetricEigen};

/// The smallest eigenvalue of a Gram matrix: nalgebra's estimate and a proven lower bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct EigenBound {
    /// `λ_min` from nalgebra's symmetric eigensolver (not rigorous).
    pub estimate: f64,
    /// A proven lower bound on `λ_min`.
    pub lower: f64,
}

/// `γ_k = k·u/(1 − k·u)` rounded up (`u = 2^-53`), for small `k`.
fn gamma(k: usize) -> f64 {
    let ku = round::mul(k as f64, f64::EPSILON / 2.0).up();
    round::div(ku, round::sub(1.0, ku).down()).up()
}

/// Bounds `λ_min(q)` for a symmetric matrix `q` with finite entries.
pub(super) fn eigen_bound(q: &DMatrix<f64>) -> EigenBound {
    let estimate = SymmetricEigen::new(q.clone()).eigenvalues.min();
    let proven = cholesky_bound(q, estimate);
    let lower = if exact_psd(q) == Some(true) {
        proven.max(0.0)
    } else {
        proven
    };
    EigenBound { estimate, lower }
}

/// A lower bound from a floating-point Cholesky factorisation of `H = fl(Q − σI)` for `σ` just
/// below the estimate. If it succeeds with factor `L`, then `LLᵀ = H + ΔH` with
/// `|ΔH| <= γ_{n+1}|L||L|ᵀ` (Higham, Thm 10.3), so `λ_min(H) >= −‖ΔH‖_2 >= −γ_{n+1}‖|L||L|ᵀ‖_F`;
/// and `‖H − (Q − σI)‖_2 <= u·max|h_ii|`. Both are doubled to cover the rounding of the
/// bounds themselves. Returns `-inf` when no shift makes the factorisation succeed.
fn cholesky_bound(q: &DMatrix<f64>, estimate: f64) -> f64 {
    let n = q.nrows();
    let norm = q.amax();
    if norm == 0.0 {
        return 0.0;
    }
    let mut delta = 4.0 * n as f64 * f64::EPSILON * norm;
    for _ in 0..40 {
        let sigma = round::sub(estimate, delta).down();
        let h = DMatrix::from_fn(
            n,
            n,
            |i, j| if i == j { q[(i, i)] - sigma } else { q[(i, j)] },
        );
        if let Some(chol) = Cholesky::new(h.clone()) {
            let l = chol.l().abs();
            let perturbation = round::mul(2.0 * gamma(n + 1), (&l * l.transpose()).norm()).up();
            let diagonal = round::mul(f64::EPSILON, h.diagonal().amax()).up();
            return round::sub(sigma, round::add(perturbation, diagonal).up()).down();
        }
        delta *= 4.0;
    }
    f64::NEG_INFINITY
}

/// Exact PSD test by fraction-free symmetric elimination (`A₂₂ ← d·A₂₂ − a·aᵀ` keeps the sign
/// pattern of the Schur complement, `d > 0`). `Some(true)` / `Some(false)` when every operation
/// was exact in f64 (checked with error-free transformations), `None` otherwise.
fn exact_psd(q: &DMatrix<f64>) -> Option<bool> {
    let n = q.nrows();
    let mut a = q.clone();
    for k in 0..n {
        let d = a[(k, k)];
        if d < 0.0 {
            return Some(false);
        }
        if d == 0.0 {
            if (k + 1..n).any(|i| a[(i, k)] != 0.0) {
                return Some(false);
            }
            continue;
        }
        for i in k + 1..n {
            for j in i..n {
                let (x, y) = (round::mul(d, a[(i, j)]), round::mul(a[(i, k)], a[(j, k)]));
                let v = round::sub(x.value, y.value);
                if !(x.is_exact() && y.is_exact() && v.is_exact()) {
                    return None;
                }
                a[(i, j)] = v.value;
                a[(j, i)] = v.value;
            }
        }
    }
    Some(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn definite_matrix_gets_a_tight_positive_bound() {
        let q = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
        let b = eigen_bound(&q);
        assert!(
            b.lower > 0.999_999 && b.lower <= 1.0 && (b.estimate - 1.0).abs() < 1e-12,
            "{b:?}"
        );
    }

    #[test]
    fn singular_psd_dyadic_matrix_is_proven_psd_exactly() {
        let q = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, -4.0, 0.0, 0.0, 0.0, -4.0, 0.0, 16.0]);
        assert_eq!(exact_psd(&q), Some(true));
        assert_eq!(eigen_bound(&q).lower, 0.0);
    }

    #[test]
    fn indefinite_matrix_gets_a_negative_bound() {
        let q = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert_eq!(exact_psd(&q), Some(false));
        let b = eigen_bound(&q);
        assert!(b.lower <= -1.0 && b.lower > -1.000_001, "{b:?}");
    }

    #[test]
    fn inexact_elimination_is_undecided() {
        let q = DMatrix::from_row_slice(2, 2, &[0.1, 0.3, 0.3, 0.7]);
        assert_eq!(exact_psd(&q), None);
    }
}
