//! Closed-loop simulation: the formation as one ODE, integrated by classical RK4 with a
//! fixed step or by Dormand–Prince 5(4) with step-size control, restarted at every fault
//! switch. The fault regime is held over a step (steps never straddle a switch); the
//! time-varying fault values are evaluated at each stage's own time.
//!
//! A run stops at the first non-finite value or domain violation and says when, which
//! robot and which signal; the trace recorded so far is kept.
//!
//! ```
//! use aftc_core::{program::{Interp, Program}, sim::{Integrator, Settings, simulate}, spec::Spec};
//! let spec = Spec::default_spec().unwrap();
//! let model = Interp::new(Program::new(&spec).unwrap());
//! let params = spec.param_table(None, &[]).unwrap();
//! let settings = Settings { t_end: 0.05, ..Settings::from_spec(&spec) };
//! let run = simulate(&spec, &model, &params.values, &settings, &mut |_| {}).unwrap();
//! assert!(run.stop.is_none());
//! assert_eq!(run.trace.rows(), 6);
//! ```

mod closed_loop;
mod faults;
mod integrate;
mod lane_margins;
mod lanes;
mod layout;
mod observe;

/// The paper's formation for unit tests of the simulator: its spec, its program on the
/// interpreter, its layout, formation and parameters.
#[cfg(test)]
struct Paper {
    spec: Spec,
    model: crate::program::Interp,
    layout: Layout,
    formation: Formation,
    params: Vec<Vec<f64>>,
}

#[cfg(test)]
impl Paper {
    fn new() -> Paper {
        let spec = Spec::default_spec().unwrap();
        let prog = Program::new(&spec).unwrap();
        Paper {
            model: crate::program::Interp::new(prog.clone()),
            layout: Layout::new(&spec, &prog),
            formation: Formation::from_spec(&spec),
            params: spec.param_table(None, &[]).unwrap().values,
            spec,
        }
    }

    /// The spec's own fault schedule on the interpreter.
    fn faults(&self) -> SpecFaults<'_> {
        SpecFaults {
            faults: &self.spec.faults,
            model: &self.model,
        }
    }
}

pub use closed_loop::{FaultSource, Formation, Loop, Scratch, SpecFaults, Stop, StopKind};
pub use faults::next_switch;
pub use layout::{Check, Layout, Source};
pub use observe::{
    Envelope, Extreme, Margin, Observer, Range, Summary, Trace, write_csv_header, write_csv_rows,
};

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::program::{Program, Role};
use crate::rt::Model;
use crate::spec::Spec;

/// The integration method (in `summary.json` as `{"method": "rk4", "dt": …}`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "method", rename_all = "lowercase")]
pub enum Integrator {
    /// Classical fourth-order Runge–Kutta with a fixed step `dt` (seconds).
    Rk4 {
        /// Step, seconds.
        dt: f64,
    },
    /// Dormand–Prince 5(4) with error control, restarted at every fault switch.
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Largest step, seconds.
        h_max: f64,
    },
}

/// The settings of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Horizon, seconds.
    pub t_end: f64,
    /// Integration method.
    pub integrator: Integrator,
    /// Evaluate the robots four at a time in SIMD lanes ([`crate::rt::Lanes`]: faster, a
    /// few units in the last place per evaluation from the scalar `f64` path, which is the
    /// reference) instead of one by one: all robots together when every export is a plant
    /// state, else the robots of each rank.
    pub lanes: bool,
    /// Whether the summary records the ranges of the actuator signals and of the
    /// controller states ([`Summary::outputs`], [`Summary::states`]) at every step; a
    /// campaign, which reports margins only, leaves them out.
    pub ranges: bool,
    /// Interval between trace rows, seconds.
    pub output: f64,
    /// Errors after this time count as "after the transient", seconds.
    pub transient: f64,
    /// Per-robot names recorded in the trace.
    pub trace: Vec<String>,
    /// Per-robot names whose smallest and largest value over the accepted steps between
    /// two trace rows are recorded ([`Envelope`]): signals that change faster than the
    /// trace samples them (the actuator signals chatter).
    pub envelope: Vec<String>,
    /// Raised from outside (e.g. on SIGINT), ends the run before its next step with
    /// [`StopKind::Interrupted`]; shared by the clones of these settings.
    pub interrupt: Interrupt,
}

/// A flag that asks running simulations to stop: cheap to check at every step, shared by
/// its clones (every variant of a sweep, every run of a campaign).
#[derive(Clone, Debug, Default)]
pub struct Interrupt(Arc<AtomicBool>);

