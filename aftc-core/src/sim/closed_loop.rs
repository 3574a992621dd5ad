//! The closed loop as one ODE: every robot's fused kernel (measure, controller, faults,
//! plant), leaders resolved through the formation at the same stage, the signals of time
//! alone computed once per stage for all robots.
//!
//! Integrator stages run the rates-only kernel; once per step the full kernel runs, and
//! there the stop conditions are checked: a non-finite state or output, or a signal outside
//! its domain.

use super::lanes::{Group, gather, lane_groups, scatter};
use super::layout::Layout;
use crate::rt::{Block, Kernel, Lanes, Model, Scalar, SizeError};

/// Who follows whom: robot numbers and, for each, the index of its leader (`None`: the
/// reference robot). Leaders come before their followers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Formation {
    /// Robot numbers.
    pub robots: Vec<u32>,
    /// Leader index of each robot (`None`: the reference).
    pub leader: Vec<Option<usize>>,
}

impl Formation {
    /// The formation of a spec.
    #[must_use]
    pub fn from_spec(spec: &crate::spec::Spec) -> Formation {
        let leader = spec
            .leaders
            .iter()
            .map(|&l| spec.follower_index(l))
            .collect();
        Formation {
            robots: spec.followers.clone(),
            leader,
        }
    }

    /// `n` robots in a chain: robot 1 follows the reference, robot `k` follows `k-1`.
    #[must_use]
    pub fn chain(n: usize) -> Formation {
        Formation {
            robots: (1..=n as u32).collect(),
            leader: (0..n).map(|k| k.checked_sub(1)).collect(),
        }
    }

    /// `n` robots in a balanced binary tree under the reference: robots 1, 2 follow the
    /// reference, robot `k ≥ 3` follows robot `⌊(k-1)/2⌋`.
    #[must_use]
    pub fn tree(n: usize) -> Formation {
        let leader = (0..n)
            .map(|k| if k < 2 { None } else { Some(k / 2 - 1) })
            .collect();
        Formation {
            robots: (1..=n as u32).collect(),
            leader,
        }
    }
}

/// Where the fault channels come from.
pub trait FaultSource: Sync {
    /// The first time after `t` (strictly) at which any robot's regime changes, if any.
    /// Switch times are generated on demand, so a long horizon costs no memory.
    fn next_switch(&self, t: f64) -> Option<f64>;
    /// The regime of robot `robot` at `t` (held over a step).
    fn regime(&self, robot: usize, t: f64) -> usize;
    /// Every robot's regime at `t` into `regimes` (one per robot): by default
    /// [`FaultSource::regime`] robot by robot.
    fn regimes(&self, t: f64, regimes: &mut [usize]) {
        for (r, g) in regimes.iter_mut().enumerate() {
            *g = self.regime(r, t);
        }
    }
    /// The regime of the spec's own fault schedule whose channels robot `robot` has in
    /// `regime`, if they are the spec's (the robot's kernel then computes them itself);
    /// `None` (the default): the simulator asks [`FaultSource::channels`].
    fn spec_regime(&self, robot: usize, regime: usize) -> Option<usize> {
        let _ = (robot, regime);
        None
    }
    /// Whether the channels that [`FaultSource::channels`] gives for a robot in a regime
    /// can change with `t` within the regime (`true`, the default). A source whose given
    /// channels are constant in each regime says `false`, and the simulator then asks for
    /// them again only when some robot's regime changes, not at every stage time.
    fn channels_vary_in_time(&self) -> bool {
        true
    }
    /// The channel values of robot `robot` at `t` in `regime`.
    ///
    /// # Errors
    /// When the model rejects the slices.
    fn channels(
        &self,
        robot: usize,
        t: f64,
        regime: usize,
        params: &[f64],
        out: &mut [f64],
    ) -> Result<(), SizeError>;
}

/// The spec's own fault schedule, evaluated through the model's `faults` block.
pub struct SpecFaults<'a> {
    /// The schedule.
    pub faults: &'a crate::spec::Faults,
    /// The model that evaluates the channels.
    pub model: &'a (dyn Model + Sync),
}

