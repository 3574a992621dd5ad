//! `[[claims]]`: inequalities of the stability proof with their domains.

use super::super::doc::{Field, Fields, Formula};
use super::super::error::SpecError;
use super::super::scope::Kind;
use super::super::scope::Name;
use super::super::{BudgetSpec, Claim, DOT, Enough, Expect};
use super::{Cx, is_ident, opt_str};
use crate::expr::ast::Ast;
use crate::expr::ast::Rel;
use crate::expr::parse::parse_expr;
use crate::expr::{Id, Sym};

/// A claim may name anything of the spec: the verifier inlines the spec's definitions.
pub(super) const CLAIM_KINDS: &[Kind] = &[
    Kind::Time,
    Kind::Param,
    Kind::PlantParam,
    Kind::LeaderInput,
    Kind::PlantState,
    Kind::PlantSignal,
    Kind::FaultChannel,
    Kind::CtrlState,
    Kind::CtrlSignal,
    Kind::Output,
    Kind::ClaimVar,
];
const CONTEXT: &str = "a claim";
const KEYS: &[&str] = &[
    "eq", "name", "expect", "enough", "budget", "lhs", "rel", "rhs", "domain", "assume", "let",
    "with", "mode", "note",
];

fn rel(f: Option<Field<'_>>) -> Result<Rel, SpecError> {
    let Some(f) = f else { return Ok(Rel::Le) };
    match f.str()? {
        "<=" => Ok(Rel::Le),
        "<" => Ok(Rel::Lt),
        ">=" => Ok(Rel::Ge),
        ">" => Ok(Rel::Gt),
        "=" => Ok(Rel::Eq),
        other => Err(f.error(format!(
            "expected one of `<=`, `<`, `>=`, `>`, `=`, found `{other}`"
        ))),
    }
}

pub(super) fn expect(f: Option<Field<'_>>) -> Result<Expect, SpecError> {
    let Some(f) = f else {
        return Ok(Expect::Unknown);
    };
    match f.str()? {
        "holds" => Ok(Expect::Holds),
        "fails" => Ok(Expect::Fails),
        "unknown" => Ok(Expect::Unknown),
        other => Err(f.error(format!(
            "expected `holds`, `fails` or `unknown`, found `{other}`"
        ))),
    }
}

