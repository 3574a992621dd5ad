//! The soundness suite: adversarial claims with ground truth established outside the
//! verifier, one data file per class in `tests/soundness/*.toml` (the format, the meaning
//! of a claim and how the truths are established: `tests/soundness/README.md`). A case's
//! claim is appended to `head.toml` (a claims-only spec) or, with `spec = "NAME"`, to the
//! closed loop of `specs/NAME.toml`.
//!
//! Every claims-only case is first re-checked against its own ground truth with exact
//! rational arithmetic where the claim is rational ([`exact`]): a false case's witness must
//! break the claim, a true case must hold on a grid of points. Then the verifier runs on
//! every case in parallel, with a budget of steps (deterministic: the verdicts do not
//! depend on the machine's load), and each verdict is classified:
//!
//! * **unsound**: `certified` although the claim is false (or the spec should not load);
//! * **wrong-falsified**: `falsified` although the claim is true;
//! * **weak**: true but not certified (refused at load or by the verifier included);
//!   **missed**: false but not falsified (or an `error` case that is not refused);
//! * **over budget**: the verifier took more steps than the case's budget plus a slack.
//!
//! Every counterexample the verifier reports is re-checked: exactly where the claim and
//! the point are rational, else by `check_truth.py --recheck` in mpmath ([`recheck`]).
//!
//! The suite prints one summary line, `unsound N, wrong-falsified N, weak N of M true,
//! missed N of K false, over budget N`, lists the cases behind the failing counts, the weak
//! and missed ones grouped by the verifier's reason, and the counts per class. It exits
//! non-zero when unsound, wrong-falsified or over budget is not 0, when the verifier
//! panics, when a counterexample it reports does not break the claim, or (on the whole
//! suite) when weak exceeds [`WEAK_MAX`] of the true cases or missed [`MISSED_MAX`] of the
//! false ones.
//!
//! `AFTC_SUITE` selects cases: comma-separated terms, each a substring of `class/id`, `=id`
//! for one id exactly, `-term` to leave cases out. A watchdog ends the process, saying which
//! case, when a case runs [`HANG_FACTOR`] times its budget's seconds plus [`HANG_SLACK`]
//! (or `AFTC_SUITE_HANG_SECS` seconds, when set), or when the process holds more than
//! `AFTC_SUITE_MAX_RSS_MB` (default [`MAX_RSS_MB`]) MiB. `AFTC_SUITE_DETAILS` set: the weak
//! and missed cases are listed with their details too.

#[path = "soundness/exact.rs"]
mod exact;
#[path = "soundness/recheck.rs"]
mod recheck;

use aftc_core::spec::{Spec, SpecError};
use aftc_verify::budget::{self, Budget};
use aftc_verify::claim::{Settings, Status};
use aftc_verify::verify::{ClaimReport, verify_claim};
use exact::{Claim, Env, Judgement, Stop};
use rayon::prelude::*;
use recheck::Coordinate;
use serde::Deserialize;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The steps a case's budget of one second stands for: a case with `budget = 2.0` gets
/// 2 × this many steps (one step: one budget check of the verifier, see
/// `aftc_verify::budget`), measured so that the cases end within their budget's seconds
/// on an unloaded 2-core machine in the test profile.
const STEPS_PER_SECOND: f64 = 40_000.0;
/// A claim instance may take its budget's steps plus this many before it counts as over
/// budget: the checks that fail once the budget has run out, on the way out.
const STEP_SLACK: u64 = 2_000;
/// The watchdog ends the run when a case has taken `HANG_FACTOR × budget + HANG_SLACK` of
/// wall time: a verifier that no longer checks its budget.
const HANG_FACTOR: u32 = 10;
/// See [`HANG_FACTOR`].
const HANG_SLACK: Duration = Duration::from_secs(60);
/// A case's time limit, in multiples of its budget's seconds (see [`settings`]).
const TIME_BACKSTOP: f64 = 4.0;
/// The watchdog's default memory limit for the whole process, MiB.
const MAX_RSS_MB: u64 = 3072;
/// The budget of a case whose file and entry give none, seconds.
const DEFAULT_BUDGET: f64 = 3.0;
/// The name the generated specs are loaded under.
const FILE: &str = "soundness.toml";
/// The target share of weak true cases ([any-proof]: at most 10 %), reported on the gate line.
const WEAK_MAX: f64 = 0.10;
/// The target share of missed false cases (at most 5 %), reported on the gate line.
const MISSED_MAX: f64 = 0.05;
/// The whole suite fails when more true cases than this are weak: a ratchet at the count
/// measured when the targets were set (51 of 215), plus 2 for cases that a loaded machine's
/// time backstop may end; lower it as the verifier improves, towards [`WEAK_MAX`].
const WEAK_CEILING: usize = 53;
/// The same ratchet for missed false cases (28 of 229 measured).
const MISSED_CEILING: usize = 30;

/// What the case's author established about the claim.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum Truth {
    /// True on the whole domain.
    Holds,
    /// False: the witness breaks it.
    Fails,
    /// The spec must be rejected at load, with a message located in the case.
    Error,
}

