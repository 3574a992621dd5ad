//! A spec lowered into straight-line programs, one per [`Block`]: each block's inputs and
//! outputs by name, and a schedule of nodes in evaluation order; and the fused kernels the
//! simulator runs ([`Fused`]). Before scheduling, formulas are rewritten to do less
//! (quotients shared after exact scaling, squares of products, user functions as one
//! fraction) without changing where they are defined. Code generation prints the
//! schedules as Rust; [`Interp`] runs them. Both evaluate the same nodes in the same
//! order, so they agree to the last bit where the elementary functions do.
//!
//! ```
//! use aftc_core::{program::Program, rt::Block, spec::Spec};
//! let spec = Spec::default_spec().unwrap();
//! let prog = Program::new(&spec).unwrap();
//! let ctrl = prog.block(Block::Controller);
//! assert_eq!(ctrl.outputs[0].name, "tau_v");
//! ```

mod fused;
mod interp;
mod rewrite;
mod schedule;

pub use fused::{Fused, Slot};
pub use interp::Interp;
pub use schedule::{Op, Schedule, Step};

use crate::expr::{FnId, Graph, Id, Sym};
use crate::rt::Block;
use crate::spec::{Def, Spec};
use std::collections::HashMap;

/// What an output of a block is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// A signal a robot exports to its followers (or the reference's pose and speeds).
    Export,
    /// A fault channel's value.
    Channel,
    /// A measured quantity.
    Measure,
    /// An actuator signal.
    Output,
    /// The rate of an ODE state (named after the state).
    Rate,
    /// An ODE state's initial value (named after the state).
    Init,
    /// A signal, for traces.
    Signal,
    /// The lower end of a signal's domain (named after the signal).
    DomainLo,
    /// The upper end of a signal's domain.
    DomainHi,
    /// The lower end of a signal's bound (a monitored constraint).
    BoundLo,
    /// The upper end of a signal's bound.
    BoundHi,
}

impl Role {
    /// Whether a controller output with this role is in the rates-only function (actuator
    /// signals and state rates).
    #[must_use]
    pub fn is_rate_path(self) -> bool {
        matches!(self, Role::Output | Role::Rate)
    }

    /// The field name of an output with this role in generated code.
    #[must_use]
    pub fn field(self, name: &str) -> String {
        match self {
            Role::Rate => format!("d_{name}"),
            Role::DomainLo => format!("{name}_domain_lo"),
            Role::DomainHi => format!("{name}_domain_hi"),
            Role::BoundLo => format!("{name}_bound_lo"),
            Role::BoundHi => format!("{name}_bound_hi"),
            _ => name.to_string(),
        }
    }
}

/// A named output of a block.
#[derive(Clone, Debug)]
pub struct Output {
    /// Its name (the state's name for rates and inits, the signal's for bounds).
    pub name: String,
    /// What it is.
    pub role: Role,
    /// Its formula.
    pub expr: Id,
    /// The paper's equation number.
    pub eq: Option<String>,
    /// The formula as written.
    pub formula: String,
}

/// One block: inputs, outputs and the schedule that computes them.
#[derive(Clone, Debug)]
pub struct BlockProgram {
    /// Which block.
    pub block: Block,
    /// Input names, in slice order.
    pub inputs: Vec<Sym>,
    /// Outputs, in slice order.
    pub outputs: Vec<Output>,
    /// The straight-line program.
    pub schedule: Schedule,
}

/// A scheduling error: a formula needs a value its block does not have, or definitions
/// refer to each other in a cycle.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the {block} block cannot compute `{output}`: {message}")]
pub struct ProgramError {
    /// The block's name.
    pub block: &'static str,
    /// The output being computed.
    pub output: String,
    /// What is wrong.
    pub message: String,
}

/// A spec lowered into blocks, plus the user functions they call.
#[derive(Clone, Debug)]
pub struct Program {
    /// The expressions (the spec's graph, extended by derivatives made while lowering).
    pub graph: Graph,
    /// Parameter symbols, in slice order.
    pub params: Vec<Sym>,
    /// The blocks, in [`Block::ALL`] order.
    pub blocks: Vec<BlockProgram>,
    /// Schedules of user function bodies (arguments are the inputs).
    pub functions: HashMap<FnId, Schedule>,
    /// The fused kernels the simulator runs.
    pub fused: Fused,
    /// The controller block's actuator signals and state rates alone (what firmware
    /// needs), in the block's output order.
    pub controller_rates: Schedule,
}

