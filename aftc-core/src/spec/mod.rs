//! The spec language: a TOML file that states a controller, its plant and its scenario
//! the way a paper does, every formula beside its equation number.
//!
//! Sections (see `specs/li2023.toml` for the full example):
//!
//! | section | holds |
//! | --- | --- |
//! | `[meta]` | `name` (a Rust identifier: the generated module), `title`, `source` |
//! | `[formation]` | `followers = [1, 2, …]`, `follows = { 1 = 0, … }` (0 is the reference robot) |
//! | `[params]` | parameters the controller knows: number, formula of earlier parameters, or one value per follower (array) |
//! | `[functions]` | user functions `{ args = [...], body = "…" }`, differentiable |
//! | `[reference]` | robot 0's exported signals as formulas of `t` |
//! | `[plant]` | `leader = { x_j = "x", … }`, `[plant.params]` (unknown to the controller), `[plant.signals]`, `[plant.states]` |
//! | `[faults]` | `channels` with healthy values and ranges, `windows` with their values, `period` |
//! | `[controller]` | `measures = [...]`, `[controller.signals]`, `[controller.states]`, `[controller.fuzzy]`, `[controller.outputs]` |
//! | `[modes]` | named parameter overrides (e.g. the traditional-FTC baseline) |
//! | `[requires]` | named conditions on parameter values (`0 < l_min < l_max`), checked at load |
//! | `[simulation]` | `t_end`, `dt`, `output` (trace interval), `transient`, `trace` (per-robot columns) |
//! | `[[figures]]` | figures of a report: `id`, `title`, `signals`, `robots`, `panels` (`robot`, `signal`, `plane`), `bounds`, `mode` or `sweep` |
//! | `[[claims]]` | inequalities of the stability proof, with their domains (for the verifier) |
//! | `[[theorems]]` | a Lyapunov function, its conclusion `dot(V) <= -C*V + D` and its proof as a chain of steps (see [`Theorem`]) |
//!
//! A signal is `name = "formula"` or `{ body = "…", eq = "17", domain = "(lo, hi)", bound = "(lo, hi)" }`:
//! `domain` is where the formulas using it are defined (leaving it stops a simulation),
//! `bound` a constraint that is monitored and reported. A state is
//! `{ init = "…", rate = "…", eq = "…" }`.

mod doc;
mod error;
mod load;
mod scope;
mod theorem;

pub use doc::Formula;
pub use error::{Source, SpecError, distance, suggest};
pub use scope::Kind;
pub use theorem::{LemmaUse, SignalBound, Step, StepRel, Theorem};

use crate::expr::{Graph, Id, Sym, ast::Rel};
use core::ops::Range;

/// The paper's spec (Li, Dong, Li, Tong 2023), embedded: the default of every command.
pub const LI2023: &str = include_str!("../../specs/li2023.toml");

/// A loaded, validated spec.
#[derive(Clone, Debug)]
pub struct Spec {
    /// `meta.name`: a Rust identifier, the name of the generated module.
    pub name: String,
    /// `meta.title`.
    pub title: String,
    /// The file it came from.
    pub source: Source,
    /// Every formula of the spec, lowered.
    pub graph: Graph,
    /// Robot numbers of the followers, in simulation order (leaders before followers).
    pub followers: Vec<u32>,
    /// The leader of each follower (same order as `followers`; 0 is the reference).
    pub leaders: Vec<u32>,
    /// Parameters in definition order (controller-known first, then plant).
    pub params: Vec<Param>,
    /// The reference robot's exported signals, formulas of `t`.
    pub reference: Vec<Def>,
    /// Leader inputs of the plant: the follower's local name and the leader's name.
    pub leader_inputs: Vec<(Sym, String)>,
    /// Names a robot exports to its followers (the remote names of `leader_inputs`).
    pub exports: Vec<String>,
    /// The plant: states and signals (no outputs).
    pub plant: Part,
    /// `[plant.frame]`: leader inputs or plant states as formulas of measured quantities.
    pub frame: Vec<(Sym, Id)>,
    /// The controller: states, signals and outputs (actuator signals).
    pub controller: Part,
    /// The plant quantities the controller measures.
    pub measures: Vec<Sym>,
    /// The fault schedule.
    pub faults: Faults,
    /// Named parameter overrides.
    pub modes: Vec<Mode>,
    /// Conditions on parameter values (checked at load for every follower).
    pub requires: Vec<Require>,
    /// Claims of the stability proof.
    pub claims: Vec<Claim>,
    /// Theorems of the stability proof, each with its proof as a chain of steps.
    pub theorems: Vec<Theorem>,
    /// Defaults of a simulation run (`[simulation]`).
    pub simulation: SimDefaults,
    /// Figures of a report (`[[figures]]`).
    pub figures: Vec<FigureDef>,
    /// The symbol of time `t`.
    pub t: Sym,
}

