//! A claim over the spec's own closed loop: the claim names the spec's signals, states and
//! parameters, and `dot(e)` is the total time derivative of `e` along the closed loop. The
//! derivation, for each side (and each domain end and assumption):
//!
//! 1. `dot(e)`: the chain rule through every state (its rate from the plant or the
//!    controller), explicit time and the leader's inputs (their rates from the leader's
//!    kinematics: the plant's own rates, read for the leader), going through the spec's
//!    definitions (`l̇` from the geometry); a quantity whose rate nobody knows (a fault
//!    channel, the leader's `θ̇_j`) becomes the claim variable `dot_<name>`;
//! 2. `with`: the claim's substitutions (`v = alpha_v` for a backstepping step), repeated
//!    after step 4 where an inlined value brings a substituted name back;
//! 3. a spec signal that is a domain variable stays a variable: where its own definition
//!    appears (as the derivative of `sqrt` brings `l`'s back) it is folded to the variable;
//! 4. every other signal, output, `let` and user function is inlined, parameters take
//!    their exact values (the claim's `mode`'s);
//! 5. `[plant.frame]` writes the leader's pose in measured quantities (`x_j = x + l cos(θ
//!    + ψ)`), and the result is simplified (the follower's `x`, `y` cancel).
//!
//! What is left must be the claim's domain variables; [`derive`] names any other.

use super::inline::{free_symbols, substitute};
use aftc_core::diff::diff;
use aftc_core::expr::{Callee, Graph, Id, Node, Sym};
use aftc_core::spec::{Claim, Spec};
use std::collections::{HashMap, HashSet};

/// The spec's closed loop, as the derivation needs it.
pub struct Model {
    /// Definitions of signals, outputs and the claim's lets.
    defs: HashMap<Sym, Id>,
    /// Inlined values: every definition but the frozen ones, and the exact parameters.
    inline: HashMap<Sym, Id>,
    /// Rates of the states, time and the leader's inputs.
    rates: HashMap<Sym, Id>,
    /// Inputs whose rate is unknown (fault channels, the leader's other inputs).
    unknown_rate: HashSet<Sym>,
    /// Frozen definitions (node → variable).
    refold: HashMap<Id, Id>,
    /// `[plant.frame]`.
    frame: HashMap<Sym, Id>,
    /// The claim's `with`.
    with: HashMap<Sym, Id>,
    /// Domain variables eliminated: value in the others (see [`Model::eliminations`]).
    elim: HashMap<Sym, Id>,
}

/// A domain variable written in the others, because the spec defines another domain
/// variable from it (`l = l_d + Φ_l s_l` when both `s_l` and `l` are variables).
#[derive(Clone, Debug)]
pub struct Elimination {
    /// The eliminated variable (`l`).
    pub var: Sym,
    /// Its value in the remaining variables.
    pub value: Id,
    /// The variable whose definition gives it (`s_l`).
    pub by: Sym,
}

impl Model {
    /// The model of `spec` for `claim`, whose domain variables are `frozen`, with the
    /// parameters' exact values `params`.
    pub fn new(
        g: &mut Graph,
        spec: &Spec,
        claim: &Claim,
        frozen: &[Sym],
        params: &HashMap<Sym, Id>,
    ) -> Model {
        let parts = [&spec.plant, &spec.controller];
        let signal_defs = parts
            .iter()
            .flat_map(|p| p.signals.iter().chain(&p.outputs))
            .map(|d| (d.sym, d.expr));
        let defs: HashMap<Sym, Id> = signal_defs.chain(claim.lets.iter().copied()).collect();
        let mut rates: HashMap<Sym, Id> = parts
            .iter()
            .flat_map(|p| &p.states)
            .map(|s| (s.def.sym, s.def.expr))
            .collect();
        rates.insert(spec.t, g.int(1));
        leader_rates(g, spec, &mut rates);
        let refold = frozen
            .iter()
            .filter_map(|&s| defs.get(&s).map(|&d| (d, g.var_sym(s))))
            .collect();
        let unknown_rate = spec
            .faults
            .channels
            .iter()
            .map(|c| c.sym)
            .chain(spec.leader_inputs.iter().map(|(l, _)| *l))
            .filter(|s| !rates.contains_key(s))
            .collect();
        let mut m = Model {
            defs,
            inline: HashMap::new(),
            rates,
            unknown_rate,
            refold,
            frame: HashMap::new(),
            with: HashMap::new(),
            elim: HashMap::new(),
        };
        // A `with` value is read along the closed loop too (its `dot()` taken).
        let with: Vec<(Sym, Id)> = (claim.with.iter())
            .map(|&(s, v)| (s, m.dots(g, v, &mut HashMap::new())))
            .collect();
        m.with = with.into_iter().collect();
        let (fixed, inline) = inlined(g, &m.defs, &m.with, frozen, params);
        m.inline = inline;
        m.frame = (spec.frame.iter())
            .map(|&(s, e)| (s, substitute(g, e, &fixed)))
            .collect();
        m
    }