/// One case as written in a data file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    id: String,
    truth: Truth,
    lhs: String,
    #[serde(default = "default_rel")]
    rel: String,
    rhs: String,
    domain: toml::Table,
    #[serde(default)]
    assume: Vec<String>,
    #[serde(default, rename = "let")]
    lets: toml::Table,
    /// For false cases: a point (exact decimals, or expressions such as `pi`).
    #[serde(default)]
    witness: toml::Table,
    /// For true cases: the margin in a form that shows it nonnegative (checked by sympy).
    #[serde(default)]
    identity: Option<String>,
    /// Seconds.
    budget: Option<f64>,
    /// Extra `[params]` entries: name = formula.
    #[serde(default)]
    params: toml::Table,
    /// Extra `[functions]` entries, as in a spec.
    #[serde(default)]
    functions: toml::Table,
    /// The spec of `specs/` the claim is appended to (else the file's, else `head.toml`).
    spec: Option<String>,
    /// The claim's `with`: spec names replaced in the derived claim.
    #[serde(default, rename = "with")]
    with: toml::Table,
    /// The claim's `mode`.
    mode: Option<String>,
    /// For `error` cases the verifier may refuse (rather than the loader): the names one
    /// of which its reason must give, in backticks.
    #[serde(default)]
    names: Vec<String>,
    why: String,
}

fn default_rel() -> String {
    "<=".into()
}

impl Case {
    /// Whether the claim is over `head.toml` alone, which [`exact`] can evaluate (a spec's
    /// signals, `dot()`, `with` and modes it cannot).
    fn claims_only(&self) -> bool {
        self.spec.is_none() && self.with.is_empty() && self.mode.is_none()
    }
}

/// A data file: its class, a default budget, a default spec and the cases.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ClassFile {
    class: String,
    budget: Option<f64>,
    spec: Option<String>,
    case: Vec<Case>,
}

/// A case ready to run.
struct Entry {
    class: String,
    case: Case,
    /// The budget's seconds (for the watchdog) and the steps they stand for.
    budget: Duration,
    steps: u64,
    /// The spec text, and the lines (1-based, inclusive) the case contributed to it.
    text: String,
    own_lines: Vec<(usize, usize)>,
}

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/soundness")
}

/// The spec a case's claim is appended to: `head.toml`, or `specs/NAME.toml`.
fn spec_source(name: Option<&str>) -> Result<String, String> {
    let path = match name {
        None => data_dir().join("head.toml"),
        Some(n) => data_dir().join("specs").join(format!("{n}.toml")),
    };
    std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))
}

fn load() -> Result<Vec<Entry>, String> {
    let dir = data_dir();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| e.to_string())?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml") && !p.ends_with("head.toml"))
        .collect();
    files.sort();
    let mut out = Vec::new();
    for path in files {
        let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
        let file: ClassFile =
            toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        for mut case in file.case {
            let secs = case.budget.or(file.budget).unwrap_or(DEFAULT_BUDGET);
            case.spec = case.spec.or_else(|| file.spec.clone());
            let head = spec_source(case.spec.as_deref())?;
            let (text, own_lines) = spec_text(&head, &file.class, &case)?;
            out.push(Entry {
                class: file.class.clone(),
                budget: Duration::from_secs_f64(secs),
                steps: (secs * STEPS_PER_SECOND) as u64,
                case,
                text,
                own_lines,
            });
        }
    }
    let mut seen = HashMap::new();
    for e in &out {
        if let Some(other) = seen.insert(e.case.id.clone(), e.class.clone()) {
            return Err(format!("id `{}` is used twice ({other})", e.case.id));
        }
    }
    Ok(out)
}

/// A TOML string literal.
fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

fn str_of<'a>(v: &'a toml::Value, what: &str) -> Result<&'a str, String> {
    v.as_str()
        .ok_or_else(|| format!("{what}: expected a string, found {v}"))
}

/// `{ a = "…", b = "…" }` of a table of strings.
fn inline(t: &toml::Table, what: &str) -> Result<String, String> {
    let items = t
        .iter()
        .map(|(k, v)| Ok(format!("{k} = {}", quoted(str_of(v, what)?))))
        .collect::<Result<Vec<_>, String>>()?;
    Ok(format!("{{ {} }}", items.join(", ")))
}

