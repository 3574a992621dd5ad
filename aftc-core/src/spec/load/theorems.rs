//! `[[theorems]]`: a Lyapunov function, its conclusion along the closed loop, and the proof
//! as a calc chain of steps (see [`super::super::Theorem`]).
//!
//! ```toml
//! [[theorems]]
//! name   = "Theorem 1"
//! expect = "holds"
//! V      = { V1 = "ln(k_b^2/(k_b^2 - z1^2))/2", z2 = "z2^2/2" }   # V: the sum of the terms
//! C      = "0"                                                     # dot(V) <= -C*V + D
//! D      = "0"
//! domain = { t = "[0, 12]", z1 = "(-k_b, k_b)", x1 = "(-k_c, k_c)", x2 = "[-10, 10]" }
//! proof  = [
//!   { rel = "=",  rhs = "-kap_1*z1^2 - kap_2*z2^2" },                # dot(V) = …
//!   { rel = "<=", rhs = "0" },                                       # an inline lemma
//!   { rel = "<=", rhs = "-C*V + D", by = [{ claim = "57", at = { w = "Delta_l/Phi_l" } }] },
//! ]
//! bounds = [{ signal = "z1", level = "V1" }]                          # V1 <= V
//! ```

use super::super::doc::{Field, Fields, Formula};
use super::super::error::SpecError;
use super::super::scope::{Kind, Name};
use super::super::theorem::{LemmaUse, SignalBound, Step, StepRel, Theorem};
use super::super::{Bound, Claim, DOT, Enough, Expect};
use super::claims::{closure, expect};
use super::{Cx, opt_str};
use crate::expr::ast::Rel;
use crate::expr::{Id, Sym};

const KEYS: &[&str] = &[
    "name", "expect", "mode", "V", "C", "D", "domain", "assume", "let", "with", "values", "proof",
    "bounds", "note",
];
const STEP_KEYS: &[&str] = &["eq", "lhs", "rel", "rhs", "by", "note"];
const USE_KEYS: &[&str] = &["claim", "at"];
const BOUND_KEYS: &[&str] = &["signal", "level", "center", "constraint", "note"];
const CONTEXT: &str = "a theorem";

/// What a theorem's formulas may name: anything a claim may.
use super::claims::CLAIM_KINDS as KINDS;

/// The names a theorem gives its Lyapunov function, rate and offset.
const OWN: [&str; 3] = ["V", "C", "D"];

/// A theorem's local names: (name, its expression).
type Locals = Vec<(String, Id)>;

