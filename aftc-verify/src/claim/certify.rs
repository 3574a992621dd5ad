//! Certification of a claim's margin; see the module doc of [`crate::claim`].

use super::defined::{Need, Obligation};
use super::domain::DomainError;
use super::facts::{coordinate_prover, structural_sign, x_prover};
use super::frac::{Algebra, Frac, sines_to_cosines, split_content};
use super::inline::{free_symbols, substitute};
use super::sign::{Prover, Sign};
use super::tape::ExprFn;
use super::{Domain, Problem, Proof, Settings, products, quad, rewrite};
use crate::check;
use crate::interval::{BnbOutcome, BnbSettings, Strip, prove_nonneg};
use crate::poly::{Poly, Rat, int};
use crate::sos::{Certificate, CertifySettings, Method, certify_box};
use aftc_core::expr::num::{enclose, format_rat};
use aftc_core::expr::{Builtin, Callee, Graph, Id, Node, Sym};
use num_traits::One;
use std::cmp::Ordering;

/// The deepest nesting of products, quotients and even powers split by a definedness
/// condition's sign.
const MAX_SIGN_DEPTH: usize = 2;

/// The most coefficients of a Bernstein patch (the product of the degrees plus one).
const MAX_BERNSTEIN: usize = 4096;

/// A certified margin.
#[derive(Clone, Default)]
pub struct Certified {
    /// One proof per piece.
    pub proofs: Vec<Proof>,
    /// The strips at excluded ends the proofs leave out (empty: the whole domain).
    pub uncovered: Vec<String>,
    /// The polynomial certificates among the proofs.
    pub certificates: Vec<Certificate>,
}

/// Why the margin was not certified, with a candidate counterexample (domain point) when
/// a prover met a violation.
pub struct NotCertified {
    /// The reasons, method by method.
    pub reason: String,
    /// A point to confirm.
    pub point: Option<Vec<f64>>,
    /// The margin is identically 0 (exact algebra) and the claim strict: it fails at every
    /// point of the domain.
    pub everywhere: bool,
}

fn fail(reason: impl Into<String>) -> NotCertified {
    NotCertified {
        reason: reason.into(),
        point: None,
        everywhere: false,
    }
}

/// A numerator left over by the sign analysis: `poly >= 0` (`> 0`) must still be shown.
struct Residual {
    /// The numerator over the common denominator, without its content of known sign.
    poly: Poly,
    /// The component's fraction term by term, without the content common to its
    /// numerators (better conditioned for an interval search than `poly`).
    expr: Id,
    /// The graph leaves of the polynomial's variables (claim variables, then atoms).
    leaves: Vec<Id>,
    has_atoms: bool,
}

/// Certifies the margin of `p` (see [`crate::claim`]): first that the claim is defined on
/// its domain (`obligations`), then that its margin is nonnegative (positive). Where the
/// claim holds `sign(x)` of a domain variable whose interval has 0 inside, by cases:
/// `x < 0`, `x = 0`, `x > 0`, in each of which `sign(x)` is a constant.
pub fn certify(
    p: &mut Problem,
    s: &Settings,
    obligations: &[Obligation],
) -> Result<Certified, NotCertified> {
    match sign_split(p, obligations) {
        Some(k) => by_cases(p, s, obligations, k),
        None => certify_whole(p, s, obligations),
    }
}

/// A domain variable `x` whose `sign(x)` the claim holds, with 0 inside its hull.
fn sign_split(p: &Problem, obligations: &[Obligation]) -> Option<usize> {
    let mut roots = vec![p.lhs, p.rhs];
    roots.extend(obligations.iter().map(|o| o.g));
    let (g, vars) = (&p.graph, &p.domain.vars);
    let mut seen = std::collections::HashSet::new();
    while let Some(id) = roots.pop() {
        if !seen.insert(id) {
            continue;
        }
        roots.extend(g.children(id));
        let Node::Call(Callee::Builtin(Builtin::Sign), args) = g.node(id) else {
            continue;
        };
        let Node::Var(s) = g.node(args[0]) else {
            continue;
        };
        let k = vars.iter().position(|v| v.sym == *s);
        if let Some(k) = k.filter(|&k| vars[k].hull.lo() < 0.0 && vars[k].hull.hi() > 0.0) {
            return Some(k);
        }
    }
    None
}

