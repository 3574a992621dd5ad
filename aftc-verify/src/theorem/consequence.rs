//! What a theorem's conclusion gives on the spec's scenario, computed along a simulated
//! run in the theorem's mode, robot by robot:
//!
//! - from `V̇ <= −C V + D`: `V(t) <= V̄(t) = V(0) e^{−Ct} + (D/C)(1 − e^{−Ct})` (`V(0) +
//!   D t` when `C = 0`), with `C`, `D` and `V(0)` as numbers (the theorem's own variables
//!   at their `values`, the rest at the run's initial state), beside `V` along the run;
//! - for each `bounds` entry, `level <= V` (a claim over the theorem's domain, verified),
//!   and `level` growing away from its centre (`(x − c) ∂level/∂x >= 0`, verified too),
//!   the interval `V̄(t)` confines the signal to, beside the signal along the run and its
//!   constraint; a bound that allows as much as the constraint (or more) is vacuous;
//! - the theorem's assumptions and its domain, checked at every row of the run (what the
//!   proof rests on, on the trajectory that the scenario gives).
//!
//! The numbers along the run are `f64` evaluations: a report of what the theorem implies
//! and what the run shows, not a certificate (the certificates are the checks).

use super::{CheckKind, CheckReport, TheoremReport, chain};
use crate::claim::{Problem, Settings, tape::Tape};
use crate::models::model_for;
use aftc_core::expr::ast::Rel;
use aftc_core::expr::{Graph, Id, Sym};
use aftc_core::sim::{Run, Settings as SimSettings, simulate};
use aftc_core::spec::{Bound, Claim, Spec, Theorem};
use serde::Serialize;
use std::fmt::Write as _;

/// The theorem's consequence on the scenario, for the robots of one instance.
#[derive(Clone, Debug, Serialize)]
pub struct Consequence {
    /// The run's horizon, seconds.
    pub t_end: f64,
    /// When the run stopped early: when and why.
    pub stopped: Option<String>,
    /// The relations of the bounds, verified over the theorem's domain: `level <= V` and
    /// that `level` grows away from its centre, two per bound.
    pub relations: Vec<CheckReport>,
    /// Robot by robot.
    pub robots: Vec<RobotConsequence>,
    /// Why there is no consequence, or what is missing from it.
    pub note: Option<String>,
}

/// The bound on `V` and what it implies, for one robot.
#[derive(Clone, Debug, Serialize)]
pub struct RobotConsequence {
    /// Robot number.
    pub robot: u32,
    /// `C`.
    pub c: f64,
    /// `D`.
    pub d: f64,
    /// `V(0)` at the run's initial state.
    pub v0: f64,
    /// What `V̄(t)` tends to: `D/C` (for `C > 0`; infinite otherwise but for `C = D = 0`,
    /// where it is `V(0)`).
    pub v_limit: f64,
    /// `V` along the run against `V̄`.
    pub envelope: Envelope,
    /// The bounds on signals.
    pub bounds: Vec<BoundReport>,
    /// The assumptions and the domain, row by row.
    pub assumptions: Vec<RunCheck>,
}

/// A value along the run against its certified envelope.
#[derive(Clone, Debug, Serialize)]
pub struct Envelope {
    /// Trace times, seconds.
    #[serde(skip)]
    pub t: Vec<f64>,
    /// The run's values.
    #[serde(skip)]
    pub simulated: Vec<f64>,
    /// The envelope's upper end at each row.
    #[serde(skip)]
    pub upper: Vec<f64>,
    /// The largest simulated value, and when.
    pub max: (f64, f64),
    /// The largest `simulated − upper`, and when (`<= 0`: the run stays inside).
    pub worst_excess: (f64, f64),
    /// The envelope at the end of the run.
    pub upper_at_end: f64,
}

