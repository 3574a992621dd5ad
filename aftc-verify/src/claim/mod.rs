//! The claim pipeline: a `[[claims]]` entry of a spec, for one set of parameter values,
//! becomes a [`Problem`] (inlined expressions over the claim's own variables and a
//! [`Domain`], every number exact: `0.1` is 1/10); [`run`], within the claim's
//! [`Budget`], then
//!
//! 1. **falsifies**: low-discrepancy, random and near-open-end samples (at every scale down
//!    to the smallest normal distance) with a local search ([`crate::sample`]); a point where
//!    the claim fails, confirmed with certain sign (exact rational or interval arithmetic),
//!    makes it [`Status::Falsified`]. So does a point where a side is undefined: each
//!    condition of [`defined::obligations`] is sampled too (an exact zero of a denominator,
//!    a sign change of one between two points, a root's argument below zero);
//! 2. **shows the claim defined**: every obligation is proven on the domain (a claim is only
//!    certified where both sides exist, and the algebra below cancels factors only then);
//! 3. **certifies**: the margin (`rhs − lhs` for `<=`) is brought to exact rational form over
//!    its atoms ([`frac`]); terms, or the numerator over a common denominator, are proven
//!    nonnegative by exact sign analysis ([`sign`]), quadratic forms with PSD minors
//!    ([`quad`]), polynomial certificates on the exact box ([`crate::sos::certify_box`]:
//!    Bernstein, Handelman (LP), SDSOS (SOCP), SOS (SDP, feature `sdp`), each accepted only
//!    after the independent exact [`crate::check::check`]), or interval branch-and-bound
//!    ([`crate::interval::prove_nonneg`]) for what is not polynomial. A point where a prover
//!    meets a violation goes back to the falsifier.
//!
//! A claim is [`Status::Certified`] only when every piece of its margin is proven on the
//! whole stated domain. Open ends are part of that: sign analysis uses them exactly,
//! polynomial certificates of `>=` claims hold on the closed box, hence on the open one, and
//! the interval search runs on the closed box, closing in on an excluded end with a
//! geometric sequence of boxes. What it cannot close — a strip of relative width at most
//! [`Settings::open_strip`] at an excluded end — makes the claim
//! [`Status::CertifiedExcept`], with the strips in [`Verdict::uncovered`]; an
//! `expect = "holds"` claim accepts that only with `enough = "certified-except"`.
//!
//! Otherwise it is [`Status::Sampled`] (where the claim says sampling is enough) or
//! [`Status::Inconclusive`] with the reason (a budget that ran out says which step).

mod certify;
pub mod defined;
pub mod derive;
pub mod domain;
pub mod exact;
mod facts;
pub mod falsify;
pub mod frac;
pub mod generalize;
pub mod identity;
pub mod inline;
pub mod products;
pub mod quad;
pub mod rewrite;
pub mod sign;
pub mod tape;

pub use domain::{Coord, Domain, DomainError};

use crate::budget::{self, Budget};
use crate::interval::BnbSettings;
use crate::sample::SampleSettings;
use crate::sos::{Certificate, Method};
use aftc_core::expr::ast::Rel;
use aftc_core::expr::{Graph, Id, Sym};
use aftc_core::sim::Interrupt;
use aftc_core::spec::{Claim, Enough, Spec};
use inline::{free_symbols, substitute};
use serde::Serialize;
use std::collections::HashMap;

/// A claim instance ready for the verifier.
#[derive(Clone, Debug)]
pub struct Problem {
    /// A copy of the spec's graph, with the inlined expressions added.
    pub graph: Graph,
    /// The left side, inlined, over the domain's variables.
    pub lhs: Id,
    /// The right side, inlined.
    pub rhs: Id,
    /// The comparison.
    pub rel: Rel,
    /// The definitions the claim reaches ([`defined::reached`]: `let`s, signals and what
    /// their formulas name as written), inlined: each must be defined wherever the claim
    /// is, even where the sides no longer hold it.
    pub mentioned: Vec<Id>,
    /// The domain.
    pub domain: Domain,
    /// The claim's sides as written (in `graph`), and the parameter values, for evaluation.
    original: (Id, Id),
    params: Vec<(Sym, f64)>,
    /// The domain variables written in the others: variable, value, `var = value (why)`.
    eliminated: Vec<(Sym, Id, String)>,
    /// The problem with the links between its domain variables, where there are some
    /// (see [`Problem::new`]).
    pub linked: Option<Box<Problem>>,
    /// `w_k = X` for each `|X|` argument made a free variable (see [`generalize`]).
    pub replaced: Vec<String>,
    /// The claim's generalization, where its `|X|` have arguments to replace; proving it
    /// proves the claim.
    pub generalized: Option<Box<Problem>>,
}

