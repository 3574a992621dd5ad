//! Theorems as data: a spec's `[[theorems]]` entry checked step by step.
//!
//! A theorem states `dot(V) <= -C*V + D` along the closed loop and proves it by a calc
//! chain (see [`aftc_core::spec::Theorem`]). [`verify_theorem`] turns the chain into
//! checks ([`chain::build`]), each a claim over the theorem's domain and assumptions:
//!
//! - an identity step, a join (a step that writes its left side, unless it is the previous
//!   step's right side as written) and the chain's end (the last right side against
//!   `-C*V + D`) are decided by [`crate::claim::identity::decide`];
//! - an inline step is verified as stated;
//! - a step `by` claims verifies each claim at the theorem's parameter values, that the
//!   theorem's domain lies in the claim's at the point of use, and that the step holds once
//!   the claims are applied: `lhs + Σ (margin of each claim at its point) <= rhs`, which
//!   with every margin `>= 0` gives `lhs <= rhs`.
//!
//! The theorem is certified only when every check is; otherwise the report names the first
//! step that is not, with its evidence. Like a claim, a theorem that uses the followers'
//! parameters is checked once per distinct set of the values it uses.
//!
//! Its consequence along a simulated run (the bound on `V`, the bounds on signals, the
//! assumptions checked on the run) is [`consequence`].

pub mod chain;
mod consequence;

pub use chain::CheckKind;
pub use consequence::{
    BoundReport, Consequence, Envelope, RobotConsequence, RunCheck, consequence,
};

use crate::claim::{self, Problem, Settings, Status, Verdict, identity};
use aftc_core::spec::{Enough, Expect, Spec, Theorem};
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::time::Instant;

/// The verdict on one check of a theorem.
#[derive(Clone, Debug, Serialize)]
pub struct CheckReport {
    /// What it decides.
    pub kind: CheckKind,
    /// What it is (`identity`, `join`, `(44) barrier term of V1`, `rest`, …).
    pub label: String,
    /// `lhs rel rhs` as written.
    pub statement: String,
    /// As derived from the spec (signals inlined, `dot()` taken, parameters at their
    /// values).
    pub derived: Option<String>,
    /// The domain's variables, in the order of the points in the verdict.
    pub variables: Vec<String>,
    /// Links between the domain's variables (see [`crate::verify::ClaimReport::links`]).
    pub links: Vec<String>,
    /// The verdict.
    pub verdict: Verdict,
    /// Wall time, milliseconds.
    pub millis: f64,
}

/// One step of the chain.
#[derive(Clone, Debug, Serialize)]
pub struct StepReport {
    /// Its number in the chain (from 1).
    pub number: usize,
    /// Its label (`(53)`), if it has one.
    pub eq: Option<String>,
    /// `rel rhs` as written (`<= -C*V + D`), with the left side where the step writes it.
    pub statement: String,
    /// The claims it uses, with their points of use.
    pub by: Vec<String>,
    /// The weakest status of its checks.
    pub status: Status,
    /// Its checks: the join, the identity or inequality, the claims used and their domains.
    pub checks: Vec<CheckReport>,
    /// The step's note.
    pub note: String,
}

/// A theorem, checked for one set of parameter values.
#[derive(Clone, Debug, Serialize)]
pub struct TheoremReport {
    /// The theorem's position in the spec's `[[theorems]]`.
    pub index: usize,
    /// Its name.
    pub name: String,
    /// The mode whose parameter values it is checked with.
    pub mode: Option<String>,
    /// The followers whose parameter values this instance uses (empty: none used, or one
    /// system).
    pub followers: Vec<u32>,
    /// `dot(V) <= -C*V + D`.
    pub statement: String,
    /// The terms of `V`: name and formula.
    pub v: Vec<(String, String)>,
    /// `C` as written.
    pub c: String,
    /// `D` as written.
    pub d: String,
    /// The domain, one `var ∈ interval` per variable.
    pub domain: Vec<String>,
    /// The assumptions.
    pub assume: Vec<String>,
    /// `holds`, `fails` or `unknown`.
    pub expect: String,
    /// `certified` when every check is; otherwise the weakest status of a step.
    pub status: Status,
    /// The first step (from 1) that is not certified.
    pub first_failing: Option<usize>,
    /// The steps.
    pub steps: Vec<StepReport>,
    /// The consequence along the simulated run, where the spec has one to simulate.
    pub consequence: Option<Consequence>,
    /// Wall time of the checks, milliseconds.
    pub millis: f64,
}

