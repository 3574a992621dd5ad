//! `[[theorems]]`: a Lyapunov theorem and its proof, stated as data the verifier checks.
//!
//! A theorem names a Lyapunov function `V` as a sum of named terms, its conclusion along
//! the closed loop `dot(V) <= -C*V + D` (`C`, `D` formulas), the domain and assumptions it
//! rests on, and its proof as a calc chain: `dot(V) = E1`, `E1 <= E2` (by claims used at
//! points of the theorem's domain, or as an inline lemma), …, `<= -C*V + D`. Each step is
//! a claim over the theorem's domain; [`Theorem::base`] is that claim with the conclusion
//! as its sides, which every step copies with its own sides.

use super::{Bound, Claim, Expect};
use crate::expr::{Id, Sym};
use core::ops::Range;

/// The relation of a proof step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepRel {
    /// An identity: `lhs = rhs` on the theorem's domain.
    Eq,
    /// `lhs <= rhs`.
    Le,
    /// `lhs < rhs`.
    Lt,
}

impl StepRel {
    /// `=`, `<=` or `<`.
    #[must_use]
    pub fn symbol(self) -> &'static str {
        match self {
            StepRel::Eq => "=",
            StepRel::Le => "<=",
            StepRel::Lt => "<",
        }
    }
}

/// A `[[claims]]` entry a step uses, at a point of the theorem's domain.
#[derive(Clone, Debug)]
pub struct LemmaUse {
    /// The claim's index in [`super::Spec::claims`].
    pub claim: usize,
    /// Each variable of the claim's domain, as a formula over the theorem's (those not
    /// given in `at` are the theorem's names of the same spelling).
    pub at: Vec<(Sym, Id)>,
    /// `at` as written (`s = s_l, lam = lam_l1`).
    pub text: String,
    /// Its byte range.
    pub span: Range<usize>,
}

/// One step of the chain: `lhs rel rhs`.
#[derive(Clone, Debug)]
pub struct Step {
    /// A label (`(53)`), if given.
    pub eq: Option<String>,
    /// The left side when written; otherwise it is the previous step's right side (the
    /// first step's: `dot(V)`).
    pub lhs: Option<(Id, String)>,
    /// The relation.
    pub rel: StepRel,
    /// The right side, and its text.
    pub rhs: (Id, String),
    /// The claims the step uses; none: the step is an inline lemma (or an identity),
    /// proven as stated.
    pub by: Vec<LemmaUse>,
    /// The definitions the step's sides name (see [`Claim::mentions`]).
    pub mentions: Vec<Sym>,
    /// A note (what the paper says there).
    pub note: String,
    /// Its byte range.
    pub span: Range<usize>,
}

/// A bound on a signal that a bounded `V` implies: `level <= V` on the theorem's domain,
/// where `level` grows with `|signal − center|`; a level `V̄` then confines the signal to
/// where `level <= V̄`.
#[derive(Clone, Debug)]
pub struct SignalBound {
    /// The signal: a variable of the theorem's domain.
    pub signal: Sym,
    /// `level`, a formula of the signal (and of time).
    pub level: (Id, String),
    /// Where `level` is least (default 0).
    pub center: (Id, String),
    /// `(signal − center)·∂level/∂signal`, which must be `>= 0` on the domain.
    pub growth: Id,
    /// The constraint to compare with (default: the signal's `bound`, else its `domain`).
    pub constraint: Option<Bound>,
    /// A note.
    pub note: String,
    /// Its byte range.
    pub span: Range<usize>,
}

/// A theorem of the stability proof, from the spec's `[[theorems]]`.
#[derive(Clone, Debug)]
pub struct Theorem {
    /// Its name.
    pub name: String,
    /// What its author expects: `holds` (a test fails unless it is certified), `fails`
    /// (unless a step is falsified), `unknown`.
    pub expect: Expect,
    /// The terms of `V`: name, formula, and the formula as written.
    pub terms: Vec<(String, Id, String)>,
    /// The symbols the theorem's formulas name `V`, `C` and `D` by.
    pub v: Sym,
    /// See [`Theorem::v`].
    pub c: Sym,
    /// See [`Theorem::v`].
    pub d: Sym,
    /// The conclusion `dot(V) <= -C*V + D` as a claim over the theorem's domain, with
    /// its assumptions, `let`s (`V`, `C`, `D` among them), `with` and mode.
    pub base: Claim,
    /// The proof.
    pub steps: Vec<Step>,
    /// Values of the theorem's own variables in the spec's scenario (formulas of the
    /// parameters), for the consequence and for checking the assumptions along a run.
    pub values: Vec<(Sym, Id, String)>,
    /// The bounds on signals that follow from a bounded `V`.
    pub bounds: Vec<SignalBound>,
    /// A note.
    pub note: String,
    /// Its byte range.
    pub span: Range<usize>,
}