/// Which problem of a claim [`Problem::build`] makes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Variant {
    /// The domain variables independent.
    Independent,
    /// The links between them (see [`Problem::new`]).
    Linked,
    /// Independent, each `|X|` argument a free variable.
    Generalized,
}

/// An assumption `lhs rel rhs` with its text.
type Assumption = (Id, Rel, Id, String);

/// The derived domain of `claim`: its variables but the eliminated ones, with derived ends,
/// and its assumptions with the eliminated variables' ranges added (`l_min < l_d + Φ_l
/// s_l < l_max`).
fn derived_domain(
    g: &mut Graph,
    claim: &Claim,
    model: &derive::Model,
    elims: &[derive::Elimination],
) -> (Vec<domain::RawVar>, Vec<Assumption>) {
    let mut raw = Vec::new();
    let mut assume = Vec::new();
    for (s, b) in &claim.domain {
        let (lo, hi) = (model.derive(g, b.lo), model.derive(g, b.hi));
        let name = g.name(*s).to_string();
        let Some(e) = elims.iter().find(|e| e.var == *s) else {
            raw.push((*s, name, lo, hi, b.lo_open, b.hi_open));
            continue;
        };
        let rel = |open: bool| if open { Rel::Lt } else { Rel::Le };
        let text = |g: &Graph, end: Id, r: Rel, flip: bool| {
            let (a, c) = (g.print(end), format!("{name} = {}", g.print(e.value)));
            let (a, c) = if flip { (c, a) } else { (a, c) };
            format!("{a} {} {c}", r.symbol())
        };
        if domain::infinite_end(g, lo).is_none() {
            let t = text(g, lo, rel(b.lo_open), false);
            assume.push((lo, rel(b.lo_open), e.value, t));
        }
        if domain::infinite_end(g, hi).is_none() {
            let t = text(g, hi, rel(b.hi_open), true);
            assume.push((e.value, rel(b.hi_open), hi, t));
        }
    }
    for &(l, r, h) in &claim.assume {
        let text = format!("{} {} {}", g.print(l), r.symbol(), g.print(h));
        let (l, h) = (model.derive(g, l), model.derive(g, h));
        assume.push((l, r, h, text));
    }
    (raw, assume)
}

/// An error naming the symbols of `roots` that are not among `vars`.
fn missing_variables(g: &Graph, roots: &[Id], vars: &[Sym]) -> Result<(), String> {
    let free = free_symbols(g, roots);
    let missing: Vec<Sym> = free.iter().copied().filter(|s| !vars.contains(s)).collect();
    if missing.is_empty() {
        return Ok(());
    }
    // A domain variable the claim does not read, close to a missing name, is likely a
    // misspelling of it.
    let unread = || {
        vars.iter()
            .filter(|v| !free.contains(v))
            .map(|&v| g.name(v))
    };
    let named: Vec<String> = missing
        .iter()
        .map(|&s| {
            let hint = aftc_core::spec::suggest(g.name(s), unread());
            let hint = hint.replace(
                "did you mean",
                "the domain has a variable the claim does not read:",
            );
            format!("`{}`{hint}", g.name(s))
        })
        .collect();
    let one = missing.len() == 1;
    Err(format!(
        "the claim, derived, depends on {}, which {} not a variable of its domain: give {} a range in `domain` (or a value through `with`)",
        named.join(", "),
        if one { "is" } else { "are" },
        if one { "it" } else { "each" },
    ))
}

/// The parameters of `spec` that `claim` depends on once derived (through the signals,
/// rates, lets and `with` it reaches), the domain's own variables excepted.
pub fn used_parameters(spec: &Spec, claim: &Claim) -> Vec<Sym> {
    let mut g = spec.graph.clone();
    let dom: Vec<Sym> = claim.domain.iter().map(|(s, _)| *s).collect();
    let mut model = derive::Model::new(&mut g, spec, claim, &dom, &HashMap::new());
    let is_param = |s: Sym| spec.params.iter().any(|p| p.sym == s);
    // An error here is reported when the instance is built.
    let _ = model.eliminate(&mut g, &dom, &is_param);
    let mut roots = vec![claim.lhs, claim.rhs];
    roots.extend(claim.domain.iter().flat_map(|(_, b)| [b.lo, b.hi]));
    roots.extend(claim.assume.iter().flat_map(|&(l, _, r)| [l, r]));
    let derived: Vec<Id> = roots.into_iter().map(|e| model.derive(&mut g, e)).collect();
    free_symbols(&g, &derived)
        .into_iter()
        .filter(|s| !dom.contains(s) && spec.params.iter().any(|p| p.sym == *s))
        .collect()
}