impl Cx<'_> {
    /// The theorems of the spec (`modes`: the spec's mode names; `claims`: the claims a
    /// step may use).
    pub fn theorems(
        &mut self,
        f: Option<Field<'_>>,
        modes: &[String],
        claims: &[Claim],
    ) -> Result<Vec<Theorem>, SpecError> {
        let Some(f) = f else { return Ok(Vec::new()) };
        let dot = self.dot_function();
        self.ns.functions.insert(DOT.to_string(), dot);
        let out = f
            .items()?
            .iter()
            .map(|t| self.theorem(t, modes, claims))
            .collect();
        self.ns.functions.remove(DOT);
        out
    }

    fn theorem(
        &mut self,
        t: &Field<'_>,
        modes: &[String],
        claims: &[Claim],
    ) -> Result<Theorem, SpecError> {
        let tf = Fields::new(t, KEYS)?;
        let name = tf.req("name")?.str()?.to_string();
        let mut locals = self.domain_locals(&tf.req("domain")?)?;
        let domain = self.domain_bounds(&tf.req("domain")?, &locals)?;
        let mut declared: Vec<String> = Vec::new();
        let result = self.theorem_body(t, &tf, name, &mut locals, domain, &mut declared);
        let result = result.and_then(|th| {
            let th = self.with_mode(th, tf.get("mode"), modes)?;
            self.with_steps(th, &tf, &locals, claims)
        });
        for n in declared {
            self.ns.names.remove(&n);
        }
        result
    }

    /// The domain's variables as locals (checked as a claim's are).
    fn domain_locals(&mut self, df: &Field<'_>) -> Result<Locals, SpecError> {
        let mut locals: Locals = Vec::new();
        for e in df.entries()? {
            self.local_name(e.key, &e.key_span, &e.field, &locals)?;
            locals.push((e.key.to_string(), self.g.var(e.key)));
        }
        Ok(locals)
    }

    fn domain_bounds(
        &mut self,
        df: &Field<'_>,
        locals: &Locals,
    ) -> Result<Vec<(Sym, Bound)>, SpecError> {
        let mut domain = Vec::new();
        for e in df.entries()? {
            let b = self.bound(&e.field.formula()?, KINDS, locals, CONTEXT)?;
            domain.push((self.g.sym(e.key), b));
        }
        Ok(domain)
    }

    /// Declares a let `name = id` of the theorem (visible to what follows), into `lets`,
    /// `locals` and `declared`; what its formula names is recorded for the mentions.
    fn theorem_let(
        &mut self,
        (name, span, field): (&str, &core::ops::Range<usize>, &Field<'_>),
        form: &Formula,
        cx: &mut LetCx<'_>,
    ) -> Result<(), SpecError> {
        self.local_name(name, span, field, cx.locals)?;
        let why = self.ns.names.get(name).map(|n| {
            format!(
                "it is {} of the spec (a theorem's own names must be new)",
                n.kind.describe()
            )
        });
        self.refuse_name(name, (span, field), "a theorem's `let`", why)?;
        let id = self.formula(form, KINDS, cx.locals, CONTEXT)?;
        let sym = self.g.sym(name);
        let mut named = Vec::new();
        self.mentions_in(&form.text, &mut named);
        cx.mentions.push((sym, named));
        self.ns.names.insert(
            name.to_string(),
            Name {
                kind: Kind::ClaimVar,
                sym,
                span: span.clone(),
                def: Some(id),
            },
        );
        cx.declared.push(name.to_string());
        cx.lets.push((sym, id));
        cx.locals.push((name.to_string(), self.g.var_sym(sym)));
        Ok(())
    }

    /// Everything but the mode and the steps.
    fn theorem_body(
        &mut self,
        t: &Field<'_>,
        tf: &Fields<'_>,
        name: String,
        locals: &mut Locals,
        domain: Vec<(Sym, Bound)>,
        declared: &mut Vec<String>,
    ) -> Result<Theorem, SpecError> {
        let mut lets = Vec::new();
        let mut mentions = Vec::new();
        let mut cx = LetCx {
            lets: &mut lets,
            locals,
            declared,
            mentions: &mut mentions,
        };
        if let Some(lf) = tf.get("let") {
            for e in lf.entries()? {
                let form = e.field.formula()?;
                self.theorem_let((e.key, &e.key_span, &e.field), &form, &mut cx)?;
            }
        }
        let terms = self.terms(&tf.req("V")?, cx.locals)?;
        let v_form = sum_formula(&tf.req("V")?, &terms);
        let vf = tf.req("V")?;
        self.theorem_let(("V", &vf.range(), &vf), &v_form, &mut cx)?;
        for key in ["C", "D"] {
            let f = tf.req(key)?;
            self.theorem_let((key, &f.range(), &f), &f.formula()?, &mut cx)?;
        }
        let syms: Vec<Sym> = OWN.iter().map(|n| self.g.sym(n)).collect();
        // Every step is undefined where a `let` of the theorem is (V's terms among them).
        let all_lets: Vec<Sym> = cx.lets.iter().map(|l| l.0).collect();
        let with = self.with(tf.get("with"), cx.locals)?;
        let assume = self.assumptions(tf.get("assume"), cx.locals)?;
        let values = self.values(tf.get("values"), &domain)?;
        let bounds = self.signal_bounds(tf.get("bounds"), cx.locals, &domain)?;
        let (lhs, rhs, text) = self.conclusion(t, cx.locals)?;
        let base = Claim {
            eq: Some(name.clone()),
            name: name.clone(),
            expect: Expect::Holds,
            enough: Enough::Certified,
            budget: Default::default(),
            lhs,
            rel: Rel::Le,
            rhs,
            domain,
            assume,
            lets,
            with,
            mentions: closure(all_lets, &mentions),
            mode: None,
            text,
            note: String::new(),
            span: t.range(),
        };
        Ok(Theorem {
            name,
            expect: expect(tf.get("expect"))?,
            terms,
            v: syms[0],
            c: syms[1],
            d: syms[2],
            base,
            steps: Vec::new(),
            values,
            bounds,
            note: opt_str(tf.get("note"))?.unwrap_or_default(),
            span: t.range(),
        })
    }

    /// `V = { name = "formula", … }`: the terms, each lowered.
    fn terms(
        &mut self,
        vf: &Field<'_>,
        locals: &Locals,
    ) -> Result<Vec<(String, Id, String)>, SpecError> {
        let mut out = Vec::new();
        for e in vf.entries()? {
            let form = e.field.formula()?;
            let id = self.formula(&form, KINDS, locals, CONTEXT)?;
            out.push((e.key.to_string(), id, form.text));
        }
        if out.is_empty() {
            return Err(vf.error("`V` needs at least one term: `V = { name = \"formula\" }`"));
        }
        Ok(out)
    }

    /// `dot(V)` and `-C*V + D`, lowered, with the text `dot(V) <= -C*V + D`.
    fn conclusion(
        &mut self,
        t: &Field<'_>,
        locals: &Locals,
    ) -> Result<(Id, Id, String), SpecError> {
        let (lt, rt) = ("dot(V)", "-C*V + D");
        let at = |text: &str| Formula {
            text: text.to_string(),
            offset: None,
            field: t.path().to_string(),
            whole: t.range(),
        };
        let lhs = self.formula(&at(lt), KINDS, locals, CONTEXT)?;
        let rhs = self.formula(&at(rt), KINDS, locals, CONTEXT)?;
        Ok((lhs, rhs, format!("{lt} <= {rt}")))
    }

    /// `assume = ["abs(v_j) <= vbar", …]`: each link of each chain.
    fn assumptions(
        &mut self,
        f: Option<Field<'_>>,
        locals: &Locals,
    ) -> Result<Vec<(Id, Rel, Id)>, SpecError> {
        let Some(af) = f else { return Ok(Vec::new()) };
        let mut out = Vec::new();
        for a in af.items()? {
            let form = a.formula()?;
            let chain = crate::expr::parse::parse_condition(&form.text)
                .map_err(|e| form.error(self.src, &e.span, e.message))?;
            for c in chain {
                let l = self.lower_ast(&form, &c.lhs, KINDS, None, locals, CONTEXT)?;
                let r = self.lower_ast(&form, &c.rhs, KINDS, None, locals, CONTEXT)?;
                out.push((l, c.rel, r));
            }
        }
        Ok(out)
    }

    /// `values = { vbar = "1.2" }`: the scenario's values of the theorem's own variables,
    /// formulas of the parameters.
    fn values(
        &mut self,
        f: Option<Field<'_>>,
        domain: &[(Sym, Bound)],
    ) -> Result<Vec<(Sym, Id, String)>, SpecError> {
        let Some(f) = f else { return Ok(Vec::new()) };
        let mut out = Vec::new();
        for e in f.entries()? {
            let sym = self
                .g
                .lookup(e.key)
                .filter(|s| domain.iter().any(|d| d.0 == *s));
            let Some(sym) = sym.filter(|_| !self.ns.names.contains_key(e.key)) else {
                return Err(self.src.error(
                    e.key_span.clone(),
                    e.field.path(),
                    format!(
                        "`{}` is not one of the theorem's own variables (a domain variable that is no name of the spec)",
                        e.key
                    ),
                ));
            };
            let form = e.field.formula()?;
            let kinds = [Kind::Param, Kind::PlantParam];
            let id = self.formula(&form, &kinds, &[], "a theorem's value")?;
            out.push((sym, id, form.text));
        }
        Ok(out)
    }

    /// `bounds = [{ signal = "s_l", level = "B_l^2/2" }, …]`.
    fn signal_bounds(
        &mut self,
        f: Option<Field<'_>>,
        locals: &Locals,
        domain: &[(Sym, Bound)],
    ) -> Result<Vec<SignalBound>, SpecError> {
        let Some(f) = f else { return Ok(Vec::new()) };
        let mut out = Vec::new();
        for b in f.items()? {
            let bf = Fields::new(&b, BOUND_KEYS)?;
            let sf = bf.req("signal")?;
            let name = sf.str()?;
            let sym = self
                .g
                .lookup(name)
                .filter(|s| domain.iter().any(|d| d.0 == *s));
            let Some(signal) = sym else {
                return Err(sf.error(format!(
                    "`{name}` is not a variable of the theorem's domain"
                )));
            };
            let side = |cx: &mut Self, f: Field<'_>| -> Result<(Id, String), SpecError> {
                let form = f.formula()?;
                Ok((cx.formula(&form, KINDS, locals, CONTEXT)?, form.text))
            };
            let level = side(self, bf.req("level")?)?;
            let center = match bf.get("center") {
                Some(c) => side(self, c)?,
                None => (self.g.int(0), "0".into()),
            };
            // `(x − c) ∂level/∂x`: level grows away from its centre where this is >= 0.
            let growth = Formula {
                text: format!("(({name}) - ({}))*d({}, {name})", center.1, level.1),
                offset: None,
                field: b.path().to_string(),
                whole: b.range(),
            };
            let growth = self.formula(&growth, KINDS, locals, CONTEXT)?;
            let constraint = match bf.get("constraint") {
                Some(c) => Some(self.bound(&c.formula()?, KINDS, locals, CONTEXT)?),
                None => None,
            };
            out.push(SignalBound {
                signal,
                level,
                center,
                growth,
                constraint,
                note: opt_str(bf.get("note"))?.unwrap_or_default(),
                span: b.range(),
            });
        }
        Ok(out)
    }

    fn with_mode(
        &mut self,
        mut th: Theorem,
        f: Option<Field<'_>>,
        modes: &[String],
    ) -> Result<Theorem, SpecError> {
        let Some(m) = f else { return Ok(th) };
        let name = m.str()?;
        if !modes.iter().any(|x| x == name) {
            return Err(m.error(format!(
                "no mode `{name}` in `[modes]`{}",
                super::super::suggest(name, modes.iter().map(String::as_str))
            )));
        }
        th.base.mode = Some(name.to_string());
        Ok(th)
    }

    /// The proof's steps, checked to read as a chain.
    fn with_steps(
        &mut self,
        mut th: Theorem,
        tf: &Fields<'_>,
        locals: &Locals,
        claims: &[Claim],
    ) -> Result<Theorem, SpecError> {
        let pf = tf.req("proof")?;
        let items = pf.items()?;
        if items.is_empty() {
            return Err(pf.error("a proof needs at least one step"));
        }
        for s in &items {
            let step = self.step(s, locals, claims, &th)?;
            th.steps.push(step);
        }
        Ok(th)
    }

    fn step(
        &mut self,
        s: &Field<'_>,
        locals: &Locals,
        claims: &[Claim],
        th: &Theorem,
    ) -> Result<Step, SpecError> {
        let sf = Fields::new(s, STEP_KEYS)?;
        let rel = step_rel(&sf.req("rel")?)?;
        let mut mentions = th.base.mentions.clone();
        let mut side = |cx: &mut Self, f: Field<'_>| -> Result<(Id, String), SpecError> {
            let form = f.formula()?;
            let id = cx.formula(&form, KINDS, locals, CONTEXT)?;
            cx.mentions_in(&form.text, &mut mentions);
            Ok((id, form.text))
        };
        let lhs = sf.get("lhs").map(|f| side(self, f)).transpose()?;
        let rhs = side(self, sf.req("rhs")?)?;
        let by = match sf.get("by") {
            None => Vec::new(),
            Some(b) => self.lemma_uses(&b, locals, claims, th)?,
        };
        if rel == StepRel::Eq && !by.is_empty() {
            return Err(
                s.error("an identity (`rel = \"=\"`) is proven as stated: it takes no `by`")
            );
        }
        Ok(Step {
            eq: opt_str(sf.get("eq"))?,
            lhs,
            rel,
            rhs,
            by,
            mentions,
            note: opt_str(sf.get("note"))?.unwrap_or_default(),
            span: s.range(),
        })
    }

    /// `by = ["57", { claim = "44", at = { s = "s_l" } }]`.
    fn lemma_uses(
        &mut self,
        f: &Field<'_>,
        locals: &Locals,
        claims: &[Claim],
        th: &Theorem,
    ) -> Result<Vec<LemmaUse>, SpecError> {
        let mut out = Vec::new();
        for u in f.items()? {
            let (cf, at) = match u.value.as_str() {
                Some(_) => (u.clone(), None),
                None => {
                    let uf = Fields::new(&u, USE_KEYS)?;
                    (uf.req("claim")?, uf.get("at"))
                }
            };
            let k = find_claim(&cf, claims)?;
            let c = &claims[k];
            lemma_fits(&u, c, th)?;
            let (at, text) = self.lemma_at(at, c, locals, &u)?;
            out.push(LemmaUse {
                claim: k,
                at,
                text,
                span: u.range(),
            });
        }
        Ok(out)
    }

    /// The claim's variables at the theorem's point: those of `at`, and the others by the
    /// same name.
    fn lemma_at(
        &mut self,
        at: Option<Field<'_>>,
        c: &Claim,
        locals: &Locals,
        u: &Field<'_>,
    ) -> Result<(Vec<(Sym, Id)>, String), SpecError> {
        let mut given: Vec<(Sym, Id)> = Vec::new();
        let mut text = Vec::new();
        for e in at.map(|a| a.entries()).transpose()?.unwrap_or_default() {
            let sym = self
                .g
                .lookup(e.key)
                .filter(|s| c.domain.iter().any(|d| d.0 == *s));
            let Some(sym) = sym else {
                return Err(self.src.error(
                    e.key_span.clone(),
                    e.field.path(),
                    format!(
                        "`{}` is not a variable of claim `{}`'s domain",
                        e.key, c.name
                    ),
                ));
            };
            let form = e.field.formula()?;
            let id = self.formula(&form, KINDS, locals, CONTEXT)?;
            text.push(format!("{} = {}", e.key, form.text));
            given.push((sym, id));
        }
        for (s, _) in &c.domain {
            if given.iter().any(|g| g.0 == *s) {
                continue;
            }
            let name = self.g.name(*s).to_string();
            let known = locals.iter().any(|(n, _)| *n == name) || self.ns.names.contains_key(&name);
            if !known {
                return Err(u.error(format!(
                    "claim `{}`'s variable `{name}` has no value here: give it in `at` (the theorem has no name `{name}`)",
                    c.name
                )));
            }
            let id = self.g.var_sym(*s);
            given.push((*s, id));
        }
        if has_dot(&self.g, &[c.lhs, c.rhs]) && given.iter().any(|&(s, id)| id != self.g.var_sym(s))
        {
            return Err(u.error(format!(
                "claim `{}` takes `dot()` along the closed loop: it is used as stated (no `at` that moves its variables)",
                c.name
            )));
        }
        Ok((given, text.join(", ")))
    }
}

