//! Certificates that a polynomial is nonnegative (or positive) on a box.
//!
//! [`certify_box`] maps the box onto a reference domain and builds one of:
//!
//! | [`Method`] | identity proved | solver | can certify | cannot certify |
//! |---|---|---|---|---|
//! | `Bernstein` | `p = Σ c_j Π u^j (1−u)^{d−j}` on subdivided patches | none | `p > 0` on the box; `p >= 0` with zeros only at patch corners reached exactly by bisection (exact dyadic data) | zeros inside a patch or on an edge between corners (e.g. `(x−y)²` on a box meeting `x = y`) |
//! | `Handelman` | `p = t + Σ c_ab Π u^a (1−u)^b`, `c >= 0` | LP | `p > 0`; `p >= 0` with zeros only at vertices | any zero in the box's interior |
//! | `Sdsos` | `p = t + σ0 + Σ σ_i (1 − v_i²)`, σ SDSOS | SOCP | `p > 0`; `p >= 0` if the optimal Gram matrices are dyadic (snapping makes the identity exact) and SDSOS | squares not sums of 2×2 blocks (e.g. `(x−y)²` on a non-square box) |
//! | `Sos` (feature `sdp`) | same with σ SOS | SDP | as SDSOS with PSD Gram matrices | what needs a higher degree than given |
//!
//! Whatever the method, a certificate is returned only after the independent a-posteriori
//! [`check`](crate::check::check) accepted it; the solver's word is never taken.
//!
//! Boxes, maps and polynomials are exact rationals; the Bernstein expansion is computed
//! exactly. Solver certificates of `p >= 0` where `p` has zeros: the residual of a
//! floating-point solution cannot be absorbed by a zero margin, so such claims are
//! certified only when the solver's data, rounded ("snapped") to a dyadic grid of 2^-20
//! relative spacing, satisfy the identity exactly. Otherwise such a claim is (legitimately)
//! inconclusive.

mod bernstein;
mod cert;
mod gram;
mod handelman;
mod program;

pub(crate) use program::solve_in_budget;

pub use cert::{
    BernsteinPatch, CertBody, Certificate, GramBlock, GramCone, HandelmanTerm, UnitDomain, UnitMap,
};

use crate::check::{self, Rejection};
use crate::poly::{Poly, Rat};
use aftc_core::expr::num::to_f64;
use serde::Serialize;

/// The kind of certificate to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Bernstein expansion with subdivision (no solver).
    Bernstein,
    /// Handelman representation (an LP).
    Handelman,
    /// SDSOS Putinar representation with box multipliers (an SOCP).
    Sdsos,
    /// Full SOS Putinar representation with box multipliers (an SDP).
    #[cfg(feature = "sdp")]
    Sos,
}

/// Settings of [`certify_box`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CertifySettings {
    /// The kind of certificate.
    pub method: Method,
    /// The relaxation degree: the Bernstein degree in each variable, the Handelman total
    /// degree, or the Gram total degree (rounded up to even). Values below the polynomial's
    /// degree are raised to it.
    pub degree: u32,
    /// The solver's gap and feasibility tolerance.
    pub tol: f64,
    /// Certify `p > 0` (true) or `p >= 0` (false).
    pub strict: bool,
    /// The solver's iteration limit.
    pub max_iter: u32,
    /// The most Bernstein patches.
    pub max_patches: usize,
    /// The most decision variables of a conic program.
    pub max_vars: usize,
}

impl Default for CertifySettings {
    fn default() -> Self {
        Self {
            method: Method::Bernstein,
            degree: 0,
            tol: 1e-9,
            strict: false,
            max_iter: 200,
            max_patches: 1024,
            max_vars: 20_000,
        }
    }
}