/// How weak a status is: lower is weaker.
fn strength(s: Status) -> u8 {
    match s {
        Status::Falsified => 0,
        Status::Inconclusive => 1,
        Status::Sampled => 2,
        Status::CertifiedExcept => 3,
        Status::Certified => 4,
    }
}

fn weakest(statuses: impl IntoIterator<Item = Status>) -> Status {
    statuses
        .into_iter()
        .min_by_key(|&s| strength(s))
        .unwrap_or(Status::Certified)
}

/// The followers of an instance, the index of the first, and its parameter values.
type Instance = (Vec<u32>, usize, Vec<f64>);

/// The distinct sets of parameter values the checks use, in the theorem's mode.
fn instances(spec: &Spec, th: &Theorem, checks: &[chain::Check]) -> Result<Vec<Instance>, String> {
    let table = spec
        .param_table(th.base.mode.as_deref(), &[])
        .map_err(|e| e.to_string())?;
    let mut used: Vec<usize> = Vec::new();
    for c in checks {
        for s in claim::used_parameters(spec, &c.claim) {
            let i = spec.params.iter().position(|p| p.sym == s);
            if let Some(i) = i.filter(|i| !used.contains(i)) {
                used.push(i);
            }
        }
    }
    let mut out: Vec<(Instance, Vec<f64>)> = Vec::new();
    for (f, vals) in table.values.iter().enumerate() {
        let key: Vec<f64> = used.iter().map(|&i| vals[i]).collect();
        match out.iter_mut().find(|(_, k)| *k == key) {
            Some((inst, _)) => inst.0.push(spec.followers[f]),
            None => out.push(((vec![spec.followers[f]], f, vals.clone()), key)),
        }
    }
    let one_system = used.is_empty() || spec.followers.len() == 1;
    if one_system {
        out.iter_mut().for_each(|(inst, _)| inst.0.clear());
    }
    Ok(out.into_iter().map(|(inst, _)| inst).collect())
}

/// Verifies theorem `index` of `spec`, once per set of parameter values it uses (the
/// consequence is left to [`consequence`]).
pub fn verify_theorem(spec: &Spec, index: usize, s: &Settings) -> Vec<TheoremReport> {
    let th = &spec.theorems[index];
    let start = Instant::now();
    let (aug, checks) = chain::build(spec, th);
    let insts = match instances(&aug, th, &checks) {
        Ok(i) => i,
        Err(e) => {
            let none: Instance = (Vec::new(), 0, Vec::new());
            return vec![report(spec, index, &none, failed_setup(&checks, &e), start)];
        }
    };
    insts
        .iter()
        .map(|inst| {
            let start = Instant::now();
            let reports: Vec<CheckReport> = checks
                .par_iter()
                .map(|c| run_check(&aug, c, inst, s))
                .collect();
            report(spec, index, inst, (checks.as_slice(), reports), start)
        })
        .collect()
}

/// Every check inconclusive with `why` (the theorem could not be set up).
fn failed_setup<'a>(
    checks: &'a [chain::Check],
    why: &str,
) -> (&'a [chain::Check], Vec<CheckReport>) {
    let reports = checks
        .iter()
        .map(|c| check_report(c, None, claim::inconclusive(why.to_string()), 0.0))
        .collect();
    (checks, reports)
}

fn run_check(spec: &Spec, c: &chain::Check, inst: &Instance, s: &Settings) -> CheckReport {
    let start = Instant::now();
    let s = Settings {
        budget: s.budget.with(&c.claim.budget),
        ..s.clone()
    };
    if s.interrupt.is_raised() {
        let v = claim::inconclusive("interrupted before it started".into());
        return check_report(c, None, v, 0.0);
    }
    match Problem::new(spec, &c.claim, inst.1, &inst.2) {
        Ok(mut p) => {
            let v = match c.kind {
                CheckKind::Identity => identity::decide(&mut p, &s),
                _ => claim::run(&mut p, &s, Enough::Sampled),
            };
            let millis = start.elapsed().as_secs_f64() * 1e3;
            check_report(c, Some(&p), v, millis)
        }
        Err(e) => check_report(c, None, claim::inconclusive(e), 0.0),
    }
}

