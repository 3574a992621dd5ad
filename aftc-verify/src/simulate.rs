//! The `simulate` command's work: variants (a mode, `--set` overrides, a sweep) run in
//! parallel on the generated model where it matches the spec, each written out as a CSV
//! trace and a JSON summary.

use crate::models::{Engine, model_for};
use aftc_core::sim::{Run, Settings, simulate};
use aftc_core::spec::Spec;
use rayon::prelude::*;
use std::path::Path;

/// One run of a study: a label and its parameter overrides.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Variant {
    /// How the run is named in files and legends (e.g. `s_hi_l=0.8`).
    pub label: String,
    /// `--set` overrides (name, value).
    pub sets: Vec<(String, f64)>,
}

/// Parses `name=value`.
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

/// Parses `name=v1,v2,…` (or `a+b=v1,v2,…` to set several parameters together) into one
/// variant per value.
///
/// # Errors
/// When the text is not of that form.
pub fn parse_sweep(s: &str) -> Result<Vec<Variant>, String> {
    let (names, vals) = s
        .split_once('=')
        .ok_or_else(|| format!("expected name=v1,v2,…, found `{s}`"))?;
    let names: Vec<String> = names.split('+').map(|n| n.trim().to_string()).collect();
    vals.split(',')
        .map(|v| {
            let x: f64 = v
                .trim()
                .parse()
                .map_err(|_| format!("`{v}` in `{s}` is not a number"))?;
            Ok(Variant {
                label: format!("{}={x}", names.join("+")),
                sets: names.iter().map(|n| (n.clone(), x)).collect(),
            })
        })
        .collect()
}

/// What one run reports in `summary.json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RunReport {
    /// The spec's name.
    pub spec: String,
    /// The mode, if any.
    pub mode: Option<String>,
    /// The variant.
    pub variant: Variant,
    /// Generated code or interpreter.
    pub engine: Engine,
    /// Horizon asked for, seconds.
    pub t_end: f64,
    /// Integrator, as text.
    pub integrator: String,
    /// Whether the run reached `t_end`.
    pub completed: bool,
    /// Time reached, seconds.
    pub t_reached: f64,
    /// Why the run stopped early.
    pub stop: Option<String>,
    /// Whether every bound was kept at every accepted step.
    pub all_bounds_kept: bool,
    /// Accepted and rejected steps, and derivative evaluations.
    pub steps: (usize, usize, usize),
    /// Wall-clock time of the run, seconds.
    pub wall_seconds: f64,
    /// Margins, actuator and adaptive-state ranges.
    pub summary: aftc_core::sim::Summary,
}

/// A finished variant: its report and the run.
pub struct Outcome {
    /// The report.
    pub report: RunReport,
    /// The run (trace and final state).
    pub run: Run,
}

/// Runs every variant of `spec` in parallel; `progress(k, t)` reports variant `k` at `t`.
///
/// # Errors
/// A message for a bad override or a run that cannot start.
pub fn run_variants(
    spec: &Spec,
    mode: Option<&str>,
    base: &[(String, f64)],
    variants: &[Variant],
    settings: &Settings,
    progress: &(dyn Fn(usize, f64) + Sync),
) -> Result<Vec<Outcome>, String> {
    let (model, engine) = model_for(spec).map_err(|e| e.to_string())?;
    variants
        .par_iter()
        .enumerate()
        .map(|(k, v)| {
            let sets: Vec<(String, f64)> = base.iter().chain(v.sets.iter()).cloned().collect();
            let params = spec.param_table(mode, &sets).map_err(|e| e.to_string())?;
            let start = std::time::Instant::now();
            let run = simulate(spec, model.as_ref(), &params.values, settings, &mut |t| {
                progress(k, t)
            })
            .map_err(|e| e.to_string())?;
            let report = RunReport {
                spec: spec.name.clone(),
                mode: mode.map(str::to_string),
                variant: v.clone(),
                engine,
                t_end: settings.t_end,
                integrator: format!("{:?}", settings.integrator),
                completed: run.stop.is_none(),
                t_reached: run.t,
                stop: run.stop.as_ref().map(ToString::to_string),
                all_bounds_kept: run.summary.margins.iter().all(|m| m.kept),
                steps: (run.steps, run.rejected, run.evals),
                wall_seconds: start.elapsed().as_secs_f64(),
                summary: run.summary.clone(),
            };
            Ok(Outcome { report, run })
        })
        .collect()
}