/// The bound a theorem gives on one signal.
#[derive(Clone, Debug, Serialize)]
pub struct BoundReport {
    /// The signal.
    pub signal: String,
    /// `level <= V` as written.
    pub relation: String,
    /// Trace times, seconds.
    #[serde(skip)]
    pub t: Vec<f64>,
    /// The signal along the run.
    #[serde(skip)]
    pub simulated: Vec<f64>,
    /// The certified interval at each row: where `level <= V̄(t)`.
    #[serde(skip)]
    pub lower: Vec<f64>,
    /// See [`BoundReport::lower`].
    #[serde(skip)]
    pub upper: Vec<f64>,
    /// The constraint at each row.
    #[serde(skip)]
    pub constraint: (Vec<f64>, Vec<f64>),
    /// The constraint as written.
    pub constraint_text: String,
    /// The interval at the end of the run.
    pub at_end: (f64, f64),
    /// The signal's smallest and largest value along the run.
    pub simulated_range: (f64, f64),
    /// The constraint at the end of the run.
    pub constraint_at_end: (f64, f64),
    /// Rows where the interval reaches the constraint or goes past it (allows what the
    /// constraint forbids), and the first such time.
    pub vacuous_rows: usize,
    /// See [`BoundReport::vacuous_rows`].
    pub first_vacuous: Option<f64>,
    /// Rows where the signal is outside the interval (none if the theorem holds on the run).
    pub outside_rows: usize,
}

/// An assumption of the theorem (or an end of its domain) checked at every row.
#[derive(Clone, Debug, Serialize)]
pub struct RunCheck {
    /// `lhs rel rhs`.
    pub statement: String,
    /// Rows where it was evaluated.
    pub rows: usize,
    /// Rows where it fails.
    pub failing: usize,
    /// The smallest margin, and when.
    pub worst: Option<(f64, f64)>,
    /// Why it could not be evaluated, when it could not.
    pub skipped: Option<String>,
}

/// Fills `reports[k].consequence` for each instance of theorem `index` of `spec` (their
/// relations verified with `s`): one run per theorem, in its mode.
pub fn consequence(spec: &Spec, index: usize, reports: &mut [TheoremReport], s: &Settings) {
    let th = &spec.theorems[index];
    let run = match scenario(spec, th) {
        Ok(r) => r,
        Err(e) => {
            for r in reports.iter_mut() {
                r.consequence = Some(Consequence::none(e.clone()));
            }
            return;
        }
    };
    for r in reports.iter_mut() {
        r.consequence = Some(instance(spec, th, r, &run, s));
    }
}

impl Consequence {
    fn none(note: String) -> Consequence {
        Consequence {
            t_end: 0.0,
            stopped: None,
            relations: Vec::new(),
            robots: Vec::new(),
            note: Some(note),
        }
    }
}

/// The spec's scenario in the theorem's mode, recording what the theorem's formulas read.
fn scenario(spec: &Spec, th: &Theorem) -> Result<Run, String> {
    if spec.plant.states.is_empty() {
        return Err("the spec has no plant to simulate: no consequence on a run".into());
    }
    let (model, _) = model_for(spec).map_err(|e| e.to_string())?;
    let params = spec
        .param_table(th.base.mode.as_deref(), &[])
        .map_err(|e| e.to_string())?;
    let mut trace = spec.simulation.trace.clone();
    for name in traced_names(spec, th) {
        if !trace.contains(&name) {
            trace.push(name);
        }
    }
    let settings = SimSettings {
        trace,
        ..SimSettings::from_spec(spec)
    };
    simulate(spec, model.as_ref(), &params.values, &settings, &mut |_| {})
        .map_err(|e| format!("the scenario does not run: {e}"))
}

/// The per-robot names of the theorem's domain that a trace can record (states, signals
/// and outputs), and those the leaders export for the leader inputs.
fn traced_names(spec: &Spec, th: &Theorem) -> Vec<String> {
    let g = &spec.graph;
    let mut out = Vec::new();
    for (s, _) in &th.base.domain {
        if per_robot(spec, *s) {
            out.push(g.name(*s).to_string());
        }
        if let Some((_, remote)) = spec.leader_inputs.iter().find(|l| l.0 == *s) {
            out.push(remote.clone());
        }
    }
    out
}

fn per_robot(spec: &Spec, s: Sym) -> bool {
    [&spec.plant, &spec.controller].iter().any(|p| {
        p.states.iter().any(|x| x.def.sym == s)
            || p.signals.iter().chain(&p.outputs).any(|d| d.sym == s)
    })
}