/// Why no certificate was produced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Inconclusive {
    /// The box's dimension differs from the polynomial's number of variables.
    #[error("the box has {bx} sides but the polynomial has {poly} variables")]
    DimensionMismatch {
        /// The polynomial's number of variables.
        poly: usize,
        /// The box's dimension.
        bx: usize,
    },
    /// A side of the box is reversed.
    #[error("side {dim} of the box, [{lo}, {hi}], is not an interval")]
    InvalidBox {
        /// The side.
        dim: usize,
        /// Its lower end.
        lo: f64,
        /// Its upper end.
        hi: f64,
    },
    /// The conic program is too large (the relaxation degree is too high).
    #[error("the program would have {vars} variables, more than the limit {max}: degree too high")]
    TooLarge {
        /// The variables needed.
        vars: usize,
        /// The limit.
        max: usize,
    },
    /// A monomial of the polynomial cannot be matched by the certificate's terms.
    #[error("monomial {monomial:?} cannot be represented: degree too low")]
    DegreeTooLow {
        /// The exponents of the monomial.
        monomial: Vec<u32>,
    },
    /// The solver rejected the problem data.
    #[error("solver setup failed: {0}")]
    SolverSetup(String),
    /// The solver did not solve the program.
    #[error("solver status {0}")]
    SolverStatus(String),
    /// The claim fails at a box corner (the value computed exactly, shown rounded).
    #[error("the claim fails at {point:?}: p = {value:e}")]
    Violated {
        /// The point (rounded to f64; the corner itself is exact).
        point: Vec<f64>,
        /// `p(point)`, rounded to f64.
        value: f64,
    },
    /// Bernstein subdivision did not finish.
    #[error("subdivision stopped after {patches} patches: {reason}")]
    Subdivision {
        /// The patches certified before stopping.
        patches: usize,
        /// Why it stopped.
        reason: &'static str,
    },
    /// The claim's budget of time or memory ran out.
    #[error("{0}")]
    Budget(String),
    /// A certificate was produced but the independent check rejected it.
    #[error("the certificate was rejected by the check: {0}")]
    Rejected(Rejection),
}

/// Certifies `p >= 0` (or `p > 0` with `s.strict`) on the box `bx` (finite ends) with the
/// method of `s`, and returns the certificate only if [`check::check`] accepts it.
pub fn certify_box(
    p: &Poly,
    bx: &[(Rat, Rat)],
    s: &CertifySettings,
) -> Result<Certificate, Inconclusive> {
    validate(p, bx)?;
    let raw = match s.method {
        Method::Bernstein => bernstein::certify(p, bx, s)?,
        Method::Handelman => handelman::certify(p, bx, s)?,
        Method::Sdsos => gram::certify(p, bx, s, GramCone::Sdsos, gram::sdsos_forms)?,
        #[cfg(feature = "sdp")]
        Method::Sos => gram::certify(p, bx, s, GramCone::Psd, gram::psd_forms)?,
    };
    let rejection = match check::check(p, bx, &raw, s.strict) {
        Ok(_) => return Ok(raw),
        Err(r) => r,
    };
    if s.method == Method::Bernstein {
        return Err(Inconclusive::Rejected(rejection));
    }
    let snapped = snapped(raw);
    check::check(p, bx, &snapped, s.strict)
        .map(|_| snapped)
        .map_err(|_| Inconclusive::Rejected(rejection))
}

/// `p(map(u))`.
fn mapped(p: &Poly, map: &UnitMap) -> Result<Poly, Inconclusive> {
    p.affine(&map.offset, &map.scale)
        .map_err(|_| Inconclusive::DimensionMismatch {
            poly: p.n_vars(),
            bx: map.offset.len(),
        })
}

fn validate(p: &Poly, bx: &[(Rat, Rat)]) -> Result<(), Inconclusive> {
    if bx.len() != p.n_vars() {
        return Err(Inconclusive::DimensionMismatch {
            poly: p.n_vars(),
            bx: bx.len(),
        });
    }
    match bx.iter().enumerate().find(|(_, (lo, hi))| lo > hi) {
        Some((dim, (lo, hi))) => Err(Inconclusive::InvalidBox {
            dim,
            lo: to_f64(lo),
            hi: to_f64(hi),
        }),
        None => Ok(()),
    }
}

/// Significant bits kept when snapping solver output to a dyadic grid.
const SNAP_BITS: i32 = 20;

