//! The integrators: classical RK4 on a fixed grid and Dormand–Prince 5(4) with error
//! control, both holding each robot's fault regime over a step and restarting at switches.

use super::closed_loop::{Loop, Scratch, Stop, StopKind};
use super::lanes::lanes_finite;
use super::observe::Observer;
use super::{Integrator, Run, Settings, SimError, Watch};
use crate::rt::{Lanes, Scalar};

/// A tiny fraction of a step, to compare times on a grid.
const EPS: f64 = 1e-9;

struct State<'a, 'b> {
    lp: &'a Loop<'b>,
    s: Scratch,
    regimes: Vec<usize>,
    evals: usize,
}

impl State<'_, '_> {
    fn set_regimes(&mut self, t_mid: f64) {
        self.lp.faults.regimes(t_mid, &mut self.regimes);
    }

    fn f(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), Stop> {
        self.evals += 1;
        self.lp.rhs(t, &self.regimes, x, dx, &mut self.s)
    }

    /// `f` at an integrator stage: rates only, checked at the next step.
    fn stage(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), Stop> {
        self.evals += 1;
        self.lp.stage(t, &self.regimes, x, dx, &mut self.s)
    }

    /// [`State::f`] on the formation's state in lanes (`xl`), the rates `dx` in lanes.
    fn lane_f(&mut self, t: f64, xl: &[Lanes], dx: &mut [Lanes]) -> Result<(), Stop> {
        self.evals += 1;
        self.lp.lane_rhs(t, &self.regimes, xl, dx, &mut self.s)
    }

    /// [`State::stage`] on the formation's state in lanes.
    fn lane_stage(&mut self, t: f64, x: &[Lanes], dx: &mut [Lanes]) -> Result<(), Stop> {
        self.evals += 1;
        self.lp.lane_stage(t, &self.regimes, x, dx, &mut self.s)
    }
}

/// Equally spaced instants `t_k = k·step`, counted with an integer so that they never
/// drift; when the step is `1/n` for an integer `n` (0.01, 0.001, …), `t_k = k/n`,
/// correctly rounded (so that `t_9172 = 91.72`, not `91.72000000000001`).
#[derive(Clone, Copy, Debug)]
struct Grid {
    step: f64,
    per_second: Option<f64>,
}

impl Grid {
    fn new(step: f64) -> Grid {
        let n = (1.0 / step).round();
        let per_second = (n >= 1.0 && 1.0 / n == step).then_some(n);
        Grid { step, per_second }
    }

    /// `t_k`.
    fn at(self, k: u64) -> f64 {
        match self.per_second {
            Some(n) => k as f64 / n,
            None => k as f64 * self.step,
        }
    }

    /// The index of the first instant after `t` (by more than a tiny fraction of a step).
    fn after(self, t: f64) -> u64 {
        let mut k = (t / self.step + EPS).floor().max(0.0) as u64;
        while self.at(k) <= t + EPS * self.step {
            k += 1;
        }
        k
    }
}

