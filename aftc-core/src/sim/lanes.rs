//! Robots in SIMD lanes: the groups of four robots evaluated together, moving values in and
//! out of lanes, and integrator stages that keep the formation's state in lanes from one
//! stage to the next ([`Loop::lane_stage`]).

use super::closed_loop::{Formation, Loop, Scratch, Stop, zero_if_finite};
use super::layout::Layout;
use crate::rt::{Kernel, LANES, Lanes};

/// Robots evaluated together: one, or up to [`LANES`] in lanes (of one rank, unless every
/// export is a plant state).
#[derive(Clone, Debug)]
pub(super) struct Group {
    /// The robots (indices), in formation order.
    pub(super) robots: Vec<usize>,
    /// Their parameters, lane `k` = robot `robots[k]` (empty for a scalar group); unused
    /// lanes repeat the last robot.
    pub(super) params: Vec<Lanes>,
    /// The robot of each lane: the group's robots, then its last robot again in the
    /// unused lanes.
    pub(super) lane: [usize; LANES],
    /// Where the lanes read each leader input (the layout's `leader_map`) when the exports
    /// are plant states; empty for a scalar group, or when not every export is one.
    leaders: Vec<LeaderLanes>,
}

/// Where the lanes of a group read one leader input: from their leader's state in the
/// formation's state in lanes, or from the shared values where the leader is the reference.
#[derive(Clone, Debug)]
struct LeaderLanes {
    /// Lane `i`'s leader's state value: its index in the formation's state in lanes seen
    /// as `f64` values ([`Loop::to_lanes`]; 0 where the leader is the reference).
    at: [usize; LANES],
    /// Every bit set in the lanes whose leader is the reference, none in the others.
    reference: Lanes,
}

impl Group {
    /// Robot `r` alone (scalar evaluation).
    pub(super) fn alone(r: usize) -> Group {
        Group {
            robots: vec![r],
            params: Vec::new(),
            lane: [r; LANES],
            leaders: Vec::new(),
        }
    }
}

/// Robot `r`'s rank: 1 for a follower of the reference, one more than its leader's else.
fn rank(f: &Formation, r: usize) -> usize {
    f.leader[r].map_or(1, |j| rank(f, j) + 1)
}

/// Robots of one rank in groups of up to [`LANES`], ranks in order; one rank for all
/// when the exports are plant states (no robot waits for its leader's kernel).
pub(super) fn lane_groups(f: &Formation, params: &[Vec<f64>], layout: &Layout) -> Vec<Group> {
    let states = layout.export_states.as_deref();
    let ranks: Vec<usize> = (0..f.robots.len())
        .map(|r| if states.is_some() { 1 } else { rank(f, r) })
        .collect();
    let mut order: Vec<usize> = (0..f.robots.len()).collect();
    order.sort_by_key(|&r| ranks[r]);
    let mut groups: Vec<Group> = Vec::new();
    for r in order {
        match groups.last_mut() {
            Some(g) if g.robots.len() < LANES && ranks[g.robots[0]] == ranks[r] => {
                g.robots.push(r);
            }
            _ => groups.push(Group::alone(r)),
        }
    }
    let mut at = vec![(0, 0); f.robots.len()];
    for (h, g) in groups.iter().enumerate() {
        for (i, &r) in g.robots.iter().enumerate() {
            at[r] = (h, i);
        }
    }
    for g in &mut groups {
        g.lane = std::array::from_fn(|i| g.robots[i.min(g.robots.len() - 1)]);
        let np = params.first().map_or(0, Vec::len);
        g.params = (0..np)
            .map(|k| Lanes::new(g.lane.map(|r| params[r][k])))
            .collect();
        let n = layout.n_states();
        g.leaders = states.map_or_else(Vec::new, |states| {
            let leader = |r: usize| f.leader[r].map(|j| at[j]);
            let lanes = |e: usize| LeaderLanes {
                at: g
                    .lane
                    .map(|r| leader(r).map_or(0, |(h, i)| (h * n + states[e]) * LANES + i)),
                reference: Lanes::new(g.lane.map(|r| match leader(r) {
                    None => f64::from_bits(u64::MAX),
                    Some(_) => 0.0,
                })),
            };
            layout.leader_map.iter().map(|&e| lanes(e)).collect()
        });
    }
    groups
}