/// Whether `roots` take `dot()` somewhere.
fn has_dot(g: &crate::expr::Graph, roots: &[Id]) -> bool {
    let mut todo = roots.to_vec();
    let mut seen = std::collections::HashSet::new();
    while let Some(e) = todo.pop() {
        if !seen.insert(e) {
            continue;
        }
        if let crate::expr::Node::Call(crate::expr::Callee::User(f), _) = g.node(e) {
            if g.function(*f).name == DOT {
                return true;
            }
        }
        todo.extend(g.children(e));
    }
    false
}

/// What [`Cx::theorem_let`] adds to.
struct LetCx<'a> {
    lets: &'a mut Vec<(Sym, Id)>,
    locals: &'a mut Locals,
    declared: &'a mut Vec<String>,
    mentions: &'a mut Vec<(Sym, Vec<Sym>)>,
}

/// `V`'s formula: the sum of its terms, each in parentheses.
fn sum_formula(vf: &Field<'_>, terms: &[(String, Id, String)]) -> Formula {
    let text = terms
        .iter()
        .map(|(_, _, t)| format!("({t})"))
        .collect::<Vec<_>>()
        .join(" + ");
    Formula {
        text,
        offset: None,
        field: vf.path().to_string(),
        whole: vf.range(),
    }
}