impl FaultSource for SpecFaults<'_> {
    fn next_switch(&self, t: f64) -> Option<f64> {
        super::faults::next_switch(self.faults, t)
    }
    fn regime(&self, _: usize, t: f64) -> usize {
        self.faults.regime(t)
    }
    fn regimes(&self, t: f64, regimes: &mut [usize]) {
        regimes.fill(self.faults.regime(t));
    }
    fn spec_regime(&self, _: usize, regime: usize) -> Option<usize> {
        Some(regime)
    }
    fn channels(
        &self,
        _: usize,
        t: f64,
        regime: usize,
        params: &[f64],
        out: &mut [f64],
    ) -> Result<(), SizeError> {
        self.model
            .eval(Block::Faults, params, &[t, regime as f64], out)
    }
}

/// Why a run stopped early.
#[derive(Clone, Debug, PartialEq)]
pub enum StopKind {
    /// A value became NaN or infinite.
    NonFinite {
        /// The value.
        value: f64,
    },
    /// A signal left its domain (where the formulas using it are defined).
    LeftDomain {
        /// Its value.
        value: f64,
        /// The domain's lower end.
        lo: f64,
        /// The domain's upper end.
        hi: f64,
        /// Whether the lower end is excluded, as the spec writes it.
        lo_open: bool,
        /// Whether the upper end is excluded.
        hi_open: bool,
    },
    /// The model rejected a slice (a bug, or a model built from another spec).
    Model(String),
    /// The run was interrupted (e.g. by SIGINT) before this step.
    Interrupted,
}

/// When, where and why a run stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct Stop {
    /// Time of the evaluation that failed, seconds.
    pub t: f64,
    /// The robot (0 for an interruption).
    pub robot: u32,
    /// The signal, state rate (`d_x`) or output (empty for an interruption).
    pub signal: String,
    /// What happened.
    pub kind: StopKind,
}

impl core::fmt::Display for Stop {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.kind == StopKind::Interrupted {
            return write!(f, "t = {:.6} s: interrupted", self.t);
        }
        let at = format!("t = {:.6} s, robot {}", self.t, self.robot);
        match &self.kind {
            StopKind::NonFinite { value } => write!(f, "{at}: `{}` became {value}", self.signal),
            StopKind::LeftDomain {
                value,
                lo,
                hi,
                lo_open,
                hi_open,
            } => {
                let (open, close) = (
                    if *lo_open { '(' } else { '[' },
                    if *hi_open { ')' } else { ']' },
                );
                write!(
                    f,
                    "{at}: `{}` = {value} left its domain {open}{lo}, {hi}{close}",
                    self.signal
                )
            }
            StopKind::Model(m) => write!(f, "{at}: {m}"),
            StopKind::Interrupted => Ok(()),
        }
    }
}

/// Per-robot buffers of one evaluation, kept for observers (traces, summaries).
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    /// Number of controller block outputs (the first of each robot's full outputs).
    pub(super) n_ctrl_out: usize,
    /// The shared kernel's outputs at the current stage (in lanes: `lanes[0]`).
    pub(super) shared: Vec<f64>,
    /// The time of `shared`, once computed, seconds.
    shared_t: Option<f64>,
    /// The robots' own kernel inputs: `t`, leader inputs, regime, given channels.
    pub(super) own: Vec<Vec<f64>>,
    /// The robots' state rates, then their exports, at the current stage.
    out: Vec<Vec<f64>>,
    /// The robots' full kernel outputs (as of the last step's start, when `in_rows`): the
    /// controller block's outputs, then the plant block's.
    pub(super) full: Vec<Vec<f64>>,
    /// Whether full evaluations in lanes also write `full` (else only `full_lanes`, and
    /// `full` only where a check needs the robots' rows): `false` when nothing reads the
    /// rows of the accepted steps (a run with no trace, envelope or ranges).
    pub(super) keep_rows: bool,
    /// Whether `full` holds the last full evaluation (`false`: only `full_lanes` does).
    pub(super) in_rows: bool,
    /// Whether `full_lanes` holds the last full evaluation (it was on the formation's state
    /// in lanes).
    pub(super) in_lanes: bool,
    /// Each group's full kernel outputs in lanes at the last full evaluation on the
    /// formation's state in lanes ([`Loop::lane_rhs`]): group `h`'s output `k` at
    /// `h·m + k`, `m` the outputs per robot (empty when the loop cannot keep the state in
    /// lanes).
    pub(super) full_lanes: Vec<Lanes>,
    /// Each group's robots, in the order of its lanes.
    pub(super) lane_robots: Vec<Vec<usize>>,
    /// Lane buffers: shared values, own inputs, state, outputs.
    pub(super) lanes: [Vec<Lanes>; 4],
    /// Evaluations of a group in lanes done again by the scalar kernel, robot by robot.
    pub(super) scalar_fallbacks: usize,
    /// Each lane group's own inputs in lanes; their fault inputs (from the regime on) are
    /// for the regimes `fault_regimes` at `fault_t` (`None`: at any time).
    pub(super) own_lanes: Vec<Lanes>,
    /// The robots' regimes of the fault inputs in `own_lanes` (empty: not computed yet).
    pub(super) fault_regimes: Vec<usize>,
    /// The time of the fault inputs in `own_lanes`, seconds (`None`: they hold at any
    /// time).
    pub(super) fault_t: Option<f64>,
}