/// Whether every lane of every value of `v` is finite (the scalar check of the outputs,
/// four lanes at once).
pub(super) fn lanes_finite(v: &[Lanes]) -> bool {
    zero_if_finite(v).as_array_ref().iter().all(|&a| a == 0.0)
}

/// `dst[k]` = the `k`-th values of the four `rows`, lane `i` from `rows[i]`.
pub(super) fn gather(dst: &mut [Lanes], rows: [&[f64]; LANES]) {
    let [a, b, c, d] = rows;
    for ((((o, &a), &b), &c), &d) in dst.iter_mut().zip(a).zip(b).zip(c).zip(d) {
        *o = Lanes::new([a, b, c, d]);
    }
}

/// Lane `i` of `src` into the first values of `dst[robots[i]]`.
pub(super) fn scatter(src: &[Lanes], robots: &[usize], dst: &mut [Vec<f64>]) {
    scatter_rows(src, robots, dst, 1, |row| &mut row[0]);
}

/// Lane `i` of `src` into the first values of row `robots[i]` of `dst`, whose rows are
/// `len` values of type `T` and `row` sees as `f64` values: four disjoint rows at once
/// for a full group in increasing order, lane by lane else.
fn scatter_rows<T>(
    src: &[Lanes],
    robots: &[usize],
    dst: &mut [T],
    len: usize,
    row: fn(&mut [T]) -> &mut [f64],
) {
    let full = <[usize; LANES]>::try_from(robots).ok();
    if let Some(rows) = full.and_then(|idx| split_rows(dst, idx, len)) {
        let [a, b, c, d] = rows.map(|r| &mut row(r)[..src.len()]);
        for (k, v) in src.iter().enumerate() {
            let v = v.as_array_ref();
            (a[k], b[k], c[k], d[k]) = (v[0], v[1], v[2], v[3]);
        }
        return;
    }
    for (i, &r) in robots.iter().enumerate() {
        for (d, v) in row(&mut dst[r * len..(r + 1) * len]).iter_mut().zip(src) {
            *d = v.as_array_ref()[i];
        }
    }
}

/// The rows `idx[i]` of `dst` (rows of `len` values), if the indices strictly increase.
fn split_rows<T>(dst: &mut [T], idx: [usize; LANES], len: usize) -> Option<[&mut [T]; LANES]> {
    let (mut rest, mut next) = (dst, 0);
    let mut rows = [None, None, None, None];
    for (row, &i) in rows.iter_mut().zip(&idx) {
        let (_, tail) = rest.split_at_mut_checked((i * len).checked_sub(next)?)?;
        let (head, tail) = tail.split_at_mut_checked(len)?;
        *row = Some(head);
        (rest, next) = (tail, (i + 1) * len);
    }
    let [a, b, c, d] = rows;
    Some([a?, b?, c?, d?])
}

