//! The `simulate` command's work: variants (a mode, `--set` overrides, a sweep) run in
//! parallel on the generated model where it matches the spec, each written out as a CSV
//! trace, a CSV envelope of the fast signals and a JSON summary that says what was run
//! (spec file and hash, aftc version, command line, mode, overrides, integrator).

use crate::models::{Engine, model_for};
use crate::stream::{ByColumn, by_column as by_column_of, written_while_running};
use aftc_core::sim::{Integrator, Run, Settings, Stop, StopKind, simulate};
use aftc_core::spec::{OverrideError, Spec, Study};
use rayon::prelude::*;
use sha2::Digest;
use std::path::{Path, PathBuf};

/// A parameter override: `name` (every follower) or `name@robot`, and its value.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Set {
    /// `name` or `name@robot`.
    pub name: String,
    /// The value.
    pub value: f64,
}

/// One run of a study.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Variant {
    /// How the run is named in files, messages and summaries (e.g. `s_hi_l=0.8`).
    pub label: String,
    /// Every override of the run: the `--set` ones, then the sweep's.
    pub sets: Vec<Set>,
    /// For a sweep: the swept names and this run's value.
    pub swept: Option<(Vec<String>, f64)>,
}

/// Parses `name=value` (`name` may be `name@robot`).
///
/// # Errors
/// When the text is not `name=number`.
pub fn parse_set(s: &str) -> Result<(String, f64), String> {
    let (n, v) = s
        .split_once('=')
        .ok_or_else(|| format!("expected name=value, found `{s}`"))?;
    let v: f64 = v
        .trim()
        .parse()
        .map_err(|_| format!("`{v}` in `{s}` is not a number"))?;
    Ok((n.trim().to_string(), v))
}

/// Parses `name=v1,v2,…` (or `a+b=v1,v2,…` to set several parameters together) into the
/// names and the values.
///
/// # Errors
/// When the text is not of that form, or repeats a value or a name.
pub fn parse_sweep(s: &str) -> Result<(Vec<String>, Vec<f64>), String> {
    let (names, vals) = s
        .split_once('=')
        .ok_or_else(|| format!("--sweep: expected name=v1,v2,…, found `{s}`"))?;
    let names: Vec<String> = names.split('+').map(|n| n.trim().to_string()).collect();
    let mut values: Vec<f64> = Vec::new();
    for v in vals.split(',') {
        let x: f64 = v
            .trim()
            .parse()
            .map_err(|_| format!("--sweep: `{v}` in `{s}` is not a number"))?;
        if values.contains(&x) {
            return Err(format!("--sweep `{s}` gives the value {x} twice"));
        }
        values.push(x);
    }
    if let Some(n) = names
        .iter()
        .enumerate()
        .find_map(|(i, n)| names[..i].contains(n).then_some(n))
    {
        return Err(format!("--sweep `{s}` names `{n}` twice"));
    }
    Ok((names, values))
}

/// Checks overrides against the spec: each names a parameter, and `name@k` a follower
/// `k` of the formation.
///
/// # Errors
/// A message naming the override and what is wrong with it.
pub fn check_sets(spec: &Spec, sets: &[Set]) -> Result<(), String> {
    for s in sets {
        let (name, robot) = match s.name.split_once('@') {
            Some((n, r)) => (n, Some(r)),
            None => (s.name.as_str(), None),
        };
        if spec.param_index(name).is_none() {
            let hint = aftc_core::spec::suggest(name, spec.params.iter().map(|p| p.name.as_str()));
            return Err(format!(
                "`{}={}`: no parameter `{name}`{hint}",
                s.name, s.value
            ));
        }
        let followers = || {
            let f: Vec<String> = spec.followers.iter().map(u32::to_string).collect();
            f.join(", ")
        };
        if let Some(r) = robot {
            let known = r
                .parse::<u32>()
                .ok()
                .filter(|&k| spec.follower_index(k).is_some());
            if known.is_none() {
                return Err(format!(
                    "`{}={}`: `{r}` is not a follower (the followers are {})",
                    s.name,
                    s.value,
                    followers()
                ));
            }
        }
    }
    Ok(())
}

