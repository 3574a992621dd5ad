//! Where everything is in the slices of a [`Program`]'s blocks: the index tables the
//! closed loop uses on every stage, resolved once by name.

use crate::program::{Program, Role};
use crate::rt::{Block, Lanes};
use crate::spec::Spec;
use core::ops::Range;
use wide::{CmpGe, CmpGt, CmpLe, CmpLt};

/// A signal whose value must stay between two other outputs of the same block.
#[derive(Clone, Debug)]
pub struct Check {
    /// The signal's name.
    pub name: String,
    /// Index of the value among a robot's full kernel outputs (the controller block's,
    /// then the plant block's).
    pub value: usize,
    /// Index of the lower end, as `value`.
    pub lo: usize,
    /// Index of the upper end, as `value`.
    pub hi: usize,
    /// Whether the lower end is excluded (`(lo, …`), as the spec writes it.
    pub lo_open: bool,
    /// Whether the upper end is excluded (`…, hi)`).
    pub hi_open: bool,
}

impl Check {
    /// Whether `v` lies in the interval from `lo` to `hi`, each end excluded or included
    /// as written (`[0, 1]` keeps 0 and 1, `(0, 1)` neither); a NaN lies in none.
    #[must_use]
    pub fn keeps(&self, v: f64, lo: f64, hi: f64) -> bool {
        let above = if self.lo_open { v > lo } else { v >= lo };
        let below = if self.hi_open { v < hi } else { v <= hi };
        above && below
    }

    /// [`Check::keeps`] in lanes: every bit set in the lanes that keep the interval.
    #[must_use]
    pub fn keeps_lanes(&self, v: Lanes, lo: Lanes, hi: Lanes) -> Lanes {
        let above = if self.lo_open {
            v.cmp_gt(lo)
        } else {
            v.cmp_ge(lo)
        };
        let below = if self.hi_open {
            v.cmp_lt(hi)
        } else {
            v.cmp_le(hi)
        };
        above & below
    }

    /// The value of the signal and the ends of its interval among a robot's full kernel
    /// outputs `row`.
    #[must_use]
    pub fn values_in(&self, row: &[f64]) -> (f64, f64, f64) {
        (row[self.value], row[self.lo], row[self.hi])
    }

    /// Robot `r`'s value of the signal and the ends of its interval, as of the last step's
    /// start.
    #[must_use]
    pub fn values(&self, s: &super::closed_loop::Scratch, r: usize) -> (f64, f64, f64) {
        self.values_in(&s.full[r])
    }
}

/// Where a trace column's value comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// Index into the robot's state (plant states, then controller states).
    State(usize),
    /// Output `k` of the controller block.
    Controller(usize),
    /// Output `k` of the plant block.
    Plant(usize),
}

/// The index tables of one spec's blocks.
#[derive(Clone, Debug)]
pub struct Layout {
    /// Plant states per robot.
    pub n_plant: usize,
    /// Controller states per robot.
    pub n_ctrl: usize,
    /// Values a robot exports to its followers (those of the spec's exports its plant defines;
    /// all of them wherever a robot follows a robot).
    pub n_exports: usize,
    /// For each leader input of the plant: which export it reads.
    pub leader_map: Vec<usize>,
    /// Measured values.
    pub n_measures: usize,
    /// Which measured values are plant signals (inputs of the plant block), by index.
    pub measured_signals: Vec<usize>,
    /// Actuator signals (the first outputs of the controller block).
    pub n_outputs: usize,
    /// Fault channels.
    pub n_channels: usize,
    /// Controller block: where the state rates are.
    pub ctrl_rates: Range<usize>,
    /// Plant block: where the exports are.
    pub plant_exports: Range<usize>,
    /// For each export, the plant state it is, when every export is one (then a
    /// follower reads its leader's state at the stage, and need not wait for the leader's
    /// kernel: every robot is one rank for the lanes).
    pub export_states: Option<Vec<usize>>,
    /// Outputs of the shared kernel (the reference's, then the shared signals).
    pub n_shared: usize,
    /// Own inputs of a robot kernel: `t`, leader inputs, regime, given channels.
    pub n_own: usize,
    /// The regime at which a robot kernel takes its channels from its inputs.
    pub given_regime: usize,
    /// Output counts of every block (order of [`Block::ALL`]).
    pub out_len: Vec<usize>,
    /// Domains (leaving one stops a run).
    pub domains: Vec<Check>,
    /// Bounds (monitored constraints).
    pub bounds: Vec<Check>,
    /// Names of the state slots (plant, then controller).
    pub state_names: Vec<String>,
    /// Output names of every block (order of [`Block::ALL`]), for messages.
    pub out_names: Vec<Vec<String>>,
}

fn roles(p: &Program, b: Block, role: Role) -> Range<usize> {
    let outs = &p.block(b).outputs;
    let first = outs.iter().position(|o| o.role == role).unwrap_or(0);
    let n = outs.iter().filter(|o| o.role == role).count();
    first..first + n
}