    /// Eliminates the domain variables that others determine: where the spec defines a
    /// domain variable `s` from other domain variables, parameters and time only (`s_l =
    /// (l − l_d(t))/Φ_l(t)`), the two are not independent, and the first of them that
    /// `s`'s definition is affine in (`l`) is written in the rest (`l = l_d + Φ_l s_l`).
    /// Without this, the claim would range over points no trajectory reaches.
    ///
    /// # Errors
    /// When such a definition is affine in none of the variables it uses.
    pub fn eliminate(
        &mut self,
        g: &mut Graph,
        dom: &[Sym],
        is_param: &dyn Fn(Sym) -> bool,
    ) -> Result<Vec<Elimination>, String> {
        let mut out: Vec<Elimination> = Vec::new();
        for &s in dom {
            let Some(&def) = self.defs.get(&s) else {
                continue;
            };
            let d = substitute(g, def, &self.inline);
            let d = substitute(g, d, &self.elim);
            let leaves = free_symbols(g, &[d]);
            let vars: Vec<Sym> = dom.iter().copied().filter(|q| leaves.contains(q)).collect();
            if vars.is_empty() || leaves.iter().any(|&q| !dom.contains(&q) && !is_param(q)) {
                continue;
            }
            let solved = vars
                .iter()
                .find_map(|&q| solve_affine(g, d, s, q).map(|v| (q, v)));
            let Some((q, value)) = solved else {
                let names: Vec<&str> = vars.iter().map(|&q| g.name(q)).collect();
                return Err(format!(
                    "`{}` is defined from the domain variables {}, so they are not independent, and its definition is affine in none of them: drop `{}` or them from `domain`",
                    g.name(s),
                    names
                        .iter()
                        .map(|n| format!("`{n}`"))
                        .collect::<Vec<_>>()
                        .join(", "),
                    g.name(s)
                ));
            };
            let one = HashMap::from([(q, value)]);
            for v in self.elim.values_mut() {
                *v = substitute(g, *v, &one);
            }
            self.elim.insert(q, value);
            out.push(Elimination {
                var: q,
                value,
                by: s,
            });
        }
        for e in &mut out {
            e.value = self.elim[&e.var];
        }
        Ok(out)
    }

    /// `e` derived (see the module doc).
    pub fn derive(&self, g: &mut Graph, e: Id) -> Id {
        let e = self.dots(g, e, &mut HashMap::new());
        let e = replace_nodes(g, e, &self.refold, &mut HashMap::new());
        let e = substitute(g, e, &self.inline);
        let e = substitute(g, e, &self.frame);
        let e = substitute(g, e, &self.elim);
        g.simplify(e)
    }

    /// A `with` name whose value leads back to it, through other `with` entries and the
    /// spec's definitions (`with = { u = "p", q = "u" }` with the signal `p = q + 1`): its
    /// substitutions cannot end, and which of them wins would be arbitrary.
    pub fn with_cycle(&self, g: &Graph) -> Option<Sym> {
        let mut keys: Vec<Sym> = self.with.keys().copied().collect();
        keys.sort_by_key(|&s| g.name(s).to_string());
        keys.into_iter().find(|&k| {
            let mut reached = HashSet::new();
            let mut todo = vec![k];
            while let Some(j) = todo.pop() {
                for n in self.with_names_in(g, self.with[&j]) {
                    if n == k {
                        return true;
                    }
                    if reached.insert(n) {
                        todo.push(n);
                    }
                }
            }
            false
        })
    }

