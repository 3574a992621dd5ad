//! Signals, states and outputs before lowering: their formulas parsed, their dependency
//! order found (a signal is lowered after the signals it uses, so `d(…)` can see through
//! them), cycles reported.

use super::super::doc::{Field, Fields, Formula};
use super::super::error::{Source, SpecError};
use super::super::scope::Kind;
use super::{names_in, opt_str};
use crate::expr::ast::Ast;
use crate::expr::parse::parse_expr;
use core::ops::Range;
use std::collections::HashMap;

/// A signal, state or output with its formulas parsed.
pub struct Item {
    /// Its name.
    pub name: String,
    /// The dotted path of its definition (e.g. `controller.signals.s_l`).
    pub path: String,
    /// What it is.
    pub kind: Kind,
    /// The key's byte range.
    pub key_span: Range<usize>,
    /// Equation number.
    pub eq: Option<String>,
    /// The body (signals, outputs) or rate (states).
    pub body: Formula,
    /// `body`, parsed.
    pub ast: Ast,
    /// A state's initial value, parsed.
    pub init: Option<(Formula, Ast)>,
    /// `domain = "(lo, hi)"`.
    pub domain: Option<Formula>,
    /// `bound = "(lo, hi)"`.
    pub bound: Option<Formula>,
    /// Template names bound to other names (fuzzy laws: `phi` → `phi_3`).
    pub locals: Vec<(String, String)>,
}

impl Item {
    /// An item with a body and nothing else (no `init`, domain, bound or template names).
    pub fn new(
        name: String,
        path: String,
        kind: Kind,
        key_span: Range<usize>,
        eq: Option<String>,
        (body, ast): (Formula, Ast),
    ) -> Item {
        Item {
            name,
            path,
            kind,
            key_span,
            eq,
            body,
            ast,
            init: None,
            domain: None,
            bound: None,
            locals: Vec::new(),
        }
    }
}

/// Parses one formula, locating syntax errors in the file.
pub fn parse_formula(src: &Source, f: Formula) -> Result<(Formula, Ast), SpecError> {
    let ast = parse_expr(&f.text).map_err(|e| f.error(src, &e.span, e.message))?;
    Ok((f, ast))
}

/// A body given as a bare formula or as `{ body = "…", eq = "…" }` (plus `extra` keys).
pub fn body_and_eq(f: &Field<'_>) -> Result<(Formula, Option<String>), SpecError> {
    if f.value.is_table() {
        let t = Fields::new(f, &["body", "eq", "unit", "doc"])?;
        return Ok((t.req("body")?.formula()?, opt_str(t.get("eq"))?));
    }
    Ok((f.formula()?, None))
}

const SIGNAL_KEYS: &[&str] = &["body", "eq", "unit", "doc", "domain", "bound"];
const STATE_KEYS: &[&str] = &["init", "rate", "eq", "unit", "doc", "domain", "bound"];

/// One signal or output entry.
pub fn signal(
    src: &Source,
    key: &str,
    key_span: Range<usize>,
    f: &Field<'_>,
    kind: Kind,
) -> Result<Item, SpecError> {
    let (body, eq, domain, bound) = if f.value.is_table() {
        let t = Fields::new(f, SIGNAL_KEYS)?;
        let fm = |k: &str| t.get(k).map(|x| x.formula()).transpose();
        (
            t.req("body")?.formula()?,
            opt_str(t.get("eq"))?,
            fm("domain")?,
            fm("bound")?,
        )
    } else {
        (f.formula()?, None, None, None)
    };
    let item = Item::new(
        key.to_string(),
        f.path().to_string(),
        kind,
        key_span,
        eq,
        parse_formula(src, body)?,
    );
    Ok(Item {
        domain,
        bound,
        ..item
    })
}

