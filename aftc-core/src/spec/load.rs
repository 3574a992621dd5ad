//! The loader: spanned TOML → validated [`Spec`]. Every error names the file, line,
//! column and field, and what was expected.

use super::doc::{Field, Fields, Formula};
use super::error::{Source, SpecError};
use super::scope::{Kind, Name, Namespace, View};
use super::*;
use crate::expr::ast::{Ast, AstKind, IntervalAst};
use crate::expr::lower::lower;
use crate::expr::parse::{parse_condition, parse_expr, parse_interval};
use crate::expr::{Function, Graph};
use std::collections::{HashMap, HashSet};

mod claims;
mod faults;
mod figures;
mod fuzzy;
mod items;
mod params;
mod theorems;

use items::Item;

/// The plant's leader inputs (local symbol, leader's name) and the names robots export.
type LeaderInputs = (Vec<(crate::expr::Sym, String)>, Vec<String>);

/// The loader's state: the source, the graph being built and the namespace.
pub(super) struct Cx<'s> {
    pub src: &'s Source,
    pub g: Graph,
    pub ns: Namespace,
}

const TOP: &[&str] = &[
    "meta",
    "formation",
    "params",
    "functions",
    "reference",
    "plant",
    "faults",
    "controller",
    "modes",
    "requires",
    "simulation",
    "figures",
    "claims",
    "theorems",
];

/// Keys of `[plant]`.
const PLANT_KEYS: &[&str] = &["leader", "params", "signals", "states", "frame"];
/// Keys of `[controller]`.
const CTRL_KEYS: &[&str] = &["measures", "signals", "states", "fuzzy", "outputs"];

/// The fields of an optional section.
fn section<'a>(f: Option<&Field<'a>>, keys: &[&str]) -> Result<Option<Fields<'a>>, SpecError> {
    f.map(|f| Fields::new(f, keys)).transpose()
}

/// The field `key` of an optional section.
fn sub<'a>(part: Option<&Fields<'a>>, key: &str) -> Option<Field<'a>> {
    part.and_then(|p| p.get(key))
}

/// Kinds the plant's formulas may use.
const PLANT_KINDS: &[Kind] = &[
    Kind::Time,
    Kind::Param,
    Kind::PlantParam,
    Kind::LeaderInput,
    Kind::PlantState,
    Kind::PlantSignal,
    Kind::FaultChannel,
    Kind::Output,
];
/// Kinds the reference's formulas may use (besides other reference entries).
const REF_KINDS: &[Kind] = &[Kind::Time, Kind::Param];
/// Kinds the controller's formulas may use (plus what it measures).
/// Outputs may use other outputs (sorted with the signals; a cycle is an error).
const CTRL_KINDS: &[Kind] = &[
    Kind::Time,
    Kind::Param,
    Kind::CtrlState,
    Kind::CtrlSignal,
    Kind::Output,
];