impl Interrupt {
    /// Asks every run holding this flag (or a clone of it) to stop.
    pub fn raise(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether the flag was raised.
    #[must_use]
    pub fn is_raised(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Two settings are equal whatever their interrupt flags.
impl PartialEq for Interrupt {
    fn eq(&self, _: &Interrupt) -> bool {
        true
    }
}

impl Settings {
    /// The defaults of the spec's `[simulation]` section (RK4). The trace records the
    /// section's names and, for each of them that has a domain or a bound, its ends
    /// (`z_l_bound_lo`, `z_l_bound_hi`, …); the envelope records the controller's outputs
    /// (the actuator signals).
    #[must_use]
    pub fn from_spec(spec: &Spec) -> Settings {
        let d = &spec.simulation;
        let mut trace = d.trace.clone();
        let defs = spec
            .controller
            .signals
            .iter()
            .chain(spec.plant.signals.iter());
        for def in defs.filter(|def| d.trace.contains(&def.name)) {
            let ends = [
                (&def.domain, Role::DomainLo, Role::DomainHi),
                (&def.bound, Role::BoundLo, Role::BoundHi),
            ];
            for (b, lo, hi) in ends {
                if b.is_some() {
                    trace.extend([lo.field(&def.name), hi.field(&def.name)]);
                }
            }
        }
        Settings {
            t_end: d.t_end,
            integrator: Integrator::Rk4 { dt: d.dt },
            lanes: false,
            ranges: true,
            output: d.output,
            transient: d.transient,
            trace,
            envelope: spec
                .controller
                .outputs
                .iter()
                .map(|o| o.name.clone())
                .collect(),
            interrupt: Interrupt::default(),
        }
    }
}

/// A finished (or stopped) run.
#[derive(Clone, Debug)]
pub struct Run {
    /// The trace up to the end or the stop.
    pub trace: Trace,
    /// The envelope of the settings' `envelope` signals, one bin per trace row.
    pub envelope: Envelope,
    /// The summary up to the end or the stop.
    pub summary: Summary,
    /// Why the run stopped early, if it did.
    pub stop: Option<Stop>,
    /// The final time reached, seconds.
    pub t: f64,
    /// The state at `t` (robots in formation order, plant then controller states).
    pub x: Vec<f64>,
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps (adaptive method only).
    pub rejected: usize,
    /// Evaluations of the closed loop's derivative.
    pub evals: usize,
    /// Evaluations of a group of robots in lanes done again by the scalar kernel, robot by
    /// robot, because a lane was not finite (`wide` outside its accurate domain, or a value
    /// that is not finite at all); 0 without lanes.
    pub scalar_fallbacks: usize,
    /// RK4 steps in lanes taken again on the robots' rows, because the state in lanes came
    /// out not finite.
    pub steps_retaken: usize,
}

/// Errors found before a run starts.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The model was built from another spec (or another version of it).
    #[error(
        "the model does not match the spec (fingerprints {model:#x} and {spec:#x}): rebuild it from this spec"
    )]
    Fingerprint {
        /// The model's fingerprint.
        model: u64,
        /// The spec's program's fingerprint.
        spec: u64,
    },
    /// A setting is out of range.
    #[error("{0}")]
    Setting(String),
    /// The spec does not lower into a program.
    #[error(transparent)]
    Program(#[from] crate::program::ProgramError),
    /// The initial state is outside a domain or bound, or not finite.
    #[error("the initial state is not admissible: {0}")]
    Initial(String),
    /// The spec has no states (e.g. a spec of claims only).
    #[error(
        "`{0}` has no plant or controller states: there is nothing to simulate (a spec of claims only is for `aftc verify`)"
    )]
    NoStates(String),
}

/// What the caller sees of a run while it integrates: every trace row as it is recorded.
///
/// Any `FnMut(f64)` is a watch that is told the time of each row (a progress bar);
/// a watch that keeps the rows can write the outputs while the run goes on.
pub trait Watch {
    /// The run recorded a trace row and closed an envelope bin: the last row of `trace`
    /// ([`Trace::last_row`]) and the last bin of `envelope` are new.
    fn row(&mut self, trace: &Trace, envelope: &Envelope);
}

impl<F: FnMut(f64)> Watch for F {
    fn row(&mut self, trace: &Trace, _: &Envelope) {
        self(trace.last_row()[0]);
    }
}