    /// The `with` names that `e` reads, directly or through the definitions it inlines (a
    /// `with` name is not inlined: its `with` value stands for it).
    fn with_names_in(&self, g: &Graph, e: Id) -> HashSet<Sym> {
        let (mut out, mut seen) = (HashSet::new(), HashSet::new());
        let mut todo = vec![e];
        while let Some(e) = todo.pop() {
            for s in free_symbols(g, &[e]) {
                if self.with.contains_key(&s) {
                    out.insert(s);
                } else if let Some(&body) = self.defs.get(&s).filter(|_| seen.insert(s)) {
                    todo.push(body);
                }
            }
        }
        out
    }

    /// `e` with every `dot(x)` replaced by the total derivative of `x`.
    fn dots(&self, g: &mut Graph, e: Id, memo: &mut HashMap<Id, Id>) -> Id {
        if let Some(&r) = memo.get(&e) {
            return r;
        }
        let r = match g.node(e).clone() {
            Node::Call(Callee::User(f), args) if g.function(f).name == aftc_core::spec::DOT => {
                let inner = self.dots(g, args[0], memo);
                self.total_derivative(g, inner)
            }
            _ => g.map_children(e, &mut |g, c| self.dots(g, c, memo)),
        };
        memo.insert(e, r);
        r
    }

    /// `Σ_q ∂e/∂q · q̇` over the leaves `e` reaches through the definitions.
    fn total_derivative(&self, g: &mut Graph, e: Id) -> Id {
        let defs = |s: Sym| self.defs.get(&s).copied();
        let mut sum = g.int(0);
        for q in self.leaves(g, e) {
            let rate = match self.rates.get(&q) {
                Some(&r) => r,
                None if self.unknown_rate.contains(&q) => {
                    let name = format!("dot_{}", g.name(q));
                    g.var(&name)
                }
                // Parameters and the claim's own variables are constant in time.
                None => continue,
            };
            let d = diff(g, e, q, &defs);
            let term = g.mul(d, rate);
            sum = g.add(sum, term);
        }
        g.simplify(sum)
    }

    /// The leaves of `e` and of the definitions it reaches, without definitions themselves.
    fn leaves(&self, g: &Graph, e: Id) -> Vec<Sym> {
        let mut out = Vec::new();
        let mut seen = HashSet::new();
        let mut todo = vec![e];
        while let Some(x) = todo.pop() {
            for s in free_symbols(g, &[x]) {
                if !seen.insert(s) {
                    continue;
                }
                match self.defs.get(&s) {
                    Some(&d) => todo.push(d),
                    None => out.push(s),
                }
            }
        }
        out
    }
}

/// `q` from `s = d`, when `d = a + b q` with `a`, `b` free of `q`: `(s − a)/b`.
fn solve_affine(g: &mut Graph, d: Id, s: Sym, q: Sym) -> Option<Id> {
    let none = |_: Sym| None;
    let b = diff(g, d, q, &none);
    let b = g.simplify(b);
    if free_symbols(g, &[b]).contains(&q) {
        return None;
    }
    let bq = {
        let qv = g.var_sym(q);
        g.mul(b, qv)
    };
    let a = g.sub(d, bq);
    let mut a = g.simplify(a);
    if free_symbols(g, &[a]).contains(&q) {
        // The simplifier did not cancel `q`: `a` is `d` at `q = 0`, `d` being affine.
        let zero = HashMap::from([(q, g.int(0))]);
        let at0 = substitute(g, d, &zero);
        a = g.simplify(at0);
    }
    let sv = g.var_sym(s);
    let num = g.sub(sv, a);
    let v = g.div(num, b);
    Some(g.simplify(v))
}

/// The rates of the leader's inputs: the plant's rate of the exported state, read for the
/// leader (see [`read_for_leader`]), where it can be.
fn leader_rates(g: &mut Graph, spec: &Spec, rates: &mut HashMap<Sym, Id>) {
    let by_remote: HashMap<String, Sym> = spec
        .leader_inputs
        .iter()
        .map(|(local, remote)| (remote.clone(), *local))
        .collect();
    for (local, remote) in &spec.leader_inputs {
        let state = spec.plant.states.iter().find(|s| s.def.name == *remote);
        let Some(state) = state else { continue };
        if let Some(r) = read_for_leader(g, spec, state.def.expr, &by_remote) {
            rates.insert(*local, r);
        }
    }
}