/// [`certify_whole`] on each side of 0 of variable `k` (a side the domain leaves empty is
/// no case); the first case that fails is the result, its side named.
fn by_cases(
    p: &Problem,
    s: &Settings,
    obligations: &[Obligation],
    k: usize,
) -> Result<Certified, NotCertified> {
    let name = p.domain.vars[k].name.clone();
    let mut out = Certified::default();
    for (side, rel) in [
        (Ordering::Less, "<"),
        (Ordering::Equal, "="),
        (Ordering::Greater, ">"),
    ] {
        let mut q = p.clone();
        (q.linked, q.generalized) = (None, None);
        let text = format!("{name} {rel} 0");
        q.domain = match p.domain.side_of_zero(&mut q.graph, k, side) {
            Ok(d) => d,
            Err(DomainError::Empty { .. }) => continue,
            Err(e) => return Err(fail(format!("where {text}: {e}"))),
        };
        let c = certify_whole(&mut q, s, obligations).map_err(|e| NotCertified {
            reason: format!("where {text}: {}", e.reason),
            ..e
        })?;
        out.proofs.push(Proof::Case { side: text });
        out.proofs.extend(c.proofs);
        out.uncovered.extend(c.uncovered);
        out.certificates.extend(c.certificates);
    }
    Ok(out)
}

/// [`certify`] without cases.
fn certify_whole(
    p: &mut Problem,
    s: &Settings,
    obligations: &[Obligation],
) -> Result<Certified, NotCertified> {
    let mut run = Run {
        s,
        strict: p.strict(),
        out: Certified::default(),
        zero_margin: false,
    };
    run.defined(p, obligations)?;
    if let Some(q) = p.generalized.as_deref_mut() {
        let defined = run.out.clone();
        if run.generalized(q) {
            return Ok(run.out);
        }
        (run.out, run.zero_margin) = (defined, false);
    }
    let margin = p.margin_expr();
    run.margin(p, margin).map_err(|e| NotCertified {
        everywhere: run.zero_margin,
        ..e
    })?;
    Ok(run.out)
}

struct Run<'a> {
    s: &'a Settings,
    /// Whether the margin being proven must be positive.
    strict: bool,
    out: Certified,
    /// Whether the margin turned out identically zero.
    zero_margin: bool,
}

