//! Verifying the claims of a spec: one [`ClaimReport`] per claim and set of parameter
//! values, a terminal table, JSON, and the test hooks.
//!
//! A claim that uses the spec's parameters is verified once per distinct set of the values
//! it uses across the followers (the report names the followers); a claim over its own
//! variables only is verified once.
//!
//! For the CLI: [`run_cli`]. For a generated test (one per claim, e.g. from a `certify!`
//! macro): [`check_claim`], which fails with the report line and the breaking point when
//! the verdict does not meet the claim's `expect`.

use crate::claim::{self, Problem, Settings, Status, Verdict};
use crate::theorem::{self, TheoremReport};
use aftc_core::spec::{Claim, Enough, Expect, Spec, Theorem};
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::time::Instant;

/// The verdict on one claim instance, with what the claim says.
#[derive(Clone, Debug, Serialize)]
pub struct ClaimReport {
    /// The claim's position in the spec's `[[claims]]`.
    pub index: usize,
    /// The equation number.
    pub eq: String,
    /// The claim's name.
    pub name: String,
    /// `lhs rel rhs` as written.
    pub statement: String,
    /// `lhs rel rhs` as derived from the spec (signals inlined, `dot()` taken, `with`
    /// substituted, parameters at their values), where that differs from the statement.
    pub derived: Option<String>,
    /// The domain as written, one `var ∈ interval` per variable.
    pub domain: Vec<String>,
    /// The assumptions as written.
    pub assume: Vec<String>,
    /// The claim's note.
    pub note: String,
    /// What the claim's author expects: `holds`, `fails` or `unknown` (report only).
    #[serde(serialize_with = "expect_name")]
    pub expect: Expect,
    /// The weakest status that meets `holds`: `certified`, `certified-except` or `sampled`.
    #[serde(serialize_with = "enough_name")]
    pub enough: Enough,
    /// The followers whose parameter values this instance uses (empty: no parameters used,
    /// or a spec of one system).
    pub followers: Vec<u32>,
    /// The domain's variables, in the order of the points in the verdict.
    pub variables: Vec<String>,
    /// Links between the domain's variables (`l = l_d + Φ_l s_l` where the spec defines
    /// `s_l` from `l`): the falsifier's points satisfy them, a proof does not need them.
    pub links: Vec<String>,
    /// The methods used.
    pub method: String,
    /// The verdict.
    pub verdict: Verdict,
    /// Wall time, milliseconds.
    pub millis: f64,
}

/// Every claim of a spec.
#[derive(Clone, Debug, Serialize)]
pub struct SpecReport {
    /// The spec's name.
    pub spec: String,
    /// One report per claim instance.
    pub claims: Vec<ClaimReport>,
    /// One report per theorem instance, when theorems were asked for (see [`run_cli`]).
    pub theorems: Vec<TheoremReport>,
    /// The selected claims that were not run because the run was interrupted (`(eq) name`;
    /// empty when it was not).
    pub not_run: Vec<String>,
    /// Whether the run was interrupted ([`Settings::interrupt`]): claims running then end
    /// `inconclusive`, and those not started are in `not_run`.
    pub interrupted: bool,
    /// Wall time, milliseconds.
    pub millis: f64,
}

fn expect_name<S: serde::Serializer>(e: &Expect, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(e.name())
}

fn enough_name<S: serde::Serializer>(e: &Enough, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(e.name())
}

/// The followers of an instance, the index of the first, and the parameter values it uses
/// (all parameters).
type Instance = (Vec<u32>, usize, Vec<f64>);

/// The sets of parameter values `claim` needs: `(followers, values)`, one per distinct set.
fn instances(spec: &Spec, claim: &Claim) -> Result<Vec<Instance>, String> {
    let table = spec
        .param_table(claim.mode.as_deref(), &[])
        .map_err(|e| e.to_string())?;
    let used: Vec<usize> = claim::used_parameters(spec, claim)
        .iter()
        .filter_map(|s| spec.params.iter().position(|p| p.sym == *s))
        .collect();
    let mut out: Vec<(Instance, Vec<f64>)> = Vec::new();
    for (f, vals) in table.values.iter().enumerate() {
        let key: Vec<f64> = used.iter().map(|&i| vals[i]).collect();
        match out.iter_mut().find(|(_, k)| *k == key) {
            Some((inst, _)) => inst.0.push(spec.followers[f]),
            None => out.push(((vec![spec.followers[f]], f, vals.clone()), key)),
        }
    }
    if used.is_empty() {
        out.iter_mut().for_each(|(inst, _)| inst.0.clear());
    }
    Ok(out.into_iter().map(|(inst, _)| inst).collect())
}

