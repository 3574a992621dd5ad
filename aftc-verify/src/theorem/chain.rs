//! A theorem's proof as the list of claims that check it: every step, the joins between
//! steps, the chain's ends, and for a step that uses claims, the claims themselves at the
//! theorem's parameters, that the theorem's domain lies in theirs at the point of use, and
//! that what is left of the step once they are applied holds.

use crate::claim::domain::infinite_end;
use crate::claim::inline::free_symbols;
use aftc_core::expr::ast::Rel;
use aftc_core::expr::{Graph, Id, Node, Sym};
use aftc_core::spec::{Claim, LemmaUse, Spec, StepRel, Theorem};
use std::collections::HashMap;

/// What a check decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CheckKind {
    /// `lhs = rhs` (an identity step, a join, an end of the chain).
    Identity,
    /// `lhs <= rhs` (or `<`) as stated: an inline lemma, or what is left of a step once
    /// its claims are applied.
    Inequality,
    /// A claim a step uses, verified at the theorem's parameter values.
    Lemma,
    /// A condition of a used claim's domain at the point of use.
    Within,
}

/// One check of a theorem: a claim over the theorem's domain (or a used claim).
#[derive(Clone, Debug)]
pub struct Check {
    /// The step it belongs to (0-based); the chain's end is the last step's.
    pub step: usize,
    /// What it decides.
    pub kind: CheckKind,
    /// What it is, for the report (`join`, `(44) at s = s_l`, `rest`, …).
    pub label: String,
    /// The claim to verify (its sides in the graph of the spec [`build`] returns).
    pub claim: Claim,
}

/// The spec with the nodes the checks add (the used claims' sides at their points of use),
/// and the checks, step by step.
pub fn build(spec: &Spec, th: &Theorem) -> (Spec, Vec<Check>) {
    let mut spec = spec.clone();
    let mut out = Vec::new();
    let mut prev = (th.base.lhs, "dot(V)".to_string());
    for (k, step) in th.steps.iter().enumerate() {
        let at = |kind, label: &str, claim| Check {
            step: k,
            kind,
            label: label.to_string(),
            claim,
        };
        let base = Claim {
            mentions: step.mentions.clone(),
            ..th.base.clone()
        };
        if let Some(lhs) = step.lhs.as_ref().filter(|l| l.0 != prev.0) {
            let c = sides(&base, &prev, "=", lhs);
            out.push(at(
                CheckKind::Identity,
                if k == 0 { "start" } else { "join" },
                c,
            ));
        }
        let lhs = step.lhs.clone().unwrap_or(prev);
        let (rel, symbol) = match step.rel {
            StepRel::Lt => (Rel::Lt, "<"),
            StepRel::Le => (Rel::Le, "<="),
            StepRel::Eq => (Rel::Le, "="),
        };
        let c = Claim {
            rel,
            ..sides(&base, &lhs, symbol, &step.rhs)
        };
        if step.rel == StepRel::Eq {
            out.push(at(CheckKind::Identity, "identity", c));
        } else if step.by.is_empty() {
            out.push(at(CheckKind::Inequality, "inline", c));
        } else {
            let uses = lemma_checks(&mut spec, &base, step.by.as_slice());
            let total = spec.graph.add(lhs.0, uses.sum);
            let left = (total, format!("{} + (the used claims' margins)", lhs.1));
            let rest = Claim {
                rel,
                ..sides(&base, &left, symbol, &step.rhs)
            };
            out.extend(uses.checks.into_iter().map(|(kind, l, c)| at(kind, &l, c)));
            out.push(at(CheckKind::Inequality, "rest", rest));
        }
        prev = step.rhs.clone();
    }
    let end = (th.base.rhs, "-C*V + D".to_string());
    if prev.0 != end.0 {
        out.push(Check {
            step: th.steps.len() - 1,
            kind: CheckKind::Identity,
            label: "end".into(),
            claim: sides(&th.base, &prev, "=", &end),
        });
    }
    (spec, out)
}

/// `base` with the sides `lhs`, `rhs` (relation `<=`), written `lhs symbol rhs`.
fn sides(base: &Claim, lhs: &(Id, String), symbol: &str, rhs: &(Id, String)) -> Claim {
    Claim {
        lhs: lhs.0,
        rel: Rel::Le,
        rhs: rhs.0,
        text: format!("{} {symbol} {}", lhs.1, rhs.1),
        ..base.clone()
    }
}

/// The checks of a step's used claims, and the sum of their margins at the points of use.
struct Uses {
    checks: Vec<(CheckKind, String, Claim)>,
    sum: Id,
}