pub(super) fn load(source: Source) -> Result<Spec, SpecError> {
    let table = toml::de::DeTable::parse(&source.text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        source.error(
            span,
            "(toml)",
            format!("malformed TOML: {}", e.message().trim()),
        )
    })?;
    let span = table.span();
    let doc = toml::Spanned::new(span, toml::de::DeValue::Table(table.into_inner()));
    let root = Field::root(&doc, &source);
    let top = Fields::new(&root, TOP)?;
    let mut cx = Cx {
        src: &source,
        g: Graph::new(),
        ns: Namespace::default(),
    };
    let t = cx.declare("t", Kind::Time, 0..0, "t")?;
    let (name, title) = meta(&top.req("meta")?)?;
    let (followers, leaders) = match top.get("formation") {
        Some(f) => formation(&f)?,
        None => (vec![1], vec![0]),
    };
    let n = followers.len();
    let mut params = cx.params(top.get("params"), false, n)?;
    let plant_f = top.get("plant");
    let plant = section(plant_f.as_ref(), PLANT_KEYS)?;
    params.extend(cx.params(sub(plant.as_ref(), "params"), true, n)?);
    cx.functions(top.get("functions"))?;
    let reference = cx.reference(top.get("reference"))?;
    let faults = cx.faults(top.get("faults"))?;
    let (leader_inputs, exports) = cx.leader_inputs(sub(plant.as_ref(), "leader"), &reference)?;
    let ctrl = section(top.get("controller").as_ref(), CTRL_KEYS)?;
    let (mut plant_items, mut ctrl_items) = system_items(plant.as_ref(), ctrl.as_ref())?;
    for it in plant_items.iter().chain(ctrl_items.iter()) {
        cx.declare(&it.name, it.kind, it.key_span.clone(), &it.path)?;
    }
    let measured = match &ctrl {
        Some(c) => cx.measures(&c.req("measures")?)?,
        None => Vec::new(),
    };
    // Robots export what their followers read only where some robot follows another.
    if let Some(pf) = plant_f.as_ref().filter(|_| leaders.iter().any(|&l| l != 0)) {
        check_exports(&cx, pf, &exports)?;
    }
    let plant_part = cx.part(&mut plant_items, PLANT_KINDS, None, "the plant")?;
    let frame = cx.frame(sub(plant.as_ref(), "frame"))?;
    let measured_set: HashSet<String> =
        measured.iter().map(|s| cx.g.name(*s).to_string()).collect();
    let ctrl_part = cx.part(
        &mut ctrl_items,
        CTRL_KINDS,
        Some(&measured_set),
        "the controller",
    )?;
    let modes = cx.modes(top.get("modes"), &params)?;
    let requires = cx.requires(top.get("requires"))?;
    let mode_names: Vec<String> = modes.iter().map(|m| m.name.clone()).collect();
    let claims = cx.claims(top.get("claims"), &mode_names)?;
    let theorems = cx.theorems(top.get("theorems"), &mode_names, &claims)?;
    let simulation = simulation(&cx, top.get("simulation"))?;
    let figures = figures::parse(top.get("figures"), &simulation.trace, &modes)?;
    let mut spec = Spec {
        name,
        title,
        source: source.clone(),
        graph: Graph::new(),
        followers,
        leaders,
        params,
        reference,
        leader_inputs,
        exports,
        plant: plant_part,
        frame,
        controller: ctrl_part,
        measures: measured,
        faults,
        modes,
        requires,
        claims,
        theorems,
        simulation,
        figures,
        t,
    };
    spec.graph = cx.g;
    params::validate(&spec)?;
    Ok(spec)
}

/// The signals, states and outputs of `[plant]` and of `[controller]` (with its fuzzy
/// approximators), parsed; none for an absent section.
fn system_items(
    plant: Option<&Fields<'_>>,
    ctrl: Option<&Fields<'_>>,
) -> Result<(Vec<Item>, Vec<Item>), SpecError> {
    let plant_items = match plant {
        Some(p) => items::parse(p, Kind::PlantSignal, Kind::PlantState, None)?,
        None => Vec::new(),
    };
    let mut ctrl_items = match ctrl {
        Some(c) => items::parse(c, Kind::CtrlSignal, Kind::CtrlState, c.get("outputs"))?,
        None => Vec::new(),
    };
    if let Some(fz) = sub(ctrl, "fuzzy") {
        ctrl_items.extend(fuzzy::expand(&fz)?);
    }
    Ok((plant_items, ctrl_items))
}

fn meta(f: &Field<'_>) -> Result<(String, String), SpecError> {
    let m = Fields::new(f, &["name", "title", "source"])?;
    let nf = m.req("name")?;
    let name = nf.str()?.to_string();
    if !is_ident(&name) {
        return Err(nf.error(format!("`{name}` is not a valid name: use letters, digits and `_`, starting with a letter (it names the generated Rust module)")));
    }
    let title = match m.get("title") {
        Some(t) => t.str()?.to_string(),
        None => name.clone(),
    };
    if let Some(s) = m.get("source") {
        s.str()?;
    }
    Ok((name, title))
}

/// Rust keywords that cannot be raw identifiers, and the names of the generated block
/// functions' arguments (`p`, `i`).
const RESERVED: &[&str] = &["self", "Self", "super", "crate", "p", "i"];