/// The consequence for one instance's robots.
fn instance(spec: &Spec, th: &Theorem, r: &TheoremReport, run: &Run, s: &Settings) -> Consequence {
    let robots: Vec<u32> = match r.followers.is_empty() {
        true => spec.followers.clone(),
        false => r.followers.clone(),
    };
    let first = spec.follower_index(robots[0]).unwrap_or(0);
    let values = spec
        .param_table(th.base.mode.as_deref(), &[])
        .map(|t| t.values[first].clone())
        .unwrap_or_default();
    let relations = relations(spec, th, first, &values, s);
    let mut out = Consequence {
        t_end: run.trace.last_row().first().copied().unwrap_or(0.0),
        stopped: run.stop.as_ref().map(|st| format!("{st:?}")),
        relations,
        robots: Vec::new(),
        note: with_note(spec, th),
    };
    for robot in robots {
        match robot_consequence(spec, th, robot, run) {
            Ok(c) => out.robots.push(c),
            Err(e) => out.note = Some(format!("robot {robot}: {e}")),
        }
    }
    out
}

/// What a theorem with `with` gives on the run: its conclusion holds where those names
/// take those values, which the run need not keep.
fn with_note(spec: &Spec, th: &Theorem) -> Option<String> {
    if th.base.with.is_empty() {
        return None;
    }
    let g = &spec.graph;
    let with: Vec<String> = th
        .base
        .with
        .iter()
        .map(|(s, e)| format!("{} = {}", g.name(*s), g.print(*e)))
        .collect();
    Some(format!(
        "the theorem holds where {} (its `with`), which the run does not keep: the envelope is the bound the theorem gives where it does, beside the run",
        with.join(", ")
    ))
}

/// `level <= V` and `(x − c) ∂level/∂x >= 0` for each bound, verified over the domain.
/// A level that is one of `V`'s terms is below `V` where the other terms are `>= 0`, and
/// each of those is checked instead (a sum of squares stays one when nothing expands it).
fn relations(
    spec: &Spec,
    th: &Theorem,
    first: usize,
    values: &[f64],
    s: &Settings,
) -> Vec<CheckReport> {
    let mut g = spec.graph.clone();
    let v = g.var_sym(th.v);
    let zero = g.int(0);
    let mut checks = Vec::new();
    for b in &th.bounds {
        let name = g.name(b.signal).to_string();
        let at = |label: String, lhs: Id, rel: Rel, rhs: Id, text: String| chain::Check {
            step: 0,
            kind: CheckKind::Inequality,
            label,
            claim: Claim {
                lhs,
                rel,
                rhs,
                text,
                mentions: Vec::new(),
                ..th.base.clone()
            },
        };
        match th.terms.iter().position(|t| t.1 == b.level.0) {
            Some(k) => {
                for (j, t) in th.terms.iter().enumerate().filter(|(j, _)| *j != k) {
                    let text = format!("{} >= 0 (term {} of V)", t.2, t.0);
                    let label = format!("{name}: V - level, term {}", j + 1);
                    checks.push(at(label, t.1, Rel::Ge, zero, text));
                }
            }
            None => {
                let text = format!("{} <= V", b.level.1);
                checks.push(at(format!("{name}: level"), b.level.0, Rel::Le, v, text));
            }
        }
        let text = format!("({name} - ({})) d({}, {name}) >= 0", b.center.1, b.level.1);
        checks.push(at(format!("{name}: growth"), b.growth, Rel::Ge, zero, text));
    }
    let spec = Spec {
        graph: g,
        ..spec.clone()
    };
    let inst = (Vec::new(), first, values.to_vec());
    checks
        .iter()
        .map(|c| super::run_check(&spec, c, &inst, s))
        .collect()
}

/// Where the value of a domain variable comes from at a row of the run.
enum Source {
    Time,
    Column(Vec<f64>),
    Value(f64),
    Reference(Id),
    Channel(usize),
    Missing(String),
}

/// The theorem's domain along the run, for one robot.
struct Rows<'a> {
    spec: &'a Spec,
    params: Vec<f64>,
    t: Vec<f64>,
    sources: Vec<Source>,
}

