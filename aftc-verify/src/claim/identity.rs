//! Identities: whether `lhs = rhs` holds on a problem's whole domain.
//!
//! [`decide`] is the one entry point (a theorem's identity steps and the joins of its chain
//! call it). This implementation is the claim pipeline run twice: the identity is
//! certified when both margins, `rhs − lhs >= 0` and `lhs − rhs >= 0`, are certified, and
//! falsified where either is falsified (the counterexample is a point where the sides
//! differ). A faster exact decision procedure can replace the inside; the contract stays:
//! `certified` only with a proof of both directions on the whole domain, `falsified` only
//! with a confirmed point where the sides differ.

use super::{Enough, Problem, Settings, Status, Verdict, run};
use aftc_core::expr::ast::Rel;

/// Decides `p.lhs = p.rhs` on `p.domain` (the problem's own relation is ignored). The
/// verdict's counterexample, if any, has the margin of the direction that failed
/// (`rhs − lhs` for `lhs <= rhs`, `lhs − rhs` for `lhs >= rhs`); its proofs are those of
/// both directions, `<=` first.
pub fn decide(p: &mut Problem, s: &Settings) -> Verdict {
    let mut le = oriented(p, Rel::Le);
    let first = run(&mut le, s, Enough::Sampled);
    if first.status == Status::Falsified {
        return first;
    }
    let mut ge = oriented(p, Rel::Ge);
    let second = run(&mut ge, s, Enough::Sampled);
    both(first, second)
}

/// `p` with relation `rel`, in every variant it carries.
fn oriented(p: &Problem, rel: Rel) -> Problem {
    let mut q = p.clone();
    set_rel(&mut q, rel);
    q
}

fn set_rel(p: &mut Problem, rel: Rel) {
    p.rel = rel;
    for v in [p.linked.as_deref_mut(), p.generalized.as_deref_mut()]
        .into_iter()
        .flatten()
    {
        set_rel(v, rel);
    }
}

/// The verdict of the identity from those of its two directions: the weaker status of
/// the two (a falsified direction is the verdict), with both directions' evidence.
fn both(le: Verdict, ge: Verdict) -> Verdict {
    let rank = |s: Status| match s {
        Status::Falsified => 0,
        Status::Inconclusive => 1,
        Status::Sampled => 2,
        Status::CertifiedExcept => 3,
        Status::Certified => 4,
    };
    if ge.status == Status::Falsified {
        return ge;
    }
    let status = if rank(ge.status) < rank(le.status) {
        ge.status
    } else {
        le.status
    };
    let mut v = Verdict::new(status);
    v.proofs = [le.proofs, ge.proofs].concat();
    v.uncovered = [le.uncovered, ge.uncovered].concat();
    v.certificates = [le.certificates, ge.certificates].concat();
    v.samples = le.samples.or(ge.samples);
    v.reason = match (le.reason, ge.reason) {
        (Some(a), Some(b)) => Some(format!("lhs <= rhs: {a}; lhs >= rhs: {b}")),
        (Some(a), None) => Some(format!("lhs <= rhs: {a}")),
        (None, Some(b)) => Some(format!("lhs >= rhs: {b}")),
        (None, None) => None,
    };
    v
}