fn out(d: &Def, role: Role) -> Output {
    Output {
        name: d.name.clone(),
        role,
        expr: d.expr,
        eq: d.eq.clone(),
        formula: d.formula.clone(),
    }
}

/// Outputs for the domains and bounds of `defs`.
fn bound_outputs(defs: &[Def]) -> Vec<Output> {
    let mut v = Vec::new();
    for d in defs {
        let pairs = [
            (&d.domain, Role::DomainLo, Role::DomainHi),
            (&d.bound, Role::BoundLo, Role::BoundHi),
        ];
        for (b, lo, hi) in pairs {
            let Some(b) = b else { continue };
            let f = format!("{} in {}", d.name, b.text);
            v.push(Output {
                name: d.name.clone(),
                role: lo,
                expr: b.lo,
                eq: d.eq.clone(),
                formula: f.clone(),
            });
            v.push(Output {
                name: d.name.clone(),
                role: hi,
                expr: b.hi,
                eq: d.eq.clone(),
                formula: f,
            });
        }
    }
    v
}

impl Program {
    /// Lowers `spec` into its blocks.
    ///
    /// # Errors
    /// [`ProgramError`] when a block's output needs a value the block does not have (e.g. a
    /// measured signal that depends on the actuator signals).
    pub fn new(spec: &Spec) -> Result<Program, ProgramError> {
        let mut graph = spec.graph.clone();
        let params: Vec<Sym> = spec.params.iter().map(|p| p.sym).collect();
        let mut blocks = Vec::new();
        let mut rw = rewrite::Rewriter::default();
        for b in Block::ALL {
            let (inputs, outputs, defs) = block_parts(spec, &mut graph, b);
            let (outputs, defs) = rw.outputs(&mut graph, outputs, defs);
            let schedule = Schedule::new(&graph, b.name(), &params, &inputs, &outputs, &defs)?;
            blocks.push(BlockProgram {
                block: b,
                inputs,
                outputs,
                schedule,
            });
        }
        let fused = Fused::new(spec, &mut graph, &params, &blocks, &mut rw)?;
        let (inputs, outputs, defs) = block_parts(spec, &mut graph, Block::Controller);
        let (outputs, defs) = rw.outputs(&mut graph, outputs, defs);
        let lean: Vec<Output> = outputs
            .into_iter()
            .filter(|o| o.role.is_rate_path())
            .collect();
        let controller_rates = Schedule::new(&graph, "controller", &params, &inputs, &lean, &defs)?;
        let mut p = Program {
            graph,
            params,
            blocks,
            functions: HashMap::new(),
            fused,
            controller_rates,
        };
        p.schedule_functions()?;
        Ok(p)
    }

    fn schedule_functions(&mut self) -> Result<(), ProgramError> {
        let f = &self.fused;
        let mut todo: Vec<FnId> = self
            .blocks
            .iter()
            .map(|b| &b.schedule)
            .chain([&f.shared, &f.rates, &f.full, &self.controller_rates])
            .flat_map(Schedule::calls)
            .collect();
        let mut rw = rewrite::Rewriter::default();
        while let Some(f) = todo.pop() {
            if self.functions.contains_key(&f) {
                continue;
            }
            let func = self.graph.function(f).clone();
            // The functions the body calls as written stay in the program (and the
            // generated module) even when the body, as one fraction, no longer calls them.
            todo.extend(rewrite::user_calls(&self.graph, func.body));
            let body = rewrite::one_fraction(&mut self.graph, func.body).unwrap_or(func.body);
            let o = Output {
                name: func.name.clone(),
                role: Role::Signal,
                expr: rw.run(&mut self.graph, body),
                eq: func.eq,
                formula: func.source,
            };
            let s = Schedule::new(
                &self.graph,
                "function",
                &[],
                &func.args,
                &[o],
                &HashMap::new(),
            )?;
            todo.extend(s.calls());
            self.functions.insert(f, s);
        }
        Ok(())
    }

    /// The program of block `b`.
    #[must_use]
    pub fn block(&self, b: Block) -> &BlockProgram {
        &self.blocks[Block::ALL.iter().position(|&x| x == b).unwrap_or(0)]
    }