/// Runs the loop to `settings.t_end`, recording into `obs`: a trace row at every
/// `t_k = k·settings.output` up to the horizon and at the horizon itself.
pub fn run(
    lp: &Loop<'_>,
    settings: &Settings,
    obs: &mut Observer<'_>,
    watch: &mut dyn Watch,
) -> Result<Run, SimError> {
    let n = lp.robots() * lp.layout.n_states();
    let mut st = State {
        lp,
        s: lp.scratch(),
        regimes: vec![0; lp.robots()],
        evals: 0,
    };
    st.s.keep_rows = obs.reads_rows();
    let mut x = vec![0.0; n];
    st.set_regimes(0.0);
    lp.init(0.0, &st.regimes, &mut x, &mut st.s)
        .map_err(|e| SimError::Initial(e.to_string()))?;
    if let Some(m) = obs_initial_violation(obs, &x, &st.s) {
        return Err(SimError::Initial(m));
    }
    let rows = Grid::new(settings.output);
    let tol = EPS
        * match settings.integrator {
            Integrator::Rk4 { dt } => dt.min(settings.output),
            Integrator::Dopri5 { h_max, .. } => h_max.min(settings.output),
        };
    let mut d = Driver {
        st,
        settings,
        obs,
        watch,
        rows,
        next_row: 0,
        next_break: 0.0,
        tol,
        run: Run {
            trace: Default::default(),
            envelope: Default::default(),
            summary: Default::default(),
            stop: None,
            t: 0.0,
            x: Vec::new(),
            steps: 0,
            rejected: 0,
            evals: 0,
            scalar_fallbacks: 0,
            steps_retaken: 0,
        },
    };
    d.next_break = d.break_after(0.0);
    let result = match settings.integrator {
        Integrator::Rk4 { dt } => d.rk4(&mut x, Grid::new(dt)),
        Integrator::Dopri5 { rtol, atol, h_max } => d.dopri5(&mut x, (rtol, atol, h_max)),
    };
    let mut run = d.run;
    if let Err(stop) = result {
        d.obs.observe_stop(&stop, &d.st.s);
        run.stop = Some(stop);
    }
    run.x = x;
    run.evals = d.st.evals;
    run.scalar_fallbacks = d.st.s.scalar_fallbacks;
    Ok(run)
}

/// The first bound the initial state violates, as a message.
fn obs_initial_violation(obs: &mut Observer<'_>, x: &[f64], s: &Scratch) -> Option<String> {
    obs.observe(0.0, x, s, false);
    let margins = obs.margins();
    let bad = margins.iter().find(|m| !m.kept)?;
    Some(format!(
        "robot {}: `{}` is outside its {} at t = 0 (margin {:.6})",
        bad.robot, bad.signal, bad.kind, bad.tightest.value
    ))
}

/// What both integrators drive: the loop's state, the breaks, and the recording.
struct Driver<'a, 'o, 'c, 'p> {
    st: State<'a, 'a>,
    settings: &'a Settings,
    obs: &'o mut Observer<'c>,
    watch: &'p mut dyn Watch,
    /// The output instants.
    rows: Grid,
    /// The index of the next output instant.
    next_row: u64,
    /// The next fault switch, or the horizon if none comes before it, seconds.
    next_break: f64,
    /// Times closer than this are the same time, seconds.
    tol: f64,
    run: Run,
}

impl Driver<'_, '_, '_, '_> {
    /// The next output instant, seconds.
    fn next_out(&self) -> f64 {
        self.rows.at(self.next_row)
    }

    /// The first fault switch after `t` inside the horizon, or the horizon.
    fn break_after(&self, t: f64) -> f64 {
        let t_end = self.settings.t_end;
        self.st
            .lp
            .faults
            .next_switch(t + self.tol)
            .filter(|&b| b < t_end - self.tol)
            .unwrap_or(t_end)
    }

    /// Moves the next break past `t` once `t` has reached it.
    fn pass_break(&mut self, t: f64) {
        if t >= self.next_break - self.tol {
            self.next_break = self.break_after(t);
        }
    }

    /// Ends the run at `t` (its state there evaluated, checked and observed: the time
    /// reached) before the step from `t`, when the interrupt flag is raised.
    fn check_interrupt(&self, t: f64) -> Result<(), Stop> {
        if self.settings.interrupt.is_raised() {
            return Err(Stop {
                t,
                robot: 0,
                signal: String::new(),
                kind: StopKind::Interrupted,
            });
        }
        Ok(())
    }

    /// Evaluates the full kernels at `t` through `f` (`k = f(t, x)` into the caller's
    /// buffer, checked) and observes `x` there, with a trace row when `t` is the next output
    /// instant or `last` (the horizon).
    fn eval_observe(
        &mut self,
        t: f64,
        x: &[f64],
        last: bool,
        f: impl FnOnce(&mut State<'_, '_>) -> Result<(), Stop>,
    ) -> Result<(), Stop> {
        self.run.t = t;
        f(&mut self.st)?;
        let row = last || t >= self.next_out() - self.tol;
        self.obs.observe(t, x, &self.st.s, row);
        if row {
            self.next_row = self.rows.after(t);
            let (trace, envelope) = self.obs.recorded();
            self.watch.row(trace, envelope);
        }
        Ok(())
    }