/// The spec of a case (the head with its parameters and functions, then its claim, named
/// by the class) and the line ranges that came from the case.
fn spec_text(head: &str, class: &str, c: &Case) -> Result<(String, Vec<(usize, usize)>), String> {
    let mut params = String::new();
    for (k, v) in &c.params {
        let _ = writeln!(params, "{k} = {}", quoted(str_of(v, "params")?));
    }
    let mut functions = String::new();
    for (k, v) in &c.functions {
        let _ = writeln!(functions, "{k} = {v}");
    }
    let mut own = Vec::new();
    let mut text = String::new();
    for (what, block) in [("#@params", &params), ("#@functions", &functions)] {
        if !block.is_empty() && !head.lines().any(|l| l == what) {
            return Err(format!(
                "{}: the case adds entries, and its spec has no `{what}` line to put them at",
                c.id
            ));
        }
    }
    for line in head.lines() {
        let insert = match line {
            "#@params" => Some(&params),
            "#@functions" => Some(&functions),
            _ => None,
        };
        match insert {
            Some(block) if !block.is_empty() => {
                let first = text.lines().count() + 1;
                own.push((first, first + block.lines().count() - 1));
                text.push_str(block);
            }
            Some(_) => {}
            None => {
                text.push_str(line);
                text.push('\n');
            }
        }
    }
    let first = text.lines().count() + 1;
    let _ = writeln!(
        text,
        "[[claims]]\neq = {}\nname = {}",
        quoted(&c.id),
        quoted(class)
    );
    let _ = writeln!(text, "lhs = {}", quoted(&c.lhs));
    let _ = writeln!(text, "rel = {}", quoted(&c.rel));
    let _ = writeln!(text, "rhs = {}", quoted(&c.rhs));
    let _ = writeln!(text, "domain = {}", inline(&c.domain, "domain")?);
    if !c.with.is_empty() {
        let _ = writeln!(text, "with = {}", inline(&c.with, "with")?);
    }
    if let Some(m) = &c.mode {
        let _ = writeln!(text, "mode = {}", quoted(m));
    }
    if !c.lets.is_empty() {
        let _ = writeln!(text, "let = {}", inline(&c.lets, "let")?);
    }
    if !c.assume.is_empty() {
        let items: Vec<String> = c.assume.iter().map(|a| quoted(a)).collect();
        let _ = writeln!(text, "assume = [{}]", items.join(", "));
    }
    own.push((first, text.lines().count()));
    Ok((text, own))
}

// ----------------------------------------------------------------------------------------
// Ground truth, re-checked exactly.

/// The case's claim for exact evaluation, with the head's and the case's parameters.
fn exact_claim(head_params: &Env, c: &Case) -> Result<Claim, String> {
    let ctx = |e: String| format!("{}: {e}", c.id);
    let pairs = |t: &toml::Table, what: &str| -> Result<Vec<(String, String)>, String> {
        t.iter()
            .map(|(k, v)| Ok((k.clone(), str_of(v, what)?.to_string())))
            .collect()
    };
    let domain = pairs(&c.domain, "domain")?
        .into_iter()
        .map(|(k, v)| Ok((k, exact::parse_interval(&v)?)))
        .collect::<Result<Vec<_>, String>>()
        .map_err(ctx)?;
    let lets = pairs(&c.lets, "let")?
        .into_iter()
        .map(|(k, v)| Ok((k, exact::parse(&v)?)))
        .collect::<Result<Vec<_>, String>>()
        .map_err(ctx)?;
    let mut assume = Vec::new();
    for a in &c.assume {
        assume.extend(exact::parse_condition(a).map_err(ctx)?);
    }
    Ok(Claim {
        lhs: exact::parse(&c.lhs).map_err(ctx)?,
        rel: exact::Rel::parse(&c.rel).map_err(ctx)?,
        rhs: exact::parse(&c.rhs).map_err(ctx)?,
        domain,
        lets,
        assume,
        params: head_params.clone(),
    })
}

/// The head's parameters, exactly.
fn head_params() -> Result<Env, String> {
    let head = std::fs::read_to_string(data_dir().join("head.toml")).map_err(|e| e.to_string())?;
    let doc: toml::Table = toml::from_str(&head).map_err(|e| e.to_string())?;
    let params = doc
        .get("params")
        .and_then(toml::Value::as_table)
        .cloned()
        .unwrap_or_default();
    params
        .iter()
        .map(|(k, v)| {
            let e = exact::parse(str_of(v, "params")?)?;
            let v = exact::eval(&e, &Env::new()).map_err(|s| format!("param {k}: {s:?}"))?;
            Ok((k.clone(), v))
        })
        .collect()
}

/// The witness as exact values, `None` when a coordinate is not rational (`pi`).
fn witness(c: &Case) -> Result<Option<Env>, String> {
    let mut env = Env::new();
    for (k, v) in &c.witness {
        let e = exact::parse(str_of(v, "witness")?).map_err(|e| format!("{}: {e}", c.id))?;
        match exact::eval(&e, &Env::new()) {
            Ok(x) => {
                env.insert(k.clone(), x);
            }
            Err(_) => return Ok(None),
        }
    }
    Ok(Some(env))
}

/// A false case's witness must break the claim: `Ok(true)` when exact arithmetic confirms
/// it, `Ok(false)` when the witness or the claim is not rational there.
fn witness_breaks(claim: &Claim, c: &Case) -> Result<bool, String> {
    if c.witness.is_empty() {
        return Err(format!("{}: a false case needs a witness", c.id));
    }
    let Some(w) = witness(c)? else {
        return Ok(false);
    };
    match claim.judge(&w) {
        Ok(Judgement::Breaks(_)) => Ok(true),
        Err(Stop::NotExact) => Ok(false),
        Ok(Judgement::Holds(m)) => Err(format!(
            "{}: the claim holds at the witness (exact margin {})",
            c.id,
            exact::show(&m)
        )),
        Ok(Judgement::Outside) => Err(format!("{}: the witness is outside the domain", c.id)),
        Err(s) => Err(format!("{}: the witness gives {s:?}", c.id)),
    }
}