impl Problem {
    /// The claim `claim` of `spec` for follower `follower` (index into `spec.followers`),
    /// whose parameter values are `values` (one per `spec.params`). Parameters enter as
    /// their exact values (the formulas of `[params]`: `0.2` is 1/5, `pi/2` stays π/2);
    /// a parameter that is a variable of the claim's domain ranges over it instead.
    ///
    /// Where the spec defines a domain variable from others (`s_l` from `l` and `t`), the
    /// problem keeps them independent (a proof then covers more than the reachable
    /// points, which is sound) and holds in [`Problem::linked`] the problem with the link
    /// (`l = l_d + Φ_l s_l`), where the falsifier looks (a counterexample must be a point
    /// the closed loop can reach).
    ///
    /// # Errors
    /// When the claim uses a symbol that is neither a domain variable nor a parameter, or
    /// its domain is empty or cyclic, or a link is not affine in any variable.
    pub fn new(
        spec: &Spec,
        claim: &Claim,
        follower: usize,
        values: &[f64],
    ) -> Result<Problem, String> {
        let instance = (follower, values);
        let mut p = Problem::build(spec, claim, instance, Variant::Independent)?;
        let linked = Problem::build(spec, claim, instance, Variant::Linked)?;
        if !linked.eliminated.is_empty() {
            p.linked = Some(Box::new(linked));
        }
        let general = Problem::build(spec, claim, instance, Variant::Generalized)?;
        if !general.replaced.is_empty() {
            p.generalized = Some(Box::new(general));
        }
        Ok(p)
    }

    /// The problem of `variant`.
    fn build(
        spec: &Spec,
        claim: &Claim,
        (follower, values): (usize, &[f64]),
        variant: Variant,
    ) -> Result<Problem, String> {
        let mut g = spec.graph.clone();
        let dom: Vec<Sym> = claim.domain.iter().map(|(s, _)| *s).collect();
        let exact_params = exact_parameters(&mut g, spec, claim, follower)?;
        let params: Vec<(Sym, f64)> = spec
            .params
            .iter()
            .zip(values)
            .filter(|(p, _)| !dom.contains(&p.sym))
            .map(|(p, &v)| (p.sym, v))
            .collect();
        let mut model = derive::Model::new(&mut g, spec, claim, &dom, &exact_params);
        if let Some(s) = model.with_cycle(&g) {
            return Err(format!(
                "`with` does not end: the value of `{}` leads back to it (through `with` and the spec's definitions)",
                g.name(s)
            ));
        }
        let is_param = |s: Sym| spec.params.iter().any(|p| p.sym == s);
        let elims = match variant {
            Variant::Linked => model.eliminate(&mut g, &dom, &is_param)?,
            _ => Vec::new(),
        };
        let fresh = match variant {
            Variant::Generalized => generalize::generalize(&mut g, [claim.lhs, claim.rhs], &dom),
            _ => None,
        };
        let sides = fresh.as_ref().map_or([claim.lhs, claim.rhs], |f| f.sides);
        let (lhs, rhs) = (
            model.derive(&mut g, sides[0]),
            model.derive(&mut g, sides[1]),
        );
        let mentioned: Vec<Id> = defined::reached(spec, claim)
            .into_iter()
            .map(|s| {
                let v = g.var_sym(s);
                model.derive(&mut g, v)
            })
            .collect();
        let (mut raw, assume) = derived_domain(&mut g, claim, &model, &elims);
        raw.extend(fresh.iter().flat_map(|f| f.vars.iter().cloned()));
        let kept: Vec<Sym> = raw.iter().map(|r| r.0).collect();
        missing_variables(&g, &[&[lhs, rhs], &mentioned[..]].concat(), &kept)?;
        let eliminated = elims
            .iter()
            .map(|e| {
                let (v, by) = (g.name(e.var), g.name(e.by));
                let text = format!("{v} = {} (`{by}` is defined from `{v}`)", g.print(e.value));
                (e.var, e.value, text)
            })
            .collect();
        let domain = Domain::new(&mut g, raw, &assume).map_err(|e| e.to_string())?;
        Ok(Problem {
            graph: g,
            lhs,
            rhs,
            rel: claim.rel,
            mentioned,
            domain,
            original: (lhs, rhs),
            params,
            eliminated,
            linked: None,
            replaced: fresh.map_or_else(Vec::new, |f| f.replaced),
            generalized: None,
        })
    }

    /// The conditions under which the claim is defined: those of its sides and of every
    /// definition it names ([`Problem::mentioned`]).
    pub fn obligations(&mut self) -> Vec<defined::Obligation> {
        let roots = [&[self.lhs, self.rhs], &self.mentioned[..]].concat();
        defined::obligations(&mut self.graph, &roots)
    }