fn check_report(
    c: &chain::Check,
    p: Option<&Problem>,
    verdict: Verdict,
    millis: f64,
) -> CheckReport {
    CheckReport {
        kind: c.kind,
        label: c.label.clone(),
        statement: c.claim.text.clone(),
        derived: p.map(Problem::derived_text),
        variables: p.map_or_else(Vec::new, |p| p.domain.names()),
        links: p.map_or_else(Vec::new, Problem::links),
        verdict,
        millis,
    }
}

fn report(
    spec: &Spec,
    index: usize,
    inst: &Instance,
    (checks, reports): (&[chain::Check], Vec<CheckReport>),
    start: Instant,
) -> TheoremReport {
    let th = &spec.theorems[index];
    let g = &spec.graph;
    let mut steps: Vec<StepReport> = th
        .steps
        .iter()
        .enumerate()
        .map(|(k, st)| {
            let lhs = st
                .lhs
                .as_ref()
                .map_or(String::new(), |l| format!("{} ", l.1));
            StepReport {
                number: k + 1,
                eq: st.eq.clone(),
                statement: format!("{lhs}{} {}", st.rel.symbol(), st.rhs.1),
                by: st
                    .by
                    .iter()
                    .map(|u| {
                        let c = &spec.claims[u.claim];
                        let eq = c.eq.as_deref().unwrap_or("");
                        match u.text.is_empty() {
                            true => format!("({eq}) {}", c.name),
                            false => format!("({eq}) {} at {}", c.name, u.text),
                        }
                    })
                    .collect(),
                status: Status::Certified,
                checks: Vec::new(),
                note: st.note.clone(),
            }
        })
        .collect();
    for (c, r) in checks.iter().zip(reports) {
        steps[c.step].checks.push(r);
    }
    for st in &mut steps {
        st.status = weakest(st.checks.iter().map(|c| c.verdict.status));
    }
    let def = |s| {
        th.base
            .lets
            .iter()
            .find(|l| l.0 == s)
            .map_or(String::new(), |l| g.print(l.1))
    };
    TheoremReport {
        index,
        name: th.name.clone(),
        mode: th.base.mode.clone(),
        followers: inst.0.clone(),
        statement: th.base.text.clone(),
        v: th
            .terms
            .iter()
            .map(|t| (t.0.clone(), t.2.clone()))
            .collect(),
        c: def(th.c),
        d: def(th.d),
        domain: th
            .base
            .domain
            .iter()
            .map(|(v, b)| format!("{} ∈ {}", g.name(*v), b.text))
            .collect(),
        assume: th
            .base
            .assume
            .iter()
            .map(|&(l, r, h)| format!("{} {} {}", g.print(l), r.symbol(), g.print(h)))
            .collect(),
        expect: match th.expect {
            Expect::Holds => "holds",
            Expect::Fails => "fails",
            Expect::Unknown => "unknown",
        }
        .into(),
        status: weakest(steps.iter().map(|s| s.status)),
        first_failing: steps
            .iter()
            .find(|s| s.status != Status::Certified)
            .map(|s| s.number),
        steps,
        consequence: None,
        millis: start.elapsed().as_secs_f64() * 1e3,
    }
}

impl TheoremReport {
    /// Whether the verdict meets the theorem's `expect`: `holds` needs `certified`,
    /// `fails` a falsified check, `unknown` accepts anything.
    #[must_use]
    pub fn meets(&self) -> bool {
        match self.expect.as_str() {
            "holds" => self.status == Status::Certified,
            "fails" => self.status == Status::Falsified,
            _ => true,
        }
    }

    /// The chain, one line per step with its status, then the first failing step's
    /// evidence and the consequence.
    #[must_use]
    pub fn table(&self) -> String {
        let who = followers_text(&self.followers);
        let mode = self
            .mode
            .as_ref()
            .map_or(String::new(), |m| format!(" (mode {m})"));
        let mut out = format!(
            "theorem {}{who}{mode}: {}: {}{}\n",
            self.name,
            self.statement,
            self.status.name(),
            if self.meets() { "" } else { " (!)" }
        );
        let names: Vec<&str> = self.v.iter().map(|(n, _)| n.as_str()).collect();
        let terms: Vec<String> = self.v.iter().map(|(n, f)| format!("{n} = {f}")).collect();
        let _ = writeln!(
            out,
            "  V = {}, {}\n  C = {}\n  D = {}",
            names.join(" + "),
            terms.join(", "),
            self.c,
            self.d
        );
        for st in &self.steps {
            let label = st.eq.as_ref().map_or(String::new(), |e| format!(" ({e})"));
            let _ = writeln!(
                out,
                "  {:>2}{:<8} {:<58} {:<17} {}",
                st.number,
                label,
                trunc(&st.statement, 58),
                st.status.name(),
                step_evidence(st)
            );
        }
        if let Some(k) = self.first_failing {
            out.push_str(&self.steps[k - 1].failure());
        }
        if let Some(c) = &self.consequence {
            out.push_str(&c.table());
        }
        out
    }
}