impl Loop<'_> {
    /// The length of the formation's state in lanes when integrator stages can keep it
    /// there ([`Loop::lane_stage`]): every robot in a lane group and every export a plant
    /// state, so that a follower reads its leader's exports from that state. `None` else.
    #[must_use]
    pub fn lane_state_len(&self) -> Option<usize> {
        let resident =
            self.layout.export_states.is_some() && self.groups.iter().all(|g| !g.params.is_empty());
        resident.then(|| self.groups.len() * self.layout.n_states())
    }

    /// The formation's state `x` (robots in formation order) in lanes: group `g`'s state
    /// value `k` at `xl[g·n + k]`, lane `i` from the group's robot `i` (and unused lanes
    /// from its last robot).
    pub fn to_lanes(&self, x: &[f64], xl: &mut [Lanes]) {
        let n = self.layout.n_states();
        for (g, dst) in self.groups.iter().zip(xl.chunks_mut(n)) {
            gather(dst, g.lane.map(|r| &x[r * n..(r + 1) * n]));
        }
    }

    /// The state in lanes `xl` back into `x` (the used lanes).
    pub fn from_lanes(&self, xl: &[Lanes], x: &mut [f64]) {
        let n = self.layout.n_states();
        for (g, src) in self.groups.iter().zip(xl.chunks(n)) {
            scatter_rows(src, &g.robots, x, n, |row| row);
        }
    }

    /// [`Loop::stage`] on the formation's state in lanes ([`Loop::to_lanes`]; only when
    /// [`Loop::lane_state_len`] is `Some`): the same bits, lane by lane, as `stage` in
    /// lanes, without moving the state in and out of lanes at every stage, and unchecked:
    /// where a lane is not finite, `stage` holds the scalar kernel's values and this one
    /// does not, so that the integrator takes such a step again on the robots' rows.
    ///
    /// # Errors
    /// [`Stop`] when the model rejects a slice.
    pub fn lane_stage(
        &self,
        t: f64,
        regimes: &[usize],
        xl: &[Lanes],
        dxl: &mut [Lanes],
        s: &mut Scratch,
    ) -> Result<(), Stop> {
        self.lane_eval(Kernel::Rates, t, regimes, xl, dxl, s)
            .map(|_| ())
    }

    /// [`Loop::rhs`] on the formation's state in lanes `xl`, with the rates in lanes `dxl`
    /// (only when [`Loop::lane_state_len`] is `Some`): the same bits, the same outputs left
    /// in `s` and the same checks. The outputs stay in lanes (`Scratch::full_lanes`), and
    /// reach the robots' rows when `s` keeps rows or a check stops the run; the domains are
    /// checked four robots at a time.
    ///
    /// # Errors
    /// [`Stop`] at the first non-finite state or output or domain violation (robots in
    /// formation order).
    pub fn lane_rhs(
        &self,
        t: f64,
        regimes: &[usize],
        xl: &[Lanes],
        dxl: &mut [Lanes],
        s: &mut Scratch,
    ) -> Result<(), Stop> {
        let finite = self.lane_eval(Kernel::Full, t, regimes, xl, dxl, s)? && lanes_finite(xl);
        if finite && self.lane_domains_kept(s) {
            return Ok(());
        }
        // Something stops the run: the robots' rows, checked in formation order.
        s.rows_of_lanes();
        let n = self.layout.n_states();
        let mut x = vec![0.0; self.robots() * n];
        self.from_lanes(xl, &mut x);
        (0..self.robots()).try_for_each(|r| match finite {
            true => self.check_domains(t, r, s, false),
            false => self.check(t, r, &x[r * n..(r + 1) * n], s),
        })
    }

    /// Whether every robot keeps every domain in the full outputs in lanes (`s.full_lanes`),
    /// all finite, as [`Loop::check_domains`] judges them ([`Check::keeps`]).
    fn lane_domains_kept(&self, s: &Scratch) -> bool {
        let mut kept = Lanes::splat(f64::from_bits(u64::MAX));
        for (_, out) in s.lane_rows() {
            for c in &self.layout.domains {
                let (v, lo, hi) = (out[c.value], out[c.lo], out[c.hi]);
                kept &= c.keeps_lanes(v, lo, hi);
            }
        }
        kept.all()
    }

    /// Every group's `kernel` in lanes at `t` on the state in lanes `xl`, the rates into
    /// `dxl`; the full kernel's outputs also into `s.full_lanes`, and into each robot's row
    /// of `s` when it keeps rows (the scalar kernel's where a lane is not finite:
    /// [`Loop::kernel_in_lanes`]), and whether they
    /// are all finite (`true` for the rates-only kernel, unchecked: a rate that is not
    /// finite makes the step's state not finite, and the integrator takes that step again
    /// on the robots' rows).
    fn lane_eval(
        &self,
        kernel: Kernel,
        t: f64,
        regimes: &[usize],
        xl: &[Lanes],
        dxl: &mut [Lanes],
        s: &mut Scratch,
    ) -> Result<bool, Stop> {
        self.shared(t, s)?;
        self.fault_lanes(t, regimes, s)?;
        let (n, no) = (self.layout.n_states(), self.layout.n_own);
        let nf = s.full[0].len();
        let mut finite = true;
        let [shared, _, _, rates] = &mut s.lanes;
        for (h, g) in self.groups.iter().enumerate() {
            let (x, dx) = (&xl[h * n..(h + 1) * n], &mut dxl[h * n..(h + 1) * n]);
            let own = &mut s.own_lanes[h * no..(h + 1) * no];
            self.own_lanes(t, g, xl, &s.shared, own);
            match kernel {
                Kernel::Rates => {
                    let out = &mut rates[..n + self.layout.n_exports];
                    self.model
                        .robot_lanes(kernel, &g.params, shared, own, x, out)
                        .map_err(|e| self.model_error(t, g.robots[0], e))?;
                    dx.copy_from_slice(&out[..n]);
                }
                Kernel::Full => {
                    let out = &mut s.full_lanes[h * nf..(h + 1) * nf];
                    let fallbacks = &mut s.scalar_fallbacks;
                    let shared = (s.shared.as_slice(), shared.as_slice());
                    finite &= self.kernel_in_lanes(kernel, t, g, shared, own, x, out, fallbacks)?;
                    if s.keep_rows {
                        scatter(out, &g.robots, &mut s.full);
                    }
                    self.rates_of_full(s.n_ctrl_out, out, dx);
                }
            }
        }
        if kernel == Kernel::Full {
            (s.in_rows, s.in_lanes) = (s.keep_rows, true);
        }
        Ok(finite)
    }

    /// Group `g`'s `kernel` in lanes into `out`, from the shared values (`f64`, and in
    /// lanes), own inputs `own` and state `x` in lanes. Where an output is not finite in
    /// some lane (a value that is not, or one of `wide`'s polynomials outside the domain it
    /// is accurate in: [`crate::rt::Lanes`]), every lane is evaluated again by the scalar
    /// kernel, whose outputs the lanes then hold (counted in `fallbacks`): the lanes are
    /// the scalar path's values there. Gives whether the outputs are all finite.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn kernel_in_lanes(
        &self,
        kernel: Kernel,
        t: f64,
        g: &Group,
        (shared, shared_lanes): (&[f64], &[Lanes]),
        own: &[Lanes],
        x: &[Lanes],
        out: &mut [Lanes],
        fallbacks: &mut usize,
    ) -> Result<bool, Stop> {
        self.model
            .robot_lanes(kernel, &g.params, shared_lanes, own, x, out)
            .map_err(|e| self.model_error(t, g.robots[0], e))?;
        if lanes_finite(out) {
            return Ok(true);
        }
        *fallbacks += 1;
        let lane =
            |v: &[Lanes], i: usize| -> Vec<f64> { v.iter().map(|l| l.as_array_ref()[i]).collect() };
        let mut row = vec![0.0; out.len()];
        for (i, &r) in g.lane.iter().enumerate() {
            self.model
                .robot(
                    kernel,
                    &self.params[r],
                    shared,
                    &lane(own, i),
                    &lane(x, i),
                    &mut row,
                )
                .map_err(|e| self.model_error(t, r, e))?;
            for (o, &v) in out.iter_mut().zip(&row) {
                o.as_array_mut()[i] = v;
            }
        }
        Ok(lanes_finite(out))
    }

    /// Group `g`'s own inputs in lanes `own` at `t` with the formation's state in lanes
    /// `xl`, as [`Loop::own_inputs`] gives them robot by robot: `t` and the leader inputs
    /// (from `xl` or the `shared` values) before the fault inputs, which
    /// [`Loop::fault_lanes`] has written.
    fn own_lanes(&self, t: f64, g: &Group, xl: &[Lanes], shared: &[f64], own: &mut [Lanes]) {
        let flat: &[f64] = bytemuck::cast_slice(xl);
        own[0] = Lanes::splat(t);
        let leaders = own[1..].iter_mut().zip(&g.leaders);
        for ((o, l), &e) in leaders.zip(&self.layout.leader_map) {
            let state = Lanes::new(l.at.map(|k| flat[k]));
            *o = l.reference.blend(Lanes::splat(shared[e]), state);
        }
    }

    /// Every lane group's fault inputs (its own inputs from the regime on) in lanes at `t`
    /// into its own inputs in `s.own_lanes`, unless they are there already for `regimes`
    /// (and for `t`, when some robot's channels are given by a fault source whose channels
    /// vary in time: in the spec's regimes the kernel computes the channels, and the inputs
    /// do not depend on `t`).
    fn fault_lanes(&self, t: f64, regimes: &[usize], s: &mut Scratch) -> Result<(), Stop> {
        if s.fault_regimes.iter().eq(regimes) && s.fault_t.is_none_or(|at| at == t) {
            return Ok(());
        }
        let (at, no) = (1 + self.layout.leader_map.len(), self.layout.n_own);
        s.own_lanes.resize(self.groups.len() * no, Lanes::ZERO);
        for (g, dst) in self.groups.iter().zip(s.own_lanes.chunks_mut(no)) {
            for &r in &g.robots {
                self.fault_inputs(t, r, regimes[r], &mut s.own[r][at..])?;
            }
            for (k, o) in dst.iter_mut().enumerate().skip(at) {
                *o = Lanes::new(g.lane.map(|r| s.own[r][k]));
            }
        }
        let given = self.faults.channels_vary_in_time()
            && regimes
                .iter()
                .enumerate()
                .any(|(r, &k)| self.faults.spec_regime(r, k).is_none());
        s.fault_regimes.clear();
        s.fault_regimes.extend_from_slice(regimes);
        s.fault_t = given.then_some(t);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rt::SizeError;
    use crate::sim::{FaultSource, StopKind};

    /// A fault source whose robot 3 (index 2) has given channels, the others the spec's
    /// regime 1: varying in time, or, when `held`, depending on the regime only (and
    /// saying so: [`FaultSource::channels_vary_in_time`]).
    struct Given {
        held: bool,
    }

    impl FaultSource for Given {
        fn next_switch(&self, _: f64) -> Option<f64> {
            None
        }
        fn regime(&self, _: usize, _: f64) -> usize {
            1
        }
        fn spec_regime(&self, robot: usize, regime: usize) -> Option<usize> {
            (robot != 2).then_some(regime)
        }
        fn channels_vary_in_time(&self) -> bool {
            !self.held
        }
        fn channels(
            &self,
            _: usize,
            t: f64,
            regime: usize,
            _: &[f64],
            out: &mut [f64],
        ) -> Result<(), SizeError> {
            out.fill(match self.held {
                true => 0.6 + 0.1 * regime as f64,
                false => 0.9 - 0.1 * t,
            });
            Ok(())
        }
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|v| v.to_bits()).collect()
    }

    /// Every robot's regime 1, and the formation's initial state at t = 0 in them.
    fn start(lp: &Loop<'_>) -> (Vec<usize>, Vec<f64>) {
        let regimes = vec![1; lp.robots()];
        let mut x0 = vec![0.0; lp.robots() * lp.layout.n_states()];
        lp.init(0.0, &regimes, &mut x0, &mut lp.scratch()).unwrap();
        (regimes, x0)
    }

    /// With the formation's state held in lanes, the rates-only stages and the full
    /// evaluation give the bits of the same evaluations in lanes on the robots' rows, and
    /// leave the same outputs, whether the fault channels are the spec's or given (varying
    /// in time, or held in each regime); the state goes into lanes and back unchanged.
    #[test]
    fn stages_on_the_state_in_lanes_are_the_stages_in_lanes() {
        let p = crate::sim::Paper::new();
        let own = p.faults();
        let (varying, held) = (Given { held: false }, Given { held: true });
        let sources: [&dyn FaultSource; 3] = [&own, &varying, &held];
        for faults in sources {
            let lp = Loop::new(&p.model, &p.layout, &p.formation, &p.params, faults, true);
            let m = lp
                .lane_state_len()
                .expect("the paper's exports are plant states");
            let n = lp.robots() * p.layout.n_states();
            let (mut x, mut dx, mut back) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let (mut xl, mut dxl) = (vec![Lanes::ZERO; m], vec![Lanes::ZERO; m]);
            let mut s = lp.scratch();
            let regimes = vec![1; lp.robots()];
            lp.init(0.0, &regimes, &mut x, &mut s).unwrap();
            lp.to_lanes(&x, &mut xl);
            lp.from_lanes(&xl, &mut back);
            assert_eq!(bits(&back), bits(&x));
            // Stage times repeat and return, and regimes change at a time: the fault inputs
            // in lanes kept from one stage to the next are those of the stage's time and
            // regimes.
            for (t, k) in [(0.5, 1), (0.5, 1), (0.75, 1), (0.75, 0), (0.5, 0), (0.5, 1)] {
                let regimes = vec![k; lp.robots()];
                lp.stage(t, &regimes, &x, &mut dx, &mut s).unwrap();
                lp.lane_stage(t, &regimes, &xl, &mut dxl, &mut s).unwrap();
                lp.from_lanes(&dxl, &mut back);
                assert_eq!(bits(&back), bits(&dx), "stage at {t} in regime {k}");
            }
            lp.rhs(0.0, &regimes, &x, &mut dx, &mut s).unwrap();
            let full = s.full.clone();
            lp.lane_rhs(0.0, &regimes, &xl, &mut dxl, &mut s).unwrap();
            lp.from_lanes(&dxl, &mut back);
            assert_eq!(bits(&back), bits(&dx));
            assert_eq!(s.full, full);
        }
    }

    /// A non-finite state, or non-finite outputs of finite states (an infinite parameter of
    /// one robot), stop the full evaluation on the state in lanes as they stop the robots
    /// evaluated one by one: the same time, robot, signal and value.
    #[test]
    fn non_finite_values_stop_the_lanes_where_they_stop_the_scalar_path() {
        let p = crate::sim::Paper::new();
        let faults = p.faults();
        let amp = p
            .spec
            .params
            .iter()
            .position(|q| q.name == "F_amp")
            .unwrap();
        let healthy = Loop::new(&p.model, &p.layout, &p.formation, &p.params, &faults, false);
        let (regimes, x0) = start(&healthy);
        let mut dx = vec![0.0; x0.len()];
        let robot = 2;
        let state = robot * p.layout.n_states() + 9;
        for broken_param in [false, true] {
            let (mut params, mut x) = (p.params.clone(), x0.clone());
            if broken_param {
                params[robot][amp] = f64::INFINITY;
            } else {
                x[state] = f64::NAN;
            }
            let lp = |lanes| Loop::new(&p.model, &p.layout, &p.formation, &params, &faults, lanes);
            let (scalar, lanes) = (lp(false), lp(true));
            let mut s = scalar.scratch();
            let want = scalar.rhs(0.0, &regimes, &x, &mut dx, &mut s).unwrap_err();
            assert!(matches!(want.kind, StopKind::NonFinite { .. }), "{want}");
            assert_eq!(want.robot, p.formation.robots[robot]);
            let m = lanes.lane_state_len().unwrap();
            let (mut xl, mut dxl) = (vec![Lanes::ZERO; m], vec![Lanes::ZERO; m]);
            lanes.to_lanes(&x, &mut xl);
            let mut s = lanes.scratch();
            let got = lanes
                .lane_rhs(0.0, &regimes, &xl, &mut dxl, &mut s)
                .unwrap_err();
            assert_eq!(format!("{got:?}"), format!("{want:?}"));
        }
    }

    /// Where a state takes one of `wide`'s polynomials outside the domain it is accurate
    /// in (a heading of 10⁹ rad for `sin` and `cos`, a speed of 100 m/s for the fuzzy
    /// basis' `exp`), the lanes hold the scalar path's values: the same bits in the
    /// rates-only stages on the robots' rows and in the full evaluation; the unchecked
    /// rates-only stage on the state in lanes is not finite there, so that the integrator
    /// takes the step again on the rows.
    #[test]
    fn outside_wides_accurate_domains_the_lanes_are_the_scalar_path() {
        let p = crate::sim::Paper::new();
        let faults = p.faults();
        let lp = |lanes| Loop::new(&p.model, &p.layout, &p.formation, &p.params, &faults, lanes);
        let (scalar, lanes) = (lp(false), lp(true));
        let ns = p.layout.n_states();
        let n = scalar.robots() * ns;
        let at = |name: &str| p.layout.state_names.iter().position(|s| s == name).unwrap();
        let (regimes, x0) = start(&scalar);
        for (robot, state, value) in [(0, "theta", 1e9), (2, "v", 100.0)] {
            let mut x = x0.clone();
            x[robot * ns + at(state)] = value;
            let (mut want, mut got, mut back) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let (mut ss, mut sl) = (scalar.scratch(), lanes.scratch());
            let m = lanes.lane_state_len().unwrap();
            let (mut xl, mut dxl) = (vec![Lanes::ZERO; m], vec![Lanes::ZERO; m]);
            lanes.to_lanes(&x, &mut xl);
            scalar.stage(0.0, &regimes, &x, &mut want, &mut ss).unwrap();
            lanes.stage(0.0, &regimes, &x, &mut got, &mut sl).unwrap();
            assert_eq!(bits(&got), bits(&want), "{state} = {value}: stage on rows");
            lanes
                .lane_stage(0.0, &regimes, &xl, &mut dxl, &mut sl)
                .unwrap();
            assert!(
                !lanes_finite(&dxl),
                "{state} = {value}: the unchecked stage"
            );
            let full = |s: &Scratch| s.full.iter().map(|r| bits(r)).collect::<Vec<_>>();
            let rhs = scalar.rhs(0.0, &regimes, &x, &mut want, &mut ss);
            let lane_rhs = lanes.lane_rhs(0.0, &regimes, &xl, &mut dxl, &mut sl);
            assert_eq!(format!("{lane_rhs:?}"), format!("{rhs:?}"));
            lanes.from_lanes(&dxl, &mut back);
            assert_eq!(bits(&back), bits(&want), "{state} = {value}: full in lanes");
            assert_eq!(full(&sl), full(&ss), "{state} = {value}: outputs");
        }
    }

    /// A robot that has left a domain with finite outputs (a robot moved 3 m, which takes
    /// it or its follower past the barrier, finite there: it is rational) stops the full
    /// evaluation on the state in lanes where it stops the robots evaluated one by one (the
    /// same robot and signal, the value within the lanes' last bits), and leaves the
    /// robots' rows of outputs in lanes, whether the accepted steps keep rows or not.
    #[test]
    fn a_domain_left_with_finite_outputs_stops_the_lanes_where_it_stops_the_scalar_path() {
        let p = crate::sim::Paper::new();
        let faults = p.faults();
        let lp = |lanes| Loop::new(&p.model, &p.layout, &p.formation, &p.params, &faults, lanes);
        let (scalar, lanes) = (lp(false), lp(true));
        let ns = p.layout.n_states();
        let n = scalar.robots() * ns;
        let (regimes, x0) = start(&scalar);
        let at = p.layout.state_names.iter().position(|s| s == "x").unwrap();
        let value = |s: &Stop| match s.kind {
            StopKind::LeftDomain { value, .. } => value,
            _ => panic!("expected a domain left: {s}"),
        };
        for (robot, shift) in [(1, 3.0), (3, -3.0), (2, 3.0)] {
            let mut x = x0.clone();
            x[robot * ns + at] += shift;
            let (mut dx, mut ss) = (vec![0.0; n], scalar.scratch());
            let want = scalar.rhs(0.0, &regimes, &x, &mut dx, &mut ss).unwrap_err();
            let m = lanes.lane_state_len().unwrap();
            let mut xl = vec![Lanes::ZERO; m];
            lanes.to_lanes(&x, &mut xl);
            let stop = |keep_rows: bool| {
                let (mut s, mut dxl) = (lanes.scratch(), vec![Lanes::ZERO; m]);
                s.keep_rows = keep_rows;
                let stop = lanes.lane_rhs(0.0, &regimes, &xl, &mut dxl, &mut s);
                let rows: Vec<Vec<u64>> = s.full.iter().map(|r| bits(r)).collect();
                (stop.unwrap_err(), rows)
            };
            let ((kept, kept_rows), (got, rows)) = (stop(true), stop(false));
            assert_eq!(format!("{got:?}"), format!("{kept:?}"), "robot {robot}");
            assert_eq!(rows, kept_rows, "robot {robot}: rows");
            assert_eq!(
                (got.robot, &got.signal),
                (want.robot, &want.signal),
                "{got}"
            );
            assert!((value(&got) - value(&want)).abs() <= 1e-12 * value(&want).abs());
        }
    }

    /// Lanes scatter into the rows of their robots, in a full group and in a partial one,
    /// whether the rows are vectors or stretches of one slice (a formation's state).
    #[test]
    fn lanes_scatter_into_their_robots_rows() {
        let src: Vec<Lanes> = (0..3)
            .map(|k| Lanes::new(std::array::from_fn(|i| (10 * k + i) as f64)))
            .collect();
        for robots in [vec![0, 2, 3, 5], vec![1, 4], vec![5, 3, 2, 0]] {
            let mut dst = vec![vec![-1.0; 3]; 6];
            scatter(&src, &robots, &mut dst);
            for (r, row) in dst.iter().enumerate() {
                let want: Vec<f64> = match robots.iter().position(|&x| x == r) {
                    Some(i) => (0..3).map(|k| (10 * k + i) as f64).collect(),
                    None => vec![-1.0; 3],
                };
                assert_eq!(row, &want, "robots {robots:?}, row {r}");
            }
            let mut flat = vec![-1.0; 3 * 6];
            scatter_rows(&src, &robots, &mut flat, 3, |row| row);
            assert_eq!(flat, dst.concat(), "robots {robots:?}, one slice");
        }
    }
}