/// How a figure lays out its curves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Panels {
    /// One panel per robot, every signal in it.
    Robot,
    /// One panel per signal, every robot in it.
    Signal,
    /// The robots' paths in the `x`–`y` plane.
    Plane,
}

/// Which run a figure shows.
#[derive(Clone, Debug, PartialEq)]
pub enum Study {
    /// The run in this mode (`None`: no mode).
    Mode(Option<String>),
    /// The runs of a sweep (`name=v1,v2,…`, or `a+b=v1,v2,…`), overlaid.
    Sweep(String),
}

/// A figure of a report, `[[figures]]`: which signals of which robots, from which run.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureDef {
    /// File name stem and reference (e.g. `fig07`).
    pub id: String,
    /// Title.
    pub title: String,
    /// Per-robot signals to plot (trace names).
    pub signals: Vec<String>,
    /// Robot numbers to plot.
    pub robots: Vec<u32>,
    /// Layout.
    pub panels: Panels,
    /// Whether to draw the signals' bounds dashed.
    pub bounds: bool,
    /// Whether to shade the fault windows.
    pub faults: bool,
    /// Which run.
    pub study: Study,
    /// Y-axis label (default: the signal names).
    pub y_label: Option<String>,
}

/// `[simulation]`: defaults of a run, and what its trace records.
#[derive(Clone, Debug, PartialEq)]
pub struct SimDefaults {
    /// Horizon, seconds (default 100).
    pub t_end: f64,
    /// Fixed step of RK4, seconds (default 1e-3).
    pub dt: f64,
    /// Interval between trace rows, seconds (default 0.01).
    pub output: f64,
    /// Time after which errors count as "after the transient", seconds (default 20).
    pub transient: f64,
    /// Per-robot names recorded in the trace (states, signals, outputs), in column order.
    pub trace: Vec<String>,
}

/// A named formula: a signal, an output, or a reference export.
#[derive(Clone, Debug)]
pub struct Def {
    /// Its name.
    pub name: String,
    /// Its symbol.
    pub sym: Sym,
    /// Its lowered formula.
    pub expr: Id,
    /// The paper's equation number, if given.
    pub eq: Option<String>,
    /// The formula as written.
    pub formula: String,
    /// The byte range of its definition in the file.
    pub span: Range<usize>,
    /// Where formulas using it are defined; leaving it stops a simulation.
    pub domain: Option<Bound>,
    /// A constraint on it that is monitored and reported.
    pub bound: Option<Bound>,
}

/// An ODE state: its rate is a [`Def`] named after the state; `init` its initial value.
#[derive(Clone, Debug)]
pub struct State {
    /// Name, symbol, rate formula (`def.expr` is the rate), equation number.
    pub def: Def,
    /// The initial value (may use other states' initial values and signals).
    pub init: Id,
    /// The initial value's formula as written.
    pub init_formula: String,
}

/// An interval `(lo, hi]` whose ends are formulas.
#[derive(Clone, Debug)]
pub struct Bound {
    /// Lower end.
    pub lo: Id,
    /// Upper end.
    pub hi: Id,
    /// Whether `lo` is excluded.
    pub lo_open: bool,
    /// Whether `hi` is excluded.
    pub hi_open: bool,
    /// As written.
    pub text: String,
}