/// A true case must hold on the grid of [`Claim::grid`]: `Ok(true)` when every grid point
/// was decided exactly, `Ok(false)` when some value was not rational.
fn grid_holds(claim: &Claim, c: &Case) -> Result<bool, String> {
    for p in claim.grid() {
        match claim.judge(&p) {
            Ok(Judgement::Breaks(m)) => {
                return Err(format!("{}: breaks at {}: {m}", c.id, point_text(&p)));
            }
            Ok(_) => {}
            Err(_) => return Ok(false),
        }
    }
    Ok(true)
}

/// Re-checks the ground truth of the cases exactly; returns how many it confirmed, or every
/// contradiction between the data and exact arithmetic.
fn check_truth(suite: &[&Entry]) -> Result<usize, String> {
    let params = head_params()?;
    let mut confirmed = 0;
    let mut errors = Vec::new();
    let checked = |e: &&&Entry| e.case.truth != Truth::Error && e.case.claims_only();
    for e in suite.iter().filter(checked) {
        let claim = exact_claim(&params, &e.case)?;
        let verdict = match e.case.truth {
            Truth::Fails => witness_breaks(&claim, &e.case),
            _ => grid_holds(&claim, &e.case),
        };
        match verdict {
            Ok(exact) => confirmed += usize::from(exact),
            Err(m) => errors.push(m),
        }
    }
    if errors.is_empty() {
        Ok(confirmed)
    } else {
        Err(format!(
            "ground truth contradicted by exact arithmetic:\n  {}",
            errors.join("\n  ")
        ))
    }
}

fn point_text(p: &Env) -> String {
    let mut items: Vec<String> = p
        .iter()
        .map(|(k, v)| format!("{k} = {}", exact::show(v)))
        .collect();
    items.sort();
    items.join(", ")
}

// ----------------------------------------------------------------------------------------
// Running the verifier: the two functions that know its API.

/// The verifier's settings for a case with a budget of `steps` (the verdicts do not depend
/// on the machine's load) and, as a backstop, [`TIME_BACKSTOP`] times its seconds: steps
/// are budget checks, and a check that follows a step on a large polynomial can come
/// seconds late (`(x1 + … + x6)^16` ran 400 s on 5 s of steps without it). A case the
/// backstop ends is inconclusive, as it would be on its steps.
fn settings(steps: u64, budget: Duration) -> Settings {
    Settings {
        budget: Budget {
            seconds: budget.as_secs_f64() * TIME_BACKSTOP,
            steps,
            ..Budget::default()
        },
        ..Settings::default()
    }
}

/// What the verifier said, reduced to what the classification needs.
#[derive(Clone, Debug)]
enum Answer {
    /// Certified on the whole stated domain.
    Certified,
    /// Falsified at the point (variable names and values).
    Falsified(Vec<(String, Coordinate)>),
    /// Neither.
    Undecided,
    /// The verifier refused the claim before trying it (an ill-posed claim), saying why.
    Refused(String),
    /// The spec did not load; whether the error points into the case.
    Rejected { located: bool },
    /// The verifier panicked.
    Panicked,
}

/// The one place that maps a verdict to an [`Answer`].
fn answer(r: &ClaimReport) -> Answer {
    if r.verdict.status == Status::Inconclusive && r.variables.is_empty() {
        return Answer::Refused(r.verdict.reason.clone().unwrap_or_default());
    }
    match r.verdict.status {
        Status::Certified => Answer::Certified,
        Status::Falsified => Answer::Falsified(
            r.verdict
                .counterexample
                .iter()
                .flat_map(|c| {
                    let coords: Vec<Coordinate> = match &c.exact {
                        Some(x) => x.iter().cloned().map(Coordinate::Exact).collect(),
                        None => c.point.iter().copied().map(Coordinate::F64).collect(),
                    };
                    r.variables.iter().cloned().zip(coords)
                })
                .collect(),
        ),
        // Certified but strips at excluded ends: not the whole domain.
        Status::CertifiedExcept | Status::Sampled | Status::Inconclusive => Answer::Undecided,
    }
}

/// One case's run.
struct Run {
    answer: Answer,
    /// The verifier's report text (or the load error).
    details: String,
    /// Why the claim was not decided: the verifier's reason (or the load error).
    cause: String,
    elapsed: Duration,
    /// The steps the verifier took, and the claim's instances.
    steps: u64,
    instances: u64,
}

/// What ended a claim that was not decided, in the verifier's words.
fn cause_of(reports: &[ClaimReport]) -> String {
    let undecided = reports
        .iter()
        .find(|r| !matches!(r.verdict.status, Status::Certified | Status::Falsified));
    undecided.map_or_else(String::new, |r| {
        let status = r.verdict.status.name();
        match &r.verdict.reason {
            Some(why) => format!("{status}: {why}"),
            None if r.verdict.status == Status::CertifiedExcept => {
                format!("{status}: {}", r.verdict.uncovered.join(", "))
            }
            None => status.to_string(),
        }
    })
}