/// The certificate with its solver scalars rounded to the grid `2^(e − SNAP_BITS)`, `2^e` the
/// largest scalar's binade: exact dyadic solutions (e.g. Gram matrices of squares with simple
/// coefficients) come out exactly, so that the identity can hold without residual.
fn snapped(mut cert: Certificate) -> Certificate {
    let scalars = cert.scalars_mut();
    let largest = scalars.iter().map(|v| v.abs()).fold(0.0, f64::max);
    if largest > 0.0 && largest.is_finite() {
        let grid = 2f64.powi(largest.log2().floor() as i32 - SNAP_BITS);
        for v in scalars {
            *v = (*v / grid).round() * grid;
        }
    }
    cert
}

/// Test polynomials shared by the sos and check tests.
#[cfg(test)]
pub(crate) mod examples {
    use crate::poly::{Poly, Rat, exact};

    /// A box with exact ends from f64 ends.
    pub fn rb(b: &[(f64, f64)]) -> Vec<(Rat, Rat)> {
        b.iter().map(|&(lo, hi)| (exact(lo), exact(hi))).collect()
    }

    /// `x⁴ − 2x² + 1 = (x² − 1)²`: double roots at ±1.
    pub fn double_well() -> Poly {
        let x = Poly::var(0, 1);
        &(&x.pow(4) - &x.pow(2).scale(&crate::poly::exact(2.0))) + &Poly::one(1)
    }

    /// `(x + y)²/4 − xy = (x − y)²/4`: AM–GM, zero on the diagonal.
    pub fn am_gm() -> Poly {
        let (x, y) = (Poly::var(0, 2), Poly::var(1, 2));
        &(&x + &y).pow(2).scale(&crate::poly::exact(0.25)) - &(&x * &y)
    }

    /// `x(1 − x) − 0.3`: negative on all of `[0, 1]`.
    pub fn negative_cap() -> Poly {
        let x = Poly::var(0, 1);
        &(&x * &(&Poly::one(1) - &x)) - &Poly::constant(crate::poly::exact(0.3), 1)
    }