impl Scratch {
    /// Each lane group's robots (in the order of its lanes) and its full kernel outputs
    /// in lanes, as of the last full evaluation in lanes.
    pub(super) fn lane_rows(&self) -> impl Iterator<Item = (&[usize], &[Lanes])> {
        let rows = self.full_lanes.chunks_exact(self.outputs_per_robot());
        self.lane_robots.iter().map(Vec::as_slice).zip(rows)
    }

    /// The full outputs in lanes (`full_lanes`) into the robots' rows, unless they are
    /// there.
    pub(super) fn rows_of_lanes(&mut self) {
        if !self.in_rows {
            let rows = self.full_lanes.chunks_exact(self.outputs_per_robot());
            for (robots, out) in self.lane_robots.iter().zip(rows) {
                scatter(out, robots, &mut self.full);
            }
            self.in_rows = true;
        }
    }

    /// The full kernel outputs per robot (at least 1: the stride of `full_lanes`).
    fn outputs_per_robot(&self) -> usize {
        self.full.first().map_or(0, Vec::len).max(1)
    }

    /// Robot `r`'s controller block outputs, as of the last step's start.
    #[must_use]
    pub fn ctrl(&self, r: usize) -> &[f64] {
        &self.full[r][..self.n_ctrl_out]
    }

    /// Robot `r`'s plant block outputs, as of the last step's start.
    #[must_use]
    pub fn plant(&self, r: usize) -> &[f64] {
        &self.full[r][self.n_ctrl_out..]
    }

    /// Robot `r`'s output `k` of block `b` (the controller or the plant), as of the last
    /// step's start.
    #[must_use]
    pub fn output(&self, r: usize, b: Block, k: usize) -> f64 {
        let at = if b == Block::Controller {
            0
        } else {
            self.n_ctrl_out
        };
        self.full[r][at + k]
    }
}

/// The closed loop of a formation.
pub struct Loop<'a> {
    /// The model (generated or interpreted).
    pub model: &'a (dyn Model + Sync),
    /// Its index tables.
    pub layout: &'a Layout,
    /// Who follows whom.
    pub formation: &'a Formation,
    /// Parameter values of each robot.
    pub params: &'a [Vec<f64>],
    /// The fault channels.
    pub faults: &'a dyn FaultSource,
    /// The robots in evaluation order, alone or in lanes.
    pub(super) groups: Vec<Group>,
}