    /// [`Problem::lift`] for an exact point (one expression per variable): an eliminated
    /// variable is given by its formula in the others.
    fn lift_exact(&self, linked: &Problem, x: &[String]) -> Vec<String> {
        let from = linked.domain.syms();
        let at = |s: Sym| from.iter().position(|&d| d == s).map(|i| x[i].clone());
        let formula = |s: Sym| {
            let e = linked.eliminated.iter().find(|e| e.0 == s);
            e.map_or_else(String::new, |e| linked.graph.print(e.1))
        };
        let syms = self.domain.syms();
        syms.iter()
            .map(|&s| at(s).unwrap_or_else(|| formula(s)))
            .collect()
    }

    /// The links of [`Problem::linked`], as `var = value (why)`.
    pub fn links(&self) -> Vec<String> {
        let l = self.linked.as_deref();
        l.map_or_else(Vec::new, |l| {
            l.eliminated.iter().map(|e| e.2.clone()).collect()
        })
    }

    /// The point of this problem's domain (its order) for the point `x` of the linked
    /// problem's: the eliminated variables take their values there.
    pub fn lift(&self, linked: &Problem, x: &[f64]) -> Vec<f64> {
        let from = linked.domain.syms();
        let env = |s: Sym| from.iter().position(|&d| d == s).map(|i| x[i]);
        self.domain
            .syms()
            .iter()
            .map(|&s| match env(s) {
                Some(v) => v,
                None => linked
                    .eliminated
                    .iter()
                    .find(|e| e.0 == s)
                    .map_or(f64::NAN, |e| linked.graph.eval(e.1, &env)),
            })
            .collect()
    }

    /// `lhs rel rhs` as derived (the sides the verifier works on).
    pub fn derived_text(&self) -> String {
        let (l, r) = (self.graph.print(self.lhs), self.graph.print(self.rhs));
        format!("{l} {} {r}", self.rel.symbol())
    }

    /// Whether the claim is strict (`<` or `>`).
    pub fn strict(&self) -> bool {
        matches!(self.rel, Rel::Lt | Rel::Gt)
    }

    /// The margin from the sides' values: `rhs − lhs` for `<`/`<=`, `lhs − rhs` for `>`/`>=`,
    /// `−|rhs − lhs|` for `=`.
    pub fn oriented(&self, lhs: f64, rhs: f64) -> f64 {
        match self.rel {
            Rel::Le | Rel::Lt => rhs - lhs,
            Rel::Ge | Rel::Gt => lhs - rhs,
            Rel::Eq => -(rhs - lhs).abs(),
        }
    }

    /// The margin as an expression.
    pub fn margin_expr(&mut self) -> Id {
        match self.rel {
            Rel::Le | Rel::Lt => self.graph.sub(self.rhs, self.lhs),
            Rel::Ge | Rel::Gt => self.graph.sub(self.lhs, self.rhs),
            Rel::Eq => {
                let d = self.graph.sub(self.rhs, self.lhs);
                let a = self.graph.builtin(aftc_core::expr::Builtin::Abs, &[d]);
                self.graph.neg(a)
            }
        }
    }

    /// Sets the relation of the problem and of its linked and generalized variants.
    fn set_rel(&mut self, rel: Rel) {
        self.rel = rel;
        for q in [&mut self.linked, &mut self.generalized]
            .into_iter()
            .flatten()
        {
            q.set_rel(rel);
        }
    }

    /// Both sides of the claim as written, evaluated by [`Graph::eval`] at the point `x`
    /// (domain order) with the instance's parameter values.
    pub fn eval_sides(&self, x: &[f64]) -> (f64, f64) {
        let syms = self.domain.syms();
        let env = |s: Sym| {
            syms.iter()
                .position(|&d| d == s)
                .map(|i| x[i])
                .or_else(|| self.params.iter().find(|(p, _)| *p == s).map(|(_, v)| *v))
        };
        (
            self.graph.eval(self.original.0, &env),
            self.graph.eval(self.original.1, &env),
        )
    }
}