/// States, signals (in dependency order) and outputs of the plant or the controller.
#[derive(Clone, Debug, Default)]
pub struct Part {
    /// ODE states.
    pub states: Vec<State>,
    /// Signals, each after the signals it uses.
    pub signals: Vec<Def>,
    /// Outputs (actuator signals of the controller; none for the plant).
    pub outputs: Vec<Def>,
}

/// A parameter: one formula per follower (a number is a formula too).
#[derive(Clone, Debug)]
pub struct Param {
    /// Its name.
    pub name: String,
    /// Its symbol.
    pub sym: Sym,
    /// One formula per follower, over earlier parameters.
    pub values: Vec<Id>,
    /// Whether it belongs to the plant (unknown to the controller).
    pub plant: bool,
    /// The paper's equation number, if given.
    pub eq: Option<String>,
    /// Its unit, if given.
    pub unit: Option<String>,
    /// As written.
    pub formula: String,
    /// The byte range of its definition.
    pub span: Range<usize>,
}

/// A fault channel: a plant input that faults change (e.g. `rho_v`).
#[derive(Clone, Debug)]
pub struct Channel {
    /// Its name.
    pub name: String,
    /// Its symbol.
    pub sym: Sym,
    /// Its value while no fault window is active.
    pub healthy: Id,
    /// The range its values must stay in, checked at load.
    pub within: Option<Bound>,
    /// Its byte range in the file.
    pub span: Range<usize>,
}

/// A fault window: from `from` to `to` seconds (repeating every `period` after `from`
/// when the schedule has a period), the channels take these values.
#[derive(Clone, Debug)]
pub struct Window {
    /// Its name (e.g. "fault k = 2q+1").
    pub name: String,
    /// Start, seconds.
    pub from: f64,
    /// End (excluded), seconds.
    pub to: f64,
    /// One formula of `t` per channel (the healthy value where the window sets none).
    pub values: Vec<Id>,
    /// Where each channel's value is written (the channel's definition for healthy ones).
    pub value_spans: Vec<Range<usize>>,
    /// Its byte range in the file.
    pub span: Range<usize>,
}

/// The fault schedule, (4)–(5) in the paper: regime 0 is healthy, regime `k` is window `k-1`.
#[derive(Clone, Debug, Default)]
pub struct Faults {
    /// Equation number.
    pub eq: Option<String>,
    /// The channels.
    pub channels: Vec<Channel>,
    /// The windows.
    pub windows: Vec<Window>,
    /// The schedule repeats with this period (seconds), if given.
    pub period: Option<f64>,
}

impl Faults {
    /// The active regime at time `t` (0: healthy; `k`: window `k-1`).
    #[must_use]
    pub fn regime(&self, t: f64) -> usize {
        self.windows
            .iter()
            .position(|w| self.active(w, t))
            .map_or(0, |i| i + 1)
    }

    fn active(&self, w: &Window, t: f64) -> bool {
        if t < w.from {
            return false;
        }
        let local = match self.period {
            Some(p) if p > 0.0 => (t - w.from) % p,
            _ => t - w.from,
        };
        local < w.to - w.from
    }

    /// The times in `[0, t_end]` at which the regime changes, in order.
    #[must_use]
    pub fn switch_times(&self, t_end: f64) -> Vec<f64> {
        let mut times = Vec::new();
        for w in &self.windows {
            let mut k = 0.0;
            loop {
                let shift = self.period.map_or(0.0, |p| k * p);
                let (a, b) = (w.from + shift, w.to + shift);
                if a > t_end {
                    break;
                }
                times.push(a);
                if b <= t_end {
                    times.push(b);
                }
                if self.period.is_none_or(|p| p <= 0.0) {
                    break;
                }
                k += 1.0;
            }
        }
        times.sort_by(f64::total_cmp);
        times.dedup();
        times
    }
}

/// A named set of parameter overrides.
#[derive(Clone, Debug)]
pub struct Mode {
    /// Its name.
    pub name: String,
    /// (parameter index, value) pairs.
    pub overrides: Vec<(usize, f64)>,
}

