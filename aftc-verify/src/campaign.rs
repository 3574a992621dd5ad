//! Monte Carlo fault campaigns: random fault schedules (switch times with a minimum dwell,
//! constant effectiveness `ρ ∈ [ρ_min, 1]` and offsets `|ζ| ≤ ζ_max` per window) and random
//! initial poses inside the constraints, run in parallel, reported as the fraction of runs
//! that keep every constraint, the worst margins, and the seeds of the failures.
//!
//! Every run is a pure function of its seed (and the campaign's settings), so a run can be
//! replayed alone (`aftc simulate --replay SEED`), and a campaign can be split into shards
//! (`--shard k/n`: runs `i` with `i mod n = k - 1`) whose reports merge into the report one
//! machine gives.

use crate::models::{Engine, model_of};
use aftc_core::program::Program;
use aftc_core::rt::{Block, Model, SizeError};
use aftc_core::sim::{
    FaultSource, Formation, Integrator, Interrupt, Run, Settings, StopKind, simulate_with,
};
use aftc_core::spec::Spec;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

/// Seeds in JSON: written as hex strings (`"0x00c0ffee…"`: a u64 above 2^53 as a JSON
/// number is rounded by most readers), read from such a string, a decimal string or a
/// number.
pub mod seed_text {
    use serde::{Deserialize, Deserializer, Serializer};

    /// `seed` as `0x` and 16 hex digits.
    #[must_use]
    pub fn format(seed: u64) -> String {
        format!("{seed:#018x}")
    }

    /// A seed written in hex (`0x…`) or decimal.
    ///
    /// # Errors
    /// When the text is neither.
    pub fn parse(s: &str) -> Result<u64, String> {
        let s = s.trim();
        match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
            Some(h) => u64::from_str_radix(h, 16),
            None => s.parse(),
        }
        .map_err(|e| format!("`{s}` is not a seed (a u64 in hex, 0x…, or decimal): {e}"))
    }

    /// Serializes a seed as its hex string.
    ///
    /// # Errors
    /// Those of the serializer.
    pub fn serialize<S: Serializer>(seed: &u64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format(*seed))
    }

    /// Reads a seed from a hex or decimal string, or a JSON number.
    ///
    /// # Errors
    /// When the value is none of these.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Text {
            Number(u64),
            String(String),
        }
        match Text::deserialize(d)? {
            Text::Number(n) => Ok(n),
            Text::String(s) => parse(&s).map_err(serde::de::Error::custom),
        }
    }
}

/// What a campaign draws, and how long each run is.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CampaignSettings {
    /// Number of runs.
    pub runs: usize,
    /// The campaign's seed; run `i` has seed `run_seed(seed, i)`.
    #[serde(with = "seed_text")]
    pub seed: u64,
    /// Horizon of each run, seconds.
    pub t_end: f64,
    /// Smallest remaining effectiveness of a multiplicative channel (healthy value 1).
    pub rho_min: f64,
    /// Largest |offset| of an additive channel (healthy value 0).
    pub zeta_max: f64,
    /// Shortest time between two switches, seconds (each dwell is in `[dwell, 3 dwell]`).
    pub dwell: f64,
    /// Largest perturbation of each initial position (m) and heading (rad/4).
    pub pose_jitter: f64,
    /// Smallest relative margin of every bound at `t = 0`: drawn poses closer to a
    /// constraint than this fraction of its interval are drawn again.
    pub initial_margin: f64,
    /// The spec's mode every run uses (`None`: the parameters as written).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<String>,
    /// Whether every run evaluates its robots four at a time in SIMD lanes (`--lanes`)
    /// instead of one by one in `f64` (the reference).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub lanes: bool,
}

/// One fault window of one robot: from `from` to `to`, channel values `values`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DrawnWindow {
    /// Start, seconds.
    pub from: f64,
    /// End, seconds.
    pub to: f64,
    /// One value per fault channel.
    pub values: Vec<f64>,
}

/// The grid every drawn switch time is on, seconds (`draw_windows` rounds to it).
pub const SWITCH_GRID: f64 = 1e-3;