/// How hard the verifier tries.
#[derive(Clone, Debug, Serialize)]
pub struct Settings {
    /// The falsifier's settings.
    pub samples: SampleSettings,
    /// Whether to try exact sign analysis and quadratic forms before numerical certificates.
    pub structural: bool,
    /// The polynomial certificates to try, in order.
    pub methods: Vec<Method>,
    /// The lowest relaxation degree of Handelman and Gram certificates (0: the polynomial's
    /// degree; it is raised to that anyway).
    pub degree: u32,
    /// The most Bernstein patches.
    pub max_patches: usize,
    /// The most decision variables of a conic program.
    pub max_vars: usize,
    /// The interval search's settings (`strict` and `open` are set from the claim).
    pub bnb: BnbSettings,
    /// The width, relative to its side, of a strip at an excluded end that the interval
    /// search may leave uncovered (the claim is then `certified-except`).
    pub open_strip: f64,
    /// Each claim's time and memory (a claim's own `budget` overrides it).
    pub budget: Budget,
    /// Raised from outside (e.g. on SIGINT): a running claim ends `inconclusive` at its next
    /// check, naming the step; claims not yet started are not run.
    #[serde(skip)]
    pub interrupt: Interrupt,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            samples: SampleSettings {
                local_search_iters: 2000,
                local_starts: 8,
                ..SampleSettings::default()
            },
            structural: true,
            methods: vec![
                Method::Bernstein,
                Method::Handelman,
                Method::Sdsos,
                #[cfg(feature = "sdp")]
                Method::Sos,
            ],
            degree: 0,
            max_patches: 1024,
            max_vars: 20_000,
            bnb: BnbSettings {
                max_boxes: 100_000,
                ..BnbSettings::default()
            },
            open_strip: 1e-9,
            budget: Budget::default(),
            interrupt: Interrupt::default(),
        }
    }
}

/// The verdict's strength.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Every piece of the margin has a proof on the whole stated domain (a checked
    /// certificate, exact algebra, or a finished interval search).
    Certified,
    /// Proven on the whole domain but thin strips at excluded ends
    /// ([`Verdict::uncovered`]).
    CertifiedExcept,
    /// No violation in the samples; nothing proven.
    Sampled,
    /// A confirmed point where the claim fails.
    Falsified,
    /// Neither: see the reason.
    Inconclusive,
}

impl Status {
    /// The lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Status::Certified => "certified",
            Status::CertifiedExcept => "certified-except",
            Status::Sampled => "sampled",
            Status::Falsified => "falsified",
            Status::Inconclusive => "inconclusive",
        }
    }
}

/// One proof of one piece of the margin.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Proof {
    /// The rest of the proof is in the closed loop's own coordinates: the domain variables
    /// the spec defines from others written in them ([`Problem::linked`]).
    Linked {
        /// The links, `var = value (why)`.
        links: Vec<String>,
    },
    /// The rest of the proof, up to the next case, is of the claim where a domain variable
    /// is on one side of 0 (the cases together cover its interval).
    Case {
        /// `x < 0`, `x = 0` or `x > 0`.
        side: String,
    },
    /// The rest of the proof is of the margin with each `|X|` argument `X` a free real
    /// variable ([`generalize`]), which implies the claim.
    Generalized {
        /// `w_k = X` for each replacement.
        replaced: Vec<String>,
    },
    /// Exact sign analysis.
    Sign {
        /// The piece (`terms`, or a component's numerator).
        piece: String,
        /// The facts used.
        facts: Vec<String>,
    },
    /// A nonnegative combination of products of facts, found by an LP and checked exactly.
    FactProducts {
        /// The products used.
        products: usize,
        /// The facts they use.
        facts: Vec<String>,
    },
    /// `yᵀQy` with every principal minor of `Q` proven `>= 0`.
    QuadraticForm {
        /// The variables of `y`.
        y: Vec<String>,
        /// The number of principal minors.
        minors: usize,
        /// The facts used by the minors' proofs.
        facts: Vec<String>,
    },
    /// A polynomial certificate accepted by the a-posteriori check.
    Certificate {
        /// `bernstein`, `handelman`, `sdsos` or `sos`.
        method: String,
        /// The number of f64 values in it.
        size: usize,
        /// The pieces checked.
        pieces: usize,
        /// The polynomial's degree and number of variables.
        degree: u32,
        /// The polynomial's number of variables.
        n_vars: usize,
        /// A proven lower bound of the polynomial on the box.
        margin: f64,
        /// The bound on the identity's residual.
        residual_bound: f64,
        /// The smallest proven Gram eigenvalue bound, for SOS-type certificates.
        min_eigenvalue: Option<f64>,
        /// Whether the identity held exactly in f64.
        exact: bool,
    },
    /// A finished interval branch-and-bound.
    BranchAndBound {
        /// Boxes evaluated.
        boxes: usize,
        /// The smallest enclosure lower end of a discharged box.
        min_lower: f64,
    },
    /// The claim is defined on the domain: every denominator nonzero, every root's and
    /// logarithm's argument in range.
    Defined {
        /// The conditions proven.
        conditions: Vec<String>,
    },
}

impl Proof {
    /// The method's short name.
    pub fn method(&self) -> String {
        match self {
            Proof::Linked { .. } => "on the links".into(),
            Proof::Case { .. } => "by cases".into(),
            Proof::Generalized { .. } => "generalized".into(),
            Proof::Sign { .. } => "sign analysis".into(),
            Proof::FactProducts { .. } => "fact products (LP)".into(),
            Proof::QuadraticForm { .. } => "quadratic form".into(),
            Proof::Certificate { method, .. } => method.clone(),
            Proof::BranchAndBound { .. } => "interval b&b".into(),
            Proof::Defined { .. } => "definedness".into(),
        }
    }
}