impl Rows<'_> {
    /// The point of the domain at row `k` (NaN where a value is missing).
    fn point(&self, k: usize) -> Vec<f64> {
        let t = self.t[k];
        self.sources
            .iter()
            .map(|s| match s {
                Source::Time => t,
                Source::Column(c) => c[k],
                Source::Value(v) => *v,
                Source::Reference(e) => self.eval_at(*e, t),
                Source::Channel(ch) => self.channel(*ch, t),
                Source::Missing(_) => f64::NAN,
            })
            .collect()
    }

    fn eval_at(&self, e: Id, t: f64) -> f64 {
        let spec = self.spec;
        let env = |s: Sym| {
            if s == spec.t {
                return Some(t);
            }
            spec.params
                .iter()
                .position(|p| p.sym == s)
                .map(|i| self.params[i])
        };
        spec.graph.eval(e, &env)
    }

    fn channel(&self, ch: usize, t: f64) -> f64 {
        let f = &self.spec.faults;
        let e = match f.regime(t) {
            0 => f.channels[ch].healthy,
            r => f.windows[r - 1].values[ch],
        };
        self.eval_at(e, t)
    }

    /// The variables that have no value along the run.
    fn missing(&self, vars: &[usize]) -> Vec<&str> {
        vars.iter()
            .filter_map(|&i| match &self.sources[i] {
                Source::Missing(n) => Some(n.as_str()),
                _ => None,
            })
            .collect()
    }
}

/// Where each domain variable's value comes from, for `robot`.
fn sources<'a>(spec: &'a Spec, th: &Theorem, robot: u32, run: &Run) -> Result<Rows<'a>, String> {
    let f = spec.follower_index(robot).ok_or("no such follower")?;
    let params = spec
        .param_table(th.base.mode.as_deref(), &[])
        .map_err(|e| e.to_string())?
        .values[f]
        .clone();
    let g = &spec.graph;
    let col = |name: &str, r: u32| run.trace.column(&format!("{name}_{r}"));
    let mut out = Vec::new();
    for (s, _) in &th.base.domain {
        let name = g.name(*s);
        let value = th.values.iter().find(|v| v.0 == *s);
        let src = if *s == spec.t {
            Source::Time
        } else if let Some(v) = value {
            Source::Value(eval_params(spec, v.1, &params))
        } else if let Some(i) = spec.params.iter().position(|p| p.sym == *s) {
            Source::Value(params[i])
        } else if let Some(c) = col(name, robot) {
            Source::Column(c)
        } else if let Some((_, remote)) = spec.leader_inputs.iter().find(|l| l.0 == *s) {
            leader_source(spec, f, remote, run)
        } else if let Some(ch) = spec.faults.channels.iter().position(|c| c.sym == *s) {
            Source::Channel(ch)
        } else {
            Source::Missing(name.to_string())
        };
        out.push(src);
    }
    let t = run.trace.column("t").ok_or("the trace has no time")?;
    Ok(Rows {
        spec,
        params,
        t,
        sources: out,
    })
}

fn leader_source(spec: &Spec, f: usize, remote: &str, run: &Run) -> Source {
    match spec.leaders[f] {
        0 => match spec.reference.iter().find(|d| d.name == remote) {
            Some(d) => Source::Reference(d.expr),
            None => Source::Missing(remote.to_string()),
        },
        l => match run.trace.column(&format!("{remote}_{l}")) {
            Some(c) => Source::Column(c),
            None => Source::Missing(remote.to_string()),
        },
    }
}

fn eval_params(spec: &Spec, e: Id, params: &[f64]) -> f64 {
    let env = |s: Sym| {
        spec.params
            .iter()
            .position(|p| p.sym == s)
            .map(|i| params[i])
    };
    spec.graph.eval(e, &env)
}

/// A pair of derived expressions over the domain, compiled.
struct Pair {
    tape: Tape,
    /// For each variable of the tape, its position in the theorem's domain (the problem may
    /// order its variables otherwise, or add some of its own: those read NaN).
    order: Vec<Option<usize>>,
    /// The theorem's domain variables they read (positions in its domain).
    reads: Vec<usize>,
    rel: Rel,
    text: String,
}

impl Pair {
    /// `lhs rel rhs` of the theorem's base, derived for follower `f`, compiled.
    fn new(
        spec: &Spec,
        th: &Theorem,
        f: usize,
        values: &[f64],
        sides: (Id, Rel, Id, String),
    ) -> Result<Pair, String> {
        let claim = Claim {
            lhs: sides.0,
            rel: sides.1,
            rhs: sides.2,
            mentions: Vec::new(),
            ..th.base.clone()
        };
        let p = Problem::new(spec, &claim, f, values)?;
        let syms = p.domain.syms();
        let tape = Tape::new(&p.graph, &[p.lhs, p.rhs], &syms).map_err(|e| e.to_string())?;
        let free = crate::claim::inline::free_symbols(&p.graph, &[p.lhs, p.rhs]);
        let position = |s: &Sym| th.base.domain.iter().position(|d| d.0 == *s);
        let order = syms.iter().map(position).collect();
        let reads = syms
            .iter()
            .filter(|s| free.contains(s))
            .filter_map(position)
            .collect();
        Ok(Pair {
            tape,
            order,
            reads,
            rel: sides.1,
            text: sides.3,
        })
    }