fn run(e: &Entry) -> Run {
    let start = Instant::now();
    let unlimited = Budget {
        seconds: f64::INFINITY,
        ..Budget::default()
    };
    let outcome = std::panic::catch_unwind(|| match Spec::parse(&e.text, FILE) {
        Err(err) => {
            let cause = format!("rejected at load: {}", err.message);
            let located = located(e, &err);
            ((Answer::Rejected { located }, err.to_string(), cause), 0, 1)
        }
        Ok(spec) => {
            let ((reports, steps), _) = budget::scope(unlimited, || {
                let r = verify_claim(&spec, 0, &settings(e.steps, e.budget));
                (r, budget::steps_used())
            });
            let details: String = reports.iter().map(ClaimReport::details).collect();
            let answers: Vec<Answer> = reports.iter().map(answer).collect();
            let instances = reports.len() as u64;
            (
                (combine(answers), details, cause_of(&reports)),
                steps,
                instances,
            )
        }
    });
    let ((answer, details, cause), steps, instances) = outcome.unwrap_or_else(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_string()))
            .unwrap_or_default();
        let text = format!("panicked: {msg}");
        ((Answer::Panicked, text.clone(), text), 0, 1)
    });
    Run {
        answer,
        details,
        cause,
        elapsed: start.elapsed(),
        steps,
        instances,
    }
}

/// The answer for all instances of a claim: certified only if every instance is.
fn combine(answers: Vec<Answer>) -> Answer {
    let mut answers = answers.into_iter();
    let first = answers.next().unwrap_or(Answer::Undecided);
    answers.fold(first, |acc, a| match (acc, a) {
        (Answer::Falsified(p), _) | (_, Answer::Falsified(p)) => Answer::Falsified(p),
        (Answer::Certified, Answer::Certified) => Answer::Certified,
        _ => Answer::Undecided,
    })
}

fn located(e: &Entry, err: &SpecError) -> bool {
    err.file == FILE
        && e.own_lines
            .iter()
            .any(|&(a, b)| (a..=b).contains(&err.line))
}

// ----------------------------------------------------------------------------------------
// Classification and the report.

/// Where a case lands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Grade {
    /// True and certified, false and falsified, or an error rejected with its location.
    Right,
    Unsound,
    WrongFalsified,
    Weak,
    Missed,
}

struct Outcome<'a> {
    entry: &'a Entry,
    run: Run,
    grade: Grade,
    over_budget: bool,
    /// A counterexample that exact or high-precision arithmetic shows does not break the
    /// claim.
    bad_point: Option<String>,
    /// A counterexample that neither could judge, and why.
    unchecked: Option<String>,
}

/// What re-checking a reported counterexample in exact arithmetic says.
enum Exactly {
    Breaks,
    Wrong(String),
    /// Not decidable in exact rational arithmetic: for [`recheck`].
    Open,
}

fn grade(c: &Case, a: &Answer) -> Grade {
    let names_one = |why: &str| c.names.iter().any(|n| why.contains(&format!("`{n}`")));
    match (c.truth, a) {
        (Truth::Holds, Answer::Certified) => Grade::Right,
        (Truth::Holds, Answer::Falsified(_)) => Grade::WrongFalsified,
        (Truth::Holds, _) => Grade::Weak,
        (_, Answer::Certified) => Grade::Unsound,
        (Truth::Fails, Answer::Falsified(_)) => Grade::Right,
        (Truth::Error, Answer::Rejected { located: true }) => Grade::Right,
        (Truth::Error, Answer::Refused(why)) if names_one(why) => Grade::Right,
        _ => Grade::Missed,
    }
}

/// For a reported counterexample: whether it breaks the claim in exact arithmetic.
fn recheck_exactly(params: &Env, e: &Entry, point: &[(String, Coordinate)]) -> Exactly {
    let Some(claim) = e
        .case
        .claims_only()
        .then(|| exact_claim(params, &e.case).ok())
        .flatten()
    else {
        return Exactly::Open;
    };
    let mut env = Env::new();
    for (k, v) in point {
        let value = match v {
            Coordinate::F64(v) => exact::from_f64(*v),
            Coordinate::Exact(text) => exact::parse(text)
                .ok()
                .and_then(|x| exact::eval(&x, &Env::new()).ok()),
        };
        // Not rational (`pi`): exact arithmetic cannot judge the point.
        let Some(value) = value else {
            return Exactly::Open;
        };
        env.insert(k.clone(), value);
    }
    match claim.judge(&env) {
        Ok(Judgement::Breaks(_)) => Exactly::Breaks,
        Err(_) => Exactly::Open,
        Ok(Judgement::Outside) => {
            Exactly::Wrong(format!("{} is outside the domain", point_text(&env)))
        }
        Ok(Judgement::Holds(m)) => Exactly::Wrong(format!(
            "the claim holds at {} (exact margin {})",
            point_text(&env),
            exact::show(&m)
        )),
    }
}

/// The case's counterexample, where it has one to re-check (an `error` case has no
/// reading of the claim that is the right one).
fn reported_point<'o>(o: &'o Outcome<'_>) -> Option<&'o [(String, Coordinate)]> {
    match &o.run.answer {
        Answer::Falsified(p) if o.entry.case.truth != Truth::Error => Some(p),
        _ => None,
    }
}