    /// The next time to step to from `t`: the next point of the `dt` grid, or the next
    /// output instant after `t` or the next break (a fault switch, the horizon) if that
    /// comes first or within a tiny fraction of a step of it.
    fn next_time(&self, t: f64, dt: Grid) -> f64 {
        let grid = dt.at(dt.after(t));
        let named = self.rows.at(self.rows.after(t)).min(self.next_break);
        if grid > named - self.tol { named } else { grid }
    }
}

impl Driver<'_, '_, '_, '_> {
    /// Classical RK4 on the `dt` grid, cut at the output instants and the breaks. Each step
    /// starts with the full kernels (checked and observed); its three other stages run the
    /// rates-only kernels, on the formation's state in lanes where the loop allows it
    /// ([`Loop::lane_state_len`]). The state `x` holds the time reached when this returns.
    fn rk4(&mut self, x: &mut [f64], dt: Grid) -> Result<(), Stop> {
        let lp = self.st.lp;
        let mut lanes = lp.lane_state_len().map(|m| {
            let mut l = LaneState {
                buf: std::array::from_fn(|_| vec![Lanes::ZERO; m]),
                stale: false,
                keep: self.st.s.keep_rows,
            };
            lp.to_lanes(x, &mut l.buf[0]);
            l
        });
        let result = self.rk4_steps(x, dt, &mut lanes);
        if let Some(l) = &mut lanes {
            l.rows_now(lp, x);
        }
        result
    }

    /// The steps of [`Driver::rk4`], from `t = 0` on `x` (and on the state in lanes, if
    /// `lanes`), to the horizon.
    fn rk4_steps(
        &mut self,
        x: &mut [f64],
        dt: Grid,
        lanes: &mut Option<LaneState>,
    ) -> Result<(), Stop> {
        let n = x.len();
        let mut k: [Vec<f64>; 5] = std::array::from_fn(|_| vec![0.0; n]);
        let lp = self.st.lp;
        let mut t = 0.0;
        while t < self.settings.t_end - self.tol {
            let t1 = self.next_time(t, dt);
            self.st.set_regimes(t + 0.5 * (t1 - t));
            self.rk4_eval(t, x, &mut k[0], lanes, false)?;
            self.check_interrupt(t)?;
            let st = &mut self.st;
            match lanes {
                None => rk4_step(x, &mut k, t, t1, &mut |t, x, dx| st.stage(t, x, dx))?,
                Some(l) => {
                    l.start();
                    let [xl, _, kl @ ..] = &mut l.buf;
                    rk4_step(xl, kl, t, t1, &mut |t, x, dx| st.lane_stage(t, x, dx))?;
                    if lanes_finite(xl) {
                        l.stepped(lp, x);
                    } else {
                        // A stage left the domain where the lanes are accurate (or the state
                        // is no longer finite): the step again on the robots' rows, where a
                        // group that is not finite takes the scalar kernel's values.
                        l.rows_at_start(lp, x);
                        lp.from_lanes(&l.buf[2], &mut k[0]);
                        rk4_step(x, &mut k, t, t1, &mut |t, x, dx| st.stage(t, x, dx))?;
                        lp.to_lanes(x, &mut l.buf[0]);
                        self.run.steps_retaken += 1;
                    }
                }
            }
            self.run.steps += 1;
            t = t1;
            self.pass_break(t);
        }
        self.rk4_eval(t, x, &mut k[0], lanes, true)
    }