    /// A fingerprint of the program: parameter names, every block's inputs, outputs and
    /// steps, and every user function's steps (FNV-1a). Two models with equal fingerprints
    /// compute the same thing from the same slices.
    #[must_use]
    pub fn fingerprint(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |s: &str| {
            for byte in s.bytes().chain(std::iter::once(0xff)) {
                h ^= u64::from(byte);
                h = h.wrapping_mul(0x100_0000_01b3);
            }
        };
        let steps = |s: &Schedule| {
            format!(
                "{:?}{:?}",
                s.steps.iter().map(|x| &x.op).collect::<Vec<_>>(),
                s.outputs
            )
        };
        for &s in &self.params {
            eat(self.graph.name(s));
        }
        for b in &self.blocks {
            eat(b.block.name());
            for &s in &b.inputs {
                eat(self.graph.name(s));
            }
            for o in &b.outputs {
                eat(&format!("{}:{:?}", o.name, o.role));
            }
            eat(&steps(&b.schedule));
        }
        let f = &self.fused;
        for s in [&f.shared, &f.rates, &f.full, &self.controller_rates] {
            eat(&steps(s));
        }
        let mut fns: Vec<_> = self.functions.iter().collect();
        fns.sort_by_key(|(f, _)| **f);
        for (f, s) in fns {
            eat(&self.graph.function(*f).name);
            eat(&steps(s));
        }
        h
    }

    /// The index of the value of signal `name` in block `b`: its [`Role::Signal`] output,
    /// or its [`Role::Export`] for a signal the plant exports (which is listed once).
    #[must_use]
    pub fn signal_index(&self, b: Block, name: &str) -> Option<usize> {
        self.output_index(b, name, Role::Signal)
            .or_else(|| self.output_index(b, name, Role::Export))
    }

    /// The index of output `name` with `role` in block `b`.
    #[must_use]
    pub fn output_index(&self, b: Block, name: &str, role: Role) -> Option<usize> {
        self.block(b)
            .outputs
            .iter()
            .position(|o| o.name == name && o.role == role)
    }

    /// The index of input `name` of block `b`.
    #[must_use]
    pub fn input_index(&self, b: Block, name: &str) -> Option<usize> {
        self.block(b)
            .inputs
            .iter()
            .position(|&s| self.graph.name(s) == name)
    }
}

type Parts = (Vec<Sym>, Vec<Output>, HashMap<Sym, Id>);

fn defs_of<'a>(defs: impl Iterator<Item = &'a Def>) -> HashMap<Sym, Id> {
    defs.map(|d| (d.sym, d.expr)).collect()
}

/// An output that reads the named value `d` (a signal through its definition, or a state).
fn named(g: &mut Graph, d: &Def, role: Role) -> Output {
    Output {
        expr: g.var_sym(d.sym),
        ..out(d, role)
    }
}

/// The measurement of a leader input `s` (what the plant reads of its leader), if it is one.
fn leader_measure(spec: &Spec, g: &mut Graph, s: Sym) -> Option<Output> {
    let (_, remote) = spec.leader_inputs.iter().find(|(l, _)| *l == s)?;
    Some(Output {
        name: g.name(s).to_string(),
        role: Role::Measure,
        expr: g.var_sym(s),
        eq: None,
        formula: format!("the leader's `{remote}`"),
    })
}

/// The fault channels' values: `select(regime, healthy, window 1, window 2, …)`.
fn channel_outputs(spec: &Spec, g: &mut Graph, regime: Sym) -> Vec<Output> {
    let k = g.var_sym(regime);
    let f = &spec.faults;
    f.channels
        .iter()
        .enumerate()
        .map(|(c, ch)| {
            let branches: Vec<Id> = std::iter::once(ch.healthy)
                .chain(f.windows.iter().map(|w| w.values[c]))
                .collect();
            let expr = g.select(k, &branches);
            Output {
                name: ch.name.clone(),
                role: Role::Channel,
                expr,
                eq: f.eq.clone(),
                formula: format!("{} by fault regime", ch.name),
            }
        })
        .collect()
}