impl Cx<'_> {
    /// Checks that a claim's variable or `let` may take `name`: not a constant or a
    /// function of the language, not a user function, and not a name of the claim already.
    /// (It may take a parameter's name: the parameter then ranges over the variable's
    /// interval, and the claim holds for every value in it.)
    pub(super) fn local_name(
        &self,
        name: &str,
        span: &std::ops::Range<usize>,
        field: &Field<'_>,
        locals: &[(String, Id)],
    ) -> Result<(), SpecError> {
        let why = if !is_ident(name) {
            Some("it is not a name (letters, digits and `_`, starting with a letter)")
        } else if crate::expr::Constant::from_name(name).is_some() {
            Some("it is a constant of the expression language")
        } else if name == "d" || name == DOT || crate::expr::Builtin::from_name(name).is_some() {
            Some("it is a function of the expression language")
        } else if self.ns.functions.contains_key(name) {
            Some("it is the name of a function of the spec")
        } else if locals.iter().any(|(n, _)| n == name) {
            Some("the claim already has a variable or `let` of that name")
        } else {
            None
        };
        self.refuse_name(name, (span, field), "a claim's variable or `let`", why)
    }

    /// The claims of the spec (`modes`: the spec's mode names, which a claim may name).
    pub fn claims(
        &mut self,
        f: Option<Field<'_>>,
        modes: &[String],
    ) -> Result<Vec<Claim>, SpecError> {
        let Some(f) = f else { return Ok(Vec::new()) };
        let dot = self.dot_function();
        self.ns.functions.insert(DOT.to_string(), dot);
        let claims = f.items()?.iter().map(|c| self.claim(c, modes)).collect();
        self.ns.functions.remove(DOT);
        claims
    }

    /// The placeholder that `dot(e)` lowers to: a call the verifier replaces by the total
    /// time derivative of `e` along the closed loop.
    pub(super) fn dot_function(&mut self) -> crate::expr::FnId {
        if let Some((f, _)) = self.g.functions().find(|(_, f)| f.name == DOT) {
            return f;
        }
        let arg = self.g.sym("dot·e");
        let body = self.g.var_sym(arg);
        self.g.add_function(crate::expr::Function {
            name: DOT.to_string(),
            args: vec![arg],
            body,
            eq: None,
            source: "the total time derivative along the closed loop".into(),
            partials: Vec::new(),
        })
    }

    fn claim(&mut self, c: &Field<'_>, modes: &[String]) -> Result<Claim, SpecError> {
        let cf = Fields::new(c, KEYS)?;
        let eq = opt_str(cf.get("eq"))?;
        let enough = match cf.get("enough") {
            None => Enough::Certified,
            Some(e) => match e.str()? {
                "certified" => Enough::Certified,
                "certified-except" => Enough::CertifiedExcept,
                "sampled" => Enough::Sampled,
                other => {
                    return Err(e.error(format!(
                        "expected `certified`, `certified-except` or `sampled`, found `{other}`"
                    )));
                }
            },
        };
        let budget = match cf.get("budget") {
            None => BudgetSpec::default(),
            Some(b) => BudgetSpec::parse(b.str()?).map_err(|m| b.error(m))?,
        };
        let mut locals: Vec<(String, Id)> = Vec::new();
        let df = cf.req("domain")?;
        let entries = df.entries()?;
        for e in &entries {
            self.local_name(e.key, &e.key_span, &e.field, &locals)?;
            locals.push((e.key.to_string(), self.g.var(e.key)));
        }
        let mut domain = Vec::new();
        let mut points = Vec::new();
        for e in &entries {
            let b = self.bound(&e.field.formula()?, CLAIM_KINDS, &locals, CONTEXT)?;
            let sym = self.g.sym(e.key);
            // A one-point interval `[a, a]` is a fixed value: the variable takes `a`
            // exactly, as `with` would give it (no f64 interval needs to hold it).
            if b.lo == b.hi && !b.lo_open && !b.hi_open {
                points.push((sym, b.lo));
            } else {
                domain.push((sym, b));
            }
        }
        // A `let` is a named definition: a leaf the verifier inlines (so that `d(e, a)` can
        // differentiate by it), visible to later lets and the sides.
        let mut lets = Vec::new();
        let mut let_mentions = Vec::new();
        if let Some(lf) = cf.get("let") {
            for e in lf.entries()? {
                self.local_name(e.key, &e.key_span, &e.field, &locals)?;
                let why = self.ns.names.get(e.key).map(|n| {
                    let kind = n.kind.describe();
                    format!("it is {kind} of the spec (a domain variable of that name would stand for it)")
                });
                self.refuse_name(e.key, (&e.key_span, &e.field), "a claim's `let`", why)?;
                let form = e.field.formula()?;
                let id = self.formula(&form, CLAIM_KINDS, &locals, CONTEXT)?;
                let sym = self.g.sym(e.key);
                let mut named = Vec::new();
                self.mentions_in(&form.text, &mut named);
                let_mentions.push((sym, named));
                self.ns.names.insert(
                    e.key.to_string(),
                    Name {
                        kind: Kind::ClaimVar,
                        sym,
                        span: e.key_span.clone(),
                        def: Some(id),
                    },
                );
                lets.push((sym, id));
                locals.push((e.key.to_string(), self.g.var_sym(sym)));
            }
        }
        let mode = match cf.get("mode") {
            None => None,
            Some(m) => {
                let name = m.str()?;
                if !modes.iter().any(|x| x == name) {
                    return Err(m.error(format!(
                        "no mode `{name}` in `[modes]`{}",
                        super::super::suggest(name, modes.iter().map(String::as_str))
                    )));
                }
                Some(name.to_string())
            }
        };
        let result = self
            .claim_body(c, &cf, &locals, domain, lets, mode, eq, enough, budget)
            .and_then(|claim| self.with_points(claim, points, &df))
            .map(|claim| Claim {
                mentions: closure(claim.mentions, &let_mentions),
                ..claim
            });
        for (sym, _) in lets_of(&result) {
            let name = self.g.name(sym).to_string();
            self.ns.names.remove(&name);
        }
        result
    }

    /// The sides, `with`, assumptions and the rest of a claim, its domain and lets known.
    #[allow(clippy::too_many_arguments)]
    fn claim_body(
        &mut self,
        c: &Field<'_>,
        cf: &Fields<'_>,
        locals: &[(String, Id)],
        domain: Vec<(crate::expr::Sym, super::super::Bound)>,
        lets: Vec<(crate::expr::Sym, Id)>,
        mode: Option<String>,
        eq: Option<String>,
        enough: Enough,
        budget: BudgetSpec,
    ) -> Result<Claim, SpecError> {
        let side = |cx: &mut Self, k: &str| -> Result<(Id, String), SpecError> {
            let form: Formula = cf.req(k)?.formula()?;
            Ok((cx.formula(&form, CLAIM_KINDS, locals, CONTEXT)?, form.text))
        };
        let (lhs, lt) = side(self, "lhs")?;
        let (rhs, rt) = side(self, "rhs")?;
        let mut mentions = Vec::new();
        self.mentions_in(&lt, &mut mentions);
        self.mentions_in(&rt, &mut mentions);
        let with = self.with(cf.get("with"), locals)?;
        if let (Some(wf), Some((s, _))) = (
            cf.get("with"),
            with.iter().find(|w| domain.iter().any(|d| d.0 == w.0)),
        ) {
            return Err(wf.error(format!(
                "`with` replaces `{}`, a variable of the claim's domain: the claim would be \
                 over a variable it no longer has; give it a domain or a `with` value, not both",
                self.g.name(*s)
            )));
        }
        let r = rel(cf.get("rel"))?;
        let mut assume = Vec::new();
        if let Some(af) = cf.get("assume") {
            for a in af.items()? {
                let form = a.formula()?;
                let chain = crate::expr::parse::parse_condition(&form.text)
                    .map_err(|e| form.error(self.src, &e.span, e.message))?;
                for cond in chain {
                    let l = self.lower_ast(&form, &cond.lhs, CLAIM_KINDS, None, locals, CONTEXT)?;
                    let rr =
                        self.lower_ast(&form, &cond.rhs, CLAIM_KINDS, None, locals, CONTEXT)?;
                    assume.push((l, cond.rel, rr));
                }
            }
        }
        Ok(Claim {
            name: match (opt_str(cf.get("name"))?, &eq) {
                (Some(n), _) => n,
                (None, Some(eq)) => format!("({eq})"),
                (None, None) => format!("{lt} {} {rt}", r.symbol()),
            },
            eq,
            expect: expect(cf.get("expect"))?,
            enough,
            budget,
            lhs,
            rel: r,
            rhs,
            domain,
            assume,
            lets,
            with,
            mentions,
            mode,
            text: format!("{lt} {} {rt}", r.symbol()),
            note: opt_str(cf.get("note"))?.unwrap_or_default(),
            span: c.range(),
        })
    }
}