/// A confirmed point where the claim fails.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Counterexample {
    /// The point, one value per domain variable (in [`Problem::domain`] order).
    pub point: Vec<f64>,
    /// The left side there (NaN where it is undefined).
    pub lhs: f64,
    /// The right side there.
    pub rhs: f64,
    /// The margin (`rhs − lhs` for `<=`): negative (or zero for a strict claim); NaN where
    /// the claim is undefined.
    pub margin: f64,
    /// Why the claim is undefined at (or next to) the point, when that is how it fails.
    pub undefined: Option<String>,
    /// The point exactly, when it is not an f64 point (a domain corner such as
    /// `1 + 1e-17` or `pi`): one expression per domain variable; `point` then rounds it.
    pub exact: Option<Vec<String>>,
}

/// What the samples showed when they found no violation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SampleSummary {
    /// Evaluations.
    pub n: usize,
    /// Evaluations outside the assumptions.
    pub infeasible: usize,
    /// Evaluations not finite in f64 (overflow or `0/0` at extreme points), excluded.
    pub nonfinite: usize,
    /// The first such point.
    pub nonfinite_point: Option<Vec<f64>>,
    /// The point of the smallest margin.
    pub worst_point: Vec<f64>,
    /// That margin.
    pub worst_margin: f64,
}

/// The verifier's verdict on a claim instance.
#[derive(Clone, Debug, Serialize)]
pub struct Verdict {
    /// The status.
    pub status: Status,
    /// The proofs of the margin's pieces (certified claims).
    pub proofs: Vec<Proof>,
    /// The counterexample (falsified claims).
    pub counterexample: Option<Counterexample>,
    /// The sampling evidence (when no counterexample was found).
    pub samples: Option<SampleSummary>,
    /// The strips of the domain at excluded ends that the proof does not cover
    /// (`certified-except` claims), e.g. `s ∈ (0.9999999999, 1)`.
    pub uncovered: Vec<String>,
    /// Why the claim is not certified (inconclusive or sampled claims).
    pub reason: Option<String>,
    /// The polynomial certificates, for re-checking.
    #[serde(skip)]
    pub certificates: Vec<Certificate>,
}

impl Verdict {
    fn new(status: Status) -> Self {
        Verdict {
            status,
            proofs: Vec::new(),
            counterexample: None,
            samples: None,
            uncovered: Vec::new(),
            reason: None,
            certificates: Vec::new(),
        }
    }

    /// The methods used, joined (`sampling` when none).
    pub fn method(&self) -> String {
        let mut m: Vec<String> = Vec::new();
        for p in &self.proofs {
            if !m.contains(&p.method()) {
                m.push(p.method());
            }
        }
        if m.is_empty() {
            "sampling".into()
        } else {
            m.join(" + ")
        }
    }
}

/// Verifies the problem within `s.budget`: falsifier first, then definedness, then
/// certificates; `enough` decides whether a clean sample is [`Status::Sampled`] (rather
/// than [`Status::Inconclusive`]) when no certificate is found.
pub fn run(p: &mut Problem, s: &Settings, enough: Enough) -> Verdict {
    let (mut v, exhausted) =
        budget::scope_until(s.budget, &s.interrupt, || run_within(p, s, enough));
    // A step refused by the budget may have left partial results: only a confirmed
    // counterexample stands then.
    if let Some(e) = exhausted.filter(|_| v.status != Status::Falsified) {
        v = inconclusive(match e.interrupted {
            true => e.to_string(),
            false => format!("over budget: {e}"),
        });
    }
    v
}

fn run_within(p: &mut Problem, s: &Settings, enough: Enough) -> Verdict {
    if p.rel == Rel::Eq {
        return identity(p, s, enough);
    }
    let summary = match falsify_pass(p, s) {
        Ok(summary) => summary,
        Err(v) => return *v,
    };
    let links = p.links();
    let on_links = match p.linked.take() {
        Some(mut linked) => {
            // Half the time: the independent relaxation, tried next, must keep the rest.
            let share = crate::budget::share(LINKED_SHARE);
            let (out, _) =
                crate::budget::scope(share, || certify_linked(p, &links, &mut linked, s));
            p.linked = Some(linked);
            Some(out)
        }
        None => None,
    };
    let failed_on_links = match on_links {
        Some(Ok(c)) => return certified(c, summary),
        Some(Err((Some(c), _))) => return falsified(c),
        Some(Err((None, why))) => Some(why),
        None => None,
    };
    let obligations = p.obligations();
    match certify::certify(p, s, &obligations) {
        Ok(c) => certified(c, summary),
        Err(mut f) => {
            if let Some(why) = failed_on_links {
                f.reason = format!(
                    "in the closed loop's coordinates ({}): {why}; with the linked variables independent: {}",
                    links.join("; "),
                    f.reason
                );
            }
            not_certified(p, f, summary, enough)
        }
    }
}