    /// Both sides at the point `x` of the theorem's domain.
    fn at(&self, x: &[f64]) -> (f64, f64) {
        let y: Vec<f64> = self
            .order
            .iter()
            .map(|i| i.map_or(f64::NAN, |i| x[i]))
            .collect();
        let v = self.tape.eval(&y);
        (v[0], v[1])
    }

    fn margin(&self, x: &[f64]) -> f64 {
        let (l, r) = self.at(x);
        match self.rel {
            Rel::Le | Rel::Lt => r - l,
            Rel::Ge | Rel::Gt => l - r,
            Rel::Eq => -(l - r).abs(),
        }
    }
}

fn robot_consequence(
    spec: &Spec,
    th: &Theorem,
    robot: u32,
    run: &Run,
) -> Result<RobotConsequence, String> {
    let f = spec.follower_index(robot).ok_or("no such follower")?;
    let values = spec
        .param_table(th.base.mode.as_deref(), &[])
        .map_err(|e| e.to_string())?
        .values[f]
        .clone();
    let rows = sources(spec, th, robot, run)?;
    let mut g = spec.graph.clone();
    let (v, c, d) = (g.var_sym(th.v), g.var_sym(th.c), g.var_sym(th.d));
    let xs: Vec<Id> = th.base.domain.iter().map(|d| g.var_sym(d.0)).collect();
    let spec2 = Spec {
        graph: g,
        ..spec.clone()
    };
    let vc = Pair::new(&spec2, th, f, &values, (v, Rel::Le, c, "V, C".into()))?;
    let dd = Pair::new(&spec2, th, f, &values, (d, Rel::Le, d, "D".into()))?;
    let missing = rows.missing(&vc.reads);
    if !missing.is_empty() {
        return Err(format!(
            "V or C reads {} which the run does not give",
            missing.join(", ")
        ));
    }
    let x0 = rows.point(0);
    let (v0, cn) = vc.at(&x0);
    let dn = dd.at(&x0).0;
    let n = rows.t.len();
    let simulated: Vec<f64> = (0..n).map(|k| vc.at(&rows.point(k)).0).collect();
    let upper: Vec<f64> = rows.t.iter().map(|&t| envelope(v0, cn, dn, t)).collect();
    let envelope = along(&rows.t, simulated, upper);
    let bounds = th
        .bounds
        .iter()
        .map(|b| bound_report(&spec2, th, (f, &values), b, &rows, &envelope))
        .collect::<Result<Vec<_>, _>>()?;
    let assumptions = run_checks(&spec2, th, (f, &values), &rows, &xs)?;
    Ok(RobotConsequence {
        robot,
        c: cn,
        d: dn,
        v0,
        v_limit: limit(v0, cn, dn),
        envelope,
        bounds,
        assumptions,
    })
}

/// `V̄(t)` from `V̇ <= −C V + D`, `V(0) = v0`.
fn envelope(v0: f64, c: f64, d: f64, t: f64) -> f64 {
    if c == 0.0 {
        return v0 + d * t;
    }
    let e = (-c * t).exp();
    v0 * e + d / c * (1.0 - e)
}

/// What `V̄(t)` tends to as `t → ∞`.
fn limit(v0: f64, c: f64, d: f64) -> f64 {
    if c > 0.0 {
        d / c
    } else if c == 0.0 && d == 0.0 {
        v0
    } else {
        f64::INFINITY
    }
}

fn along(t: &[f64], simulated: Vec<f64>, upper: Vec<f64>) -> Envelope {
    let mut max = (f64::NEG_INFINITY, 0.0);
    let mut worst = (f64::NEG_INFINITY, 0.0);
    for k in 0..t.len() {
        if simulated[k] > max.0 {
            max = (simulated[k], t[k]);
        }
        let ex = simulated[k] - upper[k];
        if ex > worst.0 {
            worst = (ex, t[k]);
        }
    }
    Envelope {
        upper_at_end: upper.last().copied().unwrap_or(f64::NAN),
        t: t.to_vec(),
        simulated,
        upper,
        max,
        worst_excess: worst,
    }
}