impl Run<'_> {
    /// Proves every definedness condition on the domain.
    fn defined(&mut self, p: &mut Problem, obligations: &[Obligation]) -> Result<(), NotCertified> {
        let mut conditions = Vec::new();
        for o in obligations {
            let what = o.describe(&p.graph);
            self.condition(p, o).map_err(|e| NotCertified {
                everywhere: false,
                reason: format!(
                    "could not show the claim defined on its domain: {what}: {}",
                    e.reason
                ),
                point: e.point,
            })?;
            conditions.push(what);
        }
        if !conditions.is_empty() {
            self.out.proofs.push(Proof::Defined { conditions });
        }
        Ok(())
    }

    /// One condition, by the same provers as the margin (`g != 0`: `g > 0` or `−g > 0`).
    fn condition(&mut self, p: &mut Problem, o: &Obligation) -> Result<(), NotCertified> {
        let strict = o.need != Need::Nonnegative;
        let mut reasons = Vec::new();
        if o.need == Need::Nonzero {
            let neg = p.graph.neg(o.g);
            for g in [o.g, neg] {
                match self.signed(p, g, strict, 0) {
                    Ok(()) => return Ok(()),
                    Err(r) => reasons.push(r),
                }
            }
            return Err(fail(reasons.join("; or ")));
        }
        self.signed(p, o.g, strict, 0).map_err(fail)
    }

    /// `g > 0` (`>= 0` unless `strict`) on the whole domain: for a quotient or product, both
    /// factors of one sign, and for an even power `X^(2k) > 0`, `X ≠ 0` (tried first, each
    /// piece smaller); else as a margin.
    fn signed(&mut self, p: &mut Problem, g: Id, strict: bool, depth: usize) -> Result<(), String> {
        let pieces = match *p.graph.node(g) {
            Node::Div(a, b) | Node::Mul(a, b) if depth < MAX_SIGN_DEPTH => Some((a, b)),
            _ => None,
        };
        if let Some((a, b)) = pieces {
            let (na, nb) = (p.graph.neg(a), p.graph.neg(b));
            for (x, y) in [(a, b), (na, nb)] {
                let x_ok = self.signed(p, x, strict, depth + 1).is_ok();
                if x_ok && self.signed(p, y, strict, depth + 1).is_ok() {
                    return Ok(());
                }
            }
        }
        if let Node::Pow(x, k) = *p.graph.node(g) {
            let even = p.graph.as_int(k).is_some_and(|k| k > 0 && k % 2 == 0);
            if even && strict && depth < MAX_SIGN_DEPTH {
                let nx = p.graph.neg(x);
                for x in [x, nx] {
                    if self.signed(p, x, true, depth + 1).is_ok() {
                        return Ok(());
                    }
                }
            }
        }
        let mut sub = Run {
            s: self.s,
            strict,
            out: Certified::default(),
            zero_margin: false,
        };
        match sub.margin(p, g) {
            Ok(()) if sub.out.uncovered.is_empty() => Ok(()),
            Ok(()) => Err("proven only away from an excluded end".to_string()),
            Err(e) => Err(e.reason),
        }
    }

    /// Proves the margin of `q`, the claim's generalization, which implies the claim (tried
    /// first: its interval search ends at once on the fresh variables' infinite ends).
    fn generalized(&mut self, q: &mut Problem) -> bool {
        self.out.proofs.push(Proof::Generalized {
            replaced: q.replaced.clone(),
        });
        let margin = q.margin_expr();
        self.margin(q, margin).is_ok()
    }

    /// Proves `margin >= 0` (`> 0` when `self.strict`) on the domain.
    fn margin(&mut self, p: &mut Problem, margin: Id) -> Result<(), NotCertified> {
        let margin = rewrite::canonical(&mut p.graph, margin, &p.domain);
        canonical_ends(p);
        match self.structural(p, margin) {
            Ok(list) => {
                for r in list {
                    self.residual(p, r)?;
                }
                Ok(())
            }
            Err(why) => {
                // Proofs of pieces found before the analysis gave up do not count.
                self.out = Certified::default();
                self.bnb(p, margin, true).map_err(|e| NotCertified {
                    reason: format!("{why}; {}", e.reason),
                    ..e
                })
            }
        }
    }

    /// Exact sign analysis of the margin's terms, then of each component's numerator; what
    /// is left is returned. An error when the margin has no exact rational form.
    fn structural(&mut self, p: &mut Problem, margin: Id) -> Result<Vec<Residual>, String> {
        if self.s.structural && structural_sign(&p.graph, margin, &p.domain).at_least(self.strict) {
            self.out.proofs.push(Proof::Sign {
                piece: "margin by its structure (sums and products of terms of known sign, even powers)".into(),
                facts: vec!["the signs of the domain's variables".into()],
            });
            return Ok(Vec::new());
        }
        let mut roots = vec![margin];
        roots.extend(p.domain.assume.iter().map(|a| a.g));
        roots.extend(p.domain.vars.iter().flat_map(|v| [v.lo, v.hi]));
        let strict = self.strict;
        let mut alg = Algebra::new(&mut p.graph, p.domain.syms(), &roots);
        let m = alg
            .frac(margin)
            .ok_or("the margin has no rational form over its atoms")?;
        crate::budget::check_at("the rational form").map_err(|e| e.to_string())?;
        let zero = m.terms.is_empty() || zero_modulo_trig(&mut alg, p.domain.syms(), &roots);
        if zero && strict {
            self.zero_margin = true;
            return Err(
                "the margin is identically 0 (exact algebra): a strict claim fails everywhere"
                    .into(),
            );
        }
        if zero {
            self.out.proofs.push(Proof::Sign {
                piece: "margin, identically 0 once expanded (with sin² + cos² = 1)".into(),
                facts: Vec::new(),
            });
            return Ok(Vec::new());
        }
        let mut prover = x_prover(&mut alg, &p.domain);
        let exact_steps = self.s.structural;
        if let Some(facts) = exact_steps
            .then(|| termwise(&mut alg, &mut prover, &m, strict))
            .flatten()
        {
            self.out.proofs.push(Proof::Sign {
                piece: match m.terms.len() {
                    0 => "margin, identically 0 once expanded".to_string(),
                    n => format!("margin term by term ({n} terms)"),
                },
                facts,
            });
            return Ok(Vec::new());
        }
        let leaves: Vec<Id> = leaves_of(&mut alg, &p.domain.syms());
        let comps = components(&mut alg, &m, &p.domain);
        let mut left = Vec::new();
        for (k, c) in comps.iter().enumerate() {
            let n = clear(&mut alg, &mut prover, c)?;
            let piece = format!("numerator of component {} of {}", k + 1, comps.len());
            if let Some(proof) = self.exact_proof(&mut prover, &n, strict, piece) {
                self.out.proofs.push(proof);
                continue;
            }
            let has_atoms = (alg.n_claim_vars()..alg.n_vars()).any(|i| n.degree_in(i) > 0);
            let expr = term_expr(&mut alg, &prover, c, &leaves, strict);
            left.push(Residual {
                poly: strip(&prover, &n, strict),
                expr,
                leaves: leaves.clone(),
                has_atoms,
            });
        }
        Ok(left)
    }

    /// An exact proof of `n >= 0` (`> 0`): sign analysis, else products of facts (none
    /// when the exact steps are switched off).
    fn exact_proof(
        &self,
        prover: &mut Prover,
        n: &Poly,
        strict: bool,
        piece: String,
    ) -> Option<Proof> {
        if !self.s.structural {
            return None;
        }
        match prover.prove(n, strict) {
            Some(u) => Some(Proof::Sign {
                piece,
                facts: prover.describe(&u),
            }),
            None => fact_products(prover, n, strict),
        }
    }

    /// Shows a residual numerator nonnegative: in coordinates by sign analysis, quadratic
    /// form, polynomial certificates, then interval search; with atoms by interval search.
    fn residual(&mut self, p: &mut Problem, r: Residual) -> Result<(), NotCertified> {
        if crate::budget::exhausted() {
            return Err(fail("over budget"));
        }
        if r.has_atoms {
            return self.bnb(p, r.expr, false);
        }
        let expr = poly_to_graph(&mut p.graph, &r.poly, &r.leaves);
        let (subst, csyms) = p.domain.to_coordinates(&mut p.graph);
        let e = substitute(&mut p.graph, expr, &subst);
        let names = p.domain.coordinate_names(&p.graph);
        let mut prover = coordinate_prover(&p.domain, &names);
        let poly = {
            let mut alg = Algebra::new(&mut p.graph, csyms, &[e]);
            let f = alg.frac(e).filter(|_| alg.atoms.is_empty());
            let f = f.ok_or_else(|| fail("the residual has no polynomial form in coordinates"))?;
            clear(&mut alg, &mut prover, &f).map_err(fail)?
        };
        let strict = self.strict;
        let piece = "numerator in coordinates".to_string();
        if let Some(proof) = self.exact_proof(&mut prover, &poly, strict, piece) {
            self.out.proofs.push(proof);
            return Ok(());
        }
        let mut reasons = vec![format!(
            "sign analysis: not decided for {}",
            poly.display_with(&name_refs(&names))
        )];
        if self.s.structural {
            match self.quadratic(p, &poly, &mut prover, &names) {
                Ok(()) => return Ok(()),
                Err(e) => reasons.push(format!("quadratic form: {e}")),
            }
        }
        match self.polynomial(p, &poly) {
            Ok(()) => return Ok(()),
            Err(e) => reasons.push(e),
        }
        self.bnb(p, r.expr, false)
            .map_err(|e| fail(format!("{}; {}", reasons.join("; "), e.reason)))
    }

    /// `poly = yᵀQy` with every principal minor proven `>= 0` (by sign analysis, else by a
    /// polynomial certificate).
    fn quadratic(
        &mut self,
        p: &Problem,
        poly: &Poly,
        prover: &mut Prover,
        names: &[String],
    ) -> Result<(), String> {
        if quad::global_quadratic(poly, self.strict) == Some(true) {
            let y = (0..poly.n_vars())
                .filter(|&i| poly.degree_in(i) > 0)
                .map(|i| names[i].clone())
                .chain(std::iter::once("1".to_string()))
                .collect();
            self.out.proofs.push(Proof::QuadraticForm {
                y,
                minors: 0,
                facts: vec![
                    "exact LDLᵀ of the bordered coefficient matrix: no negative pivot".into(),
                ],
            });
            return Ok(());
        }
        if self.strict {
            return Err("not a positive definite quadratic".into());
        }
        let form = quad::find(poly).ok_or("not a quadratic form in any set of variables")?;
        let minors = form.principal_minors();
        let mut facts = Vec::new();
        for m in &minors {
            match prover.prove(m, false) {
                Some(u) => facts.extend(prover.describe(&u)),
                None => self.polynomial(p, m).map_err(|e| {
                    format!(
                        "minor {} not shown >= 0: {e}",
                        m.display_with(&name_refs(names))
                    )
                })?,
            }
        }
        facts.sort();
        facts.dedup();
        let y = form.y.iter().map(|&i| names[i].clone()).collect();
        self.out.proofs.push(Proof::QuadraticForm {
            y,
            minors: minors.len(),
            facts,
        });
        Ok(())
    }

    /// A checked polynomial certificate of `poly >= 0` (`> 0`) on the exact coordinate box;
    /// for a strict claim whose closed box fails, on the box without thin strips at its
    /// excluded ends (which are then reported as uncovered).
    fn polynomial(&mut self, p: &Problem, poly: &Poly) -> Result<(), String> {
        let strict = self.strict;
        let all: Vec<usize> = (0..p.domain.vars.len()).collect();
        let err = |e: String| format!("polynomial certificates: {e}");
        let closed = p.domain.exact_box(&all).map_err(err)?;
        let mut reasons = Vec::new();
        let mut boxes = vec![(closed.clone(), Vec::new())];
        if strict && p.domain.vars.iter().any(|v| v.lo_open || v.hi_open) {
            boxes.push(without_strips(p, &all, &closed, self.s.open_strip));
        }
        for (bx, strips) in boxes {
            for &method in &self.s.methods {
                match self.try_method(poly, &bx, method, strict) {
                    Ok(()) => {
                        self.out.uncovered.extend(strips);
                        return Ok(());
                    }
                    Err(e) => reasons.push(format!("{}: {e}", method_name(method))),
                }
            }
        }
        Err(reasons.join("; "))
    }

    fn try_method(
        &mut self,
        poly: &Poly,
        bx: &[(Rat, Rat)],
        method: Method,
        strict: bool,
    ) -> Result<(), String> {
        let bernstein = method == Method::Bernstein;
        let coefficients = (0..poly.n_vars())
            .map(|i| poly.degree_in(i) as usize + 1)
            .try_fold(1usize, usize::checked_mul);
        if bernstein && coefficients.is_none_or(|c| c > MAX_BERNSTEIN) {
            return Err(format!(
                "more than {MAX_BERNSTEIN} coefficients per patch: degree too high"
            ));
        }
        let cs = CertifySettings {
            method,
            degree: if bernstein {
                0
            } else {
                self.s.degree.max(poly.degree())
            },
            strict,
            max_patches: self.s.max_patches,
            max_vars: self.s.max_vars,
            ..CertifySettings::default()
        };
        let cert = certify_box(poly, bx, &cs).map_err(|e| e.to_string())?;
        let report = check::check(poly, bx, &cert, strict).map_err(|e| e.to_string())?;
        self.out.proofs.push(Proof::Certificate {
            method: cert.kind().to_string(),
            size: cert.size(),
            pieces: report.pieces,
            degree: poly.degree(),
            n_vars: poly.n_vars(),
            margin: report.margin,
            residual_bound: report.residual_bound,
            min_eigenvalue: report.min_eigenvalue,
            exact: report.exact,
        });
        self.out.certificates.push(cert);
        Ok(())
    }

    /// Interval branch-and-bound of `e >= 0` (an expression of the claim's variables) in
    /// the coordinates it uses, on their closed box (an f64 enclosure of the exact one), the
    /// excluded ends approached by a geometric sequence of boxes; kept assumptions `g >= 0`
    /// enter as `max(e, −g)`. `whole` marks the claim's own margin (for the message).
    fn bnb(&mut self, p: &mut Problem, e: Id, whole: bool) -> Result<(), NotCertified> {
        crate::budget::check_at("the interval search's set-up").map_err(|e| fail(e.to_string()))?;
        let (subst, csyms) = p.domain.to_coordinates(&mut p.graph);
        let (f, strict) = guarded(p, e, self.strict);
        let f = substitute(&mut p.graph, f, &subst);
        let free = free_symbols(&p.graph, &[f]);
        let used: Vec<usize> = (0..csyms.len())
            .filter(|&k| free.contains(&csyms[k]))
            .collect();
        let vars: Vec<Sym> = used.iter().map(|&k| csyms[k]).collect();
        let func = ExprFn::new(&mut p.graph, f, &vars).map_err(|e| fail(e.to_string()))?;
        let exact = p
            .domain
            .exact_box(&used)
            .map_err(|e| fail(format!("interval b&b: {e}")))?;
        let bx: Vec<(f64, f64)> = exact
            .iter()
            .map(|(lo, hi)| (enclose(lo).0, enclose(hi).1))
            .collect();
        let settings = BnbSettings {
            strict,
            open: used
                .iter()
                .map(|&k| (p.domain.vars[k].lo_open, p.domain.vars[k].hi_open))
                .collect(),
            strip: self.s.open_strip,
            ..self.s.bnb.clone()
        };
        match prove_nonneg(&func, &bx, &settings) {
            Ok(BnbOutcome::Proven {
                boxes,
                min_lower,
                strips,
            }) => {
                self.out
                    .proofs
                    .push(Proof::BranchAndBound { boxes, min_lower });
                let names = p.domain.coordinate_names(&p.graph);
                self.out.uncovered.extend(
                    strips
                        .iter()
                        .map(|t| strip_text(&names[used[t.dim]], &bx[t.dim], t)),
                );
                Ok(())
            }
            Ok(BnbOutcome::Counterexample { point, value }) => {
                let mut c: Vec<f64> = p
                    .domain
                    .coordinate_box()
                    .iter()
                    .map(|(lo, hi)| lo + (hi - lo) / 2.0)
                    .collect();
                used.iter().zip(&point).for_each(|(&k, &x)| c[k] = x);
                // The residual numerator has the margin's sign: its point is the claim's
                // candidate too (the falsifier re-checks it on the claim as written).
                Err(NotCertified {
                    everywhere: false,
                    reason: format!(
                        "interval b&b: the {} is {value:e} at a point",
                        if whole {
                            "margin"
                        } else {
                            "residual numerator"
                        }
                    ),
                    point: Some(p.domain.point(&c)),
                })
            }
            Ok(BnbOutcome::Undecided {
                boxes_left, reason, ..
            }) => Err(fail(format!(
                "interval b&b: {reason:?} with {boxes_left} boxes left"
            ))),
            Err(e) => Err(fail(format!("interval b&b: {e}"))),
        }
    }
}