impl CampaignSettings {
    /// Checks every setting before any run ([`CampaignSettings::check_ranges`], the mode),
    /// and draws
    /// the first run, so that a pose jitter or initial margin that admits no initial pose
    /// is reported here, not as 100 % failed runs.
    ///
    /// # Errors
    /// The first setting out of range, or why the first run cannot be drawn.
    pub fn check(&self, spec: &Spec) -> Result<(), String> {
        self.check_ranges()?;
        if spec.plant.states.is_empty() && spec.controller.states.is_empty() {
            return Err(aftc_core::sim::SimError::NoStates(spec.name.clone()).to_string());
        }
        let pose = ["x0", "y0", "theta0"]
            .iter()
            .any(|p| spec.param_index(p).is_some());
        if spec.faults.channels.is_empty() && !pose {
            return Err(format!(
                "`{}` has no fault channels and no initial pose (`x0`, `y0`, `theta0`) to draw: every run of a campaign would be the same run (use `aftc simulate`)",
                spec.name
            ));
        }
        crate::simulate::check_mode(spec, self.mode.as_deref())?;
        draw_seed(&Lowered::new(spec)?, self, run_seed(self.seed, 0))
            .map(|_| ())
            .map_err(|e| {
                format!(
                    "--pose-jitter {} with --initial-margin {}: run 0 has {e}; lower either",
                    self.pose_jitter, self.initial_margin
                )
            })
    }

    /// Checks that every setting is in its range: each error names the command-line
    /// flag and the range.
    ///
    /// # Errors
    /// The first setting out of range.
    pub fn check_ranges(&self) -> Result<(), String> {
        let bad =
            |flag: &str, range: &str, v: f64| Err(format!("--{flag} must be {range}, found {v}"));
        if self.runs == 0 {
            return Err("--runs must be at least 1, found 0".into());
        }
        if !(self.t_end > 0.0 && self.t_end.is_finite()) {
            return bad("t-end", "positive and finite (seconds)", self.t_end);
        }
        if !(self.rho_min > 0.0 && self.rho_min <= 1.0) {
            return bad(
                "rho-min",
                "in (0, 1] (the remaining effectiveness of a channel; 1 is healthy)",
                self.rho_min,
            );
        }
        if !(self.zeta_max >= 0.0 && self.zeta_max.is_finite()) {
            return bad("zeta-max", "at least 0 and finite", self.zeta_max);
        }
        if !(self.dwell >= SWITCH_GRID && self.dwell.is_finite()) {
            return bad(
                "dwell",
                "at least 0.001 (the 1-ms grid of the switch times) and finite (seconds)",
                self.dwell,
            );
        }
        if !(self.pose_jitter >= 0.0 && self.pose_jitter.is_finite()) {
            return bad("pose-jitter", "at least 0 and finite (m)", self.pose_jitter);
        }
        if !(self.initial_margin >= 0.0 && self.initial_margin < 0.5) {
            return bad(
                "initial-margin",
                "in [0, 0.5) (a relative margin is at most 0.5, at the middle of the interval)",
                self.initial_margin,
            );
        }
        Ok(())
    }
}

/// The random part of one run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Draw {
    /// The run's seed.
    #[serde(with = "seed_text")]
    pub seed: u64,
    /// Fault windows per robot.
    pub windows: Vec<Vec<DrawnWindow>>,
    /// `--set` overrides of the initial pose parameters (`x0@1`, …).
    pub sets: Vec<(String, f64)>,
}