/// What an instance's problem adds to its report (see [`ClaimReport`]).
#[derive(Default)]
struct Setup {
    followers: Vec<u32>,
    variables: Vec<String>,
    links: Vec<String>,
    derived: Option<String>,
}

/// The report of one instance of claim `index`.
fn report(
    spec: &Spec,
    index: usize,
    instance: Setup,
    verdict: Verdict,
    millis: f64,
) -> ClaimReport {
    let claim = &spec.claims[index];
    let g = &spec.graph;
    ClaimReport {
        index,
        eq: claim.eq.clone().unwrap_or_default(),
        name: claim.name.clone(),
        statement: claim.text.clone(),
        derived: instance.derived.filter(|d| *d != claim.text),
        domain: claim
            .domain
            .iter()
            .map(|(v, b)| format!("{} ∈ {}", g.name(*v), b.text))
            .collect(),
        assume: claim
            .assume
            .iter()
            .map(|&(l, r, h)| format!("{} {} {}", g.print(l), r.symbol(), g.print(h)))
            .collect(),
        note: claim.note.clone(),
        expect: claim.expect,
        enough: claim.enough,
        // One system: no followers to tell apart.
        followers: match spec.followers.len() {
            1 => Vec::new(),
            _ => instance.followers,
        },
        variables: instance.variables,
        links: instance.links,
        method: verdict.method(),
        verdict,
        millis,
    }
}

/// Verifies claim `index` of `spec`, once per set of parameter values it uses.
pub fn verify_claim(spec: &Spec, index: usize, s: &Settings) -> Vec<ClaimReport> {
    let claim = &spec.claims[index];
    let insts = match instances(spec, claim) {
        Ok(i) => i,
        Err(e) => {
            let none = Setup::default();
            return vec![report(spec, index, none, claim::inconclusive(e), 0.0)];
        }
    };
    insts
        .into_iter()
        .map(|(followers, first, values)| {
            let start = Instant::now();
            let s = Settings {
                budget: s.budget.with(&claim.budget),
                ..s.clone()
            };
            let (setup, verdict) = match Problem::new(spec, claim, first, &values) {
                Ok(mut p) => {
                    let v = claim::run(&mut p, &s, claim.enough);
                    let setup = Setup {
                        followers,
                        variables: p.domain.names(),
                        links: p.links(),
                        derived: Some(p.derived_text()),
                    };
                    (setup, v)
                }
                Err(e) => {
                    let setup = Setup {
                        followers,
                        ..Setup::default()
                    };
                    (setup, claim::inconclusive(e))
                }
            };
            let millis = start.elapsed().as_secs_f64() * 1e3;
            report(spec, index, setup, verdict, millis)
        })
        .collect()
}

/// Whether the filter `f` selects the claim: its equation number is `f`; or, for `=NAME`,
/// its name is `NAME`; or else its name contains `f` (ignoring case, in both forms).
pub fn selects(c: &Claim, f: &str) -> bool {
    let name = c.name.to_lowercase();
    match f.strip_prefix('=') {
        Some(exact) => name == exact.trim().to_lowercase(),
        None => c.eq.as_deref() == Some(f) || name.contains(&f.to_lowercase()),
    }
}