/// The theorem's assumptions and the ends of its domain along the run.
fn run_checks(
    spec: &Spec,
    th: &Theorem,
    (f, values): (usize, &[f64]),
    rows: &Rows,
    xs: &[Id],
) -> Result<Vec<RunCheck>, String> {
    let g = &spec.graph;
    let mut conds: Vec<(Id, Rel, Id, String)> = Vec::new();
    for &(l, rel, r) in &th.base.assume {
        conds.push((
            l,
            rel,
            r,
            format!("{} {} {}", g.print(l), rel.symbol(), g.print(r)),
        ));
    }
    for ((s, b), &x) in th.base.domain.iter().zip(xs) {
        conds.extend(ends(g, *s, x, b));
    }
    let mut out = Vec::new();
    for c in conds {
        let text = c.3.clone();
        let pair = Pair::new(spec, th, f, values, c)?;
        let missing = rows.missing(&pair.reads);
        if !missing.is_empty() {
            out.push(RunCheck {
                statement: text,
                rows: 0,
                failing: 0,
                worst: None,
                skipped: Some(format!("the run gives no value of {}", missing.join(", "))),
            });
            continue;
        }
        out.push(run_check(&pair, rows));
    }
    Ok(out)
}

/// `lo <= x <= hi` of a domain variable, where the ends are finite.
fn ends(g: &Graph, s: Sym, x: Id, b: &Bound) -> Vec<(Id, Rel, Id, String)> {
    let name = g.name(s);
    let mut out = Vec::new();
    let rel = |open: bool| if open { Rel::Lt } else { Rel::Le };
    if crate::claim::domain::infinite_end(g, b.lo).is_none() {
        let r = rel(b.lo_open);
        out.push((
            b.lo,
            r,
            x,
            format!("{} {} {name}", g.print(b.lo), r.symbol()),
        ));
    }
    if crate::claim::domain::infinite_end(g, b.hi).is_none() {
        let r = rel(b.hi_open);
        out.push((
            x,
            r,
            b.hi,
            format!("{name} {} {}", r.symbol(), g.print(b.hi)),
        ));
    }
    out
}

fn run_check(pair: &Pair, rows: &Rows) -> RunCheck {
    let strict = matches!(pair.rel, Rel::Lt | Rel::Gt);
    let (mut n, mut failing, mut worst) = (0, 0, None::<(f64, f64)>);
    for k in 0..rows.t.len() {
        let m = pair.margin(&rows.point(k));
        if m.is_nan() {
            continue;
        }
        n += 1;
        if m < 0.0 || (strict && m == 0.0) {
            failing += 1;
        }
        if worst.is_none_or(|w| m < w.0) {
            worst = Some((m, rows.t[k]));
        }
    }
    RunCheck {
        statement: pair.text.clone(),
        rows: n,
        failing,
        worst,
        skipped: None,
    }
}