/// The checks of block `b` whose ends are its outputs of roles `lo`, `hi`, each end open
/// or closed as the spec's `domain` (for [`Role::DomainLo`]) or `bound` writes it.
fn checks(spec: &Spec, p: &Program, b: Block, lo: Role, hi: Role) -> Vec<Check> {
    let outs = &p.block(b).outputs;
    let at = match b {
        Block::Plant => p.block(Block::Controller).outputs.len(),
        _ => 0,
    };
    outs.iter()
        .enumerate()
        .filter(|(_, o)| o.role == lo)
        .filter_map(|(k, o)| {
            let value = p.signal_index(b, &o.name)?;
            let up = p.output_index(b, &o.name, hi)?;
            let (lo_open, hi_open) = openness(spec, &o.name, lo == Role::DomainLo);
            Some(Check {
                name: o.name.clone(),
                value: at + value,
                lo: at + k,
                hi: at + up,
                lo_open,
                hi_open,
            })
        })
        .collect()
}

/// Whether the ends of signal `name`'s domain (`domain`) or bound are open.
fn openness(spec: &Spec, name: &str, domain: bool) -> (bool, bool) {
    let parts = [&spec.plant, &spec.controller];
    let def = parts
        .iter()
        .flat_map(|p| p.signals.iter().chain(&p.outputs))
        .find(|d| d.name == name);
    let interval = def.and_then(|d| {
        if domain {
            d.domain.as_ref()
        } else {
            d.bound.as_ref()
        }
    });
    interval.map_or((true, true), |b| (b.lo_open, b.hi_open))
}

/// The plant state each export is, if every export is a plant state.
fn export_states(spec: &Spec, p: &Program) -> Option<Vec<usize>> {
    let outs = &p.block(Block::Plant).outputs;
    outs[roles(p, Block::Plant, Role::Export)]
        .iter()
        .map(|o| match p.graph.node(o.expr) {
            crate::expr::Node::Var(s) => spec.plant.states.iter().position(|x| x.def.sym == *s),
            _ => None,
        })
        .collect()
}

impl Layout {
    /// Resolves the tables of `spec`'s program.
    #[must_use]
    pub fn new(spec: &Spec, p: &Program) -> Layout {
        let state_names: Vec<String> = spec
            .plant
            .states
            .iter()
            .chain(spec.controller.states.iter())
            .map(|s| s.def.name.clone())
            .collect();
        let leader_map = spec
            .leader_inputs
            .iter()
            .map(|(_, r)| spec.exports.iter().position(|e| e == r).unwrap_or(0))
            .collect();
        let mut domains = checks(spec, p, Block::Controller, Role::DomainLo, Role::DomainHi);
        domains.extend(checks(
            spec,
            p,
            Block::Plant,
            Role::DomainLo,
            Role::DomainHi,
        ));
        let mut bounds = checks(spec, p, Block::Controller, Role::BoundLo, Role::BoundHi);
        bounds.extend(checks(spec, p, Block::Plant, Role::BoundLo, Role::BoundHi));
        Layout {
            n_plant: spec.plant.states.len(),
            n_ctrl: spec.controller.states.len(),
            n_exports: roles(p, Block::Plant, Role::Export).len(),
            leader_map,
            n_measures: spec.measures.len(),
            measured_signals: (0..spec.measures.len())
                .filter(|&k| spec.plant.signals.iter().any(|s| s.sym == spec.measures[k]))
                .collect(),
            n_outputs: spec.controller.outputs.len(),
            n_channels: spec.faults.channels.len(),
            ctrl_rates: roles(p, Block::Controller, Role::Rate),
            plant_exports: roles(p, Block::Plant, Role::Export),
            export_states: export_states(spec, p),
            n_shared: p.fused.shared.outputs.len(),
            n_own: p.fused.own.len(),
            given_regime: p.fused.given_regime,
            out_len: Block::ALL
                .iter()
                .map(|&b| p.block(b).outputs.len())
                .collect(),
            out_names: Block::ALL
                .iter()
                .map(|&b| {
                    p.block(b)
                        .outputs
                        .iter()
                        .map(|o| o.role.field(&o.name))
                        .collect()
                })
                .collect(),
            domains,
            bounds,
            state_names,
        }
    }

    /// States per robot.
    #[must_use]
    pub fn n_states(&self) -> usize {
        self.n_plant + self.n_ctrl
    }

    /// Output count of block `b`.
    #[must_use]
    pub fn outputs(&self, b: Block) -> usize {
        self.out_len[Block::ALL.iter().position(|&x| x == b).unwrap_or(0)]
    }

    /// Name of output `k` of block `b`.
    #[must_use]
    pub fn out_name(&self, b: Block, k: usize) -> &str {
        let i = Block::ALL.iter().position(|&x| x == b).unwrap_or(0);
        self.out_names[i].get(k).map_or("?", String::as_str)
    }

    /// Where the per-robot value `name` is found: a state, or an output of the controller
    /// or plant block by its field name (`z_l`, `tau_v`, `z_l_bound_hi`, `d_vhat`, …).
    #[must_use]
    pub fn source(&self, name: &str) -> Option<Source> {
        if let Some(k) = self.state_names.iter().position(|n| n == name) {
            return Some(Source::State(k));
        }
        let find = |b| {
            let i = Block::ALL.iter().position(|&x| x == b)?;
            self.out_names[i].iter().position(|n| n == name)
        };
        find(Block::Controller)
            .map(Source::Controller)
            .or_else(|| find(Block::Plant).map(Source::Plant))
    }
}