/// The seed of run `i` of a campaign seeded `seed` (SplitMix64 of both).
#[must_use]
pub fn run_seed(seed: u64, i: usize) -> u64 {
    let mut z = seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Fault windows of one robot, alternating healthy and faulty dwells, on the 1-ms grid.
fn draw_windows(s: &CampaignSettings, rng: &mut Pcg64Mcg, healthy: &[f64]) -> Vec<DrawnWindow> {
    let grid = |t: f64| (t * 1000.0).round() / 1000.0;
    let mut out = Vec::new();
    let mut t = grid(rng.random_range(s.dwell..3.0 * s.dwell));
    while t < s.t_end {
        let to = grid(t + rng.random_range(s.dwell..3.0 * s.dwell));
        let values = healthy
            .iter()
            .map(|&h| {
                if h == 1.0 {
                    rng.random_range(s.rho_min..=1.0)
                } else {
                    h + rng.random_range(-s.zeta_max..=s.zeta_max)
                }
            })
            .collect();
        out.push(DrawnWindow {
            from: t,
            to: to.min(s.t_end),
            values,
        });
        t = grid(to + rng.random_range(s.dwell..3.0 * s.dwell));
    }
    out
}

/// Initial-pose overrides: the spec's poses perturbed by up to `pose_jitter`.
fn draw_poses(
    spec: &Spec,
    s: &CampaignSettings,
    rng: &mut Pcg64Mcg,
    base: &[Vec<f64>],
) -> Vec<(String, f64)> {
    let mut sets = Vec::new();
    for (f, &r) in spec.followers.iter().enumerate() {
        for (name, scale) in [("x0", 1.0), ("y0", 1.0), ("theta0", 0.25)] {
            let Some(k) = spec.param_index(name) else {
                continue;
            };
            sets.push((
                format!("{name}@{r}"),
                base[f][k] + scale * rng.random_range(-s.pose_jitter..=s.pose_jitter),
            ));
        }
    }
    sets
}

/// Attempts at drawing an admissible initial pose before a run is given up.
const POSE_ATTEMPTS: usize = 100;

/// Draws run `seed`: fault windows for every robot, then perturbed initial poses until
/// `admissible` accepts them (at most [`POSE_ATTEMPTS`] times).
fn draw(
    spec: &Spec,
    s: &CampaignSettings,
    seed: u64,
    healthy: &[f64],
    admissible: &dyn Fn(&Draw) -> bool,
) -> Result<Draw, String> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let windows = spec
        .followers
        .iter()
        .map(|_| draw_windows(s, &mut rng, healthy))
        .collect();
    let base = spec
        .param_table(s.mode.as_deref(), &[])
        .map_err(|e| e.to_string())?
        .values;
    let mut d = Draw {
        seed,
        windows,
        sets: Vec::new(),
    };
    for _ in 0..POSE_ATTEMPTS {
        d.sets = draw_poses(spec, s, &mut rng, &base);
        if admissible(&d) {
            return Ok(d);
        }
    }
    Err(format!(
        "no initial pose with a relative margin of {} in {POSE_ATTEMPTS} draws",
        s.initial_margin
    ))
}

/// Whether draw `d` starts with every bound's relative margin at least `initial_margin`.
fn admissible(l: &Lowered<'_>, s: &CampaignSettings, d: &Draw) -> bool {
    let mut first = run_settings(l.spec, s, false);
    // One step (at least the 1-ms switch grid): the initial state is checked and observed.
    first.t_end = match first.integrator {
        Integrator::Rk4 { dt } => dt.max(SWITCH_GRID),
        Integrator::Dopri5 { .. } => SWITCH_GRID,
    };
    run_draw(l, s.mode.as_deref(), &first, d).is_ok_and(|r| {
        r.summary
            .margins
            .iter()
            .all(|m| m.relative >= s.initial_margin)
    })
}

/// A drawn schedule as a fault source.
pub struct DrawnFaults<'a> {
    /// The windows of each robot.
    pub windows: &'a [Vec<DrawnWindow>],
    /// The model (for the healthy values, through its `faults` block at regime 0).
    pub model: &'a (dyn Model + Sync),
}

impl FaultSource for DrawnFaults<'_> {
    fn next_switch(&self, t: f64) -> Option<f64> {
        self.windows
            .iter()
            .filter_map(|ws| {
                let k = ws.partition_point(|w| w.to <= t);
                let w = ws.get(k)?;
                Some(if w.from > t { w.from } else { w.to })
            })
            .min_by(f64::total_cmp)
    }
    fn regime(&self, robot: usize, t: f64) -> usize {
        self.windows[robot]
            .iter()
            .position(|w| w.from <= t && t < w.to)
            .map_or(0, |k| k + 1)
    }
    fn spec_regime(&self, _: usize, regime: usize) -> Option<usize> {
        (regime == 0).then_some(0)
    }
    /// A window's channels are its drawn values, constant over the window (regime 0, the
    /// healthy one, is the spec's: the kernel computes it).
    fn channels_vary_in_time(&self) -> bool {
        false
    }
    fn channels(
        &self,
        robot: usize,
        t: f64,
        regime: usize,
        params: &[f64],
        out: &mut [f64],
    ) -> Result<(), SizeError> {
        match regime
            .checked_sub(1)
            .and_then(|k| self.windows[robot].get(k))
        {
            Some(w) => {
                out.copy_from_slice(&w.values);
                Ok(())
            }
            None => self.model.eval(Block::Faults, params, &[t, 0.0], out),
        }
    }
}

/// The outcome of one run of a campaign.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunResult {
    /// Index in the campaign.
    pub index: usize,
    /// Seed (replay with `aftc simulate --replay SEED`).
    #[serde(with = "seed_text")]
    pub seed: u64,
    /// Whether every domain and bound was kept and the run completed.
    pub kept: bool,
    /// Why it stopped early, if it did.
    pub stop: Option<String>,
    /// The smallest margin relative to its interval, over every domain and bound of
    /// every robot, the evaluation that stopped the run included: negative when a
    /// constraint was broken; `None` when no margin was measured (the run could not
    /// start, or a value became non-finite before any margin broke).
    pub worst_relative_margin: Option<f64>,
    /// Which signal and robot had it.
    pub worst_at: String,
    /// The time it occurred, seconds.
    pub worst_t: Option<f64>,
}