fn step_rel(f: &Field<'_>) -> Result<StepRel, SpecError> {
    match f.str()? {
        "=" => Ok(StepRel::Eq),
        "<=" => Ok(StepRel::Le),
        "<" => Ok(StepRel::Lt),
        other => Err(f.error(format!(
            "expected `=`, `<=` or `<` (a chain towards `dot(V) <= -C*V + D`), found `{other}`"
        ))),
    }
}

/// The claim `f` names: by its name, or by its `eq` where one claim has it.
fn find_claim(f: &Field<'_>, claims: &[Claim]) -> Result<usize, SpecError> {
    let key = f.str()?;
    if let Some(k) = claims.iter().position(|c| c.name == key) {
        return Ok(k);
    }
    let by_eq: Vec<usize> = (0..claims.len())
        .filter(|&k| claims[k].eq.as_deref() == Some(key))
        .collect();
    match by_eq.as_slice() {
        [k] => Ok(*k),
        [] => Err(f.error(format!(
            "no claim named `{key}`{}",
            super::super::suggest(key, claims.iter().map(|c| c.name.as_str()))
        ))),
        many => {
            let names: Vec<String> = many
                .iter()
                .map(|&k| format!("`{}`", claims[k].name))
                .collect();
            Err(f.error(format!(
                "{} claims have eq `{key}`: name one of {}",
                many.len(),
                names.join(", ")
            )))
        }
    }
}

/// A claim a theorem may use: no `with`, or the theorem's (a claim with another holds only
/// where that is met), and the theorem's mode or none.
fn lemma_fits(u: &Field<'_>, c: &Claim, th: &Theorem) -> Result<(), SpecError> {
    let same_with =
        c.with.len() == th.base.with.len() && c.with.iter().all(|w| th.base.with.contains(w));
    if !c.with.is_empty() && !same_with {
        return Err(u.error(format!(
            "claim `{}` has another `with` than the theorem: it holds only where that is met, so it cannot be this step's lemma; state the step inline",
            c.name
        )));
    }
    if c.mode.is_some() && c.mode != th.base.mode {
        return Err(u.error(format!(
            "claim `{}` is stated in mode `{}`, the theorem in {}",
            c.name,
            c.mode.as_deref().unwrap_or_default(),
            th.base
                .mode
                .as_deref()
                .map_or("none".into(), |m| format!("mode `{m}`"))
        )));
    }
    Ok(())
}