/// One state entry: `{ init, rate, eq }`. A `domain` or `bound` there is an error that
/// says to put it on a signal equal to the state (the simulator checks signals; a state's
/// constraint would otherwise go unchecked).
pub fn state(
    src: &Source,
    key: &str,
    key_span: Range<usize>,
    f: &Field<'_>,
    kind: Kind,
) -> Result<Item, SpecError> {
    let t = Fields::new(f, STATE_KEYS)?;
    for k in ["domain", "bound"] {
        if let Some(c) = t.get(k) {
            let text = c.str().unwrap_or("(lo, hi)");
            return Err(c.error(format!(
                "a state takes no `{k}`: the simulator checks signals; declare one equal to \
                 the state, e.g. `{key}_{k} = {{ body = \"{key}\", {k} = \"{text}\" }}` in \
                 the same part's `signals`"
            )));
        }
    }
    let (body, ast) = parse_formula(src, t.req("rate")?.formula()?)?;
    let init = Some(parse_formula(src, t.req("init")?.formula()?)?);
    let item = Item::new(
        key.to_string(),
        f.path().to_string(),
        kind,
        key_span,
        opt_str(t.get("eq"))?,
        (body, ast),
    );
    Ok(Item { init, ..item })
}

/// The `signals`, `states` (and `outputs`) tables of a part.
pub fn parse(
    part: &Fields<'_>,
    sig: Kind,
    st: Kind,
    outputs: Option<Field<'_>>,
) -> Result<Vec<Item>, SpecError> {
    let mut out = Vec::new();
    let groups = [(part.get("signals"), sig), (outputs, Kind::Output)];
    for (f, kind) in groups {
        let Some(f) = f else { continue };
        for e in f.entries()? {
            out.push(signal(f.src, e.key, e.key_span.clone(), &e.field, kind)?);
        }
    }
    if let Some(f) = part.get("states") {
        for e in f.entries()? {
            out.push(state(f.src, e.key, e.key_span.clone(), &e.field, st)?);
        }
    }
    Ok(out)
}

/// Indices of the signals and outputs of `items` in dependency order.
///
/// # Errors
/// A cycle, reported at its first signal with the whole loop.
pub fn dependency_order(src: &Source, items: &[Item]) -> Result<Vec<usize>, SpecError> {
    let index: HashMap<&str, usize> = items
        .iter()
        .enumerate()
        .filter(|(_, it)| !matches!(it.kind, Kind::PlantState | Kind::CtrlState))
        .map(|(i, it)| (it.name.as_str(), i))
        .collect();
    let deps = |i: usize| {
        let mut names = Vec::new();
        names_in(&items[i].ast, &mut names);
        let mut d: Vec<usize> = names
            .iter()
            .filter_map(|(n, _)| index.get(n.as_str()).copied())
            .collect();
        d.extend(
            items[i]
                .locals
                .iter()
                .filter_map(|(_, target)| index.get(target.as_str()).copied()),
        );
        d
    };
    let mut state = vec![0u8; items.len()]; // 0 new, 1 on the stack, 2 done
    let mut order = Vec::new();
    let mut roots: Vec<usize> = index.values().copied().collect();
    roots.sort_unstable();
    for root in roots {
        visit(root, &deps, &mut state, &mut order, &mut Vec::new()).map_err(|cycle| {
            let names: Vec<&str> = cycle.iter().map(|&i| items[i].name.as_str()).collect();
            let first = &items[cycle[0]];
            src.error(
                first.key_span.clone(),
                &first.path,
                format!(
                    "{} depend on each other in a cycle: {}",
                    what(cycle.iter().map(|&i| items[i].kind)),
                    names.join(" → ")
                ),
            )
        })?;
    }
    Ok(order)
}

/// What a cycle is made of: "signals", "outputs" or "signals and outputs".
fn what(kinds: impl Iterator<Item = Kind>) -> &'static str {
    let (mut out, mut sig) = (false, false);
    for k in kinds {
        if k == Kind::Output {
            out = true;
        } else {
            sig = true;
        }
    }
    match (sig, out) {
        (true, true) => "signals and outputs",
        (false, true) => "outputs",
        _ => "signals",
    }
}

fn visit(
    i: usize,
    deps: &dyn Fn(usize) -> Vec<usize>,
    state: &mut [u8],
    order: &mut Vec<usize>,
    stack: &mut Vec<usize>,
) -> Result<(), Vec<usize>> {
    match state[i] {
        2 => return Ok(()),
        1 => {
            let from = stack.iter().position(|&s| s == i).unwrap_or(0);
            let mut cycle = stack[from..].to_vec();
            cycle.push(i);
            return Err(cycle);
        }
        _ => {}
    }
    state[i] = 1;
    stack.push(i);
    for d in deps(i) {
        visit(d, deps, state, order, stack)?;
    }
    stack.pop();
    state[i] = 2;
    order.push(i);
    Ok(())
}