/// The mode and the variants of a study with the `--set` overrides `base`, checked
/// against the spec: a sweep may not set what `base` sets.
///
/// # Errors
/// A bad sweep, an unknown parameter or follower, or a parameter set twice.
pub fn variants(
    spec: &Spec,
    study: &Study,
    base: &[(String, f64)],
) -> Result<(Option<String>, Vec<Variant>), String> {
    let base: Vec<Set> = base
        .iter()
        .map(|(name, value)| Set {
            name: name.clone(),
            value: *value,
        })
        .collect();
    check_sets(spec, &base)?;
    let with_base = |label: String| {
        let sets: Vec<String> = base
            .iter()
            .map(|s| format!("{}={}", s.name, s.value))
            .collect();
        match (label.as_str(), sets.is_empty()) {
            (_, true) => label,
            ("default", false) => sets.join(", "),
            _ => format!("{label}, {}", sets.join(", ")),
        }
    };
    match study {
        Study::Mode(m) => {
            let label = with_base(m.clone().unwrap_or_else(|| "default".into()));
            let v = Variant {
                label,
                sets: base.clone(),
                swept: None,
            };
            Ok((m.clone(), vec![v]))
        }
        Study::Sweep(s) => {
            let (names, values) = parse_sweep(s)?;
            let stem = |n: &str| n.split('@').next().unwrap_or(n).to_string();
            if let Some(n) = names
                .iter()
                .find(|n| base.iter().any(|b| stem(&b.name) == stem(n)))
            {
                return Err(format!(
                    "`{n}` is both swept (--sweep) and set (--set): give it once"
                ));
            }
            let vs = values.iter().map(|&x| {
                let mut sets = base.clone();
                sets.extend(names.iter().map(|n| Set {
                    name: n.clone(),
                    value: x,
                }));
                Variant {
                    label: with_base(format!("{}={x}", names.join("+"))),
                    sets,
                    swept: Some((names.clone(), x)),
                }
            });
            let vs: Vec<Variant> = vs.collect();
            for v in &vs {
                check_sets(spec, &v.sets)?;
            }
            Ok((None, vs))
        }
    }
}

/// The spec a run used: its name, file and the SHA-256 of its text.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SpecFile {
    /// `meta.name`.
    pub name: String,
    /// The file it was read from (`li2023.toml (embedded)` for the built-in spec).
    pub file: String,
    /// SHA-256 of the file's text, hex.
    pub sha256: String,
}

impl SpecFile {
    /// The file of `spec`.
    #[must_use]
    pub fn of(spec: &Spec) -> SpecFile {
        let digest = sha2::Sha256::digest(spec.source.text.as_bytes());
        SpecFile {
            name: spec.name.clone(),
            file: spec.source.file.clone(),
            sha256: digest.iter().map(|b| format!("{b:02x}")).collect(),
        }
    }
}

/// `--mode m` checked against the spec's modes: the usage message when it is none of
/// them.
///
/// # Errors
/// The mode and the spec's modes.
pub fn check_mode(spec: &Spec, mode: Option<&str>) -> Result<(), String> {
    match mode.map(|m| spec.mode(m)) {
        Some(Err(OverrideError::UnknownMode { name, known })) => {
            Err(format!("--mode `{name}`: the spec's modes are {known}"))
        }
        _ => Ok(()),
    }
}

/// Why a run stopped early, as written in `summary.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StopReport {
    /// `left_domain`, `non_finite`, `model` or `interrupted`.
    pub reason: &'static str,
    /// Time of the evaluation that stopped the run, seconds.
    pub t: f64,
    /// The robot (none for an interruption).
    pub robot: Option<u32>,
    /// The signal (none for an interruption).
    pub signal: Option<String>,
    /// The signal's value, where there is one.
    pub value: Option<f64>,
    /// The whole message.
    pub message: String,
}

impl From<&Stop> for StopReport {
    fn from(s: &Stop) -> Self {
        let (reason, value) = match &s.kind {
            StopKind::LeftDomain { value, .. } => ("left_domain", Some(*value)),
            StopKind::NonFinite { value } => ("non_finite", Some(*value)),
            StopKind::Model(_) => ("model", None),
            StopKind::Interrupted => ("interrupted", None),
        };
        let who = s.kind != StopKind::Interrupted;
        StopReport {
            reason,
            t: s.t,
            robot: who.then_some(s.robot),
            signal: who.then(|| s.signal.clone()),
            value,
            message: s.to_string(),
        }
    }
}

/// Step counts of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Steps {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps (DOPRI5 only).
    pub rejected: usize,
    /// Evaluations of the closed loop's derivative.
    pub evaluations: usize,
    /// With lanes: evaluations of a group of robots done again by the scalar kernel, where
    /// a lane was not finite (`sim::Run::scalar_fallbacks`).
    pub scalar_fallbacks: usize,
    /// With lanes: RK4 steps taken again on the robots' rows (`sim::Run::steps_retaken`).
    pub steps_retaken: usize,
}