    /// `x² + xy + y² − x + 1`: positive everywhere (minimum 2/3).
    pub fn positive_quadratic() -> Poly {
        let (x, y) = (Poly::var(0, 2), Poly::var(1, 2));
        &(&(&x.pow(2) + &(&x * &y)) + &y.pow(2)) - &(&x - &Poly::one(2))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::examples::*;
    use super::*;

    /// Default settings, with Handelman at degree 8 (its bound converges slowly in the degree:
    /// for `positive_quadratic` on the box below, degrees 2, 4, 6 give `t < 0`, degree 8 `t ≈ 0.07`).
    pub(crate) fn settings(method: Method, strict: bool) -> CertifySettings {
        let degree = if method == Method::Handelman { 8 } else { 0 };
        CertifySettings {
            method,
            strict,
            degree,
            ..CertifySettings::default()
        }
    }

    fn all_methods() -> Vec<Method> {
        vec![
            Method::Bernstein,
            Method::Handelman,
            Method::Sdsos,
            #[cfg(feature = "sdp")]
            Method::Sos,
        ]
    }

    #[test]
    fn positive_polynomial_is_certified_strictly_by_every_method() {
        let bx = [(-1.0, 2.0), (-1.5, 0.5)];
        for method in all_methods() {
            let cert = certify_box(&positive_quadratic(), &rb(&bx), &settings(method, true));
            let cert = cert.unwrap_or_else(|e| panic!("{method:?}: {e}"));
            let report = check::check(&positive_quadratic(), &rb(&bx), &cert, true).unwrap();
            assert!(
                report.margin > 0.05 && report.margin <= 2.0 / 3.0,
                "{method:?}: {report:?}"
            );
            assert!(cert.size() > 0 && !cert.kind().is_empty());
        }
    }

    #[test]
    fn double_well_is_certified_nonstrictly_and_inconclusive_strictly() {
        let bx = [(-2.0, 2.0)];
        for method in [Method::Bernstein, Method::Sdsos] {
            let cert = certify_box(&double_well(), &rb(&bx), &settings(method, false));
            let cert = cert.unwrap_or_else(|e| panic!("{method:?}: {e}"));
            let report = check::check(&double_well(), &rb(&bx), &cert, false).unwrap();
            assert_eq!(
                (report.margin, report.residual_bound),
                (0.0, 0.0),
                "{method:?}"
            );
        }
        let strict = certify_box(&double_well(), &rb(&bx), &settings(Method::Bernstein, true));
        assert!(
            matches!(strict, Err(Inconclusive::Violated { value, .. }) if value == 0.0),
            "{strict:?}"
        );
        // Handelman cannot represent a polynomial with interior zeros.
        assert!(
            certify_box(
                &double_well(),
                &rb(&bx),
                &settings(Method::Handelman, false)
            )
            .is_err()
        );
    }

    #[test]
    fn am_gm_is_certified_by_sdsos_on_a_square_box() {
        let bx = [(0.0, 4.0), (0.0, 4.0)];
        let cert = certify_box(&am_gm(), &rb(&bx), &settings(Method::Sdsos, false)).unwrap();
        let report = check::check(&am_gm(), &rb(&bx), &cert, false).unwrap();
        assert!(
            report.margin >= 0.0 && report.residual_bound == 0.0,
            "{report:?}"
        );
        // Bernstein cannot: the zero set x = y crosses every diagonal patch.
        let bernstein = CertifySettings {
            max_patches: 64,
            ..settings(Method::Bernstein, false)
        };
        assert!(certify_box(&am_gm(), &rb(&bx), &bernstein).is_err());
    }

    #[cfg(feature = "sdp")]
    #[test]
    fn am_gm_on_a_non_square_box_needs_full_sos() {
        // (x − y)²/4 with x = 1 + v1, y = 1.5 + 1.5 v2 is a rank-one square of three monomials.
        let bx = [(0.0, 2.0), (0.0, 3.0)];
        let cert = certify_box(&am_gm(), &rb(&bx), &settings(Method::Sos, false)).unwrap();
        let report = check::check(&am_gm(), &rb(&bx), &cert, false).unwrap();
        assert!(report.exact && report.margin == 0.0, "{report:?}");
        assert!(certify_box(&am_gm(), &rb(&bx), &settings(Method::Sdsos, false)).is_err());
        let double_well = certify_box(
            &double_well(),
            &rb(&[(-2.0, 2.0)]),
            &settings(Method::Sos, false),
        );
        assert!(double_well.is_ok(), "{double_well:?}");
    }

    #[test]
    fn am_gm_away_from_the_diagonal_is_certified_strictly() {
        let bx = [(2.0, 3.0), (0.0, 1.0)];
        for method in all_methods() {
            let cert = certify_box(&am_gm(), &rb(&bx), &settings(method, true));
            assert!(cert.is_ok(), "{method:?}: {cert:?}");
        }
    }

    #[test]
    fn negative_polynomial_is_not_certified() {
        let bx = [(0.0, 1.0)];
        for method in all_methods() {
            for strict in [false, true] {
                let out = certify_box(&negative_cap(), &rb(&bx), &settings(method, strict));
                assert!(out.is_err(), "{method:?}: {out:?}");
            }
        }
        let out = certify_box(
            &negative_cap(),
            &rb(&bx),
            &settings(Method::Bernstein, false),
        );
        assert!(matches!(out, Err(Inconclusive::Violated { .. })), "{out:?}");
    }

    #[test]
    fn invalid_inputs_are_reported() {
        let s = CertifySettings::default();
        let p = double_well();
        assert!(matches!(
            certify_box(&p, &rb(&[(1.0, 0.0)]), &s),
            Err(Inconclusive::InvalidBox { .. })
        ));
        assert!(matches!(
            certify_box(&p, &rb(&[]), &s),
            Err(Inconclusive::DimensionMismatch { .. })
        ));
        let big = CertifySettings {
            method: Method::Handelman,
            degree: 30,
            max_vars: 100,
            ..s
        };
        assert!(matches!(
            certify_box(&p, &rb(&[(0.0, 1.0)]), &big),
            Err(Inconclusive::TooLarge { .. })
        ));
    }

    #[test]
    fn certificates_serialize_to_json() {
        let cert = certify_box(
            &positive_quadratic(),
            &rb(&[(0.0, 1.0), (0.0, 1.0)]),
            &settings(Method::Sdsos, true),
        )
        .unwrap();
        let json = serde_json::to_string(&cert).unwrap();
        assert!(
            json.contains(r#""method":"gram""#) && json.contains(r#""cone":"sdsos""#),
            "{json}"
        );
    }
}