/// Verifies every claim that `filter` [`selects`] (all without one), the claims in
/// parallel (rayon); `progress` is called with each claim's label as it starts.
/// Once `s.interrupt` is raised no further claim starts.
pub fn verify_spec(
    spec: &Spec,
    filter: Option<&str>,
    s: &Settings,
    progress: &(dyn Fn(&str) + Sync),
) -> SpecReport {
    let start = Instant::now();
    let chosen: Vec<usize> = (0..spec.claims.len())
        .filter(|&i| {
            let c = &spec.claims[i];
            filter.is_none_or(|f| selects(c, f))
        })
        .collect();
    let label = |i: usize| {
        let c = &spec.claims[i];
        c.eq.as_ref()
            .map_or_else(|| c.name.clone(), |eq| format!("({eq}) {}", c.name))
    };
    let per_claim: Vec<Option<Vec<ClaimReport>>> = chosen
        .par_iter()
        .map(|&i| {
            if s.interrupt.is_raised() {
                return None;
            }
            progress(&label(i));
            Some(verify_claim(spec, i, s))
        })
        .collect();
    let not_run = chosen
        .iter()
        .zip(&per_claim)
        .filter(|(_, r)| r.is_none())
        .map(|(&i, _)| label(i))
        .collect();
    SpecReport {
        spec: spec.name.clone(),
        claims: per_claim.into_iter().flatten().flatten().collect(),
        theorems: Vec::new(),
        not_run,
        interrupted: s.interrupt.is_raised(),
        millis: start.elapsed().as_secs_f64() * 1e3,
    }
}

/// Whether the filter `f` selects the theorem: its name contains `f` (ignoring case).
pub fn selects_theorem(t: &Theorem, f: &str) -> bool {
    t.name.to_lowercase().contains(&f.to_lowercase())
}

/// Checks every theorem whose name contains `filter` (all without one), each with its
/// consequence along the scenario, the theorems in parallel; `progress` is called with each
/// theorem's name as it starts. Once `s.interrupt` is raised no further theorem starts.
pub fn verify_theorems(
    spec: &Spec,
    filter: Option<&str>,
    s: &Settings,
    progress: &(dyn Fn(&str) + Sync),
) -> Vec<TheoremReport> {
    let chosen: Vec<usize> = (0..spec.theorems.len())
        .filter(|&i| filter.is_none_or(|f| selects_theorem(&spec.theorems[i], f)))
        .collect();
    let per: Vec<Vec<TheoremReport>> = chosen
        .par_iter()
        .map(|&i| {
            if s.interrupt.is_raised() {
                return Vec::new();
            }
            progress(&format!("theorem {}", spec.theorems[i].name));
            let mut r = theorem::verify_theorem(spec, i, s);
            theorem::consequence(spec, i, &mut r, s);
            r
        })
        .collect();
    per.into_iter().flatten().collect()
}

/// Whether the verdict meets the claim's `expect`: `holds` needs `certified` (or
/// `certified-except` or `sampled` where the claim's `enough` allows it), `fails` needs
/// `falsified`. A claim with `expect = "unknown"` has nothing to meet: it is an error here,
/// so that no test passes by saying nothing. The error is the report line with its details
/// (the counterexample, the reason).
///
/// # Errors
/// The expectation is not met, or there is none.
pub fn expectation_met(r: &ClaimReport) -> Result<(), String> {
    let found = r.verdict.status.name();
    match meets(r) {
        Some(true) => Ok(()),
        Some(false) => Err(format!(
            "claim ({}) {}: expected `{}`, found `{found}`\n{}\n{}",
            r.eq,
            r.name,
            r.expect.name(),
            r.line(),
            r.details()
        )),
        None => Err(format!(
            "claim ({}) {}: `expect = \"unknown\"` gives nothing to check (found `{found}`): \
             say `holds` or `fails`",
            r.eq, r.name
        )),
    }
}

/// Whether the verdict meets the claim's `expect` (see [`expectation_met`]); `None` for a
/// claim without one (`unknown`: reported, never counted as met).
fn meets(r: &ClaimReport) -> Option<bool> {
    let st = r.verdict.status;
    match r.expect {
        Expect::Holds => Some(match st {
            Status::Certified => true,
            Status::CertifiedExcept => r.enough != Enough::Certified,
            Status::Sampled => r.enough == Enough::Sampled,
            _ => false,
        }),
        Expect::Fails => Some(st == Status::Falsified),
        Expect::Unknown => None,
    }
}

