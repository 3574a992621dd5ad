//! Name resolution of a spec: what kind of thing every name is, and which kinds each part
//! of the spec may use (the controller, for one, cannot use what the plant hides).

use crate::expr::lower::Scope;
use crate::expr::{FnId, Graph, Id, Sym};
use core::ops::Range;
use std::collections::{HashMap, HashSet};

/// What a name of the spec stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Time `t`, seconds.
    Time,
    /// A parameter the controller knows.
    Param,
    /// A plant parameter (unknown to the controller).
    PlantParam,
    /// A signal of the reference robot 0 (a `[reference]` entry, seen only inside it).
    Reference,
    /// What a follower's plant reads of its leader (e.g. `x_j`).
    LeaderInput,
    /// A plant ODE state.
    PlantState,
    /// A plant signal.
    PlantSignal,
    /// A fault channel (e.g. `rho_v`).
    FaultChannel,
    /// A controller ODE state.
    CtrlState,
    /// A controller signal.
    CtrlSignal,
    /// A controller output (actuator signal).
    Output,
    /// A claim's own variable.
    ClaimVar,
    /// A user function's argument.
    Arg,
}

impl Kind {
    /// How the kind reads in a message.
    #[must_use]
    pub fn describe(self) -> &'static str {
        match self {
            Kind::Time => "time",
            Kind::Param => "a parameter",
            Kind::PlantParam => "a plant parameter",
            Kind::Reference => "a reference signal",
            Kind::LeaderInput => "a leader input of the plant",
            Kind::PlantState => "a plant state",
            Kind::PlantSignal => "a plant signal",
            Kind::FaultChannel => "a fault channel",
            Kind::CtrlState => "a controller state",
            Kind::CtrlSignal => "a controller signal",
            Kind::Output => "a controller output",
            Kind::ClaimVar => "a claim variable",
            Kind::Arg => "a function argument",
        }
    }
}

/// One name of the spec.
#[derive(Clone, Debug)]
pub struct Name {
    /// Its kind.
    pub kind: Kind,
    /// Its symbol.
    pub sym: Sym,
    /// Where it is defined (the key's byte range).
    pub span: Range<usize>,
    /// Its lowered definition (signals and outputs, once lowered).
    pub def: Option<Id>,
}

/// Every name of the spec.
#[derive(Clone, Debug, Default)]
pub struct Namespace {
    /// By name.
    pub names: HashMap<String, Name>,
    /// User functions by name.
    pub functions: HashMap<String, FnId>,
}

/// A view of the namespace for lowering one formula: which kinds it may use, the
/// measured names (for the controller), and local bindings that shadow the rest.
pub struct View<'a> {
    /// The namespace.
    pub ns: &'a Namespace,
    /// The kinds this formula may use.
    pub allowed: &'a [Kind],
    /// For the controller: which plant names it measures.
    pub measured: Option<&'a HashSet<String>>,
    /// Local bindings (claim `let`s, template names of fuzzy laws).
    pub locals: &'a [(String, Id)],
    /// What the formula is, for messages ("the controller", "a parameter").
    pub context: &'a str,
}

impl View<'_> {
    /// Why this formula may not use `name`, of kind `n.kind`: the rule that keeps it out.
    fn refuse(&self, name: &str, n: &Name) -> String {
        let base = format!(
            "`{name}` is {}, which {} cannot use",
            n.kind.describe(),
            self.context
        );
        let controller = self.measured.is_some();
        let why = match n.kind {
            Kind::PlantParam if controller => {
                "the plant's parameters are unknown to the controller".to_string()
            }
            Kind::FaultChannel if controller => {
                "the faults are unknown to the controller (it sees only their effect on what it measures)"
                    .to_string()
            }
            Kind::PlantState | Kind::PlantSignal | Kind::LeaderInput if controller => {
                let mut list: Vec<&str> =
                    self.measured.into_iter().flatten().map(String::as_str).collect();
                list.sort_unstable();
                format!(
                    "it sees the plant only through what it measures (`{}`); add `{name}` to `controller.measures`",
                    list.join("`, `")
                )
            }
            Kind::CtrlState | Kind::CtrlSignal if self.allowed.contains(&Kind::PlantState) => {
                "the plant sees the controller only through its outputs".to_string()
            }
            _ => return base,
        };
        format!("{base}: {why}")
    }
}

impl Scope for View<'_> {
    fn resolve(&self, g: &mut Graph, name: &str) -> Result<Id, String> {
        if let Some((_, id)) = self.locals.iter().find(|(n, _)| n == name) {
            return Ok(*id);
        }
        let Some(n) = self.ns.names.get(name) else {
            let names = self
                .ns
                .names
                .keys()
                .map(String::as_str)
                .chain(self.locals.iter().map(|(n, _)| n.as_str()));
            return Err(format!(
                "unknown name `{name}`{}",
                super::suggest(name, names)
            ));
        };
        let measured = self.measured.is_some_and(|m| m.contains(name));
        if self.allowed.contains(&n.kind) || measured {
            Ok(g.var_sym(n.sym))
        } else {
            Err(self.refuse(name, n))
        }
    }

    fn function(&self, name: &str) -> Option<FnId> {
        self.ns.functions.get(name).copied()
    }

    fn definition(&self, s: Sym) -> Option<Id> {
        self.ns
            .names
            .values()
            .find(|n| n.sym == s)
            .and_then(|n| n.def)
    }
}