/// The settings of one run of a campaign: the spec's RK4 run to the campaign's horizon,
/// with the trace, envelope and ranges of a replay, or none of them (a campaign reports
/// the margins only).
#[must_use]
pub fn run_settings(spec: &Spec, s: &CampaignSettings, trace: bool) -> Settings {
    let full = Settings::from_spec(spec);
    Settings {
        t_end: s.t_end,
        trace: if trace {
            full.trace.clone()
        } else {
            Vec::new()
        },
        envelope: if trace {
            full.envelope.clone()
        } else {
            Vec::new()
        },
        lanes: s.lanes,
        ranges: trace,
        ..full
    }
}

/// Runs one drawn run with `settings` (from [`run_settings`]); `Err` when it cannot start
/// (e.g. an inadmissible drawn pose).
///
/// # Errors
/// A message naming what could not start.
pub fn run_draw(
    l: &Lowered<'_>,
    mode: Option<&str>,
    settings: &Settings,
    d: &Draw,
) -> Result<Run, String> {
    let params = l
        .spec
        .param_table(mode, &d.sets)
        .map_err(|e| e.to_string())?;
    let faults = DrawnFaults {
        windows: &d.windows,
        model: l.model.as_ref(),
    };
    simulate_with(
        l.spec,
        &l.prog,
        l.model.as_ref(),
        &l.formation,
        &params.values,
        &faults,
        settings,
        &mut |_| {},
    )
    .map_err(|e| e.to_string())
}

/// A spec lowered once for every run of a campaign: its program, the model that runs it,
/// its formation and the healthy values of its fault channels.
pub struct Lowered<'s> {
    spec: &'s Spec,
    prog: Program,
    model: Box<dyn Model + Sync>,
    /// Which implementation runs the spec.
    pub engine: Engine,
    formation: Formation,
    healthy: Vec<f64>,
}

impl<'s> Lowered<'s> {
    /// Lowers `spec`.
    ///
    /// # Errors
    /// When the spec does not lower into a program, or its fault channels cannot be
    /// evaluated.
    pub fn new(spec: &'s Spec) -> Result<Lowered<'s>, String> {
        let prog = Program::new(spec).map_err(|e| e.to_string())?;
        let (model, engine) = model_of(&prog);
        let healthy = healthy(spec, model.as_ref())?;
        Ok(Lowered {
            spec,
            prog,
            model,
            engine,
            formation: Formation::from_spec(spec),
            healthy,
        })
    }
}

/// The result of a run, summarised.
#[must_use]
pub fn summarise(index: usize, seed: u64, run: &Run) -> RunResult {
    let worst = run
        .summary
        .margins
        .iter()
        .filter(|m| !m.relative.is_nan())
        .min_by(|a, b| a.relative.total_cmp(&b.relative));
    RunResult {
        index,
        seed,
        kept: run.stop.is_none() && run.summary.margins.iter().all(|m| m.kept),
        stop: run.stop.as_ref().map(ToString::to_string),
        worst_relative_margin: worst.map(|m| m.relative),
        worst_at: worst.map_or(String::new(), |m| {
            format!("{} {} of robot {}", m.signal, m.kind, m.robot)
        }),
        worst_t: worst.map(|m| m.tightest.t),
    }
}

/// The healthy channel values (regime 0 at t = 0) of the first follower.
fn healthy(spec: &Spec, model: &dyn Model) -> Result<Vec<f64>, String> {
    let p = spec.param_table(None, &[]).map_err(|e| e.to_string())?;
    let mut out = vec![0.0; spec.faults.channels.len()];
    model
        .eval(Block::Faults, &p.values[0], &[0.0, 0.0], &mut out)
        .map_err(|e| format!("{e:?}"))?;
    Ok(out)
}

/// Draws run `seed` of a campaign with settings `s` (what `--replay` does).
///
/// # Errors
/// When the spec's fault channels cannot be evaluated, or no admissible pose is found.
pub fn draw_seed(l: &Lowered<'_>, s: &CampaignSettings, seed: u64) -> Result<Draw, String> {
    draw(l.spec, s, seed, &l.healthy, &|d| admissible(l, s, d))
}

/// A campaign's report (one machine, one shard, or merged shards).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Report {
    /// The spec's name.
    pub spec: String,
    /// The settings.
    pub settings: CampaignSettings,
    /// Which shards it holds (`[k, n]` pairs; `[[1, 1]]` for a whole campaign).
    pub shards: Vec<[usize; 2]>,
    /// Whether the campaign was interrupted: `runs` then holds the runs that finished.
    #[serde(default)]
    pub interrupted: bool,
    /// The runs, by index.
    pub runs: Vec<RunResult>,
}