/// The share of a claim's time left that the proof on its links may take.
const LINKED_SHARE: f64 = 0.5;

/// The claim proven in the closed loop's own coordinates: on `linked`, `p` with its
/// `links` substituted (every point it covers is one the closed loop can reach, which is
/// what the claim is about). The error holds a counterexample a prover met there (in `p`'s
/// variables), if any, and why no proof was found.
fn certify_linked(
    p: &Problem,
    links: &[String],
    linked: &mut Problem,
    s: &Settings,
) -> Result<certify::Certified, (Option<Counterexample>, String)> {
    let obligations = linked.obligations();
    match certify::certify(linked, s, &obligations) {
        Ok(mut c) => {
            let links = links.to_vec();
            c.proofs.insert(0, Proof::Linked { links });
            Ok(c)
        }
        Err(f) => {
            let c = f.point.and_then(|x| {
                let mut c = falsify::confirmed(linked, x)?;
                lift_counterexample(p, linked, &mut c);
                Some(c)
            });
            Err((c, f.reason))
        }
    }
}

/// The verdict of a proof: certified, or certified but for strips at excluded ends.
fn certified(c: certify::Certified, summary: SampleSummary) -> Verdict {
    let status = if c.uncovered.is_empty() {
        Status::Certified
    } else {
        Status::CertifiedExcept
    };
    let mut v = Verdict::new(status);
    (v.proofs, v.uncovered, v.certificates) = (c.proofs, c.uncovered, c.certificates);
    v.samples = Some(summary);
    v
}

/// An identity `lhs = rhs`, verified as `lhs <= rhs` and then `lhs >= rhs` (within the
/// one budget of [`run`]): falsified where either half is, certified where both are, else
/// the weaker half's verdict, its reason saying which half.
fn identity(p: &mut Problem, s: &Settings, enough: Enough) -> Verdict {
    let mut halves: Vec<(Rel, Verdict)> = Vec::new();
    for rel in [Rel::Le, Rel::Ge] {
        p.set_rel(rel);
        let v = run_within(p, s, enough);
        let falsified = v.status == Status::Falsified;
        halves.push((rel, v));
        if falsified {
            break;
        }
    }
    p.set_rel(Rel::Eq);
    let rank = |st: Status| match st {
        Status::Certified => 0,
        Status::CertifiedExcept => 1,
        Status::Sampled => 2,
        Status::Inconclusive => 3,
        Status::Falsified => 4,
    };
    let weakest = (0..halves.len())
        .max_by_key(|&k| (rank(halves[k].1.status), k))
        .unwrap_or(0);
    let (rel, mut v) = halves.remove(weakest);
    for (_, other) in halves {
        if matches!(v.status, Status::Certified | Status::CertifiedExcept) {
            v.proofs.extend(other.proofs);
            v.certificates.extend(other.certificates);
            v.uncovered.extend(other.uncovered);
        }
    }
    v.reason = v
        .reason
        .map(|r| format!("the half `{}`: {r}", rel.symbol()));
    v
}

/// The verdict when no proof was found: a prover's point that re-checks falsifies the
/// claim; otherwise sampled or inconclusive, with the reasons.
fn not_certified(
    p: &Problem,
    f: certify::NotCertified,
    summary: SampleSummary,
    enough: Enough,
) -> Verdict {
    if let Some(c) = f.point.and_then(|x| confirmed_point(p, x)) {
        return falsified(c);
    }
    if f.everywhere && p.domain.contains(&summary.worst_point) {
        let x = summary.worst_point;
        let (lhs, rhs) = p.eval_sides(&x);
        return falsified(Counterexample {
            point: x,
            lhs,
            rhs,
            margin: 0.0,
            undefined: None,
            exact: None,
        });
    }
    let feasible = summary.n > summary.infeasible + summary.nonfinite;
    let status = if enough == Enough::Sampled && feasible {
        Status::Sampled
    } else {
        Status::Inconclusive
    };
    let mut v = Verdict::new(status);
    v.reason = Some(if feasible {
        f.reason
    } else {
        format!(
            "no sample was usable (outside the assumptions or not finite); {}",
            f.reason
        )
    });
    v.samples = Some(summary);
    v
}