/// `max(e, −g_1, …)` over the kept assumptions, and the strictness the search needs: a
/// non-strict assumption `g >= 0` only excludes points where `−g > 0`, so the search must
/// show `> 0`.
fn guarded(p: &mut Problem, e: Id, strict: bool) -> (Id, bool) {
    let mut f = e;
    let mut strict = strict;
    for a in p.domain.assume.clone() {
        let ng = p.graph.neg(a.g);
        f = p.graph.builtin(Builtin::Max, &[f, ng]);
        strict |= !a.strict;
    }
    (f, strict)
}

/// Each term's sign, the denominators' included; the facts used when all are `>= 0`.
fn termwise(
    alg: &mut Algebra<'_>,
    prover: &mut Prover,
    m: &Frac,
    strict: bool,
) -> Option<Vec<String>> {
    let mut facts = Vec::new();
    let mut some_strict = !strict;
    for (d, num) in &m.terms {
        let (sign, mut used) = den_sign(alg, prover, d).ok()?;
        let num = num.scale(&sign);
        let u = match prover.prove(&num, true) {
            Some(u) => {
                some_strict = true;
                u
            }
            None => prover.prove(&num, false)?,
        };
        used.extend(prover.describe(&u));
        facts.extend(used);
    }
    facts.sort();
    facts.dedup();
    some_strict.then_some(facts)
}