/// A condition on parameter values (one link of a chain such as `0 < a < b`).
#[derive(Clone, Debug)]
pub struct Require {
    /// Its name (the key in `[requires]`).
    pub name: String,
    /// Left-hand side.
    pub lhs: Id,
    /// Comparison.
    pub rel: Rel,
    /// Right-hand side.
    pub rhs: Id,
    /// As written.
    pub text: String,
    /// Its byte range.
    pub span: Range<usize>,
}

/// What a claim's author expects the verifier to find.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Expect {
    /// The claim holds (a test fails unless it is certified, or sampled where allowed).
    Holds,
    /// The claim fails (a test fails unless a counterexample is found).
    Fails,
    /// No expectation: report only.
    Unknown,
}

impl Expect {
    /// The name a spec writes it with: `holds`, `fails` or `unknown`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Expect::Holds => "holds",
            Expect::Fails => "fails",
            Expect::Unknown => "unknown",
        }
    }
}

/// A verification budget as written: seconds and megabytes, each if given.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BudgetSpec {
    /// Wall-clock seconds.
    pub seconds: Option<f64>,
    /// Megabytes (10^6 bytes).
    pub memory_mb: Option<f64>,
}

impl BudgetSpec {
    /// Parses `"5s"`, `"500MB"`, `"250ms, 2GB"`.
    ///
    /// # Errors
    /// A message naming the part that is not a positive number with a unit `s`, `ms`,
    /// `MB` or `GB`.
    pub fn parse(text: &str) -> Result<BudgetSpec, String> {
        let mut b = BudgetSpec::default();
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let split = part
                .find(|c: char| c.is_ascii_alphabetic())
                .unwrap_or(part.len());
            let (num, unit) = part.split_at(split);
            let v: f64 = num
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite() && *v > 0.0)
                .ok_or_else(|| {
                    format!("`{part}`: expected a positive number with a unit (5s, 500MB)")
                })?;
            match unit.trim() {
                "s" => b.seconds = Some(v),
                "ms" => b.seconds = Some(v / 1000.0),
                "MB" => b.memory_mb = Some(v),
                "GB" => b.memory_mb = Some(v * 1000.0),
                u => {
                    return Err(format!(
                        "`{part}`: unknown unit `{u}` (use s, ms, MB or GB)"
                    ));
                }
            }
        }
        Ok(b)
    }
}

/// The name of the total time derivative along the closed loop in claims: `dot(expr)`.
pub const DOT: &str = "dot";

/// The weakest verdict a claim's author accepts for `expect = "holds"` (`enough = …`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Enough {
    /// A proof of the whole domain (the default).
    Certified,
    /// A proof of the whole domain but thin strips at excluded ends, which are reported.
    CertifiedExcept,
    /// No counterexample among the samples.
    Sampled,
}

impl Enough {
    /// The name a spec writes it with: `certified`, `certified-except` or `sampled`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Enough::Certified => "certified",
            Enough::CertifiedExcept => "certified-except",
            Enough::Sampled => "sampled",
        }
    }
}