/// What one run reports in `summary.json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RunReport {
    /// The aftc version that ran it.
    pub aftc_version: &'static str,
    /// The command line, argument by argument.
    pub command: Vec<String>,
    /// The spec.
    pub spec: SpecFile,
    /// Generated code or interpreter.
    pub engine: Engine,
    /// The mode, if any.
    pub mode: Option<String>,
    /// The variant: its label, every override, and the swept value.
    pub variant: Variant,
    /// Horizon asked for, seconds.
    pub t_end: f64,
    /// The integrator.
    pub integrator: Integrator,
    /// Whether the robots were evaluated four at a time in SIMD lanes (`--lanes`), not one
    /// by one in `f64` (the reference).
    pub lanes: bool,
    /// Interval between trace rows, seconds.
    pub output_interval: f64,
    /// Whether the run reached `t_end`.
    pub completed: bool,
    /// Time reached, seconds.
    pub t_reached: f64,
    /// Why the run stopped early.
    pub stop: Option<StopReport>,
    /// Whether every domain and bound was kept at every accepted step and at the
    /// evaluation that stopped the run.
    pub all_bounds_kept: bool,
    /// Step counts.
    pub steps: Steps,
    /// Wall-clock time of the run, seconds.
    pub wall_seconds: f64,
    /// Margins, actuator and adaptive-state ranges.
    pub summary: aftc_core::sim::Summary,
}

impl RunReport {
    /// Whether the run stopped at a broken constraint, a non-finite value or a model error
    /// (not an interruption).
    #[must_use]
    pub fn failed(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.reason != "interrupted")
    }

    /// Whether the run was interrupted.
    #[must_use]
    pub fn interrupted(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.reason == "interrupted")
    }
}

/// What a run was: the spec, the implementation, the mode, the variant and the settings
/// it ran with.
pub struct Ran<'a> {
    /// The spec.
    pub spec: &'a Spec,
    /// Generated code or interpreter.
    pub engine: Engine,
    /// The mode, if any.
    pub mode: Option<&'a str>,
    /// The variant.
    pub variant: &'a Variant,
    /// The settings.
    pub settings: &'a Settings,
}

impl Ran<'_> {
    /// The report of `run`, which took `wall_seconds`.
    #[must_use]
    pub fn report(&self, run: &Run, wall_seconds: f64) -> RunReport {
        let settings = self.settings;
        RunReport {
            aftc_version: env!("CARGO_PKG_VERSION"),
            command: std::env::args().collect(),
            spec: SpecFile::of(self.spec),
            engine: self.engine,
            mode: self.mode.map(str::to_string),
            variant: self.variant.clone(),
            t_end: settings.t_end,
            integrator: settings.integrator,
            lanes: settings.lanes,
            output_interval: settings.output,
            completed: run.stop.is_none(),
            t_reached: run.t,
            stop: run.stop.as_ref().map(StopReport::from),
            all_bounds_kept: run.summary.margins.iter().all(|m| m.kept),
            steps: Steps {
                accepted: run.steps,
                rejected: run.rejected,
                evaluations: run.evals,
                scalar_fallbacks: run.scalar_fallbacks,
                steps_retaken: run.steps_retaken,
            },
            wall_seconds,
            summary: run.summary.clone(),
        }
    }
}

/// A finished variant: its report and the run.
pub struct Outcome {
    /// The report.
    pub report: RunReport,
    /// The run (trace, envelope and final state).
    pub run: Run,
    /// The directory its `trace.csv` and `envelope.csv` were written into while it ran,
    /// if they were.
    pub streamed_to: Option<PathBuf>,
    /// Its trace by column (laid out by the writer while the run went on, when it was
    /// streamed).
    pub by_column: ByColumn,
}

impl Outcome {
    /// The outcome of a run that was not written while it ran ([`write_outcome`] writes
    /// its trace and envelope).
    #[must_use]
    pub fn of(report: RunReport, run: Run) -> Outcome {
        let by_column = by_column_of(&run.trace);
        Outcome {
            report,
            run,
            streamed_to: None,
            by_column,
        }
    }
}

/// The directory of variant `v`'s files under `dir`: `dir` itself when it is the study's
/// only variant (`alone`), else a subdirectory named after its label.
#[must_use]
pub fn outcome_dir(dir: &Path, v: &Variant, alone: bool) -> PathBuf {
    if alone {
        dir.to_path_buf()
    } else {
        dir.join(v.label.replace(['=', '+', ',', ' ', '@'], "_"))
    }
}