/// Why `name` cannot name a parameter, signal, state or output, if it cannot.
fn reserved(name: &str) -> Option<&'static str> {
    match name {
        "pi" | "inf" => Some("it is a constant of the expression language"),
        _ if RESERVED.contains(&name) => Some(
            "it is reserved in generated Rust code (`self`, `Self`, `super`, `crate`, `p`, `i`)",
        ),
        _ if !is_ident(name) => Some("use letters, digits and `_`, starting with a letter"),
        _ => None,
    }
}

/// Names of the functions every generated module defines.
const BLOCK_FUNCTIONS: &[&str] = &[
    "reference",
    "faults",
    "measure",
    "controller",
    "controller_init",
    "plant",
    "plant_init",
];

/// Why `name` cannot name a user function, if it cannot.
fn function_name_problem(ns: &Namespace, name: &str) -> Option<&'static str> {
    if name == "d" || name == super::DOT || crate::expr::Builtin::from_name(name).is_some() {
        return Some("it is a function of the expression language");
    }
    if BLOCK_FUNCTIONS.contains(&name) {
        return Some("generated code defines a function of that name for a block");
    }
    if ns.names.contains_key(name) || ns.functions.contains_key(name) {
        return Some("it is already defined");
    }
    reserved(name)
}

/// Whether `s` is an identifier of the expression language (and of Rust).
pub(super) fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    c.next().is_some_and(|f| f.is_ascii_alphabetic())
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

fn robot_number(f: &Field<'_>, n: f64) -> Result<u32, SpecError> {
    if n.fract() == 0.0 && (0.0..1e6).contains(&n) {
        Ok(n as u32)
    } else {
        Err(f.error(format!(
            "expected a robot number (a whole number ≥ 0), found {n}"
        )))
    }
}

fn formation(f: &Field<'_>) -> Result<(Vec<u32>, Vec<u32>), SpecError> {
    let fm = Fields::new(f, &["followers", "follows"])?;
    let ff = fm.req("followers")?;
    let mut followers = Vec::new();
    for it in ff.items()? {
        let r = robot_number(&it, it.number()?)?;
        if r == 0 {
            return Err(it.error("robot 0 is the reference: it cannot be a follower"));
        }
        if followers.contains(&r) {
            return Err(it.error(format!("robot {r} is listed twice")));
        }
        followers.push(r);
    }
    if followers.is_empty() {
        return Err(ff.error("a formation needs at least one follower"));
    }
    let mut leader_of: HashMap<u32, u32> = HashMap::new();
    let fl = fm.req("follows")?;
    for e in fl.entries()? {
        let r = e.key.parse::<u32>().ok().filter(|r| followers.contains(r));
        let Some(r) = r else {
            return Err(e.field.error(format!(
                "`{}` is not one of the followers {followers:?}",
                e.key
            )));
        };
        let l = robot_number(&e.field, e.field.number()?)?;
        if l != 0 && !followers.contains(&l) {
            return Err(e.field.error(format!(
                "follower {r} follows robot {l}, which does not exist (robots: 0 and {followers:?})"
            )));
        }
        leader_of.insert(r, l);
    }
    if let Some(r) = followers.iter().find(|r| !leader_of.contains_key(r)) {
        return Err(fl.error(format!("follower {r} has no leader: add `{r} = <leader>`")));
    }
    let order = leaders_first(&followers, &leader_of)
        .map_err(|cycle| fl.error(format!("the formation has a cycle: {cycle}")))?;
    let leaders = order.iter().map(|r| leader_of[r]).collect();
    Ok((order, leaders))
}

/// Orders followers so that every leader comes before its followers, or names a cycle.
fn leaders_first(followers: &[u32], leader_of: &HashMap<u32, u32>) -> Result<Vec<u32>, String> {
    let mut order: Vec<u32> = Vec::new();
    while order.len() < followers.len() {
        let ready: Vec<u32> = followers
            .iter()
            .copied()
            .filter(|r| {
                !order.contains(r)
                    && leader_of
                        .get(r)
                        .is_some_and(|&l| l == 0 || order.contains(&l))
            })
            .collect();
        if ready.is_empty() {
            let start = followers
                .iter()
                .copied()
                .find(|r| !order.contains(r))
                .unwrap_or(0);
            return Err(cycle_from(start, leader_of));
        }
        order.extend(ready);
    }
    Ok(order)
}