/// `e`, a formula of the follower's plant, as it reads for the leader's plant: each name
/// the leader exports by the follower's name for it (`v` → `v_j`, be it the leader's
/// state, plant signal or commanded speed), `t` and the parameters that have one value
/// for every robot as they are, and the plant's other signals through their definitions;
/// `None` where it needs anything else of the leader (its faults, a parameter of its own).
fn read_for_leader(
    g: &mut Graph,
    spec: &Spec,
    e: Id,
    by_remote: &HashMap<String, Sym>,
) -> Option<Id> {
    let mut map = HashMap::new();
    for s in free_symbols(g, &[e]) {
        let value = if let Some(&local) = by_remote.get(g.name(s)) {
            g.var_sym(local)
        } else if s == spec.t || uniform_parameter(spec, s) {
            continue;
        } else {
            let def = spec.plant.signals.iter().find(|d| d.sym == s)?;
            read_for_leader(g, spec, def.expr, by_remote)?
        };
        map.insert(s, value);
    }
    Some(substitute(g, e, &map))
}

/// Whether `s` is a parameter with one formula for every robot (so the leader's is the
/// follower's).
fn uniform_parameter(spec: &Spec, s: Sym) -> bool {
    spec.params
        .iter()
        .find(|p| p.sym == s)
        .is_some_and(|p| p.values.windows(2).all(|w| w[0] == w[1]))
}

/// What the derivation substitutes, as `(fixed, inline)`: `fixed` holds the parameters'
/// exact values and the claim's `with` entries, `inline` those and every definition but
/// the frozen ones. Each value has the names it uses substituted in turn, whatever the
/// order of the definitions (a plant signal may be a controller output, `v = u_v`): a
/// `with` entry reaches every place its name occurs, the definitions that use it included,
/// and replaces a parameter's value or a definition's formula.
fn inlined(
    g: &mut Graph,
    defs: &HashMap<Sym, Id>,
    with: &HashMap<Sym, Id>,
    frozen: &[Sym],
    params: &HashMap<Sym, Id>,
) -> (HashMap<Sym, Id>, HashMap<Sym, Id>) {
    let mut r = Resolver {
        defs,
        with,
        frozen,
        params,
        map: HashMap::new(),
        open: HashSet::new(),
    };
    let fixed_names: Vec<Sym> = params.keys().chain(with.keys()).copied().collect();
    for &s in &fixed_names {
        r.resolve(g, s);
    }
    let fixed = (fixed_names.iter())
        .filter_map(|s| r.map.get(s).map(|&v| (*s, v)))
        .collect();
    let mut names: Vec<Sym> = defs.keys().copied().collect();
    names.sort_unstable();
    for s in names {
        r.resolve(g, s);
    }
    (fixed, r.map)
}

/// The values of [`inlined`], each resolved once, after the names it uses.
struct Resolver<'a> {
    defs: &'a HashMap<Sym, Id>,
    with: &'a HashMap<Sym, Id>,
    frozen: &'a [Sym],
    params: &'a HashMap<Sym, Id>,
    map: HashMap<Sym, Id>,
    /// Names being resolved (a `with` cycle, refused before, would meet one again).
    open: HashSet<Sym>,
}

impl Resolver<'_> {
    fn resolve(&mut self, g: &mut Graph, s: Sym) {
        if self.map.contains_key(&s) || self.frozen.contains(&s) || !self.open.insert(s) {
            return;
        }
        let body = (self.with.get(&s))
            .or_else(|| self.defs.get(&s))
            .or_else(|| self.params.get(&s))
            .copied();
        if let Some(body) = body {
            for q in free_symbols(g, &[body]) {
                self.resolve(g, q);
            }
            let v = substitute(g, body, &self.map);
            self.map.insert(s, v);
        }
        self.open.remove(&s);
    }
}

/// `e` with every node in `map` replaced by its image.
fn replace_nodes(g: &mut Graph, e: Id, map: &HashMap<Id, Id>, memo: &mut HashMap<Id, Id>) -> Id {
    if let Some(&r) = map.get(&e) {
        return r;
    }
    if let Some(&r) = memo.get(&e) {
        return r;
    }
    let r = g.map_children(e, &mut |g, c| replace_nodes(g, c, map, memo));
    memo.insert(e, r);
    r
}