/// Runs every variant of `spec` in parallel; `progress(k, t)` reports variant `k` at `t`.
/// With `out`, each variant's `trace.csv` and `envelope.csv` are written into its
/// [`outcome_dir`] under `out` while it runs.
///
/// # Errors
/// A message for a bad override, a run that cannot start or a trace that cannot be
/// written.
pub fn run_variants(
    spec: &Spec,
    mode: Option<&str>,
    variants: &[Variant],
    settings: &Settings,
    progress: &(dyn Fn(usize, f64) + Sync),
    out: Option<&Path>,
) -> Result<Vec<Outcome>, String> {
    let (model, engine) = model_for(spec).map_err(|e| e.to_string())?;
    let alone = variants.len() == 1;
    variants
        .par_iter()
        .enumerate()
        .map(|(k, v)| {
            check_sets(spec, &v.sets)?;
            let sets: Vec<(String, f64)> =
                v.sets.iter().map(|s| (s.name.clone(), s.value)).collect();
            let params = spec.param_table(mode, &sets).map_err(|e| e.to_string())?;
            let start = std::time::Instant::now();
            let streamed_to = out.map(|d| outcome_dir(d, v, alone));
            let run = |watch: &mut dyn aftc_core::sim::Watch| {
                simulate(spec, model.as_ref(), &params.values, settings, watch)
            };
            let mut progress = |t| progress(k, t);
            let (run, by_column) = match &streamed_to {
                Some(dir) => {
                    let (run, by_column) = written_while_running(dir, &mut progress, run)?;
                    (run, Some(by_column))
                }
                None => (run(&mut progress), None),
            };
            // The variant is named where there are several (a sweep).
            let run = run.map_err(|e| match alone {
                true => e.to_string(),
                false => format!("variant [{}]: {e}", v.label),
            })?;
            let by_column = by_column.unwrap_or_else(|| by_column_of(&run.trace));
            let wall_seconds = start.elapsed().as_secs_f64();
            let ran = Ran {
                spec,
                engine,
                mode,
                variant: v,
                settings,
            };
            let report = ran.report(&run, wall_seconds);
            Ok(Outcome {
                report,
                run,
                streamed_to,
                by_column,
            })
        })
        .collect()
}

/// Writes `trace.csv` and `envelope.csv` (unless the run wrote them there as it ran) and
/// `summary.json` of an outcome into `dir` (created).
///
/// # Errors
/// I/O errors, with the path.
pub fn write_outcome(o: &Outcome, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
    if o.streamed_to.as_deref() != Some(dir) {
        write_file(&dir.join("trace.csv"), |w| o.run.trace.write_csv(w))?;
        let t = o.run.trace.column("t").unwrap_or_default();
        write_file(&dir.join("envelope.csv"), |w| {
            o.run.envelope.write_csv(&t, w)
        })?;
    }
    let text = serde_json::to_string_pretty(&o.report).map_err(|e| e.to_string())?;
    write_file(&dir.join("summary.json"), |w| w.write_all(text.as_bytes()))
}

/// Creates `path` and writes it through a buffer with `write`.
///
/// # Errors
/// I/O errors, with the path.
pub fn write_file(
    path: &Path,
    write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> Result<(), String> {
    use std::io::Write;
    let err = |e: std::io::Error| format!("cannot write `{}`: {e}", path.display());
    let mut f =
        std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(path).map_err(err)?);
    write(&mut f).map_err(err)?;
    f.flush().map_err(err)
}

/// The constraint lines of a report, for the terminal.
#[must_use]
pub fn constraint_lines(r: &RunReport) -> Vec<String> {
    r.summary
        .margins
        .iter()
        .map(|m| {
            let verdict = if m.kept { "kept" } else { "VIOLATED" };
            format!(
                "  robot {} {:<6} {:<7} {verdict:<8} tightest margin {:+.4} at t = {:.3} s ({:.1}% of the interval)",
                m.robot, m.kind, m.signal, m.tightest.value, m.tightest.t, 100.0 * m.relative
            )
        })
        .collect()
}

/// The study of a `simulate` invocation: its mode, or its sweep.
#[must_use]
pub fn study_of(mode: Option<&str>, sweep: Option<&str>) -> Study {
    match sweep {
        Some(s) => Study::Sweep(s.replace(' ', "")),
        None => Study::Mode(mode.map(str::to_string)),
    }
}