fn followers_text(f: &[u32]) -> String {
    if f.is_empty() {
        return String::new();
    }
    let list: Vec<String> = f.iter().map(u32::to_string).collect();
    format!(" [followers {}]", list.join(", "))
}

fn trunc(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(n - 1).collect::<String>())
    }
}

/// A step's evidence in a few words: its checks and their methods, or the first that fails.
fn step_evidence(st: &StepReport) -> String {
    if let Some(c) = st
        .checks
        .iter()
        .find(|c| c.verdict.status != Status::Certified)
    {
        return format!("{}: {}", c.label, evidence(&c.verdict));
    }
    let methods: Vec<String> = st
        .checks
        .iter()
        .map(|c| format!("{}: {}", c.label, c.verdict.method()))
        .collect();
    trunc(&methods.join("; "), 120)
}

/// A verdict's evidence in a few words.
fn evidence(v: &Verdict) -> String {
    if let Some(c) = &v.counterexample {
        return match &c.undefined {
            Some(_) => "undefined at a point of the domain".into(),
            None => format!("counterexample, margin {:.3e}", c.margin),
        };
    }
    match (&v.samples, &v.reason) {
        (_, Some(r)) if v.status == Status::Inconclusive => trunc(r, 100),
        (Some(s), _) => format!("{} samples, worst margin {:.3e}", s.n, s.worst_margin),
        (None, Some(r)) => trunc(r, 100),
        (None, None) => v.method(),
    }
}

impl StepReport {
    /// The first check of the step that is not certified, with its full evidence.
    #[must_use]
    pub fn failure(&self) -> String {
        let Some(c) = self
            .checks
            .iter()
            .find(|c| c.verdict.status != Status::Certified)
        else {
            return String::new();
        };
        let mut out = format!(
            "  first failing step {}: {} ({}): {}\n    statement: {}\n",
            self.number,
            c.label,
            c.verdict.status.name(),
            evidence(&c.verdict),
            c.statement
        );
        if let Some(d) = &c.derived {
            let _ = writeln!(out, "    derived: {}", trunc(d, 400));
        }
        if let Some(x) = &c.verdict.counterexample {
            let at: Vec<String> = c
                .variables
                .iter()
                .zip(&x.point)
                .map(|(n, v)| format!("{n} = {v:?}"))
                .collect();
            let _ = writeln!(
                out,
                "    breaks at: {}\n    lhs = {:e}, rhs = {:e}, margin = {:e}",
                at.join(", "),
                x.lhs,
                x.rhs,
                x.margin
            );
            if let Some(u) = &x.undefined {
                let _ = writeln!(out, "    {u}");
            }
        }
        if let Some(r) = &c.verdict.reason {
            let _ = writeln!(out, "    not certified: {}", trunc(r, 400));
        }
        out
    }
}

/// For a generated test: loads the spec `spec_text` (named `file` in errors), checks its
/// theorem `index` with default settings (and its consequence, where the spec has a run
/// to simulate), and returns the report when every instance meets the theorem's
/// `expect`, else the report as the error.
///
/// # Errors
/// The spec does not load, there is no theorem `index`, or the expectation is not met.
pub fn check_theorem(spec_text: &str, file: &str, index: usize) -> Result<String, String> {
    let spec = Spec::parse(spec_text, file).map_err(|e| e.to_string())?;
    if index >= spec.theorems.len() {
        return Err(format!(
            "{file} has {} theorems, no theorem {index}",
            spec.theorems.len()
        ));
    }
    let reports = verify_theorem(&spec, index, &Settings::default());
    let mut out = String::new();
    for r in &reports {
        let text = r.table();
        if !r.meets() {
            return Err(format!(
                "theorem {}: expected `{}`, found `{}`\n{text}",
                r.name,
                r.expect,
                r.status.name()
            ));
        }
        out.push_str(&text);
    }
    Ok(out)
}