/// "a follows b follows … follows a", starting the walk at `start`.
fn cycle_from(start: u32, leader_of: &HashMap<u32, u32>) -> String {
    let mut chain = vec![start];
    let mut cur = start;
    while let Some(&l) = leader_of.get(&cur) {
        let seen = chain.contains(&l);
        chain.push(l);
        if seen || chain.len() > leader_of.len() + 1 {
            break;
        }
        cur = l;
    }
    let s: Vec<String> = chain.iter().map(u32::to_string).collect();
    s.join(" follows ")
}

fn check_exports(cx: &Cx<'_>, plant: &Field<'_>, exports: &[String]) -> Result<(), SpecError> {
    for e in exports {
        let ok =
            cx.ns.names.get(e).is_some_and(|n| {
                matches!(n.kind, Kind::PlantState | Kind::PlantSignal | Kind::Output)
            });
        if !ok {
            return Err(plant.error(format!("followers export `{e}` to their own followers (see `plant.leader`), but the plant has no state or signal `{e}` and the controller no output `{e}`")));
        }
    }
    Ok(())
}

impl Cx<'_> {
    /// The located error "`name` cannot name a `what`: `why`" at `span` of `field`, when
    /// there is a `why`.
    fn refuse_name(
        &self,
        name: &str,
        (span, field): (&core::ops::Range<usize>, &Field<'_>),
        what: &str,
        why: Option<impl core::fmt::Display>,
    ) -> Result<(), SpecError> {
        match why {
            Some(why) => Err(self.src.error(
                span.clone(),
                field.path(),
                format!("`{name}` cannot name {what}: {why}"),
            )),
            None => Ok(()),
        }
    }

    /// `[plant.frame]`: the leader's pose (leader inputs, or plant states) as formulas of
    /// what the follower measures, e.g. `x_j = "x + l*cos(theta + psi)"`. The verifier
    /// uses it to write time derivatives of measured signals (`l`, `psi`) in those
    /// quantities.
    fn frame(&mut self, f: Option<Field<'_>>) -> Result<Vec<(Sym, Id)>, SpecError> {
        let Some(f) = f else { return Ok(Vec::new()) };
        let mut out = Vec::new();
        for e in f.entries()? {
            let kind = self.ns.names.get(e.key).map(|n| (n.kind, n.sym));
            let Some((Kind::LeaderInput | Kind::PlantState, sym)) = kind else {
                return Err(self.src.error(
                    e.key_span.clone(),
                    e.field.path(),
                    format!(
                        "`{}` is not a leader input or a plant state: the frame writes those in measured quantities",
                        e.key
                    ),
                ));
            };
            let id = self.formula(&e.field.formula()?, PLANT_KINDS, &[], "the plant's frame")?;
            out.push((sym, id));
        }
        Ok(out)
    }

    /// Adds a name; a name may be defined once.
    pub fn declare(
        &mut self,
        name: &str,
        kind: Kind,
        span: core::ops::Range<usize>,
        field: &str,
    ) -> Result<crate::expr::Sym, SpecError> {
        if let Some(why) = reserved(name) {
            return Err(self.src.error(
                span,
                field,
                format!("`{name}` cannot be a name here: {why}"),
            ));
        }
        if self.ns.functions.contains_key(name) {
            return Err(self.src.error(
                span,
                field,
                format!("`{name}` is already the name of a function"),
            ));
        }
        if let Some(prev) = self.ns.names.get(name) {
            let (line, _) = self.src.line_col(prev.span.start);
            let at = if prev.kind == Kind::Time {
                "built in".to_string()
            } else {
                format!("line {line}")
            };
            let msg = format!(
                "`{name}` is defined twice: as {} ({at}) and as {}",
                prev.kind.describe(),
                kind.describe()
            );
            return Err(self.src.error(span, field, msg));
        }
        let sym = self.g.sym(name);
        self.ns.names.insert(
            name.to_string(),
            Name {
                kind,
                sym,
                span,
                def: None,
            },
        );
        Ok(sym)
    }

    /// Parses and lowers one formula under a view.
    pub fn formula(
        &mut self,
        f: &Formula,
        allowed: &[Kind],
        locals: &[(String, crate::expr::Id)],
        context: &str,
    ) -> Result<crate::expr::Id, SpecError> {
        let ast = parse_expr(&f.text).map_err(|e| f.error(self.src, &e.span, e.message))?;
        self.lower_ast(f, &ast, allowed, None, locals, context)
    }

    /// Lowers a parsed formula under a view.
    pub fn lower_ast(
        &mut self,
        f: &Formula,
        ast: &Ast,
        allowed: &[Kind],
        measured: Option<&HashSet<String>>,
        locals: &[(String, crate::expr::Id)],
        context: &str,
    ) -> Result<crate::expr::Id, SpecError> {
        let view = View {
            ns: &self.ns,
            allowed,
            measured,
            locals,
            context,
        };
        lower(&mut self.g, ast, &view).map_err(|e| f.error(self.src, &e.span, e.message))
    }

    /// Parses and lowers an interval `(lo, hi]`.
    pub fn bound(
        &mut self,
        f: &Formula,
        allowed: &[Kind],
        locals: &[(String, crate::expr::Id)],
        context: &str,
    ) -> Result<Bound, SpecError> {
        let IntervalAst {
            lo,
            hi,
            lo_open,
            hi_open,
        } = parse_interval(&f.text).map_err(|e| f.error(self.src, &e.span, e.message))?;
        let lo = self.lower_ast(f, &lo, allowed, None, locals, context)?;
        let hi = self.lower_ast(f, &hi, allowed, None, locals, context)?;
        Ok(Bound {
            lo,
            hi,
            lo_open,
            hi_open,
            text: f.text.clone(),
        })
    }

    fn functions(&mut self, f: Option<Field<'_>>) -> Result<(), SpecError> {
        let Some(f) = f else { return Ok(()) };
        for e in f.entries()? {
            let ff = Fields::new(&e.field, &["args", "body", "eq", "doc"])?;
            let why = function_name_problem(&self.ns, e.key);
            self.refuse_name(e.key, (&e.key_span, &e.field), "a function", why)?;
            let mut args = Vec::new();
            let mut locals = Vec::new();
            for a in ff.req("args")?.items()? {
                let name = a.str()?;
                if !is_ident(name) || locals.iter().any(|(n, _): &(String, _)| n == name) {
                    return Err(a.error(format!("`{name}` is not a valid, distinct argument name")));
                }
                let language = crate::expr::Constant::from_name(name).is_some()
                    || name == "d"
                    || crate::expr::Builtin::from_name(name).is_some();
                if language {
                    return Err(a.error(format!(
                        "`{name}` cannot name an argument: it is a constant or a function of the expression language"
                    )));
                }
                let sym = self.g.sym(name);
                args.push(sym);
                locals.push((name.to_string(), self.g.var_sym(sym)));
            }
            let body_f = ff.req("body")?.formula()?;
            let body = self.formula(
                &body_f,
                &[],
                &locals,
                &format!("the body of `{}` (it may use only its arguments)", e.key),
            )?;
            let eq = opt_str(ff.get("eq"))?;
            let id = self.g.add_function(Function {
                name: e.key.to_string(),
                args,
                body,
                eq,
                source: body_f.text,
                partials: Vec::new(),
            });
            self.ns.functions.insert(e.key.to_string(), id);
        }
        Ok(())
    }

    /// The reference robot's signals: formulas of `t`, parameters and other entries of
    /// `[reference]` (in any order; a cycle is an error), each lowered with the entries it
    /// uses inlined. In file order.
    fn reference(&mut self, f: Option<Field<'_>>) -> Result<Vec<Def>, SpecError> {
        let Some(f) = f else { return Ok(Vec::new()) };
        let mut entries = Vec::new();
        for e in f.entries()? {
            self.reference_name(e.key, &e.key_span, &e.field)?;
            let (body, eq) = items::body_and_eq(&e.field)?;
            let parsed = items::parse_formula(self.src, body)?;
            let path = e.field.path().to_string();
            let key = e.key.to_string();
            entries.push(Item::new(
                key,
                path,
                Kind::Reference,
                e.key_span,
                eq,
                parsed,
            ));
        }
        self.known_reference_names(&entries)?;
        let mut lowered: Vec<Option<Def>> = vec![None; entries.len()];
        let mut locals: Vec<(String, crate::expr::Id)> = Vec::new();
        for i in items::dependency_order(self.src, &entries)? {
            let it = &entries[i];
            let context = "the reference robot (a formula of `t`, parameters and other `[reference]` entries)";
            let expr = self.lower_ast(&it.body, &it.ast, REF_KINDS, None, &locals, context)?;
            locals.push((it.name.clone(), expr));
            lowered[i] = Some(Def {
                name: it.name.clone(),
                sym: self.g.sym(&it.name),
                expr,
                eq: it.eq.clone(),
                formula: it.body.text.clone(),
                span: it.key_span.clone(),
                domain: None,
                bound: None,
            });
        }
        Ok(lowered.into_iter().flatten().collect())
    }

    /// Checks that every name the reference's formulas use is defined somewhere (an entry
    /// of `[reference]` in particular, wherever it is in the file).
    fn known_reference_names(&self, entries: &[Item]) -> Result<(), SpecError> {
        let entry = |n: &str| entries.iter().any(|e| e.name == n);
        for it in entries {
            let mut names = Vec::new();
            names_in(&it.ast, &mut names);
            let unknown = names.iter().find(|(n, _)| {
                !entry(n)
                    && !self.ns.names.contains_key(n)
                    && crate::expr::Constant::from_name(n).is_none()
            });
            if let Some((n, span)) = unknown {
                let all = entries
                    .iter()
                    .map(|e| e.name.as_str())
                    .chain(self.ns.names.keys().map(String::as_str));
                let message = format!("unknown name `{n}`{}", suggest(n, all));
                return Err(it.body.error(self.src, span, message));
            }
        }
        Ok(())
    }

    /// Checks that a `[reference]` entry may take `name`: not time or a parameter (which
    /// its formulas would then hide), nor a reserved name.
    fn reference_name(
        &self,
        name: &str,
        span: &core::ops::Range<usize>,
        field: &Field<'_>,
    ) -> Result<(), SpecError> {
        let clash = self
            .ns
            .names
            .get(name)
            .filter(|n| REF_KINDS.contains(&n.kind))
            .map(|n| format!("it is already {}", n.kind.describe()));
        let why = reserved(name).map(str::to_string).or(clash);
        self.refuse_name(name, (span, field), "a reference signal", why)
    }

    /// `plant.leader`: what the plant reads of its leader, `local = "leader's name"`.
    fn leader_inputs(
        &mut self,
        f: Option<Field<'_>>,
        reference: &[Def],
    ) -> Result<LeaderInputs, SpecError> {
        let mut inputs = Vec::new();
        let mut exports: Vec<String> = Vec::new();
        let Some(f) = f else {
            return Ok((inputs, exports));
        };
        for e in f.entries()? {
            let remote = e.field.str()?.to_string();
            if !reference.iter().any(|d| d.name == remote) {
                return Err(e.field.error(format!(
                    "the reference robot does not export `{remote}`: add it to `[reference]`"
                )));
            }
            let sym = self.declare(e.key, Kind::LeaderInput, e.key_span.clone(), e.field.path())?;
            inputs.push((sym, remote.clone()));
            if !exports.contains(&remote) {
                exports.push(remote);
            }
        }
        Ok((inputs, exports))
    }

    /// `controller.measures`: plant states and signals, and leader inputs (what the
    /// robot reads of its leader — for a single system, the reference).
    fn measures(&mut self, f: &Field<'_>) -> Result<Vec<crate::expr::Sym>, SpecError> {
        let mut out = Vec::new();
        for it in f.items()? {
            let name = it.str()?;
            let kind = self.ns.names.get(name).map(|n| (n.kind, n.sym));
            match kind {
                Some((Kind::PlantState | Kind::PlantSignal | Kind::LeaderInput, sym)) => {
                    if out.contains(&sym) {
                        return Err(it.error(format!("`{name}` is measured twice")));
                    }
                    out.push(sym);
                }
                _ => {
                    let hint = suggest(name, self.measurable());
                    return Err(it.error(format!(
                        "the controller can measure plant states and signals and what the plant reads of its leader (`plant.leader`); `{name}` is none of them{hint}"
                    )));
                }
            }
        }
        Ok(out)
    }

    /// The names the controller may measure.
    fn measurable(&self) -> impl Iterator<Item = &str> {
        self.ns
            .names
            .iter()
            .filter(|(_, n)| {
                matches!(
                    n.kind,
                    Kind::PlantState | Kind::PlantSignal | Kind::LeaderInput
                )
            })
            .map(|(k, _)| k.as_str())
    }

    fn part(
        &mut self,
        items: &mut [Item],
        allowed: &[Kind],
        measured: Option<&HashSet<String>>,
        context: &str,
    ) -> Result<Part, SpecError> {
        let order = items::dependency_order(self.src, items)?;
        let mut part = Part::default();
        for i in order {
            let it = &items[i];
            let expr = self.lower_item_body(it, allowed, measured, context)?;
            if let Some(n) = self.ns.names.get_mut(&it.name) {
                n.def = Some(expr);
            }
            let def = self.item_def(it, expr, allowed, context)?;
            match it.kind {
                Kind::Output => part.outputs.push(def),
                _ => part.signals.push(def),
            }
        }
        for it in items
            .iter()
            .filter(|it| matches!(it.kind, Kind::PlantState | Kind::CtrlState))
        {
            let rate = self.lower_item_body(it, allowed, measured, context)?;
            let def = self.item_def(it, rate, allowed, context)?;
            let (init_f, init_ast) = it.init.as_ref().ok_or_else(|| {
                self.src
                    .error(it.key_span.clone(), &it.name, "a state needs `init`")
            })?;
            let locals = self.locals(it);
            let init = self.lower_ast(init_f, init_ast, allowed, measured, &locals, context)?;
            part.states.push(State {
                def,
                init,
                init_formula: init_f.text.clone(),
            });
        }
        Ok(part)
    }

    fn lower_item_body(
        &mut self,
        it: &Item,
        allowed: &[Kind],
        measured: Option<&HashSet<String>>,
        context: &str,
    ) -> Result<crate::expr::Id, SpecError> {
        let locals = self.locals(it);
        self.lower_ast(&it.body, &it.ast, allowed, measured, &locals, context)
    }

    fn locals(&mut self, it: &Item) -> Vec<(String, crate::expr::Id)> {
        it.locals
            .iter()
            .map(|(n, target)| (n.clone(), self.g.var(target)))
            .collect()
    }

    fn item_def(
        &mut self,
        it: &Item,
        expr: crate::expr::Id,
        allowed: &[Kind],
        context: &str,
    ) -> Result<Def, SpecError> {
        let b = |f: &Option<Formula>, cx: &mut Self| {
            f.as_ref()
                .map(|f| cx.bound(f, allowed, &[], context))
                .transpose()
        };
        let domain = b(&it.domain, self)?;
        let bound = b(&it.bound, self)?;
        let sym = self.g.sym(&it.name);
        Ok(Def {
            name: it.name.clone(),
            sym,
            expr,
            eq: it.eq.clone(),
            // A template (fuzzy law) reads better with its names bound: print the result.
            formula: if it.locals.is_empty() {
                it.body.text.clone()
            } else {
                self.g.print(expr)
            },
            span: it.key_span.clone(),
            domain,
            bound,
        })
    }

    fn modes(&mut self, f: Option<Field<'_>>, params: &[Param]) -> Result<Vec<Mode>, SpecError> {
        let Some(f) = f else { return Ok(Vec::new()) };
        let mut modes = Vec::new();
        for e in f.entries()? {
            let mut overrides = Vec::new();
            for o in e.field.entries()? {
                let Some(i) = params.iter().position(|p| p.name == o.key) else {
                    let hint = suggest(o.key, params.iter().map(|p| p.name.as_str()));
                    return Err(self.src.error(
                        o.key_span,
                        o.field.path(),
                        format!("no parameter `{}`{hint}", o.key),
                    ));
                };
                overrides.push((i, o.field.number()?));
            }
            modes.push(Mode {
                name: e.key.to_string(),
                overrides,
            });
        }
        Ok(modes)
    }

    fn requires(&mut self, f: Option<Field<'_>>) -> Result<Vec<Require>, SpecError> {
        let Some(f) = f else { return Ok(Vec::new()) };
        let mut out = Vec::new();
        for e in f.entries()? {
            let form = e.field.formula()?;
            let chain = parse_condition(&form.text)
                .map_err(|er| form.error(self.src, &er.span, er.message))?;
            let kinds = [Kind::Param, Kind::PlantParam];
            for c in chain {
                let lhs = self.lower_ast(&form, &c.lhs, &kinds, None, &[], "a requirement")?;
                let rhs = self.lower_ast(&form, &c.rhs, &kinds, None, &[], "a requirement")?;
                out.push(Require {
                    name: e.key.to_string(),
                    lhs,
                    rel: c.rel,
                    rhs,
                    text: form.text.clone(),
                    span: e.field.range(),
                });
            }
        }
        Ok(out)
    }
}