/// The interval a bound confines its signal to along the run.
fn bound_report(
    spec: &Spec,
    th: &Theorem,
    (f, values): (usize, &[f64]),
    b: &aftc_core::spec::SignalBound,
    rows: &Rows,
    env: &Envelope,
) -> Result<BoundReport, String> {
    let g = &spec.graph;
    let name = g.name(b.signal).to_string();
    let i = th
        .base
        .domain
        .iter()
        .position(|d| d.0 == b.signal)
        .ok_or("not a domain variable")?;
    let level = Pair::new(
        spec,
        th,
        f,
        values,
        (b.level.0, Rel::Le, b.center.0, String::new()),
    )?;
    let others: Vec<&str> = level
        .reads
        .iter()
        .filter(|&&k| k != i && !matches!(rows.sources[k], Source::Time | Source::Value(_)))
        .map(|&k| g.name(th.base.domain[k].0))
        .collect();
    if !others.is_empty() {
        return Err(format!(
            "the level of `{name}` reads {} besides `{name}` and time: it bounds nothing alone",
            others.join(", ")
        ));
    }
    let (cons, cons_text) = constraint(spec, th, b)?;
    let cons_pair = Pair::new(
        spec,
        th,
        f,
        values,
        (cons.lo, Rel::Le, cons.hi, String::new()),
    )?;
    let dom = &th.base.domain[i].1;
    let dom_pair = Pair::new(
        spec,
        th,
        f,
        values,
        (dom.lo, Rel::Le, dom.hi, String::new()),
    )?;
    let n = rows.t.len();
    let mut out = BoundReport {
        signal: name,
        relation: format!("{} <= V", b.level.1),
        t: rows.t.clone(),
        simulated: Vec::with_capacity(n),
        lower: Vec::with_capacity(n),
        upper: Vec::with_capacity(n),
        constraint: (Vec::with_capacity(n), Vec::with_capacity(n)),
        constraint_text: cons_text,
        at_end: (f64::NAN, f64::NAN),
        simulated_range: (f64::INFINITY, f64::NEG_INFINITY),
        constraint_at_end: (f64::NAN, f64::NAN),
        vacuous_rows: 0,
        first_vacuous: None,
        outside_rows: 0,
    };
    for k in 0..n {
        let x = rows.point(k);
        let (lo_d, hi_d) = dom_pair.at(&x);
        let (lo, hi) = confine(&level, &x, i, (lo_d, hi_d), env.upper[k]);
        let (cl, ch) = cons_pair.at(&x);
        let sim = x[i];
        if lo <= cl || hi >= ch {
            out.vacuous_rows += 1;
            out.first_vacuous.get_or_insert(rows.t[k]);
        }
        if sim < lo || sim > hi {
            out.outside_rows += 1;
        }
        out.simulated_range = (
            out.simulated_range.0.min(sim),
            out.simulated_range.1.max(sim),
        );
        out.simulated.push(sim);
        out.lower.push(lo);
        out.upper.push(hi);
        out.constraint.0.push(cl);
        out.constraint.1.push(ch);
    }
    out.at_end = (
        out.lower.last().copied().unwrap_or(f64::NAN),
        out.upper.last().copied().unwrap_or(f64::NAN),
    );
    out.constraint_at_end = (
        out.constraint.0.last().copied().unwrap_or(f64::NAN),
        out.constraint.1.last().copied().unwrap_or(f64::NAN),
    );
    Ok(out)
}

/// The constraint a bound is compared with: its own, else the signal's `bound` or
/// `domain` in the spec, else its range in the theorem's domain.
fn constraint(
    spec: &Spec,
    th: &Theorem,
    b: &aftc_core::spec::SignalBound,
) -> Result<(Bound, String), String> {
    if let Some(c) = &b.constraint {
        return Ok((c.clone(), c.text.clone()));
    }
    let def = [&spec.plant, &spec.controller]
        .iter()
        .flat_map(|p| p.signals.iter())
        .find(|d| d.sym == b.signal);
    if let Some(c) = def.and_then(|d| d.bound.as_ref().or(d.domain.as_ref())) {
        return Ok((c.clone(), c.text.clone()));
    }
    let d = th
        .base
        .domain
        .iter()
        .find(|d| d.0 == b.signal)
        .ok_or("not a domain variable")?;
    Ok((d.1.clone(), d.1.text.clone()))
}