/// Whether the margin (`roots[0]`) is 0 as one fraction whose numerator, formed without
/// reducing products by `sin² + cos² = 1`, reduces to 0 by it afterwards (the reduction
/// during products breaks exact cancellations of denominators such as `1 + 0.1 x²` with
/// `x = z + sin t`). Only tried where `alg` pairs sines with cosines.
fn zero_modulo_trig(alg: &mut Algebra<'_>, syms: Vec<Sym>, roots: &[Id]) -> bool {
    if alg.sine_cosine_pairs().is_empty() {
        return false;
    }
    let share = crate::budget::share(TRIG_SHARE);
    let (zero, over) = crate::budget::scope(share, || {
        let mut plain = Algebra::new(alg.graph_mut(), syms, roots).unreduced();
        let Some(m) = plain.frac(roots[0]) else {
            return false;
        };
        let (_, n) = plain.single(&m);
        sines_to_cosines(&n, plain.sine_cosine_pairs()).is_zero()
    });
    zero && over.is_none()
}

/// The share of the time left that [`zero_modulo_trig`] may take.
const TRIG_SHARE: f64 = 0.1;

/// The sign (`±1`) of a denominator, and the facts that show every factor nonzero.
fn den_sign(
    alg: &mut Algebra<'_>,
    prover: &mut Prover,
    d: &[(usize, u32)],
) -> Result<(Rat, Vec<String>), String> {
    let mut sign = Rat::one();
    let mut facts = Vec::new();
    for &(f, e) in d {
        let poly = alg.factors[f].clone();
        let (positive, u) = prover.nonzero(&poly).ok_or_else(|| {
            format!(
                "the denominator factor {} may vanish on the domain",
                poly_text(alg, &poly)
            )
        })?;
        if !positive && e % 2 == 1 {
            sign = -sign;
        }
        facts.extend(prover.describe(&u));
    }
    Ok((sign, facts))
}