fn lemma_checks(spec: &mut Spec, base: &Claim, uses: &[LemmaUse]) -> Uses {
    let mut checks = Vec::new();
    let mut sum = spec.graph.int(0);
    let params: Vec<Sym> = spec.params.iter().map(|p| p.sym).collect();
    for u in uses {
        let c = spec.claims[u.claim].clone();
        let name = format!("({}) {}", c.eq.as_deref().unwrap_or(""), c.name);
        let at_text = if u.text.is_empty() {
            String::new()
        } else {
            format!(" at {}", u.text)
        };
        let lemma = Claim {
            mode: base.mode.clone(),
            ..c.clone()
        };
        checks.push((CheckKind::Lemma, name.clone(), lemma));
        let sigma: HashMap<Sym, Id> = u.at.iter().copied().collect();
        let g = &mut spec.graph;
        let (lhs, rhs) = inlined_sides(g, &c);
        let (lhs, rhs) = (subst_vars(g, lhs, &sigma), subst_vars(g, rhs, &sigma));
        // An identity's margin is 0 where it holds: either side's difference serves.
        let margin = match c.rel {
            Rel::Le | Rel::Lt | Rel::Eq => g.sub(rhs, lhs),
            Rel::Ge | Rel::Gt => g.sub(lhs, rhs),
        };
        sum = g.add(sum, margin);
        for (text, cond) in within((g, &params), base, &c, &sigma) {
            let label = format!("{name}{at_text}: {text}");
            checks.push((CheckKind::Within, label, Claim { text, ..cond }));
        }
    }
    Uses { checks, sum }
}

/// The claim's sides with its `let`s written out (their names are the claim's own).
fn inlined_sides(g: &mut Graph, c: &Claim) -> (Id, Id) {
    let mut map: HashMap<Sym, Id> = HashMap::new();
    for &(s, def) in &c.lets {
        let v = subst_vars(g, def, &map);
        map.insert(s, v);
    }
    (subst_vars(g, c.lhs, &map), subst_vars(g, c.rhs, &map))
}

/// The conditions of claim `c`'s domain and assumptions at the point `sigma`, as claims
/// over the theorem's domain (`base`), with their texts; those the theorem's domain states
/// itself (the same variable with the same ends) are left out (`params`: the spec's
/// parameters).
fn within(
    (g, params): (&mut Graph, &[Sym]),
    base: &Claim,
    c: &Claim,
    sigma: &HashMap<Sym, Id>,
) -> Vec<(String, Claim)> {
    let mut out = Vec::new();
    let mut push = |g: &mut Graph, l: Id, rel: Rel, r: Id| {
        let text = format!("{} {} {}", g.print(l), rel.symbol(), g.print(r));
        // Its own sides' definedness only: the steps check that of the theorem's `let`s.
        let mut claim = Claim {
            lhs: l,
            rel,
            rhs: r,
            mentions: Vec::new(),
            ..base.clone()
        };
        // A condition on the domain's variables and parameters alone reads no `with` name
        // and no `let`: checked without them (the closed loop's derivation is not needed).
        let plain = free_symbols(g, &[l, r])
            .iter()
            .all(|s| params.contains(s) || base.domain.iter().any(|d| d.0 == *s));
        if plain {
            claim.with.clear();
            claim.lets.clear();
        }
        out.push((text, claim));
    };
    for (v, b) in &c.domain {
        let x = sigma.get(v).copied().unwrap_or_else(|| g.var_sym(*v));
        let (lo, hi) = (subst_vars(g, b.lo, sigma), subst_vars(g, b.hi, sigma));
        let stated = match g.node(x) {
            Node::Var(w) => base.domain.iter().find(|d| d.0 == *w).map(|d| &d.1),
            _ => None,
        };
        // The theorem states it: the same end, and strict there if the claim's is.
        let same = |end: Id, theirs: Option<Id>, open: bool, their_open: Option<bool>| {
            theirs == Some(end) && (!open || their_open == Some(true))
        };
        let lo_open = b.lo_open;
        if infinite_end(g, lo).is_none()
            && !same(lo, stated.map(|s| s.lo), lo_open, stated.map(|s| s.lo_open))
        {
            push(g, lo, if lo_open { Rel::Lt } else { Rel::Le }, x);
        }
        let hi_open = b.hi_open;
        if infinite_end(g, hi).is_none()
            && !same(hi, stated.map(|s| s.hi), hi_open, stated.map(|s| s.hi_open))
        {
            push(g, x, if hi_open { Rel::Lt } else { Rel::Le }, hi);
        }
    }
    for &(l, rel, r) in &c.assume {
        let (l, r) = (subst_vars(g, l, sigma), subst_vars(g, r, sigma));
        push(g, l, rel, r);
    }
    out
}

/// `e` with the variables in `map` replaced at once (user functions and `dot()` kept).
fn subst_vars(g: &mut Graph, e: Id, map: &HashMap<Sym, Id>) -> Id {
    fn go(g: &mut Graph, e: Id, map: &HashMap<Sym, Id>, memo: &mut HashMap<Id, Id>) -> Id {
        if let Some(&r) = memo.get(&e) {
            return r;
        }
        let r = match g.node(e) {
            Node::Var(s) => map.get(s).copied().unwrap_or(e),
            _ => g.map_children(e, &mut |g, c| go(g, c, map, memo)),
        };
        memo.insert(e, r);
        r
    }
    if map.is_empty() {
        return e;
    }
    go(g, e, map, &mut HashMap::new())
}