/// Simulates the spec's formation with its own fault schedule.
///
/// # Errors
/// [`SimError`] for a mismatched model, bad settings or an inadmissible initial state.
pub fn simulate(
    spec: &Spec,
    model: &(dyn Model + Sync),
    params: &[Vec<f64>],
    settings: &Settings,
    watch: &mut dyn Watch,
) -> Result<Run, SimError> {
    let prog = Program::new(spec)?;
    let faults = SpecFaults {
        faults: &spec.faults,
        model,
    };
    let formation = Formation::from_spec(spec);
    simulate_with(
        spec, &prog, model, &formation, params, &faults, settings, watch,
    )
}

/// Simulates any formation with any fault source.
///
/// # Errors
/// [`SimError`] for a mismatched model, bad settings or an inadmissible initial state.
#[allow(clippy::too_many_arguments)]
pub fn simulate_with(
    spec: &Spec,
    prog: &Program,
    model: &(dyn Model + Sync),
    formation: &Formation,
    params: &[Vec<f64>],
    faults: &dyn FaultSource,
    settings: &Settings,
    watch: &mut dyn Watch,
) -> Result<Run, SimError> {
    if model.fingerprint() != prog.fingerprint() {
        return Err(SimError::Fingerprint {
            model: model.fingerprint(),
            spec: prog.fingerprint(),
        });
    }
    if spec.plant.states.is_empty() && spec.controller.states.is_empty() {
        return Err(SimError::NoStates(spec.name.clone()));
    }
    check_settings(settings, formation, params)?;
    let layout = Layout::new(spec, prog);
    let lp = Loop::new(model, &layout, formation, params, faults, settings.lanes);
    let mut obs = Observer::new(
        &layout,
        &formation.robots,
        &settings.trace,
        settings.transient,
        settings.ranges,
    )
    .and_then(|o| o.with_envelope(&settings.envelope))
    .map_err(SimError::Setting)?;
    let mut run = integrate::run(&lp, settings, &mut obs, watch)?;
    (run.trace, run.envelope, run.summary) = obs.into_parts();
    Ok(run)
}

/// Whether RK4 steps of `dt` seconds land on every output instant (`output` seconds apart):
/// `output` must be a whole number of steps, else the steps would be cut short to reach each
/// instant and the run would not be the fixed-step method it says.
///
/// # Errors
/// A message saying why, with steps that fit.
pub fn rk4_step_fits(dt: f64, output: f64) -> Result<(), String> {
    let k = output / dt;
    if k >= 1.0 - 1e-9 && (k - k.round()).abs() <= 1e-9 * k {
        return Ok(());
    }
    let fit = |k: f64| output / k;
    let hint = match k < 1.0 {
        true => format!("at most the output interval, e.g. {}", fit(1.0)),
        false => format!(
            "output/k for a whole k, e.g. {} or {}",
            fit(k.ceil()),
            fit(k.ceil() + 1.0)
        ),
    };
    Err(format!(
        "the output interval, {output} s, is {k:.4} steps, not a whole number of them: the \
         steps would be cut to land on each output instant; use {hint}"
    ))
}

fn check_settings(s: &Settings, f: &Formation, params: &[Vec<f64>]) -> Result<(), SimError> {
    let bad = |m: String| Err(SimError::Setting(m));
    if !(s.t_end > 0.0 && s.t_end.is_finite()) {
        return bad(format!(
            "the horizon must be positive, found t_end = {}",
            s.t_end
        ));
    }
    if s.output.is_nan() || s.output <= 0.0 {
        return bad(format!(
            "the output interval must be positive, found {}",
            s.output
        ));
    }
    match s.integrator {
        Integrator::Rk4 { dt } if !(dt > 0.0 && dt <= s.t_end) => bad(format!(
            "dt must be positive and at most t_end, found dt = {dt}"
        )),
        Integrator::Dopri5 { rtol, atol, h_max } if !(rtol > 0.0 && atol > 0.0 && h_max > 0.0) => {
            bad(format!(
                "tolerances and h_max must be positive, found rtol = {rtol}, atol = {atol}, h_max = {h_max}"
            ))
        }
        _ if params.len() != f.robots.len() => bad(format!(
            "{} robots but {} parameter rows",
            f.robots.len(),
            params.len()
        )),
        Integrator::Rk4 { dt } => {
            rk4_step_fits(dt, s.output).or_else(|e| bad(format!("dt = {dt}: {e}")))
        }
        Integrator::Dopri5 { .. } => Ok(()),
    }
}