/// The interval of `x[i]` within `(lo, hi)` where the level (the pair's left side; its
/// right side the centre) is at most `cap`: bisection outward from the centre on each
/// side, the level growing away from it (a verified relation).
fn confine(level: &Pair, x: &[f64], i: usize, (lo, hi): (f64, f64), cap: f64) -> (f64, f64) {
    let mut y = x.to_vec();
    let centre = level.at(&y).1;
    let mut at = |v: f64| {
        y[i] = v;
        let l = level.at(&y).0;
        if l.is_nan() { f64::INFINITY } else { l }
    };
    if at(centre) > cap {
        return (centre, centre);
    }
    let side = |end: f64, at: &mut dyn FnMut(f64) -> f64| {
        let (mut inside, mut outside) = (centre, end);
        if !end.is_finite() {
            // An unbounded side: the first of centre ± 2^k past the cap.
            let dir = end.signum();
            let mut step = 1.0_f64;
            outside = centre + dir * step;
            while at(outside) <= cap && step < 1e300 {
                inside = outside;
                step *= 2.0;
                outside = centre + dir * step;
            }
        }
        for _ in 0..200 {
            let mid = inside + (outside - inside) / 2.0;
            if mid == inside || mid == outside {
                break;
            }
            if at(mid) <= cap {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        // The end itself when the level never exceeds the cap before it.
        if at(outside) <= cap { outside } else { inside }
    };
    let upper = side(hi, &mut at);
    let lower = side(lo, &mut at);
    (lower, upper)
}

impl Consequence {
    /// The consequence as text, robot by robot.
    #[must_use]
    pub fn table(&self) -> String {
        let mut out = String::new();
        if let Some(n) = &self.note {
            let _ = writeln!(out, "  consequence: {n}");
        }
        for r in &self.relations {
            let _ = writeln!(
                out,
                "  relation {}: {}: {}",
                r.label,
                r.statement,
                r.verdict.status.name()
            );
        }
        if let Some(s) = &self.stopped {
            let _ = writeln!(out, "  the run stopped: {s}");
        }
        for r in &self.robots {
            out.push_str(&r.table(self.t_end));
        }
        out
    }
}

impl RobotConsequence {
    fn table(&self, t_end: f64) -> String {
        let e = &self.envelope;
        let form = if self.c == 0.0 {
            format!("{:.6e} + {:.6e} t", self.v0, self.d)
        } else {
            format!(
                "{:.6e} e^(-Ct) + {:.6e} (1 - e^(-Ct))",
                self.v0,
                self.d / self.c
            )
        };
        let mut out = format!(
            "  robot {}: C = {:.6e}, D = {:.6e}, V(0) = {:.6e}: V(t) <= {form}, {:.6e} at t = {t_end}; the run's V reaches {:.6e} (t = {}), {}\n",
            self.robot,
            self.c,
            self.d,
            self.v0,
            e.upper_at_end,
            e.max.0,
            e.max.1,
            if e.worst_excess.0 <= 0.0 {
                "inside the bound on every row".to_string()
            } else {
                format!(
                    "OUTSIDE the bound by {:.3e} at t = {}",
                    e.worst_excess.0, e.worst_excess.1
                )
            }
        );
        for b in &self.bounds {
            let vac = match b.first_vacuous {
                Some(t) => format!(
                    "VACUOUS on {} of {} rows (from t = {t}): allows what {} forbids",
                    b.vacuous_rows,
                    b.t.len(),
                    b.constraint_text
                ),
                None => format!("inside {} on every row", b.constraint_text),
            };
            let _ = writeln!(
                out,
                "    {}: from {}: in [{:.6e}, {:.6e}] at t = {t_end} (constraint [{:.6e}, {:.6e}]); the run's {} in [{:.6e}, {:.6e}]; {vac}{}",
                b.signal,
                b.relation,
                b.at_end.0,
                b.at_end.1,
                b.constraint_at_end.0,
                b.constraint_at_end.1,
                b.signal,
                b.simulated_range.0,
                b.simulated_range.1,
                if b.outside_rows > 0 {
                    format!("; the run leaves the bound on {} rows", b.outside_rows)
                } else {
                    String::new()
                }
            );
        }
        for a in &self.assumptions {
            let what = match (&a.skipped, a.worst) {
                (Some(s), _) => format!("not checked: {s}"),
                (None, Some((m, t))) if a.failing > 0 => format!(
                    "FAILS on {} of {} rows (worst margin {m:.3e} at t = {t})",
                    a.failing, a.rows
                ),
                (None, Some((m, t))) => {
                    format!(
                        "holds on all {} rows (least margin {m:.3e} at t = {t})",
                        a.rows
                    )
                }
                (None, None) => "no row evaluated".into(),
            };
            let _ = writeln!(out, "    on the run: {}: {what}", a.statement);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::envelope;

    #[test]
    fn the_envelope_solves_the_comparison_equation() {
        // V̄' = −C V̄ + D with V̄(0) = v0, by its closed form against a fine Euler run.
        let (v0, c, d) = (3.0, 0.5, 2.0);
        let (mut v, dt) = (v0, 1e-5);
        for _ in 0..200_000 {
            v += dt * (-c * v + d);
        }
        assert!((v - envelope(v0, c, d, 2.0)).abs() < 1e-4);
        assert_eq!(envelope(v0, 0.0, d, 2.0), v0 + 2.0 * d);
        assert_eq!(envelope(v0, 0.0, 0.0, 7.0), v0);
    }
}