/// A point a prover met, confirmed as a counterexample. Where the problem has links, the
/// point's eliminated variables are recomputed from the others and it is confirmed on the
/// linked problem (a point the closed loop cannot reach breaks nothing), then lifted back.
fn confirmed_point(p: &Problem, x: Vec<f64>) -> Option<Counterexample> {
    let Some(linked) = p.linked.as_deref() else {
        return falsify::confirmed(p, x);
    };
    let syms = p.domain.syms();
    let y: Vec<f64> = (linked.domain.syms().iter())
        .map(|s| syms.iter().position(|d| d == s).map(|i| x[i]))
        .collect::<Option<_>>()?;
    let mut c = falsify::confirmed(linked, y)?;
    lift_counterexample(p, linked, &mut c);
    Some(c)
}

/// `c`, a counterexample of `p`'s linked problem, in `p`'s variables.
fn lift_counterexample(p: &Problem, linked: &Problem, c: &mut Counterexample) {
    c.exact = c.exact.take().map(|e| p.lift_exact(linked, &e));
    c.point = p.lift(linked, &c.point);
}

/// An inconclusive verdict with its reason (e.g. a claim that cannot be set up).
pub fn inconclusive(reason: String) -> Verdict {
    let mut v = Verdict::new(Status::Inconclusive);
    v.reason = Some(reason);
    v
}

/// The falsifier: exact corners, sampling, points where the claim is undefined, on the
/// linked problem where there is one (its points lifted to `p`'s domain). `Err` is the
/// verdict when it ends the run (a counterexample, or a domain it cannot sample).
fn falsify_pass(p: &mut Problem, s: &Settings) -> Result<SampleSummary, Box<Verdict>> {
    let Some(mut linked) = p.linked.take() else {
        return falsify_within(p, s);
    };
    let out = falsify_within(&mut linked, s);
    let lift = |x: &[f64]| p.lift(&linked, x);
    let out = match out {
        Ok(mut sum) => {
            sum.worst_point = lift(&sum.worst_point);
            sum.nonfinite_point = sum.nonfinite_point.as_deref().map(lift);
            Ok(sum)
        }
        Err(mut v) => {
            if let Some(c) = &mut v.counterexample {
                lift_counterexample(p, &linked, c);
            }
            Err(v)
        }
    };
    p.linked = Some(linked);
    out
}

/// [`falsify_pass`] on one problem.
fn falsify_within(p: &mut Problem, s: &Settings) -> Result<SampleSummary, Box<Verdict>> {
    if let Some(c) = falsify::exact_corner(p) {
        return Err(Box::new(falsified(c)));
    }
    let summary = match falsify::sample(p, &s.samples) {
        Err(e) => {
            let why = format!("cannot sample the domain: {e}");
            return Err(Box::new(inconclusive(why)));
        }
        Ok(falsify::Sampling::Counterexample(c)) => return Err(Box::new(falsified(c))),
        Ok(falsify::Sampling::Clean(c)) => SampleSummary {
            n: c.n,
            infeasible: c.infeasible,
            nonfinite: c.nonfinite.0,
            nonfinite_point: c.nonfinite.1,
            worst_point: c.worst,
            worst_margin: c.worst_margin,
        },
    };
    let obligations = p.obligations();
    if let Some(c) = falsify::undefined_point(p, &obligations, &s.samples) {
        return Err(Box::new(falsified(c)));
    }
    Ok(summary)
}

fn falsified(c: Counterexample) -> Verdict {
    let mut v = Verdict::new(Status::Falsified);
    v.counterexample = Some(c);
    v
}

/// The exact value of every parameter for follower `follower` (in the claim's mode, if
/// any, and with the claim's `with` values of parameters): the formulas of `[params]`,
/// each over the earlier ones. A parameter that is a domain variable has none: it stays
/// the variable, in the parameters defined from it too.
fn exact_parameters(
    g: &mut Graph,
    spec: &Spec,
    claim: &Claim,
    follower: usize,
) -> Result<HashMap<Sym, Id>, String> {
    let overrides: Vec<(usize, f64)> = match &claim.mode {
        Some(m) => spec
            .modes
            .iter()
            .find(|x| x.name == *m)
            .map(|x| x.overrides.clone())
            .ok_or_else(|| format!("no mode `{m}`"))?,
        None => Vec::new(),
    };
    let mut exact: HashMap<Sym, Id> = HashMap::new();
    for (i, p) in spec.params.iter().enumerate() {
        if claim.domain.iter().any(|(s, _)| *s == p.sym) {
            continue;
        }
        let with = claim.with.iter().find(|(s, _)| *s == p.sym);
        let e = match (with, overrides.iter().rev().find(|(j, _)| *j == i)) {
            (Some(&(_, w)), _) => substitute(g, w, &exact),
            (None, Some(&(_, v))) => g.num(v),
            (None, None) => substitute(g, p.values[follower], &exact),
        };
        exact.insert(p.sym, e);
    }
    Ok(exact)
}