/// For a generated test: loads the spec `spec_text` (named `file` in errors), verifies its
/// claim `index` with default settings, and returns the report lines when every instance
/// meets the claim's expectation, else the failure message of [`expectation_met`].
///
/// # Errors
/// The spec does not load, there is no claim `index`, no instance of it was verified (a
/// spec without followers), or an instance does not meet the claim's expectation (or it
/// has none).
pub fn check_claim(spec_text: &str, file: &str, index: usize) -> Result<String, String> {
    let spec = Spec::parse(spec_text, file).map_err(|e| e.to_string())?;
    if index >= spec.claims.len() {
        return Err(format!(
            "{file} has {} claims, no claim {index}",
            spec.claims.len()
        ));
    }
    let reports = verify_claim(&spec, index, &Settings::default());
    if reports.is_empty() {
        let c = &spec.claims[index];
        return Err(format!(
            "claim ({}) {}: no instance was verified ({file} gives it no parameter values)",
            c.eq.as_deref().unwrap_or(""),
            c.name
        ));
    }
    let mut out = String::new();
    for r in &reports {
        expectation_met(r)?;
        out.push_str(&r.details());
    }
    Ok(out)
}

/// For the CLI's `aftc verify`: verifies the claims of `spec` (those matching
/// `claim_filter`, see [`verify_spec`]) with `settings`, then, with `theorems`, its
/// theorems (those whose name contains the filter, see [`verify_theorems`]), calling
/// `progress` with each name before it runs. Returns the printed report (the table with
/// details, or pretty JSON of [`SpecReport`] when `json`) and the report.
pub fn run_cli(
    spec: &Spec,
    (claim_filter, theorems): (Option<&str>, bool),
    json: bool,
    settings: &Settings,
    progress: &(dyn Fn(&str) + Sync),
) -> (String, SpecReport) {
    let mut report = verify_spec(spec, claim_filter, settings, progress);
    if theorems && !report.interrupted {
        report.theorems = verify_theorems(spec, claim_filter, settings, progress);
        report.interrupted = settings.interrupt.is_raised();
    }
    let text = if json {
        serde_json::to_string_pretty(&report).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    } else {
        report.table()
    };
    (text, report)
}

impl SpecReport {
    /// Whether no claim misses its expectation (never after an interruption); claims
    /// without one (`expect = "unknown"`) are reported only.
    pub fn all_met(&self) -> bool {
        !self.interrupted
            && self.claims.iter().all(|c| meets(c) != Some(false))
            && self.theorems.iter().all(TheoremReport::meets)
    }

    /// The terminal table, then each claim's details.
    pub fn table(&self) -> String {
        let mut out = format!(
            "{:<12} {:<NAME_WIDTH$} {:<20} {:<22} {:>8}  {}\n",
            "eq", "claim", "status", "method", "ms", "evidence"
        );
        for c in &self.claims {
            let _ = writeln!(out, "{}", c.line());
        }
        let count = |m: Option<bool>| self.claims.iter().filter(|c| meets(c) == m).count();
        let without = match count(None) {
            0 => String::new(),
            n => format!(" ({n} without one: `expect = \"unknown\"`)"),
        };
        let _ = writeln!(
            out,
            "{}/{} claims meet their expectation{without}; {:.0} ms",
            count(Some(true)),
            self.claims.len(),
            self.millis
        );
        if !self.theorems.is_empty() {
            let met = self.theorems.iter().filter(|t| t.meets()).count();
            let certified = self
                .theorems
                .iter()
                .filter(|t| t.status == Status::Certified)
                .count();
            let _ = writeln!(
                out,
                "{met}/{} theorems meet their expectation, {certified} certified",
                self.theorems.len()
            );
        }
        if self.interrupted {
            let _ = writeln!(
                out,
                "INTERRUPTED: the claims running then are inconclusive; {} not run{}{}",
                self.not_run.len(),
                if self.not_run.is_empty() { "" } else { ": " },
                self.not_run.join(", ")
            );
        }
        out.push('\n');
        for t in &self.theorems {
            out.push_str(&t.table());
            out.push('\n');
        }
        for c in &self.claims {
            out.push_str(&c.details());
        }
        out
    }
}

/// `text` broken at spaces into lines of at most `width` characters (a longer word is
/// cut).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        let (n, w) = (line.chars().count(), word.chars().count());
        if n > 0 && n + 1 + w > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
        while line.chars().count() > width {
            let head: String = line.chars().take(width).collect();
            line = line.chars().skip(width).collect();
            lines.push(head);
        }
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    lines
}

fn trunc(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(n - 1).collect::<String>())
    }
}

/// The width of the table's claim column.
const NAME_WIDTH: usize = 50;