fn simulation(cx: &Cx<'_>, f: Option<Field<'_>>) -> Result<SimDefaults, SpecError> {
    let mut d = SimDefaults {
        t_end: 100.0,
        dt: 1e-3,
        output: 0.01,
        transient: 20.0,
        trace: Vec::new(),
    };
    let Some(f) = f else {
        d.trace = cx
            .ns
            .names
            .iter()
            .filter(|(_, n)| matches!(n.kind, Kind::PlantState | Kind::CtrlState | Kind::Output))
            .map(|(k, _)| k.clone())
            .collect();
        d.trace.sort();
        return Ok(d);
    };
    let s = Fields::new(&f, &["t_end", "dt", "output", "transient", "trace"])?;
    for (key, slot) in [
        ("t_end", &mut d.t_end),
        ("dt", &mut d.dt),
        ("output", &mut d.output),
        ("transient", &mut d.transient),
    ] {
        if let Some(v) = s.get(key) {
            let x = v.number()?;
            if x <= 0.0 && key != "transient" {
                return Err(v.error(format!("`{key}` must be positive (seconds), found {x}")));
            }
            *slot = x;
        }
    }
    for it in s.req("trace")?.items()? {
        let name = it.str()?;
        let traceable = cx.ns.names.get(name).is_some_and(|n| {
            matches!(
                n.kind,
                Kind::PlantState
                    | Kind::PlantSignal
                    | Kind::CtrlState
                    | Kind::CtrlSignal
                    | Kind::Output
            )
        });
        if !traceable {
            let what = match cx.ns.names.get(name) {
                Some(n) => format!("`{name}` is {}, not", n.kind.describe()),
                None => format!("`{name}` is not"),
            };
            let hint = suggest(name, cx.ns.names.keys().map(String::as_str));
            let hint = if cx.ns.names.contains_key(name) {
                String::new()
            } else {
                hint
            };
            return Err(it.error(format!(
                "{what} a state, signal or output of a robot (what a trace records){hint}"
            )));
        }
        d.trace.push(name.to_string());
    }
    Ok(d)
}

/// An optional string field.
pub(super) fn opt_str(f: Option<Field<'_>>) -> Result<Option<String>, SpecError> {
    f.map(|f| f.str().map(str::to_string)).transpose()
}

/// The names an expression's text refers to (not the called functions).
pub(super) fn names_in(ast: &Ast, out: &mut Vec<(String, core::ops::Range<usize>)>) {
    match &ast.kind {
        AstKind::Num(_) => {}
        AstKind::Name(n) => out.push((n.clone(), ast.span.clone())),
        AstKind::Neg(a) => names_in(a, out),
        AstKind::Bin(_, a, b) => {
            names_in(a, out);
            names_in(b, out);
        }
        AstKind::Call { args, .. } => args.iter().for_each(|a| names_in(a, out)),
    }
}