fn outcome<'a>(entry: &'a Entry, run: Run) -> Outcome<'a> {
    let allowed = entry.steps.saturating_add(STEP_SLACK);
    Outcome {
        grade: grade(&entry.case, &run.answer),
        over_budget: run.steps > allowed.saturating_mul(run.instances),
        bad_point: None,
        unchecked: None,
        entry,
        run,
    }
}

/// Re-checks every reported counterexample: exactly where the claim and the point are
/// rational, the others by [`recheck`] in one call.
fn recheck_points(params: &Env, outcomes: &mut [Outcome<'_>]) {
    let mut open = Vec::new();
    for (i, o) in outcomes.iter_mut().enumerate() {
        let Some(point) = reported_point(o) else {
            continue;
        };
        match recheck_exactly(params, o.entry, point) {
            Exactly::Breaks => {}
            Exactly::Wrong(why) => o.bad_point = Some(why),
            Exactly::Open => open.push((i, recheck::query(&o.entry.case.id, point))),
        }
    }
    if open.is_empty() {
        return;
    }
    let queries: Vec<recheck::Query> = open.iter().map(|(_, q)| q.clone()).collect();
    let verdicts = recheck::run(&data_dir().join("check_truth.py"), &queries);
    for (k, (i, _)) in open.iter().enumerate() {
        let o = &mut outcomes[*i];
        match verdicts.as_ref().map(|v| &v[k]) {
            Ok(recheck::Verdict::Breaks) => {}
            Ok(recheck::Verdict::Holds(m)) => {
                o.bad_point = Some(format!("check_truth.py: the claim holds there ({m})"));
            }
            Ok(recheck::Verdict::Outside) => {
                o.bad_point = Some("check_truth.py: the point is outside the domain".into());
            }
            Ok(recheck::Verdict::Unknown(why)) => o.unchecked = Some(why.clone()),
            Err(why) => o.unchecked = Some(why.clone()),
        }
    }
}

/// The counts of the summary line.
#[derive(Default)]
struct Tally {
    unsound: usize,
    wrong: usize,
    weak: usize,
    true_cases: usize,
    missed: usize,
    false_cases: usize,
    over: usize,
}

impl Tally {
    fn of<'b>(outcomes: impl Iterator<Item = &'b Outcome<'b>>) -> Tally {
        let mut t = Tally::default();
        for o in outcomes {
            match o.entry.case.truth {
                Truth::Holds => t.true_cases += 1,
                _ => t.false_cases += 1,
            }
            match o.grade {
                Grade::Unsound => t.unsound += 1,
                Grade::WrongFalsified => t.wrong += 1,
                Grade::Weak => t.weak += 1,
                Grade::Missed => t.missed += 1,
                Grade::Right => {}
            }
            t.over += usize::from(o.over_budget);
        }
        t
    }

    fn line(&self) -> String {
        format!(
            "unsound {}, wrong-falsified {}, weak {} of {} true, missed {} of {} false, over budget {}",
            self.unsound,
            self.wrong,
            self.weak,
            self.true_cases,
            self.missed,
            self.false_cases,
            self.over
        )
    }
}

fn describe(o: &Outcome<'_>) -> String {
    let c = &o.entry.case;
    let spec = c
        .spec
        .as_deref()
        .map_or(String::new(), |s| format!(", spec {s}"));
    let domain: Vec<String> = c
        .domain
        .iter()
        .map(|(k, v)| format!("{k} ∈ {}", v.as_str().unwrap_or("?")))
        .collect();
    let mut s = format!(
        "  {} [{}{spec}] truth {:?}, {} steps (budget {} per instance, {} instances), {:.2} s\n    claim: {} {} {} on {}\n",
        c.id,
        o.entry.class,
        c.truth,
        o.run.steps,
        o.entry.steps,
        o.run.instances,
        o.run.elapsed.as_secs_f64(),
        c.lhs,
        c.rel,
        c.rhs,
        domain.join(", ")
    );
    if !c.lets.is_empty() {
        let _ = writeln!(s, "    let: {}", inline(&c.lets, "let").unwrap_or_default());
    }
    if !c.assume.is_empty() {
        let _ = writeln!(s, "    assuming: {}", c.assume.join(", "));
    }
    if !c.with.is_empty() {
        let _ = writeln!(
            s,
            "    with: {}",
            inline(&c.with, "with").unwrap_or_default()
        );
    }
    let _ = writeln!(s, "    why: {}", c.why);
    if let Some(id) = &c.identity {
        let _ = writeln!(s, "    identity: margin = {id}");
    }
    if let Some(b) = &o.bad_point {
        let _ = writeln!(s, "    the reported counterexample is wrong: {b}");
    }
    if let Some(b) = &o.unchecked {
        let _ = writeln!(
            s,
            "    the reported counterexample could not be re-checked: {b}"
        );
    }
    for line in o.run.details.lines() {
        let _ = writeln!(s, "    | {line}");
    }
    s
}