/// The lets of a claim that loaded (to take them out of the namespace again).
fn lets_of(c: &Result<Claim, SpecError>) -> Vec<(crate::expr::Sym, Id)> {
    c.as_ref().map(|c| c.lets.clone()).unwrap_or_default()
}

impl Cx<'_> {
    /// `claim` with the variables of one-point domains (`points`) fixed by `with`; a name
    /// that is both is an error at the claim's domain `df`.
    fn with_points(
        &self,
        mut claim: Claim,
        points: Vec<(Sym, Id)>,
        df: &Field<'_>,
    ) -> Result<Claim, SpecError> {
        if let Some(&(s, _)) = points
            .iter()
            .find(|p| claim.with.iter().any(|w| w.0 == p.0))
        {
            return Err(df.error(format!(
                "`{}` has a one-point domain and a `with` value: give it one of them",
                self.g.name(s)
            )));
        }
        claim.with.extend(points);
        Ok(claim)
    }

    /// A claim's `with = { v = "alpha_v" }`: spec names replaced by formulas in the derived
    /// claim (a proof step that assumes a virtual control is met).
    pub(super) fn with(
        &mut self,
        f: Option<Field<'_>>,
        locals: &[(String, Id)],
    ) -> Result<Vec<(crate::expr::Sym, Id)>, SpecError> {
        let Some(f) = f else { return Ok(Vec::new()) };
        let mut out = Vec::new();
        for e in f.entries()? {
            let Some(n) = self
                .ns
                .names
                .get(e.key)
                .filter(|n| n.kind != Kind::ClaimVar)
            else {
                return Err(self.src.error(
                    e.key_span.clone(),
                    e.field.path(),
                    format!("`with` replaces a name of the spec; `{}` is none", e.key),
                ));
            };
            let sym = n.sym;
            let id = self.formula(&e.field.formula()?, CLAIM_KINDS, locals, CONTEXT)?;
            out.push((sym, id));
        }
        Ok(out)
    }

    /// The definitions (`let`s, signals, outputs, reference signals) that the formula
    /// `text` names, into `out` (a formula that does not parse adds nothing: lowering it
    /// reports the error).
    pub(super) fn mentions_in(&self, text: &str, out: &mut Vec<Sym>) {
        if let Ok(ast) = parse_expr(text) {
            self.mentions_of(&ast, out);
        }
    }

    /// [`Cx::mentions_in`] on a parsed formula.
    fn mentions_of(&self, ast: &Ast, out: &mut Vec<Sym>) {
        ast.for_each_name(&mut |n| {
            let defined = self.ns.names.get(n).filter(|n| match n.kind {
                Kind::ClaimVar => n.def.is_some(),
                k => DEFINED.contains(&k),
            });
            if let Some(n) = defined.filter(|n| !out.contains(&n.sym)) {
                out.push(n.sym);
            }
        });
    }
}

/// The definitions the sides name (`side`), with those that the named `let`s name in turn
/// (`lets`: each let and what its formula names), each once.
pub(super) fn closure(side: Vec<Sym>, lets: &[(Sym, Vec<Sym>)]) -> Vec<Sym> {
    let mut out = side;
    let mut k = 0;
    while let Some(&s) = out.get(k) {
        for n in lets.iter().filter(|l| l.0 == s).flat_map(|l| &l.1) {
            if !out.contains(n) {
                out.push(*n);
            }
        }
        k += 1;
    }
    out
}

/// The kinds of names that stand for a formula of the spec (which may be undefined
/// somewhere).
const DEFINED: [Kind; 4] = [
    Kind::PlantSignal,
    Kind::CtrlSignal,
    Kind::Output,
    Kind::Reference,
];