/// An inequality `lhs rel rhs` over a domain, from the spec's `[[claims]]`.
#[derive(Clone, Debug)]
pub struct Claim {
    /// The paper's equation number (or a name), if given.
    pub eq: Option<String>,
    /// A short name.
    pub name: String,
    /// The expectation.
    pub expect: Expect,
    /// The weakest verdict that meets `expect = "holds"`.
    pub enough: Enough,
    /// The claim's own verification budget (`budget = "5s, 500MB"`), what it sets.
    pub budget: BudgetSpec,
    /// Left-hand side.
    pub lhs: Id,
    /// Comparison (`<=`, `<`, `>=`, `>`, or `=` for an identity).
    pub rel: Rel,
    /// Right-hand side.
    pub rhs: Id,
    /// The variables and their ranges, in order.
    pub domain: Vec<(Sym, Bound)>,
    /// Further assumptions relating the variables (`abs(vj) <= vbar`).
    pub assume: Vec<(Id, Rel, Id)>,
    /// The claim's `let`s: named definitions (leaves in the sides), in order.
    pub lets: Vec<(Sym, Id)>,
    /// `with = { v = "alpha_v" }`: spec names replaced in the derived claim.
    pub with: Vec<(Sym, Id)>,
    /// The definitions (`let`s, signals, outputs) that the claim's sides name, and those
    /// that the named `let`s name in turn, each once: the claim is undefined wherever one
    /// of them is, even where its sides as lowered no longer hold it (`0*r`, `r - r`,
    /// `r^0` are lowered to constants).
    pub mentions: Vec<Sym>,
    /// The mode whose parameter values the claim is verified with (`None`: the spec's).
    pub mode: Option<String>,
    /// The statement as written (`lhs rel rhs`).
    pub text: String,
    /// A note (e.g. how the claim is read).
    pub note: String,
    /// Its byte range.
    pub span: Range<usize>,
}

/// Parameter values of every follower, after modes and overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamTable {
    /// `values[f][p]`: parameter `p` of follower `f` (order of `Spec::params`).
    pub values: Vec<Vec<f64>>,
}

/// A `--set`/mode override that does not fit the spec.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum OverrideError {
    /// No parameter of that name.
    #[error("`--set {name}=…`: no parameter `{name}`{hint}")]
    UnknownParam {
        /// The name given.
        name: String,
        /// A suggestion.
        hint: String,
    },
    /// No mode of that name.
    #[error("no mode `{name}`; the spec has: {known}")]
    UnknownMode {
        /// The name given.
        name: String,
        /// The modes the spec has.
        known: String,
    },
    /// A requirement fails after the override.
    #[error("{0}")]
    Requirement(String),
}

impl Spec {
    /// Loads and validates a spec from its text; `file` names it in errors.
    ///
    /// # Errors
    /// The first [`SpecError`] found, located in the file.
    pub fn parse(text: &str, file: &str) -> Result<Spec, SpecError> {
        load::load(Source {
            file: file.to_string(),
            text: text.to_string(),
        })
    }

    /// The embedded paper spec, [`LI2023`].
    ///
    /// # Errors
    /// Only if the embedded file is broken (a test guards against that).
    pub fn default_spec() -> Result<Spec, SpecError> {
        Spec::parse(LI2023, "li2023.toml")
    }

    /// Reads and loads a spec file.
    ///
    /// # Errors
    /// When the file cannot be read (reported at 1:1) or does not load.
    pub fn from_file(path: &std::path::Path) -> Result<Spec, SpecError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SpecError {
            file: file.clone(),
            line: 1,
            col: 1,
            field: "(file)".into(),
            message: format!("cannot read: {e}"),
            span: 0..0,
        })?;
        Spec::parse(&text, &file)
    }

    /// An error located at the definition of the signal, state or output `name` (at the
    /// top of the file if there is none).
    #[must_use]
    pub fn error_at(&self, name: &str, message: impl Into<String>) -> SpecError {
        let parts = [(&self.plant, "plant"), (&self.controller, "controller")];
        let found = parts.iter().find_map(|(p, part)| {
            let defs = [("signals", &p.signals), ("outputs", &p.outputs)];
            let sig = defs.iter().find_map(|(k, v)| {
                v.iter()
                    .find(|d| d.name == name)
                    .map(|d| (d.span.clone(), format!("{part}.{k}.{name}")))
            });
            sig.or_else(|| {
                p.states
                    .iter()
                    .find(|s| s.def.name == name)
                    .map(|s| (s.def.span.clone(), format!("{part}.states.{name}")))
            })
        });
        let (span, field) = found.unwrap_or((0..0, name.to_string()));
        self.source.error(span, &field, message)
    }

    /// The index of the parameter `name`.
    #[must_use]
    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }

    /// The index of follower robot `robot` in `followers`.
    #[must_use]
    pub fn follower_index(&self, robot: u32) -> Option<usize> {
        self.followers.iter().position(|&r| r == robot)
    }
}