    /// The full kernels at the start of an RK4 step, observed: `k1` from the robots one by
    /// one, or in lanes from the state in lanes when `lanes` is present.
    fn rk4_eval(
        &mut self,
        t: f64,
        x: &[f64],
        k1: &mut [f64],
        lanes: &mut Option<LaneState>,
        last: bool,
    ) -> Result<(), Stop> {
        match lanes {
            None => self.eval_observe(t, x, last, |st| st.f(t, x, k1)),
            Some(l) => {
                let [xl, _, kl, ..] = &mut l.buf;
                self.eval_observe(t, x, last, |st| st.lane_f(t, xl, kl))
            }
        }
    }
}

/// The formation's state in lanes over RK4 steps, and whether the robots' rows `x` follow
/// it. They follow it at every step when the observer reads them (`keep`); else they are
/// brought up to date only where something reads them: a step taken again on the rows,
/// and the end of the run.
struct LaneState {
    /// The state in lanes, the state in lanes at the step's start (kept only when the rows
    /// do not follow), then `k1`…`k4` and the scratch of [`rk4_step`], in lanes.
    buf: [Vec<Lanes>; 7],
    /// Whether the rows lag behind the state in lanes (by the steps since they followed).
    stale: bool,
    /// Whether the rows follow the state in lanes at every step.
    keep: bool,
}

impl LaneState {
    /// Before a step in lanes: keeps its start state, if the rows may need it.
    fn start(&mut self) {
        if !self.keep {
            let [xl, start, ..] = &mut self.buf;
            start.copy_from_slice(xl);
        }
    }

    /// After a step in lanes that is finite: the rows follow, or now lag.
    fn stepped(&mut self, lp: &Loop<'_>, x: &mut [f64]) {
        match self.keep {
            true => lp.from_lanes(&self.buf[0], x),
            false => self.stale = true,
        }
    }

    /// The rows `x` at the time reached (the state in lanes), if they lag.
    fn rows_now(&mut self, lp: &Loop<'_>, x: &mut [f64]) {
        self.rows_of(lp, x, 0);
    }

    /// The rows `x` at the start of the step just taken in lanes, if they lag.
    fn rows_at_start(&mut self, lp: &Loop<'_>, x: &mut [f64]) {
        self.rows_of(lp, x, 1);
    }

    /// The rows `x` from `buf[at]`, if they lag.
    fn rows_of(&mut self, lp: &Loop<'_>, x: &mut [f64], at: usize) {
        if self.stale {
            lp.from_lanes(&self.buf[at], x);
            self.stale = false;
        }
    }
}

/// A rates-only stage `dx = f(t, x)` of the closed loop, in `f64` or in lanes.
type StageFn<'a, S> = dyn FnMut(f64, &[S], &mut [S]) -> Result<(), Stop> + 'a;

/// One classical RK4 step of `x` from `t` to `t1`, given `k1 = f(t, x)` in `k[0]`; `k[1..4]`
/// get the other stages and `k[4]` is scratch. Lane by lane, the same operations in the
/// same order on `f64` and on lanes.
fn rk4_step<S: Scalar>(
    x: &mut [S],
    k: &mut [Vec<S>; 5],
    t: f64,
    t1: f64,
    stage: &mut StageFn<'_, S>,
) -> Result<(), Stop> {
    let h = t1 - t;
    let t_mid = t + 0.5 * h;
    let [k1, k2, k3, k4, tmp] = k;
    axpy(tmp, x, 0.5 * h, k1);
    stage(t_mid, tmp, k2)?;
    axpy(tmp, x, 0.5 * h, k2);
    stage(t_mid, tmp, k3)?;
    axpy(tmp, x, h, k3);
    stage(t1, tmp, k4)?;
    let (sixth, two) = (S::from(h / 6.0), S::from(2.0));
    let ks = k1.iter().zip(k2.iter()).zip(k3.iter()).zip(k4.iter());
    for (x, (((&a, &b), &c), &d)) in x.iter_mut().zip(ks) {
        *x = *x + sixth * (a + two * b + two * c + d);
    }
    Ok(())
}