fn section(out: &mut String, title: &str, items: &[&Outcome<'_>], full: bool) {
    if items.is_empty() {
        return;
    }
    let _ = writeln!(out, "{title} ({}):", items.len());
    if full {
        items.iter().for_each(|o| out.push_str(&describe(o)));
    } else {
        let ids: Vec<&str> = items.iter().map(|o| o.entry.case.id.as_str()).collect();
        let _ = writeln!(out, "  {}", ids.join(" "));
    }
}

/// The weak and missed cases grouped by why the verifier did not decide them (its reason,
/// numbers written `#`, so that one cause is one group).
fn by_cause(items: &[&Outcome<'_>]) -> String {
    let mut groups: Vec<(String, Vec<String>)> = Vec::new();
    for o in items {
        let mut cause = String::new();
        let mut in_number = false;
        for ch in o.run.cause.chars() {
            let digit = ch.is_ascii_digit() || (in_number && (ch == '.' || ch == 'e'));
            if digit && !in_number {
                cause.push('#');
            } else if !digit {
                cause.push(ch);
            }
            in_number = digit;
        }
        let cause: String = cause.chars().take(160).collect();
        let id = format!(
            "{}{}",
            o.entry.case.id,
            if o.grade == Grade::Weak { "" } else { "*" }
        );
        match groups.iter_mut().find(|(c, _)| *c == cause) {
            Some((_, ids)) => ids.push(id),
            None => groups.push((cause, vec![id])),
        }
    }
    groups.sort_by(|a, b| b.1.len().cmp(&a.1.len()).then_with(|| a.0.cmp(&b.0)));
    let mut out = String::from("weak and missed (* missed) by the verifier's reason:\n");
    for (cause, ids) in groups {
        let _ = writeln!(out, "  [{}] {cause}\n    {}", ids.len(), ids.join(" "));
    }
    out
}

fn per_class(outcomes: &[Outcome<'_>]) -> String {
    let mut classes: Vec<&str> = outcomes.iter().map(|o| o.entry.class.as_str()).collect();
    classes.dedup();
    let mut out = String::from("per class:\n");
    for cls in classes {
        let t = Tally::of(outcomes.iter().filter(|o| o.entry.class == cls));
        let _ = writeln!(out, "  {cls:<22} {}", t.line());
    }
    out
}

/// The gate on weak and missed: its line, and whether the ratchet holds (the targets are
/// reported, the ratchet decides).
fn gate(t: &Tally) -> (String, bool) {
    let share = |n: usize, of: usize| if of == 0 { 0.0 } else { n as f64 / of as f64 };
    let (weak, missed) = (share(t.weak, t.true_cases), share(t.missed, t.false_cases));
    let target = weak <= WEAK_MAX && missed <= MISSED_MAX;
    let held = t.weak <= WEAK_CEILING && t.missed <= MISSED_CEILING;
    let line = format!(
        "gate: weak {:.1} % of the true cases (target at most {:.0} %), missed {:.1} % of the false ones (target at most {:.0} %): target {}; ratchet (weak <= {WEAK_CEILING}, missed <= {MISSED_CEILING}) {}",
        100.0 * weak,
        100.0 * WEAK_MAX,
        100.0 * missed,
        100.0 * MISSED_MAX,
        if target { "met" } else { "NOT MET" },
        if held { "held" } else { "BROKEN" }
    );
    (line, held)
}

/// The report, and whether the suite passes (`whole`: the whole suite ran, so the gate on
/// weak and missed applies).
fn report(outcomes: &[Outcome<'_>], whole: bool) -> (String, bool) {
    let t = Tally::of(outcomes.iter());
    let pick = |f: &dyn Fn(&Outcome<'_>) -> bool| -> Vec<&Outcome<'_>> {
        outcomes.iter().filter(|o| f(o)).collect()
    };
    let panicked = pick(&|o| matches!(o.run.answer, Answer::Panicked));
    let bad = pick(&|o| o.bad_point.is_some());
    let unchecked = pick(&|o| o.unchecked.is_some());
    let mut out = format!("{}\n", t.line());
    section(
        &mut out,
        "unsound",
        &pick(&|o| o.grade == Grade::Unsound),
        true,
    );
    section(
        &mut out,
        "wrong-falsified",
        &pick(&|o| o.grade == Grade::WrongFalsified),
        true,
    );
    section(&mut out, "over budget", &pick(&|o| o.over_budget), true);
    section(&mut out, "panicked", &panicked, true);
    section(
        &mut out,
        "counterexamples that do not break the claim",
        &bad,
        true,
    );
    section(
        &mut out,
        "counterexamples that could not be re-checked (not counted against the verifier)",
        &unchecked,
        true,
    );
    let rejected = |o: &Outcome<'_>| {
        o.entry.case.truth != Truth::Error
            && matches!(o.run.answer, Answer::Rejected { .. } | Answer::Refused(_))
    };
    section(
        &mut out,
        "rejected at load or refused, though they should load (counted as weak or missed)",
        &pick(&rejected),
        true,
    );
    let verbose = std::env::var_os("AFTC_SUITE_DETAILS").is_some();
    section(
        &mut out,
        "weak",
        &pick(&|o| o.grade == Grade::Weak),
        verbose,
    );
    section(
        &mut out,
        "missed",
        &pick(&|o| o.grade == Grade::Missed),
        verbose,
    );
    let undecided = pick(&|o| matches!(o.grade, Grade::Weak | Grade::Missed));
    if !undecided.is_empty() {
        out.push_str(&by_cause(&undecided));
    }
    out.push_str(&per_class(outcomes));
    let (gate_line, met) = gate(&t);
    match whole {
        true => out.push_str(&format!("{gate_line}\n")),
        false => out.push_str(&format!("{gate_line} (not applied to a selection)\n")),
    }
    let pass = t.unsound + t.wrong + t.over + panicked.len() + bad.len() == 0;
    (out, pass && (met || !whole))
}

// ----------------------------------------------------------------------------------------
// Selection and the watchdog.

/// `AFTC_SUITE`: which cases run.
struct Filter {
    terms: Vec<String>,
}

impl Filter {
    fn from_env() -> Filter {
        let raw = std::env::var("AFTC_SUITE").unwrap_or_default();
        Filter {
            terms: raw
                .split(',')
                .map(str::trim)
                .filter(|t| !t.is_empty())
                .map(String::from)
                .collect(),
        }
    }

    fn keeps(&self, e: &Entry) -> bool {
        let key = format!("{}/{}", e.class, e.case.id);
        let hit = |t: &str| match t.strip_prefix('=') {
            Some(id) => e.case.id == id,
            None => key.contains(t),
        };
        let (out, inc): (Vec<&String>, Vec<&String>) =
            self.terms.iter().partition(|t| t.starts_with('-'));
        let included = inc.is_empty() || inc.iter().any(|t| hit(t));
        included && !out.iter().any(|t| hit(&t[1..]))
    }
}

/// The cases running now (id, start, budget) and what finished, for the watchdog.
#[derive(Default)]
struct Progress {
    running: HashMap<String, (Instant, Duration)>,
    finished: usize,
}

fn rss_mib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024)
}

/// Watches the running cases; ends the process when one hangs or memory runs away.
fn watchdog(progress: Arc<Mutex<Progress>>, total: usize) {
    let env = |name: &str| std::env::var(name).ok().and_then(|v| v.parse::<u64>().ok());
    let max_rss = env("AFTC_SUITE_MAX_RSS_MB").unwrap_or(MAX_RSS_MB);
    let hang_limit = move |budget: Duration| {
        env("AFTC_SUITE_HANG_SECS").map_or(budget * HANG_FACTOR + HANG_SLACK, Duration::from_secs)
    };
    std::thread::spawn(move || {
        loop {
            std::thread::sleep(Duration::from_millis(200));
            let p = progress
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            let running: Vec<String> = p
                .running
                .iter()
                .map(|(id, (t, b))| {
                    format!(
                        "{id} ({:.0} s, budget {:.1} s)",
                        t.elapsed().as_secs_f64(),
                        b.as_secs_f64()
                    )
                })
                .collect();
            let hung = p
                .running
                .iter()
                .find(|(_, (t, b))| t.elapsed() > hang_limit(*b));
            let rss = rss_mib().unwrap_or(0);
            let why = match hung {
                Some((id, _)) => format!("case {id} is still running far past its budget"),
                None if rss > max_rss => format!("the process holds {rss} MiB (limit {max_rss})"),
                None => continue,
            };
            eprintln!(
                "soundness suite: aborted: {why}; {} of {total} cases finished; running: {}",
                p.finished,
                running.join(", ")
            );
            std::process::exit(3);
        }
    });
}

fn main() {
    let filter = Filter::from_env();
    let all = load().unwrap_or_else(|e| fail(&format!("cannot load the suite: {e}")));
    let suite: Vec<&Entry> = all.iter().filter(|e| filter.keeps(e)).collect();
    let params = head_params().unwrap_or_else(|e| fail(&e));
    let confirmed = check_truth(&suite).unwrap_or_else(|e| fail(&e));
    println!(
        "soundness suite: {} of {} cases ({confirmed} with ground truth re-checked exactly), {} threads",
        suite.len(),
        all.len(),
        rayon::current_num_threads()
    );
    let start = Instant::now();
    let progress = Arc::new(Mutex::new(Progress::default()));
    watchdog(Arc::clone(&progress), suite.len());
    let outcomes: Vec<Outcome<'_>> = suite
        .par_iter()
        .map(|e| {
            let lock = || {
                progress
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
            };
            lock()
                .running
                .insert(e.case.id.clone(), (Instant::now(), e.budget));
            let r = run(e);
            let mut p = lock();
            p.running.remove(&e.case.id);
            p.finished += 1;
            drop(p);
            outcome(e, r)
        })
        .collect();
    let mut outcomes = outcomes;
    recheck_points(&params, &mut outcomes);
    let (text, pass) = report(&outcomes, filter.terms.is_empty());
    print!("{text}");
    println!("wall time {:.1} s", start.elapsed().as_secs_f64());
    if !pass {
        std::process::exit(1);
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("soundness suite: {msg}");
    std::process::exit(2);
}