/// Inputs, outputs and visible definitions of block `b`.
fn block_parts(spec: &Spec, g: &mut Graph, b: Block) -> Parts {
    let (plant, ctrl) = (&spec.plant, &spec.controller);
    let syms = |defs: &mut dyn Iterator<Item = &Def>| defs.map(|d| d.sym).collect::<Vec<Sym>>();
    let leader: Vec<Sym> = spec.leader_inputs.iter().map(|(s, _)| *s).collect();
    let pstates = syms(&mut plant.states.iter().map(|s| &s.def));
    let cstates = syms(&mut ctrl.states.iter().map(|s| &s.def));
    let outs = syms(&mut ctrl.outputs.iter());
    let chans: Vec<Sym> = spec.faults.channels.iter().map(|c| c.sym).collect();
    let t = vec![spec.t];
    let plant_defs = || defs_of(plant.signals.iter());
    let ctrl_defs = || defs_of(ctrl.signals.iter().chain(ctrl.outputs.iter()));
    let plant_named = |s: Sym| {
        plant
            .signals
            .iter()
            .chain(plant.states.iter().map(|x| &x.def))
            .find(|d| d.sym == s)
    };
    let inits = |states: &[crate::spec::State]| -> Vec<Output> {
        states
            .iter()
            .map(|s| Output {
                expr: s.init,
                formula: s.init_formula.clone(),
                ..out(&s.def, Role::Init)
            })
            .collect()
    };
    let with_inits = |mut defs: HashMap<Sym, Id>, states: &[crate::spec::State]| {
        defs.extend(states.iter().map(|s| (s.def.sym, s.init)));
        defs
    };
    match b {
        Block::Reference => {
            // The exports first (followers index them), then the rest of the reference.
            let exported = |d: &&Def| spec.exports.contains(&d.name);
            let mut o: Vec<Output> = spec
                .exports
                .iter()
                .filter_map(|e| spec.reference.iter().find(|d| &d.name == e))
                .map(|d| out(d, Role::Export))
                .collect();
            o.extend(
                spec.reference
                    .iter()
                    .filter(|d| !exported(d))
                    .map(|d| out(d, Role::Signal)),
            );
            (t, o, HashMap::new())
        }
        Block::Faults => {
            let regime = g.sym("regime");
            let o = channel_outputs(spec, g, regime);
            ([t, vec![regime]].concat(), o, HashMap::new())
        }
        Block::Measure => {
            let o = spec
                .measures
                .iter()
                .filter_map(|&s| match plant_named(s) {
                    Some(d) => Some(named(g, d, Role::Measure)),
                    None => leader_measure(spec, g, s),
                })
                .collect();
            ([t, leader, pstates].concat(), o, plant_defs())
        }
        Block::Controller => {
            let mut o: Vec<Output> = ctrl
                .outputs
                .iter()
                .map(|d| named(g, d, Role::Output))
                .collect();
            o.extend(ctrl.states.iter().map(|s| out(&s.def, Role::Rate)));
            o.extend(ctrl.signals.iter().map(|d| named(g, d, Role::Signal)));
            o.extend(bound_outputs(&ctrl.signals));
            ([t, spec.measures.clone(), cstates].concat(), o, ctrl_defs())
        }
        Block::ControllerInit => (
            [t, spec.measures.clone()].concat(),
            inits(&ctrl.states),
            with_inits(ctrl_defs(), &ctrl.states),
        ),
        Block::Plant => {
            let mut o: Vec<Output> = plant
                .states
                .iter()
                .map(|s| out(&s.def, Role::Rate))
                .collect();
            // A robot exports plant states and signals, and the controller's outputs (a
            // kinematic follower's commanded speeds), which the plant block takes in.
            let output = |s: Sym| ctrl.outputs.iter().find(|d| d.sym == s);
            let exported: Vec<&Def> = spec
                .exports
                .iter()
                .filter_map(|e| {
                    spec.graph
                        .lookup(e)
                        .and_then(|s| plant_named(s).or(output(s)))
                })
                .collect();
            o.extend(exported.iter().map(|d| named(g, d, Role::Export)));
            // An exported signal is an output once (its export), so that the block's
            // fields are distinct.
            let signals = plant
                .signals
                .iter()
                .filter(|d| !spec.exports.contains(&d.name));
            o.extend(signals.map(|d| named(g, d, Role::Signal)));
            o.extend(bound_outputs(&plant.signals));
            // Measured signals come in from the measure block instead of being recomputed.
            let measured: Vec<Sym> = spec
                .measures
                .iter()
                .copied()
                .filter(|m| plant.signals.iter().any(|d| d.sym == *m))
                .collect();
            (
                [t, leader, pstates, outs, chans, measured].concat(),
                o,
                plant_defs(),
            )
        }
        Block::PlantInit => (
            Vec::new(),
            inits(&plant.states),
            with_inits(plant_defs(), &plant.states),
        ),
    }
}