/// `Σ v·0`: 0 when every value of `v` (every lane of it) is finite, NaN otherwise. Four
/// running sums, so that there is no branch per value and no addition waits for the one
/// before it.
pub(super) fn zero_if_finite<S: Scalar>(v: &[S]) -> S {
    let zero = S::from(0.0);
    let mut acc = [zero; 4];
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for (a, &x) in acc.iter_mut().zip(c) {
            *a = *a + x * zero;
        }
    }
    for (a, &x) in acc.iter_mut().zip(rest) {
        *a = *a + x * zero;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Whether every value of `v` is finite.
fn all_finite(v: &[f64]) -> bool {
    zero_if_finite(v) == 0.0
}

impl<'a> Loop<'a> {
    /// The closed loop of `formation` on `model`; `lanes`: evaluate the robots of each
    /// rank in groups of four SIMD lanes instead of one by one.
    #[must_use]
    pub fn new(
        model: &'a (dyn Model + Sync),
        layout: &'a Layout,
        formation: &'a Formation,
        params: &'a [Vec<f64>],
        faults: &'a dyn FaultSource,
        lanes: bool,
    ) -> Loop<'a> {
        let groups = if lanes {
            lane_groups(formation, params, layout)
        } else {
            (0..formation.robots.len()).map(Group::alone).collect()
        };
        Loop {
            model,
            layout,
            formation,
            params,
            faults,
            groups,
        }
    }

    /// Number of robots.
    #[must_use]
    pub fn robots(&self) -> usize {
        self.formation.robots.len()
    }

    /// Buffers sized for this loop.
    #[must_use]
    pub fn scratch(&self) -> Scratch {
        let n = self.robots();
        let l = self.layout;
        let (nc, np) = (l.outputs(Block::Controller), l.outputs(Block::Plant));
        let lane = |len: usize| vec![Lanes::ZERO; len];
        Scratch {
            n_ctrl_out: nc,
            shared: vec![0.0; l.n_shared],
            shared_t: None,
            own: vec![vec![0.0; l.n_own]; n],
            out: vec![vec![0.0; l.n_states() + l.n_exports]; n],
            full: vec![vec![0.0; nc + np]; n],
            keep_rows: true,
            in_rows: true,
            in_lanes: false,
            full_lanes: vec![
                Lanes::ZERO;
                self.lane_state_len()
                    .map_or(0, |_| self.groups.len() * (nc + np))
            ],
            lane_robots: self.groups.iter().map(|g| g.robots.clone()).collect(),
            lanes: [
                lane(l.n_shared),
                lane(l.n_own),
                lane(l.n_states()),
                lane(nc + np),
            ],
            scalar_fallbacks: 0,
            own_lanes: Vec::new(),
            fault_regimes: Vec::new(),
            fault_t: None,
        }
    }

    fn stop(&self, t: f64, r: usize, signal: &str, kind: StopKind) -> Stop {
        Stop {
            t,
            robot: self.formation.robots[r],
            signal: signal.to_string(),
            kind,
        }
    }

    pub(super) fn model_error(&self, t: f64, r: usize, e: SizeError) -> Stop {
        self.stop(t, r, e.block, StopKind::Model(format!("{e:?}")))
    }

    /// The shared values at `t` into `s` (also in lanes when the loop has lane groups),
    /// unless `s` holds them already: the two middle stages of an RK4 step share their time.
    pub(super) fn shared(&self, t: f64, s: &mut Scratch) -> Result<(), Stop> {
        if s.shared_t == Some(t) {
            return Ok(());
        }
        s.shared_t = None;
        self.model
            .shared(&self.params[0], t, &mut s.shared)
            .map_err(|e| self.model_error(t, 0, e))?;
        if self.groups.iter().any(|g| !g.params.is_empty()) {
            for (o, &v) in s.lanes[0].iter_mut().zip(&s.shared) {
                *o = Lanes::splat(v);
            }
        }
        s.shared_t = Some(t);
        Ok(())
    }

    /// Robot `r`'s own inputs at `t` in `regime` with the formation in state `x`: leaders'
    /// exports of this stage (read from the leader's state where they are states), and
    /// the fault channels (by the spec's regime, or given by the fault source).
    fn own_inputs(
        &self,
        t: f64,
        r: usize,
        regime: usize,
        x: &[f64],
        s: &mut Scratch,
    ) -> Result<(), Stop> {
        let l = self.layout;
        let ns = l.n_states();
        // Where the leader's exports are, and where export `e` is among them.
        let (exports, slot): (&[f64], Option<&[usize]>) =
            match (self.formation.leader[r], &l.export_states) {
                (None, _) => (&s.shared, None),
                (Some(j), Some(states)) => (&x[j * ns..(j + 1) * ns], Some(states)),
                (Some(j), None) => (&s.out[j][ns..], None),
            };
        let own = &mut s.own[r];
        own[0] = t;
        for (o, &e) in own[1..].iter_mut().zip(&l.leader_map) {
            *o = exports[slot.map_or(e, |k| k[e])];
        }
        let at = 1 + l.leader_map.len();
        self.fault_inputs(t, r, regime, &mut own[at..])
    }

    /// Robot `r`'s fault inputs at `t` in `regime` into `own` (its own inputs from the
    /// regime on): the spec's regime, or the regime that says "given" and the channels of
    /// the fault source.
    pub(super) fn fault_inputs(
        &self,
        t: f64,
        r: usize,
        regime: usize,
        own: &mut [f64],
    ) -> Result<(), Stop> {
        match self.faults.spec_regime(r, regime) {
            Some(k) => own[0] = k as f64,
            None => {
                own[0] = self.layout.given_regime as f64;
                self.faults
                    .channels(r, t, regime, &self.params[r], &mut own[1..])
                    .map_err(|e| self.model_error(t, r, e))?;
            }
        }
        Ok(())
    }

    /// Runs `kernel` for group `g` at `t`, alone or in lanes, into `s.out[r]` (rates) or
    /// `s.full[r]` (full; `finish` is then called for each robot).
    fn group(
        &self,
        kernel: Kernel,
        t: f64,
        g: &Group,
        x: &[f64],
        s: &mut Scratch,
        finish: &mut dyn FnMut(&Loop<'_>, usize, &mut Scratch) -> Result<(), Stop>,
    ) -> Result<(), Stop> {
        let n = self.layout.n_states();
        if g.params.is_empty() {
            let r = g.robots[0];
            let out = match kernel {
                Kernel::Rates => &mut s.out[r],
                Kernel::Full => &mut s.full[r],
            };
            let xr = &x[r * n..(r + 1) * n];
            self.model
                .robot(kernel, &self.params[r], &s.shared, &s.own[r], xr, out)
                .map_err(|e| self.model_error(t, r, e))?;
            return finish(self, r, s);
        }
        let [shared, own, state, out] = &mut s.lanes;
        let lane = g.lane;
        gather(own, lane.map(|r| s.own[r].as_slice()));
        gather(state, lane.map(|r| &x[r * n..(r + 1) * n]));
        let len = match kernel {
            Kernel::Rates => n + self.layout.n_exports,
            Kernel::Full => out.len(),
        };
        let out = &mut out[..len];
        let fallbacks = &mut s.scalar_fallbacks;
        self.kernel_in_lanes(
            kernel,
            t,
            g,
            (&s.shared, shared),
            own,
            state,
            out,
            fallbacks,
        )?;
        let dst = match kernel {
            Kernel::Rates => &mut s.out,
            Kernel::Full => &mut s.full,
        };
        scatter(out, &g.robots, dst);
        if kernel == Kernel::Full {
            for &r in &g.robots {
                finish(self, r, s)?;
            }
        }
        Ok(())
    }

    /// The closed loop's derivative `dx = f(t, x)` with each robot's regime held, through
    /// the rates-only kernels (an integrator stage). Nothing is checked here: a non-finite
    /// rate reaches the state, which the next step's [`Loop::rhs`] checks.
    ///
    /// # Errors
    /// [`Stop`] when the model rejects a slice.
    pub fn stage(
        &self,
        t: f64,
        regimes: &[usize],
        x: &[f64],
        dx: &mut [f64],
        s: &mut Scratch,
    ) -> Result<(), Stop> {
        self.shared(t, s)?;
        let n = self.layout.n_states();
        for g in &self.groups {
            for &r in &g.robots {
                self.own_inputs(t, r, regimes[r], x, s)?;
            }
            self.group(Kernel::Rates, t, g, x, s, &mut |_, _, _| Ok(()))?;
            for &r in &g.robots {
                dx[r * n..(r + 1) * n].copy_from_slice(&s.out[r][..n]);
            }
        }
        Ok(())
    }

    /// The closed loop's derivative `dx = f(t, x)` through the full kernels, leaving every
    /// robot's controller and plant outputs in `s` and checking the state, every output and
    /// every domain.
    ///
    /// # Errors
    /// [`Stop`] at the first non-finite state or output or domain violation (robots in
    /// formation order).
    pub fn rhs(
        &self,
        t: f64,
        regimes: &[usize],
        x: &[f64],
        dx: &mut [f64],
        s: &mut Scratch,
    ) -> Result<(), Stop> {
        self.shared(t, s)?;
        (s.in_rows, s.in_lanes) = (true, false);
        let n = self.layout.n_states();
        for g in &self.groups {
            for &r in &g.robots {
                self.own_inputs(t, r, regimes[r], x, s)?;
            }
            self.group(Kernel::Full, t, g, x, s, &mut |lp, r, s| {
                lp.split_full(r, s)
            })?;
            for &r in &g.robots {
                dx[r * n..(r + 1) * n].copy_from_slice(&s.out[r][..n]);
            }
        }
        (0..self.robots()).try_for_each(|r| self.check(t, r, &x[r * n..(r + 1) * n], s))
    }

    /// Robot `r`'s full kernel outputs (in `s.full`) into its controller and plant outputs,
    /// and its rates and exports.
    fn split_full(&self, r: usize, s: &mut Scratch) -> Result<(), Stop> {
        let (rates, exports) = s.out[r].split_at_mut(self.layout.n_states());
        let full = &s.full[r];
        self.rates_of_full(s.n_ctrl_out, full, rates);
        exports.copy_from_slice(&full[s.n_ctrl_out..][self.layout.plant_exports.clone()]);
        Ok(())
    }

    /// The state rates among a robot's full kernel outputs `full` (`nc` controller
    /// outputs, then the plant's): the plant's rates, then the controller's.
    pub(super) fn rates_of_full<S: Copy>(&self, nc: usize, full: &[S], rates: &mut [S]) {
        let l = self.layout;
        let (ctrl, plant) = full.split_at(nc);
        rates[..l.n_plant].copy_from_slice(&plant[..l.n_plant]);
        rates[l.n_plant..].copy_from_slice(&ctrl[l.ctrl_rates.clone()]);
    }

    /// Robot `r`'s stop conditions: its state `x` and every output finite, every domain
    /// kept.
    pub(super) fn check(&self, t: f64, r: usize, x: &[f64], s: &Scratch) -> Result<(), Stop> {
        let l = self.layout;
        if all_finite(x) && all_finite(&s.full[r]) {
            return self.check_domains(t, r, s, false);
        }
        // A signal that left its domain explains the non-finite values it made (a barrier's
        // `ln` of a negative number): it is reported instead, where one left it finite.
        self.check_domains(t, r, s, true)?;
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            let kind = StopKind::NonFinite { value: x[k] };
            return Err(self.stop(t, r, &l.state_names[k], kind));
        }
        for (b, out) in [(Block::Controller, s.ctrl(r)), (Block::Plant, s.plant(r))] {
            if let Some(k) = out.iter().position(|v| !v.is_finite()) {
                let kind = StopKind::NonFinite { value: out[k] };
                return Err(self.stop(t, r, l.out_name(b, k), kind));
            }
        }
        self.check_domains(t, r, s, false)
    }

    /// Robot `r`'s domains: every one kept (of those with finite values, when
    /// `finite_only`).
    pub(super) fn check_domains(
        &self,
        t: f64,
        r: usize,
        s: &Scratch,
        finite_only: bool,
    ) -> Result<(), Stop> {
        for c in &self.layout.domains {
            let (v, lo, hi) = c.values(s, r);
            let judged = !finite_only || v.is_finite();
            if judged && !c.keeps(v, lo, hi) {
                let kind = StopKind::LeftDomain {
                    value: v,
                    lo,
                    hi,
                    lo_open: c.lo_open,
                    hi_open: c.hi_open,
                };
                return Err(self.stop(t, r, &c.name, kind));
            }
        }
        Ok(())
    }

    /// The initial state of every robot at `t0` (plant, then controller initial values).
    ///
    /// # Errors
    /// [`Stop`] when an initial value is non-finite or starts outside its domain.
    pub fn init(
        &self,
        t0: f64,
        regimes: &[usize],
        x: &mut [f64],
        s: &mut Scratch,
    ) -> Result<(), Stop> {
        let l = self.layout;
        let n = l.n_states();
        self.shared(t0, s)?;
        let nl = l.leader_map.len();
        for r in 0..self.robots() {
            self.eval(
                Block::PlantInit,
                t0,
                r,
                &[],
                &mut x[r * n..r * n + l.n_plant],
            )?;
            self.own_inputs(t0, r, regimes[r], x, s)?;
            let xr = &mut x[r * n..(r + 1) * n];
            let input = [&s.own[r][..1 + nl], &xr[..l.n_plant]].concat();
            let mut meas = vec![0.0; l.n_measures];
            self.eval(Block::Measure, t0, r, &input, &mut meas)?;
            let input = [vec![t0], meas].concat();
            self.eval(Block::ControllerInit, t0, r, &input, &mut xr[l.n_plant..])?;
            self.model
                .robot(
                    Kernel::Full,
                    &self.params[r],
                    &s.shared,
                    &s.own[r],
                    xr,
                    &mut s.full[r],
                )
                .map_err(|e| self.model_error(t0, r, e))?;
            self.split_full(r, s)?;
        }
        let mut dx = vec![0.0; x.len()];
        self.rhs(t0, regimes, x, &mut dx, s)
    }

    /// Block `b` of robot `r` through the slice interface (initial values), checked for
    /// finiteness.
    fn eval(&self, b: Block, t: f64, r: usize, input: &[f64], out: &mut [f64]) -> Result<(), Stop> {
        self.model
            .eval(b, &self.params[r], input, out)
            .map_err(|e| self.model_error(t, r, e))?;
        match out.iter().position(|v| !v.is_finite()) {
            Some(k) => Err(self.stop(
                t,
                r,
                self.layout.out_name(b, k),
                StopKind::NonFinite { value: out[k] },
            )),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed loop's rates through `lp` at its initial state (at `t` = 0.5 s), as bits.
    fn rates(lp: &Loop<'_>) -> Vec<u64> {
        let n = lp.robots() * lp.layout.n_states();
        let (mut x, mut dx) = (vec![0.0; n], vec![0.0; n]);
        let mut s = lp.scratch();
        let regimes = vec![1; lp.robots()];
        lp.init(0.0, &regimes, &mut x, &mut s).unwrap();
        lp.stage(0.5, &regimes, &x, &mut dx, &mut s).unwrap();
        dx.iter().map(|v| v.to_bits()).collect()
    }

    /// `zero_if_finite` is 0 for finite values (huge, subnormal, −0) and NaN as soon as one
    /// value, at any position of a slice of any length, is NaN or ±∞; in lanes, one lane of
    /// one value is enough.
    #[test]
    fn one_non_finite_value_anywhere_makes_the_sum_nan() {
        let finite = [1e308, -1e308, 5e-324, -0.0, 0.0, 3.5, -7.25, 1e-300, 2.0];
        for len in 0..=finite.len() {
            let v = &finite[..len];
            assert_eq!(zero_if_finite(v).to_bits(), 0.0f64.to_bits(), "{v:?}");
            for at in 0..len {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut w = v.to_vec();
                    w[at] = bad;
                    assert!(zero_if_finite(&w).is_nan(), "{w:?}");
                    assert!(!all_finite(&w));
                    for lane in 0..crate::rt::LANES {
                        let mut l: Vec<Lanes> = v.iter().map(|&x| Lanes::splat(x)).collect();
                        let mut one = [v[at]; crate::rt::LANES];
                        one[lane] = bad;
                        l[at] = Lanes::new(one);
                        let sum = zero_if_finite(&l).to_array();
                        assert!(
                            sum[lane].is_nan() && sum.iter().filter(|x| x.is_nan()).count() == 1
                        );
                    }
                }
            }
        }
    }

    /// Where the exports are plant states, followers read them from their leaders' states
    /// at the stage: the same bits as the leaders' kernel outputs, alone and in lanes, so
    /// every robot of the paper's formation (followers of followers included) shares one
    /// group of lanes.
    #[test]
    fn exports_read_from_the_leaders_states_are_their_kernel_outputs() {
        let p = crate::sim::Paper::new();
        assert!(p.layout.export_states.is_some());
        let ranked = Layout {
            export_states: None,
            ..p.layout.clone()
        };
        let faults = p.faults();
        let lp =
            |layout, lanes| Loop::new(&p.model, layout, &p.formation, &p.params, &faults, lanes);
        let (flat, by_rank) = (lp(&p.layout, true), lp(&ranked, true));
        assert_eq!((flat.groups.len(), by_rank.groups.len()), (1, 2));
        assert_eq!(rates(&flat), rates(&by_rank));
        assert_eq!(rates(&lp(&p.layout, false)), rates(&lp(&ranked, false)));
    }
}