impl ClaimReport {
    /// The claim's rows of the table: its name (and followers) wrapped in the claim column,
    /// the verdict on the first row.
    pub fn line(&self) -> String {
        let name = format!("{}{}", self.name, self.followers_text());
        let names = wrap(&name, NAME_WIDTH);
        let mark = if meets(self) == Some(false) {
            " (!)"
        } else {
            ""
        };
        let mut out = format!(
            "{:<12} {:<NAME_WIDTH$} {:<20} {:<22} {:>8.1}  {}",
            self.eq_label(),
            names[0],
            format!("{}{mark}", self.verdict.status.name()),
            trunc(&self.method, 22),
            self.millis,
            self.evidence()
        );
        for more in &names[1..] {
            let _ = write!(out, "\n{:<12} {more}", "");
        }
        out
    }

    /// `(eq)`, or nothing for a claim without an equation number.
    fn eq_label(&self) -> String {
        if self.eq.is_empty() {
            String::new()
        } else {
            format!("({})", self.eq)
        }
    }

    /// ` [followers 1, 3]` when the instance uses the parameters of some followers only.
    fn followers_text(&self) -> String {
        if self.followers.is_empty() {
            return String::new();
        }
        let list: Vec<String> = self.followers.iter().map(u32::to_string).collect();
        format!(" [followers {}]", list.join(", "))
    }

    /// The evidence in a few words.
    pub fn evidence(&self) -> String {
        let v = &self.verdict;
        if let Some(c) = &v.counterexample {
            return match &c.undefined {
                Some(_) => "undefined at a point of the domain".into(),
                None => format!("counterexample, margin {:.3e}", c.margin),
            };
        }
        if matches!(v.status, Status::Certified | Status::CertifiedExcept) {
            return v
                .proofs
                .iter()
                .map(proof_summary)
                .collect::<Vec<_>>()
                .join("; ");
        }
        match (&v.samples, &v.reason) {
            (Some(s), _) => format!("{} samples, worst margin {:.3e}", s.n, s.worst_margin),
            (None, Some(r)) => r.clone(),
            (None, None) => String::new(),
        }
    }

    /// The claim, its domain, and the full evidence (counterexample, proofs, reason).
    pub fn details(&self) -> String {
        let v = &self.verdict;
        let mut out = format!(
            "{}{}{}: {}\n  statement: {}\n  domain: {}\n",
            match self.eq_label().as_str() {
                "" => String::new(),
                l => format!("{l} "),
            },
            self.name,
            self.followers_text(),
            v.status.name(),
            self.statement,
            self.domain.join(", ")
        );
        if let Some(d) = &self.derived {
            let _ = writeln!(out, "  derived: {d}");
        }
        if !self.assume.is_empty() {
            let _ = writeln!(out, "  assuming: {}", self.assume.join(", "));
        }
        if !self.links.is_empty() {
            let _ = writeln!(
                out,
                "  linked: {} (points checked satisfy these)",
                self.links.join("; ")
            );
        }
        if let Some(c) = &v.counterexample {
            let (at, l, r, m) = (self.point_text(&c.point), c.lhs, c.rhs, c.margin);
            let _ = writeln!(
                out,
                "  breaks at: {at}\n  lhs = {l:e}, rhs = {r:e}, margin = {m:e}"
            );
            if let Some(u) = &c.undefined {
                let _ = writeln!(out, "  {u}");
            }
            if let Some(x) = &c.exact {
                let at: Vec<String> = self
                    .variables
                    .iter()
                    .zip(x)
                    .map(|(n, v)| format!("{n} = {v}"))
                    .collect();
                let _ = writeln!(
                    out,
                    "  exactly at: {} (a corner of the domain)",
                    at.join(", ")
                );
            }
        }
        for p in &v.proofs {
            let _ = writeln!(out, "  proof: {}", proof_detail(p));
        }
        if !v.uncovered.is_empty() {
            let _ = writeln!(
                out,
                "  NOT covered by the proof (strips at excluded ends): {}",
                v.uncovered.join("; ")
            );
        }
        if let Some(s) = &v.samples {
            let _ = writeln!(out, "  samples: {}", self.samples_text(s));
        }
        if let Some(r) = &v.reason {
            let _ = writeln!(out, "  not certified: {r}");
        }
        out
    }

    /// `name = value, …` for a point of the domain.
    fn point_text(&self, x: &[f64]) -> String {
        let at: Vec<String> = self
            .variables
            .iter()
            .zip(x)
            .map(|(n, v)| format!("{n} = {v:?}"))
            .collect();
        at.join(", ")
    }