/// Writes `trace.csv` and `summary.json` of an outcome into `dir`.
///
/// # Errors
/// I/O errors, with the path.
pub fn write_outcome(o: &Outcome, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
    let csv = dir.join("trace.csv");
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(&csv)
            .map_err(|e| format!("cannot write `{}`: {e}", csv.display()))?,
    );
    o.run
        .trace
        .write_csv(&mut f)
        .map_err(|e| format!("cannot write `{}`: {e}", csv.display()))?;
    let json = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&o.report).map_err(|e| e.to_string())?;
    std::fs::write(&json, text).map_err(|e| format!("cannot write `{}`: {e}", json.display()))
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
                "  robot {} {:<6} {:<7} {verdict:<8} tightest margin {:+.4} at t = {:.2} s ({:.1}% of the interval)",
                m.robot, m.kind, m.signal, m.tightest.value, m.tightest.t, 100.0 * m.relative
            )
        })
        .collect()
}

/// The study of a `simulate` invocation: its mode, or its sweep.
#[must_use]
pub fn study_of(mode: Option<&str>, sweep: Option<&str>) -> aftc_core::spec::Study {
    match sweep {
        Some(s) => aftc_core::spec::Study::Sweep(s.replace(' ', "")),
        None => aftc_core::spec::Study::Mode(mode.map(str::to_string)),
    }
}

/// The variants and the mode of a study.
///
/// # Errors
/// When a sweep does not parse.
pub fn variants_of(
    study: &aftc_core::spec::Study,
) -> Result<(Option<String>, Vec<Variant>), String> {
    match study {
        aftc_core::spec::Study::Sweep(s) => Ok((None, parse_sweep(s)?)),
        aftc_core::spec::Study::Mode(m) => Ok((
            m.clone(),
            vec![Variant {
                label: m.clone().unwrap_or_else(|| "default".into()),
                sets: Vec::new(),
            }],
        )),
    }
}

/// Renders the spec's figures of `study` from its outcomes into `dir`; returns the files.
///
/// # Errors
/// A message naming the figure that could not be written.
pub fn render_figures(
    spec: &Spec,
    study: &aftc_core::spec::Study,
    outcomes: &[Outcome],
    dir: &Path,
) -> Result<Vec<std::path::PathBuf>, String> {
    use crate::report::figures::{Labelled, build};
    let reference = reference_xy(spec)?;
    let runs: Vec<Labelled<'_>> = outcomes
        .iter()
        .map(|o| Labelled {
            label: o.report.variant.label.clone(),
            trace: &o.run.trace,
        })
        .collect();
    let mut files = Vec::new();
    for def in spec.figures.iter().filter(|f| &f.study == study) {
        let fig = build(def, spec, &reference, &runs);
        files.extend(
            crate::report::plot::render(&fig, &dir.join(&def.id))
                .map_err(|e| format!("figure {}: {e}", def.id))?,
        );
    }
    Ok(files)
}

/// Robot 0's position as a function of time, through the model's reference block.
fn reference_xy(spec: &Spec) -> Result<impl Fn(f64) -> (f64, f64), String> {
    use aftc_core::rt::Block;
    let (model, _) = model_for(spec).map_err(|e| e.to_string())?;
    let params = spec
        .param_table(None, &[])
        .map_err(|e| e.to_string())?
        .values
        .into_iter()
        .next()
        .unwrap_or_default();
    let idx = |n: &str| spec.exports.iter().position(|e| e == n);
    let (ix, iy) = (idx("x"), idx("y"));
    let n = spec.exports.len();
    Ok(move |t: f64| {
        let mut out = vec![f64::NAN; n];
        let ok = model
            .eval(Block::Reference, &params, &[t], &mut out)
            .is_ok();
        let get = |i: Option<usize>| i.filter(|_| ok).map_or(f64::NAN, |i| out[i]);
        (get(ix), get(iy))
    })
}