/// The domain's ends and assumptions in the form [`rewrite::canonical`] gives the margin,
/// so that the facts they give share its atoms (`sin(2t)` as `2 sin t cos t`).
fn canonical_ends(p: &mut Problem) {
    let d = p.domain.clone();
    for v in &mut p.domain.vars {
        v.lo = rewrite::canonical(&mut p.graph, v.lo, &d);
        v.hi = rewrite::canonical(&mut p.graph, v.hi, &d);
    }
    for a in &mut p.domain.assume {
        a.g = rewrite::canonical(&mut p.graph, a.g, &d);
    }
}

/// A checked fact-products certificate of `n >= 0` (`> 0`).
fn fact_products(prover: &Prover, n: &Poly, strict: bool) -> Option<Proof> {
    let facts = prover.all_facts();
    let cert = products::certify(n, &facts, strict)?;
    let mut used: Vec<String> = cert
        .terms
        .iter()
        .flat_map(|(s, _)| s.iter().map(|&i| facts[i].what.clone()))
        .collect();
    used.sort();
    used.dedup();
    Some(Proof::FactProducts {
        products: cert.terms.len(),
        facts: used,
    })
}

/// `1` or `-1` when the monomial `x^content` is known to be `>= 0` or `<= 0` (strictly
/// when `strict`), from the variables' signs.
fn content_sign(prover: &Prover, content: &[u32], strict: bool) -> Option<Rat> {
    let (s, _) = prover.monomial(content);
    let flipped = Sign {
        neg: s.pos,
        zero: s.zero,
        pos: s.neg,
    };
    if s.at_least(strict) {
        Some(int(1))
    } else if flipped.at_least(strict) {
        Some(int(-1))
    } else {
        None
    }
}