    fn samples_text(&self, s: &claim::SampleSummary) -> String {
        let mut out = format!("{}, worst margin {:e}", s.n, s.worst_margin);
        if s.worst_margin < 0.0 {
            out.push_str(" (not a confirmed violation)");
        }
        if s.infeasible > 0 {
            let _ = write!(out, "; {} outside the assumptions", s.infeasible);
        }
        if let Some(x) = &s.nonfinite_point {
            let n = s.nonfinite;
            let _ = write!(
                out,
                "; {n} not finite in f64 (excluded), e.g. at {}",
                self.point_text(x)
            );
        }
        out
    }
}

fn proof_summary(p: &claim::Proof) -> String {
    use claim::Proof as P;
    match p {
        P::Linked { links } => format!("{} links substituted", links.len()),
        P::Case { side } => format!("case {side}"),
        P::Generalized { replaced } => format!("{} |X| arguments free", replaced.len()),
        P::Sign { facts, .. } => format!("exact, {} facts", facts.len()),
        P::FactProducts { products, .. } => format!("{products} products of facts, exact"),
        P::QuadraticForm { y, minors, .. } => {
            format!("yᵀQy in ({}), {minors} minors >= 0", y.join(", "))
        }
        P::Certificate {
            method,
            size,
            margin,
            residual_bound,
            ..
        } => {
            format!(
                "{method}: {size} values, margin {margin:.2e}, residual <= {residual_bound:.1e}"
            )
        }
        P::BranchAndBound { boxes, min_lower } => {
            format!("{boxes} boxes, min lower {min_lower:.2e}")
        }
        P::Defined { conditions } => format!("defined ({} conditions)", conditions.len()),
    }
}

/// `, from: a; b` for the facts a proof used, or that it used none.
fn from(facts: &[String]) -> String {
    match facts.is_empty() {
        true => " (no facts needed)".into(),
        false => format!(", from: {}", facts.join("; ")),
    }
}

fn proof_detail(p: &claim::Proof) -> String {
    use claim::Proof as P;
    match p {
        P::Case { side } => format!("in the case {side}:"),
        P::Linked { links } => format!(
            "proven in the closed loop's coordinates, where {}",
            links.join("; ")
        ),
        P::Generalized { replaced } => format!(
            "proven for every real value of: {} (a stronger claim)",
            replaced.join("; ")
        ),
        P::Sign { piece, facts } => format!("sign analysis of the {piece}{}", from(facts)),
        P::FactProducts { products, facts } => {
            format!(
                "a nonnegative combination of {products} products of: {}",
                facts.join("; ")
            )
        }
        P::QuadraticForm { y, minors, facts } => {
            format!(
                "quadratic form in ({}), its {minors} principal minors >= 0{}",
                y.join(", "),
                from(facts)
            )
        }
        P::Certificate {
            method,
            size,
            pieces,
            degree,
            n_vars,
            margin,
            residual_bound,
            min_eigenvalue,
            exact,
        } => format!(
            "{method} certificate ({size} values, {pieces} pieces) of a degree-{degree} polynomial in {n_vars} variables, checked: margin {margin:e}, residual bound {residual_bound:e}{}{}",
            min_eigenvalue.map_or(String::new(), |e| format!(", min eigenvalue >= {e:e}")),
            if *exact { ", exact identity" } else { "" }
        ),
        P::BranchAndBound { boxes, min_lower } => {
            format!("interval branch-and-bound, {boxes} boxes, smallest lower bound {min_lower:e}")
        }
        P::Defined { conditions } => {
            format!("defined on the whole domain: {}", conditions.join("; "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::wrap;

    #[test]
    fn long_names_wrap_at_spaces_and_nothing_is_lost() {
        let name = "Δ of the Lyapunov function along the loop, |Δ| bounded [followers 1, 3]";
        let lines = wrap(name, 20);
        assert!(lines.iter().all(|l| l.chars().count() <= 20), "{lines:?}");
        assert_eq!(lines.join(" "), name);
        assert_eq!(wrap("short", 20), ["short"]);
        assert_eq!(wrap("", 20), [""]);
        assert_eq!(wrap("abcdefghij", 4), ["abcd", "efgh", "ij"]);
    }
}