impl Report {
    /// Fraction of the runs that kept every constraint.
    #[must_use]
    pub fn kept_fraction(&self) -> f64 {
        self.runs.iter().filter(|r| r.kept).count() as f64 / self.runs.len().max(1) as f64
    }

    /// Seeds of the runs that did not keep every constraint.
    #[must_use]
    pub fn failures(&self) -> Vec<u64> {
        self.runs
            .iter()
            .filter(|r| !r.kept)
            .map(|r| r.seed)
            .collect()
    }
}

/// One run of a campaign from its index; `None` when it was interrupted.
fn one_run(l: &Lowered<'_>, s: &CampaignSettings, i: usize, stop: &Interrupt) -> Option<RunResult> {
    let seed = run_seed(s.seed, i);
    let settings = Settings {
        interrupt: stop.clone(),
        ..run_settings(l.spec, s, false)
    };
    let run = draw_seed(l, s, seed).and_then(|d| run_draw(l, s.mode.as_deref(), &settings, &d));
    match run {
        Ok(run)
            if run
                .stop
                .as_ref()
                .is_some_and(|x| x.kind == StopKind::Interrupted) =>
        {
            None
        }
        Ok(run) => Some(summarise(i, seed, &run)),
        Err(_) if stop.is_raised() => None,
        Err(e) => Some(RunResult {
            index: i,
            seed,
            kept: false,
            stop: Some(e),
            worst_relative_margin: None,
            worst_at: String::new(),
            worst_t: None,
        }),
    }
}

/// Runs shard `k` of `n` (1-based) of a campaign in parallel; `progress` is called after
/// each run. When `stop` is raised, the runs under way end and are left out, no new run
/// starts, and the report (marked `interrupted`) holds the runs that finished.
///
/// # Errors
/// When the spec's model cannot be built.
pub fn run(
    spec: &Spec,
    s: &CampaignSettings,
    (k, n): (usize, usize),
    progress: &(dyn Fn() + Sync),
    stop: &Interrupt,
) -> Result<Report, String> {
    let lowered = Lowered::new(spec)?;
    let mine: Vec<usize> = (0..s.runs).filter(|i| i % n == k - 1).collect();
    let runs: Vec<RunResult> = mine
        .par_iter()
        .filter_map(|&i| {
            if stop.is_raised() {
                return None;
            }
            let r = one_run(&lowered, s, i, stop);
            progress();
            r
        })
        .collect();
    Ok(Report {
        spec: spec.name.clone(),
        settings: s.clone(),
        shards: vec![[k, n]],
        interrupted: runs.len() < mine.len(),
        runs,
    })
}

/// Merges shard reports into one, checking they are shards of the same campaign.
///
/// # Errors
/// When the reports are of different campaigns, one was interrupted, or shards overlap or
/// are missing.
pub fn merge(parts: Vec<Report>) -> Result<Report, String> {
    let first = parts.first().ok_or("nothing to merge")?.clone();
    let mut runs = Vec::new();
    let mut shards = Vec::new();
    for p in parts {
        if p.settings != first.settings || p.spec != first.spec {
            return Err(
                "the reports are not shards of one campaign (different spec or settings)".into(),
            );
        }
        if p.interrupted {
            return Err(format!(
                "shard {:?} was interrupted ({} runs finished): run it again",
                p.shards,
                p.runs.len()
            ));
        }
        shards.extend(p.shards);
        runs.extend(p.runs);
    }
    runs.sort_by_key(|r: &RunResult| r.index);
    if runs.windows(2).any(|w| w[0].index == w[1].index) || runs.len() != first.settings.runs {
        return Err(format!(
            "the shards hold {} runs of {} (overlapping or missing shards: {shards:?})",
            runs.len(),
            first.settings.runs
        ));
    }
    // Every run is there exactly once: the merge is the whole campaign.
    Ok(Report {
        spec: first.spec,
        settings: first.settings,
        shards: vec![[1, 1]],
        interrupted: false,
        runs,
    })
}