/// `n` without its monomial content when that has a known sign (`n >= 0` then follows from
/// the rest being `>= 0`, after the sign is multiplied in).
fn strip(prover: &Prover, n: &Poly, strict: bool) -> Poly {
    let (content, rest) = split_content(n);
    match content_sign(prover, &content, strict) {
        Some(sign) if content.iter().any(|&k| k > 0) => rest.scale(&sign),
        _ => n.clone(),
    }
}

/// The component `c` as `Σ N_i / D_i` in the graph, each `N_i` divided by the content
/// common to all of them when its sign is known (and that sign multiplied in).
fn term_expr(alg: &mut Algebra<'_>, prover: &Prover, c: &Frac, leaves: &[Id], strict: bool) -> Id {
    let n = alg.n_vars();
    let content = c.terms.iter().fold(None::<Vec<u32>>, |acc, (_, p)| {
        let (k, _) = split_content(p);
        Some(acc.map_or(k.clone(), |a| {
            a.iter().zip(&k).map(|(x, y)| *x.min(y)).collect()
        }))
    });
    let content = content.unwrap_or_else(|| vec![0; n]);
    let (content, sign) = match content_sign(prover, &content, strict) {
        Some(sign) => (content, sign),
        None => (vec![0; n], int(1)),
    };
    let factors = alg.factors.clone();
    let g = alg.graph_mut();
    let mut parts = Vec::with_capacity(c.terms.len());
    for (d, p) in &c.terms {
        let shifted = p.terms().map(|(e, k)| {
            (
                e.iter().zip(&content).map(|(a, b)| a - b).collect(),
                k * &sign,
            )
        });
        let q = Poly::from_terms(n, shifted).unwrap_or_else(|_| p.clone());
        let mut den = g.int(1);
        for &(f, e) in d {
            let fg = poly_to_graph(g, &factors[f], leaves);
            let pe = g.int(i64::from(e));
            let fe = g.pow(fg, pe);
            den = g.mul(den, fe);
        }
        let num = poly_to_graph(g, &q, leaves);
        parts.push(g.div(num, den));
    }
    balanced_sum(g, &parts)
}

/// A fraction as one numerator whose sign is that of the fraction (the denominator's sign,
/// proven, multiplied in).
fn clear(alg: &mut Algebra<'_>, prover: &mut Prover, f: &Frac) -> Result<Poly, String> {
    let (d, n) = alg.single(f);
    let (sign, _) = den_sign(alg, prover, &d)?;
    Ok(n.scale(&sign))
}

fn poly_text(alg: &mut Algebra<'_>, p: &Poly) -> String {
    let leaves = (0..alg.n_vars())
        .map(|i| format!("x{i}"))
        .collect::<Vec<_>>();
    p.display_with(&name_refs(&leaves)).to_string()
}

fn name_refs(names: &[String]) -> Vec<&str> {
    names.iter().map(String::as_str).collect()
}

/// The graph leaves of the algebra's polynomial variables.
fn leaves_of(alg: &mut Algebra<'_>, syms: &[Sym]) -> Vec<Id> {
    let mut out: Vec<Id> = syms.iter().map(|&s| alg.graph_mut().var_sym(s)).collect();
    out.extend(alg.atoms.iter().copied());
    out
}