/// `out = x + h * k`.
fn axpy<S: Scalar>(out: &mut [S], x: &[S], h: f64, k: &[S]) {
    let h = S::from(h);
    for ((o, &a), &b) in out.iter_mut().zip(x).zip(k) {
        *o = a + h * b;
    }
}

/// Dormand–Prince 5(4) tableau.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Fifth-order weights (the last row of `A`, plus 0 for stage 7).
const B5: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];
/// Fourth-order weights.
const B4: [f64; 7] = [
    5179.0 / 57600.0,
    0.0,
    7571.0 / 16695.0,
    393.0 / 640.0,
    -92097.0 / 339200.0,
    187.0 / 2100.0,
    1.0 / 40.0,
];

/// Buffers of the Dormand–Prince stages.
struct Stages {
    k: Vec<Vec<f64>>,
    tmp: Vec<f64>,
    x5: Vec<f64>,
}

/// One Dormand–Prince step of size `h` from `(t, x)`; `b.k[0]` must hold `f(t, x)`.
/// Writes the fifth-order solution into `b.x5` and returns the scaled error norm.
fn dp_step(
    st: &mut State<'_, '_>,
    t: f64,
    x: &[f64],
    h: f64,
    b: &mut Stages,
    (rtol, atol): (f64, f64),
) -> Result<f64, Stop> {
    for s in 1..7 {
        for (i, (tmp, &xi)) in b.tmp.iter_mut().zip(x).enumerate() {
            *tmp = xi + h * (0..s).map(|j| A[s][j] * b.k[j][i]).sum::<f64>();
        }
        st.stage(t + C[s] * h, &b.tmp, &mut b.k[s])?;
    }
    let mut err = 0.0f64;
    for (i, (x5, &xi)) in b.x5.iter_mut().zip(x).enumerate() {
        *x5 = xi + h * (0..7).map(|j| B5[j] * b.k[j][i]).sum::<f64>();
        let e = h * (0..7).map(|j| (B5[j] - B4[j]) * b.k[j][i]).sum::<f64>();
        let scale = atol + rtol * xi.abs().max(x5.abs());
        err = err.max((e / scale).abs());
    }
    Ok(err)
}

impl Driver<'_, '_, '_, '_> {
    /// Dormand–Prince 5(4) with error control `(rtol, atol)` and largest step `h_max`,
    /// restarted at every break and landing on every output instant.
    fn dopri5(&mut self, x: &mut [f64], (rtol, atol, h_max): (f64, f64, f64)) -> Result<(), Stop> {
        let n = x.len();
        let mut b = Stages {
            k: vec![vec![0.0; n]; 7],
            tmp: vec![0.0; n],
            x5: vec![0.0; n],
        };
        let (mut t, mut h) = (0.0, h_max.min(1e-3));
        while t < self.settings.t_end - self.tol {
            let piece_end = self.next_break;
            self.st.set_regimes(0.5 * (t + piece_end));
            let mut fresh = true;
            while t < piece_end - self.tol {
                if fresh {
                    self.eval_observe(t, x, false, |st| st.f(t, x, &mut b.k[0]))?;
                }
                self.check_interrupt(t)?;
                let target = piece_end.min(self.next_out());
                let clipped = target - t < h.min(h_max);
                let h_try = if clipped { target - t } else { h.min(h_max) };
                let err = dp_step(&mut self.st, t, x, h_try, &mut b, (rtol, atol))?;
                let factor = (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
                fresh = err <= 1.0;
                if fresh {
                    t = if clipped { target } else { t + h_try };
                    x.copy_from_slice(&b.x5);
                    self.run.steps += 1;
                    h = if clipped && factor >= 1.0 {
                        h.max(h_try * factor)
                    } else {
                        h_try * factor
                    };
                } else {
                    self.run.rejected += 1;
                    h = h_try * factor;
                }
            }
            t = piece_end;
            self.pass_break(t);
        }
        self.eval_observe(t, x, true, |st| st.f(t, x, &mut b.k[0]))
    }
}