/// The margin's terms grouped so that no two groups share a claim variable (atoms count
/// with the variables of their arguments); terms without variables join the first group.
fn components(alg: &mut Algebra<'_>, m: &Frac, d: &Domain) -> Vec<Frac> {
    let nv = alg.n_claim_vars();
    let syms = d.syms();
    let deps: Vec<Vec<usize>> = (0..alg.n_vars())
        .map(|i| match i.checked_sub(nv) {
            None => vec![i],
            Some(k) => free_symbols(alg.graph(), &[alg.atoms[k]])
                .iter()
                .filter_map(|s| syms.iter().position(|x| x == s))
                .collect(),
        })
        .collect();
    let term_vars: Vec<Vec<usize>> = m
        .terms
        .iter()
        .map(|(den, num)| {
            let used = |i: usize| {
                num.degree_in(i) > 0 || den.iter().any(|&(f, _)| alg.factors[f].degree_in(i) > 0)
            };
            (0..alg.n_vars())
                .filter(|&i| used(i))
                .flat_map(|i| deps[i].clone())
                .collect()
        })
        .collect();
    let mut parent: Vec<usize> = (0..nv).collect();
    for vs in &term_vars {
        for w in vs.windows(2) {
            let (a, b) = (root(&mut parent, w[0]), root(&mut parent, w[1]));
            parent[a] = b;
        }
    }
    let mut groups: Vec<(usize, Frac)> = Vec::new();
    let mut constants = Vec::new();
    for (t, vs) in m.terms.iter().zip(&term_vars) {
        let Some(&v) = vs.first() else {
            constants.push(t.clone());
            continue;
        };
        let key = root(&mut parent, v);
        match groups.iter().position(|(k, _)| *k == key) {
            Some(i) => groups[i].1.terms.push(t.clone()),
            None => groups.push((
                key,
                Frac {
                    terms: vec![t.clone()],
                },
            )),
        }
    }
    let mut out: Vec<Frac> = groups.into_iter().map(|(_, f)| f).collect();
    match out.first_mut() {
        Some(f) => f.terms.extend(constants),
        None => out.push(Frac { terms: constants }),
    }
    out
}

fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// `Σ c·Π leaf^e` in the graph, the sum as a balanced tree (its depth grows with the
/// logarithm of the number of terms, so that recursive walks of it stay shallow).
fn poly_to_graph(g: &mut Graph, p: &Poly, leaves: &[Id]) -> Id {
    let terms: Vec<Id> = p
        .terms()
        .map(|(e, c)| {
            let mut t = g.rat(c.clone());
            for (i, &k) in e.iter().enumerate().filter(|(_, k)| **k > 0) {
                let kk = g.int(i64::from(k));
                let f = g.pow(leaves[i], kk);
                t = g.mul(t, f);
            }
            t
        })
        .collect();
    balanced_sum(g, &terms)
}

/// `Σ terms` as a balanced tree of additions.
fn balanced_sum(g: &mut Graph, terms: &[Id]) -> Id {
    match terms {
        [] => g.int(0),
        [t] => *t,
        _ => {
            let (a, b) = terms.split_at(terms.len() / 2);
            let (a, b) = (balanced_sum(g, a), balanced_sum(g, b));
            g.add(a, b)
        }
    }
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::Bernstein => "bernstein",
        Method::Handelman => "handelman",
        Method::Sdsos => "sdsos",
        #[cfg(feature = "sdp")]
        Method::Sos => "sos",
    }
}

/// The box `closed` of the coordinates `used` without a strip of relative width `rel` at
/// each excluded end, and the strips' descriptions.
fn without_strips(
    p: &Problem,
    used: &[usize],
    closed: &[(Rat, Rat)],
    rel: f64,
) -> (Vec<(Rat, Rat)>, Vec<String>) {
    let names = p.domain.coordinate_names(&p.graph);
    let rel = crate::poly::exact(rel);
    let mut strips = Vec::new();
    let bx = used
        .iter()
        .zip(closed)
        .map(|(&k, (lo, hi))| {
            let v = &p.domain.vars[k];
            let w = (hi - lo) * &rel;
            let (mut a, mut b) = (lo.clone(), hi.clone());
            if v.lo_open {
                a = lo + &w;
                strips.push(format!(
                    "{} ∈ ({}, {}]",
                    names[k],
                    format_rat(lo),
                    format_rat(&a)
                ));
            }
            if v.hi_open {
                b = hi - &w;
                strips.push(format!(
                    "{} ∈ [{}, {})",
                    names[k],
                    format_rat(&b),
                    format_rat(hi)
                ));
            }
            (a, b)
        })
        .collect();
    (bx, strips)
}

/// A strip the interval search left at an excluded end, as text.
fn strip_text(name: &str, side: &(f64, f64), t: &Strip) -> String {
    if t.upper {
        format!(
            "{name} ∈ [{:e}, {:e}) (the last {:e} before its excluded upper end)",
            side.1 - t.width,
            side.1,
            t.width
        )
    } else {
        format!(
            "{name} ∈ ({:e}, {:e}] (the first {:e} after its excluded lower end)",
            side.0,
            side.0 + t.width,
            t.width
        )
    }
}
